"""Homing: find the arm's end stops before a run, centre the arm between them and set the software limits inside
the range found (docs/hardware.md, "Homing").

With the pendulum hanging, the arm is moved slowly (a speed loop, its torque capped at a fraction of the device's
limit) towards negative ``theta`` until it stalls against a stop: the rate stays near zero for ``stall_time`` while
the capped command is held. Then the same towards positive ``theta``; then the arm is driven to the middle of the
two stops and held there until the pendulum hangs still. The arm's zero is put at that centre and the safety
layer's hard and soft limits ``margin`` and ``soft_margin`` inside the stops. A stop not found within ``travel`` rad
of where the search started is refused (a rig without end stops), as is a phase that outlasts ``timeout``. The
safety layer stays on throughout: its fault bits, device and loop watchdogs and operator stop trip homing as they
trip a run, and every command passes its torque and slew limits.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from furutalab._validate import real_scalar
from furutalab.errors import ParameterError
from furutalab.sim.metrics import ENVELOPE_MARGIN

__all__ = ["HomingConfig", "HomeResult", "Homing"]


@dataclass(frozen=True)
class HomingConfig:
    """How homing moves (SI units).

    Parameters
    ----------
    speed : float
        The arm's speed while searching [rad/s].
    torque_fraction : float
        The cap on the homing command, as a fraction of the device's torque limit, in (0, 0.8) (below the safety
        layer's stall check).
    travel : float
        The furthest the arm moves looking for a stop, from where the search started [rad].
    stall_rate : float
        A rate below this [rad/s] with the capped command held ...
    stall_time : float
        ... for this long [s] is a stop.
    timeout : float
        The longest one phase (a stop, the centre) may take [s].
    margin, soft_margin : float
        The safety layer's hard and soft limits this far inside the stops [rad].
    time_constant : float
        The speed loop's closed-loop time constant [s]; its gains follow from the arm's inertia.
    pendulum_damping : float
        While the arm is held at the centre, its speed command is ``-pendulum_damping`` times the hanging
        pendulum's angle from rest [rad/s per rad]: that damps the swing the search left.
    """

    speed: float = 0.5
    torque_fraction: float = 0.3
    travel: float = 5.0
    stall_rate: float = 0.05
    stall_time: float = 0.3
    timeout: float = 30.0
    margin: float = ENVELOPE_MARGIN  # the hard limit this far inside the range, as everywhere (sim.metrics)
    soft_margin: float = 0.35
    time_constant: float = 0.05
    pendulum_damping: float = 3.0

    def __post_init__(self) -> None:
        for name in ("speed", "travel", "stall_rate", "stall_time", "timeout", "margin", "time_constant"):
            real_scalar(f"HomingConfig.{name}", getattr(self, name), positive=True)
        if not 0 < self.torque_fraction < 0.8:
            raise ParameterError(f"HomingConfig.torque_fraction must be in (0, 0.8), got {self.torque_fraction!r}")
        if not self.margin < self.soft_margin:
            raise ParameterError(
                f"HomingConfig needs margin < soft_margin, got {self.margin:g} and {self.soft_margin:g}"
            )


@dataclass(frozen=True)
class HomeResult:
    """What homing found.

    Parameters
    ----------
    low, high : float
        The end stops, in the device's encoder frame [rad].
    centre : float
        Their middle, the arm's new zero, in the encoder frame [rad].
    hard_angle, soft_angle : float
        The safety layer's arm limits set from them, about the centre [rad].
    """

    low: float
    high: float
    centre: float
    hard_angle: float
    soft_angle: float

    def to_dict(self) -> dict[str, float]:
        """The fields as a dict (for the run's summary).

        Returns
        -------
        dict
            ``low``, ``high``, ``centre``, ``hard_angle``, ``soft_angle`` [rad].

        Examples
        --------
        >>> HomeResult(-2.0, 3.0, 0.5, 2.4, 2.15).to_dict()["centre"]
        0.5
        """
        return {k: float(getattr(self, k)) for k in ("low", "high", "centre", "hard_angle", "soft_angle")}


class Homing:
    """Homing on a device, one command a period, through the safety layer.

    Parameters
    ----------
    device : Device
        Read, written, enabled and disabled (:class:`~furutalab.hw.devices.Device`).
    guard : Safety
        The safety layer (:class:`~furutalab.hw.safety.Safety`): its checks run every period and every command
        passes its limits; its torque limit sets the cap.
    cfg : HomingConfig
        How to move.
    dt : float
        The period [s].
    inertia : float
        The arm's effective inertia [kg m^2], ``J_arm + m R^2``: the speed loop's gains.
    pace : callable
        ``pace(j)`` waits for period ``j``'s deadline (does nothing in lock-step).
    status : callable, optional
        Gets a progress line now and then.

    Examples
    --------
    >>> import numpy as np, furutalab as fl
    >>> from furutalab.hw.devices import SimDevice
    >>> from furutalab.hw.safety import Safety, SafetyConfig
    >>> rig = fl.Rig.preset("qube-servo-3-identified")  # end stops at +-135 deg
    >>> dev = SimDevice(rig, x0=(0.5, np.pi, 0.0, 0.0))
    >>> dev.open()
    >>> guard = Safety(SafetyConfig(rig.hardware.torque_limit, soft_angle=9.0, hard_angle=10.0), 1e-3)
    >>> j = rig.params.J_arm + rig.params.m * rig.params.R**2
    >>> res = Homing(dev, guard, HomingConfig(speed=2.0), dt=1e-3, inertia=j, pace=lambda j: None).run(dev.read())
    >>> round(res.low, 2), round(res.high, 2), round(res.centre, 2)
    (-2.36, 2.36, 0.0)
    """

    def __init__(self, device: Any, guard: Any, cfg: HomingConfig, *, dt: float, inertia: float,
                 pace: Callable[[int], None], status: Callable[[str], None] | None = None) -> None:  # fmt: skip
        self.dev, self.guard, self.cfg, self.dt, self.pace, self.status = device, guard, cfg, dt, pace, status
        self.u_max = cfg.torque_fraction * guard.cfg.torque_limit
        self.kv = real_scalar("inertia", inertia, positive=True) / cfg.time_constant
        self.ki = self.kv / (2 * cfg.time_constant)
        self.j = 0
        self.theta = self.rate = 0.0
        self.phi = math.pi
        self._integral = 0.0
        self._prev: float | None = None

    # ------------------------------------------------------------------ one period
    def _step(self, v_ref: float) -> float:
        """Read, check, command the speed ``v_ref`` (a PI loop, its integral held at the cap), write; the command."""
        self.pace(self.j)
        t = self.j * self.dt
        self.j += 1
        s = self.dev.read()
        self.guard.check(s, t, 0)
        if self.guard.trip is not None:
            self.dev.write(0.0)
            raise _TrippedError
        if s.fresh:
            if self._prev is not None:  # the rate: a difference, low-passed with time constant 4 dt
                self.rate += ((s.theta - self._prev) / self.dt - self.rate) / 4.0
            self._prev, self.theta, self.phi = s.theta, s.theta, s.phi
        e = v_ref - self.rate
        u = self.kv * e + self._integral
        if abs(u) < self.u_max or u * e < 0:  # integrate only off the cap (or back from it)
            self._integral += self.ki * e * self.dt
        u = max(-self.u_max, min(self.u_max, self.kv * e + self._integral))
        u_out, _ = self.guard.limit(u, s, t)
        self.dev.write(u_out)
        return u

    def _say(self, line: str) -> None:
        if self.status:
            self.status(line)

    # ------------------------------------------------------------------ the phases
    def find_stop(self, direction: int) -> float:
        """Move towards ``direction`` until the arm stalls against a stop.

        Parameters
        ----------
        direction : int
            +1 or -1: towards positive or negative ``theta``.

        Returns
        -------
        float
            Where the arm stopped [rad].

        Raises
        ------
        ParameterError
            No stop within ``travel`` of the start, or not within ``timeout``.
        """
        c, side = self.cfg, "positive" if direction > 0 else "negative"
        start, t0, stalled = self.theta, self.j, 0
        self._integral = 0.0
        n_stall = max(2, int(round(c.stall_time / self.dt)))
        while True:
            u = self._step(direction * c.speed)
            if abs(self.theta - start) > c.travel:
                raise ParameterError(
                    f"--home: no end stop found towards {side} theta within the travel limit {c.travel:g} rad (the "
                    "arm moved freely); this rig has no end stops there: run without --home"
                )
            if (self.j - t0) * self.dt > c.timeout:
                raise ParameterError(f"--home: the {side} end stop was not reached within {c.timeout:g} s")
            held = abs(u) >= 0.95 * self.u_max and u * direction > 0
            stalled = stalled + 1 if held and abs(self.rate) < c.stall_rate else 0
            if stalled >= n_stall:
                self._say(f"homing: {side} end stop at theta {self.theta:+.3f} rad")
                return self.theta
            if self.j % 250 == 0:
                self._say(f"homing: looking for the {side} end stop (theta {self.theta:+.3f} rad)")

    def centre(self, target: float, still: Callable[[Any], bool]) -> None:
        """Drive the arm to ``target`` and hold it there, damping the pendulum's swing, until both are still.

        Parameters
        ----------
        target : float
            Where the arm goes [rad].
        still : callable
            ``still(device)``: whether the pendulum hangs still now; after ``timeout`` the start-up check judges it.

        Raises
        ------
        ParameterError
            The arm is not at ``target`` after ``timeout``.
        """
        c, t0, there = self.cfg, self.j, 0
        self._integral = 0.0
        n_there = max(2, int(round(0.2 / self.dt)))
        while (self.j - t0) * self.dt <= c.timeout:
            err = target - self.theta
            swing = math.remainder(self.phi - math.pi, 2 * math.pi)
            v = err / (4 * c.time_constant) - c.pendulum_damping * swing
            self._step(max(-c.speed, min(c.speed, v)))
            near = abs(err) < 0.03 and abs(self.rate) < 4 * c.stall_rate
            there = there + 1 if near else 0
            if there >= n_there and still(self.dev):
                return
            if self.j % 250 == 0:
                self._say(f"homing: centring the arm (theta {self.theta:+.3f} rad, target {target:+.3f} rad)")
        if abs(target - self.theta) > 0.05:
            raise ParameterError(f"--home: the arm did not settle at the centre {target:+.3f} rad within "
                                 f"{c.timeout:g} s (it is at {self.theta:+.3f} rad)")  # fmt: skip

    def run(self, start: Any, still: Callable[[Any], bool] = lambda dev: True) -> HomeResult | None:
        """Enable the amplifier, find both stops, centre the arm, disable the amplifier.

        Parameters
        ----------
        start : Sample
            The present sample (the arm at rest).
        still : callable
            ``still(device)``: whether the pendulum hangs still (see :meth:`centre`).

        Returns
        -------
        HomeResult or None
            What was found; None when the safety layer tripped (its cause is in ``guard.trip``).

        Raises
        ------
        ParameterError
            A stop not found, stops too close together, or the centre not reached.
        """
        c = self.cfg
        self.theta = start.theta
        self._prev = start.theta if start.fresh else None
        t_start = time.perf_counter()
        self.dev.enable()
        try:
            low = self.find_stop(-1)
            high = self.find_stop(+1)
            half = (high - low) / 2
            if half - c.soft_margin <= 0.1:
                raise ParameterError(
                    f"--home: the end stops found are only {high - low:.3f} rad apart ({low:+.3f} to {high:+.3f} rad), "
                    f"too close for the soft limit {c.soft_margin:g} rad inside each"
                )
            mid = (low + high) / 2
            self.centre(mid, still)
        except _TrippedError:
            return None
        finally:
            for step in (lambda: self.dev.write(0.0), self.dev.disable):
                step()
        self._say(f"homing: done in {time.perf_counter() - t_start:.1f} s; stops {low:+.3f} and {high:+.3f} rad")
        return HomeResult(low, high, mid, half - c.margin, half - c.soft_margin)


class _TrippedError(Exception):
    """The safety layer tripped during homing."""
