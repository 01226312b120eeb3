"""``furutalab tune``: automatic swing-up and balance design for a rig, written as a design file (docs/tuning.md)."""

from __future__ import annotations

import argparse
from dataclasses import replace
from typing import Any

from furutalab.errors import ParameterError, UsageError

__all__ = ["add_parsers"]


def cmd_tune(args: argparse.Namespace) -> int:
    from furutalab.tune.design_file import save_design
    from furutalab.tune.objective import Task
    from furutalab.tune.search import tune

    if args.tune != "balance" and not args.swingup:
        raise UsageError(f"--tune {args.tune} needs --swingup (it tunes the swing-up gains and catch region); "
                         "--tune balance tunes the balance law alone (docs/tuning.md)")  # fmt: skip
    for flag, value, lo, hi in (
        ("--generations", args.generations, 1, 1000),
        ("--popsize", args.popsize, 2, 100),
        ("--runs", args.runs, 1, 10_000),
    ):
        if not lo <= value <= hi:
            raise UsageError(f"{flag} must be an integer in [{lo}, {hi}], got {value}")
    if not 0.5 <= args.t_final <= 60.0:
        raise UsageError(f"--t-final must be in [0.5, 60] s, got {args.t_final}")
    k = round(args.dt * 1000)
    if not (1 <= k <= 20 and abs(k - args.dt * 1000) < 1e-9):
        raise UsageError(f"--dt must be a whole number of milliseconds in [0.001, 0.02] s, got {args.dt}")
    if abs(round(args.t_final / args.dt) * args.dt - args.t_final) > 1e-9 * args.t_final:
        raise UsageError(f"--t-final must be a whole number of --dt samples ({args.dt} s), got {args.t_final}")
    from furutalab._io import check_file_target
    from furutalab.plant.rig_file import load_rig, rig_label

    try:  # a preset or a rig file, checked before any work
        load_rig(args.rig, "--rig")
    except ParameterError as e:
        raise UsageError(str(e)) from None
    args.rig = rig_label(args.rig)
    check_file_target("--out", args.out)
    base = _base_design(args)
    if not all(abs(v) <= 4.0 for v in args.also_from):
        raise UsageError(f"--also-from must be angles in [-4, 4] rad, got {args.also_from}")
    task = Task(runs=args.runs, t_final=args.t_final, extra_starts=tuple(args.also_from), dt=args.dt)
    d = tune(args.rig, args.controller, what=args.tune, base=base, seed=args.seed, generations=args.generations,
             popsize=args.popsize, task=task, progress=not args.no_progress)  # fmt: skip
    if base is not None:
        d.provenance["base"] = str(args.base)
    if not args.swingup:
        d = replace(d, swing=None)
    out = save_design(d, args.out)
    o = d.objective
    if "balance_total" in o:
        print(f"{args.controller}'s balance on {args.rig}: objective {o['balance_untuned_total']:.4g} -> "
              f"{o['balance_total']:.4g} (worst stability degree over the parameter box "
              f"{o['balance_untuned_sigma_worst']:.3g} -> {o['balance_sigma_worst']:.3g} 1/s)")  # fmt: skip
    if "total" in o:
        print(f"{args.controller} on {args.rig}: objective {o['untuned_total']:.4g} -> {o['total']:.4g} "
              f"(success {o['untuned_success']:.2f} -> {o['success']:.2f}, catch {o['catch_time_s']:.2f} s, "
              f"arm {o['arm_excursion']:.2f} of its range)")  # fmt: skip
    print(f"-> {out}")
    return 0


def _base_design(args: argparse.Namespace) -> Any:
    """``--base``, loaded and checked against ``--rig``, ``--controller`` and ``--tune``."""
    from furutalab.tune.design_file import load_design

    if args.base is None:
        if args.tune == "balance" and args.swingup:
            raise UsageError("--tune balance --swingup needs --base DESIGN with the swing-up to keep")
        return None
    b = load_design(args.base)
    if (b.rig, b.controller) != (args.rig, args.controller):
        raise UsageError(f"--base must be a design for --rig {args.rig} and --controller {args.controller}, "
                         f"got one for {b.rig} and {b.controller}: {args.base}")  # fmt: skip
    if args.tune == "balance" and args.swingup and b.swing is None:
        raise UsageError(f"--tune balance --swingup needs a --base design with a swing-up, got {args.base}")
    return b


def add_parsers(sub: Any) -> None:
    """Add ``furutalab tune`` to the command line.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``furutalab`` parser's sub-commands (:func:`furutalab.cli.build_parser`).
    """
    from furutalab.catalog import CONTROLLER_NAMES, rig_names

    pt = sub.add_parser("tune", help="tune a controller's swing-up for a rig (differential evolution)")
    pt.add_argument("--rig", required=True, metavar="PRESET-OR-FILE",
                    help=f"a rig preset ({', '.join(rig_names())}) or a rig file (.json: identification.json of "
                    "furutalab identify --out, or a bring-up's 03-identify/rig.json)")  # fmt: skip
    pt.add_argument("--controller", default="lq", choices=CONTROLLER_NAMES, help="the balance law")
    pt.add_argument("--swingup", action="store_true", help="the design swings up (needed to tune the swing-up)")
    pt.add_argument("--tune", default="swingup", choices=("swingup", "balance", "both"),
                    help="what to tune: the swing-up and catch, the balance law, or both (balance first)")
    pt.add_argument("--base", help="a design file whose untuned part is kept and whose tuned part is the start")
    pt.add_argument("--out", default="design.toml", help="design file to write (default design.toml)")
    pt.add_argument("--seed", type=int, default=0)
    pt.add_argument("--generations", type=int, default=10, help="differential-evolution generations")
    pt.add_argument("--popsize", type=int, default=4, help="population per search dimension")
    pt.add_argument("--runs", type=int, default=8, help="runs per evaluation (+-10 %% parameter error each)")
    pt.add_argument("--t-final", type=float, default=6.0, help="run length of an evaluation [s]")
    pt.add_argument("--also-from", type=float, nargs="*", default=[],
                    help="swing-up: also start runs from these pendulum angles [rad] (e.g. 3.0916 = pi - 0.05)")
    pt.add_argument("--dt", type=float, default=1e-3,
                    help="the controller's sample time [s], whole milliseconds up to 0.02 (default 0.001; 0.01 for "
                         "an agent at 100 Hz): the design is tuned for that rate")  # fmt: skip
    pt.add_argument("--no-progress", action="store_true")
    pt.set_defaults(func=cmd_tune)
