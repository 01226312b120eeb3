"""Cold start: the first simulate() and simulate_batch() in a fresh environment, and the same with a warm cache.

Each case runs in a new Python process with an empty kernel cache (a temporary ``NUMBA_CACHE_DIR``), so it pays
the whole compilation, as the first call after ``pip install`` does; then once more in a new process on the
cache the first left behind. Prints the import time and the first call's time of each. Run:

    python benchmarks/bench_cold_start.py
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile

CASES = {
    "simulate (LQ, 10 s)": """
p = fl.PendulumParams.preset("paper")
fl.simulate(p, fl.build("lq", p), fl.Scenario(x0=(0, 0.2, 0, 0), t_final=10.0))""",
    "simulate_batch (LQ, 100 plants)": """
p = fl.PendulumParams.preset("paper")
sc = fl.Scenario(x0=(0, 0.2, 0, 0), t_final=10.0)
fl.simulate_batch([p.perturb(s, 0.2) for s in range(100)], fl.build("lq", p), sc, record_every=100)""",
    "simulate_batch (paper rig, OFSMC/DO)": """
rig = fl.Rig.preset("paper-rig")
sc = fl.Scenario(x0=(0, 0.2, 0, 0), t_final=1.0, substeps=5)
fl.simulate_batch([rig] * 16, fl.build("ofsmc_do", rig.params, rig=rig), sc, record_every=100)""",
}

TIMER = """
import json, time
t0 = time.perf_counter()
import furutalab as fl
t1 = time.perf_counter()
{body}
t2 = time.perf_counter()
print(json.dumps([t1 - t0, t2 - t1]))
"""


def _run(body: str, cache: str) -> tuple[float, float]:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    out = subprocess.run([sys.executable, "-c", TIMER.format(body=body)], env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"benchmark case failed:\n{out.stderr}")
    imp, call = json.loads(out.stdout.strip().splitlines()[-1])
    return imp, call


def main() -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    for name, body in CASES.items():
        with tempfile.TemporaryDirectory(prefix="furutalab-cold-") as cache:
            cold = _run(body, cache)
            warm = _run(body, cache)
        print(f"{name:38s}: cold import {cold[0]:5.1f} s, first call {cold[1]:6.1f} s | "
              f"warm import {warm[0]:4.1f} s, first call {warm[1]:5.2f} s")  # fmt: skip


if __name__ == "__main__":
    main()
