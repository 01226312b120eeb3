"""Performance metrics of a run: overshoot, settling time, IAE, torque peak and total variation.

Conventions (docs/ofsmc.md):

* **overshoot** of a signal that starts at ``x0 != ref``: its largest excursion past ``ref`` on the
  other side, in % of ``|x0 - ref|``;
* **settling time**: the first time after which the signal stays inside a band of
  ``band * scale`` around ``ref`` for the rest of the record, where ``scale`` is the largest
  deviation ``max |x - ref|`` (for phi from 0.37 rad: 2 % of 0.37 = 0.0074 rad). ``inf`` if the
  signal is outside the band at the end;
* **IAE**: integral of ``|x - ref|`` (trapezoid rule) [unit s].
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from furutalab._validate import real_scalar
from furutalab.errors import DimensionError
from furutalab.plant.model import PHI, THETA


class Trajectory(Protocol):
    """What :func:`summarize` reads of a run (a :class:`furutalab.sim.results.SimResult` is one): ``status``
    (``"ok"``, ``"fell"``, ``"diverged"``), sample times ``t`` [s] (N+1,), states ``x`` (N+1, 4) and torques
    ``u`` [N m] (N+1,)."""

    @property
    def status(self) -> str: ...
    @property
    def t(self) -> NDArray[np.float64]: ...
    @property
    def x(self) -> NDArray[np.float64]: ...
    @property
    def u(self) -> NDArray[np.float64]: ...

__all__ = [
    "overshoot_pct",
    "settling_time",
    "iae",
    "peak_abs",
    "total_variation",
    "peak_to_peak",
    "wrap_angle",
    "fell",
    "summarize",
    "ENVELOPE_MARGIN",
    "arm_decel",
    "stop_point",
    "past_envelope",
]


def _signal(name: str, x: ArrayLike) -> NDArray[np.float64]:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 1 or a.size == 0:
        raise DimensionError(f"{name} must be a non-empty 1-D array, got shape {a.shape}")
    return a


def wrap_angle(a: ArrayLike) -> NDArray[np.float64]:
    """Wrap angles to (-pi, pi] [rad].

    Parameters
    ----------
    a : array_like
        Angles [rad].

    Returns
    -------
    ndarray
        The angles wrapped to (-pi, pi] [rad], of the shape of ``a``.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab.sim.metrics import wrap_angle
    >>> wrap_angle(np.array([3.5, -3.5, 2 * np.pi])).round(4)
    array([-2.7832,  2.7832,  0.    ])
    """
    x = np.asarray(a, dtype=np.float64)
    return np.pi - np.mod(np.pi - x, 2.0 * np.pi)


def overshoot_pct(x: ArrayLike, ref: float = 0.0) -> float:
    """Return the largest excursion past ``ref`` opposite to the start, in % of ``|x[0] - ref|`` (0 if none).

    Conventions: the module notes and docs/ofsmc.md.

    Parameters
    ----------
    x : array_like, shape (N,)
        The signal (e.g. phi [rad]).
    ref : float
        The reference, in the unit of ``x``.

    Returns
    -------
    float
        The overshoot [%].

    Raises
    ------
    DimensionError
        If ``x`` is not a non-empty 1-D array, or starts at ``ref`` (overshoot undefined).

    Examples
    --------
    >>> from furutalab.sim.metrics import overshoot_pct
    >>> overshoot_pct([0.4, 0.1, -0.1, 0.0])
    25.0
    """
    s = _signal("x", x)
    e0 = s[0] - ref
    if e0 == 0.0:
        raise DimensionError("overshoot is undefined for a signal that starts at its reference")
    past = -(s - ref) * np.sign(e0)
    return float(max(0.0, np.max(past)) / abs(e0) * 100.0)


def settling_time(
    t: ArrayLike, x: ArrayLike, *, band: float = 0.02, ref: float = 0.0, scale: float | None = None
) -> float:
    """Return the settling time into ``|x - ref| <= band * scale`` (see the module notes); ``inf`` if never.

    Parameters
    ----------
    t : array_like, shape (N,)
        Times [s].
    x : array_like, shape (N,)
        The signal.
    band : float
        Half-width of the band, relative to ``scale`` (0.02: 2 %).
    ref : float
        The reference, in the unit of ``x``.
    scale : float, optional
        The band's scale; default the largest deviation ``max |x - ref|``.

    Returns
    -------
    float
        The first time [s] after which ``x`` stays in the band; ``inf`` if it is outside at the end.

    Raises
    ------
    DimensionError
        If ``t`` or ``x`` is not a non-empty 1-D array, or their shapes differ.
    ParameterError
        If ``band`` or ``scale`` is not positive.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab.sim.metrics import settling_time
    >>> settling_time(np.arange(6.0), np.array([1.0, -0.5, 0.1, 0.03, 0.01, 0.0]))  # 2 % band: 0.02
    4.0
    """
    ts, s = _signal("t", t), _signal("x", x)
    if ts.shape != s.shape:
        raise DimensionError(f"t and x must have the same shape, got {ts.shape} and {s.shape}")
    real_scalar("band", band, positive=True)
    e = np.abs(s - ref)
    sc = float(np.max(e)) if scale is None else real_scalar("scale", scale, positive=True)
    if sc == 0.0:
        return float(ts[0])
    outside = np.nonzero(e > band * sc)[0]
    if outside.size == 0:
        return float(ts[0])
    last = outside[-1]
    return float("inf") if last == s.size - 1 else float(ts[last + 1])


def iae(t: ArrayLike, x: ArrayLike, ref: float = 0.0) -> float:
    """Return the integral of absolute error ``int |x - ref| dt`` (trapezoid rule).

    Parameters
    ----------
    t : array_like, shape (N,)
        Times [s].
    x : array_like, shape (N,)
        The signal.
    ref : float
        The reference, in the unit of ``x``.

    Returns
    -------
    float
        The IAE [unit of x times s].

    Raises
    ------
    DimensionError
        If ``t`` or ``x`` is not a non-empty 1-D array.

    Examples
    --------
    >>> from furutalab.sim.metrics import iae
    >>> iae([0.0, 1.0, 2.0], [1.0, -1.0, 1.0])
    2.0
    """
    ts, s = _signal("t", t), _signal("x", x)
    return float(np.trapezoid(np.abs(s - ref), ts))


def peak_abs(u: ArrayLike) -> float:
    """Return the peak magnitude ``max |u|``.

    Parameters
    ----------
    u : array_like, shape (N,)
        The signal (e.g. the torque [N m]).

    Returns
    -------
    float
        ``max |u|`` [unit of u].

    Raises
    ------
    DimensionError
        If ``u`` is not a non-empty 1-D array.

    Examples
    --------
    >>> from furutalab.sim.metrics import peak_abs
    >>> peak_abs([0.5, -2.0, 1.0])
    2.0
    """
    return float(np.max(np.abs(_signal("u", u))))


def total_variation(u: ArrayLike) -> float:
    """Return the total variation ``sum |u_k+1 - u_k|``, a measure of chattering.

    Parameters
    ----------
    u : array_like, shape (N,)
        The signal (e.g. the torque [N m]).

    Returns
    -------
    float
        The total variation [unit of u].

    Raises
    ------
    DimensionError
        If ``u`` is not a non-empty 1-D array.

    Examples
    --------
    >>> from furutalab.sim.metrics import total_variation
    >>> total_variation([0.0, 1.0, -1.0, -1.0])
    3.0
    """
    return float(np.sum(np.abs(np.diff(_signal("u", u)))))


def peak_to_peak(x: ArrayLike) -> float:
    """Return the peak-to-peak range ``max x - min x``.

    Parameters
    ----------
    x : array_like, shape (N,)
        The signal.

    Returns
    -------
    float
        The range [unit of x].

    Raises
    ------
    DimensionError
        If ``x`` is not a non-empty 1-D array.

    Examples
    --------
    >>> from furutalab.sim.metrics import peak_to_peak
    >>> peak_to_peak([0.5, -2.0, 1.0])
    3.0
    """
    s = _signal("x", x)
    return float(np.max(s) - np.min(s))


def fell(phi: ArrayLike, angle: float = np.pi / 2) -> bool:
    """Tell whether the wrapped pendulum angle ever exceeds ``angle`` in magnitude.

    Parameters
    ----------
    phi : array_like, shape (N,)
        Pendulum angles from upright [rad] (wrapped to (-pi, pi] first).
    angle : float
        The threshold [rad].

    Returns
    -------
    bool
        True if ``|wrap(phi)| > angle`` at some sample.

    Raises
    ------
    DimensionError
        If ``phi`` is not a non-empty 1-D array.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab.sim.metrics import fell
    >>> fell([0.1, 0.2, 2.0]), fell([0.1, 2 * np.pi])
    (True, False)
    """
    return bool(np.any(np.abs(wrap_angle(_signal("phi", phi))) > angle))


#: the safety layer's hard arm limit sits this far inside the arm's range (its end stops) [rad]
ENVELOPE_MARGIN = 0.1


def arm_decel(params: Any, torque_limit: float) -> float:
    """The arm's deceleration at full torque, ``torque_limit / (J_arm + m R^2)``.

    The pendulum's mass counts at the arm's tip; its swing is ignored. The stopping distance at speed ``v`` is
    ``v^2 / (2 a)`` (:func:`stop_point`).

    Parameters
    ----------
    params : PendulumParams
        The pendulum (``J_arm``, ``m``, ``R``).
    torque_limit : float
        [N m].

    Returns
    -------
    float
        [rad/s^2].

    Examples
    --------
    >>> from furutalab.plant.params import PendulumParams
    >>> p = PendulumParams.preset("paper")
    >>> bool(abs(arm_decel(p, 1.0) * (p.J_arm + p.m * p.R**2) - 1.0) < 1e-12)
    True
    """
    return float(torque_limit) / (params.J_arm + params.m * params.R**2)


def stop_point(theta: Any, v: Any, decel: float) -> Any:
    """Where the arm would stop braking at ``decel`` from angle ``theta`` at speed ``v``.

    ``theta + v|v| / (2 a)`` when it moves outwards (``v theta > 0``), else ``theta``.

    The safety layer's envelope test (:class:`furutalab.hw.safety.Safety`) and the tuner's (``furutalab.tune``)
    both use it; floats give a float (no numpy on the real-time path), arrays an array.

    Parameters
    ----------
    theta : float or ndarray
        The arm's angle [rad].
    v : float or ndarray
        Its speed [rad/s].
    decel : float
        The deceleration at full torque [rad/s^2] (:func:`arm_decel`).

    Returns
    -------
    float or ndarray
        [rad].

    Examples
    --------
    >>> stop_point(1.0, 2.0, 4.0), stop_point(1.0, -2.0, 4.0), stop_point(-1.0, -2.0, 4.0)
    (1.5, 1.0, -1.5)
    """
    return theta + (v * theta > 0) * v * abs(v) / (2 * decel)


def past_envelope(theta: Any, v: Any, decel: float | None, hard_angle: float) -> Any:
    """The safety layer's envelope verdict: the arm is at or past ``hard_angle``, or cannot stop before it.

    Parameters
    ----------
    theta, v : float or ndarray
        The arm's angle [rad] and speed [rad/s].
    decel : float or None
        The deceleration at full torque [rad/s^2]; None: the angle alone counts.
    hard_angle : float
        The hard limit [rad].

    Returns
    -------
    bool or ndarray of bool
        True where the safety layer trips.

    Examples
    --------
    >>> import numpy as np
    >>> past_envelope(np.array([2.3, 1.0, 1.0, 1.0]), np.array([0.0, 12.0, -12.0, 1.0]), 50.0, 2.256)
    array([ True,  True, False, False])
    """
    stop = theta if decel is None else stop_point(theta, v, decel)
    return (abs(theta) >= hard_angle) | (abs(stop) >= hard_angle)


#: the trajectory metrics of :func:`summarize` (NaN for a diverged run)
METRIC_NAMES = (
    "phi_settling_s",
    "theta_settling_s",
    "theta_max_abs_rad",
    "theta_p2p_rad",
    "phi_p2p_rad",
    "theta_final_rad",
    "theta_offset_rad",
    "phi_iae_rad_s",
    "theta_iae_rad_s",
    "u_peak_nm",
    "u_tv_nm",
    "du_rms_nm",
)


def aggregate(values: Sequence[float]) -> tuple[float, float, int]:
    """Return the mean and standard deviation over runs of one metric, and how many runs were excluded (NaN).

    NaN marks a metric a run does not have (a diverged run); it is excluded and counted. An infinite value
    (never settled) is kept: the mean is then infinite, and the spread is that of the finite values.

    Parameters
    ----------
    values : sequence of float
        The metric of each run.

    Returns
    -------
    mean : float
        Mean over the runs that have the metric (NaN if none has).
    std : float
        Standard deviation of the finite values (0 for fewer than two).
    excluded : int
        Number of NaN values left out.

    Examples
    --------
    >>> aggregate([1.0, 3.0, float("nan")])
    (2.0, 1.0, 1)
    """
    v = np.asarray(values, dtype=np.float64)
    have = v[~np.isnan(v)]
    fin = have[np.isfinite(have)]
    mean = float(np.mean(have)) if have.size else float("nan")
    std = float(np.std(fin)) if fin.size > 1 else 0.0
    return mean, std, int(v.size - have.size)


def summarize(result: Trajectory, *, steady_from: float | None = None) -> dict[str, Any]:
    """Named metrics of a run; names end in their unit.

    ``theta_p2p_rad`` and ``phi_p2p_rad`` are taken over the steady part ``t >= steady_from``
    (default: the last half of the run).

    One rule for failures: ``fell`` is 1.0 for every run that did not succeed, whether the pendulum fell
    or the state diverged (``diverged`` tells the two apart). A diverged run has no trajectory after the
    divergence, so every other metric of it is NaN: an aggregate must exclude it (and count it), never
    read it as a perfect run.

    Parameters
    ----------
    result : SimResult
        The run (its ``t`` [s], ``x`` [rad, rad/s], ``u`` [N m] and ``status``).
    steady_from : float, optional
        Start [s] of the steady part; default half the run's length.

    Returns
    -------
    dict of str to float
        The metrics of :data:`METRIC_NAMES`, ``phi_overshoot_pct``, ``fell`` and ``diverged``; settling times
        [s], angles [rad], IAEs [rad s], torques [N m].
    """
    if result.status == "diverged":
        keys = (*METRIC_NAMES, "phi_overshoot_pct")
        nan = {k: float("nan") for k in keys}
        return {**nan, "fell": 1.0, "diverged": 1.0}
    t, x, u = result.t, result.x, result.u[:-1]
    phi, theta = wrap_angle(x[:, PHI]), x[:, THETA]
    t_ss = t[-1] / 2 if steady_from is None else steady_from
    ss = t >= t_ss
    out: dict[str, Any] = {
        "phi_settling_s": settling_time(t, phi),
        "theta_settling_s": settling_time(t, theta) if np.any(theta != theta[0]) else 0.0,
        "theta_max_abs_rad": float(np.max(np.abs(theta))),
        "theta_p2p_rad": peak_to_peak(theta[ss]),
        "phi_p2p_rad": peak_to_peak(phi[ss]),
        "theta_final_rad": float(theta[-1]),
        "theta_offset_rad": float(np.mean(theta[ss])),
        "phi_iae_rad_s": iae(t, phi),
        "theta_iae_rad_s": iae(t, theta),
        "u_peak_nm": peak_abs(u),
        "u_tv_nm": total_variation(u),
        "du_rms_nm": float(np.sqrt(np.mean(np.diff(u) ** 2))) if u.size > 1 else 0.0,
        "fell": float(result.status != "ok"),
        "diverged": 0.0,
    }
    out["phi_overshoot_pct"] = overshoot_pct(phi) if phi[0] != 0.0 else float("nan")
    return out
