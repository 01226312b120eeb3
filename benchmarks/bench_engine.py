"""The engine against compiled C (issue 13), measured side by side in interleaved rounds.

The C reference (``benchmarks/c/furuta.c``) runs the same closed loop as furutalab: Table 1, LQ
``u = sat(-K x, 2 N m)`` with K from Q = diag(10, 100, 1, 1), R = 1, a 1 ms ZOH, RK4 with 4 sub-steps,
phi(0) = 0.2 rad, 10 s. It is built with the system's ``cc`` twice: ``-O2`` (the one-run limit) and
``-O3 -march=native -ffast-math -fopenmp`` (the SIMD batch limit, 4 runs per AVX2 register over both cores).
Each round times furutalab and C one after the other, so both see the same machine load; the medians over the
rounds and their ratios are printed, with the final phi of both as a check that they ran the same physics.
Also: the 1000-run rig batch (OFSMC/DO on the paper rig, noise and delay).

Run:  .venv/bin/python benchmarks/bench_engine.py [--rounds 5]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import furutalab as fl

HERE = Path(__file__).resolve().parent


def build_c(tmp: Path) -> tuple[Path, Path] | None:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return None
    src = HERE / "c" / "furuta.c"
    o2, simd = tmp / "furuta_O2", tmp / "furuta_simd"
    subprocess.run([cc, "-O2", "-o", str(o2), str(src), "-lm"], check=True)
    flags = ["-O3", "-march=native", "-mprefer-vector-width=256", "-ffast-math", "-fno-builtin-sin", "-fno-builtin-cos",
             "-fopenmp"]  # fmt: skip
    subprocess.run([cc, *flags, "-o", str(simd), str(src), "-lm"], check=True)
    return o2, simd


def c_time(exe: Path, mode: str, reps: int, inp: Path) -> tuple[float, float]:
    out = subprocess.run([str(exe), mode, str(reps), str(inp)], capture_output=True, text=True, check=True)
    d = json.loads(out.stdout.strip().splitlines()[-1])
    return d["median_ms"] / 1e3, d["check"]


def median_time(fn, reps: int) -> float:
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--runs", type=int, default=1000)
    args = ap.parse_args()
    p = fl.PendulumParams.preset("paper")
    d = fl.lq.design(fl.linearize(p), np.diag([10.0, 100.0, 1.0, 1.0]), 1.0)
    ctrl = fl.build_lq(d, torque_limit=2.0)
    sc = fl.Scenario(x0=(0.0, 0.2, 0.0, 0.0), t_final=10.0, torque_limit=2.0)
    plants = [p.perturb(s, 0.2) for s in range(args.runs)]
    rig = fl.Rig.preset("paper-rig")
    rig_ctrl = fl.build("ofsmc_do", rig.params, rig=rig)
    rig_sc = fl.Scenario(x0=(0.0, 0.2, 0.0, 0.0), t_final=10.0, substeps=5)
    single = lambda: fl.simulate(p, ctrl, sc)  # noqa: E731
    batch = lambda: fl.simulate_batch(plants, ctrl, sc, record_every=100)  # noqa: E731
    rig_batch = lambda: fl.simulate_batch([rig] * args.runs, rig_ctrl, rig_sc, record_every=100)  # noqa: E731
    for f in (single, batch, rig_batch):
        f()  # compile and warm
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    with tempfile.TemporaryDirectory() as tmpd:
        tmp = Path(tmpd)
        exes = build_c(tmp)
        inp = tmp / "in.txt"
        fmt = lambda vs: " ".join(repr(float(v)) for v in vs)  # noqa: E731
        lines = [fmt(d.K.ravel()), "0 0.2 0 0", fmt([p.J_arm, p.J_pen, p.m, p.R, p.l, p.c]), str(args.runs)]
        lines += [fmt([q.J_arm, q.J_pen, q.m, q.R, q.l, q.c]) for q in plants]
        inp.write_text("\n".join(lines) + "\n")
        rows: dict[str, list[float]] = {k: [] for k in ("fl_single", "c_single", "fl_batch", "c_batch", "rig")}
        check = {}
        for _ in range(args.rounds):
            rows["fl_single"].append(median_time(single, 20))
            if exes:
                t, check["c_single"] = c_time(exes[0], "single", 20, inp)
                rows["c_single"].append(t)
            rows["fl_batch"].append(median_time(batch, 2))
            if exes:
                t, check["c_batch"] = c_time(exes[1], "mcsoa", 2, inp)
                rows["c_batch"].append(t)
            rows["rig"].append(median_time(rig_batch, 1))
    med = {k: statistics.median(v) for k, v in rows.items() if v}
    fin = single().x[-1, 1]
    print(f"one 10 s LQ run   : furutalab {med['fl_single'] * 1e3:7.3f} ms", end="")
    if exes:
        print(f"   C -O2 {med['c_single'] * 1e3:7.3f} ms   ratio {med['fl_single'] / med['c_single']:.2f}x"
              f"   (final phi {fin:.3e} vs C {check['c_single']:.3e})")  # fmt: skip
    else:
        print("   (no C compiler: cc not found)")
    fl_rate = args.runs / med["fl_batch"]
    print(f"{args.runs}-run batch    : furutalab {fl_rate:7.0f} runs/s", end="")
    if exes:
        c_rate = args.runs / med["c_batch"]
        print(f"   C SIMD {c_rate:7.0f} runs/s   throughput ratio {fl_rate / c_rate:.2f}x")
    else:
        print()
    rig_rate = args.runs / med["rig"]
    print(f"{args.runs}-run rig batch (OFSMC/DO, noise, delay): {rig_rate:.0f} runs/s", end="")
    # the machine's speed drifts: the rig batch against the C nominal batch of the same rounds says more than either
    print(f"   ({rig_rate / c_rate:.2f}x the C SIMD nominal throughput)" if exes else "")


if __name__ == "__main__":
    main()
