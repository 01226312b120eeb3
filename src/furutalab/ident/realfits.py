"""Fits to real recordings of the three QUBE-Servo experiments (docs/identification.md, "Real recordings").

Every mechanical fit is output error through the simulated rig itself (:func:`furutalab.ident.replay.simulate_kind`,
the same model a replay and a controller design use), so the large-angle nonlinearity, the pendulum's coupling
and the effects of :mod:`furutalab.plant.rig_effects` are in the model rather than in the residuals. Each fit is
parametrised by what its recording identifies (:mod:`furutalab.ident.splits`):

* free oscillation (arm held): ``m g l / G`` [1/s^2] and the bearing friction over ``G``: viscous ``b_p/G``
  [1/s], dry ``T_pen/G`` [1/s^2], or both;
* cable return (motor unpowered): the cable's ``k/E`` [1/s^2] and rest angle, and the arm friction over ``E``:
  a saturating ``T tanh(theta' / v_arm)`` (its slope ``c_arm/E`` and ``v_arm``), viscous ``c/E``, or Coulomb +
  viscous ``c/E`` and ``T_arm/E``;
* voltage pulse (:mod:`furutalab.ident.pulsefits`): the motor's ``R_m`` and ``k_m`` from the aligned
  electrical equation, then the total arm inertia ``E`` [kg m^2] from the flight, whose torque is known.

Where a recording admits several friction laws, each is fitted to the first half of the recording and scored on
the second (held-out fit %); the best is refitted to the whole. Intervals come from a residual block bootstrap
(:mod:`furutalab.ident.uncertainty`) and lie inside each quantity's physical bounds.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from furutalab.errors import ParameterError
from furutalab.ident.fits import Estimate
from furutalab.ident.oe import OEFit, Param, fit_output_error
from furutalab.ident.quarc import QuarcRecording
from furutalab.ident.replay import (
    COUNT,
    Window,
    fit_percent,
    motor_lag,
    motor_regression,
    peaks,
    release,
    rest_angle,
    simulate_window,
)
from furutalab.ident.splits import QUBE_TOLERANCE, Tolerance, datasheet_draws, derive
from furutalab.ident.uncertainty import bootstrap_draws, interval
from furutalab.ident.validation import cross_correlation, ljung_box
from furutalab.plant.params import PendulumParams
from furutalab.plant.rig import Rig
from furutalab.plant.rig import apply_values as apply

__all__ = [
    "KindFit",
    "free_oscillation_recording",
    "fit_pendulum",
    "fit_cable",
    "fit_motor",
    "motor_lag",
    "apply",
    "point",
    "predictor",
    "weighted",
    "select",
    "validate_fit",
    "first_part",
    "release_params",
    "release_state",
    "resolution_limited",
    "arm_to_rig",
    "FRICTION_MODELS",
    "ARM_FRICTION_MODELS",
]

#: pendulum bearing friction laws
FRICTION_MODELS = ("viscous", "coulomb", "both")
#: arm friction laws
ARM_FRICTION_MODELS = ("tanh", "viscous", "coulomb+viscous")
#: velocity scale of the smoothed sign of the Coulomb + viscous arm law [rad/s]
V_SIGN = 0.05
#: the share of a recording that the model choice fits; the rest is held out
HELD_OUT_SPLIT = 0.5
#: the names a fit uses for the start state, not physical parameters
START_NAMES = ("alpha_offset", "alpha_start", "rate_start", "theta_start")


@dataclass(frozen=True)
class KindFit:
    """The fit of one recording (or of the arm from two): its output-error parts, the model chosen and the
    held-out fit % of each candidate, the motor's regression, the physical splits, the values a preset takes
    and where each came from, the consistency checks and the validation of every recording."""

    kind: str
    path: str
    parts: dict[str, OEFit]
    model: str = ""
    scores: dict[str, float] = field(default_factory=dict)
    extra: dict[str, Estimate] = field(default_factory=dict)
    derived: dict[str, Estimate] = field(default_factory=dict)
    preset: dict[str, float] = field(default_factory=dict)
    provenance: dict[str, str] = field(default_factory=dict)
    checks: dict[str, Any] = field(default_factory=dict)
    validation: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: fits made only for a check (not part of the identified model)
    auxiliary: dict[str, OEFit] = field(default_factory=dict)

    def values(self) -> dict[str, float]:
        """The values a rig preset takes from this fit."""
        return dict(self.preset)

    def unidentified(self) -> tuple[str, ...]:
        """Names fixed at their datasheet values because a recording could not separate them."""
        return tuple(n for f in self.parts.values() for n in f.unidentified)

    def identified(self) -> dict[str, Estimate]:
        """What the recordings identify: the fitted combinations (without the start states) and the motor."""
        out = {}
        for f in self.parts.values():
            out.update({k: e for k, e in f.estimates().items() if k not in START_NAMES})
        return {**out, **self.extra}

    def estimates(self) -> dict[str, Estimate]:
        """Every estimate: the identified combinations, the start states, the motor and the splits."""
        out: dict[str, Estimate] = {}
        for f in self.parts.values():
            out.update(f.estimates())
        return {**out, **self.extra, **self.derived}

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "file": self.path,
            "model": self.model,
            "held_out_fit_percent": self.scores,
            "parts": {k: f.to_dict() for k, f in self.parts.items()},
            "auxiliary": {k: f.to_dict() for k, f in self.auxiliary.items()},
            "motor": {k: e.to_dict() for k, e in self.extra.items()},
            "derived": {k: e.to_dict() for k, e in self.derived.items()},
            "checks": self.checks,
            "validation": self.validation,
        }


def point(f: OEFit) -> dict[str, float]:
    """A fit's values, free and fixed, by name."""
    return {**f.fixed, **dict(zip(f.names, f.x.tolist(), strict=True))}


# ------------------------------------------------------------------------------------ common machinery
Predict = Callable[[dict[str, float], Window], dict[str, NDArray[np.float64]]]


def predictor(
    rec: QuarcRecording,
    base: Rig,
    x0: Callable[[dict[str, float]], tuple[float, ...]],
    to_rig: Callable[[dict[str, float]], dict[str, float]],
) -> Predict:
    """``predict(values, window)``: the simulated channels of ``rec`` over ``window`` on ``base`` with the
    rig values ``to_rig(values)``, from ``x0(values)`` (the pendulum angle shifted by ``alpha_offset``)."""

    def predict(v: dict[str, float], w: Window) -> dict[str, NDArray[np.float64]]:
        sim = simulate_window(rec, apply(base, to_rig(v)), w, x0(v))
        if "alpha" in sim:
            sim["alpha"] = sim["alpha"] + v.get("alpha_offset", 0.0)
        return sim

    return predict


def weighted(
    rec: QuarcRecording, predict: Predict, channels: dict[str, float], w: Window
) -> Callable[[dict[str, float]], NDArray[np.float64]]:
    """The residual ``(simulated - recorded) / weight`` of each channel over ``w``, concatenated."""
    y = {k: w.take(rec, k) for k in channels}

    def resid(v: dict[str, float]) -> NDArray[np.float64]:
        sim = predict(v, w)
        return np.concatenate([(sim[k] - y[k]) / s for k, s in channels.items()])

    return resid


def first_part(w: Window, share: float = HELD_OUT_SPLIT) -> Window:
    """The first ``share`` of a window (the estimation data; the rest is held out)."""
    return Window(w.i0, w.i0 + max(int(share * (w.i1 - w.i0)), 16))


def _started(params: Sequence[Param], f: OEFit) -> list[Param]:
    """``params`` started from a previous fit's values (inside their bounds)."""
    v = point(f)
    return [dataclasses.replace(q, start=float(np.clip(v.get(q.name, q.start), q.lower, q.upper))) for q in params]


def select(
    rec: QuarcRecording,
    predict: Predict,
    channels: dict[str, float],
    candidates: dict[str, tuple[list[list[Param]], dict[str, float]]],
    w: Window,
    method: str,
    *,
    held_out: bool = True,
) -> tuple[str, OEFit, OEFit, dict[str, float]]:
    """Fit each candidate model ``{name: (parameter lists to start from, fixed values)}`` to the first part of
    ``w``, score it by its fit % on the held-out rest (the first channel; the least held-out squared error wins,
    which ranks as the fit % does and stays defined when the rest never moves); refit the best to all of ``w``.
    Returns the name, the full fit, the first part's fit and every candidate's held-out fit %. Without
    ``held_out`` (one candidate only), the full fit alone, which is also returned as the first part's."""
    if not held_out:
        if len(candidates) != 1:
            raise ParameterError(f"choosing among {sorted(candidates)} needs held-out data")
        name, (starts, fixed) = next(iter(candidates.items()))
        resid = weighted(rec, predict, channels, w)
        fits = [fit_output_error(resid, ps, fixed=fixed, method=f"{method} ({name})") for ps in starts]
        full = min(fits, key=lambda f: f.rss)
        return name, full, full, {}
    est = first_part(w)
    main = next(iter(channels))
    y = w.take(rec, main)
    cut = est.i1 - w.i0
    halves, scores, errors = {}, {}, {}
    for name, (starts, fixed) in candidates.items():
        m = f"{method} ({name})"
        fits = [fit_output_error(weighted(rec, predict, channels, est), ps, fixed=fixed, method=m) for ps in starts]
        halves[name] = min(fits, key=lambda f: f.rss)
        sim = predict(point(halves[name]), w)[main]
        scores[name] = fit_percent(y[cut:], sim[cut:])
        errors[name] = float(np.sum((y[cut:] - sim[cut:]) ** 2))
    best = min(errors, key=errors.__getitem__)  # the fit % ranks alike, and stays defined on a still rest
    starts, fixed = candidates[best]
    resid = weighted(rec, predict, channels, w)
    fulls = [  # from the first part's fit and from every start: the whole recording may have several minima
        fit_output_error(resid, ps, fixed=fixed, method=f"{method} ({best})")
        for ps in (_started(starts[0], halves[best]), *starts)
    ]
    full = min(fulls, key=lambda f: f.rss)
    return best, full, halves[best], scores


def validate_fit(
    rec: QuarcRecording,
    predict: Predict,
    full: OEFit,
    half: OEFit,
    w: Window,
    channel: str,
    u: NDArray[np.float64] | None = None,
) -> dict[str, Any]:
    """In-sample and held-out fit % of ``channel`` over ``w``, the Ljung-Box whiteness test of the in-sample
    residuals, and their cross-correlation with the input ``u`` (over ``w``) when there is one."""
    y = w.take(rec, channel)
    sim = predict(point(full), w)[channel]
    cut = first_part(w).i1 - w.i0
    held = predict(point(half), w)[channel]
    r = y - sim
    out: dict[str, Any] = {
        "channel": channel,
        "fit_in_sample": fit_percent(y, sim),
        "fit_held_out": fit_percent(y[cut:], held[cut:]),
        "held_out_from_s": float(rec.t[w.i0 + cut] - rec.t[w.i0]),
        "ljung_box": ljung_box(r),
        "residual_rms": float(np.sqrt(np.mean(r**2))),
    }
    if u is not None:
        out["input_xcorr"] = cross_correlation(r, u)
    return out


# ------------------------------------------------------------------------------------ free oscillation
def _swing_start(rec: QuarcRecording, base: Rig) -> tuple[float, float, float, float]:
    """Starting values from the swings: ``m g l / G`` from the mean period, the rest offset, and the bearing
    friction over ``G`` read as viscous (from the logarithmic decrement) or as dry (from the linear one)."""
    w = release(rec)
    a = w.take(rec, "alpha")
    rest = rest_angle(rec.data["alpha"])
    pk = peaks(a - rest)
    half = float(np.mean(np.diff(w.t(rec)[pk])))
    w2 = (np.pi / half) ** 2
    amp = np.abs(a[pk] - rest)
    n = max(amp.size - 1, 1)
    sigma = max(float(np.log(amp[0] / max(amp[-1], 1e-12))) / (n * half), 1e-6)  # decay rate [1/s]
    tau = max(float(amp[0] - amp[-1]) / n, 1e-9) * w2 / 2  # each swing loses 2 (T/G) / omega^2
    return w2, rest, 2 * sigma, tau


def free_oscillation_recording(t: NDArray[np.float64], alpha: NDArray[np.float64], path: str = "") -> QuarcRecording:
    """A free oscillation from arrays: time [s] and the pendulum angle from the hanging rest [rad]."""
    return QuarcRecording(
        "free-oscillation", path or "free oscillation", np.asarray(t, float), {"alpha": np.asarray(alpha, float)}
    )


def _pendulum_to_rig(p: PendulumParams) -> Callable[[dict[str, float]], dict[str, float]]:
    """The rig values of a free-oscillation fit, with ``p``'s (datasheet) ``m``, ``g``, ``l``: the trace depends
    on the ratios alone, so the split does not change the fit."""

    def f(v: dict[str, float]) -> dict[str, float]:
        G = p.m * p.g * p.l / v["mgl/G"]
        return {"J_pen": G - p.m * p.l**2, "b_p": v.get("b_p/G", 0.0) * G, "T_pen": v.get("T_pen/G", 0.0) * G}

    return f


def _pendulum_split(f: OEFit, p: PendulumParams, tol: Tolerance) -> dict[str, Estimate]:
    """``G``, ``J_pen``, ``b_p``, ``T_pen`` from the fitted ratios and the datasheet's ``m``, ``l``, ``g``."""
    n = f.draws.shape[0]
    ds = datasheet_draws(p, tol, n)
    draws = {**ds, "w2": f.draw("mgl/G"), "bG": f.draw("b_p/G"), "TG": f.draw("T_pen/G")}
    pt = {"m": p.m, "l": p.l, "R": p.R, "g": p.g, "w2": f.value("mgl/G"), "bG": f.value("b_p/G")}
    pt["TG"] = f.value("T_pen/G")
    how = "split with the datasheet's m, l, g (95 % tolerances: " + f"m {tol.m:g} kg, l {tol.l:g} m, g {tol.g:g} m/s^2)"
    formulas: dict[str, tuple[Callable[..., Any], str]] = {
        "G": (lambda m, l, g, w2, **_: m * g * l / w2, "G = m g l / (mgl/G); " + how),  # noqa: E741
        "J_pen": (lambda m, l, g, w2, **_: m * g * l / w2 - m * l**2, "J_pen = G - m l^2; " + how),  # noqa: E741
    }
    if f.value("b_p/G") > 0 or "b_p/G" in f.names:
        formulas["b_p"] = (lambda m, l, g, w2, bG, **_: bG * m * g * l / w2, "b_p = (b_p/G) G; " + how)  # noqa: E741
    if f.value("T_pen/G") > 0 or "T_pen/G" in f.names:
        formulas["T_pen"] = (lambda m, l, g, w2, TG, **_: TG * m * g * l / w2, "T_pen = (T_pen/G) G; " + how)  # noqa: E741
    return derive(formulas, pt, draws)


def fit_pendulum(
    rec: QuarcRecording,
    base: Rig,
    *,
    friction: str = "auto",
    tolerance: Tolerance = QUBE_TOLERANCE,
    validate: bool = True,
) -> KindFit:
    """Fit a free oscillation (arm held): ``mgl/G`` [1/s^2] and the bearing friction ``b_p/G`` [1/s],
    ``T_pen/G`` [1/s^2]; ``friction`` is one of :data:`FRICTION_MODELS` or ``"auto"`` (the best held-out fit).
    The splits ``J_pen`` [kg m^2], ``b_p`` [N m s/rad], ``T_pen`` [N m] use ``base``'s ``m``, ``l``, ``g`` with
    ``tolerance``. ``validate=False`` (a given ``friction`` only) skips the held-out fit and the validation."""
    if rec.kind != "free-oscillation":
        raise ParameterError(f"fit_pendulum needs a free-oscillation recording, got {rec.kind!r}")
    if friction not in (*FRICTION_MODELS, "auto"):
        raise ParameterError(f"friction must be 'auto' or one of {FRICTION_MODELS}, got {friction!r}")
    w2, rest, bG0, TG0 = _swing_start(rec, base)
    p = base.params
    w = release(rec)
    a0 = float(w.take(rec, "alpha")[0])
    pos = (0.0, np.inf)
    common = [
        Param("mgl/G", w2, 0.25 * w2, min(4 * w2, 0.999 * p.g / p.l), unit="1/s^2", physical=pos),
        Param("alpha_offset", rest, rest - 3 * COUNT, rest + 3 * COUNT, unit="rad"),
        Param("alpha_start", a0, a0 - 2 * COUNT, a0 + 2 * COUNT, unit="rad"),
        Param("rate_start", 0.0, -2 * COUNT / rec.dt, 2 * COUNT / rec.dt, unit="rad/s"),
    ]
    bp = Param("b_p/G", bG0, 0.0, 100 * bG0, unit="1/s", physical=pos)
    Tp = Param("T_pen/G", TG0, 0.0, 100 * TG0, unit="1/s^2", physical=pos)
    half = dataclasses.replace
    laws = {
        "viscous": ([[*common, bp]], {"T_pen/G": 0.0}),
        "coulomb": ([[*common, Tp]], {"b_p/G": 0.0}),
        "both": ([[*common, half(bp, start=bG0 / 2), half(Tp, start=TG0 / 2)]], {}),
    }
    cands = laws if friction == "auto" else {friction: laws[friction]}

    def x0(v: dict[str, float]) -> tuple[float, ...]:
        return (0.0, np.pi + v["alpha_start"] - v["alpha_offset"], 0.0, v["rate_start"])

    predict = predictor(rec, base, x0, _pendulum_to_rig(p))
    best, full, first, scores = select(
        rec, predict, {"alpha": COUNT}, cands, w, "free oscillation, output error", held_out=validate
    )
    derived = _pendulum_split(full, p, tolerance)
    values = _pendulum_to_rig(p)(point(full))
    src = rec.path.rsplit("/", 1)[-1]
    prov: dict[str, str] = {
        k: f"{derived[k].method.split(';')[0]} with the datasheet m, l, g, from {src}"
        for k in ("J_pen", "b_p", "T_pen")
        if k in derived
    }
    for k in ("b_p", "T_pen"):
        prov.setdefault(k, f"0 by the model chosen for {src} ({best} bearing friction)")
    return KindFit(
        rec.kind,
        rec.path,
        {"free oscillation": full},
        f"{best} bearing friction",
        scores,
        derived=derived,
        preset=values,
        provenance=prov,
        validation={rec.kind: validate_fit(rec, predict, full, first, w, "alpha")} if validate else {},
    )


# ------------------------------------------------------------------------------------ cable return
def release_params(rec: QuarcRecording, w: Window) -> list[Param]:
    """The arm's angle and speed at the window's first sample: the encoder hides the first count of motion,
    so the release happened up to a few samples earlier and the arm may already move."""
    th0 = float(rec.data["theta"][w.i0])
    return [
        Param("theta_start", th0, th0 - COUNT, th0 + COUNT, unit="rad"),
        Param("rate_start", 0.0, -0.5, 0.5, unit="rad/s"),
    ]


def release_state(v: dict[str, float]) -> tuple[float, ...]:
    """The rig state at a cable return's release."""
    return (v["theta_start"], np.pi, v["rate_start"], 0.0)


def arm_to_rig(p: PendulumParams) -> Callable[[dict[str, float]], dict[str, float]]:
    """The rig values of an arm fit: the ratios to the total arm inertia ``E`` (``v["E"]``, or ``p.E``) times
    ``E``, ``J_arm = E - m R^2``, and the motor's ``R_m``, ``k_m`` when given."""

    def f(v: dict[str, float]) -> dict[str, float]:
        E = v.get("E", p.E)
        out = {"k_cable": v["k/E"] * E, "theta_rest": v["theta_rest"], "c": v.get("c/E", 0.0) * E}
        out["J_arm"] = E - p.m * p.R**2
        if "c_arm/E" in v:
            out.update(T_arm=v["c_arm/E"] * E * v["v_arm"], v_arm=v["v_arm"])
        elif "T_arm/E" in v:
            out.update(T_arm=v["T_arm/E"] * E, v_arm=V_SIGN)
        else:
            out["T_arm"] = 0.0
        out.update({k: v[k] for k in ("R_m", "k_m") if k in v})
        return out

    return f


def _cable_laws(w0: float, w: Window, rec: QuarcRecording, rest: float) -> dict[str, Any]:
    """The candidate arm friction laws, each with its starts: the stiffness from the quarter period and four
    times it (a heavily damped return crosses its rest late), the tanh knee either side of the return's
    speeds."""
    pos = (0.0, np.inf)

    def common(k: float) -> list[Param]:
        return [
            Param("k/E", k, 0.01 * w0**2, 100 * w0**2, unit="1/s^2", physical=pos),
            Param("theta_rest", rest, rest - 0.3, rest + 0.3, unit="rad"),
            *release_params(rec, w),
        ]

    def cE(c: float) -> Param:
        return Param("c/E", c, 0.0, 50 * w0, unit="1/s", physical=pos)

    def law(name: str, k: float, v0: float) -> list[Param]:
        if name == "tanh":
            return [
                *common(k),
                Param("c_arm/E", w0, 0.0, 50 * w0, unit="1/s", physical=pos),
                Param("v_arm", v0, 0.005, 20.0, unit="rad/s", physical=pos),
            ]
        if name == "viscous":
            return [*common(k), cE(w0)]
        return [*common(k), cE(w0 / 2), Param("T_arm/E", w0 / 4, 0.0, 50 * w0, None, "1/s^2", pos)]

    ks = (w0**2, 4 * w0**2)
    return {
        "tanh": ([law("tanh", k, v0) for k in ks for v0 in (0.5, 5.0)], {}),
        "viscous": ([law("viscous", k, 0.0) for k in ks], {}),
        "coulomb+viscous": ([law("coulomb+viscous", k, 0.0) for k in ks], {}),
    }


def fit_cable(rec: QuarcRecording, base: Rig, *, friction: str = "auto", validate: bool = True) -> KindFit:
    """Fit a cable return (motor unpowered): the cable's ``k/E`` [1/s^2] and ``theta_rest`` [rad], and the arm
    friction over the total arm inertia ``E`` in one of :data:`ARM_FRICTION_MODELS` (``"auto"``: the best
    held-out fit). The recording sees only these ratios; the preset's ``k_cable``, ``c``, ``T_arm`` use
    ``base``'s ``E`` (a voltage pulse identifies it, :func:`furutalab.ident.pulsefits.fit_arm`).
    ``validate=False`` (a given ``friction`` only) skips the held-out fit and the validation."""
    if rec.kind != "cable-return":
        raise ParameterError(f"fit_cable needs a cable-return recording, got {rec.kind!r}")
    if friction not in (*ARM_FRICTION_MODELS, "auto"):
        raise ParameterError(f"friction must be 'auto' or one of {ARM_FRICTION_MODELS}, got {friction!r}")
    w = release(rec)
    th = w.take(rec, "theta")
    rest = float(th[-1])
    cross = np.nonzero(np.diff(np.signbit(th - rest)))[0]
    tq = float(w.t(rec)[cross[0]]) if cross.size else 0.3  # a quarter period to the first crossing of the rest
    laws = _cable_laws(np.pi / (2 * tq), w, rec, rest)
    cands = laws if friction == "auto" else {friction: laws[friction]}
    predict = predictor(rec, base, release_state, arm_to_rig(base.params))
    best, full, first, scores = select(
        rec, predict, {"theta": COUNT}, cands, w, "cable return, output error", held_out=validate
    )
    full = resolution_limited(full, "theta_rest")
    values = arm_to_rig(base.params)(point(full))
    values.pop("J_arm")
    src = rec.path.rsplit("/", 1)[-1]
    prov = {k: f"identified over the datasheet's total arm inertia E from {src}" for k in ("k_cable", "c", "T_arm")}
    prov.update(theta_rest=f"identified from {src}", v_arm=f"{best} arm friction, from {src}")
    return KindFit(
        rec.kind,
        rec.path,
        {"cable return": full},
        f"linear cable spring, {best} arm friction",
        scores,
        preset=values,
        provenance=prov,
        validation={rec.kind: validate_fit(rec, predict, full, first, w, "theta")} if validate else {},
    )


def resolution_limited(f: OEFit, name: str, step: float = COUNT, seed: int = 4) -> OEFit:
    """``f`` with an encoder's resolution added to the draws of ``name``, a still angle.

    An arm that settles stays on one count, and where in the count it rests is not in the data: the rounding
    error of a still angle is one fixed number, not the random error the block bootstrap resamples (on the
    simulated rig the bootstrap interval of the rest angle, a fifth of a count wide, covered the truth in half
    the seeds). The draws get an independent uniform error of one count, ``U(-step/2, step/2)``.

    Parameters
    ----------
    f : OEFit
        The fit.
    name : str
        The free parameter that is a still angle [rad].
    step : float
        The encoder's count [rad].
    seed : int
        Random seed.

    Returns
    -------
    OEFit
        The fit with the widened draws (and their covariance).
    """
    if name not in f.names:
        return f
    i = f.names.index(name)
    draws = f.draws.copy()
    draws[:, i] += np.random.default_rng(seed).uniform(-step / 2, step / 2, draws.shape[0])
    return dataclasses.replace(f, draws=draws, cov=np.atleast_2d(np.cov(draws.T)))


# ------------------------------------------------------------------------------------ motor
def fit_motor(rec: QuarcRecording, *, lag: int | None = None) -> dict[str, Estimate]:
    """``R_m`` [Ohm] and ``k_m`` [V s/rad = N m/A] from ``V_m(k - lag) = R_m I_m(k) + k_m theta'(k)`` over the
    whole pulse recording (linear least squares on the aligned pair; ``lag`` from :func:`motor_lag` when None),
    with 95 % intervals from a residual block bootstrap (:mod:`furutalab.ident.uncertainty`), both positive.
    The inductive drop ``L_m dI/dt`` is left out: ``L_m / R_m`` is about 0.15 ms, far below the 2 ms sample
    time.

    Examples
    --------
    >>> from furutalab.data import qube_servo_3
    >>> from furutalab.ident.quarc import read_quarc
    >>> est = fit_motor(read_quarc(qube_servo_3("voltage-pulse"), "voltage-pulse"))
    >>> est["R_m"].ci95[0] < est["R_m"].value < est["R_m"].ci95[1]
    True
    """
    if rec.kind != "voltage-pulse":
        raise ParameterError(f"fit_motor needs a voltage-pulse recording, got {rec.kind!r}")
    if lag is None:
        lag = motor_lag(rec)[0]
    A, V = motor_regression(rec, lag)
    x, *_ = np.linalg.lstsq(A, V, rcond=None)
    r = A @ x - V
    draws = bootstrap_draws(A, r, np.asarray(x, np.float64), [(0.0, np.inf)] * 2)
    rms = float(np.sqrt(np.mean(r**2)))
    how = f"V(k-{lag}) = R I(k) + k w(k), block bootstrap"
    return {n: Estimate(n, float(x[i]), interval(draws[:, i]), how, rms) for i, n in enumerate(("R_m", "k_m"))}
