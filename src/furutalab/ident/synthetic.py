"""Recordings of a simulated rig made the way the shipped QUBE-Servo 3 recordings were made
(docs/identification.md, "Coverage on the simulated rig").

Each kind repeats its shipped experiment: the same sample time, length and excitation, on a known rig, through
the sensors a QUBE has:

* free oscillation: the arm held, the pendulum released from the recorded release angle (jittered by up to
  10 %), recorded from the release for as long as the shipped recording runs after its release;
* cable return: the motor unpowered, the arm held at the recorded angle, released at the recorded time;
* voltage pulse: the recorded voltage column played into the voltage amplifier from rest (the simulator holds
  each sample's voltage over the step, so the current lags it by a sample as on the rig).

The physics is the rig's own (:func:`furutalab.ident.replay.simulate_kind`: the cable, the end stops, the arm
and bearing friction, the back-EMF and the motor's inductance, the pendulum swinging in the pulse). The sensors
add what the rig's do: encoders of 2048 counts whose boundaries sit at a random fraction of a count (one
encoder for the arm's two recordings, :func:`quantise`), the current sensor's noise (normal,
:data:`CURRENT_NOISE` A, the shipped pulse's spread at rest) rounded to 0.1 mA, and a tachometer that is the
encoder's backward difference low-passed at :data:`TACH_CUTOFF` rad/s (the filter that best reproduces the
shipped ``theta_dot`` from its ``theta``).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray
from scipy.signal import lfilter

from furutalab.ident.quarc import QuarcRecording
from furutalab.ident.replay import COUNT, channels, release, simulate_kind
from furutalab.plant.rig import Rig

__all__ = [
    "CURRENT_NOISE",
    "TACH_CUTOFF",
    "ARM_DAMPING_RATIO",
    "TRUTH_VALUES",
    "coverage_truth",
    "synthetic_recordings",
    "quantise",
    "tachometer",
]

#: standard deviation of the current sensor's noise [A] (the shipped pulse's ``Im`` at rest: 0.0096 A)
CURRENT_NOISE = 0.0096
#: the current sensor's resolution [A]
CURRENT_STEP = 1e-4
#: the tachometer's low-pass cut-off [rad/s]
TACH_CUTOFF = 200.0


#: the simulated truth's arm damping over its total arm inertia, ``c/E`` [1/s]: between the cable return's
#: 3.9 and the pulse alone's 1.6 (the shipped recordings disagree, docs/identification.md), chosen so that the
#: simulated pulse reaches the stop on its first pass when the shipped one does (sample 134 against 139)
ARM_DAMPING_RATIO = 2.5


#: the simulated truth's values (SI units): the QUBE-Servo 3 as first identified from the shipped recordings
#: (fixed here, so that re-identifying the shipped data does not move the truth)
TRUTH_VALUES = {
    "J_pen": 2.5903932979103153e-05,
    "b_p": 1.55593934015166e-05,
    "T_pen": 0.0,
    "k_cable": 0.0021181380873751946,
    "theta_rest": 0.07913751390741779,
    "T_arm": 0.0,
    "J_arm": 4.192376756744428e-05,
    "R_m": 7.674675485059529,
    "k_m": 0.04557028697185798,
    "stop_angle": 2.356194490192345,
    "k_stop": 6.892306369881966,
    "restitution": 0.6435189592224614,
}


def coverage_truth() -> Rig:
    """The simulated QUBE-Servo 3 whose recordings the coverage study identifies.

    The datasheet preset with :data:`TRUTH_VALUES` (cable, end stops, motor, pendulum) and the arm damping
    ``c = ARM_DAMPING_RATIO E``.

    Returns
    -------
    Rig
        The truth rig.

    Examples
    --------
    >>> rig = coverage_truth()
    >>> round(rig.params.c / rig.params.E, 3)
    2.5
    """
    from furutalab.plant.rig import apply_values

    rig = apply_values(Rig.preset("qube-servo-3"), TRUTH_VALUES)
    return apply_values(rig, {"c": ARM_DAMPING_RATIO * rig.params.E})


def quantise(angle: NDArray[np.float64], offset: float) -> NDArray[np.float64]:
    """An encoder's reading of ``angle`` [rad], its count boundaries ``offset`` counts from the angle's zero.

    ``offset`` is in ``[0, 1)``. Each reading is the middle of the count the angle is in, so it moves in whole
    counts and errs by at most half a count either way (unbiased over a random ``offset``).

    Parameters
    ----------
    angle : ndarray
        The true angle [rad].
    offset : float
        Where the count boundaries sit [counts].

    Returns
    -------
    ndarray
        The reading [rad].

    Examples
    --------
    >>> import numpy as np
    >>> np.round(quantise(np.array([0.0, 0.5 * COUNT, 1.2 * COUNT]), 0.6) / COUNT, 2)
    array([-0.1,  0.9,  0.9])
    """
    return (np.floor(np.asarray(angle, float) / COUNT + offset) + 0.5 - offset) * COUNT


def tachometer(theta: NDArray[np.float64], dt: float, cutoff: float = TACH_CUTOFF) -> NDArray[np.float64]:
    """The rate a QUARC model reports: the encoder angle's backward difference, low-passed.

    Parameters
    ----------
    theta : ndarray
        The encoder angle [rad].
    dt : float
        The sample time [s].
    cutoff : float
        The first-order low-pass's cut-off [rad/s] (matched pole).

    Returns
    -------
    ndarray
        The rate [rad/s].

    Examples
    --------
    >>> import numpy as np
    >>> round(float(tachometer(np.arange(2000) * 0.002, 0.002)[-1]), 6)  # a steady 1 rad/s
    1.0
    """
    d = np.diff(theta, prepend=theta[0]) / dt
    a = float(np.exp(-cutoff * dt))
    return np.asarray(lfilter([1 - a], [1, -a], d), float)


def _free(truth: Rig, like: QuarcRecording, rng: np.random.Generator) -> QuarcRecording:
    w = release(like)
    a0 = float(np.max(np.abs(like.data["alpha"][w.i0 : w.i0 + 200]))) * rng.uniform(0.9, 1.1)
    n = like.t.size - w.i0  # from the release, as long as the shipped recording runs after its release
    r = simulate_kind("free-oscillation", truth, (n - 1) * like.dt, like.dt, (0.0, np.pi + a0, 0.0, 0.0))
    alpha = channels("free-oscillation", r, truth.hardware)["alpha"][:n]
    alpha = quantise(alpha, rng.random())
    return QuarcRecording("free-oscillation", "simulated free oscillation", like.t[:n].copy(), {"alpha": alpha})


def _cable(truth: Rig, like: QuarcRecording, zero: float) -> QuarcRecording:
    w = release(like)
    hold = float(like.data["theta"][w.i0])
    n = like.t.size - w.i0
    r = simulate_kind("cable-return", truth, (n - 1) * like.dt, like.dt, (hold, np.pi, 0.0, 0.0))
    th = np.concatenate([np.full(w.i0, hold), channels("cable-return", r, truth.hardware)["theta"][:n]])
    th = quantise(th, zero)
    return QuarcRecording("cable-return", "simulated cable return", like.t.copy(), {"theta": th})


def _pulse(truth: Rig, like: QuarcRecording, zero: float, rng: np.random.Generator) -> QuarcRecording:
    v = like.data["Vm"].copy()
    n = v.size
    r = simulate_kind("voltage-pulse", truth, (n - 1) * like.dt, like.dt, (0.0, np.pi, 0.0, 0.0), v)
    ch = channels("voltage-pulse", r, truth.hardware)
    th = quantise(ch["theta"][:n], zero)
    im = ch["Im"][:n] + CURRENT_NOISE * rng.standard_normal(n)
    im = np.round(im / CURRENT_STEP) * CURRENT_STEP
    data = {"Vm": v, "Im": im, "theta_dot": tachometer(th, like.dt), "theta": th}
    return QuarcRecording("voltage-pulse", "simulated voltage pulse", like.t.copy(), data)


def synthetic_recordings(
    truth: Rig, seed: int, like: Mapping[str, QuarcRecording] | None = None
) -> dict[str, QuarcRecording]:
    """The three recordings of :data:`furutalab.ident.qube.KINDS` made on a simulated rig.

    They are made as the recordings ``like`` were (default: the shipped QUBE-Servo 3 recordings), with sensor
    noise from ``seed``.

    Parameters
    ----------
    truth : Rig
        The simulated rig (its cable, stops, friction and motor are the truth the fits are scored against).
    seed : int
        Seeds the release-angle jitter, the encoders' zeros and the current noise.
    like : mapping of str to QuarcRecording, optional
        ``{kind: recording}`` whose timing and excitation to copy.

    Returns
    -------
    dict of str to QuarcRecording
        ``{kind: recording}`` in SI units, as :func:`furutalab.ident.quarc.read_quarc` returns them.

    Examples
    --------
    >>> recs = synthetic_recordings(Rig.preset("qube-servo-3-identified"), 0)
    >>> sorted(recs), recs["voltage-pulse"].t.size
    (['cable-return', 'free-oscillation', 'voltage-pulse'], 2232)
    """
    if like is None:
        from furutalab.data import qube_servo_3
        from furutalab.ident.quarc import read_quarc

        like = {k: read_quarc(qube_servo_3(k), k) for k in ("free-oscillation", "cable-return", "voltage-pulse")}
    rng = np.random.default_rng(seed)
    zero = rng.random()  # the arm encoder's count boundaries: one encoder, the same in both arm recordings
    make = {
        "free-oscillation": lambda rec: _free(truth, rec, rng),
        "cable-return": lambda rec: _cable(truth, rec, zero),
        "voltage-pulse": lambda rec: _pulse(truth, rec, zero, rng),
    }
    return {k: make[k](rec) for k, rec in like.items()}
