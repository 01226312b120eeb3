"""``furutalab reproduce``: every scenario of the paper, as one self-contained HTML report.

The report (``DIR/index.html``) embeds its figures; beside it ``results.json`` (every metric of every scenario,
mean and spread over seeds) and ``claims.csv``. Every number is computed in the run.
"""

from __future__ import annotations

import base64
import contextlib
import csv
import fcntl
import io
import json
import math
import platform
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from furutalab._io import atomic_write, atomic_write_text, output_dir
from furutalab._validate import integer
from furutalab._version import __version__
from furutalab.errors import ParameterError
from furutalab.paper.setups import DIFFERENCE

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


def _data_uri(path: Path) -> str:
    mime = "image/gif" if path.suffix == ".gif" else "image/png"
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def _fmt(v: float, s: float, runs: int) -> str:
    if math.isnan(v):
        return "no data"
    if not math.isfinite(v):
        return "never" if v > 0 else str(v)
    return f"{v:.4g}" if runs == 1 else f"{v:.4g} ± {s:.2g}"


def _cz(z: Any) -> str:
    return ", ".join(f"{v.real:.4g}{v.imag:+.4g}j" if abs(v.imag) > 1e-12 else f"{v.real:.4g}" for v in z)


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    """Hold an exclusive lock on the output directory (a lock file beside it) for the whole run."""
    out.parent.mkdir(parents=True, exist_ok=True)
    lock = out.parent / f".{out.name}.lock"
    with open(lock, "a+") as f:
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ParameterError(f"another furutalab run is writing {str(out)!r} (lock {str(lock)!r})") from None
        try:
            yield
        finally:
            fcntl.flock(f.fileno(), fcntl.LOCK_UN)


def reproduce(
    out: str | Path = "out/report", *, seeds: int = 20, quick: bool = False, progress: bool = True
) -> dict[str, Any]:
    """Run every scenario of the paper and write the report; returns the ``results.json`` content.

    The report is built in a temporary directory beside ``out`` and swapped in when complete, under a lock:
    an interrupted or concurrent run never leaves a mix of two runs' files, and what an interrupted run left
    is removed by the next. A non-empty ``out`` that furutalab did not write is refused
    (:func:`furutalab._io.output_dir`).

    Parameters
    ----------
    out : path
        Output directory (``index.html``, ``results.json``, ``claims.csv``, ``figures/``).
    seeds : int
        Noise realisations per rig experiment (the same seeds for every controller), >= 1.
    quick : bool
        At most 4 seeds and a lighter animation (a smoke run of the whole pipeline).
    progress : bool
        Show a progress bar (tqdm) on standard error.

    Returns
    -------
    dict
        The content of ``results.json``: every experiment's metrics, the identification, the certificates
        and the claims' verdicts.

    Raises
    ------
    ParameterError
        If ``seeds`` is not a positive int, or ``out`` is a file or a non-empty folder furutalab did not write.
    """
    n = integer("seeds", seeds, minimum=1)
    d = Path(out)
    building = output_dir(d)  # refuses a file or a foreign folder here, before the lock and the work
    with _locked(d), building as tmp:
        data = compute(tmp / "figures", seeds=min(n, 4) if quick else n, quick=quick, progress=progress)
        results_json = write_report(tmp, data)
    return results_json


def compute(figs: Path, *, seeds: int, quick: bool, progress: bool) -> dict[str, Any]:
    """Every computation of the report (experiments, identification, certificates, errata, claims); the figures
    go to ``figs``. Returns the raw results that :func:`write_report` renders."""
    from tqdm import tqdm

    from furutalab.ident import identify_rig
    from furutalab.paper.claims import evaluate_both
    from furutalab.paper.experiments import run_experiment
    from furutalab.plant.rig import Rig
    from furutalab.tune.matrix import every_rig
    from furutalab.viz.animate import animate
    from furutalab.viz.plots import plot_identification

    t_start = time.perf_counter()
    figs.mkdir(parents=True, exist_ok=True)
    steps = ["identification", "real data", *SCENARIO_ORDER, "paper's setup", "robustness", "every rig", "animation",
             "certificates"]  # fmt: skip
    bar = tqdm(total=len(steps), disable=not progress, unit="step", leave=False)
    ident = identify_rig(Rig.preset("paper-rig"), seed=0)
    title = "Table 1 and Fig. 3: signal-compression identification on the simulated rig"
    plot_identification(ident, path=figs / "identification.png", title=title)
    bar.update()
    real = _real_data(figs)
    bar.update()
    results: dict[str, Any] = {}
    for sid in SCENARIO_ORDER:
        bar.set_description(sid)
        results[sid] = run_experiment(sid, out_dir=figs, seeds=seeds)
        bar.update()
    bar.set_description("paper's setup")
    paper = _paper_setup(seeds)
    bar.update()
    bar.set_description("robustness")
    robust = _robustness(figs, quick)
    bar.update()
    bar.set_description("every rig")
    every = every_rig(runs=EVERY_RIG_RUNS[quick], t_final=8.0)
    bar.update()
    sw = results["fig09_swingup"].results["ofsmc_do"]
    animate(sw, figs / "swingup.gif", fps=8 if quick else 12, speed=1.0, dpi=55 if quick else 65)
    bar.update()
    certs = _certificates()
    bar.update()
    bar.close()
    return {
        "figs": figs,
        "seeds": seeds,
        "quick": quick,
        "ident": ident,
        "real": real,
        "results": results,
        "paper_results": paper,
        "robustness": robust,
        "every_rig": every,
        "claims": evaluate_both(results, paper),
        **certs,
        "run_time_s": time.perf_counter() - t_start,
    }


#: runs per cell of the "Every rig" matrix: (full report, --quick) [chosen: a small budget, computed at report time]
EVERY_RIG_RUNS = {False: 10, True: 3}


def _every_rig_rows(rows: list[dict[str, Any]]) -> list[list[str]]:
    out = []
    for r in rows:
        c = r["catch_median_s"]
        out.append([r["rig"], r["controller"], r["task"], f"{100 * r['success']:.0f} %",
                    "–" if not np.isfinite(c) else f"{c:.2f} s", f"{r['theta_max']:.2f} / {r['range']:.2f}",
                    r["source"]])  # fmt: skip
    return out


def _robustness(figs: Path, quick: bool) -> dict[str, Any]:
    """ROA maps of LQ, OFSMC and OFSMC/DO on the nominal plant and on the rig, and the uncertainty radius."""
    from furutalab.campaign.analysis import plot_roa, success_rates, uncertainty_radius
    from furutalab.campaign.run import load_results, run_campaign
    from furutalab.campaign.spec import parse_spec

    n_nom, n_rig = (11, 7) if quick else (25, 13)
    out: dict[str, Any] = {"maps": {}, "radius": {}, "skipped": ""}
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        out["skipped"] = "campaigns need pyarrow: pip install 'furutalab[dask]'"
        return out
    for plant, n, t in (("nominal", n_nom, 3.0), ("paper-rig", n_rig, 3.0)):
        data = {"name": f"roa-{plant}", "plant": plant, "t_final": t, "substeps": 4 if plant == "nominal" else 5,
                "chunk": 4000, "controllers": ["lq", "ofsmc", "ofsmc_do"],
                "initial": {"phi": {"grid": [-1.0, 1.0, n]}, "phi_dot": {"grid": [-5.0, 5.0, n]}}}  # fmt: skip
        with tempfile.TemporaryDirectory() as tmp:
            run_campaign(parse_spec(data), tmp, progress=False)
            res = load_results(tmp)
        plot_roa(res, figs / f"roa_{plant.replace('-', '_')}.png", title=f"Regions of attraction, {plant}")
        out["maps"][plant] = success_rates(res)
    names = ["lq", "ofsmc", "ofsmc_do"]
    rad: dict[str, Any] = {"name": "radius", "plant": "nominal", "t_final": 4.0, "substeps": 4, "controllers": names,
                           "initial": {"phi": 0.2}}  # fmt: skip
    for c in names:
        r = uncertainty_radius(
            rad, c, samples=60 if quick else 300, target=0.95 if quick else 0.99, tol=0.04 if quick else 0.02
        )
        out["radius"][c] = r["radius"]
    return out


def _paper_setup(seeds: int) -> dict[str, Any]:
    """Every experiment again in the paper's setup (furutalab.paper.setups), for the claims."""
    from furutalab.paper.experiments import run_experiment
    from furutalab.paper.setups import paper_experiment

    out = {}
    for sid in SCENARIO_ORDER:
        exp, variants = paper_experiment(sid)
        out[sid] = run_experiment(exp, seeds=seeds, variants=variants)
    return out


def _real_data(figs: Path) -> dict[str, Any]:
    """The QUBE-Servo 3 recordings: identified, and replayed on the datasheet and identified presets."""
    from furutalab.data import qube_servo_3
    from furutalab.ident.qube import KINDS, identify_qube, replay_all
    from furutalab.plant.rig import Rig
    from furutalab.viz.plots import plot_replays

    files = {k: qube_servo_3(k) for k in KINDS}
    base = Rig.preset("qube-servo-3")
    ident = identify_qube(files, base)
    reps = replay_all(files, {"qube-servo-3 (datasheet)": base, "qube-servo-3-identified": ident.rig})
    for kind, d in reps.items():
        plot_replays(list(d.values()), figs / f"real_{kind.replace('-', '_')}.png")
    return {"ident": ident, "replays": reps}


def _real_rows(real: dict[str, Any]) -> tuple[list[list[str]], list[list[str]]]:
    est_rows = []
    ident = real["ident"]
    for f in ident.fits.values():
        for name, e in f.estimates().items():
            if name in ident.values:
                half = (e.ci95[1] - e.ci95[0]) / 2
                est_rows.append([name, f"{e.value:.4g}", f"±{half:.2g}", ident.provenance.get(name, "")])
    rep_rows = []
    for kind, d in real["replays"].items():
        for ch in next(iter(d.values())).recorded:
            rep_rows.append([kind, ch, *[f"{r.fit[ch]:.1f} % / {r.rmse[ch]:.3g}" for r in d.values()]])
    return est_rows, rep_rows


def _validation_rows(real: dict[str, Any]) -> tuple[list[list[str]], list[str]]:
    """The validation of every recording (computed with the identification, at report time), and the checks
    between the recordings (consistency, cross-recording prediction) as sentences."""
    rows, checks = [], []
    for f in real["ident"].fits.values():
        for kind, v in f.validation.items():
            xc = v.get("input_xcorr")
            x = "no input" if xc is None else f"{xc['max']:.2f} at lag {xc['lag']:.0f} (band {xc['band']:.2f})"
            lb = v["ljung_box"]["p"]
            rows.append(
                [
                    kind,
                    v["channel"],
                    f"{v['fit_in_sample']:.1f} %",
                    f"{v['fit_held_out']:.1f} %",
                    f"{lb:.2g}" + (" (not white)" if lb < 0.05 else ""),
                    x,
                ]
            )
        for name, c in f.checks.items():
            if "pass" in c:
                checks.append(
                    f"{name} on {', '.join(c['names'])}: {'passes' if c['pass'] else 'FAILS'} "
                    f"({c['sigmas']:.1f} sigma, p = {c['p']:.2g})"
                )
            else:
                checks.append(f"{name}: " + ", ".join(f"{k} {v:.1f}" for k, v in c.items()))
    return rows, checks


def _certificates() -> dict[str, Any]:
    """The design certificates and the errata numbers, computed on Table 1."""
    from furutalab.control import dob, ofsmc
    from furutalab.control.analysis import margins
    from furutalab.control.controllers import build
    from furutalab.control.lq import default_weights
    from furutalab.control.lq import design as lq_design
    from furutalab.plant.model import linearize
    from furutalab.plant.params import PendulumParams

    paper = PendulumParams.preset("paper")
    lin = linearize(paper)
    des = ofsmc.design_pendulum(paper)
    Q, R = default_weights(4.0)
    K_lq = lq_design(lin, Q, R).K[0]
    S = des.equivalent_state_feedback()[0]
    q = dob.q_filter_modified()
    q_peak, q_w = q.peak()
    flip = np.array([[1], [1], [-1], [1]])
    wrong = lin.__class__(A=lin.A, B=lin.B * flip, C=lin.C, D=lin.D, Bd=lin.Bd, x_eq=lin.x_eq, about=lin.about)
    K_wrong = lq_design(wrong, np.diag([1, 10, 0.01, 0.01]), 1.0).K
    return {
        "paper": paper,
        "lin": lin,
        "design": des,
        "keq_minus_lq": float(np.max(np.abs(S[:4] / S[4] - K_lq))),
        "closed_loop_lin": np.linalg.eigvals(des.closed_loop_matrix(linearised_unit_vector=True)),
        "q_peak": (q_peak, q_w),
        "margins": {n: margins(paper, build(n, paper)).to_dict() for n in ("lq", "lq_do", "ofsmc", "ofsmc_do")},
        "false_max": float(np.max(dob.false_estimate(dob.design(paper), paper, np.logspace(-1, 2, 200)))),
        "printed_B3": paper.G / (paper.F**2 - paper.E * paper.G),
        "unstable": float(np.max(np.linalg.eigvals(lin.A - lin.B @ K_wrong).real)),
    }


def results_document(data: dict[str, Any]) -> dict[str, Any]:
    """The content of ``results.json``: every metric (mean, spread), identification, claims, certificates."""
    scen: dict[str, Any] = {}
    for sid, res in data["results"].items():
        ctrls = {
            c: {k: {"mean": _finite(v), "std": _finite(res.spread[c][k])} for k, v in m.items()}
            for c, m in res.metrics.items()
        }
        scen[sid] = {"title": res.experiment.title, "figure": res.experiment.figure, "runs": res.runs}
        scen[sid]["controllers"] = ctrls
        scen[sid]["notes"] = list(res.notes)
    des = data["design"]
    q_peak, q_w = data["q_peak"]
    return {
        "version": __version__,
        "git": _git_revision(),
        "seeds": data["seeds"],
        "quick": data["quick"],
        "scenarios": scen,
        "identification": {
            k: {"estimate": e.value, "ci95": list(e.ci95), "true": e.true, "method": e.method}
            for k, e in data["ident"].estimates.items()
        },
        "real_data": {
            "identified": data["real"]["ident"].values,
            "provenance": data["real"]["ident"].provenance,
            "replays": {k: {n: r.to_dict() for n, r in d.items()} for k, d in data["real"]["replays"].items()},
            "validation": {k: v for f in data["real"]["ident"].fits.values() for k, v in f.validation.items()},
            "checks": {k: c for f in data["real"]["ident"].fits.values() for k, c in f.checks.items()},
        },
        "claims": [
            {
                k: c[k]
                for k in ("id", "figure", "claim", "measured", "verdict", "measured_paper", "verdict_paper", "reason")
            }
            for c in data["claims"]
        ],
        "setups": {"ours": "as built (docs/claims.md)", "paper": DIFFERENCE},
        "robustness": data["robustness"],
        "every_rig": [{k: _finite(v) for k, v in r.items()} for r in data["every_rig"]],
        "certificates": {
            "sliding_poles": [[z.real, z.imag] for z in des.sliding_poles],
            "compensator_poles": [[z.real, z.imag] for z in des.compensator_poles],
            "sliding_residual_max": float(np.max(des.sliding_residuals)),
            "closed_loop_residual_max": float(np.max(des.closed_loop_residuals)),
            "equivalent_feedback_minus_lq": data["keq_minus_lq"],
            "q_peak": q_peak,
            "q_peak_rad_s": q_w,
            "dob_false_estimate_max": data["false_max"],
            "margins": data["margins"],
        },
        "run_time_s": data["run_time_s"],
        "machine": f"{platform.machine()}, {platform.python_version()}",
    }


def write_report(d: Path, data: dict[str, Any]) -> dict[str, Any]:
    """Write ``results.json``, ``claims.csv`` and ``index.html`` into ``d``; returns the results document."""
    doc = results_document(data)
    atomic_write_text(d / "results.json", json.dumps(doc, indent=2, allow_nan=False))

    def write_csv(f: Any) -> None:
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(["id", "figure", "claim", "measured", "verdict", "measured_paper", "verdict_paper", "reason"])
        for c in data["claims"]:
            w.writerow([c["id"], c["figure"], c["claim"], c["measured"], c["verdict"], c["measured_paper"],
                        c["verdict_paper"], c["reason"]])  # fmt: skip
        f.write(buf.getvalue().encode("utf-8"))

    atomic_write(d / "claims.csv", write_csv)
    atomic_write_text(d / "index.html", render_html(data, doc))
    return doc


def _ident_rows(ident: Any) -> list[list[str]]:
    table1 = {"J_arm": "0.083", "J_pen": "0.0015", "c": "0.126", "b_p": "(not given)", "T_c": "(Fig. 3)"}
    rows = []
    for k in ("J_arm", "J_pen", "c", "b_p", "T_c"):
        e = ident.estimates[k]
        err = f"{(e.value / e.true - 1) * 100:+.2f} %" if e.true else ""
        tv = f"{e.true:.5g}" if e.true is not None else ""
        rows.append([k, table1[k], f"{e.value:.5g}", f"[{e.ci95[0]:.5g}, {e.ci95[1]:.5g}]", tv, err, e.method])
    return rows


def _sections(results: dict[str, Any]) -> list[dict[str, Any]]:
    out = []
    for sid in SCENARIO_ORDER:
        res = results[sid]
        exp = res.experiment
        keys = [*exp.metrics, "fell_rate"]
        rows = [[c] + [_fmt(res.metrics[c][k], res.spread[c][k], res.runs) for k in keys] for c in res.metrics]
        sub = f" ({res.runs} seeds, mean ± std)" if res.runs > 1 else ""
        notes = "".join(f" {n}" for n in res.notes)
        out.append({"id": sid, "figure": exp.figure, "title": exp.title + notes, "subtitle": sub})
        out[-1].update(head=["controller", *keys], rows=rows)
    return out


def _errata(data: dict[str, Any]) -> list[list[str]]:
    lin, des = data["lin"], data["design"]
    CB = (lin.C @ lin.B).ravel()
    return [
        [
            "Eq. (2), B(3)",
            f"G/(F²−EG) = {data['printed_B3']:.5g}",
            f"G/(EG−F²) = {lin.B[2, 0]:.5g} (positive torque accelerates the arm). A controller tuned on the printed "
            f"B leaves the true plant unstable: max Re λ = {data['unstable']:+.3g}",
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


def render_html(data: dict[str, Any], doc: dict[str, Any]) -> str:
    """The self-contained report page (a Jinja2 template, every value escaped), figures embedded."""
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.PackageLoader("furutalab.paper", "templates"), autoescape=True, undefined=jinja2.StrictUndefined
    )
    figs = data["figs"]
    des = data["design"]
    q_peak, q_w = data["q_peak"]
    images = {p.stem: _data_uri(p) for p in sorted(figs.iterdir()) if p.suffix in (".png", ".gif")}
    certificates = [
        ["sliding poles (= LQ closed-loop poles)", _cz(des.sliding_poles)],
        ["compensator poles", _cz(des.compensator_poles)],
        ["sliding-motion residual max", f"{np.max(des.sliding_residuals):.2e}"],
        ["closed-loop residual max", f"{np.max(des.closed_loop_residuals):.2e}"],
        ["closed loop, unit vector linearised", _cz(np.sort_complex(data["closed_loop_lin"]))],
        ["on s = 0: |K_eq − K_LQ|", f"{data['keq_minus_lq']:.2e}"],
        ["Q filter (Eq. 32, α = 0.3, β = 46): peak", f"{q_peak:.3f} at {q_w:.1f} rad/s"],
        ["discrete DOB false estimate max (≤ 100 rad/s)", f"{data['false_max']:.2e} per N m"],
    ]
    margins = [
        [n, f"{m['gain_low']:.3g}", f"{m['gain_high']:.3g}", str(m["delay_samples"]), f"{m['spectral_radius']:.5f}"]
        for n, m in data["margins"].items()
    ]
    claims = [{**c, "reason": c["reason"]} for c in data["claims"]]
    counts = {v: sum(c["verdict"].startswith(v) for c in claims) for v in ("holds", "partly", "tie", "does not hold")}
    counts_paper = {
        v: sum(c["verdict_paper"].startswith(v) for c in claims) for v in ("holds", "partly", "tie", "does not hold")
    }
    return env.get_template("report.html.j2").render(
        version=__version__,
        seeds=data["seeds"],
        quick=data["quick"],
        counts=counts,
        counts_paper=counts_paper,
        difference=DIFFERENCE,
        sections=_sections(data["results"]),
        ident_rows=_ident_rows(data["ident"]),
        real_est=_real_rows(data["real"])[0],
        real_rep=_real_rows(data["real"])[1],
        real_val=_validation_rows(data["real"])[0],
        real_checks=_validation_rows(data["real"])[1],
        real_rigs=list(next(iter(data["real"]["replays"].values()))),
        roa_rows=[
            [plant, c, f"{r['rate'] * 100:.1f} %", f"[{r['ci_lo'] * 100:.1f}, {r['ci_hi'] * 100:.1f}] %"]
            for plant, rates in data["robustness"]["maps"].items()
            for c, r in rates.items()
        ],
        radius_rows=[[c, f"± {100 * r:.0f} %"] for c, r in data["robustness"]["radius"].items()],
        robust_skipped=data["robustness"].get("skipped", ""),
        every_rows=_every_rig_rows(data["every_rig"]),
        every_runs=EVERY_RIG_RUNS[data["quick"]],
        images=images,
        claims=claims,
        errata=_errata(data),
        certificates=certificates,
        margins=margins,
        git=doc["git"],
        params=json.dumps(data["paper"].to_dict()),
        run_time=data["run_time_s"],
        machine=doc["machine"],
    )
