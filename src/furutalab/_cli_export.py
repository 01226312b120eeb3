"""Command-line piece for ``furutalab export``: a designed controller as C."""

from __future__ import annotations

import argparse
from typing import Any


def _usage(msg: str) -> Exception:
    from furutalab.cli import UsageError

    return UsageError(msg)


def _load_params(path: str) -> Any:
    from furutalab._io import read_toml
    from furutalab.errors import ParameterError
    from furutalab.plant.params import PendulumParams

    try:
        data = read_toml(path, "--params")
    except ParameterError as exc:
        raise _usage(str(exc)) from None
    return PendulumParams.from_dict(data)


def cmd_export(args: argparse.Namespace) -> int:
    """Build the controller for the rig or parameters, write furuta_ctrl.h/.c, print the cost report."""
    from furutalab.codegen import export_c
    from furutalab.control.controllers import build
    from furutalab.control.swingup import build_swingup
    from furutalab.plant.params import PendulumParams
    from furutalab.plant.rig import Rig

    if not args.dt > 0 or not args.dt < 1:
        raise _usage(f"--dt must be in (0, 1) s, got {args.dt}")
    if args.rig and args.params:
        raise _usage("give --rig or --params, not both")
    rig = Rig.preset(args.rig) if args.rig else None
    params = rig.params if rig else (_load_params(args.params) if args.params else PendulumParams.preset("paper"))
    hw = rig.hardware if rig else None
    if args.design:  # a tuned design (furutalab tune) for its own rig
        from furutalab.tune.design_file import load_design

        d = load_design(args.design)
        if args.rig or args.params or d.controller != args.controller or (d.swing is not None) != args.swingup:
            raise _usage(
                f"--design {args.design!r} is {d.controller!r} on {d.rig!r}"
                f"{' with --swingup' if d.swing is not None else ''}: give those (and no --rig or --params)"
            )
        params, ctrl = d.rig_model().params, d.build(dt=args.dt)
    elif args.swingup:
        ctrl = build_swingup(args.controller, params, rig=hw, dt=args.dt)
    else:
        ctrl = build(args.controller, params, dt=args.dt, rig=hw)
    prov = {"controller": ctrl.name, "rig": args.rig or "none (the nominal plant)", "params": params.to_dict()}
    if args.design:
        prov = {**prov, "rig": d.rig, "design": str(args.design), "design_provenance": d.provenance}
    cmd = (
        "furutalab export "
        + " ".join(
            f"--{k.replace('_', '-')} {v}"
            for k, v in vars(args).items()
            if k not in ("func", "command", "debug", "swingup") and v
        )
        + (" --swingup" if args.swingup else "")
    )
    res = export_c(ctrl, args.out, precision=args.precision, dt=args.dt, provenance=prov, command=cmd)
    c = res.cost
    print(f"wrote {res.header}")
    print(f"wrote {res.source}")
    calls = ", ".join(f"{k} {v}" for k, v in c["transcendental_calls"].items() if v) or "none"
    print(
        f"per step ({c['precision']}): about {c['flops']} flops, transcendental calls: {calls}; "
        f"state {c['state_bytes']} B, constants {c['constant_bytes']} B"
    )
    return 0


def add_export(sub: Any) -> None:
    from furutalab.codegen import PRECISIONS
    from furutalab.control.controllers import CONTROLLER_NAMES
    from furutalab.plant.rig import rig_names

    pe = sub.add_parser("export", help="write a designed controller as C99 (furuta_ctrl.h/.c) for a microcontroller")
    pe.add_argument("--controller", required=True, choices=CONTROLLER_NAMES)
    pe.add_argument("--rig", choices=rig_names(), help="design for this rig preset (its sensor filter and limits)")
    pe.add_argument("--params", help="design for these parameters: a TOML file of PendulumParams fields")
    pe.add_argument("--swingup", action="store_true", help="with the energy swing-up and catch supervisor")
    pe.add_argument("--design", help="a tuned design file (furutalab tune --out) for its rig")
    pe.add_argument("--dt", type=float, default=1e-3, help="sample time of the target loop [s] (default 1e-3)")
    pe.add_argument("--precision", choices=PRECISIONS, default="float64")
    pe.add_argument("--out", required=True, help="output directory")
    pe.set_defaults(func=cmd_export)
