"""The fixed-rate loop that runs a controller on a device (docs/hardware.md, "The loop").

Period ``k`` starts at the absolute deadline ``t0 + k dt`` on the monotonic clock: the loop sleeps until shortly
before it, then spins. It reads the device, runs the safety checks, steps the controller (the same compiled
object that ``simulate()`` runs; its sensor filter included), limits the command and writes it. It measures each
period's start error and compute time. A period that starts more than half a period late is a deadline miss:
the last command is held for it, it is counted, and ``max_misses`` misses in a row trip the loop watchdog. In
lock-step mode (a simulated device with no wall clock) the loop does not sleep.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from furutalab.hw.devices import Sample
from furutalab.hw.log import RunLog
from furutalab.hw.safety import FLAGS, Safety, SafetyConfig

__all__ = ["RunResult", "run_loop", "SPIN_S"]

#: the last stretch before a deadline is spun, not slept [s]
SPIN_S = 0.3e-3


@dataclass
class RunResult:
    """What a run did: its summary (as written to the summary JSON) and the log's path."""

    summary: dict[str, Any]
    log: Path | None = None
    samples: list[Sample] = field(default_factory=list)

    @property
    def trip(self) -> str | None:
        return self.summary.get("trip")


def _wait(deadline: float) -> None:
    now = time.perf_counter()
    if deadline - now > SPIN_S:
        time.sleep(deadline - now - SPIN_S)
    while time.perf_counter() < deadline:
        pass


def _stats(a: list[float]) -> dict[str, float]:
    if not a:
        return {"p50": float("nan"), "p99": float("nan"), "max": float("nan")}
    v = np.abs(np.asarray(a)) * 1e6
    return {"p50": float(np.percentile(v, 50)), "p99": float(np.percentile(v, 99)), "max": float(np.max(v))}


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
) -> RunResult:
    """Run ``controller`` (or an open-loop ``excitation``, one torque per sample) on ``device`` for
    ``duration`` s at the controller's rate under ``safety``; log every sample to ``log``."""
    dt = float(controller.dt)
    n = int(round(duration / dt))
    guard = Safety(safety, dt)
    names = tuple(getattr(controller, "signal_names", ()))
    rlog = RunLog(log, names, {"dt": dt, **(meta or {})}) if log else None
    start_err: list[float] = []
    compute: list[float] = []
    misses = in_row = 0
    k = 0
    u = 0.0
    keep: list[Sample] = []
    y = np.zeros(2)
    signals = _Signals(guard).__enter__()  # first: a Ctrl-C during open() or start-up is a safe stop too
    opened = False
    try:
        device.open()
        opened = True
        first = device.startup_samples(startup_samples)
        guard.startup(first)
        if excitation is None:  # load the compiled controller now, not in the first period
            controller.step(0.0, np.array([first[-1].theta, first[-1].phi]))
        controller.reset()
        device.enable()
        if on_start:
            on_start()
        t0 = time.perf_counter() + (0.0 if lockstep else 2 * dt)
        last_status = -1.0
        for k in range(n):
            deadline = t0 + k * dt
            if not lockstep:
                _wait(deadline)
            late = 0.0 if lockstep else time.perf_counter() - deadline
            missed = late > 0.5 * dt
            misses += missed
            in_row = in_row + 1 if missed else 0
            tc = time.perf_counter()
            s = device.read()
            guard.check(s, k * dt, in_row)
            if guard.trip is not None:
                break
            if missed:
                u_c, flags = u, FLAGS["missed"]
            else:
                if excitation is not None:
                    u_c = float(excitation[min(k, excitation.size - 1)])
                else:
                    y[0], y[1] = s.theta, s.phi
                    out = controller.step(k * dt, y)
                    u_c = float(out) if np.ndim(out) == 0 else float(out[0])
                flags = 0
            u, f2 = guard.limit(u_c, s, k * dt)
            device.write(u)
            ct = time.perf_counter() - tc
            start_err.append(late)
            compute.append(ct)
            if lockstep and len(keep) < 100000:
                keep.append(s)
            if rlog:
                sig = controller.signals().values() if names else ()
                rlog.add(
                    (k * dt, u, s.theta, s.phi, u_c, s.current, flags | f2 | (0 if s.fresh else FLAGS["stale"]),
                     late * 1e6, ct * 1e6, float(missed)),
                    tuple(sig),
                )  # fmt: skip
            if status and k * dt - last_status >= 0.25:
                last_status = k * dt
                status(
                    f"t {k * dt:6.2f} s  theta {s.theta:+.3f}  phi {s.phi:+.3f} rad  u {u:+.3f} N m  "
                    f"misses {misses}  safety {'TRIP ' + guard.trip if guard.trip else 'ok'}"
                )
    finally:
        if opened:
            _shutdown(device)
        signals.__exit__(None, None, None)
        summary = {
            "samples": k + 1 if n else 0,
            "duration_s": (k + 1) * dt if n else 0.0,
            "trip": guard.trip,
            "trip_time_s": guard.trip_t,
            "deadline_misses": misses,
            "start_error_us": _stats(start_err),
            "compute_us": _stats(compute),
            "lockstep": lockstep,
            "device": getattr(device, "name", type(device).__name__),
            "controller": getattr(controller, "name", type(controller).__name__),
            "device_counters": getattr(device, "counters", lambda: {})(),
        }
        path = None
        if rlog:
            rlog.close(summary)
            path = rlog.path
    return RunResult(summary, path, keep)


def _shutdown(device: Any) -> None:
    """Command zero, disable the amplifier and close, whatever happens."""
    for step in (lambda: device.write(0.0), device.disable, device.close):
        try:
            step()
        except Exception as exc:  # noqa: BLE001 - every step must be tried
            print(f"furutalab: warning: during shutdown: {exc}", file=sys.stderr)
