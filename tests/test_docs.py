"""The README and the documentation pages link only to files that exist.

The site itself is checked by ``make docs`` (``mkdocs build --strict``, in CI), which
is too slow for the suite; these checks are the cheap part of it that also covers the
README and the pages as GitHub shows them (relative links between files).
"""

from __future__ import annotations

import importlib
import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted([ROOT / "README.md", *DOCS.rglob("*.md")])
#: The packages the API reference covers: page under docs/api/ -> package.
API_PAGES = {
    "continuumlab": "continuumlab",
    **{
        name: f"continuumlab.{name}"
        for name in (
            "robot",
            "collection",
            "data",
            "models",
            "evaluate",
            "identify",
            "calibration",
            "experiments",
            "controllers",
            "report",
            "pipeline",
        )
    },
}

_FENCE = re.compile(r"^(```|~~~).*?^\1", re.S | re.M)
_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_HEADING = re.compile(r"^#{1,6}\s+(.+?)\s*#*\s*$", re.M)


def relative_links(text: str) -> list[str]:
    """Targets of the Markdown links and images outside code blocks, not to the web."""
    prose = _FENCE.sub("", text)
    targets = _LINK.findall(prose)
    return [t for t in targets if not re.match(r"^[a-z][a-z0-9+.-]*:", t, re.I)]


def anchors(text: str) -> set[str]:
    """Heading anchors as GitHub and MkDocs make them (lower case, words joined by -)."""
    out = set()
    for heading in _HEADING.findall(_FENCE.sub("", text)):
        words = re.sub(r"[^\w\- ]", "", heading.replace("`", "").lower(), flags=re.U)
        out.add(re.sub(r"\s", "-", words.strip()))
        out.add(re.sub(r"-+", "-", re.sub(r"\s+", "-", words.strip())))
    return out


def test_link_extraction_on_known_text():
    text = (
        'See [a](docs/a.md), ![b](images/b.png "t"), [web](https://x.org), '
        "[here](#top) and [c](c.md#part).\n```\n[not](in-code.md)\n```\n"
    )
    assert relative_links(text) == ["docs/a.md", "images/b.png", "#top", "c.md#part"]
    assert "the-noise-floor-from-repeats" in anchors("## The noise floor from repeats\n")
    assert "scaling-out-local-processes-and-dask" in anchors(
        "# Scaling out: local processes and Dask\n"
    )


def test_the_pages_are_there():
    names = {p.relative_to(ROOT).as_posix() for p in PAGES}
    assert {"README.md", "docs/index.md", "docs/concepts.md", "docs/own-data.md"} <= names
    # the README points into the docs, so its links are the way in on GitHub
    assert len(relative_links((ROOT / "README.md").read_text(encoding="utf-8"))) >= 10


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_point_to_existing_files(page: Path):
    text = page.read_text(encoding="utf-8")
    broken = []
    for target in relative_links(text):
        path, _, anchor = target.partition("#")
        file = (page.parent / path).resolve() if path else page
        if not file.is_file():
            broken.append(f"{target} (no file {file.relative_to(ROOT)})")
        elif anchor and file.suffix == ".md" and anchor not in anchors(file.read_text("utf-8")):
            broken.append(f"{target} (no heading #{anchor} in {file.relative_to(ROOT)})")
    assert not broken, f"{page.relative_to(ROOT)}: broken links: {', '.join(broken)}"


@pytest.mark.parametrize(("page_name", "module"), API_PAGES.items())
def test_api_reference_covers_every_exported_name(page_name: str, module: str):
    """Every name a package exports is rendered on its page.

    mkdocstrings lists a package's ``__all__``, except a function that shares its name
    with a submodule (``collection.collect``, ``evaluate.benchmark``): the listing sees
    the module, so such a function needs its own directive on the page.
    """
    page = DOCS / "api" / f"{page_name}.md"
    text = page.read_text(encoding="utf-8")
    package = importlib.import_module(module)
    if f"::: {module}\n" not in text:
        return  # the page renders the package's modules one by one
    for export in getattr(package, "__all__", ()):
        spec = importlib.util.find_spec(f"{module}.{export}")
        if spec is None or isinstance(getattr(package, export), type(package)):
            continue  # not shadowed by a submodule, or the module itself is exported
        # rendered from the submodule of that name, or from where it is defined
        where = getattr(getattr(package, export), "__module__", "")
        directives = {f"::: {module}.{export}.{export}", f"::: {where}.{export}"}
        assert any(d in text for d in directives), f"{page.relative_to(ROOT)} lacks {directives}"


# -- figures produced, not typed: benchmarks/results/*.json through docs/_render.py ------

RESULTS = ROOT / "benchmarks" / "results"
_EXEC_BLOCK = re.compile(r'^```python exec="on"[^\n]*\n(.*?)^```', re.S | re.M)


def _renderer():
    import sys

    spec = importlib.util.spec_from_file_location("_render", DOCS / "_render.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["_render"] = module  # as the mkdocs hook makes it importable
    spec.loader.exec_module(module)
    return module


def _rendering_blocks() -> list[tuple[str, str]]:
    return [
        (page.name, code)
        for page in PAGES
        for code in _EXEC_BLOCK.findall(page.read_text(encoding="utf-8"))
        if "_render" in code
    ]


def test_every_figure_block_renders_from_the_committed_json():
    """Each page block that quotes figures runs on the committed JSON alone (no robot,
    no run), prints Markdown, and leaves no placeholder unfilled."""
    import contextlib
    import io
    import json

    _renderer()
    blocks = _rendering_blocks()
    assert {name for name, _ in blocks} >= {"results.md", "benchmarks.md", "simulated-robot.md"}
    for name, code in blocks:
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(code, name, "exec"), {})  # our own pages
        text = out.getvalue()
        assert text.strip(), name
        assert not re.search(r"\{[a-z_]+\}", text), (name, text[:200])
    for path in RESULTS.glob("*.json"):
        json.loads(path.read_text(encoding="utf-8"))  # strict JSON, every committed file


def test_the_rendered_run_agrees_with_its_json_and_the_best_rule():
    """The closed-loop table is the run's: the best controller is the lowest RMS among
    those within the operation budget, its row is first and marked, and every figure of
    the row is the JSON's, formatted."""
    import json

    render = _renderer()
    run = json.loads((RESULTS / "run.json").read_text(encoding="utf-8"))
    loop = run["closed_loop"]
    within = [c for c in loop["controllers"]
              if c["operations_per_command"] <= loop["operation_budget"]]  # fmt: skip
    assert min(within, key=lambda c: c["rms_error_deg"])["name"] == loop["best"]
    rows = [line for line in render.closed_loop_table().splitlines()[2:]]
    best = next(c for c in loop["controllers"] if c["name"] == loop["best"])
    assert rows[0].startswith(f"| {loop['best']} (best) | {render.num(best['rms_error_deg'])} |")
    shown = {"model", "baseline"}
    expected = [c for c in loop["controllers"] if c["kind"] in shown] + [
        c for c in loop["controllers"]
        if c["name"] in {loop["compact"], f"poly2:{loop['best_model']}", "poly2:direct"}
    ]  # fmt: skip
    assert len(rows) == len(expected)
    board = render.leaderboard_table().splitlines()[2:]
    assert [r.split("|")[1].strip() for r in board] == [
        m["model"] for m in run["benchmark"]["models"]
    ]
    facts = render.run_facts()
    assert facts["reachable"] == f"{run['data']['reachable_targets']:,}"
    assert facts["best_gain"] == render.num(
        next(c for c in loop["controllers"] if c["name"] == "baseline")["rms_error_deg"]
        / best["rms_error_deg"]
    )


@pytest.mark.parametrize(
    ("value", "digits", "shown"),
    [(0.18034, 2, "0.18"), (97878.0, 3, "97,878"), (2.636, 3, "2.64"), (None, 3, "–"),
     (float("nan"), 3, "–"), (6.5134, 2, "6.5"), (1708.64, 3, "1,709")],
)  # fmt: skip
def test_numbers_are_rounded_to_significant_figures(value, digits, shown):
    assert _renderer().num(value, digits) == shown


def test_the_readme_table_is_the_runs():
    """GitHub runs no code: the README holds exactly the table rendered from run.json."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert _renderer().readme_table() in readme


def test_the_readme_learning_curve_figures_are_the_jsons():
    """The README's sample-efficiency lines quote the two committed learning-curve runs."""
    import json

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    part = readme[readme.index("Fewer measurements:") : readme.index("## In Python")]
    part = " ".join(part.split())  # line breaks inside a sentence are spaces
    fric = json.loads((RESULTS / "sample_efficiency.json").read_text(encoding="utf-8"))
    none = json.loads((RESULTS / "sample_efficiency_no_friction.json").read_text(encoding="utf-8"))

    def at(doc, arm, n):
        return next(r for r in doc["arms"][arm]["curve"] if r["n_targets"] == n)

    def ref(doc, name, key):
        return doc["references"][name][key]

    n = fric["arms"]["adaptive_prior"]["targets_to_1_5x_floor"]
    grid_final = none["arms"]["grid"]["curve"][-1]
    fric_grid = fric["arms"]["grid"]["curve"][-1]
    need = [r["n_targets"] for r in fric["arms"]["adaptive"]["curve"]
            if r["test_mse_ratio"] <= fric_grid["test_mse_ratio"]]  # fmt: skip
    facts = [
        f"{fric['seeds_done']} seeds",
        f"({at(fric, 'adaptive_prior', n)['test_mse_ratio']:.2f}× at {n} targets)",
        f"{at(none, 'adaptive_prior', 100)['test_mse_ratio']:.2f}× at 100, the oracle itself "
        f"{ref(none, 'oracle', 'test_mse_ratio'):.2f}×",
        f"({at(none, 'adaptive_prior', 100)['closed_loop_rms_deg']:.3f}°)",
        f"({at(fric, 'adaptive_prior', 100)['closed_loop_rms_deg']:.2f}°; the calibrated prior "
        f"alone {ref(fric, 'calibrated_only', 'closed_loop_rms_deg'):.3f}°, the oracle "
        f"{ref(fric, 'oracle', 'closed_loop_rms_deg'):.3f}°)",
        f"{grid_final['n_targets']} targets, reaches {grid_final['test_mse_ratio']:.1f}×",
        f"adaptive {at(none, 'adaptive', 160)['test_mse_ratio']:.1f}× at 160",
        f"({at(fric, 'adaptive_prior_selected', 100)['closed_loop_rms_deg']:.3f}°)",
        f"{fric_grid['n_targets']} targets, reaches {fric_grid['test_mse_ratio']:.2f}×",
        f"adaptive needs {min(need) if need else 'more than 160'}",
    ]
    for fact in facts:
        assert fact in part, f"README's learning-curve lines lack {fact!r}"
