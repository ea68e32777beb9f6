"""One look for every continuumlab figure, and an atomic ``save``.

Stage modules (``sweep``, ``data``, ``models``, ...) build figures with
:func:`new_figure` and write them with :func:`save`, so every PNG has the same
size, fonts and colours, and none is ever half-written.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from continuumlab.io import atomic_path

#: Colours used everywhere: desired/actual follow the paper (blue actual, red predicted).
COLORS = {
    "actual": "#1f77b4",
    "predicted": "#d62728",
    "desired": "#7f7f7f",
    "error": "#9e9e9e",
    "L1": "#1b9e77",
    "L2": "#d95f02",
    "L3": "#7570b3",
    # tendons 4.. of robots with more tendons (Dark2's next colours)
    **{f"L{i}": c for i, c in enumerate(("#e7298a", "#66a61e", "#e6ab02", "#a6761d"), start=4)},
}


def tendon_color(name: str) -> str:
    """The colour of output/tendon ``name`` (``"L5"``); tendons past the palette cycle it."""
    if name in COLORS:
        return COLORS[name]
    palette = [COLORS[f"L{i}"] for i in range(1, 8)]
    digits = "".join(ch for ch in name if ch.isdigit())
    return palette[(int(digits) - 1) % len(palette)] if digits else COLORS["actual"]


#: One colour per number of segments N = 1..8.
SEGMENT_COLORS = [
    "#4c72b0",
    "#dd8452",
    "#55a868",
    "#c44e52",
    "#8172b3",
    "#937860",
    "#da8bc3",
    "#8c8c8c",
]

plt.rcParams.update(
    {
        "figure.dpi": 110,
        "savefig.dpi": 130,
        "axes.grid": True,
        "grid.alpha": 0.3,
        "axes.spines.top": False,
        "axes.spines.right": False,
        "font.size": 10,
        "axes.titlesize": 11,
        "legend.fontsize": 9,
        "legend.frameon": False,
    }
)


def new_figure(nrows: int = 1, ncols: int = 1, *, width: float = 6.4, height: float = 4.0, **kw):
    """Return ``(fig, axes)`` like :func:`matplotlib.pyplot.subplots`, constrained layout.

    The figure is a plain :class:`~matplotlib.figure.Figure`, outside pyplot: it
    needs no GUI backend and leaves the caller's backend (a notebook's) alone.
    """
    fig = Figure(figsize=(width, height), layout="constrained")
    axes = fig.subplots(nrows, ncols, **kw)
    return fig, axes


#: Suffixes that :func:`save` writes besides the path's own (see :func:`also_save_as`).
_extra_suffixes: list[str] = []
#: Inside :func:`raster_only`: no figure gets a vector copy (see there).
_raster_only: list[bool] = [False]


def save(fig: Figure, path: str | os.PathLike[str]) -> Path:
    """Write ``fig`` to ``path`` atomically (format from the suffix) and close it
    (if pyplot holds it).

    Inside :func:`also_save_as` the figure is also written beside ``path`` in
    the other formats (same name, other suffix).
    """
    final = Path(path)
    try:
        extra = [final.with_suffix(s) for s in extra_suffixes() if s != final.suffix]
        for target in [final, *extra]:
            with atomic_path(target) as tmp:
                if target.suffix.lower() == ".png":
                    tmp.write_bytes(compact_png(fig))
                else:
                    fig.savefig(tmp)
    finally:
        plt.close(fig)
    return final


#: Colours of a compact PNG's palette (PNG's most).
PNG_COLOURS = 256


def compact_png(fig: Figure) -> bytes:
    """The figure as a palette PNG: about a third of matplotlib's RGBA PNG in size.

    A plot has a few flat colours plus their anti-aliased blends with the
    background: 256 colours chosen by median cut (no dithering, so flat areas stay
    flat) hold them without a visible change, at the same size in pixels. A figure
    with transparent pixels keeps its alpha channel (fast octree palette).
    """
    import io

    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    with Image.open(io.BytesIO(buf.getvalue())) as raw:
        im: Image.Image = raw.convert("RGBA")
        if im.getchannel("A").getextrema()[0] == 255:
            im = im.convert("RGB")
        method = Image.Quantize.MEDIANCUT if im.mode == "RGB" else Image.Quantize.FASTOCTREE
        pal = im.quantize(PNG_COLOURS, method=method, dither=Image.Dither.NONE)
        out = io.BytesIO()
        pal.save(out, format="PNG", optimize=True)
    return out.getvalue()


def extra_suffixes() -> tuple[str, ...]:
    """The formats :func:`save` writes besides each path's own, here and now."""
    return () if _raster_only[0] else tuple(_extra_suffixes)


def vectors_wanted() -> bool:
    """Whether figures get their SVG copy here and now (False inside :func:`raster_only`)."""
    return not _raster_only[0]


@contextlib.contextmanager
def raster_only(on: bool = True) -> Iterator[None]:
    """Within this block (``on``) every figure is written as PNG only, no SVG beside it.

    A quick look (``run --quick``, ``[report] svg = false``) needs the pictures, not
    their printable copies: an SVG costs another full render of the figure, a third
    of its time. The report links a figure's SVG only where the file exists.
    """
    before = _raster_only[0]
    _raster_only[0] = bool(on) or before
    try:
        yield
    finally:
        _raster_only[0] = before


@contextlib.contextmanager
def also_save_as(*suffixes: str) -> Iterator[None]:
    """Within this block every :func:`save` also writes these formats, e.g. ``".svg"``.

    The report needs every figure as PNG (to embed) and SVG (to print and edit),
    without every figure function taking a formats argument.
    """
    before = list(_extra_suffixes)
    _extra_suffixes[:] = [*before, *(s for s in suffixes if s not in before)]
    try:
        yield
    finally:
        _extra_suffixes[:] = before
