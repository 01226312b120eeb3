"""``furutalab info``, ``simulate``, ``dob-analysis`` and ``animate``: the model, one closed loop, the DOB."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from furutalab._version import __version__
from furutalab.cli.common import check_outputs, params_of, print_table, write_metrics_csv

__all__ = ["add_parsers"]


def _fmt_matrix(a: Any) -> str:
    import numpy as np

    return "\n".join("  [" + ", ".join(f"{v: .6g}" for v in row) + "]" for row in np.atleast_2d(a))


def cmd_info(args: argparse.Namespace) -> int:
    from furutalab.plant.model import linearize

    p = params_of(args)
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


def cmd_simulate(args: argparse.Namespace) -> int:
    from furutalab.control.controllers import build
    from furutalab.sim.simulate import simulate

    check_outputs(args)
    p = params_of(args)
    sc = _scenario(args)
    if args.design:  # a tuned design (furutalab tune): its controller on its rig
        from furutalab.tune.design_file import load_design

        d = load_design(args.design)
        p, sc = d.rig_model(), d.scenario(sc)
        ctrl = d.build(dt=sc.dt)
    else:
        ctrl = build(args.controller, p, dt=sc.dt, torque_limit=sc.torque_limit)
    res = simulate(p, ctrl, sc)
    m = res.metrics()
    from furutalab._io import staged_files

    # every file first, all renamed into place together, then the printing: an interruption leaves no mix of
    # old and new outputs, and a closed pipe (`| head`) cannot cost a file
    with staged_files() as stage:
        if args.out:
            res.save(stage.path(args.out, "--out"))
        if args.csv:
            res.to_csv(stage.path(args.csv, "--csv"))
        if args.metrics:
            write_metrics_csv(stage.path(args.metrics, "--metrics"), {args.controller: m})
        if args.plot:
            from furutalab.viz.plots import plot_results

            title = f"{args.controller}, φ(0) = {sc.x0[1]:g} rad"
            plot_results([res], path=stage.path(args.plot, "--plot"), title=title)
    written = stage.committed
    print(f"{args.controller}: status {res.status}, {sc.t_final:g} s at dt = {sc.dt * 1e3:g} ms, x0 = {list(sc.x0)}")
    print_table({args.controller: m})
    for path in written:
        print(f"wrote {path}")
    return 0


def cmd_dob_analysis(args: argparse.Namespace) -> int:
    import numpy as np

    from furutalab._io import atomic_write_text
    from furutalab.control import dob
    from furutalab.control.analysis import margins
    from furutalab.control.controllers import build
    from furutalab.viz.plots import plot_dob_analysis

    p = params_of(args)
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


def add_parsers(sub: Any) -> None:
    """Add this module's commands to the command line.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The ``furutalab`` parser's sub-commands (:func:`furutalab.cli.build_parser`).
    """
    from furutalab.catalog import CONTROLLER_NAMES, rig_names
    from furutalab.catalog import PARAM_PRESETS as PRESETS

    pi = sub.add_parser("info", help="parameters, A, B, open-loop poles, controllability")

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
