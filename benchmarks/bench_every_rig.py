"""Every controller on every rig (issue 27): the success matrix of balance and swing-up.

Rigs {paper-rig, qube-servo-2, qube-servo-3, qube-servo-3-identified} x controllers {lq, ofsmc, ofsmc_do} x
tasks {balance from phi0 = 0.2 rad; swing-up from exact rest (phi = pi); swing-up from pi - 0.05}. Each cell runs
N runs through the batch engine (``simulate_batch`` on the rig): each run its own +-10 % random error on every
mechanical parameter (``PendulumParams.perturb``) with the controller designed on the nominal parameters, and its
own sensor-noise stream (the rig's noise is drawn per run index from the scenario's seed; the QUBE presets have
no analog noise, their encoders quantise). A run succeeds when, over its last second, the pendulum stays within
0.1 rad of upright, and the arm never leaves the rig's range (its end stops where modelled, else the QUBE's
+-135 deg, docs/swingup.md). Printed per cell:
success rate, median catch time (first switch to balance; swing-up only) and the largest max |theta| over the
runs against the range.

Run:  .venv/bin/python benchmarks/bench_every_rig.py [--runs 20] [--t-final 10] [--rigs qube-servo-3 ...]
          [--designs src/furutalab/data/designs]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

from furutalab import Scenario, simulate_batch
from furutalab.control.controllers import build
from furutalab.control.swingup import DEFAULT_ARM_RANGE, SwingUpDesign, arm_range, build_swingup
from furutalab.plant.rig import Rig, min_substeps
from furutalab.sim.metrics import wrap_angle
from furutalab.tune.design_file import load_design

RIGS = ("paper-rig", "qube-servo-2", "qube-servo-3", "qube-servo-3-identified")
CONTROLLERS = ("lq", "ofsmc", "ofsmc_do")
TASKS = {"balance 0.2": (0.2, False), "swing rest": (np.pi, True), "swing pi-0.05": (np.pi - 0.05, True)}


def tuned_swing(designs: Path | None, name: str, kind: str) -> tuple[SwingUpDesign | None, str]:
    """The swing-up design of a tuned design file in ``designs`` for (rig, controller), else the one tuned with
    lq on that rig, else None (the default design rule); and its label."""
    if designs is None:
        return None, "default"
    for k in (kind, "lq"):
        f = designs / f"{name}--{k}.toml"
        if f.is_file():
            return load_design(f).swing, f"tuned ({k})"
    return None, "default"


def cell(name: str, rig: Rig, kind: str, phi0: float, swing: bool, runs: int, t_final: float, seed: int,
         sw: SwingUpDesign | None = None) -> dict:  # fmt: skip
    """Success rate, catch times and arm excursion of one cell."""
    p = rig.params
    ctrl = build_swingup(kind, p, rig=rig.hardware, swing=sw) if swing else build(kind, p, rig=rig.hardware)
    plants = [Rig(p.perturb(seed * 1000 + i, 0.1), rig.hardware, rig.payload) for i in range(runs)]
    sub = max(min_substeps(rig.hardware, 1e-3), 5)
    sc = Scenario(x0=(0.0, phi0, 0.0, 0.0), t_final=t_final, substeps=sub, fall_angle=None, seed=seed)
    b = simulate_batch(plants, ctrl, sc, record_every=10)
    last = b.t >= t_final - 1.0
    up = np.all(np.abs(wrap_angle(b.x[:, last, 1])) < 0.1, axis=1)
    th_max = np.max(np.abs(b.x[:, :, 0]), axis=1)
    rng = arm_range(rig, DEFAULT_ARM_RANGE)
    ok = up & (th_max < rng) & np.array([s == "ok" for s in b.status])
    catch = np.full(runs, np.nan)
    if swing:
        mode = b.signals["mode"]
        for i in range(runs):
            hit = np.nonzero(mode[i] > 0.5)[0]
            catch[i] = b.t[hit[0]] if hit.size else np.nan
    return {"success": float(np.mean(ok)), "catch": catch, "theta_max": float(np.max(th_max)), "range": rng}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=20, help="runs per cell (noise seeds x parameter errors)")
    ap.add_argument("--t-final", type=float, default=10.0, help="run length [s]")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rigs", nargs="*", default=list(RIGS))
    ap.add_argument("--controllers", nargs="*", default=list(CONTROLLERS))
    ap.add_argument(
        "--designs",
        type=Path,
        help="directory of tuned design files RIG--CONTROLLER.toml (furutalab tune; the shipped ones are in "
        "furutalab/data/designs); default: the design rule",
    )
    args = ap.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores; {args.runs} runs per cell, {args.t_final} s each")
    print(f"{'rig':26s} {'controller':10s} {'task':14s} {'success':>8s} {'catch s':>8s} {'max|th|':>8s} {'range':>6s}")
    t0 = time.perf_counter()
    for name in args.rigs:
        rig = Rig.preset(name)
        for kind in args.controllers:
            sw, label = tuned_swing(args.designs, name, kind)
            for task, (phi0, swing) in TASKS.items():
                r = cell(name, rig, kind, phi0, swing, args.runs, args.t_final, args.seed, sw)
                c = r["catch"]
                cs = "       -" if not swing else "   never"
                if swing and np.any(np.isfinite(c)):
                    cs = f"{np.nanmedian(c):8.2f}"
                print(
                    f"{name:26s} {kind:10s} {task:14s} {100 * r['success']:7.0f}% {cs} "
                    f"{r['theta_max']:8.2f} {r['range']:6.2f}  {label if swing else ''}",
                    flush=True,
                )
    print(f"total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
