"""The schema of ``continuumlab run``'s configuration: every section and key, declared once.

Each :class:`Setting` states its type, default, allowed values and help text;
:data:`SCHEMA` lists them in the paper's order of the stages and :data:`QUICK`
holds what ``--quick`` changes. :mod:`continuumlab.pipeline.config` derives the
validation, the commented default file and the resolved ``DIR/config.toml`` from it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from continuumlab.validation import SEED_MAX


def _presets() -> tuple[str, ...]:
    from continuumlab.robot.design import RobotDesign

    return tuple(RobotDesign.preset_names())


def _model_names() -> tuple[str, ...]:
    from continuumlab.models.zoo import MODEL_NAMES

    return tuple(MODEL_NAMES)


@dataclass(frozen=True)
class Setting:
    """One key of the configuration.

    Attributes
    ----------
    key : str
        Name in the TOML file.
    default : Any
        Value when nobody sets it; None means "not set" (the key is left out).
    help : str
        One line for the commented default file, with the unit.
    kind : {"int", "float", "str", "bool", "list[int]", "list[str]"}
    low, high : float, optional
        Inclusive range of a number (of each element of a list of numbers).
    choices : tuple of str or callable returning one, optional
        Allowed strings (of each element of a list of strings).
    results : bool
        Whether the value can change a stage's results (worker counts cannot,
        so changing them reuses finished stages).
    open_low : bool
        ``low`` itself is not allowed.
    example : Any
        Shown (commented out) in the default file for a key whose default is unset.
    """

    key: str
    default: Any
    help: str
    kind: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] | Callable[[], tuple[str, ...]] | None = None
    results: bool = True
    open_low: bool = False
    example: Any = None

    def allowed_choices(self) -> tuple[str, ...] | None:
        """The allowed strings, resolving a lazy list."""
        if self.choices is None or isinstance(self.choices, tuple):
            return self.choices
        return self.choices()

    def describe(self) -> str:
        """The allowed values in words, for error messages."""
        choices = self.allowed_choices()
        if choices is not None:
            one = "one of " + ", ".join(choices)
            return one if self.kind == "str" else "a list of names from " + ", ".join(choices)
        base = {
            "int": "an integer",
            "float": "a number",
            "str": "a string",
            "bool": "true or false",
        }
        if self.kind.startswith("list["):
            what = "a list of " + base[self.kind[5:-1]].replace("an ", "").replace("a ", "") + "s"
        else:
            what = base[self.kind]
        if self.low is not None or self.high is not None:
            lo = "" if self.low is None else f"{'>' if self.open_low else '>='} {_num(self.low)}"
            hi = "" if self.high is None else f"<= {_num(self.high)}"
            what += " " + " and ".join(p for p in (lo, hi) if p)
        return what


def _num(x: float) -> str:
    """A bound in words: whole numbers in full (2147483647, not 2.14748e+09)."""
    return str(int(x)) if float(x).is_integer() else f"{x:g}"


@dataclass(frozen=True)
class Section:
    """A ``[section]`` of the file: one stage's (or the whole run's) settings."""

    name: str
    help: str
    settings: tuple[Setting, ...]

    def setting(self, key: str) -> Setting | None:
        return next((s for s in self.settings if s.key == key), None)


def _s(key: str, default: Any, help: str, kind: str, **kw: Any) -> Setting:
    return Setting(key, default, help, kind, **kw)


#: Every section and key of the configuration, in the paper's order of the stages.
SCHEMA: tuple[Section, ...] = (
    Section(
        "run",
        "The whole run.",
        (
            _s(
                "seed",
                0,
                "seed of the noise, the split, the models and the search",
                "int",
                low=0,
                high=SEED_MAX,
            ),
            _s(
                "workers",
                2,
                "processes for collection and model fits (results do not depend on it)",
                "int",
                low=1,
                high=64,
                results=False,
            ),
            _s(
                "scheduler",
                "",
                "Dask: tcp://HOST:PORT of an existing scheduler, or 'local' for a LocalCluster "
                "of `workers` processes on 127.0.0.1; empty: local processes (results do not "
                "depend on it)",
                "str",
                results=False,
            ),
        ),
    ),
    Section(
        "robot",
        "The simulated robot (ignored with [data] path: your own measurements).",
        (
            _s("preset", "tensegrity-spine", "design preset", "str", choices=_presets),
            _s(
                "design_file",
                "",
                "JSON file of design parameters ('continuumlab design'); replaces preset",
                "str",
            ),
            _s(
                "segments",
                None,
                "number of segments N of the collected robot; default: the design's own",
                "int",
                low=1,
                high=8,
                example=4,
            ),
        ),
    ),
    Section(
        "sweep",
        "Stage 1: the paper's validation sweep of the baseline transfer function.",
        (
            _s("enabled", True, "run the sweep", "bool"),
            _s(
                "segments",
                [1, 2, 3, 4],
                "numbers of segments N to sweep",
                "list[int]",
                low=1,
                high=8,
            ),
            _s(
                "limit_deg",
                90.0,
                "targets from -limit to +limit [deg]",
                "float",
                low=0,
                high=180,
                open_low=True,
            ),
            _s(
                "step_deg",
                10.0,
                "target step [deg]; limit must be a multiple",
                "float",
                low=0,
                high=180,
                open_low=True,
            ),
            _s(
                "hold_s",
                1.5,
                "seconds each target is held (real dynamics)",
                "float",
                low=0.05,
                high=60,
            ),
        ),
    ),
    Section(
        "collect",
        "Stage 2: data collection on the simulated robot.",
        (
            _s(
                "design",
                "grid",
                "design of experiment",
                "str",
                choices=("grid", "sobol", "lhs", "trajectory"),
            ),
            _s(
                "step_deg",
                10.0,
                "grid step in yaw and pitch [deg] (grid, trajectory)",
                "float",
                low=0.1,
                high=180,
            ),
            _s(
                "limit_deg",
                90.0,
                "targets from -limit to +limit in yaw and pitch [deg]",
                "float",
                low=0,
                high=180,
                open_low=True,
            ),
            _s("samples", 256, "number of targets (sobol, lhs)", "int", low=4, high=100000),
            _s(
                "order",
                "serpentine",
                "path through the targets (trajectory)",
                "str",
                choices=("serpentine", "random"),
            ),
            _s(
                "repeats",
                5,
                "measurements per target (>= 2 gives the noise floor)",
                "int",
                low=1,
                high=100,
            ),
            _s(
                "angle_noise_deg",
                0.1,
                "motion-capture angle noise, std [deg]",
                "float",
                low=0,
                high=10,
            ),
            _s("length_noise_mm", 0.02, "encoder length noise, std [mm]", "float", low=0, high=10),
        ),
    ),
    Section(
        "data",
        "Your own measurements instead of the simulator: the simulator stages are skipped.",
        (
            _s("path", "", "CSV (or Parquet) of your measurements; empty: simulate", "str"),
            _s("inputs", ["alpha", "beta"], "input columns (tip angles [deg])", "list[str]"),
            _s("outputs", ["L1", "L2", "L3"], "output columns (tendon lengths [mm])", "list[str]"),
            _s(
                "drop_invalid",
                False,
                "drop bad CSV rows (and say how many) instead of failing",
                "bool",
            ),
            _s(
                "groups",
                "",
                "column whose equal values mark repeats of one target; empty: target_id, "
                "else found from the data",
                "str",
            ),
            _s(
                "order",
                "",
                "recording-order columns, comma-separated (e.g. trajectory,step), for the "
                "RNN's history; empty: trajectory/step/timestamp when present",
                "str",
            ),
            _s("input_units", "", "units of the input columns; empty: from their names", "str"),
            _s("output_units", "", "units of the output columns; empty: from their names", "str"),
        ),
    ),
    Section(
        "benchmark",
        "Stage 3: the learning models on held-out targets, against the noise floor.",
        (
            _s(
                "models",
                list(("RF", "GB", "Lasso", "Ridge", "SVR", "GPR", "BNN", "RNN")),
                "models to compare",
                "list[str]",
                choices=_model_names,
            ),
            _s("folds", 5, "cross-validation folds (by target)", "int", low=2, high=50),
            _s(
                "test_size",
                0.2,
                "share of the targets held out for testing",
                "float",
                low=0,
                high=0.9,
                open_low=True,
            ),
            _s(
                "on_leak",
                "group",
                "near-copies of test rows in training: join them and split again, refuse, or warn",
                "str",
                choices=("group", "refuse", "warn"),
            ),
            _s("tune", False, "search hyperparameters with Optuna first", "bool"),
            _s("trials", 20, "Optuna trials per model when tuning", "int", low=1, high=10000),
        ),
    ),
    Section(
        "identify",
        "Stage 4: polynomial transfer functions, direct and distilled from every model.",
        (
            _s("degree", 2, "degree of the paper-form polynomials in α, β", "int", low=1, high=8),
            _s("sparse", False, "select terms (orthogonal matching pursuit with CV)", "bool"),
            _s(
                "grid_step_deg",
                2.0,
                "step of the distillation grid [deg]",
                "float",
                low=0.5,
                high=30,
            ),
        ),
    ),
    Section(
        "closed_loop",
        "Stage 5: every controller back on the simulated robot, before and after.",
        (
            _s(
                "random_targets",
                100,
                "unseen random targets per draw over the reachable workspace, none near a "
                "training target (the sweeps are on-grid and shown, not scored)",
                "int",
                low=0,
                high=10000,
            ),
            _s(
                "draws",
                5,
                "independent draws of the unseen targets: the closed-loop RMS is their mean, "
                "with a 95 % interval",
                "int",
                low=1,
                high=100,
            ),
            _s("refine", 3, "closed-loop refinement rounds (0: none)", "int", low=0, high=20),
        ),
    ),
    Section(
        "variants",
        "A design sweep: the collection of stage 2 on every robot variant, a model fitted to each.",
        (
            _s(
                "vary",
                None,
                "design parameters to vary, as 'collect --vary': each 'name=v1,v2,...'; "
                "every combination is one robot; empty: no design sweep",
                "list[str]",
                example=["segments=2,3,4", "tendon_radius_mm=30,38.2"],
            ),
            _s(
                "models",
                ["GPR"],
                "models benchmarked on every variant (the best one's test MSE and its "
                "ratio to the variant's noise floor go into the summary)",
                "list[str]",
                choices=_model_names,
            ),
        ),
    ),
    Section(
        "report",
        "The animation and report.html.",
        (
            _s("animation", True, "GIF of the sweep: baseline and best model side by side", "bool"),
            _s(
                "surface_points",
                31,
                "grid points per axis of the 3D surfaces",
                "int",
                low=5,
                high=151,
            ),
        ),
    ),
)

#: What ``--quick`` changes: a 2-segment robot, a 9 x 9 grid measured 3 times, 2 folds.
QUICK: dict[str, dict[str, Any]] = {
    "robot": {"segments": 2},
    "sweep": {"segments": [1, 2], "step_deg": 30.0, "hold_s": 0.6},
    # N = 2 reaches about +-48 deg (24 deg bend limit per segment)
    "collect": {"step_deg": 10.0, "limit_deg": 40.0, "repeats": 3},
    "benchmark": {"folds": 2},
    "identify": {"grid_step_deg": 5.0},
    "closed_loop": {"random_targets": 20, "draws": 3, "refine": 0},
    "report": {"surface_points": 21},
}
