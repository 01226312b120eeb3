"""Command-line piece for ``furutalab export``: a designed controller as C."""

from __future__ import annotations

import argparse
import math
from typing import Any

from furutalab.errors import UsageError

__all__ = ["add_parsers"]


def _load_params(path: str, base: Any) -> Any:
    """The fields in the TOML file ``path`` merged onto ``base`` (the rig's or the paper's parameters)."""
    from furutalab._io import read_toml
    from furutalab.errors import ParameterError

    try:
        return base.replace(**read_toml(path, "--params"))
    except ParameterError as exc:
        raise UsageError(f"--params {path}: {exc}") from None


def cmd_export(args: argparse.Namespace) -> int:
    """Build the controller for the rig or parameters, write furuta_ctrl.h/.c, print the cost report."""
    from furutalab.codegen import export_c
    from furutalab.control.controllers import build
    from furutalab.control.swingup import build_swingup
    from furutalab.plant.params import PendulumParams
    from furutalab.plant.rig import Rig

    if not args.dt > 0 or not args.dt < 1:
        raise UsageError(f"--dt must be in (0, 1) s, got {args.dt}")
    if args.vectors is not None and not 1 <= args.vectors <= 100_000:
        raise UsageError(f"--vectors must be in [1, 100000], got {args.vectors}")
    if args.pil and not args.vectors:
        raise UsageError("--pil needs --vectors N (the self-test replays the test vectors on the target)")
    from furutalab.codegen.c import check_prefix
    from furutalab.errors import ParameterError

    try:
        check_prefix(args.prefix)
    except ParameterError as exc:
        raise UsageError(f"--prefix: {exc}") from None
    rig = Rig.preset(args.rig) if args.rig else None
    params = rig.params if rig else PendulumParams.preset("paper")
    if args.params:
        params = _load_params(args.params, params)
    hw = rig.hardware if rig else None
    if args.design:  # a tuned design (furutalab tune) for its own rig
        from furutalab.tune.design_file import load_design

        d = load_design(args.design)
        if args.rig or args.params or d.controller != args.controller or (d.swing is not None) != args.swingup:
            raise UsageError(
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
            if k not in ("func", "command", "debug", "swingup", "pil")
            and v
            and not (k == "prefix" and v == "furuta_ctrl")
        )
        + (" --swingup" if args.swingup else "")
    )
    res = export_c(
        ctrl, args.out, precision=args.precision, dt=args.dt, provenance=prov, command=cmd, prefix=args.prefix
    )
    c = res.cost
    print(f"wrote {res.header}")
    print(f"wrote {res.source}")
    x0 = (0.0, math.pi - 0.05, 0.0, 0.0) if args.swingup else (0.0, 0.1, 0.0, 0.0)
    if args.vectors:
        from furutalab.codegen.pil import export_test_vectors

        kw = {"precision": args.precision, "prefix": args.prefix, "x0": x0}
        print(f"wrote {export_test_vectors(ctrl, params, args.out, args.vectors, **kw)}")
    _print_costs(ctrl, params, args, x0)
    print(f"state {c['state_bytes']} B (sizeof), constants {c['constant_bytes']} B")
    if args.pil:
        from furutalab.codegen.pil import check_on_target
        from furutalab.errors import ParameterError

        try:
            run = check_on_target(args.out, args.vectors, prefix=args.prefix)
        except ParameterError as exc:
            raise UsageError(f"--pil: {exc}") from None
        print(
            f"on the emulated Cortex-M4F (QEMU mps2-an386): {run.per_step:.0f} instructions per step; "
            f"selftest: {run.mismatches} mismatches in {run.steps} steps, largest difference {run.max_error:.3g} N m"
        )
        return 0 if run.mismatches == 0 else 1
    return 0


def _print_costs(ctrl: Any, params: Any, args: argparse.Namespace, x0: Any) -> None:
    """The flops of one step by kind, counted from the generated program over closed-loop samples."""
    from furutalab.codegen.flops import count_flops, cxx_compiler
    from furutalab.codegen.pil import reference_vectors

    if cxx_compiler() is None:
        print("flops: not counted (no C++ compiler: install g++ or clang++, or set CXX)")
        return
    n = min(args.vectors or 300, 2000)
    y = reference_vectors(ctrl, params, n, x0)[0]
    f = count_flops(args.out, ctrl, y, prefix=args.prefix)
    mean = ", ".join(f"{k} {v:.4g}" for k, v in f["mean"].items() if v)
    most = ", ".join(f"{k} {v:.0f}" for k, v in f["max"].items() if v)
    print(f"flops per step ({args.precision}, counted from {args.prefix}.c over {n} closed-loop samples): {mean}")
    print(f"  largest in one step: {most}")


def add_parsers(sub: Any) -> None:
    """Add this module's commands to the command line.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``furutalab`` parser's sub-commands (:func:`furutalab.cli.build_parser`).
    """
    from furutalab.catalog import CONTROLLER_NAMES, PRECISIONS, rig_names

    pe = sub.add_parser("export", help="write a designed controller as C99 (furuta_ctrl.h/.c) for a microcontroller")
    pe.add_argument("--controller", required=True, choices=CONTROLLER_NAMES)
    pe.add_argument("--rig", choices=rig_names(), help="design for this rig preset (its sensor filter and limits)")
    pe.add_argument(
        "--params", help="a TOML file of PendulumParams fields, merged onto the rig's (or the paper's) parameters"
    )
    pe.add_argument("--swingup", action="store_true", help="with the energy swing-up and catch supervisor")
    pe.add_argument("--design", help="a tuned design file (furutalab tune --out) for its rig")
    pe.add_argument("--dt", type=float, default=1e-3, help="sample time of the target loop [s] (default 1e-3)")
    pe.add_argument("--precision", choices=PRECISIONS, default="float64")
    pe.add_argument("--out", required=True, help="output directory")
    pe.add_argument("--prefix", default="furuta_ctrl", help="C name of the files and symbols (default furuta_ctrl)")
    pe.add_argument(
        "--vectors",
        type=int,
        metavar="N",
        help="also write <prefix>_test.c: N closed-loop test vectors and <prefix>_selftest() (float32: needs cc)",
    )
    pe.add_argument(
        "--pil",
        action="store_true",
        help="also run the export and its test vectors on an emulated Cortex-M4F (QEMU) and print its instructions "
        "per step (needs --vectors, arm-none-eabi-gcc and qemu-system-arm)",
    )
    pe.set_defaults(func=cmd_export)
