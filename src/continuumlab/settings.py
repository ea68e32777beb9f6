"""Every setting of continuumlab, declared once: type, default, range, choices, unit, help.

Each stage's settings are one pydantic model (:class:`BenchmarkSection`, …) and the
whole run's are :class:`RunSettings`. Everything else is derived from these
declarations, so it cannot drift apart:

- the Python functions' defaults (``benchmark(folds=DEFAULTS.benchmark.folds)``),
- the command-line options (:mod:`continuumlab.cli.options`: help with the unit,
  range and choices; ``Literal`` choices shown in ``--help``),
- the configuration file's keys, validation and commented default
  (:mod:`continuumlab.pipeline.config`).

A field's ``description`` is its one-line help, with the unit in brackets; its
``json_schema_extra`` may say ``results=False`` (the value cannot change a stage's
results, so changing it reuses finished stages) and give an ``example`` for a key
that is unset by default. Values are strict: ``"5"`` is not a number and ``1`` is not
``true``; a whole float (``5.0``) is an integer, an integer is a number, and names
are matched without regard to case.

Examples
--------
>>> DEFAULTS.benchmark.folds
5
>>> BenchmarkSection(folds=3, models=["gpr"]).models
['GPR']
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal, get_args

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    model_validator,
)
from pydantic_core import PydanticCustomError

from continuumlab.validation import SEED_MAX

#: What the benchmark does with near-copies of test rows in training.
LeakAction = Literal["group", "refuse", "warn"]
#: What a model learns: commands from poses (the controller) or poses from commands.
Direction = Literal["inverse", "forward"]
#: Designs of experiment of :mod:`continuumlab.collection.designs`.
DesignName = Literal["grid", "sobol", "lhs", "trajectory", "adaptive"]
#: Paths through a trajectory design's targets.
PathOrder = Literal["serpentine", "random"]
#: The eight built-in learning models (:mod:`continuumlab.models.zoo` registers them
#: under these names, in this order).
ModelName = Literal["RF", "GB", "Lasso", "Ridge", "SVR", "GPR", "BNN", "RNN"]
#: Robot design presets (:meth:`continuumlab.robot.design.RobotDesign.preset`).
Preset = Literal["tensegrity-spine", "tensegrity-spine-friction", "ideal"]

LEAK_ACTIONS: tuple[str, ...] = get_args(LeakAction)
DIRECTIONS: tuple[str, ...] = get_args(Direction)
DESIGN_NAMES: tuple[str, ...] = get_args(DesignName)
PATH_ORDERS: tuple[str, ...] = get_args(PathOrder)
MODEL_NAMES: tuple[ModelName, ...] = get_args(ModelName)
PRESETS: tuple[str, ...] = get_args(Preset)

#: Most steps of the sweep from -limit_deg to +limit_deg (0.1 deg at the full +-90 deg).
MAX_SWEEP_STEPS = 1800


def _whole(value: Any) -> Any:
    """A whole float (``5.0``, as some editors write) as the integer it is."""
    if isinstance(value, float) and math.isfinite(value) and value.is_integer():
        return int(value)
    return value


def _any_case(choices: tuple[str, ...]) -> BeforeValidator:
    """Names matched without regard to case: ``"gpr"`` is ``"GPR"``."""
    canonical = {c.lower(): c for c in choices}

    def canon(value: Any) -> Any:
        return canonical.get(value.lower(), value) if isinstance(value, str) else value

    return BeforeValidator(canon)


def _distinct(values: list[Any]) -> list[Any]:
    if len(set(map(str, values))) != len(values):
        raise PydanticCustomError("twice", "names a value twice")
    return values


#: An integer; a whole float is accepted.
Int = Annotated[int, BeforeValidator(_whole)]
#: A finite number; an integer is accepted (and stored as a float).
Float = Annotated[float, Field(allow_inf_nan=False)]


#: Each a non-empty list of distinct items (``_Distinct`` after the list's own rules).
_Distinct = AfterValidator(_distinct)
_NonEmpty = Field(min_length=1)

PresetChoice = Annotated[Preset, _any_case(PRESETS)]
DesignChoice = Annotated[DesignName, _any_case(DESIGN_NAMES)]
OrderChoice = Annotated[PathOrder, _any_case(PATH_ORDERS)]
LeakChoice = Annotated[LeakAction, _any_case(LEAK_ACTIONS)]
ModelChoice = Annotated[ModelName, _any_case(MODEL_NAMES)]
ModelList = Annotated[list[ModelChoice], _NonEmpty, _Distinct]
NameList = Annotated[list[str], _NonEmpty, _Distinct]
SegmentCount = Annotated[Int, Field(ge=1, le=8)]


class SettingsSection(BaseModel):
    """One ``[section]`` of the configuration: one stage's (or the whole run's) settings."""

    model_config = ConfigDict(strict=True, extra="forbid", validate_default=False)


class RunSection(SettingsSection):
    """The whole run."""

    seed: Annotated[Int, Field(ge=0, le=SEED_MAX)] = Field(
        0, description="seed of the noise, the split, the models and the search"
    )
    workers: Annotated[Int, Field(ge=1, le=64)] = Field(
        2,
        description="processes for collection and model fits (results do not depend on it)",
        json_schema_extra={"results": False},
    )
    scheduler: str = Field(
        "",
        description="Dask: tcp://HOST:PORT of an existing scheduler, or 'local' for a "
        "LocalCluster of `workers` processes on 127.0.0.1; empty: local processes (results "
        "do not depend on it)",
        json_schema_extra={"results": False},
    )


class RobotSection(SettingsSection):
    """The simulated robot (ignored with [data] path: your own measurements)."""

    preset: PresetChoice = Field("tensegrity-spine", description="design preset")
    design_file: str = Field(
        "", description="JSON file of design parameters ('continuumlab design'); replaces preset"
    )
    segments: SegmentCount | None = Field(
        None,
        description="number of segments N of the collected robot; default: the design's own",
        json_schema_extra={"example": 4},
    )


class SweepSection(SettingsSection):
    """Stage 1: the paper's validation sweep of the baseline transfer function."""

    enabled: bool = Field(True, description="run the sweep")
    segments: Annotated[list[SegmentCount], _NonEmpty, _Distinct] = Field(
        [1, 2, 3, 4], description="numbers of segments N to sweep"
    )
    limit_deg: Annotated[Float, Field(gt=0, le=180)] = Field(
        90.0, description="targets from -limit to +limit [deg]"
    )
    step_deg: Annotated[Float, Field(gt=0, le=180)] = Field(
        10.0, description="target step [deg]; limit must be a multiple"
    )
    hold_s: Annotated[Float, Field(ge=0.05, le=60)] = Field(
        1.5, description="seconds each target is held (real dynamics) [s]"
    )

    @model_validator(mode="after")
    def _whole_number_of_steps(self) -> SweepSection:
        steps = 2 * self.limit_deg / self.step_deg
        if not steps <= MAX_SWEEP_STEPS:  # also inf, from a step of 1e-320
            raise PydanticCustomError(
                "together",
                "step_deg ({step}) is too fine for limit_deg ({limit}): at most {most} steps "
                "from -limit to +limit",
                {
                    "step": _num(self.step_deg),
                    "limit": _num(self.limit_deg),
                    "most": MAX_SWEEP_STEPS,
                },
            )
        if not math.isclose(round(steps) * self.step_deg, 2 * self.limit_deg):
            raise PydanticCustomError(
                "together",
                "limit_deg ({limit}) must be a multiple of step_deg ({step})",
                {"step": _num(self.step_deg), "limit": _num(self.limit_deg)},
            )
        return self


class CollectSection(SettingsSection):
    """Stage 2: data collection on the simulated robot."""

    design: DesignChoice = Field("grid", description="design of experiment")
    step_deg: Annotated[Float, Field(ge=0.1, le=180)] = Field(
        10.0, description="grid step in yaw and pitch [deg] (grid, trajectory)"
    )
    limit_deg: Annotated[Float, Field(gt=0, le=180)] = Field(
        90.0, description="targets from -limit to +limit in yaw and pitch [deg]"
    )
    samples: Annotated[Int, Field(ge=4, le=100000)] = Field(
        256, description="number of targets (sobol, lhs)"
    )
    budget: Annotated[Int, Field(ge=2, le=100000)] = Field(
        100, description="targets measured in all (adaptive)"
    )
    batch: Annotated[Int, Field(ge=1, le=10000)] = Field(
        8, description="targets chosen per round after the first (adaptive)"
    )
    initial: Annotated[Int, Field(ge=2, le=100000)] = Field(
        16, description="space-filling Sobol targets of round 0 (adaptive)"
    )
    candidates: Annotated[Int, Field(ge=2, le=1000000)] = Field(
        2048, description="Sobol points of the box the adaptive sampler chooses among"
    )
    order: OrderChoice = Field("serpentine", description="path through the targets (trajectory)")
    repeats: Annotated[Int, Field(ge=1, le=100)] = Field(
        5, description="measurements per target (>= 2 gives the noise floor)"
    )
    angle_noise_deg: Annotated[Float, Field(ge=0, le=10)] = Field(
        0.1, description="motion-capture angle noise, std [deg]"
    )
    length_noise_mm: Annotated[Float, Field(ge=0, le=10)] = Field(
        0.02, description="encoder length noise, std [mm]"
    )


class DataSection(SettingsSection):
    """Your own measurements instead of the simulator: the simulator stages are skipped."""

    path: str = Field("", description="CSV (or Parquet) of your measurements; empty: simulate")
    inputs: NameList = Field(["alpha", "beta"], description="input columns (tip angles [deg])")
    outputs: NameList = Field(
        ["L1", "L2", "L3"], description="output columns (tendon lengths [mm])"
    )
    drop_invalid: bool = Field(
        False, description="drop bad CSV rows (and say how many) instead of failing"
    )
    groups: str = Field(
        "",
        description="column whose equal values mark repeats of one target; empty: target_id, "
        "else found from the data",
    )
    order: str = Field(
        "",
        description="recording-order columns, comma-separated (e.g. trajectory,step), for the "
        "RNN's history; empty: trajectory/step/timestamp when present",
    )
    input_units: str = Field("", description="units of the input columns; empty: from their names")
    output_units: str = Field(
        "", description="units of the output columns; empty: from their names"
    )

    @model_validator(mode="after")
    def _columns_apart(self) -> DataSection:
        if set(self.inputs) & set(self.outputs):
            raise PydanticCustomError("together", "inputs and outputs share a column")
        return self


class BenchmarkSection(SettingsSection):
    """Stage 3: the learning models on held-out targets, against the noise floor."""

    models: ModelList = Field(list(MODEL_NAMES), description="models to compare")
    folds: Annotated[Int, Field(ge=2, le=50)] = Field(
        5, description="cross-validation folds (by target)"
    )
    test_size: Annotated[Float, Field(gt=0, le=0.9)] = Field(
        0.2, description="share of the targets held out for testing"
    )
    on_leak: LeakChoice = Field(
        "group",
        description="near-copies of test rows in training: join them and split again, refuse, "
        "or warn",
    )
    tune: bool = Field(False, description="search hyperparameters with Optuna first")
    trials: Annotated[Int, Field(ge=1, le=10000)] = Field(
        20, description="Optuna trials per model when tuning"
    )
    max_epochs: Annotated[Int, Field(ge=1, le=100000)] | None = Field(
        None,
        description="most training epochs of the networks (BNN, RNN; the leaderboard notes "
        "it); empty: their own defaults",
        json_schema_extra={"example": 150},
    )
    prior: str = Field(
        "",
        description="physics prior: a design preset or design JSON file; every model learns "
        "the residual from its inverse solve, the prior alone ranked as 'prior:<name>' "
        "(empty: none; not with tune)",
    )


class IdentifySection(SettingsSection):
    """Stage 4: polynomial transfer functions, direct and distilled from every model."""

    degree: Annotated[Int, Field(ge=1, le=8)] = Field(
        2, description="degree of the paper-form polynomials in α, β"
    )
    sparse: bool = Field(False, description="select terms (orthogonal matching pursuit with CV)")
    grid_step_deg: Annotated[Float, Field(ge=0.5, le=30)] = Field(
        2.0, description="step of the distillation grid [deg]"
    )


class ClosedLoopSection(SettingsSection):
    """Stage 5: every controller back on the simulated robot, before and after."""

    random_targets: Annotated[Int, Field(ge=0, le=10000)] = Field(
        100,
        description="unseen random targets per draw over the reachable workspace, none near a "
        "training target (the sweeps are on-grid and shown, not scored)",
    )
    draws: Annotated[Int, Field(ge=1, le=100)] = Field(
        5,
        description="independent draws of the unseen targets: the closed-loop RMS is their "
        "mean, with a 95 % interval",
    )
    refine: Annotated[Int, Field(ge=0, le=20)] = Field(
        3, description="closed-loop refinement rounds (0: none)"
    )


class VariantsSection(SettingsSection):
    """A design sweep: the collection of stage 2 on every robot variant, a model fitted to each."""

    vary: NameList | None = Field(
        None,
        description="design parameters to vary, as 'collect --vary': each 'name=v1,v2,...'; "
        "every combination is one robot; empty: no design sweep",
        json_schema_extra={"example": ["segments=2,3,4", "tendon_radius_mm=30,38.2"]},
    )
    models: ModelList = Field(
        ["GPR"],
        description="models benchmarked on every variant (the best one's test MSE and its "
        "ratio to the variant's noise floor go into the summary)",
    )


class CalibrateSection(SettingsSection):
    """Fitting the robot's design to the measurements (``calibrate``, ``run --calibrate``)."""

    enabled: bool = Field(
        False,
        description="with [data] path: calibrate the design to the data first and run the "
        "simulated stages on the calibrated robot",
    )
    params: NameList | None = Field(
        None,
        description="design parameters to fit, as paths into the design (bending_stiffness_Nm2, "
        "tendons.2.slack_mm, tracker_rotation_deg.1); empty: bending stiffness, pretension, "
        "tendon radius, friction with ordered data, the tracker's rotation and the spool scales "
        "of a drive in motor units",
        json_schema_extra={"example": ["bending_stiffness_Nm2", "pretension_N"]},
    )
    holdout_fraction: Annotated[Float, Field(ge=0, le=0.9)] = Field(
        0.2,
        description="share of the targets held out to test the calibrated design (split by "
        "target as the benchmark splits; 0: none)",
    )
    starts: Annotated[Int, Field(ge=0, le=64)] = Field(
        4, description="Latin-hypercube start points scored besides the start design"
    )
    refine: Annotated[Int, Field(ge=1, le=16)] = Field(
        2, description="best start points refined by least squares"
    )


class ReportSection(SettingsSection):
    """The animation and report.html."""

    animation: bool = Field(
        True, description="GIF of the sweep: baseline and best model side by side"
    )
    surface_points: Annotated[Int, Field(ge=5, le=151)] = Field(
        31, description="grid points per axis of the 3D surfaces"
    )
    svg: bool = Field(
        True,
        description="every figure also as SVG beside its PNG (to print and edit); --quick: "
        "PNG only (stages already finished keep their files)",
    )


class RunSettings(BaseModel):
    """Every section, in the paper's order of the stages: the whole configuration."""

    model_config = ConfigDict(strict=True, extra="forbid")

    run: RunSection = Field(default_factory=lambda: RunSection())
    robot: RobotSection = Field(default_factory=lambda: RobotSection())
    sweep: SweepSection = Field(default_factory=lambda: SweepSection())
    collect: CollectSection = Field(default_factory=lambda: CollectSection())
    data: DataSection = Field(default_factory=lambda: DataSection())
    benchmark: BenchmarkSection = Field(default_factory=lambda: BenchmarkSection())
    identify: IdentifySection = Field(default_factory=lambda: IdentifySection())
    closed_loop: ClosedLoopSection = Field(default_factory=lambda: ClosedLoopSection())
    variants: VariantsSection = Field(default_factory=lambda: VariantsSection())
    calibrate: CalibrateSection = Field(default_factory=lambda: CalibrateSection())
    report: ReportSection = Field(default_factory=lambda: ReportSection())


#: Each section's model by its name in the file, in the file's order.
SECTIONS: dict[str, type[SettingsSection]] = {
    name: field.annotation  # type: ignore[misc]
    for name, field in RunSettings.model_fields.items()
}

#: The defaults of every setting: ``DEFAULTS.benchmark.folds``.
DEFAULTS = RunSettings()


def _num(x: float) -> str:
    """A number in words: whole numbers in full (2147483647, not 2.14748e+09)."""
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e16 else f"{x:g}"
