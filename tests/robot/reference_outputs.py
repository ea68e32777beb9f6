"""Seeded reference outputs of the robot layer, recorded before tendon routing existed.

``python tests/robot/reference_outputs.py`` (with ``PYTHONPATH=src``) writes
``tests/robot/data/reference_outputs.npz`` from whatever code is installed; it was
run once on main at 813d606 (three fixed tendons) and the file committed.
``tests/robot/test_reference_outputs.py`` recomputes every array with the present
code and compares: the default design (no ``tendons`` key, or the three-tendon
preset spelt out) must give the same numbers as before routing.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from continuumlab.collection.collect import collect
from continuumlab.collection.designs import GridDesign
from continuumlab.collection.inverse import solve_targets
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.simulator import Simulator

FILE = Path(__file__).parent / "data" / "reference_outputs.npz"

#: Commands (mm) settled at every N: rest, a bend, a pull that saturates the cone at N = 1.
COMMANDS = np.array([[0.0, 0.0, 0.0], [-8.0, 5.0, 3.0], [10.0, -20.0, 10.0], [-30.0, 15.0, 15.0]])


def _poses(prefix: str, poses, out: dict[str, np.ndarray]) -> None:
    for field in ("angles", "tip_mm", "backbone_mm", "tensions_N", "qpos", "twist_deg"):
        out[f"{prefix}_{field}"] = np.asarray(getattr(poses, field), dtype=float)
    for field in ("converged", "buckled", "at_bend_limit"):
        out[f"{prefix}_{field}"] = np.asarray(getattr(poses, field), dtype=bool)


def designs() -> dict[str, RobotDesign]:
    """The designs whose outputs are recorded."""
    out = {f"spine{n}": RobotDesign.preset(segments=n) for n in (1, 2, 3, 4)}
    out["friction2"] = RobotDesign.preset("tensegrity-spine-friction", segments=2)
    out["ideal1"] = RobotDesign.preset("ideal", segments=1)
    return out


def compute(make=designs) -> dict[str, np.ndarray]:
    """Every reference array, by name (``make`` gives the designs, by the same keys)."""
    out: dict[str, np.ndarray] = {}
    ds = make()
    for key, design in ds.items():
        sim = Simulator(design)
        _poses(key, sim.settle_many(COMMANDS), out)
    sim = Simulator(ds["spine2"])
    sol = solve_targets(sim, [[20.0, -10.0], [-35.0, 5.0], [0.0, 40.0]])
    out["inverse_L"] = sol.L
    out["inverse_reached"] = sol.reached
    out["inverse_settles"] = sol.settles.astype(float)
    data = collect(
        Simulator(ds["spine1"]),
        GridDesign(step_deg=10, alpha_range_deg=(-10.0, 10.0), beta_range_deg=(-10.0, 10.0)),
        repeats=2,
        progress=False,
    )
    frame = data.frame.select_dtypes("number")
    out["collect_columns"] = np.array(list(frame.columns))
    out["collect_values"] = frame.to_numpy(dtype=float)
    traj = Simulator(ds["ideal1"]).run([[-3.0, 1.5, 1.5], [2.0, -1.0, -1.0]], hold_s=0.05)
    out["run_alpha"] = traj.alpha
    out["run_beta"] = traj.beta
    out["run_tensions_N"] = traj.tensions_N
    out["run_backbone_mm"] = traj.backbone_mm
    traj = Simulator(ds["friction2"]).run([[-3.0, 1.5, 1.5]], hold_s=0.02)
    out["run_friction_alpha"] = traj.alpha
    out["run_friction_tensions_N"] = traj.tensions_N
    return out


if __name__ == "__main__":
    FILE.parent.mkdir(exist_ok=True)
    np.savez_compressed(FILE, **compute())
    print(f"wrote {FILE}", file=sys.stderr)
