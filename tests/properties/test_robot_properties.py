"""Property tests (Hypothesis) of the robot's entry points: design loading, simulator and
controller inputs.

Each entry point either works correctly or raises the project's own error in one
line: never a traceback from NumPy, json or MuJoCo, never a hang, and never a pose
past a bend limit reported as converged. Example counts are fixed (``max_examples``)
so that the file's cost stays a few seconds.
"""

from __future__ import annotations

import json
import math
from dataclasses import fields

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from continuumlab.controllers import DecoupledTransferFunction
from continuumlab.errors import CommandError, DesignError
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.health import LIMIT_TOLERANCE_DEG
from continuumlab.robot.kinematics import tilt_deg
from continuumlab.robot.poses import Pose, Trajectory
from continuumlab.robot.simulator import Simulator

#: No example database on disk; deadlines off (MuJoCo's first calls are slow).
SETTINGS = {
    "deadline": None,
    "database": None,
    "suppress_health_check": [HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
}

PARAMETERS = [f.name for f in fields(RobotDesign)]
DEFAULT = RobotDesign.preset().to_dict()


def one_line(message: str) -> bool:
    return "\n" not in message and 0 < len(message) < 1000


# ---------------------------------------------------------------- design loading
def near_default(name: str) -> st.SearchStrategy[object]:
    """Plausible values of one parameter: a factor of 0.2 to 5 from the default's."""
    value = DEFAULT[name]
    if isinstance(value, bool):
        return st.booleans()
    if isinstance(value, int):
        return st.integers(1, 2 * value)
    if isinstance(value, str):
        return st.sampled_from(["upright", "horizontal", "hanging", "sideways"])
    if value is None:
        return st.none()
    if name == "tracker_rotation_deg":  # three small registration angles
        return st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3)
    if name == "tendons":  # a routing: a few tendons at any angle, radius and end segment
        tendon = st.fixed_dictionaries(
            {"angle_deg": st.floats(-180.0, 180.0)},
            optional={
                "radius_mm": st.floats(5.0, 40.0),
                "end_segment": st.integers(1, 4),
                "slack_mm": st.floats(0.0, 2.0),
                "spool_scale_mm_per_unit": st.floats(0.01, 10.0),
            },
        )
        return st.lists(tendon, min_size=2, max_size=6)
    floats = st.floats(0.2 * value, 5.0 * value)
    return floats | st.none() if name == "bend_limit_deg" else floats


hostile_values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**40), 10**40),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.lists(st.integers(0, 9), max_size=3),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)


@st.composite
def design_dicts(draw: st.DrawFn) -> dict[str, object]:
    names = draw(st.lists(st.sampled_from(PARAMETERS), max_size=5, unique=True))
    out: dict[str, object] = {}
    for name in names:
        plausible = near_default(name)
        out[name] = draw(st.one_of(plausible, plausible, plausible, hostile_values))
    if draw(st.integers(0, 9)) == 7:  # now and then a name that is no parameter
        out[draw(st.text(min_size=1, max_size=10))] = draw(hostile_values)
    return out


def check_design(design: RobotDesign) -> None:
    """A design that loaded is valid: JSON-safe, finite, round-trips, and simulable."""
    data = design.to_dict()
    text = json.dumps(data, allow_nan=False)  # ValueError on NaN/inf
    assert RobotDesign.from_dict(json.loads(text)) == design
    assert design.pretension_N < design.max_tension_N
    assert design.tendon_radius_mm <= design.disk_radius_mm


@settings(max_examples=300, **SETTINGS)
@given(data=design_dicts())
def test_design_from_dict_is_valid_or_a_design_error(data):
    try:
        design = RobotDesign.from_dict(data)
    except DesignError as exc:
        event("refused")
        assert one_line(str(exc)), str(exc)
        return
    event("loaded")
    check_design(design)


VALID_JSON = json.dumps(DEFAULT, indent=2)


@st.composite
def mutated_files(draw: st.DrawFn) -> bytes:
    """The default design's file with random edits, or a new dict, or any bytes."""
    kind = draw(st.sampled_from(["edit", "dict", "bytes"]))
    if kind == "bytes":
        return draw(st.binary(max_size=300))
    if kind == "dict":
        text = json.dumps(draw(design_dicts()), allow_nan=True)
    else:
        text = VALID_JSON
        for _ in range(draw(st.integers(1, 4))):
            i = draw(st.integers(0, len(text)))
            j = draw(st.integers(i, min(len(text), i + 8)))
            text = text[:i] + draw(st.text(max_size=6)) + text[j:]
    raw = text.encode("utf-8", errors="surrogatepass")
    if draw(st.booleans()):
        raw = b"\xef\xbb\xbf" + raw  # a BOM is accepted
    return raw


@settings(max_examples=300, **SETTINGS)
@given(raw=mutated_files())
def test_design_file_loads_or_is_a_design_error(tmp_path_factory, raw):
    path = tmp_path_factory.mktemp("design") / "robot.json"
    path.write_bytes(raw)
    try:
        design = RobotDesign.load(path)
    except DesignError as exc:
        event("refused")
        message = str(exc)
        assert message.startswith(str(path)) and one_line(message), message
        return
    event("loaded")
    check_design(design)


# ---------------------------------------------------------------- simulator inputs
@pytest.fixture(scope="module")
def sim() -> Simulator:
    return Simulator(RobotDesign.preset("tensegrity-spine", segments=1))


def check_pose(sim: Simulator, pose: Pose) -> None:
    """A returned pose is finite, and converged only within its bend cones."""
    assert isinstance(pose, Pose)
    assert math.isfinite(pose.alpha) and math.isfinite(pose.beta)
    assert np.isfinite(pose.qpos).all() and np.isfinite(pose.tensions_N).all()
    assert (pose.tensions_N >= -1e-9).all()  # tendons only pull
    excess = tilt_deg(pose.qpos).max() - sim.design.joint_limit_deg
    if pose.converged:
        assert excess <= LIMIT_TOLERANCE_DEG, excess


numeric_dtypes = st.sampled_from([np.float64, np.float32, np.int64, np.int8, np.uint16])
odd_dtypes = st.sampled_from([np.bool_, np.complex128, "U3", "S2", "datetime64[s]"])
command_arrays = st.one_of(
    st.lists(st.floats(-150, 150) | st.integers(-150, 150), min_size=3, max_size=3),
    hnp.arrays(numeric_dtypes, hnp.array_shapes(min_dims=0, max_dims=3, max_side=4)),
    hnp.arrays(odd_dtypes, st.just((3,))),
    st.lists(
        st.one_of(
            st.floats(-150, 150),
            st.integers(-150, 150),
            st.booleans(),
            st.text(max_size=3),
            st.none(),
            st.just(math.nan),
        ),
        max_size=4,
    ),
    st.text(max_size=5),
    st.none(),
)


@settings(max_examples=200, **SETTINGS)
@given(L=command_arrays)
def test_settle_returns_a_valid_pose_or_a_command_error(sim, L):
    try:
        pose = sim.settle(L)
    except CommandError as exc:
        event("refused")
        assert one_line(str(exc)), str(exc)
        return
    event("settled")
    check_pose(sim, pose)


@settings(max_examples=80, **SETTINGS)
@given(L=st.lists(st.floats(-120.0, 120.0), min_size=3, max_size=3))
def test_any_command_in_the_stroke_settles_within_the_limits(sim, L):
    # the whole actuator range, including commands that stretch the tendons slack or
    # fight each other: a finite pose, converged only inside the bend cones
    pose = sim.settle(L)
    check_pose(sim, pose)
    assert pose.converged or pose.at_bend_limit or pose.buckled, pose


@settings(max_examples=60, **SETTINGS)
@given(
    L=hnp.arrays(
        np.float64,
        st.tuples(st.integers(0, 3), st.sampled_from([3, 3, 3, 1, 4])),
        elements=st.floats(-130.0, 130.0) | st.floats(allow_nan=True, allow_infinity=True),
    )
)
def test_settle_many_agrees_with_settle_or_refuses(sim, L):
    try:
        poses = sim.settle_many(L)
    except CommandError as exc:
        event("refused")
        assert one_line(str(exc)), str(exc)
        assert L.shape[1] != 3 or not np.isfinite(L).all() or (np.abs(L) > 120).any()
        return
    event("settled")
    assert len(poses) == len(L)
    for i in range(len(L)):
        single = sim.settle(L[i])
        check_pose(sim, poses[i])
        assert poses[i].alpha == single.alpha and poses[i].converged == single.converged


option_values = st.one_of(
    st.floats(1e-15, 1e-3),  # in the tolerances' ranges
    st.integers(1, 300),  # in the counts' ranges
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**9), 10**9),
    st.booleans(),
    st.text(max_size=4),
    st.none(),
)


@settings(max_examples=80, **SETTINGS)
@given(
    option=st.sampled_from(["tol_rad", "tol_rad_per_s", "max_steps", "threads"]),
    value=option_values,
)
def test_simulator_options_are_in_range_or_a_command_error(option, value):
    design = RobotDesign.preset("ideal", segments=1)
    try:
        sim = Simulator(design, **{option: value})
    except CommandError as exc:
        event("refused")
        assert one_line(str(exc)) and str(exc).startswith(option), str(exc)
        return
    event("built")
    kept = getattr(sim, option)
    assert kept == value and type(kept) in (int, float)
    assert not isinstance(value, bool)


hold_values = st.one_of(
    st.floats(0.001, 0.05),  # valid ones are short
    st.lists(st.floats(0.001, 0.05), min_size=2, max_size=2),
    st.floats(max_value=0.05, allow_infinity=True),
    st.floats(min_value=3600.001, allow_infinity=True),
    st.just(math.nan),
    st.just(1e12),
    st.booleans(),
    st.text(max_size=3),
    st.lists(st.floats(0.001, 0.05), max_size=3),
)
rate_values = st.one_of(
    st.floats(1.0, 5000.0),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-5, 10**6),
    st.text(max_size=2),
)


@settings(max_examples=80, **SETTINGS)
@given(hold_s=hold_values, record_hz=rate_values)
def test_run_arguments_are_valid_or_a_command_error(sim, hold_s, record_hz):
    commands = [[-1.0, 0.5, 0.5], [0.0, 0.0, 0.0]]
    try:
        traj = sim.run(commands, hold_s=hold_s, record_hz=record_hz)
    except CommandError as exc:
        event("refused")
        assert one_line(str(exc)), str(exc)
        return
    event("ran")
    assert isinstance(traj, Trajectory) and len(traj.end_poses) == 2
    holds = np.broadcast_to(np.asarray(hold_s, dtype=float), (2,))
    # each hold is a whole number of steps (at least one): within a step of its time
    assert (np.diff(traj.t) > 0).all() and traj.t[-1] <= holds.sum() + 2 * sim.timestep_s
    for pose in traj.end_poses:
        check_pose(sim, pose)


# ---------------------------------------------------------------- the controller
target_inputs = st.one_of(
    hnp.arrays(np.float64, st.sampled_from([(2,), (1, 2), (5, 2)]), elements=st.floats(-1e6, 1e6)),
    hnp.arrays(numeric_dtypes, hnp.array_shapes(min_dims=0, max_dims=3, max_side=4)),
    hnp.arrays(odd_dtypes, st.just((2,))),
    st.lists(st.one_of(st.floats(), st.booleans(), st.text(max_size=2), st.none()), max_size=3),
    st.text(max_size=4),
)


@settings(max_examples=200, **SETTINGS)
@given(targets=target_inputs)
def test_baseline_controller_maps_targets_or_refuses(targets):
    ctrl = DecoupledTransferFunction()
    try:
        L = ctrl(targets)
    except CommandError as exc:
        event("refused")
        assert one_line(str(exc)), str(exc)
        return
    event("mapped")
    arr = np.asarray(targets, dtype=float).reshape(-1, 2)
    assert L.shape == ((3,) if np.ndim(targets) == 1 else (len(arr), 3))
    L = L.reshape(-1, 3)
    assert np.isfinite(L).all() or not np.isfinite(arr).all()
    # the paper's law: L1 = α/1.5, L2 − L3 = 2β/1.732, and the three sum to zero
    # (the constant-curvature law: pulled-in length equals let-out length)
    scale = 1.0 + np.abs(arr).max(initial=0.0)
    assert np.allclose(L[:, 0], arr[:, 0] / 1.5, rtol=1e-12, atol=1e-12 * scale)
    assert np.allclose(L[:, 1] - L[:, 2], 2 * arr[:, 1] / 1.732, rtol=1e-9, atol=1e-9 * scale)
    assert np.allclose(L.sum(axis=1), 0.0, atol=1e-9 * scale)
