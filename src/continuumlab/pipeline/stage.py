"""A stage of ``continuumlab run``: what it reads, what it hands back, and small writers.

A :class:`Stage` is a name (also its folder in the results), the configuration
sections it reads, the earlier stages whose files it reads, and a function
``run(ctx) -> StageOutput``; the list of them is
:func:`continuumlab.pipeline.stages.default_stages`.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from continuumlab.io import atomic_path, json_default
from continuumlab.pipeline.config import RunConfig


@dataclass
class StageOutput:
    """What a stage hands back to the runner.

    Attributes
    ----------
    files : list of Path
        Every file it wrote (hashed into the stage's manifest; a rerun reuses the
        stage only while each is the same regular file with the same SHA-256).
    headline : dict of str to str
        A few figures for the end summary and the report ("best": "GPR").
    """

    files: list[Path]
    headline: dict[str, str] = field(default_factory=dict)


@dataclass
class StageContext:
    """What a running stage may use.

    Attributes
    ----------
    config : RunConfig
    out : Path
        The results folder DIR.
    progress : callable
        ``progress(done, total, text)``: move the stage's line of the run's progress display.
    """

    config: RunConfig
    out: Path
    progress: Callable[[float, float, str], None] = lambda done, total, text: None

    def design(self, *, collected: bool = True) -> Any:
        """The robot of the run; with ``collected`` its N replaced by ``[robot] segments``.

        A calibrated run (:func:`calibrated`) simulates the design the calibrate
        stage fitted to the measurements (``DIR/calibrate/design.json``), as it is.
        """
        from continuumlab.robot.design import RobotDesign

        if calibrated(self.config):
            return RobotDesign.load(self.out / CALIBRATED_DESIGN)
        robot = self.config["robot"]
        path = robot["design_file"]
        design = RobotDesign.load(path) if path else RobotDesign.preset(robot["preset"])
        if collected and robot["segments"] is not None:
            design = design.replace(segments=robot["segments"])
        return design


#: The calibrate stage's design, relative to DIR.
CALIBRATED_DESIGN = "calibrate/design.json"


def calibrated(config: RunConfig) -> bool:
    """Whether the run calibrates the design to its measurements first ([data] path and
    [calibrate] enabled): its simulated stages that can (``Stage.on_calibrated``) then run."""
    return bool(config.measured and config.get("calibrate", "enabled"))


@dataclass(frozen=True)
class Stage:
    """One step of the run.

    Attributes
    ----------
    name : str
        Identifier, and the folder (or file stem) of its results in DIR.
    title : str
        What the progress display and the summary call it.
    sections : tuple of str
        Configuration sections whose (result-changing) values key the stage;
        ``"run"`` for a stage that draws random numbers (its key then holds the seed).
    needs : tuple of str
        Earlier stages it reads; their keys enter this stage's key.
    outputs : tuple of str
        Paths relative to DIR that the stage owns: removed before it runs.
    run : callable
        ``run(ctx: StageContext) -> StageOutput``.
    simulated : bool
        Needs the simulator: skipped when the run learns from measured data.
    enabled : callable
        ``enabled(config) -> str``: empty to run, else why the stage is skipped.
    estimate_s : callable
        ``estimate_s(config) -> float``: rough seconds on 2 cores, for the ETA.
    input_files : callable
        ``input_files(config) -> list of Path``: files outside DIR whose bytes
        key the stage (a user's CSV, a design file).
    on_calibrated : bool
        A ``simulated`` stage that runs with measured data too when the run is
        calibrated (:func:`calibrated`), on the calibrated design.
    check : callable
        ``check(config)``: raise the project's error for settings that the
        schema cannot judge alone (e.g. design parameters to vary); called for
        every stage that will run, before the first one starts.
    """

    name: str
    title: str
    sections: tuple[str, ...]
    needs: tuple[str, ...]
    outputs: tuple[str, ...]
    run: Callable[[StageContext], StageOutput]
    simulated: bool = False
    enabled: Callable[[RunConfig], str] = lambda config: ""
    estimate_s: Callable[[RunConfig], float] = lambda config: 5.0
    input_files: Callable[[RunConfig], list[Path]] = lambda config: []
    check: Callable[[RunConfig], None] = lambda config: None
    on_calibrated: bool = False


def write_csv(frame: Any, path: Path) -> Path:
    """``frame`` as CSV at ``path``, atomically (6 significant digits)."""
    with atomic_path(path) as tmp:
        frame.to_csv(tmp, index=False, float_format="%.6g")
    return path


def write_json(obj: Any, path: Path) -> Path:
    """``obj`` as indented JSON at ``path``, atomically (numpy values as plain numbers)."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(obj, indent=2, default=json_default) + "\n", encoding="utf-8")
    return path


def fitted_models(out: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """The leaderboard (as JSON) and every saved final fit, in its order."""
    from continuumlab.collection.prior import add_prior, recorded_prior
    from continuumlab.evaluate.leaderboard import Leaderboard
    from continuumlab.models.zoo import load_model_once

    # Read through the leaderboard's own loader (its schema is checked there).
    board = Leaderboard.load(out / "benchmark")
    # the same fits the identify and closed-loop stages read: loaded once per run;
    # residual models (a [benchmark] prior, recorded in prior.json) get their prior back
    folder, prior = out / "benchmark" / "models", recorded_prior(out / "benchmark")
    if prior is None:
        return board.to_json_dict(), {n: load_model_once(folder / n) for n in board.models}
    names = [n for n in board.models if n != f"prior:{prior.name}"]
    return board.to_json_dict(), add_prior({n: load_model_once(folder / n) for n in names}, prior)


def target_design(config: RunConfig) -> Any:
    """The design of experiment of ``[collect]`` (targets in deg), seeded by ``[run] seed``."""
    from continuumlab.collection.designs import target_design

    cfg = config["collect"]
    return target_design(
        cfg["design"],
        step_deg=cfg["step_deg"],
        limit_deg=cfg["limit_deg"],
        samples=cfg["samples"],
        order=cfg["order"],
        seed=config.get("run", "seed"),
        budget=cfg["budget"],
        batch=cfg["batch"],
        initial=cfg["initial"],
    )


def collection_noise(config: RunConfig) -> Any:
    """The measurement noise of ``[collect]``: motion-capture angles, encoder lengths."""
    from continuumlab.collection.noise import Noise

    cfg = config["collect"]
    return Noise(angle_deg=cfg["angle_noise_deg"], length_mm=cfg["length_noise_mm"])
