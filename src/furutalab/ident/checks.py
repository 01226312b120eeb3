"""Checks that a recording is what it is said to be, in the units it is said to be in, before any fit
(docs/identification.md, "Refused recordings"). Each failure is one :class:`~furutalab.errors.ParameterError`
line naming the file, the column, what was seen and the fix.

* the time column in seconds: a step of 50 ms or more is a time column in milliseconds (QUARC logs at
  100 Hz - 10 kHz); a free oscillation's period must be within a factor 3 of the rig's pendulum period;
* the kind: a cable return holds the arm still before the release and returns in a few swings; a free
  oscillation swings many times; a voltage pulse drives the arm into its stop;
* the electrical columns: not constant, within the rig's amplifier (``|Vm| <= 1.5 V_s``, else mV?) and current
  range (``|Im| <= 3 I_max``, else mA?), and the current of the same sign as the voltage (a flipped wire).
"""

from __future__ import annotations

import numpy as np

from furutalab.errors import ParameterError
from furutalab.ident.quarc import QuarcRecording
from furutalab.ident.replay import COUNT, motor_regression, peaks, release, rest_angle
from furutalab.plant.rig import Rig

__all__ = ["check_recording", "MAX_DT", "MAX_CABLE_SWINGS", "MIN_HOLD_S"]

#: the largest sample time [s] a recording may have (larger: a time column in ms)
MAX_DT = 0.05
#: a cable return with more swings about its rest than this is a free oscillation
MAX_CABLE_SWINGS = 8
#: how long a cable return holds the arm still before the release [s]
MIN_HOLD_S = 0.1


def _time(rec: QuarcRecording) -> None:
    if rec.dt >= MAX_DT:
        raise ParameterError(
            f"{rec.path!r}: column 't' steps by {rec.dt:g} per sample; in seconds that is {1 / rec.dt:.3g} Hz, "
            f"too slow for a rig log: is 't' in milliseconds? Divide it by 1000"
        )


def _constant(rec: QuarcRecording) -> None:
    for name, col in rec.data.items():
        if np.ptp(col) == 0.0:
            raise ParameterError(
                f"{rec.path!r}: column {name!r} is constant ({col[0]:g}) throughout: it was not logged or is "
                f"the wrong column for a {rec.kind} recording; export the signal itself"
            )


def _pendulum_period(rec: QuarcRecording, rig: Rig) -> None:
    a = rec.data["alpha"]
    pk = peaks(a - rest_angle(a))
    if pk.size < 3:
        return
    period = 2 * float(np.median(np.diff(rec.t[pk])))
    p = rig.params
    expect = 2 * np.pi * np.sqrt(p.G / (p.m * p.g * p.l))
    if not expect / 3 <= period <= 3 * expect:
        raise ParameterError(
            f"{rec.path!r}: the pendulum swings with a period of {period:.4g} s by column 't', but the rig's "
            f"pendulum swings at {expect:.3g} s; is 't' in seconds (not ms), and is this the rig's pendulum?"
        )


def _cable(rec: QuarcRecording) -> None:
    th = rec.data["theta"]
    w = release(rec)
    after = w.take(rec, "theta")
    swings = peaks(after - after[-1], band=3 * COUNT).size
    i_peak = int(np.argmax(np.abs(th)))
    still = np.nonzero(np.abs(th[: i_peak + 1] - th[i_peak]) > 0.5 * COUNT)[0]
    held = float(rec.t[w.i0] - rec.t[still[-1] + 1 if still.size else 0])
    if held < MIN_HOLD_S and abs(th[i_peak]) >= 0.5 * np.pi:
        raise ParameterError(
            f"{rec.path!r}: column 'theta' reaches its largest angle {th[i_peak]:.3g} rad in motion (held for "
            f"{held:.3g} s): a cable return holds the arm still before releasing it; is this a voltage pulse's "
            f"angle? Pass it as kind voltage-pulse with its Vm, Im and theta_dot columns"
        )
    if held < MIN_HOLD_S or swings > MAX_CABLE_SWINGS:
        raise ParameterError(
            f"{rec.path!r}: column 'theta' is held {held:.3g} s before the release and swings {swings} times about "
            f"its rest after it; a cable return holds the arm still, then returns in a few swings: is this a free "
            f"oscillation? Pass it as kind free-oscillation"
        )


def _pulse(rec: QuarcRecording, rig: Rig) -> None:
    hw = rig.hardware
    v, i = rec.data["Vm"], rec.data["Im"]
    if np.max(np.abs(v)) > 1.5 * hw.V_s:
        raise ParameterError(
            f"{rec.path!r}: column 'Vm' reaches {np.max(np.abs(v)):.4g}, past the amplifier's {hw.V_s:g} V: is it "
            "in millivolts? Divide it by 1000"
        )
    if np.max(np.abs(i)) > 3 * hw.I_max:
        raise ParameterError(
            f"{rec.path!r}: column 'Im' reaches {np.max(np.abs(i)):.4g}, past 3 x the rig's {hw.I_max:g} A: is it "
            "in milliamps? Divide it by 1000"
        )
    A, V = motor_regression(rec, 1)
    x, *_ = np.linalg.lstsq(A, V, rcond=None)
    if x[0] <= 0 or x[1] <= 0:
        raise ParameterError(
            f"{rec.path!r}: columns 'Vm' and 'Im' / 'theta_dot' have opposite signs (V = {x[0]:.3g} I + "
            f"{x[1]:.3g} theta'; both must be > 0): flip the sign of column 'Vm' (or of the motor's wires)"
        )


def check_recording(rec: QuarcRecording, rig: Rig) -> None:
    """Refuse a recording that is not of its kind, or not in SI units, for ``rig`` (the module's rules).

    Parameters
    ----------
    rec : QuarcRecording
        The recording, as read.
    rig : Rig
        The rig it was recorded on (its datasheet preset: amplifier, current limit, pendulum period).

    Raises
    ------
    ParameterError
        One line naming the column, the rule and the likely fix.

    Examples
    --------
    >>> from furutalab.data import qube_servo_3
    >>> from furutalab.ident.quarc import read_quarc
    >>> check_recording(read_quarc(qube_servo_3("cable-return"), "cable-return"), Rig.preset("qube-servo-3"))
    """
    _time(rec)
    _constant(rec)
    if rec.kind == "free-oscillation":
        _pendulum_period(rec, rig)
    elif rec.kind == "cable-return":
        _cable(rec)
    else:
        _pulse(rec, rig)
