"""The fixed-rate loop that runs a controller on a device (docs/hardware.md, "The loop").

Before the device is opened every compiled kernel is loaded and run once (the controller's first step included)
and the log's writer thread is started. The device is then opened, checked (:meth:`Safety.startup`) and, for a
balance-only start, the loop waits with the amplifier off until the pendulum is held near upright and still;
only then is the amplifier enabled (never after a Ctrl-C). Period ``k`` starts at the absolute deadline
``t0 + k dt`` on the monotonic clock: the loop sleeps until shortly before it, then spins. It reads the device
(which never waits: a period without a new sample is a counted stale period), runs the safety checks, steps the
controller (the same compiled object that ``simulate()`` runs), limits the command and writes it, and queues a
log row. A period that starts more than half a period late is a deadline miss: the last command is held for it,
it is counted, and ``max_misses`` misses in a row trip the loop watchdog. An I/O error is a trip. However the run
ends, the amplifier is disabled with a zero command, a final zero-command row is logged, and the summary says why
it ended; its sample count is the log's row count. In lock-step mode (a simulated device with no wall clock) the
loop does not sleep. A device with a hardware clock (``device.clocked``: the QUBE's reader task) paces the loop
itself: each read waits for the card's next sample, and samples the host was too late for (the card's sample
index, ``device.tick``, jumped) are skipped periods. With ``home`` the arm is homed
(:mod:`furutalab.hw.homing`) between the open and the start-up check.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from furutalab.errors import ParameterError
from furutalab.hw.devices import DeviceError, Sample
from furutalab.hw.log import RunLog
from furutalab.hw.realtime import realtime as realtime_measures
from furutalab.hw.safety import FLAGS, Safety, SafetyConfig

__all__ = ["RunResult", "run_loop", "SPIN_S", "LINK_ERRORS"]

#: the last stretch before a deadline is spun, not slept [s]
SPIN_S = 0.3e-3
#: what a device's read or write may raise when the link fails (pyserial's SerialException is an OSError)
LINK_ERRORS = (OSError, DeviceError)


@dataclass
class RunResult:
    """What a run did.

    Parameters
    ----------
    summary : dict
        As written to the summary JSON: ``samples`` (= the log's rows), ``ended``, ``trip``, ``engaged``,
        deadline misses, stale and skipped periods, start-error and compute percentiles [us], ``realtime``,
        ``clock``, ``homing``, the device's counters.
    log : Path, optional
        The CSV log.
    samples : list of Sample
        In lock-step mode, the samples read (up to 100000), for comparison with ``simulate()``.
    """

    summary: dict[str, Any]
    log: Path | None = None
    samples: list[Sample] = field(default_factory=list)

    @property
    def trip(self) -> str | None:
        """Why the run ended early (None: it completed)."""
        return self.summary.get("trip")


def _wait(deadline: float) -> None:
    now = time.perf_counter()
    if deadline - now > SPIN_S:
        time.sleep(deadline - now - SPIN_S)
    while time.perf_counter() < deadline:
        pass


def _stats(a: np.ndarray) -> dict[str, float]:
    if not a.size:
        return {"p50": float("nan"), "p99": float("nan"), "max": float("nan")}
    v = np.abs(a) * 1e6
    return {"p50": float(np.percentile(v, 50)), "p99": float(np.percentile(v, 99)), "max": float(np.max(v))}


def _inertia(inertia: float | None) -> float:
    if inertia is None:
        raise ParameterError("run_loop(home=...) needs the arm's inertia (inertia=J_arm + m R^2)")
    return float(inertia)


class _Signals:
    """SIGINT/SIGTERM request a safe stop (the handlers are restored on exit)."""

    def __init__(self, safety: Safety) -> None:
        self.safety = safety
        self.old: dict[int, Any] = {}

    def __enter__(self) -> _Signals:
        def handler(signum: int, frame: Any) -> None:
            self.safety.stop_requested = signal.Signals(signum).name

        for sig in (signal.SIGINT, signal.SIGTERM):
            with contextlib.suppress(ValueError):  # not the main thread: no handlers
                self.old[sig] = signal.signal(sig, handler)
        return self

    def __exit__(self, *exc: Any) -> None:
        for sig, h in self.old.items():
            signal.signal(sig, h)


def _warm(controller: Any, device: Any, open_loop: bool) -> None:
    """Load and run every compiled kernel once before the device opens: the controller's first step, the
    device's own kernels (a simulated device), the statistics."""
    if not open_loop:
        controller.step(0.0, np.array([0.0, 0.0]))
        if getattr(controller, "signal_names", ()):
            controller.signals()
    controller.reset()
    if hasattr(device, "warm"):
        device.warm()
    _stats(np.zeros(3))


class _Reads:
    """The device as homing sees it: reads through the run (an I/O error is a trip), writes and enables direct."""

    def __init__(self, run: _Run) -> None:
        self.run = run

    def read(self) -> Sample:
        return self.run.read(0.0)

    def write(self, u: float) -> None:
        self.run.write(u, 0.0)

    def enable(self) -> None:
        self.run.dev.enable()

    def disable(self) -> None:
        self.run.dev.disable()


class _Run:
    """The state of one run: the device, the controller, the guard, the log and the counters."""

    def __init__(self, device: Any, controller: Any, guard: Safety, rlog: RunLog | None, n: int, lockstep: bool,
                 excitation: np.ndarray | None, status: Callable[[str], None] | None) -> None:  # fmt: skip
        self.dev, self.ctrl, self.guard, self.rlog, self.lockstep = device, controller, guard, rlog, lockstep
        self.excitation, self.status = excitation, status
        self.dt = guard.dt
        self.names = tuple(getattr(controller, "signal_names", ()))
        self.start_err = np.zeros(n + 1)
        self.compute = np.zeros(n + 1)
        self.k = 0  # periods run (= rows logged, the final row included)
        self.k_next = 0  # the period after the last one run
        self.misses = self.in_row = self.stale = self.skipped = self.longest = 0
        self.u = 0.0
        self.last: Sample = Sample(0.0, 0.0, np.pi, False)
        self.keep: list[Sample] = []
        self.y = np.zeros(2)
        self.theta0 = 0.0  # the arm's zero in the device's frame (homing's centre)
        self.clocked = bool(getattr(device, "clocked", False))  # updated once the device is open

    def read(self, t: float) -> Sample:
        try:
            s = self.dev.read()
        except LINK_ERRORS as exc:
            self.guard.trip_now(f"link: reading the device failed: {exc}", t)
            ls = self.last
            return Sample(ls.t, ls.theta, ls.phi, False, ls.current, ls.tach, ls.status)
        if self.theta0:
            s = replace(s, theta=s.theta - self.theta0)
        self.last = s
        return s

    def startup_samples(self, n: int) -> list[Sample]:
        return [replace(s, theta=s.theta - self.theta0) for s in self.dev.startup_samples(n)]

    def pace(self, j: int, t0: list[float]) -> None:
        """Wait for period ``j`` of a phase before the run (engage, homing) that started at ``t0[0]`` (a device
        with a hardware clock paces itself)."""
        if not (self.lockstep or self.clocked):
            if j == 0:
                t0[0] = time.perf_counter()
            _wait(t0[0] + j * self.dt)

    def home(self, cfg: Any, inertia: float, still: bool) -> dict[str, float] | None:
        """Homing (:class:`furutalab.hw.homing.Homing`): the arm's zero moves to the centre of its end stops and
        the safety layer's limits inside them; the result, or None when the safety layer tripped."""
        from furutalab.hw.homing import Homing

        g, t0 = self.guard, [0.0]
        start = self.dev.startup_samples(1)[0]
        reach = abs(start.theta) + 2 * cfg.travel + 1.0  # homing's own travel limit applies, not the envelope
        g.set_range(reach - 0.1, reach)

        hist: list[float] = []  # the pendulum's last half second

        def settled(dev: Any) -> bool:
            hist.append(self.last.phi)
            del hist[: -max(2, int(0.5 / self.dt))]
            return not still or (len(hist) > 1 and max(hist) - min(hist) < g.cfg.still_tolerance)

        h = Homing(_Reads(self), g, cfg, dt=self.dt, inertia=inertia, pace=lambda j: self.pace(j, t0),
                   status=self.status)  # fmt: skip
        res = h.run(start, settled)
        if res is None:
            return None
        self.theta0 = res.centre
        g.set_range(res.soft_angle, res.hard_angle)
        return res.to_dict()

    def write(self, u: float, t: float) -> None:
        try:
            self.dev.write(u)
        except LINK_ERRORS as exc:
            self.guard.trip_now(f"link: writing the device failed: {exc}", t)

    def engage(self, timeout: float, interrupted: Callable[[], bool]) -> None:
        """Wait, amplifier off, until the pendulum is held near upright and still; refuse after ``timeout``."""
        c, t0 = self.guard.cfg, time.perf_counter()
        for j in range(int(round(timeout / self.dt))):
            if interrupted():
                return
            if not (self.lockstep or self.clocked):
                _wait(t0 + j * self.dt)
            s = self.read(0.0)
            if self.guard.trip is not None:
                return
            self.write(0.0, 0.0)
            if self.guard.engage_ready(s):
                return
            if self.status and j % 250 == 0:
                self.status(f"waiting: lift the pendulum to upright and hold it still (phi {s.phi:+.3f} rad)")
        raise ParameterError(
            f"start: the pendulum was not held upright and still within {timeout:g} s (within {c.engage_angle:g} rad "
            f"of upright, moving less than {c.engage_motion:g} rad over {c.engage_still_s:g} s); lift it by hand, or "
            "run with --swingup"
        )

    def period(self, k: int, late: float, skipped: int, s: Sample | None = None) -> bool:
        """One period, ``skipped`` periods after the last one run (its sample ``s`` when already read); False when
        the run tripped."""
        dt, g = self.dt, self.guard
        missed = late > 0.5 * dt
        self.misses += skipped + missed
        self.skipped += skipped
        self.longest = max(self.longest, skipped)
        self.in_row = self.in_row + skipped + missed if (skipped or missed) else 0
        tc = time.perf_counter()
        s = self.read(k * dt) if s is None else s
        self.stale += not s.fresh
        g.check(s, k * dt, self.in_row)
        if g.trip is None and missed:
            u_c, flags = self.u, FLAGS["missed"]
        elif g.trip is None:
            u_c, flags = self._command(k, s), 0
        else:
            u_c, flags = 0.0, 0
        u, f2 = g.limit(u_c, s, k * dt)
        self.write(u, k * dt)
        self.u = u
        self.row(k, s, u, u_c, flags | f2, late, time.perf_counter() - tc, missed or skipped > 0)
        return g.trip is None

    def _command(self, k: int, s: Sample) -> float:
        if self.excitation is not None:
            return float(self.excitation[min(k, self.excitation.size - 1)])
        self.y[0], self.y[1] = s.theta, s.phi
        out = self.ctrl.step(k * self.dt, self.y)
        return float(out) if np.ndim(out) == 0 else float(out[0])

    def row(self, k: int, s: Sample, u: float, u_c: float, flags: int, late: float, ct: float, missed: bool) -> None:
        self.start_err[self.k], self.compute[self.k] = late, ct
        self.k += 1
        self.k_next = k + 1
        if self.lockstep and len(self.keep) < 100000 and not flags & FLAGS["final"]:
            self.keep.append(s)
        if self.rlog:
            sig = self.ctrl.signals().values() if self.names else ()
            flags |= 0 if s.fresh else FLAGS["stale"]
            self.rlog.add((k * self.dt, u, s.theta, s.phi, u_c, s.current, flags, late * 1e6, ct * 1e6, float(missed)),
                          tuple(sig))  # fmt: skip

    def final(self) -> None:
        """After the run: the amplifier off with a zero command, one more sample read, logged as the final row."""
        t = self.k_next * self.dt
        for step in (lambda: self.dev.write(0.0), self.dev.disable):
            try:
                step()
            except Exception as exc:  # noqa: BLE001 - every step must be tried
                print(f"furutalab: warning: during shutdown: {exc}", file=sys.stderr)
        s = self.read(t)
        self.row(
            self.k_next, s, 0.0, 0.0, FLAGS["final"] | (FLAGS["tripped"] if self.guard.trip else 0), 0.0, 0.0, False
        )

    def show(self, k: int, s: Sample, u: float) -> None:
        g, show = self.guard, self.status
        assert show is not None
        show(f"t {k * self.dt:6.2f} s  theta {s.theta:+.3f}  phi {s.phi:+.3f} rad  u {u:+.3f} N m  misses "
             f"{self.misses}  stale {self.stale}  safety {'TRIP ' + g.trip if g.trip else 'ok'}")  # fmt: skip

    def loop(self, n: int) -> None:
        """Periods ``0 .. n-1`` on their deadlines. A loop that wakes more than a period late (the OS did not run
        it) runs the present period, not each overdue one: the periods between are skipped and counted as missed
        (their command held), so a stall costs its own length, not a burst of late periods after it."""
        dt = self.dt
        t0 = time.perf_counter() + (0.0 if self.lockstep else 2 * dt)
        every = max(1, int(round(0.25 / dt)))
        k = last = 0
        tick0: int | None = None
        while k < n:
            skipped = 0
            late = 0.0
            s = None
            if self.clocked:  # the card's clock: the read waits for its next sample; overflowed ones are skipped
                s = self.read(k * dt)
                now, tick = time.perf_counter(), int(self.dev.tick)
                if tick0 is None:
                    tick0, t0 = tick - k, now - k * dt
                skipped = min(max(tick - tick0 - k, 0), n - 1 - k)
                k += skipped
                late = now - (t0 + k * dt)
            elif not self.lockstep:
                _wait(t0 + k * dt)
                late = time.perf_counter() - (t0 + k * dt)
                if late >= dt:
                    skipped = min(int(late / dt), n - 1 - k)
                    k += skipped
                    late -= skipped * dt
            ok = self.period(k, late, skipped, s)
            if self.status and (k - last >= every or not ok):
                last = k
                self.show(k, self.last, self.u)
            if not ok:
                return
            k += 1


def run_loop(
    device: Any,
    controller: Any,
    *,
    duration: float,
    safety: SafetyConfig,
    log: str | Path | None = None,
    lockstep: bool = False,
    excitation: np.ndarray | None = None,
    status: Callable[[str], None] | None = None,
    meta: dict[str, float] | None = None,
    startup_samples: int = 50,
    on_start: Callable[[], None] | None = None,
    realtime: bool | None = None,
    home: Any = None,
    inertia: float | None = None,
) -> RunResult:
    """Run a controller (or an open-loop excitation) on a device at the controller's rate, safely, logged.

    Parameters
    ----------
    device : Device
        What to drive (:class:`~furutalab.hw.devices.Device`).
    controller : Controller
        Its ``dt`` is the period; stepped with ``(t, (theta, phi))``.
    duration : float
        [s].
    safety : SafetyConfig
        The safety layer's limits.
    log : str or Path, optional
        The CSV log (and ``LOG.json``, the summary).
    lockstep : bool
        No wall clock (a simulated device, a lock-step emulator): the loop does not sleep.
    excitation : ndarray, optional
        One torque per sample [N m], played open loop instead of the controller.
    status : callable, optional
        Gets a status line now and then.
    meta : dict, optional
        Extra ``# key = value`` lines for the log.
    startup_samples : int
        Samples for the start-up check.
    on_start : callable, optional
        Called once the amplifier is enabled.
    realtime : bool, optional
        Apply :func:`furutalab.hw.realtime.realtime` for the run (default: not ``lockstep``).
    home : HomingConfig, optional
        Home the arm after the device opens, before the start-up check
        (:class:`~furutalab.hw.homing.HomingConfig`): the arm's zero becomes the centre of its end stops and
        ``safety``'s arm limits are set inside them.
    inertia : float, optional
        The arm's effective inertia [kg m^2], ``J_arm + m R^2``; needed with ``home``.

    Returns
    -------
    RunResult
        The summary (why it ended, always) and the log's path.

    Raises
    ------
    ParameterError
        A refusal before the amplifier is enabled (the start-up check, a balance-only start not lifted in time,
        homing without end stops), after the device is closed; the log's summary says why.

    Examples
    --------
    >>> import furutalab as fl
    >>> from furutalab.hw.devices import SimDevice
    >>> from furutalab.hw.safety import SafetyConfig
    >>> rig = fl.Rig.preset("paper-rig")
    >>> ctrl = fl.build("lq", rig.params, rig=rig.hardware)
    >>> dev = SimDevice(rig, x0=(0.0, 0.1, 0.0, 0.0))
    >>> res = run_loop(dev, ctrl, duration=1.0, safety=SafetyConfig(rig.hardware.torque_limit), lockstep=True)
    >>> res.summary["ended"], res.summary["samples"]
    ('completed', 1001)
    """
    dt = float(controller.dt)
    n = int(round(duration / dt))
    guard = Safety(safety, dt)
    open_loop = excitation is not None
    signals = _Signals(guard).__enter__()  # first: a Ctrl-C during the warm-up, open() or start-up is a safe stop
    try:
        _warm(controller, device, open_loop)  # before the device is opened: no kernel loads while it streams
    except BaseException:
        signals.__exit__(None, None, None)
        raise
    rlog = RunLog(log, tuple(getattr(controller, "signal_names", ())), {"dt": dt, **(meta or {})}) if log else None
    run = _Run(device, controller, guard, rlog, n, lockstep, excitation, status)
    opened = engaged = False
    refused: str | None = None
    applied: dict[str, Any] = {}
    homed: dict[str, float] | None = None
    try:
        with realtime_measures(not lockstep if realtime is None else realtime) as applied:
            if rlog and applied["sched_fifo"]:
                rlog.boost(applied["sched_fifo"] - 1, applied["cpu"])
            if guard.stop_requested is None:
                device.open()
                opened = True
                run.clocked = bool(getattr(device, "clocked", False))
            mode = safety.start_mode(open_loop)
            if opened and home is not None and guard.stop_requested is None:
                homed = run.home(home, _inertia(inertia), still=mode == "rest")
            if opened and guard.trip is None:
                guard.startup(run.startup_samples(startup_samples), still=mode == "rest")
            if opened and mode == "upright" and guard.trip is None:
                run.engage(safety.engage_timeout, lambda: guard.stop_requested is not None)
            if guard.stop_requested:
                guard.trip_now(f"operator stop ({guard.stop_requested}) before the amplifier was enabled", 0.0)
            if guard.trip is None:
                controller.reset()
                device.enable()
                engaged = True
                if on_start:
                    on_start()
                run.loop(n)
    except ParameterError as exc:
        refused = f"refused: {exc}"
        raise
    except BaseException as exc:
        refused = f"error: {type(exc).__name__}: {exc}"
        raise
    finally:
        if opened:
            run.final()
            try:
                device.close()
            except Exception as exc:  # noqa: BLE001
                print(f"furutalab: warning: during shutdown: {exc}", file=sys.stderr)
        signals.__exit__(None, None, None)
        summary = {
            "samples": run.k,
            "duration_s": run.k_next * dt,
            "ended": guard.trip or refused or "completed",
            "trip": guard.trip or refused,
            "trip_time_s": guard.trip_t,
            "engaged": engaged,
            "deadline_misses": run.misses,
            "skipped_periods": run.skipped,
            "longest_skip_periods": run.longest,
            "stale_periods": run.stale,
            "longest_stale_periods": guard.longest_stale,
            "start_error_us": _stats(run.start_err[: max(run.k - 1, 0)]),
            "compute_us": _stats(run.compute[: max(run.k - 1, 0)]),
            "lockstep": lockstep,
            "realtime": applied,
            "device": getattr(device, "name", type(device).__name__),
            "controller": getattr(controller, "name", type(controller).__name__),
            "device_counters": getattr(device, "counters", lambda: {})(),
            "homing": homed,
            "clock": "none (lock-step)" if lockstep and not run.clocked else getattr(device, "clock_source", "host"),
        }
        path = None
        if rlog:
            summary["log_rows"] = rlog.rows
            summary["log_waits"] = rlog.waits
            rlog.close(summary)
            path = rlog.path
    return RunResult(summary, path, run.keep)
