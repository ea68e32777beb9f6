"""Collection: exact inverse on a robot with a known inverse, repeats, noise, resume, parallel."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from continuumlab.collection.collect import (
    BASELINE,
    collect,
    collect_forward,
    solve_targets,
)
from continuumlab.collection.designs import ForwardDesign, GridDesign, SobolDesign, TrajectoryDesign
from continuumlab.collection.noise import Noise
from continuumlab.errors import ContinuumLabError, DatasetError
from doubles import AffineRobot

GAIN = [[0.82, 0.12], [-0.07, 0.91]]  # cross-coupled and weaker than the baseline assumes
OFFSET = [-4.0, 1.5]  # a droop at zero command
LIMIT = 75.0  # no grid point of step 10 lies exactly on it


def _robot(**kw):
    return AffineRobot(gain=GAIN, offset_deg=OFFSET, limit_deg=LIMIT, **kw)


def test_baseline_matrix_is_the_papers_transfer_function():
    a, b = 30.0, -12.0
    L = BASELINE @ [a, b]
    np.testing.assert_allclose(L, [a / 1.5, b / 1.732 - a / 3, -b / 1.732 - a / 3], rtol=1e-14)
    np.testing.assert_allclose(BASELINE.sum(axis=0), 0, atol=1e-15)  # the sum-zero plane


def test_inverse_solve_recovers_the_known_inverse_exactly():
    robot = _robot()
    t = GridDesign(step_deg=10).targets()
    inside = np.hypot(*t.T) < LIMIT - 1
    sol = solve_targets(robot, t[inside], tol_deg=1e-9, max_iter=20)
    assert sol.reachable.all()
    np.testing.assert_allclose(sol.commands, robot.inverse(t[inside]), atol=1e-8)
    np.testing.assert_allclose(sol.L.sum(axis=1), 0, atol=1e-9)  # the sum-zero plane
    # few settles per target: Broyden from the baseline's Jacobian
    assert sol.settles.mean() < 8


def test_unreachable_targets_are_flagged_not_fitted():
    robot = _robot()
    t = GridDesign(step_deg=10).targets()
    ds = collect(robot, GridDesign(step_deg=10), repeats=2, noise=Noise(0, 0), progress=False)
    by_target = ds.frame.groupby("target_id")["reachable"].all().to_numpy()
    outside = np.hypot(*t.T) > LIMIT
    assert np.array_equal(~by_target, outside)
    assert len(ds.meta["unreachable_targets"]) == outside.sum()
    # their rows record where the robot went: the edge of its workspace, not the target
    f = ds.frame[~ds.frame["reachable"]]
    np.testing.assert_allclose(np.hypot(f["alpha"], f["beta"]), LIMIT, rtol=1e-9)
    assert len(ds.usable()) == 2 * (~outside).sum()


def test_repeats_share_a_target_id_and_follow_the_paths():
    ds = collect(_robot(), SobolDesign(n=32, seed=2), repeats=4, progress=False)
    f = ds.frame
    assert len(f) == 32 * 4
    for _, g in f.groupby("target_id"):
        assert sorted(g["repeat"]) == [0, 1, 2, 3]
        assert g["target_alpha"].nunique() == 1 and g["target_beta"].nunique() == 1
    assert ds.has_order and np.array_equal(f["trajectory"], f["repeat"])
    assert ds.meta["doe"]["kind"] == "sobol" and ds.meta["repeats"] == 4


def test_noise_spread_in_the_data_is_what_was_asked():
    sigma_a, sigma_L = 0.3, 0.05
    robot = _robot()
    ds = collect(
        robot,
        GridDesign(step_deg=10),
        repeats=5,
        noise=Noise(sigma_a, sigma_L),
        progress=False,
        tol_deg=1e-9,
    ).usable()
    f = ds.frame
    t = f[["target_alpha", "target_beta"]].to_numpy()
    # reached angles equal the targets (tol 1e-9), lengths the known inverse: the rest is noise
    da = f[["alpha", "beta"]].to_numpy() - t
    dL = f[["L1", "L2", "L3"]].to_numpy() - robot.inverse(t) @ BASELINE.T
    n = len(f)  # 313 targets x 5: relative standard error of the std about 1.3 %
    np.testing.assert_allclose(np.sqrt((da**2).sum(axis=0) / n), sigma_a, rtol=0.06)
    np.testing.assert_allclose(np.sqrt((dL**2).sum(axis=0) / n), sigma_L, rtol=0.06)


def test_same_seed_same_bytes_other_seed_other_noise():
    a = collect(_robot(), GridDesign(step_deg=30), repeats=3, seed=5, progress=False)
    b = collect(_robot(), GridDesign(step_deg=30), repeats=3, seed=5, progress=False)
    c = collect(_robot(), GridDesign(step_deg=30), repeats=3, seed=6, progress=False)
    pd.testing.assert_frame_equal(a.frame, b.frame, check_exact=True)
    assert not np.array_equal(a.X, c.X)
    np.testing.assert_allclose(a.X, c.X, atol=1.0)  # noise only


def test_friction_makes_repeats_differ_and_each_still_reaches():
    robot = _robot(friction_deg=1.5)
    design = TrajectoryDesign(step_deg=20, alpha_range_deg=(-40, 40), beta_range_deg=(-40, 40))
    ds = collect(robot, design, repeats=2, noise=Noise(0, 0), progress=False, tol_deg=1e-6)
    assert ds.meta["approach"] == "path"
    f = ds.frame
    assert f["reachable"].all()
    np.testing.assert_allclose(f["alpha"], f["target_alpha"], atol=1e-6)
    spread = f.groupby("target_id")[["L1", "L2", "L3"]].std().to_numpy()
    # serpentine there and back: the same target approached from two sides needs other lengths
    assert np.median(np.abs(spread)) > 0.05
    rest = collect(robot, design, repeats=2, noise=Noise(0, 0), progress=False, approach="rest")
    assert rest.frame.groupby("target_id")["L1"].std().max() == 0.0


def test_interrupted_collection_resumes_to_exactly_the_same_rows(tmp_path):
    design, kw = GridDesign(step_deg=10), dict(repeats=3, seed=9, progress=False)
    full = collect(_robot(), design, **kw)

    def interrupt(settled):
        if settled > 64 * 5:  # during the second chunk of targets
            raise KeyboardInterrupt

    ckpt = tmp_path / "ckpt"
    with pytest.raises(KeyboardInterrupt):
        collect(_robot(on_settle=interrupt), design, checkpoint=ckpt, **kw)
    saved = sorted(p.name for p in ckpt.glob("[!.]*.npz"))
    assert saved and not any(n.startswith("rows-") for n in saved)  # stopped while solving
    assert not list(ckpt.glob(".*"))  # no half-written temporary files left
    again = _robot()
    resumed = collect(again, design, checkpoint=ckpt, **kw)
    pd.testing.assert_frame_equal(resumed.frame, full.frame, check_exact=True)
    first = _robot()
    collect(first, design, **kw)
    assert again.settled < first.settled  # the finished chunks were not solved again

    # a finished checkpoint: rerunning does no work at all
    third = _robot()
    collect(third, design, checkpoint=ckpt, **kw)
    assert third.settled == 0


def test_checkpoint_of_another_collection_is_refused(tmp_path):
    ckpt = tmp_path / "ckpt"
    collect(_robot(), GridDesign(step_deg=45), repeats=2, checkpoint=ckpt, progress=False)
    with pytest.raises(DatasetError, match="different collection"):
        collect(_robot(), GridDesign(step_deg=45), repeats=3, checkpoint=ckpt, progress=False)


def test_parallel_equals_serial():
    robot = _robot(friction_deg=0.5)
    design = TrajectoryDesign(step_deg=15, order="random", seed=3)  # 169 targets: 3 chunks
    kw = dict(repeats=2, seed=1, progress=False)
    serial = collect(robot, design, workers=1, **kw)
    par = collect(robot, design, workers=2, **kw)
    pd.testing.assert_frame_equal(par.frame, serial.frame, check_exact=True)


def test_forward_collection_measures_where_the_commands_go():
    robot = _robot()
    design = ForwardDesign(n=70, max_mm=40, seed=1)
    ds = collect_forward(robot, design, repeats=2, noise=Noise(0, 0.0), progress=False)
    assert len(ds) == 140 and ds.has_order
    np.testing.assert_allclose(ds.X, robot.forward_angles(ds.Y))
    np.testing.assert_array_equal(ds.Y[:70], design.commands())
    np.testing.assert_array_equal(ds.Y[70:], design.commands()[::-1])


def test_bad_arguments():
    with pytest.raises(ContinuumLabError, match="repeats"):
        collect(_robot(), repeats=0, progress=False)
    with pytest.raises(ContinuumLabError, match="workers"):
        collect(_robot(), workers=0, progress=False)
    with pytest.raises(ContinuumLabError, match="approach"):
        collect(_robot(), approach="sideways", progress=False)


# --- the real MuJoCo robot, tiny: one segment, a coarse grid -------------------------------


@pytest.fixture(scope="module")
def ideal_sim():
    from continuumlab.robot.design import RobotDesign
    from continuumlab.robot.simulator import Simulator

    return Simulator(RobotDesign.preset("ideal", segments=1))


def test_real_robot_collected_lengths_reach_their_targets(ideal_sim):
    design = GridDesign(step_deg=30, alpha_range_deg=(-60, 60), beta_range_deg=(-60, 60))
    ds = collect(ideal_sim, design, repeats=2, noise=Noise(0, 0), progress=False)
    assert ds.frame["reachable"].all() and len(ds) == 50
    assert ds.meta["design"] == ideal_sim.design.to_dict()
    np.testing.assert_allclose(ds.Y.sum(axis=1), 0, atol=1e-9)
    # independent check: settle each recorded command again, one at a time, from rest
    first = ds.frame[ds.frame["repeat"] == 0]
    for _, row in first.iloc[::4].iterrows():
        pose = ideal_sim.settle([row.L1, row.L2, row.L3])
        assert np.hypot(pose.alpha - row.target_alpha, pose.beta - row.target_beta) <= 0.05


def test_real_robot_saturation_makes_far_targets_unreachable():
    from continuumlab.robot.design import RobotDesign
    from continuumlab.robot.simulator import Simulator

    sim = Simulator(RobotDesign.preset("tensegrity-spine", segments=1, gravity=False))
    # the robot's own limit, measured without the collector: full stroke on tendon 1
    stroke = sim.design.max_stroke_mm
    # rounded so that the grid's targets are exact binary fractions to look up
    widest = round(abs(sim.settle(BASELINE @ [-1.499 * stroke, 0.0]).alpha), 3)
    far, near = -(widest + 15.0), -0.5 * widest
    design = GridDesign(step_deg=near - far, alpha_range_deg=(far, near), beta_range_deg=(0, 0))
    ds = collect(sim, design, repeats=1, noise=Noise(0, 0), progress=False)
    reach = ds.frame.set_index("target_alpha")["reachable"]
    assert not reach[far] and reach[near]
    assert ds.meta["unreachable_targets"] == [[far, 0.0]]
    # where it went instead: no farther than the robot can bend
    row = ds.frame[ds.frame["target_alpha"] == far].iloc[0]
    assert abs(row.alpha) <= widest + 0.05


def test_real_robot_parallel_equals_serial(ideal_sim):
    design = SobolDesign(
        n=70, alpha_range_deg=(-50, 50), beta_range_deg=(-50, 50), seed=1
    )  # 2 chunks
    kw = dict(repeats=1, seed=2, progress=False)
    serial = collect(ideal_sim, design, workers=1, **kw)
    par = collect(ideal_sim, design, workers=2, **kw)
    pd.testing.assert_frame_equal(par.frame, serial.frame, check_exact=True)


def test_neighbour_seeding_saves_settles_and_changes_no_answer():
    from continuumlab.collection.collect import neighbour_seeds, seeding_levels

    robot = _robot()
    design = GridDesign(step_deg=10)
    t = design.targets()
    levels = seeding_levels(t)
    # disjoint, all of them, coarse to fine
    assert np.array_equal(np.sort(np.concatenate(levels)), np.arange(len(t)))
    assert [len(x) for x in levels] == [*sorted(len(x) for x in levels[:-1]), len(levels[-1])]
    first, rest = levels[0], np.concatenate(levels[1:])
    sol1 = solve_targets(robot, t[first], tol_deg=1e-10, max_iter=20).as_arrays()
    c0, J0 = neighbour_seeds(t[first], sol1, t[rest])
    # the correction this robot needs is affine in the target: interpolated seeds are exact
    inner = np.hypot(*t[rest].T) < 60
    np.testing.assert_allclose(c0[inner], robot.inverse(t[rest][inner]), atol=1e-6)
    assert J0.shape == (len(rest), 2, 2)
    # the levels spread out: on the 2.5 deg grid every level's targets are farther apart
    # from each other than the next's (a coarse-to-fine hierarchy)
    fine = GridDesign(step_deg=2.5).targets()
    from scipy.spatial import cKDTree

    spacing = []
    for level in seeding_levels(fine)[:-1]:
        d = cKDTree(fine[level]).query(fine[level], k=2)[0][:, 1]  # nearest other target
        spacing.append(np.median(d))
    assert np.all(np.diff(spacing) < 0) and spacing[-1] <= 2 * 2.5

    # few unreachable targets (their solves are tried twice): corners beyond 110 deg only
    robot = AffineRobot(gain=GAIN, offset_deg=OFFSET, limit_deg=110.0)
    plain = solve_targets(robot, t)
    ds = collect(robot, design, repeats=1, noise=Noise(0, 0), progress=False)
    assert ds.meta["solver"]["settles_per_target"] < 0.8 * plain.settles.mean()
    f = ds.frame.sort_values("target_id")
    np.testing.assert_array_equal(f["reachable"], plain.reachable)
    ok = plain.reachable
    np.testing.assert_allclose(f[["alpha", "beta"]].to_numpy()[ok], t[ok], atol=0.05)


# --- review fixes ----------------------------------------------------------------------------


def test_fixed_noise_seed_gives_every_chunk_its_own_noise():
    # The robot is the identity and noise is all that separates measured from target angles.
    robot = AffineRobot()
    design = GridDesign(step_deg=10)  # 361 targets: six chunks of 64 rows
    kw = dict(repeats=1, noise=Noise(angle_deg=0.1, length_mm=0.02, seed=3), progress=False)
    ds = collect(robot, design, **kw)
    f = ds.frame
    da = f[["alpha", "beta"]].to_numpy() - f[["target_alpha", "target_beta"]].to_numpy()
    dL = ds.Y - robot.inverse(f[["target_alpha", "target_beta"]].to_numpy()) @ BASELINE.T
    assert not np.allclose(da[:64], da[64:128])
    assert not np.allclose(dL[:64], dL[64:128])
    # the whole table's spread is the requested one, which a repeating block would also give,
    # but its rows must also be uncorrelated across chunks
    assert abs(np.corrcoef(da[:64, 0], da[64:128, 0])[0, 1]) < 0.5
    # deterministic, independent of the collector's seed and of the number of processes
    again = collect(robot, design, seed=99, **kw)
    pd.testing.assert_frame_equal(again.frame, f, check_exact=True)
    par = collect(robot, design, workers=2, **kw)
    pd.testing.assert_frame_equal(par.frame, f, check_exact=True)
    # forward collection: the same rule
    fw = collect_forward(robot, ForwardDesign(n=130, max_mm=20), **kw)
    noise_L = fw.Y - ForwardDesign(n=130, max_mm=20).commands()
    assert not np.allclose(noise_L[:64], noise_L[64:128])


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(tol_deg=-0.1), "tol_deg"),
        (dict(tol_deg=0.0), "tol_deg"),
        (dict(tol_deg=float("nan")), "tol_deg"),
        (dict(tol_deg="0.1"), "tol_deg"),
        (dict(max_iter=0), "max_iter"),
        (dict(max_iter=2.5), "max_iter"),
    ],
)
def test_solver_settings_are_checked_before_any_work(kw, match):
    robot = _robot()
    with pytest.raises(ContinuumLabError, match=match):
        collect(robot, GridDesign(step_deg=45), repeats=1, progress=False, **kw)
    assert robot.settled == 0
    with pytest.raises(ContinuumLabError, match=match):
        solve_targets(robot, [[0.0, 0.0]], **kw)


def test_checkpoint_path_that_is_a_file_is_refused(tmp_path):
    ckpt = tmp_path / "ckfile"
    ckpt.write_text("x")
    with pytest.raises(DatasetError, match=r"ckfile.*is a file"):
        collect(_robot(), GridDesign(step_deg=45), repeats=1, checkpoint=ckpt, progress=False)
    with pytest.raises(DatasetError, match=r"ckfile.*is a file"):
        collect_forward(_robot(), ForwardDesign(n=5), checkpoint=ckpt, progress=False)
    assert ckpt.read_text() == "x"


def test_path_repeat_starts_from_the_previous_targets_solve_from_rest():
    # What the collect docstring promises: the start pose of step k is the robot settled,
    # from rest, at the lengths solved from rest for the target at step k-1.
    robot = _robot(friction_deg=1.5)
    design = TrajectoryDesign(step_deg=40, alpha_range_deg=(-40, 40), beta_range_deg=(-40, 40))
    ds = collect(robot, design, repeats=1, noise=Noise(0, 0), progress=False, tol_deg=1e-9)
    f = ds.frame.sort_values("step")
    targets = f[["target_alpha", "target_beta"]].to_numpy()
    rest = solve_targets(robot, targets, tol_deg=1e-9, max_iter=12)
    for k in range(1, len(f)):
        start = robot.settle_many(rest.L[k - 1 : k])
        row = f.iloc[k]
        L = row[["L1", "L2", "L3"]].to_numpy(dtype=float)[None]
        reached = robot.settle_many(L, start=start).angles[0]
        np.testing.assert_allclose(reached, targets[k], atol=1e-8)


# --- the settled pose's columns (issue 8's fields): simulator truth, never model inputs ----


def test_pose_columns_are_the_settled_pose_without_noise(tmp_path):
    from continuumlab.data.columns import POSE_COLUMNS
    from continuumlab.data.dataset import Dataset
    from doubles import arc_pose

    robot = _robot(twist_per_deg=0.25)
    design = GridDesign(step_deg=15)
    ds = collect(robot, design, repeats=2, noise=Noise(0.3, 0.05), seed=4, progress=False)
    f = ds.frame
    assert set(POSE_COLUMNS) <= set(f.columns)
    assert ds.inputs == ("alpha", "beta") and ds.X.shape == (len(f), 2)
    # the arc at the *reached* angles (no noise), which the noisy measured angles are not
    clean = collect(robot, design, repeats=2, noise=Noise(0, 0), seed=4, progress=False).frame
    reached = clean[["alpha", "beta"]].to_numpy()
    axis, tip = arc_pose(reached, robot.LENGTH_MM)
    np.testing.assert_allclose(f[["tip_axis_x", "tip_axis_y", "tip_axis_z"]], axis, atol=1e-12)
    np.testing.assert_allclose(f[["tip_x_mm", "tip_y_mm", "tip_z_mm"]], tip, atol=1e-9)
    np.testing.assert_allclose(f["twist_deg"], 0.25 * reached[:, 0], atol=1e-12)
    assert not np.allclose(f[["alpha", "beta"]].to_numpy(), reached)  # inputs do carry noise
    # Parquet and CSV keep them exactly
    for back in (
        Dataset.load(ds.save(tmp_path / "d.parquet")),
        Dataset.from_csv(ds.to_csv(tmp_path / "d.csv")),
    ):
        pd.testing.assert_frame_equal(back.frame[list(POSE_COLUMNS)], f[list(POSE_COLUMNS)])
        assert back.inputs == ("alpha", "beta")


def test_pose_columns_with_friction_and_forward_collection():
    from doubles import arc_pose

    robot = _robot(friction_deg=0.5)
    ds = collect(robot, TrajectoryDesign(step_deg=20), repeats=2, noise=Noise(0, 0), progress=False)
    axis, _ = arc_pose(ds.X, robot.LENGTH_MM)  # re-solved rows: their own pose
    np.testing.assert_allclose(
        ds.frame[["tip_axis_x", "tip_axis_y", "tip_axis_z"]], axis, atol=1e-12
    )
    fwd = collect_forward(robot, ForwardDesign(n=20, max_mm=30), noise=Noise(0, 0), progress=False)
    axis, tip = arc_pose(fwd.X, robot.LENGTH_MM)
    np.testing.assert_allclose(fwd.frame[["tip_x_mm", "tip_y_mm", "tip_z_mm"]], tip, atol=1e-9)


def test_real_robot_pose_columns_follow_the_swing_angles(ideal_sim):
    from doubles import arc_pose

    design = GridDesign(step_deg=30, alpha_range_deg=(-60, 60), beta_range_deg=(-60, 60))
    ds = collect(ideal_sim, design, repeats=1, noise=Noise(0, 0), progress=False)
    f = ds.frame
    axis = f[["tip_axis_x", "tip_axis_y", "tip_axis_z"]].to_numpy()
    # the swing angles are the tip axis's rotation vector: the same direction, by definition
    np.testing.assert_allclose(axis, arc_pose(ds.X, 1.0)[0], atol=1e-9)
    # a constant-curvature bend: the tip lies in the plane of its axis and the base's z
    # axis, and a bend in one plane has no twist
    tip = f[["tip_x_mm", "tip_y_mm", "tip_z_mm"]].to_numpy()
    normal = tip[:, 0] * axis[:, 1] - tip[:, 1] * axis[:, 0]
    np.testing.assert_allclose(normal, 0, atol=1e-3 * ideal_sim.design.length_mm)
    assert np.abs(f["twist_deg"]).max() < 1e-6


# --- Dask: the same bytes, and a worker that dies costs only its task ------------------------


@pytest.fixture(scope="module")
def dask_cluster():
    from continuumlab.parallel import backend

    pytest.importorskip("distributed")
    with backend("local", 2) as where:  # 2 worker processes on 127.0.0.1, stopped after
        yield where.client


def test_serial_local_processes_and_dask_write_the_same_bytes(tmp_path, dask_cluster):
    robot = _robot(friction_deg=0.5)  # path-dependent: the rows run on the workers too
    design = TrajectoryDesign(step_deg=15, order="random", seed=3)  # 169 targets: 3 chunks
    kw = dict(repeats=2, seed=1, progress=False)
    files = []
    for name, run in {
        "serial": dict(workers=1),
        "processes": dict(workers=2),
        "dask": dict(client=dask_cluster),
    }.items():
        files.append(collect(robot, design, **run, **kw).save(tmp_path / f"{name}.parquet"))
    data = [f.read_bytes() for f in files]
    assert data[0] == data[1] == data[2]


def test_real_robot_on_dask_equals_serial(ideal_sim, dask_cluster):
    design = SobolDesign(
        n=70, alpha_range_deg=(-50, 50), beta_range_deg=(-50, 50), seed=1
    )  # 2 chunks
    kw = dict(repeats=1, seed=2, progress=False)
    serial = collect(ideal_sim, design, **kw)
    dask = collect(ideal_sim, design, client=dask_cluster, **kw)
    pd.testing.assert_frame_equal(dask.frame, serial.frame, check_exact=True)


def test_a_worker_killed_mid_collection_costs_only_its_task(tmp_path, dask_cluster):
    import functools
    import os
    import signal
    import threading
    import time

    import psutil

    from doubles import slow_settle

    design, kw = GridDesign(step_deg=10), dict(repeats=3, seed=9, progress=False)
    reference = collect(_robot(friction_deg=0.5), design, **kw)
    slow = _robot(friction_deg=0.5, on_settle=functools.partial(slow_settle, 0.02))
    ckpt = tmp_path / "ckpt"
    result = {}

    def run():
        result["ds"] = collect(slow, design, client=dask_cluster, checkpoint=ckpt, **kw)

    worker = threading.Thread(target=run)
    worker.start()
    # once a few chunks are in, kill -9 a worker process busy with a task
    deadline = time.monotonic() + 60
    while len(list(ckpt.glob("[!.]*.npz"))) < 3 and time.monotonic() < deadline:
        time.sleep(0.02)
    before = {p.name: p.stat().st_mtime_ns for p in ckpt.glob("[!.]*.npz")}
    busy = [w for w, tasks in dask_cluster.processing().items() if tasks]
    victim = dask_cluster.run(os.getpid, workers=busy[:1])[busy[0]]
    os.kill(victim, signal.SIGKILL)
    worker.join(120)
    assert not worker.is_alive() and before and len(before) < 20  # killed mid-collection
    assert not psutil.pid_exists(victim) or psutil.Process(victim).status() == "zombie"
    # its task ran again elsewhere: the same rows as a collection without a crash
    pd.testing.assert_frame_equal(result["ds"].frame, reference.frame, check_exact=True)
    # no finished chunk was lost or redone: each was written once, before or after
    after = {p.name: p.stat().st_mtime_ns for p in ckpt.glob("[!.]*.npz")}
    assert all(after[n] == t for n, t in before.items())
    # and the checkpoint is complete: a rerun does no work at all
    idle = _robot(friction_deg=0.5)
    again = collect(idle, design, checkpoint=ckpt, **kw)
    assert idle.settled == 0
    pd.testing.assert_frame_equal(again.frame, reference.frame, check_exact=True)
    deadline = time.monotonic() + 30
    while len(dask_cluster.scheduler_info()["workers"]) < 2 and time.monotonic() < deadline:
        time.sleep(0.1)  # the nanny restarts the worker: leave the cluster as it was
    assert len(dask_cluster.scheduler_info()["workers"]) == 2


def test_cli_collect_on_a_local_dask_cluster_writes_the_serial_bytes(tmp_path, monkeypatch):
    import sys

    from typer.testing import CliRunner

    from continuumlab.cli import app

    pytest.importorskip("distributed")
    args = ["collect", "--preset", "ideal", "--segments", "1", "--step", "30", "--limit", "60"]
    args += ["--repeats", "2", "--no-progress", "--out"]
    runner = CliRunner()
    res = runner.invoke(app, [*args, str(tmp_path / "s.parquet")])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, [*args, str(tmp_path / "d.parquet"), "--scheduler", "local"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "s.parquet").read_bytes() == (tmp_path / "d.parquet").read_bytes()
    assert not (tmp_path / "d.parquet.partial").exists()  # the checkpoint is removed after
    # without the extra: one line naming it, exit code 2 (main() turns the error into it)
    monkeypatch.setitem(sys.modules, "distributed", None)
    monkeypatch.setattr(sys, "argv", ["continuumlab", *args, str(tmp_path / "x.parquet")])
    monkeypatch.setattr(sys, "argv", [*sys.argv, "--scheduler", "local"])
    from continuumlab.cli import main

    with pytest.raises(SystemExit) as exit_info:
        main()
    assert exit_info.value.code == 2 and not (tmp_path / "x.parquet").exists()
