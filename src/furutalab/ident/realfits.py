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
    peaks,
    release,
    rest_angle,
    simulate_kind,
    simulate_window,
)
from furutalab.ident.splits import QUBE_TOLERANCE, Tolerance, datasheet_draws, derive
from furutalab.ident.uncertainty import Rounded, bootstrap_draws, interval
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
    "current_regression",
    "motor_lag",
    "apply",
    "point",
    "predictor",
    "weighted",
    "noise_segments",
    "select",
    "validate_fit",
    "first_part",
    "release_params",
    "release_state",
    "release_predictor",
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
#: relative difference of held-out errors below which two candidate models tie (the fits' convergence)
TIE = 1e-6
#: the share of a recording that the model choice fits; the rest is held out
HELD_OUT_SPLIT = 0.5
#: the names a fit uses for the start state, not physical parameters
START_NAMES = ("alpha_offset", "alpha_start", "rate_start", "theta_start", "release_delay")
#: the longest a cable return's arm may have moved, unseen within its held count, before the window [s]
MAX_RELEASE_DELAY = 0.1


@dataclass(frozen=True)
class KindFit:
    """The fit of one recording (or of the arm from two): parts, model chosen, splits, preset values, checks.

    Attributes
    ----------
    kind : str
        The experiment kind (``"free-oscillation"``, ``"cable-return"``, ``"voltage-pulse"``), or ``"arm"``
        for the arm fitted from a cable return and a voltage pulse together.
    path : str
        The recording's file (or files).
    parts : dict of str to OEFit
        The output-error fits by name (e.g. ``"free oscillation"``, ``"cable return"``).
    model : str
        The model chosen, e.g. ``"viscous bearing friction"``.
    scores : dict of str to float
        Held-out fit [%] of each candidate model (empty when no choice was made).
    extra : dict of str to Estimate
        The motor's regression (``R_m`` [Ohm], ``k_m`` [V s/rad]) when fitted.
    derived : dict of str to Estimate
        The physical splits with datasheet values (e.g. ``G``, ``J_pen`` [kg m^2], ``b_p``, ``T_pen``).
    preset : dict of str to float
        The values a rig preset takes from this fit, by :class:`~furutalab.plant.rig.Rig` field.
    provenance : dict of str to str
        Where each preset value came from, one sentence each.
    checks : dict
        Consistency checks, e.g. the ratios a cable return and a voltage pulse share, compared, and the
        cross-recording fit %.
    validation : dict of str to dict
        Per recording kind, :func:`validate_fit`'s result.
    auxiliary : dict of str to OEFit
        Fits made only for a check (not part of the identified model).
    """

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
        """The values a rig preset takes from this fit.

        Returns
        -------
        dict of str to float
            A copy of ``preset``.
        """
        return dict(self.preset)

    def unidentified(self) -> tuple[str, ...]:
        """Names fixed at their datasheet values because a recording could not separate them.

        Returns
        -------
        tuple of str
            Over all parts, in order.
        """
        return tuple(n for f in self.parts.values() for n in f.unidentified)

    def identified(self) -> dict[str, Estimate]:
        """What the recordings identify: the fitted combinations (without the start states) and the motor.

        Returns
        -------
        dict of str to Estimate
            The parts' estimates except :data:`START_NAMES`, and ``extra``.
        """
        out = {}
        for f in self.parts.values():
            out.update({k: e for k, e in f.estimates().items() if k not in START_NAMES})
        return {**out, **self.extra}

    def estimates(self) -> dict[str, Estimate]:
        """Every estimate: the identified combinations, the start states, the motor and the splits.

        Returns
        -------
        dict of str to Estimate
            The parts' estimates, ``extra`` and ``derived`` (later ones win on a shared name).
        """
        out: dict[str, Estimate] = {}
        for f in self.parts.values():
            out.update(f.estimates())
        return {**out, **self.extra, **self.derived}

    def to_dict(self) -> dict[str, Any]:
        """The fit as a JSON-ready dict.

        Returns
        -------
        dict
            Keys ``kind``, ``file``, ``model``, ``held_out_fit_percent``, ``parts``, ``auxiliary`` (each
            :meth:`OEFit.to_dict`), ``motor``, ``derived`` (each :meth:`Estimate.to_dict`), ``checks``,
            ``validation``.
        """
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
    """A fit's values, free and fixed, by name.

    Parameters
    ----------
    f : OEFit
        The fit.

    Returns
    -------
    dict of str to float
        Every parameter's value (the fixed ones as fixed).
    """
    return {**f.fixed, **dict(zip(f.names, f.x.tolist(), strict=True))}


# ------------------------------------------------------------------------------------ common machinery
Predict = Callable[[dict[str, float], Window], dict[str, NDArray[np.float64]]]


def predictor(
    rec: QuarcRecording,
    base: Rig,
    x0: Callable[[dict[str, float]], tuple[float, ...]],
    to_rig: Callable[[dict[str, float]], dict[str, float]],
) -> Predict:
    """Build ``predict(values, window)``: the simulated channels of ``rec`` over ``window`` on ``base``.

    Parameters
    ----------
    rec : QuarcRecording
        The recording (:func:`~furutalab.ident.quarc.read_quarc`).
    base : Rig
        The rig the values are applied to (:func:`furutalab.plant.rig.apply_values`).
    x0 : callable
        ``x0(values)``: the start state ``(theta, phi, theta_dot, phi_dot)`` [rad, rad, rad/s, rad/s].
    to_rig : callable
        ``to_rig(values)``: the rig values (by :class:`~furutalab.plant.rig.Rig` field) of a fit's values.

    Returns
    -------
    callable
        ``predict(values, window) -> {channel: ndarray}`` (:func:`furutalab.ident.replay.simulate_window`), the
        pendulum angle ``alpha`` shifted by ``values["alpha_offset"]`` when present.
    """

    def predict(v: dict[str, float], w: Window) -> dict[str, NDArray[np.float64]]:
        sim = simulate_window(rec, apply(base, to_rig(v)), w, x0(v))
        if "alpha" in sim:
            sim["alpha"] = sim["alpha"] + v.get("alpha_offset", 0.0)
        return sim

    return predict


def weighted(
    rec: QuarcRecording, predict: Predict, channels: dict[str, float], w: Window
) -> Callable[[dict[str, float]], NDArray[np.float64]]:
    """The residual ``(simulated - recorded) / weight`` of each channel over ``w``, concatenated.

    Parameters
    ----------
    rec : QuarcRecording
        The recording (:func:`~furutalab.ident.quarc.read_quarc`).
    predict : callable
        ``predict(values, window) -> {channel: ndarray}``, the simulated channels (:func:`predictor`).
    channels : dict of str to float
        The channels fitted and their weights (e.g. ``{"theta": COUNT}``, one encoder count [rad]).
    w : Window
        The samples used (:func:`furutalab.ident.replay.release`).

    Returns
    -------
    callable
        ``resid(values) -> ndarray`` of shape ``(len(channels) * (w.i1 - w.i0),)``, for
        :func:`~furutalab.ident.oe.fit_output_error`.
    """
    y = {k: w.take(rec, k) for k in channels}

    def resid(v: dict[str, float]) -> NDArray[np.float64]:
        sim = predict(v, w)
        return np.concatenate([(sim[k] - y[k]) / s for k, s in channels.items()])

    return resid


def noise_segments(
    rec: QuarcRecording, channels: dict[str, float], w: Window
) -> tuple[list[int], list[Rounded | None]]:
    """The segments of :func:`weighted`'s residual, one per channel, and the encoder readings among them.

    Parameters
    ----------
    rec : QuarcRecording
        The recording (:func:`~furutalab.ident.quarc.read_quarc`).
    channels : dict of str to float
        The channels fitted and their weights.
    w : Window
        The samples used.

    Returns
    -------
    segments : list of int
        Each channel's length in the residual.
    rounded : list of (Rounded or None)
        For an angle (``alpha``, ``theta``), its recorded samples and one encoder count over the weight, for
        :func:`~furutalab.ident.oe.fit_output_error`'s bootstrap; None for another channel.
    """
    n = w.i1 - w.i0
    rounded = [Rounded(w.take(rec, k) / s, COUNT / s) if k in ("alpha", "theta") else None for k, s in channels.items()]
    return [n] * len(channels), rounded


def first_part(w: Window, share: float = HELD_OUT_SPLIT) -> Window:
    """The first ``share`` of a window (the estimation data; the rest is held out).

    Parameters
    ----------
    w : Window
        The whole window.
    share : float
        Fraction of its samples kept (at least 16 samples).

    Returns
    -------
    Window
        From ``w.i0``, ``max(share * len, 16)`` samples.
    """
    return Window(w.i0, w.i0 + max(int(share * (w.i1 - w.i0)), 16))


def _started(params: Sequence[Param], f: OEFit) -> list[Param]:
    """``params`` started from a previous fit's values (inside their bounds)."""
    v = point(f)
    return [dataclasses.replace(q, start=float(np.clip(v.get(q.name, q.start), q.lower, q.upper))) for q in params]


def pinned_extra(
    name: str, fits: dict[str, OEFit], candidates: dict[str, tuple[list[list[Param]], dict[str, float]]]
) -> bool:
    """Whether a candidate's extra term, one the simplest candidate lacks, ends on its lower bound.

    Such a law is the simpler one with a term fitted to nothing; its interval for that term would be a point
    (the residuals do not move it), so :func:`select` does not count it as a candidate.

    Parameters
    ----------
    name : str
        The candidate.
    fits : dict of str to OEFit
        Every candidate's fit.
    candidates : dict of str to (list of list of Param, dict of str to float)
        As :func:`select` takes them.

    Returns
    -------
    bool
        True when a parameter the simplest candidate does not have sits within 1e-9 of its range above its lower
        bound.

    Examples
    --------
    >>> from furutalab.ident.oe import OEFit, Param
    >>> p, q = Param("a", 1.0, 0.0, 2.0), Param("b", 1.0, 0.0, 2.0)
    >>> import numpy as np
    >>> def fit(names, x):
    ...     return OEFit(names, np.array(x), np.eye(len(x)), np.zeros(3), 1.0, 1.0)
    >>> fits = {"one": fit(("a",), [1.0]), "two": fit(("a", "b"), [1.0, 1e-14])}
    >>> pinned_extra("two", fits, {"one": ([[p]], {}), "two": ([[p, q]], {})})
    True
    >>> pinned_extra("one", fits, {"one": ([[p]], {}), "two": ([[p, q]], {})})
    False
    """
    base = {p.name for p in min(candidates.values(), key=lambda c: len(c[0][0]))[0][0]}
    value = dict(zip(fits[name].names, fits[name].x, strict=True))
    return any(
        p.name not in base and p.name in value and value[p.name] <= p.lower + 1e-9 * (p.upper - p.lower)
        for p in candidates[name][0][0]
    )


def best_candidate(
    errors: dict[str, float],
    candidates: dict[str, tuple[list[list[Param]], dict[str, float]]],
    fits: dict[str, OEFit],
) -> str:
    """The candidate with the least held-out error, a tie going to the one with fewer parameters.

    Errors equal within the fits' convergence (:data:`TIE`) tie; a candidate whose extra term fits to its bound
    (:func:`pinned_extra`) is left out unless none is left.

    Parameters
    ----------
    errors : dict of str to float
        Held-out squared error per candidate.
    candidates : dict of str to (list of list of Param, dict of str to float)
        As :func:`select` takes them.
    fits : dict of str to OEFit
        Every candidate's fit to the first part.

    Returns
    -------
    str
        The candidate chosen.

    Examples
    --------
    >>> from furutalab.ident.oe import Param
    >>> p, q = Param("a", 1.0, 0.0, 2.0), Param("b", 1.0, 0.0, 2.0)
    >>> best_candidate({"one": 1.0, "two": 1.0 + 1e-9}, {"one": ([[p]], {}), "two": ([[p, q]], {})}, {})
    'one'
    """
    eligible = {k: e for k, e in errors.items() if k not in fits or not pinned_extra(k, fits, candidates)} or errors
    least = min(eligible.values())
    tied = [k for k, e in eligible.items() if e <= least * (1 + TIE) + 1e-300]
    return min(tied, key=lambda k: (len(candidates[k][0][0]), eligible[k]))


def refit_whole(
    rec: QuarcRecording,
    predict: Predict,
    channels: dict[str, float],
    w: Window,
    method: str,
    name: str,
    candidate: tuple[list[list[Param]], dict[str, float]],
    half: OEFit,
) -> OEFit:
    """Refit a chosen candidate to the whole window, from its first part's fit and from each of its starts.

    Parameters
    ----------
    rec, predict, channels, w, method
        As :func:`select` takes them.
    name : str
        The candidate's name.
    candidate : (list of list of Param, dict of str to float)
        Its starts and fixed values.
    half : OEFit
        Its fit to the first part.

    Returns
    -------
    OEFit
        The refit with the least residual (the whole recording may have several minima).
    """
    starts, fixed = candidate
    resid = weighted(rec, predict, channels, w)
    seg, rnd = noise_segments(rec, channels, w)
    fulls = [
        fit_output_error(resid, ps, fixed=fixed, method=f"{method} ({name})", segments=seg, rounded=rnd)
        for ps in (_started(starts[0], half), *starts)
    ]
    return min(fulls, key=lambda f: f.rss)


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
    """Choose among candidate models by their held-out fit, and refit the best to the whole window.

    Each candidate is fitted to the first part of ``w`` (:func:`first_part`) and scored by its fit % on the
    held-out rest of the first channel; the least held-out squared error wins (it ranks as the fit % does and
    stays defined when the rest never moves). The best is refitted to all of ``w`` from the first part's fit
    and from each of its starts, keeping the least residual.

    Parameters
    ----------
    rec : QuarcRecording
        The recording (:func:`~furutalab.ident.quarc.read_quarc`).
    predict : callable
        ``predict(values, window) -> {channel: ndarray}``, the simulated channels (:func:`predictor`).
    channels : dict of str to float
        The channels fitted and their weights; the first is scored.
    candidates : dict of str to (list of list of Param, dict of str to float)
        Per model name, the parameter lists to start from and the values held fixed.
    w : Window
        The samples used (:func:`furutalab.ident.replay.release`).
    method : str
        Name of the fit, carried into the estimates (the model name is appended).
    held_out : bool
        False: fit one candidate to the whole window only (no choice, no held-out score).

    Returns
    -------
    name : str
        The model chosen.
    full : OEFit
        Its fit to the whole window.
    first : OEFit
        Its fit to the first part (``full`` again without ``held_out``).
    scores : dict of str to float
        Every candidate's held-out fit [%] (empty without ``held_out``).

    Raises
    ------
    ParameterError
        When ``held_out`` is False and there is more than one candidate.
    """
    if not held_out:
        if len(candidates) != 1:
            raise ParameterError(f"choosing among {sorted(candidates)} needs held-out data")
        name, (starts, fixed) = next(iter(candidates.items()))
        resid = weighted(rec, predict, channels, w)
        seg, rnd = noise_segments(rec, channels, w)
        fits = [
            fit_output_error(resid, ps, fixed=fixed, method=f"{method} ({name})", segments=seg, rounded=rnd)
            for ps in starts
        ]
        full = min(fits, key=lambda f: f.rss)
        return name, full, full, {}
    est = first_part(w)
    main = next(iter(channels))
    y = w.take(rec, main)
    cut = est.i1 - w.i0
    halves, scores, errors = {}, {}, {}
    for name, (starts, fixed) in candidates.items():
        m = f"{method} ({name})"
        seg, rnd = noise_segments(rec, channels, est)
        r_est = weighted(rec, predict, channels, est)
        fits = [fit_output_error(r_est, ps, fixed=fixed, method=m, segments=seg, rounded=rnd) for ps in starts]
        halves[name] = min(fits, key=lambda f: f.rss)
        sim = predict(point(halves[name]), w)[main]
        scores[name] = fit_percent(y[cut:], sim[cut:])
        errors[name] = float(np.sum((y[cut:] - sim[cut:]) ** 2))
    # the least held-out error (the fit % ranks alike, and stays defined on a still rest); errors equal to the
    # fits' convergence (TIE) are a tie, won by the candidate with fewer parameters (a richer law whose extra
    # term fits to zero is the simpler one)
    remaining = dict(errors)
    while True:
        best = best_candidate(remaining, candidates, halves)
        full = refit_whole(rec, predict, channels, w, method, best, candidates[best], halves[best])
        if len(remaining) == 1 or not pinned_extra(best, {best: full}, candidates):
            break
        del remaining[best]  # its extra term fits to nothing on the whole recording: the simpler law it is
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
    """Validate a fit: in-sample and held-out fit %, residual whiteness and input cross-correlation.

    Parameters
    ----------
    rec : QuarcRecording
        The recording (:func:`~furutalab.ident.quarc.read_quarc`).
    predict : callable
        ``predict(values, window) -> {channel: ndarray}``, the simulated channels (:func:`predictor`).
    full : OEFit
        The fit to the whole window (scored in sample).
    half : OEFit
        The fit to its first part (scored on the held-out rest).
    w : Window
        The samples used (:func:`furutalab.ident.replay.release`).
    channel : str
        The channel scored.
    u : ndarray, shape (w.i1 - w.i0,), optional
        The input over ``w``, for the cross-correlation test.

    Returns
    -------
    dict
        ``channel``, ``fit_in_sample`` and ``fit_held_out`` [%], ``held_out_from_s`` (start of the held-out
        part [s] from the window's start), ``ljung_box`` (:func:`furutalab.ident.validation.ljung_box` of the
        in-sample residuals), ``residual_rms`` [channel unit], and ``input_xcorr``
        (:func:`furutalab.ident.validation.cross_correlation`) when ``u`` is given.
    """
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
    """A free oscillation from arrays: time [s] and the pendulum angle from the hanging rest [rad].

    Parameters
    ----------
    t : array_like, shape (N,)
        Time [s].
    alpha : array_like, shape (N,)
        Pendulum angle from the hanging rest [rad].
    path : str
        Name to report it by (default ``"free oscillation"``).

    Returns
    -------
    QuarcRecording
        Of kind ``"free-oscillation"`` with the channel ``alpha`` (time kept as given).

    Examples
    --------
    >>> import numpy as np
    >>> rec = free_oscillation_recording(np.arange(100) * 2e-3, np.zeros(100))
    >>> rec.kind, round(rec.dt, 6)
    ('free-oscillation', 0.002)
    """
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
    """Fit a free oscillation (arm held): ``mgl/G`` [1/s^2] and the bearing friction over ``G``.

    Output error through the simulated rig, with the release state and the encoder's rest offset fitted
    alongside. The splits ``J_pen`` [kg m^2], ``b_p`` [N m s/rad], ``T_pen`` [N m] use ``base``'s ``m``,
    ``l``, ``g`` with ``tolerance``.

    Parameters
    ----------
    rec : QuarcRecording
        A ``"free-oscillation"`` recording.
    base : Rig
        The rig whose datasheet ``m``, ``l``, ``g`` split the ratios, and the rest of the model.
    friction : str
        One of :data:`FRICTION_MODELS` (viscous ``b_p/G`` [1/s], dry ``T_pen/G`` [1/s^2], or both), or
        ``"auto"``: the best held-out fit.
    tolerance : Tolerance
        95 % tolerances of the datasheet ``m``, ``l``, ``g``, carried into the splits' intervals.
    validate : bool
        False (with a given ``friction`` only): skip the held-out fit and the validation.

    Returns
    -------
    KindFit
        One part ``"free oscillation"``; ``derived`` holds ``G``, ``J_pen`` and the friction splits;
        ``preset`` holds ``J_pen``, ``b_p``, ``T_pen``.

    Raises
    ------
    ParameterError
        When ``rec`` is not a free oscillation, ``friction`` is unknown, no release is found, or
        ``validate=False`` with ``friction="auto"``.
    """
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
    """The start parameters of a cable return: the held angle and the release instant.

    The arm is held and let go; the encoder shows it moving only once it has left its count, so the release
    happened some samples before the window's first sample (the last one still at the held count), by when the
    pendulum has been set swinging; a hand may also push as it lets go.

    Parameters
    ----------
    rec : QuarcRecording
        The recording (:func:`~furutalab.ident.quarc.read_quarc`).
    w : Window
        The samples used (:func:`furutalab.ident.replay.release`).

    Returns
    -------
    list of Param
        ``theta_start``, the held angle, within one count of the recorded one [rad]; ``rate_start``, the arm's
        speed as it is let go, within 0.5 rad/s [rad/s]; ``release_delay``, the time from the release to the
        window's first sample, 0 to :data:`MAX_RELEASE_DELAY` [s].
    """
    th0 = float(rec.data["theta"][w.i0])
    return [
        Param("theta_start", th0, th0 - COUNT, th0 + COUNT, unit="rad"),
        Param("rate_start", 0.0, -0.5, 0.5, unit="rad/s"),
        Param("release_delay", 2 * rec.dt, 0.0, MAX_RELEASE_DELAY, unit="s"),
    ]


def release_state(v: dict[str, float]) -> tuple[float, ...]:
    """The rig state at a cable return's release.

    Parameters
    ----------
    v : dict of str to float
        The fit's values, with ``theta_start`` [rad] and ``rate_start`` [rad/s] (default 0: held still).

    Returns
    -------
    tuple of float
        ``(theta, phi, theta_dot, phi_dot)``, the pendulum hanging at rest (``phi = pi``).
    """
    return (v["theta_start"], np.pi, v.get("rate_start", 0.0), 0.0)


def release_predictor(
    rec: QuarcRecording, base: Rig, to_rig: Callable[[dict[str, float]], dict[str, float]]
) -> Predict:
    """:func:`predictor` for a cable return released ``release_delay`` before the window's first sample.

    The rig is simulated from the held state (:func:`release_state`) over the delay, which sets the pendulum
    swinging as the arm accelerates, and from there over the window.

    Parameters
    ----------
    rec : QuarcRecording
        A cable return.
    base : Rig
        The rig the values are applied to.
    to_rig : callable
        ``to_rig(values)``: the rig values of a fit's values.

    Returns
    -------
    callable
        ``predict(values, window) -> {"theta": ndarray}``.
    """

    def predict(v: dict[str, float], w: Window) -> dict[str, NDArray[np.float64]]:
        rig = apply(base, to_rig(v))
        x0 = release_state(v)
        d = float(v.get("release_delay", 0.0))
        if d > 0:
            x0 = tuple(float(q) for q in simulate_kind(rec.kind, rig, d, d, x0).x[-1])
        return simulate_window(rec, rig, w, x0)

    return predict


def arm_to_rig(p: PendulumParams) -> Callable[[dict[str, float]], dict[str, float]]:
    """The map from an arm fit's values to rig values, with ``p``'s inertia when the fit has no ``E``.

    The ratios to the total arm inertia ``E`` (``v["E"]``, or ``p.E``) are multiplied by ``E``;
    ``J_arm = E - m R^2``; the motor's ``R_m``, ``k_m`` are passed on when given.

    Parameters
    ----------
    p : PendulumParams
        The parameters supplying ``E``, ``m`` and ``R``.

    Returns
    -------
    callable
        ``f(values) -> dict`` with ``k_cable`` [N m/rad], ``theta_rest`` [rad], ``c`` [N m s/rad], ``J_arm``
        [kg m^2], ``T_arm`` [N m] (and ``v_arm`` [rad/s] for the tanh and Coulomb laws), and ``R_m``, ``k_m``
        when in ``values``.
    """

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
    """Fit a cable return (motor unpowered): the cable's ``k/E`` and rest angle, and the arm friction over ``E``.

    The recording sees only the ratios to the total arm inertia ``E``; the preset's ``k_cable``, ``c``,
    ``T_arm`` use ``base``'s ``E`` (a voltage pulse identifies it, :func:`furutalab.ident.pulsefits.fit_arm`).
    The release instant is fitted (:func:`release_predictor`): the encoder shows the arm moving only once it
    has left its count, by when the pendulum has already been set swinging.

    Parameters
    ----------
    rec : QuarcRecording
        A ``"cable-return"`` recording.
    base : Rig
        The rig supplying ``E`` and the rest of the model.
    friction : str
        One of :data:`ARM_FRICTION_MODELS`, or ``"auto"``: the best held-out fit.
    validate : bool
        False (with a given ``friction`` only): skip the held-out fit and the validation.

    Returns
    -------
    KindFit
        One part ``"cable return"`` (``k/E`` [1/s^2], ``theta_rest`` [rad], the friction ratios and the
        release state); ``preset`` holds ``k_cable``, ``theta_rest``, ``c``, ``T_arm`` (and ``v_arm``).

    Raises
    ------
    ParameterError
        When ``rec`` is not a cable return, ``friction`` is unknown, no release is found, or
        ``validate=False`` with ``friction="auto"``.
    """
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
    predict = release_predictor(rec, base, arm_to_rig(base.params))
    best, full, first, scores = select(
        rec, predict, {"theta": COUNT}, cands, w, "cable return, output error", held_out=validate
    )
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


# ------------------------------------------------------------------------------------ motor
def current_regression(rec: QuarcRecording, lag: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The design ``[V(k - lag), -theta'(k)]`` and the current ``I(k)`` that answers it.

    The electrical equation solved for the current, ``I(k) = V(k - lag) / R_m - (k_m / R_m) theta'(k)``: the
    regressors are the commanded voltage, which is exact, and the arm's rate from the encoder by central
    differences (no lag; the QUARC rate ``theta_dot`` lags the motion through its filter), so the current
    sensor's noise is in the response, where least squares expects it, and does not bias the fit towards
    zero as it does when the noisy current is a regressor.

    Parameters
    ----------
    rec : QuarcRecording
        A voltage-pulse recording (channels ``Vm``, ``Im``, ``theta``).
    lag : int
        Input-to-output lag [samples], ``>= 0``.

    Returns
    -------
    A : ndarray, shape (N - lag, 2)
        Columns voltage [V] up to sample ``N - lag - 1`` and minus the arm rate [rad/s] from sample ``lag`` on.
    I : ndarray, shape (N - lag,)
        Current [A] from sample ``lag`` on.

    Examples
    --------
    >>> from furutalab.data import qube_servo_3
    >>> from furutalab.ident.quarc import read_quarc
    >>> A, I = current_regression(read_quarc(qube_servo_3("voltage-pulse"), "voltage-pulse"), 1)
    >>> A.shape, I.shape
    ((2231, 2), (2231,))
    """
    V, I = rec.data["Vm"], rec.data["Im"]
    w = np.gradient(rec.data["theta"], rec.t)
    n = V.size - lag
    return np.column_stack([V[:n], -w[lag:]]), I[lag:]


def fit_motor(rec: QuarcRecording, *, lag: int | None = None) -> dict[str, Estimate]:
    """``R_m`` [Ohm] and ``k_m`` [V s/rad = N m/A] from ``I_m(k) = (V_m(k - lag) - k_m theta'(k)) / R_m``.

    Linear least squares of :func:`current_regression` on the aligned pair over the whole pulse recording,
    for ``1/R_m`` and ``k_m/R_m``, with 95 % intervals from a residual block bootstrap
    (:mod:`furutalab.ident.uncertainty`) mapped draw by draw to ``R_m`` and ``k_m``, both positive. The
    inductive drop ``L_m dI/dt`` is left out: ``L_m / R_m`` is about 0.15 ms, far below the 2 ms sample time.

    Parameters
    ----------
    rec : QuarcRecording
        A ``"voltage-pulse"`` recording (channels ``Vm``, ``Im``, ``theta``).
    lag : int, optional
        Input-to-output lag [samples]; by default :func:`furutalab.ident.replay.motor_lag`'s.

    Returns
    -------
    dict of str to Estimate
        ``R_m`` [Ohm] and ``k_m`` [V s/rad]; their ``residual_rms`` is the current's [A].

    Raises
    ------
    ParameterError
        When ``rec`` is not a voltage pulse.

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
    A, current = current_regression(rec, lag)
    x, *_ = np.linalg.lstsq(A, current, rcond=None)
    r = A @ x - current
    d = bootstrap_draws(A, r, np.asarray(x, np.float64), [(0.0, np.inf)] * 2)
    rms = float(np.sqrt(np.mean(r**2)))
    how = f"I(k) = (V(k-{lag}) - k w(k)) / R, w from the encoder; block bootstrap"
    vals = {"R_m": (1 / x[0], 1 / d[:, 0]), "k_m": (x[1] / x[0], d[:, 1] / d[:, 0])}
    return {n: Estimate(n, float(v), interval(dr), how, rms) for n, (v, dr) in vals.items()}
