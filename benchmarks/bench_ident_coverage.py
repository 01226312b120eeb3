"""Coverage of the identification's 95 % intervals on the simulated QUBE-Servo 3 (issue 29, item 6).

Each seed records the three shipped experiments on the simulated rig with its real effects on (cable, end
stops, motor with back-EMF and inductance, friction, 2048-count encoders, current noise, the tachometer's
filter; :mod:`furutalab.ident.synthetic`), identifies them with the shipped pipeline
(:func:`furutalab.ident.qube.identify_recordings`) and scores every interval against the simulated truth
(:mod:`furutalab.ident.coverage`). Prints the table: per quantity the seeds, the intervals that covered the
truth, the rate and its 99 % binomial band for an exact 95 % interval, whether it lies in 90-98 %, and the
median width and error relative to the truth.

Each seed's result is appended to ``--runs FILE`` (JSON lines) as it finishes, so an interrupted run keeps what
it did and a rerun with the same file does only the seeds still missing.

Run:  nice -n 10 .venv/bin/python benchmarks/bench_ident_coverage.py [--seeds 200] [--workers 2] [--runs F]
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from furutalab.ident.coverage import coverage_table, score_seed, summarise


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--runs", default="coverage_runs.jsonl", help="JSON lines of the seeds' results")
    ap.add_argument("--table-only", action="store_true", help="print the table of the seeds in --runs")
    a = ap.parse_args()
    path = Path(a.runs)
    done = {}
    if path.exists():
        for line in path.read_text(encoding="utf-8").splitlines():
            if line.strip():
                rec = json.loads(line)
                done[rec["seed"]] = rec["scores"]
    todo = [s for s in range(a.seeds) if s not in done]
    t0 = time.perf_counter()
    if todo and not a.table_only:
        with ProcessPoolExecutor(a.workers) as pool, path.open("a", encoding="utf-8") as f:
            futures = {pool.submit(score_seed, s): s for s in todo}
            for fut in as_completed(futures):
                s = futures[fut]
                done[s] = fut.result()
                f.write(json.dumps({"seed": s, "scores": done[s]}) + "\n")
                f.flush()
    runs = [done[s] for s in sorted(done) if s < a.seeds]
    dt = time.perf_counter() - t0
    print(f"coverage of the 95 % intervals over {len(runs)} seeds ({len(todo)} run now in {dt:.0f} s):")
    print(coverage_table(summarise(runs)))


if __name__ == "__main__":
    main()
