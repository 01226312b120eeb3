"""Rig benchmark (issue 5): one 10 s rig run with OFSMC/DO, and a 1000-run rig batch.

The rig: paper-rig preset (current-mode motor, 12-bit DAC, 4096-count encoders, 2e-4 rad noise, one-sample
delay, Karnopp friction), 1 ms control, RK4 with 5 sub-steps. Side by side: the nominal plant with the same
controller design, to show what the hardware effects cost.

Run:  .venv/bin/python benchmarks/bench_rig.py [--runs 1000]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

from furutalab import Scenario, simulate, simulate_batch
from furutalab.control.controllers import build
from furutalab.plant.rig import Rig


def timed(fn, repeat: int) -> float:
    fn()
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=1000)
    args = ap.parse_args()
    rig = Rig.preset("paper-rig")
    sc = Scenario(x0=(0, 0.2, 0, 0), t_final=10.0, substeps=5)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    ctrl_rig = build("ofsmc_do", rig.params, rig=rig.hardware)
    ctrl_nom = build("ofsmc_do", rig.params)
    t_rig = timed(lambda: simulate(rig, ctrl_rig, sc), 20)
    t_nom = timed(lambda: simulate(rig.params, ctrl_nom, sc), 20)
    print(f"10 s rig run, OFSMC/DO          : {t_rig * 1e3:8.2f} ms/run")
    print(f"10 s nominal run, OFSMC/DO      : {t_nom * 1e3:8.2f} ms/run   (rig / nominal = {t_rig / t_nom:.2f})")
    simulate_batch([rig] * 4, ctrl_rig, sc, record_every=10)
    t_b = timed(lambda: simulate_batch([rig] * args.runs, ctrl_rig, sc, record_every=10), 2)
    print(f"rig batch, {args.runs} runs (noise seeds): {t_b:.2f} s = {args.runs / t_b:.0f} runs/s")


if __name__ == "__main__":
    main()
