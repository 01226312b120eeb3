"""Replay a real recording in the simulated rig and score the twin (docs/identification.md, "Twin validation").

Each experiment kind has its plant, its input and its start:

==================  ===============================  ==========================  ================================
kind                plant                            input                        start (at the release)
==================  ===============================  ==========================  ================================
free-oscillation    the rig with the arm locked      none                         recorded alpha, at a peak
cable-return        the rig, amplifier disabled      none (no motor current)      recorded theta, held still;
                                                                                  pendulum hanging at rest
voltage-pulse       the rig, voltage amplifier       the recorded V_m             at rest, pendulum hanging
==================  ===============================  ==========================  ================================

The score of each recorded channel is the fit ``100 (1 - ||y - y_hat|| / ||y - mean(y)||)`` [%] and the RMSE.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from furutalab.errors import ParameterError
from furutalab.ident.quarc import COUNTS, QuarcRecording
from furutalab.plant.rig import Rig, RigParams

__all__ = [
    "Window",
    "release",
    "Replay",
    "replay",
    "simulate_kind",
    "fit_percent",
    "motor_lag",
    "motor_regression",
    "input_volts",
    "simulate_window",
    "fitted_start",
    "peaks",
]

#: one encoder count [rad]
COUNT = 2 * np.pi / COUNTS


@dataclass(frozen=True)
class Window:
    """The stretch of a recording that a fit and a replay use: samples ``i0 .. i1 - 1``.

    Attributes
    ----------
    i0 : int
        First sample.
    i1 : int
        One past the last sample.
    """

    i0: int
    i1: int

    def t(self, rec: QuarcRecording) -> NDArray[np.float64]:
        """The window's time axis, from 0.

        Parameters
        ----------
        rec : QuarcRecording
            The recording (:func:`~furutalab.ident.quarc.read_quarc`).

        Returns
        -------
        ndarray, shape (i1 - i0,)
            Time since sample ``i0`` [s].
        """
        return rec.t[self.i0 : self.i1] - rec.t[self.i0]

    def take(self, rec: QuarcRecording, name: str) -> NDArray[np.float64]:
        """One channel of a recording over the window.

        Parameters
        ----------
        rec : QuarcRecording
            The recording.
        name : str
            The channel (a key of ``rec.data``, e.g. ``"theta"``).

        Returns
        -------
        ndarray, shape (i1 - i0,)
            Its samples, in SI units.
        """
        return rec.data[name][self.i0 : self.i1]


def peaks(x: NDArray[np.float64], band: float = 1.5 * COUNT) -> NDArray[np.intp]:
    """Index of the largest ``|x|`` in each swing of an oscillation about 0.

    A swing is a stretch between sign changes of ``x``, where a sign change needs ``|x|`` past ``band`` (so that
    encoder steps near zero do not split a swing).

    Parameters
    ----------
    x : ndarray, shape (N,)
        The signal, centred on its rest [rad].
    band : float
        Dead band around 0 [same unit as ``x``]; default 1.5 encoder counts.

    Returns
    -------
    ndarray of int
        One sample index per swing, in order (empty when ``x`` never leaves the band).

    Examples
    --------
    >>> import numpy as np
    >>> peaks(np.sin(np.linspace(0, 4 * np.pi, 400)), band=0.1).size
    4
    """
    side = np.where(x > band, 1, np.where(x < -band, -1, 0))
    nz = np.nonzero(side)[0]
    if nz.size == 0:
        return np.zeros(0, dtype=np.intp)
    s = side[nz]
    cuts = nz[np.nonzero(np.diff(s))[0] + 1]
    bounds = np.concatenate([[nz[0]], cuts, [x.size]])
    return np.array([a + int(np.argmax(np.abs(x[a:b]))) for a, b in zip(bounds[:-1], bounds[1:], strict=True)])


def rest_angle(alpha: NDArray[np.float64]) -> float:
    """The hanging rest of a free oscillation [rad]: the median midpoint of consecutive swing extremes (a first
    guess from the recording's last tenth finds the swings)."""
    guess = float(np.median(alpha[-max(alpha.size // 10, 1) :]))
    pk = peaks(alpha - guess)
    if pk.size < 2:
        return guess
    mid = 0.5 * (alpha[pk[1:]] + alpha[pk[:-1]])
    return float(np.median(mid[mid.size // 2 :]))


def _free_window(rec: QuarcRecording) -> Window:
    al = rec.data["alpha"]
    rest = rest_angle(al)
    d = al - rest
    pk = peaks(d)
    amp = np.abs(d[pk])
    big = pk[amp > 4 * COUNT]
    if big.size < 2:
        raise ParameterError(
            f"{rec.path!r}: no free oscillation found (fewer than two swings larger than 4 encoder counts): "
            "was the pendulum released?"
        )
    a = np.abs(d[big])
    j = big.size - 1
    # walk back while the envelope (same-side swings) grows towards the release
    while j > 1 and a[j - 2] >= a[j] - 1.5 * COUNT:
        j -= 1
    if j == 1 and a[0] >= a[1] - 1.5 * COUNT:
        j = 0
    n_swings = big.size - j
    if n_swings < 4:
        raise ParameterError(
            f"{rec.path!r}: after the release at t = {rec.t[big[j]]:.3g} s the recording holds {n_swings} swing(s); "
            "a free-oscillation fit needs at least two periods (record longer)"
        )
    i0 = int(big[j])
    plateau = int(np.argmax(d[i0:] != d[i0])) if np.any(d[i0:] != d[i0]) else 1
    return Window(i0 + plateau // 2, int(big[-1]) + 1)  # the turn is mid-plateau: one count spans many samples


def _cable_window(rec: QuarcRecording) -> Window:
    th = rec.data["theta"]
    ih = int(np.argmax(np.abs(th)))
    hold = th[ih]
    moved = np.nonzero(np.abs(th[ih:] - hold) > 1.5 * COUNT)[0]
    if abs(hold - th[-1]) < 10 * COUNT or moved.size == 0:
        raise ParameterError(
            f"{rec.path!r}: no release found (the arm never returns from its largest angle {hold:.3g} rad by more "
            "than 10 encoder counts): was the arm released?"
        )
    first = ih + int(moved[0])
    held = np.nonzero(np.abs(th[ih:first] - hold) <= 0.5 * COUNT)[0]
    i0 = ih + int(held[-1])  # the last sample still at the held angle
    if rec.t[-1] - rec.t[i0] < 1.0:
        raise ParameterError(
            f"{rec.path!r}: the recording ends {rec.t[-1] - rec.t[i0]:.3g} s after the release; the cable return "
            "needs at least 1 s"
        )
    return Window(i0, th.size)


def _pulse_window(rec: QuarcRecording) -> Window:
    v = rec.data["Vm"]
    on = np.nonzero(np.abs(v) > 0.1)[0]
    if on.size == 0:
        raise ParameterError(f"{rec.path!r}: the voltage column Vm is zero throughout: there is no pulse")
    return Window(max(int(on[0]) - 1, 0) if on[0] > 0 else 0, v.size)


def release(rec: QuarcRecording) -> Window:
    """The stretch of a recording to fit: from the release (or the pulse) to the end of the motion.

    Parameters
    ----------
    rec : QuarcRecording
        The recording (:func:`~furutalab.ident.quarc.read_quarc`).

    Returns
    -------
    Window
        Free oscillation: from the release (the largest swing of the decaying envelope) to the last swing
        larger than 4 encoder counts. Cable return: from the last sample held at the largest angle to the end.
        Voltage pulse: from the sample before the voltage first exceeds 0.1 V to the end.

    Raises
    ------
    ParameterError
        When no release is found (a free oscillation with fewer than two swings past 4 counts or fewer than 4
        swings after the release; a cable return that never comes back 10 counts or lasts under 1 s after the
        release; a pulse whose voltage is zero throughout).
    """
    return {"free-oscillation": _free_window, "cable-return": _cable_window, "voltage-pulse": _pulse_window}[rec.kind](
        rec
    )


#: the largest input-to-output lag [samples] that :func:`motor_lag` tries
MAX_LAG = 5


def motor_regression(rec: QuarcRecording, lag: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The design ``[I(k), theta'(k)]`` and the voltage ``V(k - lag)`` that it answers.

    The regression ``V(k - lag) = R_m I(k) + k_m theta'(k)`` of a voltage pulse (:func:`motor_lag`).

    Parameters
    ----------
    rec : QuarcRecording
        A voltage-pulse recording (channels ``Vm``, ``Im``, ``theta_dot``).
    lag : int
        Input-to-output lag [samples], ``>= 0``.

    Returns
    -------
    A : ndarray, shape (N - lag, 2)
        Columns current [A] and arm rate [rad/s] from sample ``lag`` on.
    V : ndarray, shape (N - lag,)
        Voltage [V] up to sample ``N - lag - 1``.
    """
    V, I, w = rec.data["Vm"], rec.data["Im"], rec.data["theta_dot"]
    n = V.size - lag
    return np.column_stack([I[lag:], w[lag:]]), V[:n]


def motor_lag(rec: QuarcRecording, max_lag: int = MAX_LAG) -> tuple[int, dict[int, float]]:
    """The input-to-output lag of a voltage pulse [samples], by least squares over the lags tried.

    The ``lag`` for which ``V(k - lag) = R_m I(k) + k_m theta'(k)`` leaves the least residual RMS. A sampled
    current answers the voltage written one sample earlier (the amplifier's output is held for a sample), so a
    rig read and written in the same loop shows a lag of one.

    Parameters
    ----------
    rec : QuarcRecording
        A voltage-pulse recording (channels ``Vm``, ``Im``, ``theta_dot``).
    max_lag : int
        Largest lag tried [samples].

    Returns
    -------
    lag : int
        The best lag [samples].
    rms : dict of int to float
        Residual RMS [V] for every lag ``0 .. max_lag``.
    """
    rms = {}
    for lag in range(max_lag + 1):
        A, V = motor_regression(rec, lag)
        x, *_ = np.linalg.lstsq(A, V, rcond=None)
        rms[lag] = float(np.sqrt(np.mean((V - A @ x) ** 2)))
    return min(rms, key=rms.__getitem__), rms


def input_volts(rec: QuarcRecording, w: Window) -> NDArray[np.float64] | None:
    """The recorded voltage over window ``w``, the input of a replay (None for a recording without input).

    It drives the simulated rig as recorded: the simulator holds sample ``k``'s input over the step to ``k + 1``
    and reports the current at ``k + 1``, which is the one-sample lag :func:`motor_lag` finds in the
    recordings.

    Parameters
    ----------
    rec : QuarcRecording
        The recording (:func:`~furutalab.ident.quarc.read_quarc`).
    w : Window
        The samples used (:func:`release`).

    Returns
    -------
    ndarray, shape (w.i1 - w.i0,), or None
        ``Vm`` [V] for a voltage pulse, else None.
    """
    return w.take(rec, "Vm") if rec.kind == "voltage-pulse" else None


def _plant(kind: str, rig: Rig) -> Rig:
    from furutalab.ident.configs import arm_locked

    hw = rig.hardware
    if kind == "free-oscillation":
        ideal = RigParams.ideal()
        return Rig(arm_locked(rig.params), ideal.replace(pendulum_friction=hw.pendulum_friction))
    if kind == "cable-return":  # amplifier disabled: no current, so no motor torque and no back-EMF braking
        return Rig(rig.params, hw.replace(actuator="ideal", dac_bits=None, delay_samples=0, noise_std=0.0))
    return Rig(rig.params, hw.replace(delay_samples=0, noise_std=0.0, dac_bits=None))


def simulate_kind(
    kind: str, rig: Rig, t_final: float, dt: float, x0: Any, volts: NDArray[np.float64] | None = None
) -> Any:
    """Simulate one experiment kind on ``rig`` (the module's table: plant, input and start per kind).

    Parameters
    ----------
    kind : {"free-oscillation", "cable-return", "voltage-pulse"}
        The experiment, which sets the plant (arm locked, amplifier disabled, or voltage amplifier).
    rig : Rig
        The simulated rig (:class:`furutalab.plant.rig.Rig`).
    t_final : float
        Length of the simulation [s].
    dt : float
        Sample time [s].
    x0 : tuple of float
        Start state ``(theta, phi, theta_dot, phi_dot)`` [rad, rad, rad/s, rad/s], ``phi = pi`` hanging.
    volts : ndarray, optional
        Motor voltage per sample [V] (converted to the current command ``V K_t / R_a``); None: no input.

    Returns
    -------
    SimResult
        The :func:`furutalab.sim.simulate.simulate` result.
    """
    from furutalab.control.controllers import playback
    from furutalab.plant.rig import min_substeps
    from furutalab.sim.simulate import Scenario, simulate

    plant = _plant(kind, rig)
    hw = plant.hardware
    u = np.zeros(1) if volts is None else volts * hw.K_t / hw.R_a
    sub = max(4, min_substeps(hw, dt))
    if hw.stops is not None:
        sub = max(sub, 16)
    sc = Scenario(x0=x0, t_final=t_final, dt=dt, substeps=sub, fall_angle=None)
    return simulate(plant, playback(u, dt=dt), sc)


def simulate_window(rec: QuarcRecording, rig: Rig, w: Window, x0: Any) -> dict[str, NDArray[np.float64]]:
    """Simulate ``rec``'s channels over window ``w`` on ``rig`` from ``x0``, with the recorded input.

    Parameters
    ----------
    rec : QuarcRecording
        The recording (:func:`~furutalab.ident.quarc.read_quarc`).
    rig : Rig
        The simulated rig (:class:`furutalab.plant.rig.Rig`).
    w : Window
        The samples used (:func:`release`).
    x0 : tuple of float
        Start state ``(theta, phi, theta_dot, phi_dot)`` [rad, rad, rad/s, rad/s], ``phi = pi`` hanging.

    Returns
    -------
    dict of str to ndarray
        Each shape ``(w.i1 - w.i0,)``: ``alpha`` [rad] from the hanging rest (free oscillation), or ``theta``
        [rad] and, for a voltage pulse, ``Im`` [A]; angles without encoder rounding.
    """
    t = w.t(rec)
    r = simulate_kind(rec.kind, rig, float(t[-1]), rec.dt, x0, input_volts(rec, w))
    return {k: v[: t.size] for k, v in channels(rec.kind, r, _plant(rec.kind, rig).hardware).items()}


def start_state(rec: QuarcRecording, w: Window) -> tuple[float, float, float, float]:
    """The rig state at the window's start (the table above)."""
    if rec.kind == "free-oscillation":
        return (0.0, np.pi + float(rec.data["alpha"][w.i0]), 0.0, 0.0)
    return (float(rec.data["theta"][w.i0]), np.pi, 0.0, 0.0)


def fit_percent(y: NDArray[np.float64], y_hat: NDArray[np.float64]) -> float:
    """The fit ``100 (1 - ||y - y_hat|| / ||y - mean(y)||)`` [%] (100: a perfect fit; 0: no better than the mean).

    Parameters
    ----------
    y : ndarray, shape (N,)
        Recorded channel.
    y_hat : ndarray, shape (N,)
        Simulated channel.

    Returns
    -------
    float
        The fit [%]; NaN when ``y`` is constant.

    Examples
    --------
    >>> import numpy as np
    >>> fit_percent(np.array([0.0, 1.0, 2.0]), np.array([0.0, 1.0, 2.0]))
    100.0
    """
    den = float(np.linalg.norm(y - np.mean(y)))
    if den == 0.0:
        return float("nan")
    return 100.0 * (1.0 - float(np.linalg.norm(y - y_hat)) / den)


@dataclass(frozen=True)
class Replay:
    """A recording replayed in the simulator: the recorded and simulated channels, and their scores.

    Attributes
    ----------
    kind : str
        The experiment kind.
    rig_name : str
        Name of the rig it was replayed on, for reports.
    t : ndarray, shape (N,)
        Time over the window, from 0 [s].
    recorded : dict of str to ndarray
        Recorded channels over the window (``alpha``; ``theta``; or ``theta`` and ``Im``), SI units.
    simulated : dict of str to ndarray
        The simulated counterparts, same keys and shapes.
    fit : dict of str to float
        :func:`fit_percent` per channel [%].
    rmse : dict of str to float
        Root-mean-square error per channel [rad or A].
    """

    kind: str
    rig_name: str
    t: NDArray[np.float64]
    recorded: dict[str, NDArray[np.float64]]
    simulated: dict[str, NDArray[np.float64]]
    fit: dict[str, float] = field(default_factory=dict)
    rmse: dict[str, float] = field(default_factory=dict)

    def summary(self) -> str:
        """A text summary: one line per channel with its fit [%] and RMSE.

        Returns
        -------
        str
            The summary.
        """
        rows = [f"{self.kind} replayed on {self.rig_name}:"]
        for k in self.recorded:
            unit = "A" if k == "Im" else "rad"
            rows.append(f"  {k:6s} fit {self.fit[k]:7.2f} %   RMSE {self.rmse[k]:.4g} {unit}")
        return "\n".join(rows)

    def to_dict(self) -> dict[str, Any]:
        """The scores as a JSON-ready dict.

        Returns
        -------
        dict
            Keys ``kind``, ``rig``, ``fit_percent`` and ``rmse`` (the last two by channel).
        """
        return {"kind": self.kind, "rig": self.rig_name, "fit_percent": self.fit, "rmse": self.rmse}


def channels(kind: str, r: Any, hw: RigParams) -> dict[str, NDArray[np.float64]]:
    """The simulated counterparts of a kind's recorded channels (angles without encoder rounding)."""
    if kind == "free-oscillation":
        return {"alpha": r.x[:, 1] - np.pi}
    out = {"theta": r.x[:, 0]}
    if kind == "voltage-pulse":
        out["Im"] = r.signals["tau_motor"] / hw.K_t
    return out


def fitted_start(rec: QuarcRecording, rig: Rig, w: Window) -> tuple[tuple[float, ...], float]:
    """The start state that best replays ``rec`` on ``rig`` over ``w``, by output error over the start alone.

    The search stays within what the encoder hides: a free oscillation's angle within two counts, its rate
    within two counts per sample, the offset within three counts; a cable return's angle within a count, its
    rate within 0.5 rad/s. A voltage pulse starts at rest.

    Parameters
    ----------
    rec : QuarcRecording
        The recording (:func:`~furutalab.ident.quarc.read_quarc`).
    rig : Rig
        The simulated rig (:class:`furutalab.plant.rig.Rig`).
    w : Window
        The samples used (:func:`release`).

    Returns
    -------
    x0 : tuple of float
        Start state ``(theta, phi, theta_dot, phi_dot)`` [rad, rad, rad/s, rad/s].
    offset : float
        The pendulum encoder's offset from the hanging rest [rad] (0 for the arm's recordings).
    """
    from furutalab.ident.oe import Param, fit_output_error

    if rec.kind == "voltage-pulse":
        return start_state(rec, w), 0.0
    ch = "alpha" if rec.kind == "free-oscillation" else "theta"
    y = w.take(rec, ch)
    if rec.kind == "free-oscillation":
        rest, a0 = rest_angle(rec.data["alpha"]), float(y[0])
        params = [
            Param("offset", rest, rest - 3 * COUNT, rest + 3 * COUNT),
            Param("angle", a0, a0 - 2 * COUNT, a0 + 2 * COUNT),
            Param("rate", 0.0, -2 * COUNT / rec.dt, 2 * COUNT / rec.dt),
        ]

        def x0(v: dict[str, float]) -> tuple[float, ...]:
            return (0.0, np.pi + v["angle"] - v["offset"], 0.0, v["rate"])

    else:
        th0 = float(y[0])
        params = [Param("angle", th0, th0 - COUNT, th0 + COUNT), Param("rate", 0.0, -0.5, 0.5)]

        def x0(v: dict[str, float]) -> tuple[float, ...]:
            return (v["angle"], np.pi, v["rate"], 0.0)

    def resid(v: dict[str, float]) -> NDArray[np.float64]:
        return (simulate_window(rec, rig, w, x0(v))[ch] + v.get("offset", 0.0) - y) / COUNT

    f = fit_output_error(resid, params, method="start state")
    v = {n: f.value(n) for n in f.names}
    return x0(v), v.get("offset", 0.0)


def replay(
    rec: QuarcRecording, rig: Rig, *, rig_name: str = "rig", window: Window | None = None, start: str = "fitted"
) -> Replay:
    """Replay ``rec`` on ``rig`` with the recorded input and score every channel.

    Parameters
    ----------
    rec : QuarcRecording
        The recording (:func:`~furutalab.ident.quarc.read_quarc`).
    rig : Rig
        The simulated rig (:class:`furutalab.plant.rig.Rig`).
    rig_name : str
        Name of the rig, for reports.
    window : Window, optional
        The samples replayed; by default :func:`release`.
    start : {"fitted", "recorded"}
        Start from the state fitted to the recording (:func:`fitted_start`) or from its raw first sample.

    Returns
    -------
    Replay
        Recorded and simulated channels over the window with their fit [%] and RMSE.

    Raises
    ------
    ParameterError
        When ``start`` is neither ``"fitted"`` nor ``"recorded"``, or :func:`release` finds no release.

    Examples
    --------
    >>> from furutalab.data import qube_servo_3
    >>> from furutalab.ident.quarc import read_quarc
    >>> rec = read_quarc(qube_servo_3("cable-return"), "cable-return")
    >>> r = replay(rec, Rig.preset("qube-servo-3"), rig_name="qube-servo-3")
    >>> r.fit["theta"] < 0  # the datasheet rig has no cable spring: the arm stays where it was released
    True
    """
    if start not in ("fitted", "recorded"):
        raise ParameterError(f"start must be 'fitted' or 'recorded', got {start!r}")
    w = window or release(rec)
    t = w.t(rec)
    x0, off = fitted_start(rec, rig, w) if start == "fitted" else (start_state(rec, w), 0.0)
    sim = simulate_window(rec, rig, w, x0)
    if "alpha" in sim:
        sim["alpha"] = sim["alpha"] + off
    recd = {k: w.take(rec, k) for k in sim}
    fit = {k: fit_percent(recd[k], sim[k]) for k in sim}
    rmse = {k: float(np.sqrt(np.mean((recd[k] - sim[k]) ** 2))) for k in sim}
    return Replay(rec.kind, rig_name, t, recd, sim, fit, rmse)
