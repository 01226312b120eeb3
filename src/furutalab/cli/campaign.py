"""``furutalab campaign`` and ``furutalab campaign-report``."""

from __future__ import annotations

import argparse
import sys
from typing import Any

__all__ = ["add_parsers"]


def cmd_campaign(args: argparse.Namespace) -> int:
    from furutalab.campaign.run import run_campaign
    from furutalab.campaign.spec import load_spec

    spec = load_spec(args.spec, design=args.design)
    out = args.out or f"out/campaigns/{spec.name}"
    s = run_campaign(spec, out, resume=args.resume, dask=args.dask, progress=not args.no_progress)
    print(f"{spec.name}: {s['runs']} runs in {s['chunks']} chunks ({s['ran']} run now) -> {out}")
    return 0


def cmd_campaign_report(args: argparse.Namespace) -> int:
    from furutalab.campaign.report import campaign_report

    page, data = campaign_report(args.dir, radius=args.radius, worst=args.worst_case)
    st = data["status"]
    if not data["complete"]:
        print(f"warning: incomplete campaign: {len(st['done'])} of {st['chunks']} chunks ({st['runs_done']} of "
              f"{st['runs']} runs) done; finish it with --resume", file=sys.stderr)  # fmt: skip
    for c, r in data["rates"].items():
        ci = f"  [{r['ci_lo']:.3f}, {r['ci_hi']:.3f}]" if data["random"] else "  (exact over the grid)"
        print(f"{c:12s} caught {r['caught']}/{r['runs']} = {r['rate']:.3f}{ci}; fell {r['fell']}, "
              f"neither {r['neither']}")  # fmt: skip
    for r in data["radius"].values():
        print(r["statement"])
    for w in data["worst_cases"]:
        print(f"{w['controller']:12s} worst case cost {w['cost']:.4g} (nominal {w['nominal_cost']:.4g}, "
              f"{w['outcome']}): errors {w['errors']}, start {w['start']}, group {w['group']}")  # fmt: skip
    print(f"wrote {page}")
    return 0


def add_parsers(sub: Any) -> None:
    """Add this module's commands to the command line.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``furutalab`` parser's sub-commands (:func:`furutalab.cli.build_parser`).
    """
    pc = sub.add_parser("campaign", help="a robustness campaign from a TOML spec (examples/campaigns/)")
    pc.add_argument("spec")
    pc.add_argument("--out", help="output directory (default out/campaigns/NAME)")
    pc.add_argument("--design", help="a tuned balance law (furutalab tune --tune balance) for the spec's entries "
                    "of its controller")  # fmt: skip
    pc.add_argument("--resume", action="store_true", help="run the chunks not yet (verified) written")
    pc.add_argument("--dask", help="local:N (a LocalCluster of N processes) or tcp://HOST:PORT")
    pc.add_argument("--no-progress", action="store_true")
    pc.set_defaults(func=cmd_campaign)
    pr = sub.add_parser("campaign-report", help="success rates, ROA maps, radius and worst cases of a campaign")
    pr.add_argument("dir")
    pr.add_argument("--radius", action="store_true", help="also the uncertainty radius (Clopper-Pearson bisection)")
    pr.add_argument("--worst-case", action="store_true", help="also a differential-evolution worst-case search")
    pr.set_defaults(func=cmd_campaign_report)
