"""Identify a rig from a recording of a designed excitation (docs/identification.md, "Excitation design").

A designed excitation (:func:`furutalab.ident.design.design_excitation`) is played open loop into the voltage
amplifier and recorded with the voltage pulse's columns (``t, Vm, Im, theta_dot, theta``,
:data:`~furutalab.ident.quarc.LAYOUTS`). One output-error fit through the simulated rig itself
(:func:`~furutalab.ident.realfits.select`, the same machinery as the shipped recordings' fits) identifies
everything such a recording sees, on the encoder angle and the motor current together:

* the arm: its total inertia ``E = J_arm + m R^2`` [kg m^2], the cable's ``k/E`` [1/s^2] and rest angle, the
  arm friction over ``E`` (viscous ``c/E`` [1/s], optionally with a Coulomb term ``T_arm/E`` [1/s^2]);
* the motor: ``R_m`` [Ohm] and ``k_m`` [V s/rad] (the current answers ``(V - k_m theta') / R_m`` through the
  inductance, and the torque ``k_m I_m`` drives the arm);
* the unlogged pendulum's ``m g l/G`` [1/s^2] and ``b_p/G`` [1/s], seen through the arm (above its resonance
  the arm's inertia is ``E - F^2/G``);
* the arm's start angle (within a count of the first reading; the arm starts at rest).

The channels are weighted by the sensors' noise (:data:`furutalab.ident.design.NOISE`); the fit starts from a
fit of the first :data:`START_SECONDS` and the motor's electrical equation. The intervals are the fit's residual
block bootstrap (:mod:`furutalab.ident.uncertainty`), widened where the encoder's rounding alone spreads an
estimate more (:func:`encoder_rounding_floor`), inside each quantity's physical bounds.

:func:`compare_experiments` scores a design end to end on a simulated rig: the designed recording's intervals
against those the shipped recordings' kind of experiment (a cable return and a voltage pulse into the stop)
gives on the same simulated rig with the same seeds, and whether each covers the simulated truth.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from furutalab.errors import ParameterError
from furutalab.ident.design import NOISE, TARGETS, Excitation, combinations, physical_values
from furutalab.ident.oe import OEFit, Param, fit_output_error
from furutalab.ident.quarc import QuarcRecording
from furutalab.ident.realfits import KindFit, arm_to_rig, point, predictor, select, validate_fit, weighted
from furutalab.ident.replay import COUNT, Window
from furutalab.plant.rig import Rig

__all__ = [
    "FIT_TARGETS",
    "EXCITATION_FRICTION",
    "write_excitation",
    "read_excitation",
    "check_excitation_recording",
    "simulate_excitation",
    "fit_excitation",
    "encoder_rounding_floor",
    "compare_experiments",
    "comparison_table",
]

#: the targets a voltage recording identifies (the pendulum's needs its angle, which the layout does not log)
FIT_TARGETS = ("arm", "motor")
#: the arm friction laws the fit offers
EXCITATION_FRICTION = ("viscous", "coulomb+viscous")
#: the first line of an excitation file, followed by the target
HEADER = "# furutalab excite --for "
#: quantities a design's fit identifies beside its targets, scored too by :func:`compare_experiments`: the
#: pendulum, which the arm design swings through the arm (the shipped kind takes it from the free oscillation)
ALSO_SCORED = {"arm": ("mgl/G", "b_p/G")}
#: the length of the first fit, which starts the fit to the whole recording [s]
START_SECONDS = 1.5
#: how far the recorded voltage may stray from the designed one [V] (a QUARC export keeps six digits)
VOLTAGE_TOLERANCE = 0.05


def write_excitation(path: str | Path, exc: Excitation, rig_name: str) -> Path:
    """Write a designed excitation as CSV (atomically): a commented header, then ``t,Vm`` rows.

    Parameters
    ----------
    path : path
        The file to write.
    exc : Excitation
        The design (:func:`~furutalab.ident.design.design_excitation`).
    rig_name : str
        The rig it was designed for (recorded in the header).

    Returns
    -------
    Path
        The file written.
    """
    from furutalab._io import atomic_write_text

    t = np.arange(exc.volts.size) * exc.dt
    lines = [HEADER + exc.target, f"# rig = {rig_name}", f"# dt = {exc.dt:.9g}"]
    on = exc.amplitudes > 1e-6
    lines += [
        f"# line_hz = {f:.6g}, amplitude_v = {a:.6g}" for f, a in zip(exc.freqs[on], exc.amplitudes[on], strict=True)
    ]
    lines.append("t,Vm")
    lines += [f"{ti:.6f},{vi:.6f}" for ti, vi in zip(t, exc.volts, strict=True)]
    return atomic_write_text(path, "\n".join(lines) + "\n")


def read_excitation(path: str | Path) -> tuple[str, float, NDArray[np.float64]]:
    """Read an excitation file written by :func:`write_excitation` (``furutalab excite --for``).

    Parameters
    ----------
    path : path
        The file.

    Returns
    -------
    target : str
        What it was designed for (a key of :data:`~furutalab.ident.design.TARGETS`).
    dt : float
        Its sample time [s].
    volts : ndarray
        The voltage per sample [V].

    Raises
    ------
    ParameterError
        The file is missing, not text, has no ``furutalab excite --for`` header, or rows that are not
        ``t,Vm`` numbers at the stated sample time.
    """
    from furutalab.ident.recording import read_text_file

    p = Path(path)
    text = read_text_file(p).splitlines()
    if not text or not text[0].startswith(HEADER) or text[0][len(HEADER) :].strip() not in TARGETS:
        raise ParameterError(
            f"{str(p)!r} is not an excitation file: its first line must be '{HEADER}<target>' as "
            "furutalab excite --for writes it"
        )
    target = text[0][len(HEADER) :].strip()
    rows = [r for r in text if r.strip() and not r.startswith("#")]
    try:
        if rows[0].replace(" ", "") != "t,Vm":
            raise ValueError
        a = np.array([[float(x) for x in r.split(",")] for r in rows[1:]], float)
        if a.ndim != 2 or a.shape[1] != 2 or a.shape[0] < 16 or not np.all(np.isfinite(a)):
            raise ValueError
    except (ValueError, IndexError):
        raise ParameterError(
            f"{str(p)!r}: an excitation file has a 't,Vm' header row and then at least 16 rows of two finite "
            "numbers (time [s], voltage [V])"
        ) from None
    d = np.diff(a[:, 0])
    dt = float(np.median(d))
    if not dt > 0 or np.max(np.abs(d - dt)) > 1e-3 * dt + 2e-6:
        raise ParameterError(
            f"{str(p)!r}: column 't' must rise by one fixed sample time, got steps {d.min():g}..{d.max():g}"
        )
    return target, dt, a[:, 1]


def check_excitation_recording(rec: QuarcRecording, volts: NDArray[np.float64], dt: float) -> QuarcRecording:
    """The recording from the excitation's first sample on, or a refusal if it is not of the excitation ``volts``.

    The log may start before the excitation (the arm at rest, the voltage zero): the first sample from which the
    logged voltage follows the designed one within :data:`VOLTAGE_TOLERANCE` is found, and the recording is cut
    there. Refused: another sample time, too few samples, or no sample from which the voltage is the designed one.

    Parameters
    ----------
    rec : QuarcRecording
        The recording (the voltage pulse's layout).
    volts : ndarray
        The designed voltage [V].
    dt : float
        Its sample time [s].

    Returns
    -------
    QuarcRecording
        ``rec`` from the excitation's first sample (time from 0 there) to its end.

    Raises
    ------
    ParameterError
        One line naming what differs.
    """
    if abs(rec.dt - dt) > 0.01 * dt:
        raise ParameterError(
            f"{rec.path!r}: recorded at dt = {rec.dt:g} s, but the excitation was designed for dt = {dt:g} s; "
            "play it at its own rate"
        )
    n = volts.size
    if rec.t.size < n:
        raise ParameterError(f"{rec.path!r}: {rec.t.size} samples, but the excitation has {n}: record all of it")
    v = rec.data["Vm"]
    starts = np.nonzero(np.abs(v[: v.size - n + 1] - volts[0]) <= VOLTAGE_TOLERANCE)[0]
    quiet = np.abs(v) <= VOLTAGE_TOLERANCE
    for k in starts:
        if np.all(quiet[:k]) and np.max(np.abs(v[k : k + n] - volts)) <= VOLTAGE_TOLERANCE:
            data = {c: col[k:].copy() for c, col in rec.data.items()}
            return dataclasses.replace(rec, t=rec.t[k:] - rec.t[k], data=data)
    err = float(np.max(np.abs(v[:n] - volts)))
    raise ParameterError(
        f"{rec.path!r}: column 'Vm' differs from the excitation's voltage by up to {err:.3g} V (allowed "
        f"{VOLTAGE_TOLERANCE:g} V) from every start at rest: is this the recording of that excitation?"
    )


def simulate_excitation(truth: Rig, volts: NDArray[np.float64], dt: float, seed: int) -> QuarcRecording:
    """A recording of ``volts`` played on the simulated rig ``truth``, through a QUBE's sensors.

    Made as :func:`furutalab.ident.synthetic.synthetic_recordings` makes the shipped voltage pulse (its real-rig
    effects and sensors: 2048-count encoder, current noise, tachometer filter), with ``volts`` as the input.

    Parameters
    ----------
    truth : Rig
        The simulated rig.
    volts : ndarray
        The voltage per sample [V].
    dt : float
        The sample time [s].
    seed : int
        Seeds the encoder's zero and the current noise.

    Returns
    -------
    QuarcRecording
        The voltage pulse's layout, in SI units.
    """
    from furutalab.ident.synthetic import synthetic_recordings

    n = volts.size
    z = np.zeros(n)
    like = QuarcRecording(
        "voltage-pulse", "", np.arange(n, dtype=np.float64) * dt, {"Vm": volts, "Im": z, "theta_dot": z, "theta": z}
    )
    rec = synthetic_recordings(truth, seed, {"voltage-pulse": like})["voltage-pulse"]
    return dataclasses.replace(rec, path="simulated designed excitation")


def _params(rec: QuarcRecording, base: Rig, friction: str) -> list[Param]:
    """The fit's parameters, started from ``base`` (a rig without a cable: from a 0.5 Hz cable) and the motor's
    aligned electrical equation (:func:`~furutalab.ident.realfits.fit_motor`)."""
    from furutalab.ident.realfits import fit_motor

    v = combinations(base)
    p, hw = base.params, base.hardware
    motor = {k: e.value for k, e in fit_motor(rec).items()}
    k0 = v["k/E"] if v["k/E"] > 0 else (2 * np.pi * 0.5) ** 2
    rest = hw.cable.rest if hw.cable is not None else float(np.mean(rec.data["theta"]))
    th0 = float(rec.data["theta"][0])
    pos = (0.0, np.inf)
    out = [
        Param("E", p.E, 1.01 * p.m * p.R**2, 10 * p.E, unit="kg m^2", physical=pos),
        Param("k/E", k0, 0.01 * k0, 100 * k0, unit="1/s^2", physical=pos),
        Param("theta_rest", rest, rest - 0.3, rest + 0.3, unit="rad"),
        Param("c/E", v["c/E"], 0.0, 100 * v["c/E"] + 50.0, unit="1/s", physical=pos),
        Param("R_m", motor["R_m"], 0.2 * hw.R_a, 5 * hw.R_a, unit="Ohm", physical=pos),
        Param("k_m", motor["k_m"], 0.2 * hw.K_t, 5 * hw.K_t, unit="V s/rad", physical=pos),
        Param("theta_start", th0, th0 - COUNT, th0 + COUNT, unit="rad"),
    ]
    if friction == "coulomb+viscous":
        out.append(Param("T_arm/E", 1.0, 0.0, 1e3, unit="1/s^2", physical=pos))
    w2, bG = v["mgl/G"], v["b_p/G"]
    out += [  # the unlogged pendulum, seen through the arm: fixed at base's values where the data cannot separate it
        Param("mgl/G", w2, 0.5 * w2, 2 * w2, datasheet=w2, unit="1/s^2", physical=pos),
        Param("b_p/G", bG, 0.0, 100 * bG + 1.0, datasheet=bG, unit="1/s", physical=pos),
    ]
    return out


def _to_rig(base: Rig) -> Callable[[dict[str, float]], dict[str, float]]:
    """The rig values of the fit's values: the arm's (:func:`~furutalab.ident.realfits.arm_to_rig`) and the
    pendulum's ``J_pen``, ``b_p`` (:func:`~furutalab.ident.design.physical_values`, ``base``'s ``m``, ``l``)."""
    arm = arm_to_rig(base.params)

    def f(v: dict[str, float]) -> dict[str, float]:
        pend = physical_values(base, {k: v[k] for k in ("mgl/G", "b_p/G")})
        return {**arm(v), "J_pen": pend["J_pen"], "b_p": pend["b_p"]}

    return f


def encoder_rounding_floor(
    fit: OEFit,
    resid: Callable[[dict[str, float]], NDArray[np.float64]],
    theta: NDArray[np.float64],
    weights: dict[str, float],
    *,
    n_draws: int = 400,
    seed: int = 5,
) -> OEFit:
    """``fit``'s draws widened, parameter by parameter, to at least what the encoder's rounding alone gives.

    An encoder's rounding error is a fixed function of the angle (a sawtooth of it, its phase the encoder's
    random zero): along a designed trajectory it is not independent noise, and its effect on the estimates is
    not what a residual resample sees (on the simulated QUBE the block bootstrap's ``E`` interval was half the
    spread of ``E`` over seeds). So the rounding is simulated: for ``n_draws`` random zeros the rounding of the
    fitted trajectory ``theta`` and the current's noise (normal, the fit's ``Im`` residual spread) are mapped to
    parameter perturbations through the fit's linearisation ``dx = -J^+ r`` (``J`` by finite differences of
    ``resid``); where their spread exceeds the bootstrap's, that parameter's draws are scaled about the
    estimate to match it (inside its physical bounds).

    Parameters
    ----------
    fit : OEFit
        The fit (residuals ``theta`` then ``Im``, each over the same samples).
    resid : callable
        The residual function it minimised.
    theta : ndarray
        The fitted (unrounded) arm angle per sample [rad].
    weights : dict of str to float
        The channels' weights ``{"theta": ..., "Im": ...}`` the residuals are divided by.
    n_draws : int
        Random encoder zeros simulated.
    seed : int
        Random seed.

    Returns
    -------
    OEFit
        ``fit`` with the widened draws, their covariance and a note of the parameters widened.
    """
    from furutalab.ident.synthetic import quantise

    p0 = point(fit)
    r0 = resid(p0)
    cols = []
    for name in fit.names:
        h = 1e-6 * max(abs(p0[name]), 1e-12)
        cols.append((resid({**p0, name: p0[name] + h}) - r0) / h)
    pinv = np.linalg.pinv(np.column_stack(cols))
    n = theta.size
    s_im = float(np.std(r0[n:])) * weights["Im"]
    rng = np.random.default_rng(seed)
    dx = np.array(
        [
            -pinv
            @ np.concatenate(
                [
                    (quantise(theta, rng.random()) - theta) / weights["theta"],
                    s_im * rng.standard_normal(n) / weights["Im"],
                ]
            )
            for _ in range(n_draws)
        ]
    )
    sd_boot = np.maximum(np.std(fit.draws, axis=0), 1e-300)
    factor = np.maximum(1.0, np.std(dx, axis=0) / sd_boot)
    lo = np.array([b[0] for b in fit.physical])
    hi = np.array([b[1] for b in fit.physical])
    draws = np.clip(fit.x + (fit.draws - fit.x) * factor, lo, hi)
    wide = [f"{nm} x{k:.2g}" for nm, k in zip(fit.names, factor, strict=True) if k > 1.05]
    notes = fit.notes + ((f"widened to the encoder's rounding: {', '.join(wide)}",) if wide else ())
    return dataclasses.replace(fit, draws=draws, cov=np.atleast_2d(np.cov(draws.T)), notes=notes)


def _significant(fit: OEFit, name: str) -> bool:
    """Whether ``name``'s 95 % interval excludes zero (a Coulomb term the data need)."""
    return name in fit.names and fit.estimates()[name].ci95[0] > 0.0


def _started(rec: QuarcRecording, predict: Any, weights: dict[str, float], params: list[Param]) -> list[Param]:
    """``params`` started from a fit to the recording's first :data:`START_SECONDS` (a long recording's cost has
    minima a start far from the truth falls into; its first second or two has fewer)."""
    n0 = min(rec.t.size, int(round(START_SECONDS / rec.dt)))
    pre = fit_output_error(weighted(rec, predict, weights, Window(0, n0)), params, method="start")
    v = point(pre)
    return [dataclasses.replace(q, start=float(np.clip(v[q.name], q.lower, q.upper))) for q in params]


def fit_excitation(
    rec: QuarcRecording,
    base: Rig,
    target: str = "arm",
    *,
    friction: str = "viscous",
    validate: bool = True,
) -> KindFit:
    """Identify the arm and the motor from a recording of a designed excitation (the module's fit).

    Parameters
    ----------
    rec : QuarcRecording
        The recording, with the voltage pulse's columns (``Vm``, ``Im``, ``theta``; read with
        ``read_quarc(path, "voltage-pulse")``), from the arm at rest.
    base : Rig
        The rig the fit starts from (a preset or a previous identification: its pendulum, stops and amplifier
        are kept; its ``m``, ``R`` split ``E``).
    target : str
        What the excitation was designed for, one of :data:`FIT_TARGETS`; the fit is the same, the target
        names the quantities it was designed to narrow (in ``KindFit.model``).
    friction : str
        The arm friction law, one of :data:`EXCITATION_FRICTION`, or ``"auto"`` (with ``validate``): each
        fitted to the first half and the one with the least held-out error on the second kept, the Coulomb
        term only if its interval excludes zero.
    validate : bool
        Also fit the first half and score the held-out rest (:func:`~furutalab.ident.realfits.validate_fit`);
        ``False`` skips it (half the time).

    Returns
    -------
    KindFit
        One part ``"designed excitation"`` with ``E``, ``k/E``, ``theta_rest``, ``c/E`` (and ``T_arm/E``),
        ``R_m``, ``k_m`` and the start angle, their 95 % intervals (``parts[...].estimates()``); ``preset`` holds
        the rig values (``J_arm``, ``k_cable``, ``c``, ``R_m``, ``k_m`` ...).

    Raises
    ------
    ParameterError
        An unknown target or friction law, or a recording without the voltage pulse's columns.

    Examples
    --------
    >>> from furutalab.ident.design import design_excitation
    >>> rig = Rig.preset("qube-servo-3-identified")
    >>> exc = design_excitation(rig, "arm", duration=1.0)
    >>> rec = simulate_excitation(rig, exc.volts, exc.dt, seed=0)
    >>> fit = fit_excitation(rec, rig, "arm", validate=False)
    >>> lo, hi = fit.parts["designed excitation"].estimates()["E"].ci95
    >>> bool(lo < rig.params.E < hi)
    True
    """
    if target not in FIT_TARGETS:
        raise ParameterError(f"target must be one of {list(FIT_TARGETS)} for a voltage recording, got {target!r}")
    if friction not in (*EXCITATION_FRICTION, "auto") or (friction == "auto" and not validate):
        raise ParameterError(
            f"friction must be one of {list(EXCITATION_FRICTION)}, or 'auto' (with validate), got {friction!r}"
        )
    missing = sorted({"Vm", "Im", "theta"} - set(rec.data))
    if missing:
        raise ParameterError(f"{rec.path!r}: a designed-excitation recording needs columns {missing}")
    rec = dataclasses.replace(rec, kind="voltage-pulse")
    w = Window(0, rec.t.size)
    predict = predictor(rec, base, lambda v: (v["theta_start"], np.pi, 0.0, 0.0), _to_rig(base))
    weights = {"theta": float(NOISE["theta"]), "Im": float(NOISE["Im"])}
    laws = EXCITATION_FRICTION if friction == "auto" else (friction,)
    cands: dict[str, tuple[list[list[Param]], dict[str, float]]] = {
        f: ([_started(rec, predict, weights, _params(rec, base, f))], {}) for f in laws
    }
    how = "designed excitation, output error"
    with np.errstate(over="ignore", invalid="ignore"):  # a law fitted at a bound: its draws stay at the bound
        best, full, first, scores = select(rec, predict, weights, cands, w, how, held_out=validate)
        if best == "coulomb+viscous" and friction == "auto" and not _significant(full, "T_arm/E"):
            best, full, first, _ = select(rec, predict, weights, {"viscous": cands["viscous"]}, w, how)
    full = encoder_rounding_floor(full, weighted(rec, predict, weights, w), predict(point(full), w)["theta"], weights)
    values = _to_rig(base)(point(full))
    src = rec.path.rsplit("/", 1)[-1]
    prov = {k: f"identified from {src} (designed excitation, output error on theta and Im)" for k in values}
    val = validate_fit(rec, predict, full, first, w, "theta", w.take(rec, "Vm")) if validate else None
    return KindFit(
        "designed-excitation",
        rec.path,
        {"designed excitation": full},
        f"linear cable spring, {best} arm friction, R-L motor (designed for {', '.join(TARGETS[target][0])})",
        scores,
        preset=values,
        provenance=prov,
        validation={"designed-excitation": val} if val is not None else {},
    )


def _designed_intervals(truth: Rig, exc: Excitation, seed: int, base: Rig) -> dict[str, tuple[float, float, float]]:
    rec = simulate_excitation(truth, exc.volts, exc.dt, seed)
    fit = fit_excitation(rec, base, exc.target, validate=False)
    return {k: (e.ci95[0], e.value, e.ci95[1]) for k, e in fit.parts["designed excitation"].estimates().items()}


def compare_experiments(
    designs: Sequence[Excitation],
    seeds: Sequence[int],
    *,
    truth: Rig | None = None,
    base: Rig | None = None,
    workers: int = 1,
) -> dict[str, dict[str, dict[str, Any]]]:
    """Score designs end to end against the shipped kind of experiment on a simulated rig.

    For every seed each designed excitation is recorded on ``truth`` (:func:`simulate_excitation`) and fitted
    (:func:`fit_excitation`, started from ``base``); the shipped recordings' kind of experiment (free
    oscillation, cable return, voltage pulse into the stop) is recorded on the same rig with the same seed
    and identified by the shipped pipeline (:func:`furutalab.ident.coverage.score_seed`, the truth's friction
    laws given). Each target quantity's 95 % half-width (relative to the truth) and coverage are kept.

    Parameters
    ----------
    designs : sequence of Excitation
        The designs (each one's target names the quantities scored), one per target.
    seeds : sequence of int
        The noise seeds.
    truth : Rig, optional
        The simulated rig (default :func:`~furutalab.ident.synthetic.coverage_truth`).
    base : Rig, optional
        Where the designed fit starts (default the ``qube-servo-3-identified`` preset).
    workers : int
        Processes to run seeds in (1: in this process).

    Returns
    -------
    dict
        Per target, per target quantity (and those of :data:`ALSO_SCORED`): ``truth``, ``designed`` and
        ``shipped`` (each a dict with ``half_widths``, one relative 95 % half-width per seed, and ``covers``,
        one bool per seed), and ``ratio``: the median shipped half-width over the median designed one.
    """
    from furutalab.ident.coverage import truth_values
    from furutalab.ident.synthetic import coverage_truth

    truth = truth or coverage_truth()
    base = base or Rig.preset("qube-servo-3-identified")
    jobs = [(int(s), truth, base, tuple(designs)) for s in seeds]
    if workers > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(workers) as pool:
            runs = list(pool.map(_seed_run, jobs))
    else:
        runs = [_seed_run(j) for j in jobs]
    tv = truth_values(truth)
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for exc in designs:
        tab = out.setdefault(exc.target, {})
        for n in TARGETS[exc.target][0] + ALSO_SCORED.get(exc.target, ()):
            row: dict[str, Any] = {"truth": tv[n]}
            for kind in ("designed", "shipped"):
                got = [r[exc.target if kind == "designed" else "shipped"][n] for r in runs]
                row[kind] = {
                    "half_widths": [(hi - lo) / 2 / abs(tv[n]) for lo, _, hi in got],
                    "covers": [bool(lo <= tv[n] <= hi) for lo, _, hi in got],
                }
            row["ratio"] = float(np.median(row["shipped"]["half_widths"]) / np.median(row["designed"]["half_widths"]))
            tab[n] = row
    return out


def _seed_run(job: tuple[int, Rig, Rig, tuple[Excitation, ...]]) -> dict[str, dict[str, tuple[float, float, float]]]:
    """One seed: every design's intervals and the shipped pipeline's (:func:`compare_experiments`)."""
    from furutalab.ident.coverage import score_seed

    seed, truth, base, designs = job
    out = {exc.target: _designed_intervals(truth, exc, seed, base) for exc in designs}
    out["shipped"] = score_seed(seed, truth)
    return out


def comparison_table(result: dict[str, dict[str, dict[str, Any]]]) -> str:
    """A text table of :func:`compare_experiments`'s result.

    Parameters
    ----------
    result : dict
        :func:`compare_experiments`'s result.

    Returns
    -------
    str
        Per target quantity: the median relative 95 % half-widths of the shipped kind and of the design, their
        ratio, and how many seeds' intervals cover the truth.
    """
    rows = [
        f"  {'target':7s} {'quantity':10s} {'shipped +-':>11s} {'designed +-':>11s} {'ratio':>7s}"
        f" {'shipped covers':>14s} {'designed covers':>15s}"
    ]
    for target, tab in result.items():
        for n, r in tab.items():
            sh, de = r["shipped"], r["designed"]
            k = len(de["covers"])
            rows.append(
                f"  {target:7s} {n:10s} {100 * np.median(sh['half_widths']):10.3g}% "
                f"{100 * np.median(de['half_widths']):10.3g}% {r['ratio']:7.3g} {sum(sh['covers']):>8d}/{k:<5d}"
                f" {sum(de['covers']):>9d}/{k:<5d}"
            )
    return "\n".join(rows)
