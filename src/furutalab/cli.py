"""Command line: ``furutalab reproduce | info | simulate | experiment | dob-analysis | animate | identify | excite |
validate | export | run | plot |
campaign | campaign-report``.

Every command is a thin shell over the API.

Errors print as one line; the exit code is 2 for usage errors and 1 for runtime errors. ``--debug``
shows the traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import traceback
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from furutalab._version import __version__
from furutalab.errors import FurutalabError

__all__ = ["main", "entry"]


class UsageError(Exception):
    """Bad command-line usage (exit code 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message}")


def _params(args: argparse.Namespace) -> Any:
    """The mechanical parameters of a parameter preset or of a rig preset (``paper-rig``, ``qube-servo-2``...)."""
    from furutalab.plant.params import PendulumParams
    from furutalab.plant.rig import Rig, rig_names

    if args.preset in rig_names():
        return Rig.preset(args.preset).params
    return PendulumParams.preset(args.preset)


def _fmt_matrix(a: np.ndarray) -> str:
    return "\n".join("  [" + ", ".join(f"{v: .6g}" for v in row) + "]" for row in np.atleast_2d(a))


def cmd_info(args: argparse.Namespace) -> int:
    from furutalab.plant.model import linearize

    p = _params(args)
    lin = linearize(p)
    poles = lin.poles
    data = {
        "version": __version__,
        "preset": args.preset,
        "params": p.to_dict(),
        "derived": {"E": p.E, "F": p.F, "G": p.G, "H": p.H, "Delta": p.Delta},
        "A": lin.A.tolist(),
        "B": lin.B.ravel().tolist(),
        "open_loop_poles": [[z.real, z.imag] for z in poles],
        "controllable": lin.is_controllable(),
        "CB": (lin.C @ lin.B).ravel().tolist(),
    }
    if args.json:
        print(json.dumps(data, indent=2))
        return 0
    origin = " (Table 1 of Choi & Kim 2003)" if args.preset == "paper" else " (rig preset)"
    print(f"furutalab {__version__} - preset {args.preset!r}{origin}")
    for k, v in p.to_dict().items():
        print(f"  {k:6s} = {v:.6g}")
    print(f"  E = {p.E:.6g}  F = {p.F:.6g}  G = {p.G:.6g}  H = {p.H:.6g}  Delta = {p.Delta:.6g}")
    print("A (upright) =\n" + _fmt_matrix(lin.A))
    print("B (upright) =\n" + _fmt_matrix(lin.B.T) + "   (B(3) > 0: the paper's printed sign is wrong)")
    print(
        "open-loop poles [rad/s]: "
        + ", ".join(
            f"{z.real:.4f}" + (f"{z.imag:+.4f}j" if z.imag else "") for z in sorted(poles, key=lambda z: z.real)
        )
    )
    print(f"controllable: {data['controllable']}   CB = {data['CB']} (relative degree 2: CB = 0)")
    return 0


def _scenario(args: argparse.Namespace) -> Any:
    from furutalab.sim.simulate import Scenario

    base = Scenario.from_toml(args.scenario) if args.scenario else Scenario()
    changes: dict[str, Any] = {}
    if args.phi0 is not None or args.theta0 is not None:
        x0 = list(base.x0)
        if args.phi0 is not None:
            x0[1] = args.phi0
        if args.theta0 is not None:
            x0[0] = args.theta0
        changes["x0"] = tuple(x0)
    for flag, key in (
        ("t_final", "t_final"),
        ("dt", "dt"),
        ("substeps", "substeps"),
        ("torque_limit", "torque_limit"),
    ):
        v = getattr(args, flag)
        if v is not None:
            changes[key] = v
    return base.replace(**changes) if changes else base


def _print_table(rows: dict[str, dict[str, float]]) -> None:
    keys = list(next(iter(rows.values())).keys())
    print("controller  " + "  ".join(f"{k:>18s}" for k in keys))
    for name, m in rows.items():
        print(f"{name:10s}  " + "  ".join(f"{m[k]:18.4g}" for k in keys))


def write_metrics_csv(path: str | Path, rows: dict[str, dict[str, float]]) -> Path:
    """Write a metrics table (one row per controller) as CSV, atomically."""
    from furutalab._io import atomic_write_text

    keys = list(next(iter(rows.values())).keys())
    lines = ["controller," + ",".join(keys)]
    lines += [name + "," + ",".join(f"{m[k]:.6g}" for k in keys) for name, m in rows.items()]
    return atomic_write_text(path, "\n".join(lines) + "\n")


def _check_outputs(args: argparse.Namespace) -> None:
    """Output paths of ``simulate``: distinct, and of a kind that can be written, checked before the run."""
    paths = {flag: getattr(args, flag) for flag in ("out", "csv", "plot", "metrics") if getattr(args, flag)}
    seen: dict[Path, str] = {}
    for flag, path in paths.items():
        key = Path(path).resolve()
        if key in seen:
            raise UsageError(f"--{flag} and --{seen[key]} name the same file {path!r}; give each output its own")
        seen[key] = flag
    if args.plot:
        from matplotlib.figure import Figure

        kinds = Figure().canvas.get_supported_filetypes()
        suffix = Path(args.plot).suffix.lstrip(".").lower()
        if suffix not in kinds:
            raise UsageError(f"--plot must end in one of .{', .'.join(sorted(kinds))}, got {args.plot!r}")


def cmd_simulate(args: argparse.Namespace) -> int:
    from furutalab.control.controllers import build
    from furutalab.sim.simulate import simulate

    _check_outputs(args)
    p = _params(args)
    sc = _scenario(args)
    if args.design:  # a tuned design (furutalab tune): its controller on its rig
        from furutalab.tune.design_file import load_design

        d = load_design(args.design)
        p, sc = d.rig_model(), d.scenario(sc)
        ctrl, args.controller = d.build(dt=sc.dt), d.controller
    else:
        ctrl = build(args.controller, p, dt=sc.dt, torque_limit=sc.torque_limit)
    res = simulate(p, ctrl, sc)
    m = res.metrics()
    written = []  # every file first, then the printing: a closed pipe (`| head`) cannot cost a file
    if args.out:
        written.append(res.save(args.out))
    if args.csv:
        written.append(res.to_csv(args.csv))
    if args.metrics:
        written.append(write_metrics_csv(args.metrics, {args.controller: m}))
    if args.plot:
        res.plot(args.plot, title=f"{args.controller}, φ(0) = {sc.x0[1]:g} rad")
        written.append(Path(args.plot))
    print(f"{args.controller}: status {res.status}, {sc.t_final:g} s at dt = {sc.dt * 1e3:g} ms, x0 = {list(sc.x0)}")
    _print_table({args.controller: m})
    for path in written:
        print(f"wrote {path}")
    return 0


def cmd_experiment(args: argparse.Namespace) -> int:
    from furutalab.paper.experiments import EXPERIMENTS, metrics_table, run_experiment

    ctrls = args.controllers.split(",") if args.controllers else None
    exp = EXPERIMENTS[args.name]
    params = None if (exp.rig is not None and args.preset == "paper") else _params(args)
    res = run_experiment(args.name, params, controllers=ctrls, out_dir=args.out, seeds=args.seeds)
    print(f"{exp.figure}: {exp.title}" + (f"  [{res.runs} seeds: mean ± std]" if res.runs > 1 else ""))
    print(metrics_table(res.metrics, (*exp.metrics, "fell_rate"), res.spread if res.runs > 1 else None))
    for what, path in res.files.items():
        print(f"wrote {what}: {path}")
    return 0


def cmd_dob_analysis(args: argparse.Namespace) -> int:
    from furutalab._io import atomic_write_text
    from furutalab.control import dob
    from furutalab.control.analysis import margins
    from furutalab.control.controllers import build
    from furutalab.viz.plots import plot_dob_analysis

    p = _params(args)
    q = dob.q_filter_modified(args.alpha, args.beta)
    d = dob.design(p, q=q, inverse=args.inverse)
    w = np.logspace(-1, 3, 400)
    actual = p.replace(m=p.m * (1 + args.mass_error))
    sens = dob.sensitivities(d, actual, w)
    from furutalab.plant.model import linearize

    lin = linearize(actual)
    P_theta = np.array([(lin.C @ np.linalg.solve(1j * wi * np.eye(4) - lin.A, lin.B))[0, 0] for wi in w])
    curves = {
        "w": w,
        "Q": {q.name: q(1j * w), "binomial alpha=1": dob.q_filter_modified(1.0, args.beta)(1j * w)},
        "G_dy": sens["G_dy"],
        "G_xiy": sens["G_xiy"],
        "P_theta": P_theta,
        "false": dob.false_estimate(d, p, w),
    }
    opts = {"q": q, "inverse": args.inverse}
    rows = {n: margins(p, build(n, p, dob_options=opts)).to_dict() for n in ("lq", "lq_do", "ofsmc", "ofsmc_do")}
    peak, wpk = q.peak()
    print(f"Q = {q.name}: poles {np.round(q.poles, 3).tolist()}, peak |Q| = {peak:.3f} at {wpk:.1f} rad/s")
    print(
        f"max false estimate |d_hat/u| of the discrete DOB up to 100 rad/s: "
        f"{dob.false_estimate(d, p, np.logspace(-1, 2, 200)).max():.2e}"
    )
    print("controller   gain_low  gain_high  delay[samples]  max|z|")
    for n, m in rows.items():
        lo, hi, dly, rad = m["gain_low"], m["gain_high"], m["delay_samples"], m["spectral_radius"]
        print(f"{n:10s}  {lo:8.3f}  {hi:9.3f}  {dly:14d}  {rad:.5f}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot_dob_analysis(
        curves,
        rows,
        path=out / "dob_analysis.png",
        title=f"DOB analysis: {q.name}, inverse '{args.inverse}', plant mass error {args.mass_error:+.0%}",
    )
    atomic_write_text(out / "dob_margins.json", json.dumps(rows, indent=2))
    print(f"wrote {out / 'dob_analysis.png'}")
    print(f"wrote {out / 'dob_margins.json'}")
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    from furutalab.sim.simulate import SimResult
    from furutalab.viz.animate import animate

    res = SimResult.load(args.result)
    print(f"wrote {animate(res, args.out, fps=args.fps, speed=args.speed)}")
    return 0


def cmd_identify(args: argparse.Namespace) -> int:
    from furutalab import ident
    from furutalab.plant.rig import Rig
    from furutalab.viz.plots import plot_identification

    if args.quarc or args.example:
        from furutalab._cli_real import cmd_identify_quarc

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
    for name, rec in res.recordings.items():
        print(f"wrote {ident.write_recording(out / f'ident_{name}.csv', rec)}")
    data = {k: e.to_dict() for k, e in res.estimates.items()}
    data["params"] = res.params.to_dict()
    atomic_write_text(out / "identification.json", json.dumps(data, indent=2))
    plot_identification(
        res, path=out / "identification.png", title=f"Signal-compression identification on {args.rig!r}"
    )
    print(f"wrote {out / 'identification.json'}")
    print(f"wrote {out / 'identification.png'}")
    return 0


def cmd_excite(args: argparse.Namespace) -> int:
    from furutalab import ident
    from furutalab.plant.rig import Rig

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


def build_parser() -> argparse.ArgumentParser:
    from furutalab.control.controllers import CONTROLLER_NAMES
    from furutalab.plant.params import PRESETS

    ap = _Parser(prog="furutalab", description="Robust control of rotary inverted pendulums (Choi & Kim 2003).")
    ap.add_argument("--version", action="version", version=f"furutalab {__version__}")
    ap.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)

    pi = sub.add_parser("info", help="parameters, A, B, open-loop poles, controllability")
    from furutalab.plant.rig import rig_names

    pi.add_argument(
        "--preset",
        default="paper",
        choices=sorted({*PRESETS, *rig_names()}),
        help="parameter set: Table 1 ('paper') or a rig preset's mechanics",
    )
    pi.add_argument("--json", action="store_true", help="machine-readable output")
    pi.set_defaults(func=cmd_info)

    ps = sub.add_parser("simulate", help="simulate one closed loop and write results")
    ps.add_argument("--controller", default="lq", choices=CONTROLLER_NAMES)
    ps.add_argument("--preset", default="paper", choices=sorted(PRESETS))
    ps.add_argument("--scenario", help="TOML scenario file; flags override it")
    ps.add_argument("--phi0", type=float, help="initial pendulum angle [rad]")
    ps.add_argument("--theta0", type=float, help="initial arm angle [rad]")
    ps.add_argument("--t-final", type=float, help="duration [s]")
    ps.add_argument("--dt", type=float, help="control period [s]")
    ps.add_argument("--substeps", type=int, help="RK4 sub-steps per control period")
    ps.add_argument("--torque-limit", type=float, help="actuator limit [N m]")
    ps.add_argument("--out", help="result file (.npz)")
    ps.add_argument("--csv", help="trajectory as CSV")
    ps.add_argument("--plot", help="figure (.png, .pdf, .svg)")
    ps.add_argument("--metrics", help="metrics table (.csv)")
    ps.add_argument("--design", help="a design file (furutalab tune --out): its controller on its rig")
    ps.set_defaults(func=cmd_simulate)

    from furutalab.paper.experiments import EXPERIMENTS

    pe = sub.add_parser("experiment", help="run one of the paper's comparisons (figure + metrics table)")
    pe.add_argument("name", choices=sorted(EXPERIMENTS), help="experiment id, e.g. fig07_initial (Fig. 7)")
    pe.add_argument("--preset", default="paper", choices=sorted(PRESETS))
    pe.add_argument("--controllers", help="comma-separated controller list (default: the experiment's own)")
    pe.add_argument("--out", default="out", help="output directory (default: out)")
    pe.add_argument("--seeds", type=int, default=None, help="noise realisations on the rig (default 20)")
    pe.set_defaults(func=cmd_experiment)

    pd = sub.add_parser("dob-analysis", help="Bode figure of the DOB (Eq. 30-32) and sampled-loop margins")
    pd.add_argument("--preset", default="paper", choices=sorted(PRESETS))
    pd.add_argument("--alpha", type=float, default=0.3, help="Eq. (32) alpha (paper: 0.3)")
    pd.add_argument("--beta", type=float, default=46.0, help="Eq. (32) beta [rad/s] (paper: 46)")
    pd.add_argument("--inverse", default="simo", choices=["simo", "rigid"])
    pd.add_argument("--mass-error", type=float, default=0.0, help="relative error of the actual pendulum mass")
    pd.add_argument("--out", default="out", help="output directory (default: out)")
    pd.set_defaults(func=cmd_dob_analysis)

    pa = sub.add_parser("animate", help="GIF of a saved run (e.g. out/fig09_swingup_ofsmc_do.npz)")
    pa.add_argument("result", help="a .npz written by simulate/experiment")
    pa.add_argument("--out", required=True, help="output .gif")
    pa.add_argument("--fps", type=float, default=15.0)
    pa.add_argument("--speed", type=float, default=1.0, help="playback speed relative to real time")
    pa.set_defaults(func=cmd_animate)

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
    pex.set_defaults(func=cmd_excite)

    from furutalab._cli_export import add_export
    from furutalab._cli_real import add_validate

    add_validate(sub)
    add_export(sub)
    from furutalab.hw.cli import add_parsers as add_hw

    add_hw(sub)
    from furutalab.campaign.cli import add_parsers as add_campaign

    add_campaign(sub)
    from furutalab.tune.cli import add_parsers as add_tune

    add_tune(sub)

    prp = sub.add_parser("reproduce", help="the whole paper: every scenario, a report in DIR/index.html")
    prp.add_argument("--out", default="out/report", help="output directory (default: out/report)")
    prp.add_argument("--seeds", type=int, default=20, help="noise seeds per rig experiment (default 20)")
    prp.add_argument("--quick", action="store_true", help="at most 4 seeds, lighter animation")
    prp.add_argument("--no-progress", action="store_true", help="no progress bar")
    prp.set_defaults(func=cmd_reproduce)
    return ap


def _one_line_warning(message: Warning | str, category: type[Warning], *_: Any, **__: Any) -> None:
    print(f"furutalab: warning: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 1 runtime error, 2 usage error)."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args_list
    try:
        args = build_parser().parse_args(args_list)
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warning
            return int(args.func(args))
    except KeyboardInterrupt:
        print("furutalab: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (`| head`); nothing more can be printed. Files were written atomically.
        with contextlib.suppress(OSError):
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - keep the interpreter from failing on exit
        return 0
    except UsageError as exc:
        if debug:
            traceback.print_exc()
        msg = str(exc)
        print(msg if msg.startswith("furutalab") else f"furutalab: error: {msg}", file=sys.stderr)
        return 2
    except (FurutalabError, OSError) as exc:
        if debug:
            traceback.print_exc()
        print(f"furutalab: error: {exc}", file=sys.stderr)
        return 1
    except SystemExit as exc:  # --help / --version
        return int(exc.code or 0)


def entry() -> None:
    """Console-script entry point."""
    sys.exit(main())


if __name__ == "__main__":  # python -m furutalab.cli
    entry()
