"""report.html in fewer bytes with nothing lost: the compact page against the page as before.

The same copy of the shared quick run is rendered both ways (``compact=False`` is
the page as written before issue 22). The compact page must hold the plotly bundle
once, compressed, decoding to the bundle byte for byte; every figure, table and
word of the old page; and the same plot data to float32 precision. The browser
tests (tests/report/test_html.py) prove the compact page draws every plot.
"""

from __future__ import annotations

import base64
import gzip
import json
import re
import shutil

import numpy as np
import plotly.graph_objects as go
import pytest

from continuumlab.report.html import PLOTS, json_script, write_report
from continuumlab.report.interactive import compact_figure_json, plotly_js, plotly_js_packed

_SPEC = re.compile(r'<script type="application/json" id="(spec-\w+)">(.*?)</script>', re.S)
_PACKED = re.compile(r'<script type="application/gzip;base64" id="plotly-packed">(.*?)</script>')


@pytest.fixture(scope="module")
def pages(quick_run, tmp_path_factory) -> tuple[str, str]:
    """(old page, compact page) of one copy of the quick run."""
    out = tmp_path_factory.mktemp("size") / "run"
    shutil.copytree(quick_run, out)
    rendered = []
    for compact in (False, True):
        write_report(out, compact=compact)
        rendered.append((out / "report.html").read_text(encoding="utf-8"))
    return rendered[0], rendered[1]


def _bundle_marks(page: str, bundle: str) -> int:
    """How many times a stretch from the start, the middle and the end of the bundle's
    text occurs in the page (3 per plain copy)."""
    n = len(bundle)
    return sum(page.count(bundle[k : k + 400]) for k in (0, n // 2, n - 400))


def test_the_bundle_is_embedded_once_compressed_and_inflates_to_itself(pages):
    old, new = pages
    bundle = plotly_js()
    assert _bundle_marks(old, bundle) == 3  # the old page: the bundle once, as text
    assert _bundle_marks(new, bundle) == 0  # the new one: never as text
    packed = _PACKED.findall(new)
    assert len(packed) == 1
    assert gzip.decompress(base64.b64decode(packed[0])) == bundle.encode("utf-8")
    # the bundle is most of what the page saves; the float32 plot data save more
    saved = len(old.encode()) - len(new.encode())
    assert saved >= len(bundle) - len(packed[0])
    assert len(packed[0]) < 0.45 * len(bundle)


def test_every_figure_table_and_word_of_the_old_page_is_there(pages):
    old, new = pages

    def rest(page: str) -> str:
        """The page less its plot data, its plotly code and its time of generation."""
        page = _SPEC.sub(lambda m: f"<spec {m.group(1)}>", page)
        page = _PACKED.sub("<plotly>", page)
        page = re.sub(r"<script>(?:(?!</script>).){100000,}</script>", "<plotly>", page, flags=re.S)
        page = re.sub(r"<script>\n\(async \(\) => \{.*?</script>", "<draw>", page, flags=re.S)
        page = re.sub(r"<script>\n  for \(const name.*?</script>", "<draw>", page, flags=re.S)
        return re.sub(r"generated \d{4}-\d\d-\d\d \d\d:\d\d", "generated", page)

    assert rest(new) == rest(old)
    # the comparison sees figures: the quick run's images, each once, and its three plots
    images = re.findall(r'<img src="data:image/(?:png|gif);base64,', new)
    assert len(images) >= 15
    assert sorted(i for i, _ in _SPEC.findall(new)) == [
        "spec-robot",
        "spec-shapes",
        "spec-surfaces",
    ]
    assert len(PLOTS) == 3


def _arrays_equal(old, new, where="figure"):
    """The old figure and the compact one are the same but for float32 arrays."""
    if isinstance(old, dict) and "bdata" in old:
        a, b = (
            np.frombuffer(base64.b64decode(x["bdata"]), dtype=np.dtype(x["dtype"]))
            for x in (old, new)
        )
        assert old.get("shape") == new.get("shape"), where
        if old["dtype"] == "f8":
            assert new["dtype"] == "f4", where
            np.testing.assert_allclose(b, a, rtol=1e-6, atol=1e-30, err_msg=where)
            assert np.array_equal(np.isnan(a), np.isnan(b)), where
        else:
            assert new == old, where
        return 1
    if isinstance(old, dict):
        assert sorted(new) == sorted(old), where
        return sum(_arrays_equal(old[k], new[k], f"{where}.{k}") for k in old)
    if isinstance(old, list):
        assert len(new) == len(old), where
        return sum(
            _arrays_equal(o, n, f"{where}[{i}]")
            for i, (o, n) in enumerate(zip(old, new, strict=True))
        )
    assert new == old, where
    return 0


def test_every_plot_keeps_its_traces_and_data_to_float32(pages):
    old, new = (dict(_SPEC.findall(p)) for p in pages)
    assert sorted(old) == sorted(new) == ["spec-robot", "spec-shapes", "spec-surfaces"]
    for name in old:
        a, b = json.loads(old[name]), json.loads(new[name])
        assert len(b["data"]) == len(a["data"]) > 0
        assert _arrays_equal(a, b, name) >= 3 * len(a["data"])  # x, y and z of every trace
        assert len(new[name]) < len(old[name])
    # float32 halves the arrays, most of the data (the shapes' are mostly labels)
    assert sum(map(len, new.values())) < 0.7 * sum(map(len, old.values()))


def test_compact_figure_json_keeps_nan_shapes_integers_and_names():
    z = np.arange(6, dtype=float).reshape(2, 3) / 3
    fig = go.Figure(
        [
            go.Scatter3d(
                x=np.array([0.5, np.nan, 2.0]), y=np.array([1, 2, 3]), z=[1.0, 2, 3], name="a/b α"
            ),
            go.Surface(z=z, name="</script><!--"),
        ]
    )
    text = json_script(compact_figure_json(fig.to_json()))
    assert "<" not in text and "\\u002f" not in text and "a/b α" in text
    doc = json.loads(text)
    x = doc["data"][0]["x"]
    assert x["dtype"] == "f4"
    values = np.frombuffer(base64.b64decode(x["bdata"]), dtype="<f4")
    assert values[0] == 0.5 and np.isnan(values[1]) and values[2] == 2.0
    assert doc["data"][0]["y"] == json.loads(fig.to_json())["data"][0]["y"]  # integers as they were
    surface = doc["data"][1]
    assert surface["name"] == "</script><!--"
    assert surface["z"]["shape"] == "2, 3"
    back = np.frombuffer(base64.b64decode(surface["z"]["bdata"]), dtype="<f4").reshape(2, 3)
    np.testing.assert_allclose(back, z, rtol=1e-7)


def test_the_packed_bundle_is_the_same_text_every_call():
    assert plotly_js_packed() == plotly_js_packed()
    assert re.fullmatch(r"[A-Za-z0-9+/]+=*", plotly_js_packed())
