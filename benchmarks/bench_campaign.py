"""Campaign throughput: a 100,000-run ROA campaign (10 s runs) locally, and the scaling of a Dask LocalCluster
with 1 and 2 workers on the same smaller campaign, measured side by side. Run: ``python benchmarks/bench_campaign.py``
(needs ``furutalab[dask]``)."""

from __future__ import annotations

import os
import platform
import tempfile
import time

from furutalab.campaign.run import run_campaign
from furutalab.campaign.spec import parse_spec


def spec(n: int, name: str) -> dict:
    return {"name": name, "plant": "nominal", "t_final": 10.0, "substeps": 4, "chunk": 5000, "controllers": ["lq"],
            "initial": {"phi": {"grid": [-1.0, 1.0, n]}, "phi_dot": {"grid": [-5.0, 5.0, n]}}}  # fmt: skip


def timed(data: dict, dask: str | None) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_campaign(parse_spec(data), tmp, dask=dask, progress=False)
        return time.perf_counter() - t0


def main() -> None:
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    big = spec(317, "bench-100k")  # 317 x 317 = 100,489 runs
    timed(spec(10, "warm"), None)  # compile once
    t = timed(big, None)
    n = 317 * 317
    print(f"100k-run ROA campaign, LQ, 10 s runs, local (both cores): {n} runs in {t:.1f} s = {n / t:,.0f} runs/s")
    small = spec(141, "bench-20k")  # 19,881 runs
    m = 141 * 141
    t1 = timed(small, "local:1")
    t2 = timed(small, "local:2")
    tl = timed(small, None)
    print(f"20k runs: local {m / tl:,.0f} runs/s; LocalCluster 1 worker {m / t1:,.0f} runs/s, 2 workers {m / t2:,.0f} "
          f"runs/s: scaling efficiency {t1 / (2 * t2) * 100:.0f} % (includes starting the cluster)")  # fmt: skip


if __name__ == "__main__":
    main()
