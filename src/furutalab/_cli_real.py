"""Command-line pieces for real recordings: ``identify --quarc`` and ``validate``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any


def _Usage(msg: str) -> Exception:  # noqa: N802 - reads as the exception it makes
    from furutalab.cli import UsageError

    return UsageError(msg)


def quarc_files(args: argparse.Namespace) -> dict[str, str | Path]:
    """``{kind: path}`` from ``--quarc KIND=PATH`` flags and ``--example``."""
    from furutalab.data import qube_servo_3
    from furutalab.ident.quarc import LAYOUTS

    files: dict[str, str | Path] = {}
    if args.example:
        files.update({k: qube_servo_3(k) for k in LAYOUTS})
    for item in args.quarc or []:
        kind, sep, path = item.partition("=")
        if not sep or kind not in LAYOUTS or not path:
            raise _Usage(f"--quarc must be KIND=PATH with KIND one of {sorted(LAYOUTS)}, got {item!r}")
        if not Path(path).is_file():
            raise _Usage(f"--quarc {kind}: no such file {path!r}")
        files[kind] = path
    return files


def cmd_identify_quarc(args: argparse.Namespace) -> int:
    """``furutalab identify --quarc KIND=FILE ... | --example``: fit, replay, write the preset JSON."""
    from furutalab._io import atomic_write_text
    from furutalab.ident.qube import identify_qube, replay_all, save_identification
    from furutalab.ident.report import identification_report
    from furutalab.plant.rig import Rig

    files = quarc_files(args)
    base = Rig.preset(args.rig)
    out = Path(args.out)
    res = identify_qube(files, base)
    print(identification_report(res.fits))
    reps = replay_all(files, {args.rig: base, "identified": res.rig})
    print("\nreplay (fit %, RMSE):")
    for d in reps.values():
        for r in d.values():
            print("  " + r.summary().replace("\n", "\n  "))
    out.mkdir(parents=True, exist_ok=True)
    print(f"wrote {save_identification(res, out / 'identification.json')}")
    print(f"wrote {save_identification(res, out / 'preset.json', preset=True)}")
    data = {k: {n: r.to_dict() for n, r in d.items()} for k, d in reps.items()}
    print(f"wrote {atomic_write_text(out / 'replay.json', json.dumps(data, indent=2))}")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    """``furutalab validate --data FILE --kind KIND --rig PRESET ...``: replay a recording, score each rig."""
    from furutalab.ident.checks import check_recording
    from furutalab.ident.quarc import read_quarc
    from furutalab.ident.replay import replay
    from furutalab.plant.rig import Rig

    if not Path(args.data).is_file():
        raise _Usage(f"--data: no such file {args.data!r}")
    rigs = {name: Rig.preset(name) for name in (args.rig or ["qube-servo-3", "qube-servo-3-identified"])}
    rec = read_quarc(args.data, args.kind, unit=args.unit)
    check_recording(rec, next(iter(rigs.values())))
    results = [replay(rec, rig, rig_name=name, start=args.start) for name, rig in rigs.items()]
    for r in results:
        print(r.summary())
    if args.plot:
        from furutalab.viz.plots import plot_replays

        print(f"wrote {plot_replays(results, args.plot)}")
    if args.json:
        from furutalab._io import atomic_write_text

        print(f"wrote {atomic_write_text(args.json, json.dumps([r.to_dict() for r in results], indent=2))}")
    return 0


def add_validate(sub: Any) -> None:
    from furutalab.ident.quarc import LAYOUTS
    from furutalab.plant.rig import rig_names

    pv = sub.add_parser("validate", help="replay a real recording on rig presets: fit % and RMSE per channel")
    pv.add_argument("--data", required=True, help="a QUARC CSV recording")
    pv.add_argument("--kind", required=True, choices=sorted(LAYOUTS), help="which experiment it records")
    pv.add_argument("--rig", action="append", choices=rig_names(), help="rig preset (repeat to compare)")
    pv.add_argument("--unit", choices=["deg", "rad"], help="unit of the angle columns (default: from the steps)")
    pv.add_argument(
        "--start",
        choices=["fitted", "recorded"],
        default="fitted",
        help="replay from the start state fitted to the recording (default) or from its raw first sample",
    )
    pv.add_argument("--plot", help="write an overlay of recorded and simulated traces (.png/.pdf/.svg)")
    pv.add_argument("--json", help="write the scores as JSON")
    pv.set_defaults(func=cmd_validate)
