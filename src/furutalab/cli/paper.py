"""``furutalab experiment`` and ``furutalab reproduce``: the paper's figures and the whole report."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from furutalab.cli.common import params_of
from furutalab.errors import UsageError

__all__ = ["add_parsers"]


def cmd_experiment(args: argparse.Namespace) -> int:
    from furutalab.paper.experiments import EXPERIMENTS, metrics_table, run_experiment

    ctrls = args.controllers.split(",") if args.controllers else None
    exp = EXPERIMENTS[args.name]
    params = None if (exp.rig is not None and args.preset == "paper") else params_of(args)
    res = run_experiment(args.name, params, controllers=ctrls, out_dir=args.out, seeds=args.seeds)
    print(f"{exp.figure}: {exp.title}" + (f"  [{res.runs} seeds: mean ± std]" if res.runs > 1 else ""))
    print(metrics_table(res.metrics, (*exp.metrics, "fell_rate"), res.spread if res.runs > 1 else None))
    for what, path in res.files.items():
        print(f"wrote {what}: {path}")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from furutalab.paper.report import reproduce

    if args.seeds < 1:
        raise UsageError(f"--seeds must be >= 1, got {args.seeds}")
    res = reproduce(args.out, seeds=args.seeds, quick=args.quick, progress=not args.no_progress)
    counts = {v: sum(c["verdict"].startswith(v) for c in res["claims"]) for v in ("holds", "partly", "tie", "does not")}
    print(
        f"reproduced {len(res['scenarios'])} scenarios with {res['seeds']} seed(s) in {res['run_time_s']:.1f} s; "
        f"claims: {counts['holds']} hold, {counts['partly']} partly, {counts['tie']} tie, "
        f"{counts['does not']} do not hold"
    )
    out = Path(args.out)
    for f in ("index.html", "results.json", "claims.csv"):
        print(f"wrote {out / f}")
    return 0


def add_parsers(sub: Any) -> None:
    """Add this module's commands to the command line.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``furutalab`` parser's sub-commands (:func:`furutalab.cli.build_parser`).
    """
    from furutalab.catalog import EXPERIMENT_NAMES
    from furutalab.catalog import PARAM_PRESETS as PRESETS

    pe = sub.add_parser("experiment", help="run one of the paper's comparisons (figure + metrics table)")
    pe.add_argument("name", choices=sorted(EXPERIMENT_NAMES), help="experiment id, e.g. fig07_initial (Fig. 7)")
    pe.add_argument("--preset", default="paper", choices=sorted(PRESETS))
    pe.add_argument("--controllers", help="comma-separated controller list (default: the experiment's own)")
    pe.add_argument("--out", default="out", help="output directory (default: out)")
    pe.add_argument("--seeds", type=int, default=None, help="noise realisations on the rig (default 20)")
    pe.set_defaults(func=cmd_experiment)
    prp = sub.add_parser("reproduce", help="the whole paper: every scenario, a report in DIR/index.html")
    prp.add_argument("--out", default="out/report", help="output directory (default: out/report)")
    prp.add_argument("--seeds", type=int, default=20, help="noise seeds per rig experiment (default 20)")
    prp.add_argument("--quick", action="store_true", help="at most 4 seeds, lighter animation")
    prp.add_argument("--no-progress", action="store_true", help="no progress bar")
    prp.set_defaults(func=cmd_reproduce)
