"""The bring-up's device runs (docs/bringup.md): every experiment and every run goes through the real-time loop
(:func:`furutalab.hw.loop.run_loop`) with the safety layer on, and each hand step is asked of the operator (or of
an emulated rig's hand) before the device is opened.

:func:`record` plays an open-loop torque sequence (zeros: a free oscillation or a cable return) and returns the
log; :func:`quarc_file` writes the recorded channel as the QUARC recording the identification reads
(:mod:`furutalab.ident.quarc`); :func:`catch_summary` measures when a swing-up caught and how long it held.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from furutalab._io import atomic_write_text

__all__ = ["Rig2Device", "record", "quarc_file", "catch_summary", "wrap", "HAND_STEPS"]

#: the hand steps: what the operator is asked to do before each run
HAND_STEPS = {
    "hang": "let the pendulum hang at rest, the arm in the middle of its range",
    "free-oscillation": "hold the arm still in the middle of its range and hold the pendulum about 0.1 rad "
    "(6 deg) from hanging; let go of the pendulum (not of the arm) when the run starts",
    "cable-return": "disconnect the motor (amplifier off), push the arm about 1.2 rad aside and hold it; "
    "let go about a second after the run starts",
    "raise": "lift the pendulum to upright and hold it still; the controller takes it when it is still",
}

Hand = Callable[[str, tuple[float, float, float, float], float], None]


@dataclass
class Rig2Device:
    """How to reach the rig: ``open()`` returns a fresh device (one per run), ``hand(step, x0, hold_s)`` has the
    operator (or the emulated hand) do a hand step of :data:`HAND_STEPS`."""

    make: Callable[[], Any]
    hand: Hand
    name: str
    torque_limit: float


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles wrapped into [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def record(rig: Rig2Device, step: str, seconds: float, log: Path, *, x0: Any, hold_s: float = 0.0,
           dt: float = 1e-3, torque: np.ndarray | None = None) -> dict[str, Any]:  # fmt: skip
    """Run an open-loop torque sequence (default: zeros) for ``seconds`` after the hand step ``step``; returns
    the run's summary and the log's columns."""
    from furutalab.control.controllers import playback
    from furutalab.hw.loop import run_loop
    from furutalab.hw.plot import read_log_columns
    from furutalab.hw.safety import SafetyConfig

    n = int(round(seconds / dt))
    u = np.zeros(n) if torque is None else np.asarray(torque, float)
    rig.hand(step, tuple(x0), hold_s)
    ctrl = playback(u, dt=dt, name=f"bringup-{step}")
    res = run_loop(rig.make(), ctrl, duration=u.size * dt, safety=SafetyConfig(rig.torque_limit, start="rest"),
                   log=log, excitation=u)  # fmt: skip
    return {"summary": res.summary, "columns": read_log_columns(log)}


def quarc_file(path: Path, t: np.ndarray, angle: np.ndarray, dt: float) -> Path:
    """Write ``(t, angle)`` sampled every ``dt`` s as a two-column QUARC CSV (header ``"Time","data"``, six
    significant digits, radians): at each time of the grid, the first sample at or after it (a period the loop
    skipped, counted as a deadline miss in its summary, takes the next sample's reading)."""
    tt = np.asarray(t) - t[0]
    grid = np.arange(0.0, tt[-1] + 1e-9, dt)
    a = np.asarray(angle)[np.clip(np.searchsorted(tt, grid - 1e-7), 0, tt.size - 1)]
    rows = "\n".join(f"{x:.6g},{y:.6g}" for x, y in zip(grid, a, strict=True))
    return atomic_write_text(path, '"Time","data"\n' + rows + "\n")


def catch_summary(t: np.ndarray, phi: np.ndarray, band: float = 0.3) -> dict[str, float]:
    """When the pendulum was caught (the first sample from which it stays within ``band`` rad of upright to the
    end of the run) and how long it was then held [s]; NaN when it was not."""
    up = np.abs(wrap(phi)) < band
    if up.size == 0 or not up[-1]:
        return {"catch_time_s": math.nan, "held_s": 0.0}
    i = up.size - int(np.argmax(~up[::-1])) if not up.all() else 0
    return {"catch_time_s": float(t[i] - t[0]), "held_s": float(t[-1] - t[i])}


def serial_rig(port: str, base: Any, *, counts: tuple[int, int], signs: tuple[int, int], baud: int = 1_000_000,
               hand: Hand) -> Rig2Device:  # fmt: skip
    """A serial rig on ``port`` whose datasheet preset is ``base`` (its torque constant and limit)."""
    from furutalab.hw.serial_rig import SerialDevice

    hw = base.hardware

    def make() -> Any:
        return SerialDevice(port, k_t=hw.K_t, torque_limit=hw.torque_limit, counts=counts, signs=signs, baud=baud)

    return Rig2Device(make, hand, f"serial:{port}", hw.torque_limit)


def operator_hand(ask: Callable[[str], object] = input) -> Hand:
    """A hand step asked of the operator: the instruction of :data:`HAND_STEPS`, then Enter."""

    def hand(step: str, x0: tuple[float, float, float, float], hold_s: float) -> None:
        ask(f"hand step: {HAND_STEPS[step]}; press Enter when ready ")

    return hand


class Emulated:
    """An emulated unknown rig (:func:`furutalab.hw.unknown_rig.draw_rig`) on a pseudo-terminal, its firmware in
    a forked process: ``with Emulated(seed, preset) as rig:`` gives the :class:`Rig2Device` of its port and its
    emulated hand. The drawn truth stays in the emulator; the bring-up sees only the port."""

    def __init__(self, seed: int, preset: str) -> None:
        self.seed, self.preset = int(seed), preset

    def __enter__(self) -> Rig2Device:
        from furutalab.hw.unknown_rig import UnknownRigEmulator, draw_rig
        from furutalab.plant.rig import Rig

        base = Rig.preset(self.preset)
        self._emu = UnknownRigEmulator(draw_rig(self.seed, self.preset), lockstep=False, process=True).start()
        enc = base.hardware.encoder_counts
        counts = enc if isinstance(enc, tuple) else (4096, 4096)
        rig = serial_rig(self._emu.port, base, counts=counts, signs=(1, 1), hand=self._emu.hand)
        return Rig2Device(rig.make, rig.hand, f"emulated:{self.seed}:{self.preset}", rig.torque_limit)

    def __exit__(self, *exc: Any) -> None:
        self._emu.stop()
