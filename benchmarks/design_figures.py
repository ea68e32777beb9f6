"""The figures that robot/design.py's docstring quotes, measured on the presets.

For the ``tensegrity-spine`` preset (N = 4 unless said):

* rest pose at zero command: the backbone's largest distance from the base's axis
  (mm and % of the length) and the tip's pitch (deg);
* the paper's baseline transfer function at the targets (±90°, 0°) and (0°, ±90°),
  N = 1..4: the reached yaw and pitch (deg);
* the largest tendon tension (N) over the reachable targets of the default grid
  (10° over ±90°, the collection's inverse solve), N = 4;

and for ``tensegrity-spine-friction``, N = 1..4: the friction band of a slow
out-and-back yaw sweep to 20° per segment (1° steps of the baseline command, each
pose settled from the last): the largest yaw difference back minus out at one
command (deg).

Usage: ``python benchmarks/design_figures.py [--json PATH]``. No timings: the
figures do not depend on the load (recorded anyway).
"""

from __future__ import annotations

import argparse
import json
import os

import numpy as np
from rich.console import Console
from rich.table import Table

from continuumlab.collection.collect import collect
from continuumlab.collection.designs import GridDesign
from continuumlab.controllers import DecoupledTransferFunction
from continuumlab.robot import RobotDesign, Simulator

BASELINE = DecoupledTransferFunction()


def rest_sag(segments: int = 4) -> dict[str, float]:
    """Backbone sag and tip pitch at zero command."""
    design = RobotDesign.preset("tensegrity-spine", segments=segments)
    pose = Simulator(design).settle(np.zeros(3))
    lateral = np.linalg.norm(pose.backbone_mm[:, :2] - pose.backbone_mm[0, :2], axis=1)
    return {
        "sag_mm": float(lateral.max()),
        "sag_percent_of_length": float(100 * lateral.max() / design.length_mm),
        "tip_pitch_deg": float(pose.beta),
    }


def saturation(segments: int) -> dict[str, float]:
    """Reached yaw and pitch at the baseline commands for ±90° targets."""
    sim = Simulator(RobotDesign.preset("tensegrity-spine", segments=segments))
    targets = np.array([[90.0, 0.0], [-90.0, 0.0], [0.0, 90.0], [0.0, -90.0]])
    poses = sim.settle_many(BASELINE(targets))
    return {
        "yaw_plus_deg": float(poses.alpha[0]),
        "yaw_minus_deg": float(poses.alpha[1]),
        "pitch_plus_deg": float(poses.beta[2]),
        "pitch_minus_deg": float(poses.beta[3]),
    }


def peak_tension(segments: int = 4) -> dict[str, float]:
    """Largest tendon tension over the reachable targets of the default grid."""
    sim = Simulator(RobotDesign.preset("tensegrity-spine", segments=segments))
    data = collect(sim, GridDesign(), repeats=1, progress=False)
    frame = data.frame
    ok = frame["reachable"].to_numpy(bool)
    poses = sim.settle_many(frame.loc[ok, ["L1", "L2", "L3"]].to_numpy(float))
    return {
        "n_reachable_targets": int(ok.sum()),
        "n_targets": len(frame),
        "max_tension_N": float(np.max(poses.tensions_N)),
    }


def friction_band(segments: int, per_segment_deg: float = 20.0) -> float:
    """Widest yaw band of an out-and-back sweep on the friction preset, deg."""
    sim = Simulator(RobotDesign.preset("tensegrity-spine-friction", segments=segments))
    top = per_segment_deg * segments
    out_targets = np.arange(0.0, top + 0.5, 1.0)
    commands = BASELINE(np.c_[out_targets, np.zeros_like(out_targets)])
    pose = sim.settle(commands[0])
    out = [pose.alpha]
    for L in commands[1:]:
        pose = sim.settle(L, start=pose)
        out.append(pose.alpha)
    back = [pose.alpha]
    for L in commands[-2::-1]:
        pose = sim.settle(L, start=pose)
        back.append(pose.alpha)
    return float(np.max(np.abs(np.array(back[::-1]) - np.array(out))))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the results to this JSON file")
    args = ap.parse_args()
    load_start = os.getloadavg()
    results = {
        "rest_N4": rest_sag(4),
        "saturation": {n: saturation(n) for n in (1, 2, 3, 4)},
        "peak_tension_N4": peak_tension(4),
        "friction_band_deg": {n: friction_band(n) for n in (1, 2, 3, 4)},
        "loadavg_start": load_start,
        "loadavg_end": os.getloadavg(),
    }
    console = Console()
    rest = results["rest_N4"]
    console.print(
        f"N = 4 at zero command: sag {rest['sag_mm']:.1f} mm "
        f"({rest['sag_percent_of_length']:.1f} % of the length), tip pitch "
        f"{rest['tip_pitch_deg']:.2f} deg"
    )
    table = Table(title="baseline commands at ±90° targets (reached, deg), friction band (deg)")
    for col in ("N", "yaw +", "yaw −", "pitch +", "pitch −", "friction band"):
        table.add_column(col, justify="right")
    for n in (1, 2, 3, 4):
        s = results["saturation"][n]
        table.add_row(
            str(n),
            f"{s['yaw_plus_deg']:.1f}",
            f"{s['yaw_minus_deg']:.1f}",
            f"{s['pitch_plus_deg']:.1f}",
            f"{s['pitch_minus_deg']:.1f}",
            f"{results['friction_band_deg'][n]:.2f}",
        )
    console.print(table)
    peak = results["peak_tension_N4"]
    console.print(
        f"N = 4, {peak['n_reachable_targets']} reachable of {peak['n_targets']} grid targets: "
        f"largest tendon tension {peak['max_tension_N']:.1f} N"
    )
    console.print(f"load average {load_start} -> {results['loadavg_end']}")
    if args.json:
        from continuumlab.io import atomic_path

        with atomic_path(args.json) as tmp:
            tmp.write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
