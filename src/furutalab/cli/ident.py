"""``furutalab identify``, ``excite`` and ``validate``: identification from a simulated rig, your logs or real
QUARC recordings, excitations for your hardware, and twin validation."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from furutalab.errors import UsageError

__all__ = ["add_parsers"]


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
            raise UsageError(f"--quarc must be KIND=PATH with KIND one of {sorted(LAYOUTS)}, got {item!r}")
        if not Path(path).is_file():
            raise UsageError(f"--quarc {kind}: no such file {path!r}")
        files[kind] = path
    return files


def cmd_identify_quarc(args: argparse.Namespace) -> int:
    """``furutalab identify --quarc KIND=FILE ... | --example``: fit, replay, write the preset JSON."""
    from furutalab._io import staged_files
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
    data = {k: {n: r.to_dict() for n, r in d.items()} for k, d in reps.items()}
    with staged_files() as st:  # the three files replace their old versions together, or none does
        save_identification(res, st.path(out / "identification.json", "--out"))
        save_identification(res, st.path(out / "preset.json", "--out"), preset=True)
        st.write_text(out / "replay.json", json.dumps(data, indent=2))
    print("\n".join(f"wrote {p}" for p in st.committed))
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    """``furutalab validate --data FILE --kind KIND --rig PRESET ...``: replay a recording, score each rig."""
    from furutalab.ident.checks import check_recording
    from furutalab.ident.quarc import read_quarc
    from furutalab.ident.replay import replay
    from furutalab.plant.rig import Rig

    if not Path(args.data).is_file():
        raise UsageError(f"--data: no such file {args.data!r}")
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
    from furutalab.catalog import QUARC_KINDS, rig_names

    pv = sub.add_parser("validate", help="replay a real recording on rig presets: fit %% and RMSE per channel")
    pv.add_argument("--data", required=True, help="a QUARC CSV recording")
    pv.add_argument("--kind", required=True, choices=sorted(QUARC_KINDS), help="which experiment it records")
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


def cmd_identify_excitation(args: argparse.Namespace) -> int:
    """``furutalab identify --excitation EXC.csv --recorded REC.csv``: fit a recording of a designed excitation."""
    from furutalab._io import staged_files
    from furutalab.ident.checks import check_recording
    from furutalab.ident.excitefit import FIT_TARGETS, check_excitation_recording, fit_excitation, read_excitation
    from furutalab.ident.quarc import read_quarc
    from furutalab.ident.report import identification_report
    from furutalab.plant.rig import Rig

    if not args.recorded:
        raise UsageError("--excitation needs --recorded REC.csv: the QUARC recording of it (t,Vm,Im,theta_dot,theta)")
    if args.quarc or args.example or args.data or args.staircase_data or args.free_data:
        raise UsageError(
            "--excitation cannot be combined with --quarc, --example, --data, --staircase-data or --free-data"
        )
    for flag, path in (("--excitation", args.excitation), ("--recorded", args.recorded)):
        if not Path(path).is_file():
            raise UsageError(f"{flag}: no such file {path!r}")
    target, dt, volts = read_excitation(args.excitation)
    if target not in FIT_TARGETS:
        raise UsageError(
            f"--excitation was designed --for {target}; a voltage recording identifies {list(FIT_TARGETS)}"
        )
    base = Rig.preset(args.rig or "qube-servo-3")
    rec = read_quarc(args.recorded, "voltage-pulse", unit=args.unit)
    check_recording(rec, base)
    rec = check_excitation_recording(rec, volts, dt)
    fit = fit_excitation(rec, base, target, friction=args.arm_friction)
    print(identification_report({"designed excitation": fit}))
    with staged_files() as st:
        st.write_text(Path(args.out) / "identification.json", json.dumps(fit.to_dict(), indent=2))
    print("\n".join(f"wrote {p}" for p in st.committed))
    return 0


def cmd_identify(args: argparse.Namespace) -> int:
    from furutalab import ident
    from furutalab.plant.rig import Rig
    from furutalab.viz.plots import plot_identification

    if args.excitation or args.recorded:
        if not args.excitation:
            raise UsageError("--recorded needs --excitation EXC.csv: the file furutalab excite --for wrote")
        return cmd_identify_excitation(args)
    if args.quarc or args.example:
        if args.data or args.staircase_data or args.free_data:
            raise UsageError("--quarc/--example cannot be combined with --data, --staircase-data or --free-data")
        args.rig = args.rig or "qube-servo-3"
        return cmd_identify_quarc(args)
    args.rig = args.rig or "paper-rig"
    if args.actuator_lag is not None and not 0.0 <= args.actuator_lag < 1.0:
        raise UsageError(f"--actuator-lag must be in [0, 1) s, got {args.actuator_lag}")
    if args.delay_samples is not None and not 0 <= args.delay_samples <= 100:
        raise UsageError(f"--delay-samples must be in [0, 100], got {args.delay_samples}")

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from furutalab._io import atomic_write_text

    if args.staircase_data or args.free_data:
        from furutalab.plant.params import PendulumParams

        known = Rig.preset(args.rig).params if args.rig else PendulumParams.preset("paper")
        found = []
        if args.staircase_data:
            v, tau = ident.staircase_from_recording(ident.read_recording(args.staircase_data))
            import dataclasses

            tc, cs, _ = ident.fit_staircase(v, tau)
            found += [tc, dataclasses.replace(cs, name="c_staircase")]
        if args.free_data:
            rf = ident.read_recording(args.free_data)
            found += list(ident.fit_pendulum_viscous(rf, Rig(known, Rig.preset(args.rig).hardware)))
        if not args.data:
            print(ident.estimates_summary(found))
            atomic_write_text(out / "identification.json", json.dumps({e.name: e.to_dict() for e in found}, indent=2))
            print(f"wrote {out / 'identification.json'}")
            return 0
    else:
        found = []
    if args.data:
        rec = ident.read_recording(args.data)
        for key, flag in (("actuator_lag_s", args.actuator_lag), ("delay_samples", args.delay_samples)):
            if flag is not None:
                rec.meta[key] = float(flag)
        J, c, frf = ident.identify_frf(rec)
        print(f"identified from {args.data} ({rec.t.size} samples):")
        print(ident.estimates_summary([J, c, *found]))
        data = {"J_arm": J.to_dict(), "c": c.to_dict(), **{e.name: e.to_dict() for e in found}}
        atomic_write_text(out / "identification.json", json.dumps(data, indent=2))
        print(f"wrote {out / 'identification.json'}")
        return 0
    rig = Rig.preset(args.rig)
    res = ident.identify_rig(rig, seed=args.seed, kind=args.kind)
    print(f"identification on the simulated rig {args.rig!r} (seed {args.seed}):")
    print(res.table())
    data = {k: e.to_dict() for k, e in res.estimates.items()}
    data["params"] = res.params.to_dict()
    from furutalab._io import staged_files

    with staged_files() as st:  # the recordings, the JSON and the figure replace their old versions together
        for name, rec in res.recordings.items():
            ident.write_recording(st.path(out / f"ident_{name}.csv", "--out"), rec)
        st.write_text(out / "identification.json", json.dumps(data, indent=2))
        title = f"Signal-compression identification on {args.rig!r}"
        plot_identification(res, path=st.path(out / "identification.png", "--out"), title=title)
    print("\n".join(f"wrote {p}" for p in st.committed))
    return 0


def cmd_excite_design(args: argparse.Namespace) -> int:
    """``furutalab excite --rig R --for arm|motor|pendulum --out F``: the D-optimal voltage multisine."""
    import numpy as np

    from furutalab.ident.design import DURATION, design_excitation, expected_widths
    from furutalab.ident.excitefit import write_excitation
    from furutalab.plant.rig import Rig

    args.duration = DURATION[args.target] if args.duration is None else args.duration
    for flag in ("duration", "arm_range"):
        v = getattr(args, flag)
        if not (np.isfinite(v) and v > 0):
            raise UsageError(f"--{flag.replace('_', '-')} must be a positive number, got {v}")
    if args.v_max is not None and not (np.isfinite(args.v_max) and args.v_max > 0):
        raise UsageError(f"--v-max must be a positive number of volts, got {args.v_max}")
    if not 1e-4 <= args.dt <= 0.05 or args.duration / args.dt > 2**20:
        raise UsageError(f"--dt must be in [1e-4, 0.05] s with at most 2^20 samples, got {args.dt}")
    rig = Rig.preset(args.rig)
    if rig.hardware.actuator != "voltage":
        raise UsageError(f"--for designs a voltage excitation: --rig {args.rig!r} is not voltage-driven")
    if args.v_max is not None and args.v_max > rig.hardware.V_s:
        raise UsageError(f"--v-max must stay within the amplifier's {rig.hardware.V_s:g} V, got {args.v_max:g}")
    exc = design_excitation(
        rig, args.target, duration=args.duration, dt=args.dt, v_max=args.v_max, arm_range=args.arm_range
    )
    path = write_excitation(args.out, exc, args.rig)
    print(
        f"wrote {path}: {exc.volts.size} samples, peak {np.max(np.abs(exc.volts)):.3g} V, "
        f"{int(np.sum(exc.amplitudes > 1e-6))} lines"
    )
    w = expected_widths(rig, exc.volts, exc.dt, args.target)
    print(
        "expected 95 % half-widths on the simulated rig (white sensor noise; relative): "
        + ", ".join(f"{k} {100 * v:.3g} %" for k, v in w.items())
    )
    if args.target != "pendulum":
        print(
            f"play it open loop from rest, record t,Vm,Im,theta_dot,theta, then: furutalab identify --excitation "
            f"{path} --recorded REC.csv --rig {args.rig}"
        )
    return 0


def cmd_excite(args: argparse.Namespace) -> int:
    import numpy as np

    from furutalab import ident
    from furutalab.plant.rig import Rig

    if args.target:
        return cmd_excite_design(args)

    for flag in ("dt", "f_lo", "f_hi", "peak", "bias"):
        v = getattr(args, flag)
        if not np.isfinite(v):
            raise UsageError(f"--{flag.replace('_', '-')} must be finite, got {v}")
    if not 64 <= args.samples <= 2**22 or not 2 <= args.periods <= 1000 or args.samples * args.periods > 2**24:
        raise UsageError(
            f"--samples must be in [64, {2**22}] and --periods in [2, 1000], with samples x periods <= {2**24}; "
            f"got {args.samples} x {args.periods}"
        )
    lim = Rig.preset(args.rig).hardware.torque_limit
    if args.peak + abs(args.bias) > lim:
        raise UsageError(
            f"--peak + |--bias| must stay within the torque limit of the rig {args.rig!r}, {lim:.4g} N m; "
            f"got {args.peak:g} + {abs(args.bias):g} N m"
        )

    exc = ident.tsp(
        args.samples, args.dt, band=(args.f_lo, args.f_hi), peak=args.peak, kind=args.kind, periods=args.periods
    )
    u = exc.signal(args.bias)
    t = np.arange(u.size) * args.dt
    meta = {
        "dt": args.dt,
        "period_samples": float(exc.n),
        "periods": float(exc.periods),
        "band_lo_hz": args.f_lo,
        "band_hi_hz": args.f_hi,
        "bias_nm": args.bias,
    }
    rec = ident.Recording(t=t, u=u, theta=np.zeros_like(t), phi=np.zeros_like(t), meta=meta)
    print(
        f"wrote {ident.write_recording(args.out, rec)}: {exc.periods} periods of {exc.n} samples, "
        f"{args.f_lo:g}-{args.f_hi:g} Hz, peak {args.peak:g} N m + bias {args.bias:g} N m "
        "(replace the theta, phi columns with your measurements)"
    )
    return 0


def add_parsers(sub: Any) -> None:
    """Add this module's commands to the command line.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``furutalab`` parser's sub-commands (:func:`furutalab.cli.build_parser`).
    """
    from furutalab.catalog import rig_names

    pid = sub.add_parser(
        "identify", help="identification: a simulated rig, your own logs (--data), or real QUARC recordings (--quarc)"
    )
    pid.add_argument("--data", help="CSV of a TSP experiment: t,u,theta,phi in s, N m, rad, rad")
    pid.add_argument("--staircase-data", help="CSV of a velocity staircase (# hold_s, # levels): T_c and c")
    pid.add_argument("--free-data", help="CSV of a free oscillation, arm locked: J_pen and b_p (m, l from --rig)")
    pid.add_argument(
        "--quarc",
        action="append",
        metavar="KIND=FILE",
        help="a real QUARC recording (kinds: free-oscillation, "
        "cable-return, voltage-pulse); repeat for each; the rig's datasheet preset is --rig",
    )
    pid.add_argument("--example", action="store_true", help="the shipped QUBE-Servo 3 recordings (as --quarc)")
    pid.add_argument(
        "--rig",
        default=None,
        choices=rig_names(),
        help="simulated rig to identify (default paper-rig; qube-servo-3 with --quarc)",
    )
    pid.add_argument(
        "--excitation", help="an excitation written by furutalab excite --for (with --recorded: identify from it)"
    )
    pid.add_argument("--recorded", help="with --excitation: the QUARC recording of it (t,Vm,Im,theta_dot,theta)")
    pid.add_argument(
        "--arm-friction",
        default="auto",
        choices=["auto", "viscous", "coulomb+viscous"],
        help="with --excitation: the arm friction law fitted (auto: the better held-out fit)",
    )
    pid.add_argument("--unit", choices=["deg", "rad"], help="with --excitation: unit of the recorded angle")
    pid.add_argument("--seed", type=int, default=0)
    pid.add_argument("--kind", default="log", choices=["lin", "log"], help="TSP group delay")
    pid.add_argument("--actuator-lag", type=float, help="known actuator lag [s] (overrides the file)")
    pid.add_argument("--delay-samples", type=int, help="known computation delay [samples] (overrides the file)")
    pid.add_argument("--out", default="out", help="output directory")
    pid.set_defaults(func=cmd_identify)
    pex = sub.add_parser("excite", help="write a TSP excitation as CSV, to run on real hardware")
    pex.add_argument("--out", required=True, help="output .csv")
    pex.add_argument("--samples", type=int, default=8192, help="samples per period")
    pex.add_argument("--periods", type=int, default=5)
    pex.add_argument("--dt", type=float, default=1e-3, help="sample time [s]")
    pex.add_argument("--f-lo", type=float, default=0.2, help="band start [Hz]")
    pex.add_argument("--f-hi", type=float, default=10.0, help="band end [Hz]")
    pex.add_argument("--peak", type=float, default=1.0, help="peak torque of the sweep [N m]")
    pex.add_argument("--bias", type=float, default=0.0, help="constant bias torque [N m] (T_c + c v0)")
    pex.add_argument("--kind", default="log", choices=["lin", "log"])
    pex.add_argument("--rig", default="paper-rig", choices=rig_names(), help="the rig it is for (its torque limit)")
    pex.add_argument(
        "--for",
        dest="target",
        choices=["arm", "motor", "pendulum"],
        help="a D-optimal voltage multisine for what this recording should identify (a voltage-driven --rig); "
        "writes t,Vm",
    )
    pex.add_argument(
        "--duration", type=float, help="with --for: the record length [s] (default 44.64 for the arm, else 4.464)"
    )
    pex.add_argument("--v-max", type=float, help="with --for: the voltage peak [V] (default 0.7 x the supply)")
    pex.add_argument("--arm-range", type=float, default=1.2, help="with --for: the arm's largest excursion [rad]")
    pex.set_defaults(func=cmd_excite)
    add_validate(sub)
