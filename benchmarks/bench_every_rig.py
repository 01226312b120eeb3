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

With ``--designs``, a rig's ``RIG--CONTROLLER.toml`` gives the swing-up and (if tuned, ``[balance]``) the balance
law, in every task; else ``RIG--lq.toml`` gives the swing-up, behind the balance law's design rules.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

from furutalab.control.swingup import SwingUpDesign
from furutalab.control.tuned import BalanceDesign
from furutalab.plant.rig import Rig
from furutalab.tune.design_file import load_design
from furutalab.tune.matrix import CONTROLLERS, RIGS, TASKS, cell


def tuned(designs: Path | None, name: str, kind: str) -> tuple[SwingUpDesign | None, BalanceDesign | None, str]:
    """The swing-up design of a tuned design file in ``designs`` for (rig, controller), else the one tuned with
    lq on that rig, else None (the default design rule); the file's tuned balance law if it was tuned for
    ``kind``; and a label."""
    if designs is None:
        return None, None, "default"
    for k in (kind, "lq"):
        f = designs / f"{name}--{k}.toml"
        if f.is_file():
            d = load_design(f)
            bal = d.balance if k == kind else None
            return d.swing, bal, f"tuned ({k}{', balance too' if bal is not None else ''})"
    return None, None, "default"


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
            sw, bal, label = tuned(args.designs, name, kind)
            for task, (phi0, swing) in TASKS.items():
                r = cell(rig, kind, phi0, swing, runs=args.runs, t_final=args.t_final, seed=args.seed, sw=sw, bal=bal,
                         shipped=False)
                c = r["catch"]
                cs = "       -" if not swing else "   never"
                if swing and np.any(np.isfinite(c)):
                    cs = f"{np.nanmedian(c):8.2f}"
                print(
                    f"{name:26s} {kind:10s} {task:14s} {100 * r['success']:7.0f}% {cs} "
                    f"{r['theta_max']:8.2f} {r['range']:6.2f}  {label if swing or bal else ''}",
                    flush=True,
                )
    print(f"total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
