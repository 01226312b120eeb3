"""``furutalab bringup``: from an unknown rig to a tuned, verified controller (docs/bringup.md)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from furutalab.errors import UsageError

__all__ = ["add_parsers"]


def _emulated(spec: str) -> tuple[int, str]:
    from furutalab.catalog import RIG_NAMES

    parts = spec.split(":")
    try:
        seed = int(parts[1])
    except (IndexError, ValueError):
        raise UsageError(f"--device emulated:SEED[:PRESET] needs an integer seed >= 0, got {spec!r}") from None
    preset = parts[2] if len(parts) > 2 else "qube-servo-3"
    if seed < 0 or len(parts) > 3 or preset not in RIG_NAMES:
        raise UsageError(f"--device emulated:SEED[:PRESET] needs a seed >= 0 and a preset of {list(RIG_NAMES)}, "
                         f"got {spec!r}")  # fmt: skip
    return seed, preset


def _check(args: argparse.Namespace) -> tuple[int, str] | None:
    """Every argument checked before any work; returns (seed, preset) of an emulated rig."""
    from furutalab.catalog import RIG_NAMES

    emulated = None
    if args.device.startswith("emulated:"):
        emulated = _emulated(args.device)
    elif not args.device.startswith("serial:") or not args.device[7:]:
        raise UsageError(f"--device must be emulated:SEED[:PRESET] or serial:PORT, got {args.device!r}")
    if args.rig is not None and args.rig not in RIG_NAMES:
        raise UsageError(f"--rig must be a datasheet preset of {list(RIG_NAMES)}, got {args.rig!r}")
    if not 12.0 <= args.seconds <= 600.0:
        raise UsageError(f"--seconds must be in [12, 600] s (a catch and {10:g} s of balance), got {args.seconds}")
    if emulated is None and args.yes:
        raise UsageError("--yes runs unattended only on an emulated rig (emulated:SEED); a real rig's hand steps "
                         "need the operator")  # fmt: skip
    if emulated is None and not sys.stdin.isatty():
        raise UsageError("bringup asks the operator for each hand step, but stdin is not a terminal; run it from a "
                         "terminal")  # fmt: skip
    if emulated is not None and (args.counts or args.signs != "1,1"):
        raise UsageError("--counts and --signs are for a serial rig; the emulated rig has the preset's encoders")
    if emulated is not None and not args.yes and not sys.stdin.isatty():
        raise UsageError("stdin is not a terminal: give --yes to run the emulated rig unattended")
    return emulated


def _pair(flag: str, text: str, ok: Any, rule: str) -> tuple[int, int]:
    try:
        a, p = (int(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"{flag} must be two integers A,P (arm, pendulum), got {text!r}") from None
    if not (ok(a) and ok(p)):
        raise UsageError(f"{flag} must be two integers A,P, each {rule}, got {text!r}")
    return a, p


def cmd_bringup(args: argparse.Namespace) -> int:
    counts = _pair("--counts", args.counts, lambda v: v >= 4, ">= 4") if args.counts else None
    signs = _pair("--signs", args.signs, lambda v: v in (1, -1), "+1 or -1")
    emulated = _check(args)
    from furutalab.bringup import device
    from furutalab.bringup.pipeline import bringup
    from furutalab.plant.rig import Rig

    kw = {"controller": args.controller, "seconds": args.seconds, "budget": args.budget, "seed": args.seed}
    if emulated is not None:
        seed, preset = emulated
        if args.rig and args.rig != preset:
            raise UsageError(f"--rig {args.rig!r} differs from the emulated rig's preset {preset!r}")
        with device.Emulated(seed, preset) as rig:
            if not args.yes:  # the operator confirms each hand step the emulated hand then does
                rig = device.confirmed(rig, device.operator_hand())
            done = bringup(args.out, rig, base=preset, **kw)
    else:
        base_name = args.rig or "qube-servo-3"
        base = Rig.preset(base_name)
        hand = device.operator_hand()  # --yes was refused for a real rig above
        enc = base.hardware.encoder_counts
        counts = counts or (enc if isinstance(enc, tuple) else (4096, 4096))
        rig = device.serial_rig(args.device[7:], base, counts=counts, signs=signs, hand=hand)
        done = bringup(args.out, rig, base=base_name, **kw)
    print(f"bring-up complete: {args.out}/{len(done):02d}-report/report.html")
    return 0


def add_parsers(sub: Any) -> None:
    """Add ``furutalab bringup`` to the command line.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``furutalab`` parser's sub-commands (:func:`furutalab.cli.build_parser`).
    """
    pb = sub.add_parser("bringup", help="bring up a rig: record, identify, tune, certify, run, export, report")
    pb.add_argument("--device", required=True, help="serial:PORT, or emulated:SEED[:PRESET] (an emulated unknown rig)")
    pb.add_argument("--rig", help="the rig's datasheet preset (default: qube-servo-3, or the emulated rig's)")
    pb.add_argument("--controller", default="lq", choices=["lq", "ofsmc_do"], help="the balance law")
    pb.add_argument("--out", required=True, help="bring-up directory (a rerun resumes it)")
    pb.add_argument("--yes", action="store_true", help="unattended (an emulated rig: no hand steps to ask)")
    pb.add_argument("--seconds", type=float, default=20.0, help="length of the swing-up run [s]")
    pb.add_argument("--budget", choices=["small", "standard"], default="standard", help="tuning and certification")
    pb.add_argument("--seed", type=int, default=0, help="seed of the tuner and the campaign")
    pb.add_argument("--counts", help="serial rig: encoder counts per revolution A,P (default: the preset's)")
    pb.add_argument("--signs", default="1,1", help="serial rig: encoder directions (+1 or -1) A,P")
    pb.set_defaults(func=cmd_bringup)
