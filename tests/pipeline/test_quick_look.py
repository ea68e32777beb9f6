"""What ``run --quick`` shrinks is said in its results: the networks' capped epochs."""

from __future__ import annotations

import json

from continuumlab.pipeline.config import resolve


def test_quick_look_caps_the_networks_epochs_and_says_so(quick_run):
    cap = resolve(quick=True).get("benchmark", "max_epochs")
    assert cap is not None and resolve().get("benchmark", "max_epochs") is None
    folder = quick_run / "benchmark"
    board = json.loads((folder / "leaderboard.json").read_text(encoding="utf-8"))
    assert any(f"RNN: trained for at most {cap} epochs" in note for note in board["notes"])
    history = json.loads((folder / "histories.json").read_text(encoding="utf-8"))
    assert 1 <= len(history["RNN"]["epoch"]) <= cap


def test_quick_look_draws_pngs_without_their_svg_copies(quick_run):
    assert resolve(quick=True).get("report", "svg") is False and resolve().get("report", "svg")
    pngs = sorted(quick_run.rglob("figures/*.png"))
    assert len(pngs) > 10  # every stage's figures are there
    assert not list(quick_run.rglob("*.svg"))
    html = (quick_run / "report.html").read_text(encoding="utf-8")
    assert ".svg" not in html  # and the report links none that is missing
