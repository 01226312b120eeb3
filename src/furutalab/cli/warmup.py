"""``furutalab warmup``: compile every kernel into the cache now."""

from __future__ import annotations

import argparse
from typing import Any

from furutalab.errors import UsageError

__all__ = ["add_parsers"]


def cmd_warmup(args: argparse.Namespace) -> int:
    import time

    from furutalab._jit import cache_root
    from furutalab.sim.warmup import warmup

    t0 = time.perf_counter()
    n = 0
    for name, seconds in warmup(only=args.only):
        n += 1
        if not args.quiet:
            print(f"  {name:60s} {seconds:6.1f} s", flush=True)
    if n == 0:
        raise UsageError(f"--only {args.only!r} matches no case (see furutalab warmup)")
    print(f"warm: {n} cases in {time.perf_counter() - t0:.1f} s; kernel cache {cache_root()}")
    return 0


def add_parsers(sub: Any) -> None:
    """Add this module's commands to the command line.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``furutalab`` parser's sub-commands (:func:`furutalab.cli.build_parser`).
    """

    pw = sub.add_parser("warmup", help="compile every kernel into the cache now (make demo / make test do it)")
    pw.add_argument("--only", help="only the cases whose name contains this text")
    pw.add_argument("--quiet", action="store_true", help="print the total only")
    pw.set_defaults(func=cmd_warmup)
