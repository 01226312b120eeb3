"""The seven steps of a bring-up (docs/bringup.md), each a call of the library's own step.

1. ``connect``: the start-up check (encoders answer, pendulum hanging still, arm in range) and a sign check (a
   short positive torque pulse must turn the arm towards positive theta), through :func:`~furutalab.hw.loop.run_loop`.
2. ``record``: the free oscillation (arm held) and the cable return (motor off), written as QUARC recordings.
3. ``identify``: :func:`~furutalab.ident.qube.identify_recordings` on them (block-bootstrap intervals, held-out
   validation); the check: each recording's in-sample fit and held-out fit at least :data:`MIN_FIT` and
   :data:`MIN_HELD_OUT` per cent.
   The identified rig is written as a rig file, ``03-identify/rig.json`` (:mod:`furutalab.plant.rig_file`),
   which the later steps, the tuner and the campaign read by its path.
4. ``tune``: :func:`~furutalab.tune.search.tune` of the swing-up on the identified rig, and the campaign's
   uncertainty radius (:func:`~furutalab.campaign.analysis.uncertainty_radius`) of the balance law over
   J_arm, J_pen, c, b_p; the check: the radius covers the relative errors the intervals allow (:func:`needed`):
   each identified value's interval half-width, a ratio to the arm inertia ``E`` (``c/E``) combined with E's
   datasheet tolerance, and :data:`DATASHEET_TOLERANCE` for values the recordings do not identify.
5. ``run``: balance from a hand-raised start, then swing-up + balance for ``seconds``; the check: no trip, and the
   swing-up caught and held for :data:`HOLD_S` s (or to the end of a shorter run).
6. ``export``: :func:`~furutalab.codegen.export_c` and its test vectors, checked on the host
   (:class:`~furutalab.codegen.c.CompiledController`) and, where QEMU and the ARM compiler are present, on an
   emulated Cortex-M4F (:func:`~furutalab.codegen.pil.run_m4`).
7. ``report``: the one-page HTML report (:mod:`furutalab.bringup.report`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from furutalab.bringup.device import RigLink, catch_summary, quarc_file, record
from furutalab.bringup.rigs import RIG_FILE, identified_rig, rig_file, write_identified
from furutalab.bringup.steps import Step, run_steps

__all__ = ["Budget", "BUDGETS", "bringup", "steps", "needed", "identified_rig", "MIN_FIT", "MIN_HELD_OUT",
           "DATASHEET_TOLERANCE", "HOLD_S"]  # fmt: skip

#: the identification's check: in-sample and held-out fit % of every recording at least these [chosen]
MIN_FIT, MIN_HELD_OUT = 90.0, 25.0
#: the relative error assumed for values the recordings do not identify (datasheet values) [chosen]
DATASHEET_TOLERANCE = 0.25
#: the swing-up must hold the pendulum this long after the catch [s]
HOLD_S = 10.0
#: the parameters of the robustness radius
RADIUS_PARAMS = ("J_arm", "J_pen", "c", "b_p")


@dataclass(frozen=True)
class Budget:
    """The compute of the tuning and the certification.

    Parameters
    ----------
    generations, popsize : int
        Differential-evolution generations and population per dimension (:func:`~furutalab.tune.search.tune`).
    runs : int
        Closed loops per evaluation of the tuner's objective (:class:`~furutalab.tune.objective.Task`).
    spread : float
        Their relative parameter error (:class:`~furutalab.tune.objective.Task`): the design is tuned to swing up
        a rig off the identified one by this much.
    radius_samples : int
        Monte-Carlo trials per step of the radius's bisection.
    radius_target : float
        The success probability the radius certifies (with 95 % confidence).
    """

    generations: int
    popsize: int
    runs: int
    spread: float
    radius_samples: int
    radius_target: float


#: ``small``: a test's; ``standard``: a lab's (the tuner's own defaults, its spread widened to the assumed
#: datasheet tolerance)
BUDGETS = {"small": Budget(2, 3, 8, DATASHEET_TOLERANCE, 60, 0.95),
           "standard": Budget(10, 4, 16, DATASHEET_TOLERANCE, 300, 0.99)}  # fmt: skip


def _connect(rig: RigLink) -> Any:
    def run(folder: Path, done: dict[str, Any]) -> dict[str, Any]:
        lim = rig.torque_limit
        u = np.zeros(1000)
        u[:50] = 0.1 * lim  # about 0.05 rad of arm travel on a QUBE
        r = record(rig, "hang", 1.0, folder / "connect.csv", x0=(0.0, np.pi, 0.0, 0.0), torque=u)
        s, c = r["summary"], r["columns"]
        moved = float(c["theta"][60] - c["theta"][0])
        hanging = abs(math.remainder(float(c["phi"][0]) - math.pi, 2 * math.pi))
        out = {"trip": s["trip"], "stale_periods": s["stale_periods"], "arm_moved_rad": moved,
               "pendulum_from_hanging_rad": hanging, "device": s["device"], "counters": s["device_counters"],
               "homing": "not run: the end stops are not located (the safety layer's arm limits apply)"}  # fmt: skip
        if s["trip"]:
            return {**out, "ok": False, "check": f"the device tripped ({s['trip']}); check the wiring and power"}
        if moved <= 0:
            return {**out, "ok": False, "check": f"a positive torque turned the arm by {moved:+.4f} rad: check the "
                    "motor's polarity and the arm encoder's sign (--signs)"}  # fmt: skip
        if hanging > 0.05:
            return {**out, "ok": False, "check": f"the hanging pendulum reads {hanging:.3f} rad from pi: check the "
                    "pendulum encoder's counts (--counts) and that it hung still at start"}  # fmt: skip
        return {**out, "line": f"start-up check passed; +torque turned the arm {moved:+.3f} rad"}

    return run


# ------------------------------------------------------------------------------------ 2. record
def _record(rig: RigLink, free_s: float, cable_s: float) -> Any:
    def run(folder: Path, done: dict[str, Any]) -> dict[str, Any]:
        a = record(rig, "free-oscillation", free_s, folder / "free_oscillation_log.csv",
                   x0=(0.0, np.pi + 0.1, 0.0, 0.0))  # fmt: skip
        b = record(rig, "cable-return", cable_s, folder / "cable_return_log.csv", x0=(1.2, np.pi, 0.0, 0.0),
                   hold_s=1.0)  # fmt: skip
        ca, cb = a["columns"], b["columns"]
        quarc_file(folder / "free_oscillation.csv", ca["t"][:-1], ca["phi"][:-1] - np.pi, 0.004)
        quarc_file(folder / "cable_return.csv", cb["t"][:-1], cb["theta"][:-1], 0.002)
        trips = [s["summary"]["trip"] for s in (a, b) if s["summary"]["trip"]]
        out = {"free_oscillation": a["summary"]["samples"], "cable_return": b["summary"]["samples"],
               "misses": a["summary"]["deadline_misses"] + b["summary"]["deadline_misses"]}  # fmt: skip
        if trips:
            return {**out, "ok": False, "check": f"a recording tripped the safety layer ({trips[0]})"}
        return {**out, "line": f"free oscillation {free_s:g} s, cable return {cable_s:g} s recorded"}

    return run


# ------------------------------------------------------------------------------------ 3. identify
def _intervals(res: Any) -> dict[str, dict[str, float]]:
    from furutalab.ident.realfits import START_NAMES

    out = {}
    for kind, f in res.fits.items():
        for name, e in f.estimates().items():
            if name not in START_NAMES and np.all(np.isfinite(e.ci95)):
                out[name] = {"value": float(e.value), "lo": float(e.ci95[0]), "hi": float(e.ci95[1]), "fit": kind}
    return out


def _identify(base: str) -> Any:
    def run(folder: Path, done: dict[str, Any]) -> dict[str, Any]:
        from furutalab._io import atomic_write_text
        from furutalab.ident.quarc import read_quarc
        from furutalab.ident.qube import identify_recordings, save_identification
        from furutalab.ident.report import identification_report
        from furutalab.plant.rig import Rig

        rec = done["record"]["folder"]
        files = {"free-oscillation": rec / "free_oscillation.csv", "cable-return": rec / "cable_return.csv"}
        # the record step wrote rad (the unit is not guessed from a QUBE's 2048-count steps)
        res = identify_recordings({k: read_quarc(f, k, unit="rad") for k, f in files.items()}, Rig.preset(base))
        save_identification(res, folder / "identification.json")
        save_identification(res, folder / "preset.json", preset=True)
        write_identified(folder, base, res.values, res.provenance)
        atomic_write_text(folder / "identification.txt", identification_report(res.fits) + "\n")
        scores = {k: v for f in res.fits.values() for k, v in f.validation.items()}
        validation = {k: {"fit_in_sample": v["fit_in_sample"], "fit_held_out": v["fit_held_out"],
                          "ljung_box_p": v["ljung_box"]["p"]} for k, v in scores.items()}  # fmt: skip
        intervals = _intervals(res)
        out = {"values": res.values, "provenance": res.provenance, "intervals": intervals, "validation": validation}
        for kind, v in validation.items():
            if v["fit_in_sample"] < MIN_FIT or v["fit_held_out"] < MIN_HELD_OUT:
                return {**out, "ok": False, "check": f"the {kind} fit is {v['fit_in_sample']:.1f} % in sample and "
                        f"{v['fit_held_out']:.1f} % held out (needs {MIN_FIT:g} and {MIN_HELD_OUT:g}): check the "
                        "hand step (held still, released cleanly) and record again"}  # fmt: skip
        fits = ", ".join(f"{k} {v['fit_held_out']:.0f} %" for k, v in validation.items())
        return {**out, "line": f"{len(intervals)} intervals; held-out fit {fits}"}

    return run


# ------------------------------------------------------------------------------------ 4. tune
def _half_width(iv: dict[str, float]) -> float:
    return max(iv["hi"] - iv["value"], iv["value"] - iv["lo"]) / abs(iv["value"])


def needed(identified: dict[str, Any], rig: Any) -> dict[str, float]:
    """The relative error each parameter of the robustness radius must be certified for.

    A value the recordings identify: its interval's relative half-width. The arm damping ``c`` is identified as
    the ratio ``c/E`` to the arm inertia ``E = J_arm + m R^2``, whose ``J_arm`` is the datasheet's: its error is
    that of ``c/E`` and that of ``E`` together, ``(1 + r_c/E) (1 + r_E) - 1`` with ``r_E`` the
    :data:`DATASHEET_TOLERANCE` of ``J_arm`` as a share of ``E``. A value not identified:
    :data:`DATASHEET_TOLERANCE`.

    Parameters
    ----------
    identified : dict
        The identify step's result (``values``, ``intervals``).
    rig : Rig
        The identified rig.

    Returns
    -------
    dict of str to float
        Parameter (of ``J_arm``, ``J_pen``, ``c``, ``b_p``, those not zero) -> relative error [-].

    Examples
    --------
    >>> from furutalab.plant.rig import Rig
    >>> rig = Rig.preset("paper-rig")
    >>> iv = {"J_pen": {"value": 1.5e-3, "lo": 1.47e-3, "hi": 1.52e-3}, "c/E": {"value": 1.0, "lo": 0.9, "hi": 1.1}}
    >>> r = needed({"values": {"J_pen": 1.5e-3, "c": 0.126}, "intervals": iv}, rig)
    >>> {k: round(v, 3) for k, v in r.items()}
    {'J_arm': 0.25, 'J_pen': 0.02, 'c': 0.345, 'b_p': 0.25}
    """
    iv, values, p = identified["intervals"], identified["values"], rig.params
    out = {}
    for k in RADIUS_PARAMS:
        if getattr(p, k) == 0:
            continue
        out[k] = _half_width(iv[k]) if k in iv and k in values else DATASHEET_TOLERANCE
    if "c" in out and "c/E" in iv and "c" in values:
        r_e = DATASHEET_TOLERANCE * p.J_arm / p.E
        out["c"] = (1 + _half_width(iv["c/E"])) * (1 + r_e) - 1
    return out


def _tune(controller: str, budget: Budget, seed: int) -> Any:
    def run(folder: Path, done: dict[str, Any]) -> dict[str, Any]:
        from furutalab.campaign.analysis import uncertainty_radius
        from furutalab.plant.rig import min_substeps
        from furutalab.tune.design_file import save_design
        from furutalab.tune.objective import Task
        from furutalab.tune.search import tune

        ident = done["identify"]["result"]
        path = str(rig_file(done))  # the tuner and the campaign read the identified rig from its file
        rig = identified_rig(done)
        need = needed(ident, rig)
        d = tune(path, controller, seed=seed, generations=budget.generations, popsize=budget.popsize,
                 task=Task(runs=budget.runs, spread=budget.spread), progress=False)  # fmt: skip
        save_design(d, folder / "design.toml")
        spec = {"name": "bringup-margin", "plant": path, "t_final": 3.0, "controllers": [controller],
                "initial": {"phi": {"uniform": [-0.1, 0.1]}, "phi_dot": {"uniform": [-0.3, 0.3]}},
                "uncertainty": {k: {"relative": 0.5} for k in need}, "seed": seed, "samples": 1,
                "substeps": max(4, min_substeps(rig.hardware, 1e-3))}  # fmt: skip
        rad = uncertainty_radius(spec, 0, target=budget.radius_target, samples=budget.radius_samples)
        r = float(rad["radius"])
        worst = max(need.values())
        out = {"swing": d.swing.__dict__ if d.swing else None, "objective": d.objective, "radius": r,
               "radius_statement": rad["statement"], "needed": need, "certified": r >= worst}  # fmt: skip
        if r == 0.0:
            other = "ofsmc_do" if controller != "ofsmc_do" else "lq"
            return {**out, "ok": False, "check": f"the {controller} balance law fails on the identified rig itself, "
                    f"with no parameter error ({rad['statement'].split(': ', 1)[-1]}): narrower intervals cannot "
                    f"help; try --controller {other} (a disturbance observer takes out arm torques the balance "
                    "design does not model, such as the encoder cable's spring)"}  # fmt: skip
        if r < worst:
            k = max(need, key=need.__getitem__)
            return {
                **out,
                "ok": False,
                "check": f"the campaign certifies +-{r:.1%} but {k} needs +-{worst:.1%}: "
                "record longer or repeat the recordings to narrow the intervals, or try another --controller",
            }
        o = d.objective
        return {**out, "line": f"swing-up tuned (success {o['success']:.2f}, catch {o['catch_time_s']:.2f} s); "
                f"certified +-{r:.0%} >= needed +-{worst:.0%}"}  # fmt: skip

    return run


def _swing_design(tuned: dict[str, Any]) -> Any:
    from furutalab.control.swingup import SwingUpDesign

    return SwingUpDesign(**tuned["swing"])


# ------------------------------------------------------------------------------------ 5. run
def _summary(res: Any, log: Path) -> dict[str, Any]:
    from furutalab.hw.plot import read_log_columns

    s = res.summary
    c = read_log_columns(log)
    return {"trip": s["trip"], "samples": s["samples"], "misses": s["deadline_misses"],
            "jitter_p99_us": s["start_error_us"]["p99"], "jitter_max_us": s["start_error_us"]["max"],
            "stale_periods": s["stale_periods"], **catch_summary(c["t"][:-1], c["phi"][:-1])}  # fmt: skip


def _run(rig_dev: RigLink, controller: str, seconds: float) -> Any:
    def run(folder: Path, done: dict[str, Any]) -> dict[str, Any]:
        from furutalab.control.controllers import build
        from furutalab.control.swingup import build_swingup
        from furutalab.hw.loop import run_loop
        from furutalab.hw.safety import SafetyConfig, arm_decel

        rig = identified_rig(done)
        dt, lim = 1e-3, rig_dev.torque_limit
        decel = arm_decel(rig.params, lim)
        bal = build(controller, rig.params, rig=rig.hardware, dt=dt, torque_limit=lim)
        rig_dev.hand("raise", (0.0, 0.05, 0.0, 0.0), 0.0)
        r1 = run_loop(rig_dev.make(), bal, duration=min(5.0, seconds), log=folder / "balance.csv",
                      safety=SafetyConfig(lim, on_fall="stop", arm_decel=decel))  # fmt: skip
        sw = build_swingup(controller, rig.params, rig=rig.hardware, swing=_swing_design(done["tune"]["result"]),
                           dt=dt)  # fmt: skip
        rig_dev.hand("hang", (0.0, np.pi, 0.0, 0.0), 0.0)
        r2 = run_loop(rig_dev.make(), sw, duration=seconds, log=folder / "swingup.csv",
                      safety=SafetyConfig(lim, on_fall="swingup", arm_decel=decel))  # fmt: skip
        b, s = _summary(r1, folder / "balance.csv"), _summary(r2, folder / "swingup.csv")
        out = {"balance": b, "swingup": s}
        hold = min(HOLD_S, 0.9 * seconds)
        for name, x in out.items():
            if x["trip"]:
                return {**out, "ok": False, "check": f"the {name} run tripped: {x['trip']}"}
        if s["held_s"] < hold:
            return {
                **out,
                "ok": False,
                "check": f"the swing-up caught at {s['catch_time_s']:.2f} s and held "
                f"{s['held_s']:.2f} s (needs {hold:g} s): check the identification and --seconds",
            }
        if b["held_s"] < 0.9 * r1.summary["duration_s"]:
            return {**out, "ok": False, "check": f"the balance run held only {b['held_s']:.2f} s"}
        return {**out, "line": f"balance held; swing-up caught at {s['catch_time_s']:.2f} s, held {s['held_s']:.1f} "
                f"s; jitter p99 {s['jitter_p99_us']:.0f} us, misses {s['misses']}"}  # fmt: skip

    return run


# ------------------------------------------------------------------------------------ 6. export
def _export(controller: str, vectors: int) -> Any:
    def run(folder: Path, done: dict[str, Any]) -> dict[str, Any]:
        from furutalab.codegen import export_c, pil
        from furutalab.codegen.c import CompiledController, compile_shared
        from furutalab.control.swingup import build_swingup

        rig = identified_rig(done)
        ctrl = build_swingup(controller, rig.params, rig=rig.hardware, swing=_swing_design(done["tune"]["result"]),
                             dt=1e-3)  # fmt: skip
        c_dir = folder / "c"
        prov = {"controller": ctrl.name, "rig": "identified by furutalab bringup", "params": rig.params.to_dict()}
        export_c(ctrl, c_dir, precision="float64", dt=1e-3, provenance=prov, command="furutalab bringup")
        x0 = (0.0, math.pi - 0.05, 0.0, 0.0)
        pil.export_test_vectors(ctrl, rig.params, c_dir, vectors, x0=x0)
        y, u, _ = pil.reference_vectors(ctrl, rig.params, vectors, x0)
        host = CompiledController(compile_shared(c_dir), ctrl, "float64")
        got = np.array([np.atleast_1d(host.step(k * ctrl.dt, yk))[0] for k, yk in enumerate(y)])
        err = np.abs(got - np.asarray(u).reshape(got.shape[0], -1)[:, 0])
        out: dict[str, Any] = {"vectors": vectors, "host_mismatches": int(np.sum(err > 1e-12)),
                               "host_max_diff": float(err.max())}  # fmt: skip
        missing = pil.missing_tools()
        if missing:
            out["pil"] = f"not run: {', '.join(missing)} missing"
        else:
            import re

            pr = pil.run_m4(pil.build_m4(c_dir), vectors)
            m = re.search(r"selftest: (\d+) mismatches in (\d+) steps, largest difference (\S+) N m", pr.output)
            out["pil"] = pr.output.strip().splitlines()[-1] if pr.output.strip() else f"exit {pr.returncode}"
            out["pil_mismatches"] = int(m[1]) if m else vectors
            out["pil_max_diff"] = float(m[3]) if m else math.inf
            out["pil_instructions_per_step"] = pr.per_step
        # the host build must match bit for bit; on the target, sin, cos and tanh of newlib's libm may differ from
        # glibc's in the last bit (codegen's own test allows 1e-12 N m)
        bad = out["host_mismatches"] > 0 or out.get("pil_max_diff", 0.0) > 1e-12
        out["pass"] = not bad
        if bad:
            return {**out, "ok": False, "check": f"the exported C differs from the Python step ({out}); check the "
                    "C compiler's flags (no -ffast-math)"}  # fmt: skip
        return {**out, "line": f"C export passes {vectors} test vectors on the host; PIL: {out['pil']}"}

    return run


# ------------------------------------------------------------------------------------ 7. report
def _report(meta: dict[str, Any]) -> Any:
    def run(folder: Path, done: dict[str, Any]) -> dict[str, Any]:
        from furutalab.bringup.report import write_report

        page = write_report(folder / "report.html", done, meta)
        return {"page": page.name, "line": f"wrote {page.name}"}

    return run


def steps(rig: RigLink, *, base: str, controller: str = "lq", seconds: float = 20.0, budget: str = "standard",
          seed: int = 0, free_s: float = 15.0, cable_s: float = 4.0, vectors: int = 300) -> list[Step]:  # fmt: skip
    """The bring-up's steps.

    Parameters
    ----------
    rig : RigLink
        The rig.
    base : str
        Its datasheet preset (what the identification starts from).
    controller : {"lq", "ofsmc_do"}
        The balance law.
    seconds : float
        Length of the swing-up run [s].
    budget : {"small", "standard"}
        A key of :data:`BUDGETS`.
    seed : int
        Seed of the tuner and the certification.
    free_s, cable_s : float
        Lengths of the free oscillation and of the cable return [s].
    vectors : int
        Test vectors of the export.

    Returns
    -------
    list of Step
        connect, record, identify, tune, run, export, report.
    """
    b = BUDGETS[budget]
    dev = {"device": rig.name, "base": base}
    meta = {**dev, "controller": controller, "seconds": seconds, "budget": budget}
    return [
        Step("connect", _connect(rig), dev),
        Step("record", _record(rig, free_s, cable_s), {**dev, "free_s": free_s, "cable_s": cable_s}),
        Step("identify", _identify(base), {"base": base, "rig_file": RIG_FILE}),
        Step("tune", _tune(controller, b, seed), {"controller": controller, "budget": b.__dict__, "seed": seed}),
        Step("run", _run(rig, controller, seconds), {**dev, "seconds": seconds}),
        Step("export", _export(controller, vectors), {"vectors": vectors}),
        Step("report", _report(meta), meta),
    ]


def bringup(out: str | Path, rig: RigLink, **kw: Any) -> dict[str, Any]:
    """Run (or resume) a bring-up.

    Parameters
    ----------
    out : path
        The bring-up directory (:func:`~furutalab.bringup.steps.run_steps`).
    rig : RigLink
        The rig.
    **kw
        As :func:`steps`.

    Returns
    -------
    dict
        The steps' results by name (:func:`~furutalab.bringup.steps.run_steps`); also written to
        ``out/summary.json``.

    Raises
    ------
    StepCheckError
        When a step's check fails: one line saying what failed and what to check.
    """
    from furutalab._io import atomic_write_text

    done = run_steps(out, steps(rig, **kw))
    summary = {k: {"seconds": v["seconds"], "skipped": v["skipped"], "result": v["result"]} for k, v in done.items()}
    atomic_write_text(Path(out) / "summary.json", json.dumps(summary, indent=2, default=str) + "\n")
    return done
