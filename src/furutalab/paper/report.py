"""``furutalab reproduce``: every scenario of the paper, as one self-contained HTML report.

The report (``DIR/index.html``) embeds its figures; beside it ``results.json`` (every metric of every scenario,
mean and spread over seeds) and ``claims.csv``. Every number is computed in the run.
"""

from __future__ import annotations

import base64
import csv
import html
import io
import json
import math
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from furutalab._io import atomic_write, atomic_write_text
from furutalab._version import __version__

__all__ = ["reproduce", "SCENARIO_ORDER"]

SCENARIO_ORDER = (
    "fig07_initial",
    "fig08_taps",
    "friction",
    "fig09_swingup",
    "fig10_rig_initial",
    "fig11_rig_water_tip",
    "fig12_rig_taps",
    "fig13_rig_swingup",
)


def _git_revision() -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            cwd=Path(__file__).resolve().parent,
        )
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _finite(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


class _Progress:
    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.k, self.enabled, self.t0 = total, 0, enabled, time.perf_counter()

    def step(self, what: str) -> None:
        self.k += 1
        if self.enabled:
            done = int(30 * self.k / self.total)
            el = time.perf_counter() - self.t0
            sys.stderr.write(f"\r[{'#' * done}{'.' * (30 - done)}] {self.k}/{self.total} {what:28s} {el:6.1f} s")
            sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def _img(path: Path, alt: str) -> str:
    mime = "image/gif" if path.suffix == ".gif" else "image/png"
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img src="data:{mime};base64,{data}" alt="{html.escape(alt)}">'


def _table(head: list[str], rows: list[list[str]], cls: str = "") -> str:
    h = "".join(f"<th>{html.escape(c)}</th>" for c in head)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return f'<table class="{cls}"><thead><tr>{h}</tr></thead><tbody>{body}</tbody></table>'


def _fmt(v: float, s: float, runs: int) -> str:
    if not math.isfinite(v):
        return "never" if v > 0 else html.escape(str(v))
    return f"{v:.4g}" if runs == 1 else f"{v:.4g} ± {s:.2g}"


def reproduce(
    out: str | Path = "out/report", *, seeds: int = 20, quick: bool = False, progress: bool = True
) -> dict[str, Any]:
    """Run every scenario of the paper and write the report; returns the ``results.json`` content.

    Parameters
    ----------
    out : path
        Output directory (``index.html``, ``results.json``, ``claims.csv``, ``figures/``).
    seeds : int
        Noise realisations per rig experiment (the same seeds for every controller).
    quick : bool
        At most 4 seeds and a lighter animation (a smoke run of the whole pipeline).
    """
    from furutalab.control import dob, ofsmc
    from furutalab.control.analysis import margins
    from furutalab.control.controllers import build
    from furutalab.control.lq import default_weights
    from furutalab.control.lq import design as lq_design
    from furutalab.ident import identify_rig
    from furutalab.paper.claims import evaluate
    from furutalab.paper.experiments import EXPERIMENTS, run_experiment
    from furutalab.plant.model import linearize
    from furutalab.plant.params import PendulumParams
    from furutalab.plant.rig import Rig
    from furutalab.viz.animate import animate
    from furutalab.viz.plots import plot_identification

    t_start = time.perf_counter()
    d = Path(out)
    figs = d / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    n_seeds = min(seeds, 4) if quick else seeds
    prog = _Progress(len(SCENARIO_ORDER) + 4, progress)
    paper = PendulumParams.preset("paper")
    rig = Rig.preset("paper-rig")

    # identification (Table 1 and Fig. 3)
    ident = identify_rig(rig, seed=0)
    plot_identification(
        ident,
        path=figs / "identification.png",
        title="Table 1 and Fig. 3: signal-compression identification on the simulated rig",
    )
    prog.step("identification")

    # experiments
    results: dict[str, Any] = {}
    for sid in SCENARIO_ORDER:
        results[sid] = run_experiment(sid, out_dir=figs, seeds=n_seeds)
        prog.step(sid)

    # animation of the nominal swing-up with OFSMC/DO
    gif = animate(
        results["fig09_swingup"].results["ofsmc_do"],
        figs / "swingup.gif",
        fps=8 if quick else 12,
        speed=1.0,
        dpi=55 if quick else 65,
    )
    prog.step("animation")

    # certificates
    lin = linearize(paper)
    des = ofsmc.design_pendulum(paper)
    Q, R = default_weights(4.0)
    K_lq = lq_design(lin, Q, R).K[0]
    S = des.equivalent_state_feedback()[0]
    cl_lin = np.linalg.eigvals(des.closed_loop_matrix(linearised_unit_vector=True))
    q = dob.q_filter_modified()
    q_peak, q_w = q.peak()
    marg = {n: margins(paper, build(n, paper)).to_dict() for n in ("lq", "lq_do", "ofsmc", "ofsmc_do")}
    dd = dob.design(paper)
    false_max = float(np.max(dob.false_estimate(dd, paper, np.logspace(-1, 2, 200))))
    prog.step("certificates")

    # errata, with the values computed here
    printed_B3 = paper.G / (paper.F**2 - paper.E * paper.G)
    wrong = lin.__class__(
        A=lin.A, B=lin.B * np.array([[1], [1], [-1], [1]]), C=lin.C, D=lin.D, Bd=lin.Bd, x_eq=lin.x_eq, about=lin.about
    )
    K_wrong = lq_design(wrong, np.diag([1, 10, 0.01, 0.01]), 1.0).K
    unstable = float(np.max(np.linalg.eigvals(lin.A - lin.B @ K_wrong).real))
    CB = (lin.C @ lin.B).ravel()

    claims = evaluate(results)
    prog.step("claims")
    prog.close()

    # ----------------------------------------------------------------------------- results.json
    scen_json: dict[str, Any] = {}
    for sid, res in results.items():
        ctrls = {}
        for c, m in res.metrics.items():
            ctrls[c] = {k: {"mean": _finite(v), "std": _finite(res.spread[c][k])} for k, v in m.items()}
        scen_json[sid] = {
            "title": res.experiment.title,
            "figure": res.experiment.figure,
            "runs": res.runs,
            "controllers": ctrls,
        }
    ident_json = {
        k: {"estimate": e.value, "ci95": list(e.ci95), "true": e.true, "method": e.method}
        for k, e in ident.estimates.items()
    }
    elapsed = time.perf_counter() - t_start
    results_json = {
        "version": __version__,
        "git": _git_revision(),
        "seeds": n_seeds,
        "quick": quick,
        "scenarios": scen_json,
        "identification": ident_json,
        "claims": [{k: c[k] for k in ("id", "figure", "claim", "measured", "verdict")} for c in claims],
        "certificates": {
            "sliding_poles": [[z.real, z.imag] for z in des.sliding_poles],
            "compensator_poles": [[z.real, z.imag] for z in des.compensator_poles],
            "sliding_residual_max": float(np.max(des.sliding_residuals)),
            "closed_loop_residual_max": float(np.max(des.closed_loop_residuals)),
            "equivalent_feedback_minus_lq": float(np.max(np.abs(S[:4] / S[4] - K_lq))),
            "q_peak": q_peak,
            "q_peak_rad_s": q_w,
            "dob_false_estimate_max": false_max,
            "margins": marg,
        },
        "run_time_s": elapsed,
        "machine": f"{platform.machine()}, {platform.python_version()}",
    }
    atomic_write_text(d / "results.json", json.dumps(results_json, indent=2, allow_nan=False))

    def write_csv(f: Any) -> None:
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(["id", "figure", "claim", "measured", "verdict", "reason"])
        for c in claims:
            w.writerow([c["id"], c["figure"], c["claim"], c["measured"], c["verdict"], c["reason"]])
        f.write(buf.getvalue().encode("utf-8"))

    atomic_write(d / "claims.csv", write_csv)

    # ----------------------------------------------------------------------------- index.html
    parts: list[str] = []
    verdict_counts = {v: sum(c["verdict"] == v for c in claims) for v in ("holds", "partly", "does not hold")}
    parts.append(f"<h1>Choi &amp; Kim (2003) reproduced with furutalab {html.escape(__version__)}</h1>")
    parts.append(
        f"<p>Robust control of a rotary inverted pendulum by output-feedback sliding mode control (OFSMC) "
        f"and a disturbance observer (DOB). Simulations on the nominal nonlinear plant of Eq. (1), and "
        f"the paper's experiments on a simulated rig (encoders, noise, delay, friction, motor), each over "
        f"{n_seeds} noise seed(s). Claims: {verdict_counts['holds']} hold, {verdict_counts['partly']} hold "
        f"partly, {verdict_counts['does not hold']} do not hold.</p>"
    )
    parts.append(
        "<nav>"
        + " · ".join(f'<a href="#{s}">{EXPERIMENTS[s].figure}</a>' for s in SCENARIO_ORDER)
        + ' · <a href="#claims">claims</a> · <a href="#errata">errata</a> · <a href="#certificates">'
        "certificates</a></nav>"
    )
    # model and identification
    rows = []
    for k in ("J_arm", "J_pen", "c", "b_p", "T_c"):
        e = ident.estimates[k]
        table1 = {"J_arm": "0.083", "J_pen": "0.0015", "c": "0.126", "b_p": "(not given)", "T_c": "(Fig. 3)"}[k]
        err = f"{(e.value / e.true - 1) * 100:+.2f} %" if e.true else ""
        rows.append(
            [
                k,
                table1,
                f"{e.value:.5g}",
                f"[{e.ci95[0]:.5g}, {e.ci95[1]:.5g}]",
                f"{e.true:.5g}" if e.true is not None else "",
                err,
                html.escape(e.method),
            ]
        )
    parts.append(
        '<section id="model"><h2>Model and identification (Table 1, Fig. 3)</h2>'
        "<p>Estimated on the simulated rig by the signal compression method (band-limited TSP with a "
        "velocity bias, synchronous averaging, output-error fit to the ZOH model with the known actuator "
        "lag and delay), a friction staircase and a free oscillation.</p>"
        + _table(["parameter", "Table 1", "estimate", "95 % CI", "true (rig)", "error", "method"], rows)
        + _img(figs / "identification.png", "identification")
        + "</section>"
    )
    for sid in SCENARIO_ORDER:
        res = results[sid]
        exp = res.experiment
        keys = [*exp.metrics, "fell_rate"]
        rows = [
            [html.escape(c)] + [_fmt(res.metrics[c][k], res.spread[c][k], res.runs) for k in keys] for c in res.metrics
        ]
        sub = f" ({res.runs} seeds, mean ± std)" if res.runs > 1 else ""
        parts.append(
            f'<section id="{sid}"><h2>{html.escape(exp.figure)}: {html.escape(exp.title)}{sub}</h2>'
            + _table(["controller", *keys], rows)
            + _img(figs / f"{sid}.png", sid)
            + (
                ("<p>Animation of the OFSMC/DO swing-up:</p>" + _img(gif, "swing-up animation"))
                if sid == "fig09_swingup"
                else ""
            )
            + "</section>"
        )
    # claims
    rows = [
        [
            html.escape(c["figure"]),
            "“" + html.escape(c["claim"]) + "”",
            html.escape(c["test"]),
            html.escape(c["measured"]),
            f'<span class="v-{c["verdict"].replace(" ", "-")}">{c["verdict"]}</span>',
            html.escape(c["reason"]),
        ]
        for c in claims
    ]
    parts.append(
        '<section id="claims"><h2>Claims of Section 4</h2>'
        + _table(["figure", "the paper says", "our test", "measured", "verdict", "likely reason"], rows, "claims")
        + "</section>"
    )
    # errata
    err_rows = [
        [
            "Eq. (2), B(3)",
            f"G/(F²−EG) = {printed_B3:.5g}",
            f"G/(EG−F²) = {lin.B[2, 0]:.5g} (positive torque "
            f"accelerates the arm). A controller tuned on the printed B leaves the true plant unstable: "
            f"max Re λ = {unstable:+.3g}",
        ],
        [
            "Eq. (3)–(4): rank CB = m",
            "assumed, never stated",
            f"CB = [{CB[0]:.3g}, {CB[1]:.3g}] for y = [θ, φ]: relative degree 2. Remedy: a torque integrator "
            f"(dynamic extension), y = [θ, φ, ζ], (n, m, p, r, q) = ({des.n}, {des.m}, {des.p}, {des.r}, {des.q})",
        ],
        ["Eq. (21)", "(A121m − A12°)", "(A121m − A12° L)"],
        ["Â, row 3", "A21m − A21° L", "A22m − A21° L"],
        ["Eq. (23), (25), (27)", "“A”", "Λ = S B̂ (a glyph lost in conversion)"],
        ["Eq. (25)", "+ρ Λ⁻¹ sgn(Ps)", "−ρ Λ⁻¹ Ps/(‖Ps‖ + δ) (unit vector with a minus sign, smoothed by Eq. 29)"],
        ["Eq. (27)–(28)", "garbled", "ρ ≥ (k1‖Λ‖‖u_L‖ + ‖Λ‖α + γ)/(1 − k1 κ(Λ)), with k1 κ(Λ) < 1"],
    ]
    parts.append(
        '<section id="errata"><h2>Errata: printed versus used</h2>'
        + _table(
            ["where", "printed", "used here"],
            [[html.escape(a), html.escape(b), html.escape(c)] for a, b, c in err_rows],
        )
        + "</section>"
    )

    # certificates
    def cz(z: Any) -> str:
        return ", ".join(f"{v.real:.4g}{v.imag:+.4g}j" if abs(v.imag) > 1e-12 else f"{v.real:.4g}" for v in z)

    cert_rows = [
        ["sliding poles (= LQ closed-loop poles)", cz(des.sliding_poles)],
        ["compensator poles", cz(des.compensator_poles)],
        ["sliding-motion residual max", f"{np.max(des.sliding_residuals):.2e}"],
        ["closed-loop residual max", f"{np.max(des.closed_loop_residuals):.2e}"],
        ["closed loop, unit vector linearised", cz(np.sort_complex(cl_lin))],
        ["on s = 0: |K_eq − K_LQ|", f"{np.max(np.abs(S[:4] / S[4] - K_lq)):.2e}"],
        ["Q filter (Eq. 32, α = 0.3, β = 46): peak", f"{q_peak:.3f} at {q_w:.1f} rad/s"],
        ["discrete DOB false estimate max (≤ 100 rad/s)", f"{false_max:.2e} per N m"],
    ]
    mrows = [
        [n, f"{m['gain_low']:.3g}", f"{m['gain_high']:.3g}", str(m["delay_samples"]), f"{m['spectral_radius']:.5f}"]
        for n, m in marg.items()
    ]
    parts.append(
        '<section id="certificates"><h2>Design certificates</h2>'
        + _table(["quantity", "value"], cert_rows)
        + "<h3>Sampled 1 ms loop margins at the plant input (nominal plant)</h3>"
        + _table(["controller", "gain low", "gain high", "extra delay [samples]", "max |z|"], mrows)
        + "</section>"
    )
    parts.append(
        f"<footer>furutalab {html.escape(__version__)}, git {html.escape(str(results_json['git']))}; "
        f"parameters: {html.escape(json.dumps(paper.to_dict()))}; rig: paper-rig preset; seeds: {n_seeds}"
        f"{' (quick)' if quick else ''}; run time {elapsed:.1f} s on {html.escape(str(results_json['machine']))}."
        "</footer>"
    )
    style = (
        "body{font-family:sans-serif;max-width:1150px;margin:auto;padding:1em;color:#222}"
        "table{border-collapse:collapse;margin:0.6em 0;font-size:0.85em}td,th{border:1px solid #bbb;"
        "padding:3px 6px;vertical-align:top}th{background:#eef}img{max-width:100%;display:block;"
        "margin:0.5em 0}.v-holds{color:#060;font-weight:bold}.v-partly{color:#a60;font-weight:bold}"
        ".v-does-not-hold{color:#b00;font-weight:bold}nav{margin:1em 0}footer{margin-top:2em;font-size:0.8em;"
        "color:#555}"
    )
    check = (
        "<script>window.addEventListener('load',function(){var im=document.images,ok=0;"
        "for(var i=0;i<im.length;i++){if(im[i].complete&&im[i].naturalWidth>0)ok++;}"
        "document.body.setAttribute('data-images',ok+'/'+im.length);});</script>"
    )
    page = (
        f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>furutalab: Choi &amp; Kim (2003)'
        f"</title><style>{style}</style>{check}</head><body>" + "\n".join(parts) + "</body></html>"
    )
    atomic_write_text(d / "index.html", page)
    return results_json
