"""``furutalab tune``: automatic swing-up design for a rig, written as a design file (docs/tuning.md)."""

from __future__ import annotations

import argparse
from typing import Any

from furutalab.errors import UsageError

__all__ = ["add_parsers"]


def cmd_tune(args: argparse.Namespace) -> int:
    from furutalab.tune.design_file import save_design
    from furutalab.tune.objective import Task
    from furutalab.tune.search import tune

    if not args.swingup:
        raise UsageError("tune needs --swingup: it tunes the swing-up gains and catch region (docs/tuning.md)")
    for flag, value, lo, hi in (
        ("--generations", args.generations, 1, 1000),
        ("--popsize", args.popsize, 2, 100),
        ("--runs", args.runs, 1, 10_000),
    ):
        if not lo <= value <= hi:
            raise UsageError(f"{flag} must be an integer in [{lo}, {hi}], got {value}")
    if not 0.5 <= args.t_final <= 60.0:
        raise UsageError(f"--t-final must be in [0.5, 60] s, got {args.t_final}")
    from furutalab._io import check_file_target

    check_file_target("--out", args.out)
    task = Task(runs=args.runs, t_final=args.t_final)
    d = tune(args.rig, args.controller, seed=args.seed, generations=args.generations, popsize=args.popsize,
             task=task, progress=not args.no_progress)  # fmt: skip
    out = save_design(d, args.out)
    o = d.objective
    print(f"{args.controller} on {args.rig}: objective {o['untuned_total']:.4g} -> {o['total']:.4g} "
          f"(success {o['untuned_success']:.2f} -> {o['success']:.2f}, catch {o['catch_time_s']:.2f} s, "
          f"arm {o['arm_excursion']:.2f} of its range) -> {out}")  # fmt: skip
    return 0


def add_parsers(sub: Any) -> None:
    """Add ``furutalab tune`` to the command line.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``furutalab`` parser's sub-commands (:func:`furutalab.cli.build_parser`).
    """
    from furutalab.catalog import CONTROLLER_NAMES, rig_names

    pt = sub.add_parser("tune", help="tune a controller's swing-up for a rig (differential evolution)")
    pt.add_argument("--rig", required=True, choices=rig_names())
    pt.add_argument("--controller", default="lq", choices=CONTROLLER_NAMES, help="the balance law")
    pt.add_argument("--swingup", action="store_true", help="tune the swing-up and catch (required)")
    pt.add_argument("--out", default="design.toml", help="design file to write (default design.toml)")
    pt.add_argument("--seed", type=int, default=0)
    pt.add_argument("--generations", type=int, default=10, help="differential-evolution generations")
    pt.add_argument("--popsize", type=int, default=4, help="population per search dimension")
    pt.add_argument("--runs", type=int, default=8, help="runs per evaluation (+-10 %% parameter error each)")
    pt.add_argument("--t-final", type=float, default=6.0, help="run length of an evaluation [s]")
    pt.add_argument("--no-progress", action="store_true")
    pt.set_defaults(func=cmd_tune)
