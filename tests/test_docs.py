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
