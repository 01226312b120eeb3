"""Campaign throughput: a 100,000-run ROA campaign (10 s runs) locally, and the scaling of a Dask LocalCluster
with 1 and 2 workers on the same smaller campaign, measured side by side; the time to refuse a 10^12-run spec
against that to validate a small one; and ``campaign-report --radius --worst-case`` on every example against its
campaign's own run time. Run: ``python benchmarks/bench_campaign.py`` (needs ``furutalab[dask]``)."""

from __future__ import annotations

import os
import platform
import tempfile
import time
from pathlib import Path

from furutalab.campaign.report import campaign_report
from furutalab.campaign.run import run_campaign
from furutalab.campaign.spec import load_spec, parse_spec
from furutalab.errors import ParameterError

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "campaigns"


def spec(n: int, name: str) -> dict:
    return {"name": name, "plant": "nominal", "t_final": 10.0, "substeps": 4, "chunk": 5000, "controllers": ["lq"],
            "initial": {"phi": {"grid": [-1.0, 1.0, n]}, "phi_dot": {"grid": [-5.0, 5.0, n]}}}  # fmt: skip


def timed(data: dict, dask: str | None) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_campaign(parse_spec(data), tmp, dask=dask, progress=False)
        return time.perf_counter() - t0


def refusal() -> None:
    huge = spec(10**6, "huge")  # 10^6 x 10^6 starts
    t0 = time.perf_counter()
    try:
        parse_spec(huge)
        raise SystemExit("a 10^12-run spec was accepted")
    except ParameterError as exc:
        t1 = time.perf_counter()
        print(exc)
    parse_spec(spec(31, "small"))
    t2 = time.perf_counter()
    print(f"10^12-run spec refused in {1e3 * (t1 - t0):.1f} ms; a 961-run spec validates in {1e3 * (t2 - t1):.1f} ms")


def reports() -> None:
    for f in sorted(EXAMPLES.glob("*.toml")):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            run_campaign(load_spec(f), tmp, progress=False)
            t1 = time.perf_counter()
            _, data = campaign_report(tmp, radius=True, worst=True)
            t2 = time.perf_counter()
        radii = ", ".join(f"{c} +-{100 * r['radius']:.1f} %" for c, r in data["radius"].items())
        worst = ", ".join(f"{w['controller']} {w['cost']:.3g}" for w in data["worst_cases"])
        print(f"{f.stem}: campaign {t1 - t0:.1f} s, report --radius --worst-case {t2 - t1:.1f} s "
              f"({(t2 - t1) / (t1 - t0):.1f} x the campaign); radius {radii}; worst cost {worst}")  # fmt: skip


def main() -> None:
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    refusal()
    reports()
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
