"""report.html in a real browser (Debian's chromium driven by Playwright), and its sections.

The page comes from the shared quick run (``quick_run`` in tests/conftest.py). The
browser test is skipped only when /usr/bin/chromium is absent (CI installs it:
``apt-get install -y chromium``); Playwright's own browser download is never used.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from continuumlab.cli import app
from continuumlab.controllers.transfer_function_files import TransferFunctionsFile
from continuumlab.report.html import SECTIONS

CHROMIUM = Path("/usr/bin/chromium")
#: Longest wait for the page and its plots, ms.
PAGE_TIMEOUT_MS = 300_000
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.exists():
        pytest.skip(reason="no /usr/bin/chromium (install it with: apt-get install -y chromium)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright (dev extra) missing")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield b
        b.close()


def open_page(browser, path: Path):
    """Open the page from disk; collect console errors and every request it makes."""
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    page.set_default_timeout(PAGE_TIMEOUT_MS)
    errors: list[str] = []
    requests: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("request", lambda r: requests.append(r.url))
    # generous limits: the test checks the page, not the machine's speed (a ~10 MB page
    # took 50 s to load on 2 cores under a load of 16, the default limit being 30 s)
    page.goto(path.resolve().as_uri(), timeout=PAGE_TIMEOUT_MS)
    page.wait_for_load_state("load", timeout=PAGE_TIMEOUT_MS)
    for plot in ("plot-robot", "plot-surfaces", "plot-shapes"):
        page.wait_for_selector(f"#{plot}[data-rendered='true']", timeout=PAGE_TIMEOUT_MS)
    return page, errors, requests


def test_report_in_a_real_browser(browser, quick_run, tmp_path):
    page, errors, requests = open_page(browser, quick_run / "report.html")
    # every image decodes
    sizes = page.evaluate(
        "Array.from(document.images).map(i => [i.alt, i.complete && i.naturalWidth])"
    )
    assert len(sizes) >= 15
    assert [alt for alt, w in sizes if not w] == []
    # every figure is embedded once (a duplicate data: URI is megabytes of page for nothing)
    srcs = page.evaluate("Array.from(document.images).map(i => i.src)")
    assert len(srcs) == len(set(srcs))
    # printing opens the static stand-ins of the interactive plots
    page.evaluate("dispatchEvent(new Event('beforeprint'))")
    opened = page.evaluate(
        "Array.from(document.querySelectorAll('details.for-print')).map(d => d.open)"
    )
    assert opened and all(opened)
    # every section is there, in the paper's order
    ids = page.evaluate("Array.from(document.querySelectorAll('main > section')).map(s => s.id)")
    assert ids == list(SECTIONS)
    # the leaderboard has one row per model, ranked by the closed loop's rule
    from continuumlab.report.sections import load_leaderboard

    board = json.loads((quick_run / "benchmark" / "leaderboard.json").read_text())
    names = page.evaluate(
        "Array.from(document.querySelectorAll('#leaderboard-table tbody tr'))"
        ".map(r => r.cells[0].textContent.trim())"
    )
    assert sorted(names) == sorted(m["model"] for m in board["models"])
    ranked = load_leaderboard(quick_run)
    assert ranked is not None and names == list(ranked.to_frame().index)
    # the interactive plots render: a WebGL scene with a canvas of real size, and the
    # model menu switches the surface
    for plot in ("plot-robot", "plot-surfaces", "plot-shapes"):
        box = page.evaluate(
            f"(() => {{ const c = document.querySelector('#{plot} canvas');"
            " return c ? [c.width, c.height] : null; })()"
        )
        assert box is not None and box[0] > 300 and box[1] > 300
    # drawn by the plotly the page inflated from its packed copy (the only copy it has)
    assert page.evaluate("document.getElementById('plotly-packed') !== null")
    assert page.evaluate("typeof Plotly.newPlot") == "function"
    traces = page.evaluate("document.getElementById('plot-surfaces').data.length")
    assert traces == 3 * len(board["models"]) + 3  # a surface per model and tendon, 3 clouds
    # nothing but the page itself (and its data: URIs) is loaded
    assert [u for u in requests if not u.startswith(("file:", "data:"))] == []
    assert errors == []
    shot = tmp_path / "report.png"
    page.screenshot(path=str(shot), full_page=True)
    assert shot.stat().st_size > 100_000
    page.close()


def test_a_browser_without_decompression_streams_keeps_every_static_figure(browser, quick_run):
    """Firefox < 113, Safari < 16.4: no rotatable plots, a line saying why, the rest whole."""
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    page.set_default_timeout(PAGE_TIMEOUT_MS)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.add_init_script("delete window.DecompressionStream")
    page.goto((quick_run / "report.html").resolve().as_uri(), timeout=PAGE_TIMEOUT_MS)
    page.wait_for_load_state("load", timeout=PAGE_TIMEOUT_MS)
    page.wait_for_function(
        "document.getElementById('plot-surfaces').textContent.includes('DecompressionStream')",
        timeout=PAGE_TIMEOUT_MS,
    )
    for plot in ("plot-robot", "plot-surfaces", "plot-shapes"):
        text = page.locator(f"#{plot}").text_content() or ""
        assert "cannot unpack the rotatable plot" in text
    assert page.evaluate("typeof Plotly") == "undefined"
    opened = page.evaluate(
        "Array.from(document.querySelectorAll('details.for-print')).map(d => d.open)"
    )
    assert opened and all(opened)
    widths = page.evaluate("Array.from(document.images).map(i => i.complete && i.naturalWidth)")
    assert len(widths) >= 15 and all(widths)
    assert errors == []
    page.close()


@pytest.fixture(scope="module")
def full_report(quick_run, tmp_path_factory) -> Path:
    """A copy of the quick run with the files of the transfer-function and closed-loop
    stages (in the documented formats) added by hand, and the page rebuilt."""
    out = tmp_path_factory.mktemp("report") / "full"
    shutil.copytree(quick_run, out)
    for stage in ("identify", "closed_loop"):  # replaced by hand-made files below
        shutil.rmtree(out / stage, ignore_errors=True)
    terms = ["1", "alpha", "beta", "alpha^2", "alpha*beta", "beta^2"]
    functions = {
        # the paper's baseline: exactly its three linear equations
        "direct": {
            "coefficients": {
                "L1": [0, 1 / 1.5, 0, 0, 0, 0],
                "L2": [0, -1 / 3, 1 / 1.732, 0, 0, 0],
                "L3": [0, -1 / 3, -1 / 1.732, 0, 0, 0],
            },
            "fidelity_r2": None,
            "test_mse": 0.25,
        },
        "GB": {
            "coefficients": {
                "L1": [0.125, 0.65, -0.002, 0.0004, 0, -0.0003],
                "L2": [-0.5, -0.33, 0.58, 0, 0.0007, 0],
                "L3": [0.25, -0.34, -0.57, 0, 0, 0.0001],
            },
            "fidelity_r2": 0.9987,
            "test_mse": 0.031,
            "mse_ratio_to_noise_floor": 6.6,
        },
    }
    (out / "identify").mkdir()
    (out / "identify" / "transfer_functions.json").write_text(
        json.dumps({"terms": terms, "functions": functions})
    )
    shutil.copy(out / "benchmark" / "figures" / "accuracy_vs_time.png", out / "identify")
    _closed_loop_files(out / "closed_loop")
    shutil.copy(
        out / "sweep" / "deviations.png", out / "closed_loop" / "figures" / "before_after.png"
    )
    result = CliRunner().invoke(app, ["report", str(out)])
    assert result.exit_code == 0, result.output
    return out


def _closed_loop_files(folder: Path) -> None:
    """A closed loop written through ClosedLoopResult.save: four controllers, two targets."""
    import numpy as np
    import pandas as pd

    from continuumlab.experiments.loop_result import ClosedLoopResult, ControllerScore
    from continuumlab.experiments.pose_source import Reference
    from continuumlab.experiments.targets import ClosedLoopTargets

    def score(name, kind, rms, ops, us):
        return ControllerScore(name, kind, rms, 0.9 * rms, 1.1 * rms, 2 * rms, 5 * rms, rms,
                               ops, ops <= 1_000_000, us, 3.5, 2, 2, 0, 0, 1)  # fmt: skip

    scores = [
        score("baseline", "baseline", 4.0, 10, 2.0),
        # most accurate, but over the operation budget: must not be recommended
        score("GPR", "model", 0.2, 2_000_000, 1500.0),
        score("poly2:GB", "polynomial", 0.4, 42, 3.0),
        score("Ridge", "model", 0.9, 30, 300.0),
    ]
    T = np.array([[10.0, 5.0], [-20.0, 3.0]])
    per_target = pd.DataFrame(
        [
            {"controller": s.name, "set": "unseen 1", "target_alpha": t[0], "target_beta": t[1],
             "reachable": True, "error_deg": s.rms_error_deg}
            for s in scores for t in T
        ]
    )  # fmt: skip
    reference = Reference(np.zeros((2, 3)), T.copy(), np.zeros((2, 3)), np.ones(2, bool),
                          np.zeros(2))  # fmt: skip
    targets = ClosedLoopTargets(T, np.array(["unseen 1"] * 2))
    ClosedLoopResult(scores, per_target, targets, reference).save(folder)
    (folder / "figures").mkdir(parents=True)


def test_equations_and_closed_loop_sections_read_their_stage_files(full_report):
    out = full_report
    text = (out / "report.html").read_text()
    saved = TransferFunctionsFile.load(out / "identify")
    equations = re.findall(r'<p class="equation">(.*?)</p>', text)
    assert len(equations) == 3 * len(saved.functions)
    # the baseline's equations come out as the paper writes them
    assert equations[:3] == [
        "L1 = 0.6667 α",
        "L2 = −0.3333 α + 0.5774 β",
        "L3 = −0.3333 α − 0.5774 β",
    ]
    # every coefficient on the page is the file's, to 4 significant digits
    for eq, (name, out_name) in zip(
        equations, [(f, o) for f in saved.functions for o in ("L1", "L2", "L3")], strict=True
    ):
        shown = [float(x) for x in re.findall(r"\d+\.?\d*(?:e-?\d+)?", eq.split("=", 1)[1])]
        nonzero = [abs(c) for c in saved.functions[name].coefficients[out_name] if c]
        assert shown == pytest.approx(nonzero, rel=1e-3)
    assert "fidelity R² 0.9987" in text
    # closed loop: one row per controller; the recommendation weighs error and latency
    rows = re.findall(
        r'<tr[^>]*data-key="([^"]+)"', text.split('id="closed-loop-table"')[1].split("</table>")[0]
    )
    assert rows == ["GPR", "poly2:GB", "Ridge", "baseline"]  # lowest error on unseen targets first
    rec = text.split('id="recommendation"')[1].split("</section>")[0]
    assert "Use poly2:GB" in rec and "unseen targets 0.4°" in rec and "baseline: 4°" in rec
    assert "GPR comes closer (0.2°) but costs 2,000,000 operations per command" in rec
    assert "The best controller is the one with the lowest mean RMS" in rec
    # the leaderboard is ranked by the same rule: within the budget first (Ridge), then by CV
    lb = text.split('id="leaderboard-table"')[1].split("</table>")[0]
    assert re.findall(r'<tr[^>]*data-key="([^"]+)"', lb)[0] == "Ridge"
    csv = (out / "tables" / "closed_loop.csv").read_text().splitlines()
    assert len(csv) == 1 + len(rows)


def test_report_with_every_stage_in_a_real_browser(browser, full_report, tmp_path):
    page, errors, _ = open_page(browser, full_report / "report.html")
    sizes = page.evaluate("Array.from(document.images).map(i => i.naturalWidth)")
    assert all(sizes)
    assert page.locator("#equations .function").count() == 2
    assert page.locator("#closed-loop-table tbody tr").count() == 4
    assert errors == []
    page.screenshot(path=str(tmp_path / "report_every_stage.png"), full_page=True)
    page.close()
