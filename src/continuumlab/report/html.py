"""``DIR/report.html``: one self-contained page that tells the run's story.

Everything is read from the files the stages wrote into DIR (so ``continuumlab
report DIR`` rebuilds the page from saved results), and everything is embedded:
images as data URIs, the plotly.js bundle and the plot data inline. The page
opens from disk with no network.

The bundle is most of the page: it is embedded gzip-compressed and base64-encoded
(a third of its size), and the page inflates it with the browser's own
``DecompressionStream`` (Chrome/Edge 80, Firefox 113, Safari 16.4) before it draws
the plots; a browser without it keeps every static figure and says why the
rotatable plots are missing. The plots' float arrays are float32. ``compact=False``
writes the page as before (bundle as text, float64 data): the size benchmark's
baseline (``benchmarks/report_size.py``).

Sections, in the paper's order: the robot (and its calibration to measured data), the
baseline's validation, the
collected data, the leaderboard, every model's predictions and training curves,
the identified transfer functions, the 3D surfaces, the closed loop, the
robot variants of a design sweep, the recommendation, and how the run was made.
A section whose stage did not run says so. The report writes its own figures
(PNG and SVG) into ``DIR/report/`` and every table it shows as CSV into ``DIR/tables/``.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from continuumlab.io import atomic_path
from continuumlab.report.calibration_section import calibration_section
from continuumlab.report.sections import (
    closed_loop_section,
    data_section,
    equations_section,
    leaderboard_section,
    load_leaderboard,
    measured_on,
    models_section,
    provenance,
    recommendation,
    robot_section,
    run_record,
    summary_lines,
    surfaces_section,
    validation_section,
    variants_section,
)

#: Section ids of the page, in order (the browser test checks every one).
SECTIONS = (
    "summary",
    "robot",
    "calibration",
    "validation",
    "data",
    "leaderboard",
    "models",
    "equations",
    "surfaces",
    "closed-loop",
    "variants",
    "learning-curves",
    "recommendation",
    "provenance",
)

Progress = Callable[[float, float, str], None]

#: What JSON text inside ``<script type="application/json">`` must not hold as such:
#: ``<`` (``</script>``, ``<!--`` with ``<script`` switch the parser's script states and
#: swallow the page), ``>`` and ``&`` (for older parsers), and U+2028/U+2029 (line
#: ends in JavaScript before ES2019). Each becomes its JSON ``\\uhhhh`` escape, which
#: JSON.parse reads back as the same character: only possible because in JSON these
#: characters can only stand inside strings.
_JSON_SCRIPT_ESCAPES = {
    ord("<"): "\\u003c",
    ord(">"): "\\u003e",
    ord("&"): "\\u0026",
    0x2028: "\\u2028",
    0x2029: "\\u2029",
}


def json_script(text: str) -> str:
    r"""JSON text made safe to sit inside a ``<script>`` element, same value for JSON.parse.

    Examples
    --------
    >>> json_script('{"name": "<!--<script>a&b</script>"}')
    '{"name": "\\u003c!--\\u003cscript\\u003ea\\u0026b\\u003c/script\\u003e"}'
    """
    return text.translate(_JSON_SCRIPT_ESCAPES)


def code_script(text: str) -> str:
    """JavaScript source (the plotly bundle) safe inside ``<script>``: no ``</script``
    and no ``<!--`` (which would change how the parser looks for the end)."""
    return text.replace("</", "<\\/").replace("<!--", "<\\!--")


def write_report(
    out: str | os.PathLike[str],
    *,
    surface_points: int = 31,
    progress: Progress | None = None,
    compact: bool = True,
) -> list[Path]:
    """Write ``DIR/report.html`` (and its figures and tables) from the results in ``DIR``.

    Parameters
    ----------
    out : path-like
        The results folder of ``continuumlab run``.
    surface_points : int
        Grid points per axis of the 3D surfaces.
    progress : callable, optional
        ``progress(done, total, text)``.
    compact : bool
        Embed the plotly bundle compressed and the plot data as float32 (default);
        False writes the page as it was before (about 2.9 MB more for the bundle).

    Returns
    -------
    list of Path
        Every file written; ``report.html`` last.
    """
    from continuumlab.errors import OutputError

    root = Path(out)
    if not root.is_dir():
        raise OutputError(f"{root}: no such results folder (run 'continuumlab run --out {root}')")
    step = progress or (lambda done, total, text: None)
    files: list[Path] = []
    steps = 6
    step(0, steps, "robot")
    ctx: dict[str, Any] = {"generated": time.strftime("%Y-%m-%d %H:%M")}
    ctx["run"] = run_record(root)
    ctx["measured"] = ctx["run"].get("mode") == "measured"
    ctx["hardware"] = measured_on(root)
    ctx["robot"] = robot_section(root, files)
    ctx["calibration"] = calibration_section(root, files)
    step(1, steps, "validation")
    ctx["validation"] = validation_section(root, files)
    ctx["data"] = data_section(root, files)
    step(2, steps, "leaderboard")
    board = load_leaderboard(root)
    ctx["leaderboard"] = leaderboard_section(root, board, files)
    ctx["models"] = models_section(root, board)
    step(3, steps, "surfaces")
    ctx["surfaces"] = surfaces_section(root, board, surface_points, files)
    step(4, steps, "equations, closed loop")
    ctx["equations"] = equations_section(root, files)
    ctx["closed_loop"] = closed_loop_section(root, files)
    ctx["variants"] = variants_section(root, files)
    from continuumlab.report.learning_section import learning_curves_section

    ctx["learning_curves"] = learning_curves_section(root, files)
    ctx["recommendation"] = recommendation(board, ctx, files, root)
    ctx["provenance"] = provenance(root, ctx["run"], files)
    ctx["summary"] = summary_lines(ctx)
    step(5, steps, "page")
    embed_plots(ctx, compact=compact)
    html = _template().render(sections=SECTIONS, **ctx)
    page = root / "report.html"
    with atomic_path(page) as tmp:
        tmp.write_text(html, encoding="utf-8")
    files.append(page)
    step(steps, steps, "done")
    return files


#: Where each section keeps its plot's JSON: (section, key).
PLOTS = (("robot", "plot"), ("validation", "shapes_plot"), ("surfaces", "plot"))


def embed_plots(ctx: dict[str, Any], *, compact: bool = True) -> None:
    """Put the plotly bundle into ``ctx`` (``plotly_js`` as text or ``plotly_packed``)
    when the page has a plot, and with ``compact`` store the plots' data as float32."""
    from continuumlab.report.interactive import compact_figure_json, plotly_js, plotly_js_packed

    needs_js = any(ctx[section].get(key) for section, key in PLOTS)
    ctx["plotly_js"] = code_script(plotly_js()) if needs_js and not compact else ""
    ctx["plotly_packed"] = plotly_js_packed() if needs_js and compact else ""
    if not compact:
        return
    for section, key in PLOTS:
        if ctx[section].get(key):
            ctx[section][key] = json_script(compact_figure_json(ctx[section][key]))


# ---------------------------------------------------------------------------
# the template
# ---------------------------------------------------------------------------


def _template() -> Any:
    from jinja2 import Environment, PackageLoader, StrictUndefined, select_autoescape

    env = Environment(
        loader=PackageLoader("continuumlab.report", "templates"),
        autoescape=select_autoescape(["html", "j2"]),
        undefined=StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    return env.get_template("report.html.j2")
