"""The safety layer: always on, independent of the controller, checked every sample (docs/hardware.md,
"Safety").

It sits between the controller and the device. Its checks, in order: a start-up check before the amplifier is
enabled (and, for a balance-only start, the wait until the pendulum is held near upright and still:
:meth:`Safety.engage_ready`); then per sample the device's fault bits (:data:`furutalab.hw.devices.FAULT_BITS`), the
device watchdog (no fresh sample in ``watchdog_periods`` periods), the loop watchdog (``max_misses`` deadline misses
in a row), the arm envelope (the arm, or where it would stop at full braking, past the hard limit), a pendulum fall
(when the run is balancing only), a stall (a command above ``stall_torque`` with the arm still for ``stall_time``),
and an operator stop (SIGINT/SIGTERM). A trip zeroes the command at once, disables the amplifier and ends the run;
its cause is logged. Every command is first clipped to the torque limit; then, past the arm's soft limit, a virtual
spring may only take torque off towards the centre; then the slew limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from furutalab._validate import real_scalar
from furutalab.errors import ParameterError
from furutalab.hw.devices import FAULT_BITS, STATUS
from furutalab.sim.metrics import ENVELOPE_MARGIN, arm_decel, past_envelope, stop_point

__all__ = ["SafetyConfig", "Safety", "FLAGS", "arm_decel"]  # arm_decel: furutalab.sim.metrics's

#: bits of the per-sample safety flags in the log
FLAGS = {"clipped": 1, "slew": 2, "spring": 4, "missed": 8, "stale": 16, "tripped": 32, "final": 64}

#: how many samples back the arm's speed is taken from, for its stopping distance
_V_LAG = 10


@dataclass(frozen=True)
class SafetyConfig:
    """Limits of the safety layer (SI units).

    Parameters
    ----------
    torque_limit : float
        Every command is clipped to ``+-torque_limit`` [N m] first.
    slew_rate : float, optional
        [N m/s]; None: the torque limit per period (a full reversal in two periods).
    soft_angle, hard_angle : float
        The arm's limits [rad]: past ``soft_angle`` a virtual spring takes torque off towards the centre, at
        ``hard_angle`` (or when the arm cannot stop before it) the run trips.
    spring : float, optional
        The virtual spring [N m/rad]; None: the torque limit over the soft-to-hard distance.
    fall_angle : float
        A caught pendulum this far from upright [rad] has fallen.
    on_fall : str
        ``"stop"``: a fall trips; ``"swingup"``: it is left to the controller's swing-up supervisor.
    watchdog_periods : int
        The device watchdog: this many periods in a row without a fresh sample trip.
    max_misses : int
        The loop watchdog: this many periods in a row missed (late, or not run at all) trip.
    stall_torque_fraction, stall_time, stall_motion : float
        A command above this fraction of the limit for ``stall_time`` [s] with the arm moving less than
        ``stall_motion`` [rad] is a stall.
    still_tolerance : float
        Start-up: the pendulum's spread [rad] while it must hang (or be held) still.
    arm_decel : float, optional
        The arm's deceleration at full torque [rad/s^2] (:func:`arm_decel`), for the stopping distance; None: none.
    start : str
        ``"upright"``: wait until the pendulum is held upright and still; ``"rest"``: start at once; ``"auto"``:
        :meth:`start_mode`.
    engage_angle, engage_motion, engage_still_s, engage_timeout : float
        A balance-only start engages once the pendulum is within ``engage_angle`` [rad] of upright, moving less
        than ``engage_motion`` [rad] over ``engage_still_s`` [s]; it gives up after ``engage_timeout`` [s].
    extra : dict
        Free-form notes carried along (not used by the checks).

    Examples
    --------
    >>> SafetyConfig(0.08).start_mode(open_loop=False), SafetyConfig(0.08, on_fall="swingup").start_mode(False)
    ('upright', 'rest')
    """

    torque_limit: float
    slew_rate: float | None = None  # [N m/s]; None: the torque limit per period (a full reversal in two periods)
    soft_angle: float = 0.75 * np.pi - 0.35  # [rad]: the virtual spring starts here
    hard_angle: float = 0.75 * np.pi - ENVELOPE_MARGIN  # [rad]: trip
    spring: float | None = None  # [N m/rad]; None: the torque limit over the soft-to-hard distance
    fall_angle: float = 0.8  # [rad] from upright
    on_fall: str = "stop"
    watchdog_periods: int = 20  # the device watchdog: this many periods in a row without a fresh sample
    max_misses: int = 50  # the loop watchdog: this many periods in a row missed (late, or not run at all)
    stall_torque_fraction: float = 0.8
    stall_time: float = 2.0  # [s]
    stall_motion: float = 0.01  # [rad]: less arm motion than this over stall_time is a stall
    still_tolerance: float = 0.01  # [rad]: start-up: the pendulum's spread while it must hang still
    arm_decel: float | None = None  # [rad/s^2]: the arm's deceleration at full torque; None: no stopping distance
    start: str = "auto"  # "upright": wait until held upright and still; "rest": start at once; "auto": see below
    engage_angle: float = 0.15  # [rad] from upright: a balance-only start engages inside this
    engage_motion: float = 0.02  # [rad]: ... with the pendulum moving less than this over engage_still_s
    engage_still_s: float = 0.1  # [s]
    engage_timeout: float = 60.0  # [s]: give up waiting after this
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        real_scalar("SafetyConfig.torque_limit", self.torque_limit, positive=True)
        if not 0 < self.soft_angle < self.hard_angle:
            raise ParameterError(
                f"SafetyConfig needs 0 < soft_angle < hard_angle, got {self.soft_angle:g} and {self.hard_angle:g}"
            )
        if self.on_fall not in ("stop", "swingup"):
            raise ParameterError(f"SafetyConfig.on_fall must be 'stop' or 'swingup', got {self.on_fall!r}")
        if self.start not in ("auto", "upright", "rest"):
            raise ParameterError(f"SafetyConfig.start must be 'auto', 'upright' or 'rest', got {self.start!r}")
        real_scalar("SafetyConfig.engage_timeout", self.engage_timeout, positive=True)

    def start_mode(self, open_loop: bool) -> str:
        """How a run starts: ``"auto"`` waits for an upright pendulum when the run balances only.

        Parameters
        ----------
        open_loop : bool
            The run plays an open-loop excitation (it starts at rest).

        Returns
        -------
        str
            ``"upright"`` (no swing-up, no excitation) or ``"rest"``.
        """
        if self.start != "auto":
            return self.start
        return "upright" if self.on_fall == "stop" and not open_loop else "rest"


def _wrap(a: float) -> float:
    return a - 2 * math.pi * math.floor((a + math.pi) / (2 * math.pi))


def _sign(x: float) -> float:
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


class Safety:
    """The per-sample checks and command limits of a :class:`SafetyConfig`.

    Parameters
    ----------
    cfg : SafetyConfig
        The limits.
    dt : float
        The period [s].

    Examples
    --------
    >>> from furutalab.hw.devices import Sample
    >>> g = Safety(SafetyConfig(1.0), 1e-3)
    >>> g.check(Sample(0.0, 0.0, 0.1), 0.0, 0)
    >>> g.limit(5.0, Sample(0.0, 0.0, 0.1), 0.0)  # clipped, then slew-limited from 0
    (1.0, 1)
    >>> g.check(Sample(0.001, 2.3, 0.1), 0.001, 0)
    >>> g.trip
    'arm envelope: theta = 2.300 rad past the hard limit 2.256 rad'
    """

    def __init__(self, cfg: SafetyConfig, dt: float) -> None:
        self.cfg, self.dt = cfg, dt
        self.slew = (cfg.slew_rate if cfg.slew_rate is not None else cfg.torque_limit / dt) * dt
        self.k_spring = cfg.spring if cfg.spring is not None else cfg.torque_limit / (cfg.hard_angle - cfg.soft_angle)
        self.trip: str | None = None
        self.trip_t: float | None = None
        self.u_last = 0.0
        self.stale = 0
        self.longest_stale = 0  # the longest run of stale periods so far
        self._fresh_at: tuple[float, float] | None = None  # (loop time, device time) of the last fresh sample
        self.caught = False
        self._stall_t0: float | None = None
        self._stall_theta = 0.0
        self.stop_requested: str | None = None
        self._theta_hist = [0.0] * _V_LAG
        self._t_hist = [0.0] * _V_LAG  # the run times [s] of the checks in _theta_hist
        self._phi_hist: list[float] = []
        self._n = 0
        self._v = 0.0  # the arm's speed estimate [rad/s]
        self._fault_bits = [(STATUS[k], v) for k, v in FAULT_BITS.items()]

    def startup(self, samples: list[Any], still: bool = True) -> None:
        """Before enabling: the encoders answer, the pendulum is still, the arm is inside its range.

        Parameters
        ----------
        samples : list of Sample
            The device's start-up samples.
        still : bool
            Check that the pendulum is still (hanging, or held); a balance-only start checks that in
            :meth:`engage_ready` instead.

        Raises
        ------
        ParameterError
            With the reason.
        """
        fresh = [s for s in samples if s.fresh]
        if len(fresh) < max(1, len(samples) // 2):
            raise ParameterError(
                f"start-up check: the device's encoders do not answer ({len(fresh)} fresh of {len(samples)} samples)"
            )
        ph = np.array([s.phi for s in fresh])
        th = np.array([s.theta for s in fresh])
        if still and np.ptp(ph) > self.cfg.still_tolerance:
            raise ParameterError(
                f"start-up check: the pendulum moves ({np.ptp(ph):.3g} rad over {len(samples)} samples); let it "
                "hang still (or hold it still) before starting"
            )
        if np.max(np.abs(th)) >= self.cfg.soft_angle:
            raise ParameterError(
                f"start-up check: the arm is at {th[-1]:.3g} rad, outside its range +-{self.cfg.soft_angle:.3g} rad"
            )

    def engage_ready(self, s: Any) -> bool:
        """A balance-only start: whether the pendulum has been held near upright and nearly still long enough.

        Parameters
        ----------
        s : Sample
            This period's sample (one a period; a stale one neither counts nor restarts the wait).

        Returns
        -------
        bool
            True once within ``engage_angle`` of upright, moving less than ``engage_motion``, for
            ``engage_still_s``.
        """
        c = self.cfg
        if not s.fresh:  # a lost sample neither counts nor restarts the wait
            return False
        if abs(_wrap(s.phi)) > c.engage_angle or abs(s.theta) >= c.soft_angle:
            self._phi_hist.clear()
            return False
        self._phi_hist.append(_wrap(s.phi))
        m = max(2, int(round(c.engage_still_s / self.dt)))
        del self._phi_hist[:-m]
        return len(self._phi_hist) == m and max(self._phi_hist) - min(self._phi_hist) < c.engage_motion

    def _since(self) -> str:
        """Where the last fresh sample was, for the device watchdog's trip: a device clock that stopped too (the
        device, or its link, stalled) or one that ran on (the samples were lost)."""
        if self._fresh_at is None:
            return " (none yet)"
        t_loop, t_dev = self._fresh_at
        return f" (the last fresh one at loop time {t_loop:.3f} s, device time {t_dev:.3f} s)"

    def set_range(self, soft_angle: float, hard_angle: float) -> None:
        """New arm limits; the arm's speed history and the slew limit's last command start over.

        Homing sets them inside the end stops found, about the new zero.

        Parameters
        ----------
        soft_angle, hard_angle : float
            [rad].
        """
        self.cfg = replace(self.cfg, soft_angle=soft_angle, hard_angle=hard_angle)
        if self.cfg.spring is None:
            self.k_spring = self.cfg.torque_limit / (hard_angle - soft_angle)
        self._theta_hist = [0.0] * _V_LAG
        self._t_hist = [0.0] * _V_LAG
        self._n = 0
        self.u_last = 0.0
        self.__dict__.pop("theta_stop", None)

    def trip_now(self, cause: str, t: float) -> None:
        """Trip for a cause found outside the checks (an I/O error, a lost link); the first trip stands.

        Parameters
        ----------
        cause : str
            Why.
        t : float
            When [s].
        """
        self._trip(cause, t)

    def _trip(self, cause: str, t: float) -> None:
        if self.trip is None:
            self.trip, self.trip_t = cause, t

    def _stop_at(self, theta: float, t: float) -> float:
        """Where the arm would stop with full braking from its present speed: a difference over the last checks,
        over the time that passed (periods skipped or missed in between count)."""
        h, ht, i = self._theta_hist, self._t_hist, self._n % _V_LAG
        j = i if self._n >= _V_LAG else 0  # the oldest check kept (before _V_LAG checks: the first one)
        span = t - ht[j]
        v = (theta - h[j]) / (span if span > 0 else max(self._n - j, 1) * self.dt) if self._n else 0.0
        h[i], ht[i] = theta, t
        self._n += 1
        self._v = v
        return theta if self.cfg.arm_decel is None else stop_point(theta, v, self.cfg.arm_decel)

    def check(self, s: Any, t: float, missed_in_row: int) -> None:
        """The trips that do not depend on the command: fault bits, watchdogs, the arm envelope, a fall, a stop.

        Parameters
        ----------
        s : Sample
            This period's sample.
        t : float
            The run's time [s].
        missed_in_row : int
            Periods missed in a row so far (the loop watchdog).
        """
        c = self.cfg
        for bit, why in self._fault_bits:
            if s.status & bit:
                self._trip(f"device: {why} (status 0x{s.status:x})", t)
        self.stale = 0 if s.fresh else self.stale + 1
        self.longest_stale = max(self.longest_stale, self.stale)
        if s.fresh:
            self._fresh_at = (t, s.t)
        if self.stale >= c.watchdog_periods:
            self._trip(f"device watchdog: no fresh sample in {self.stale} periods{self._since()}", t)
        if missed_in_row >= c.max_misses:
            self._trip(f"loop watchdog: {missed_in_row} deadline misses in a row", t)
        stop = self._stop_at(s.theta, t)
        self.theta_stop = stop
        if past_envelope(s.theta, self._v, c.arm_decel, c.hard_angle):
            self._trip(f"arm envelope: theta = {s.theta:.3f} rad past the hard limit {c.hard_angle:.3f} rad"
                       if abs(s.theta) >= c.hard_angle else
                       f"arm envelope: at theta = {s.theta:.3f} rad the arm cannot stop before the hard limit "
                       f"{c.hard_angle:.3f} rad (it would stop at {stop:.3f} rad)", t)  # fmt: skip
        up = abs(_wrap(s.phi))
        if up < 0.35:
            self.caught = True
        if c.on_fall == "stop" and self.caught and up > c.fall_angle:
            self._trip(f"fall: the pendulum is {up:.2f} rad from upright (limit {c.fall_angle:.2f})", t)
        if self.stop_requested:
            self._trip(f"operator stop ({self.stop_requested})", t)

    def limit(self, u: float, s: Any, t: float) -> tuple[float, int]:
        """The command after the torque limit, then the virtual spring, then the slew limit; and the stall check.

        The spring only takes torque off towards the centre, acting on where the arm would stop.

        Parameters
        ----------
        u : float
            The controller's command [N m].
        s : Sample
            This period's sample.
        t : float
            The run's time [s].

        Returns
        -------
        tuple
            ``(u, flags)``: the command to write [N m] (0 once tripped) and its :data:`FLAGS`.
        """
        c, flags = self.cfg, 0
        if self.trip is not None:
            self.u_last = 0.0
            return 0.0, FLAGS["tripped"]
        if not math.isfinite(u):
            self._trip(f"the controller returned {u}", t)
            self.u_last = 0.0
            return 0.0, FLAGS["tripped"]
        if abs(u) > c.torque_limit:
            u = max(-c.torque_limit, min(c.torque_limit, u))
            flags |= FLAGS["clipped"]
        x = getattr(self, "theta_stop", s.theta)
        over = max(abs(s.theta), abs(x) if x * s.theta >= 0 else 0.0) - c.soft_angle
        if over > 0:
            u = max(-c.torque_limit, min(c.torque_limit, u - _sign(s.theta) * self.k_spring * over))
            flags |= FLAGS["spring"]
        du = u - self.u_last
        if abs(du) > self.slew:
            u = self.u_last + _sign(du) * self.slew
            flags |= FLAGS["slew"]
        self._stall(u, s, t)
        self.u_last = float(u)
        return float(u), flags

    def _stall(self, u: float, s: Any, t: float) -> None:
        c = self.cfg
        if abs(u) < c.stall_torque_fraction * c.torque_limit:
            self._stall_t0 = None
            return
        if self._stall_t0 is None or abs(s.theta - self._stall_theta) > c.stall_motion:
            self._stall_t0, self._stall_theta = t, s.theta
        elif t - self._stall_t0 >= c.stall_time:
            self._trip(f"stall: |u| >= {c.stall_torque_fraction * c.torque_limit:.3g} N m for {c.stall_time:g} s "
                       "with the arm still", t)  # fmt: skip
