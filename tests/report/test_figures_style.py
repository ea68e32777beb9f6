"""The figures' common look and their compact PNGs."""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

from continuumlab.report.figures import style


def _figure():
    fig, ax = style.new_figure()
    x = np.linspace(0, 10, 300)
    for i, colour in enumerate(style.SEGMENT_COLORS[:4]):
        ax.plot(x, np.sin(x + i), color=colour, label=f"N = {i + 1}")
    ax.imshow(np.outer(np.arange(50), np.arange(50)), extent=(0, 3, -1, 0), aspect="auto")
    ax.set_xlabel("time (s)")
    ax.legend()
    return fig


def test_saved_png_is_a_palette_image_that_looks_the_same_and_is_smaller(tmp_path):
    fig = _figure()
    plain = io.BytesIO()
    fig.savefig(plain, format="png")  # matplotlib's own RGBA PNG
    path = style.save(fig, tmp_path / "f.png")
    with Image.open(path) as im, Image.open(io.BytesIO(plain.getvalue())) as ref:
        assert im.mode == "P" and im.size == ref.size
        a = np.asarray(im.convert("RGB"), dtype=float)
        b = np.asarray(ref.convert("RGB"), dtype=float)
    # the same picture: most pixels exact, a mean change under 1.5 of 255 levels, and
    # the anti-aliased edge pixels and the colour map's blends within 32 levels
    worst = np.abs(a - b).max(axis=2)
    assert np.median(worst) == 0 and np.abs(a - b).mean() < 1.5
    assert np.percentile(worst, 99) < 32
    assert path.stat().st_size < 0.6 * len(plain.getvalue())
    assert [p.name for p in tmp_path.iterdir()] == ["f.png"]  # nothing half-written left


def test_other_formats_are_written_by_matplotlib(tmp_path):
    with style.also_save_as(".svg"):
        style.save(_figure(), tmp_path / "f.png")
    assert (tmp_path / "f.svg").read_text(encoding="utf-8").lstrip().startswith("<?xml")
    with Image.open(tmp_path / "f.png") as im:
        assert im.format == "PNG"
