"""furutalab bringup on emulated unknown rigs: 3 seeds around qube-servo-3 and 1 around paper-rig.

Per seed: the time of each step, the interval coverage (how many identified intervals contain the hidden truth,
drawn again here from the seed), the swing-up's catch time, the loop's start-error p99, deadline misses, trips,
and whether the export passed its test vectors. A step that fails is reported as such (its one-line reason).

    python benchmarks/bench_bringup.py [--budget small|standard] [--seeds PRESET:SEED[:CONTROLLER],...]

The paper rig runs ofsmc_do by default: the emulated paper rig's encoder cable pulls twice as hard as the LQ's
arm gain, which the LQ design does not model (docs/bringup.md, "The paper rig").
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

#: identified name -> the truth's name (the cable fit's friction slope c_arm/E is the viscous c/E at low speed)
PAIRS = {
    "J_pen": "J_pen",
    "b_p": "b_p",
    "G": "G",
    "mgl/G": "mgl/G",
    "b_p/G": "b_p/G",
    "k/E": "k/E",
    "theta_rest": "theta_rest",
    "c_arm/E": "c/E",
    "c/E": "c/E",
    "T_arm/E": "T_arm/E",
}


def one(seed: int, preset: str, budget: str, out: Path, controller: str = "lq") -> dict:
    from furutalab.cli import main
    from furutalab.hw.unknown_rig import draw_rig, truth_values

    argv = ["bringup", "--device", f"emulated:{seed}:{preset}", "--out", str(out), "--yes", "--budget", budget,
            "--seconds", "15", "--controller", controller]  # fmt: skip
    code = main(argv)
    steps = {}
    for d in sorted(out.glob("0*-*")):
        m = json.loads((d / "step.json").read_text())
        steps[m["step"]] = m
    truth = truth_values(draw_rig(seed, preset))
    times = {k: round(v["seconds"], 1) for k, v in steps.items()}
    row = {"seed": f"{preset}:{seed}:{controller}", "exit": code, "times": times}
    if "identify" in steps:
        iv = steps["identify"]["result"]["intervals"]
        hits = {k: iv[k]["lo"] <= truth[t] <= iv[k]["hi"] for k, t in PAIRS.items() if k in iv}
        row["coverage"] = f"{sum(hits.values())} of {len(hits)}"
        row["missed"] = [k for k, h in hits.items() if not h]
    if "run" in steps:
        s = steps["run"]["result"]["swingup"]
        row.update(catch_s=s["catch_time_s"], held_s=s["held_s"], jitter_p99_us=s["jitter_p99_us"],
                   misses=s["misses"], trip=s["trip"])  # fmt: skip
    if "export" in steps:
        row["export"] = "PASS" if steps["export"]["result"].get("pass") else "FAIL"
    failed = [m for m in steps.values() if not m["ok"]]
    if failed:
        row["failed"] = f"{failed[0]['step']}: {failed[0]['result'].get('check')}"
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", default="small", choices=["small", "standard"])
    ap.add_argument("--seeds", default="qube-servo-3:1,qube-servo-3:2,qube-servo-3:3,paper-rig:1:ofsmc_do")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-bringup-") as tmp:
        for item in args.seeds.split(","):
            preset, seed, *ctrl = item.split(":")
            row = one(int(seed), preset, args.budget, Path(tmp) / item.replace(":", "-"), *ctrl)
            rows.append(row)
            if row["exit"] in (130, 143):  # interrupted (Ctrl-C, SIGTERM): stop here
                break
            print(json.dumps(row), file=sys.stderr, flush=True)
    print(f"\nbringup --yes --budget {args.budget} --seconds 15, one emulated unknown rig per row")
    for r in rows:
        t = " ".join(f"{k} {v:g}" for k, v in r["times"].items())
        print(f"{r['seed']:25s} steps [s]: {t}")
        g = r.get
        print(
            f"{'':25s} coverage {g('coverage', '-')} (missed {g('missed', [])}); catch {g('catch_s', '-')} s, "
            f"held {g('held_s', '-')} s; jitter p99 {g('jitter_p99_us', '-')} us; misses {g('misses', '-')}; "
            f"trip {g('trip', '-')}; export {g('export', '-')}; {g('failed', 'completed')}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
