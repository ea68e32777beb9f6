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
