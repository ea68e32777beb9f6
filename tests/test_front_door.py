"""The front door: ``import continuumlab as cl`` and the README's Python example, run as written.

The README's block is run with its documented size (``step_deg = 20``: a 5 x 5 grid
instead of 9 x 9) and without the figures (``figures=False``), which only make it
slower; everything else is the README's code.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def readme_example() -> str:
    """The code block of the README's "In Python" section."""
    text = README.read_text(encoding="utf-8")
    section = text[text.index("## In Python") :]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_importing_the_front_door_loads_no_heavy_library():
    heavy = ("numpy", "mujoco", "sklearn", "pandas", "pydantic", "torch")
    code = f"import sys, continuumlab; print([m for m in {heavy!r} if m in sys.modules])"
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert done.stdout.strip() == "[]"


def test_front_door_names_are_the_workflow_and_not_the_subpackages():
    import continuumlab as cl
    from continuumlab.identify import fit_polynomial  # the subpackage still imports
    from continuumlab.report.html import write_report

    assert callable(fit_polynomial) and cl.write_report is write_report
    assert cl.identify.__module__ == "continuumlab.identify.identification"
    assert cl.report.__module__ == "continuumlab.report.notebook"
    for name in cl.__all__:
        assert getattr(cl, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = cl.nope


@pytest.mark.slow
def test_readme_python_example_runs_from_design_to_validated_controller(tmp_path, monkeypatch):
    code = readme_example()
    assert len(code.strip().splitlines()) <= 13  # "about ten lines"
    small = code.replace("step_deg = 10.0", "step_deg = 20.0")
    small = small.replace("closed_loop=result)", "closed_loop=result, figures=False)")
    assert small.count("20.0") == 1 and "figures=False" in small
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(small, "README.md", "exec"), ns)
    data, result = ns["data"], ns["result"]
    assert len(data) == 25 * 3  # the 5 x 5 grid, three repeats
    names = {s.name for s in result.scores}
    assert {"baseline", "poly2:direct", "poly2:GPR", "compact:GPR", "GPR", "Ridge"} <= names
    # a function identified from the data beats the paper's baseline on the held-out targets
    assert result.score("poly2:direct").rms_error_deg < result.score("baseline").rms_error_deg
    page = tmp_path / "results" / "report.html"
    assert page.is_file() and "poly2:GPR" in page.read_text(encoding="utf-8")
    for part in ("data.parquet", "benchmark/leaderboard.json", "identify", "closed_loop"):
        assert (tmp_path / "results" / part).exists()
