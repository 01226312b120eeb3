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

__all__ = ["RigLink", "record", "quarc_file", "catch_summary", "serial_rig", "operator_hand", "confirmed",
           "Emulated", "HAND_STEPS"]  # fmt: skip

#: the hand steps: what the operator is asked to do before each run
HAND_STEPS = {
    "hang": "let the pendulum hang at rest, the arm in the middle of its range",
    "free-oscillation": "hold the arm still in the middle of its range and hold the pendulum about 0.1 rad "
    "(6 deg) from hanging; let go of the pendulum (not of the arm) when the run starts",
    "cable-return": "disconnect the motor (amplifier off), push the arm about 1.2 rad aside and hold it; "
    "let go about a second after the run starts",
    "raise": "lift the pendulum to upright and hold it still; the controller takes it when it is still",
}

#: a hand step: ``hand(step, x0, hold_s)`` (a key of :data:`HAND_STEPS`, the state to hold, how long to hold it
#: after the run starts [s])
Hand = Callable[[str, tuple[float, float, float, float], float], None]


@dataclass
class RigLink:
    """How the bring-up reaches a rig.

    Parameters
    ----------
    make : callable
        ``make()`` returns a new, unopened device (:class:`furutalab.hw.devices.Device`), one per run.
    hand : callable
        ``hand(step, x0, hold_s)``: the operator (or an emulated hand) does the hand step ``step`` of
        :data:`HAND_STEPS`, placing the rig at ``x0`` (theta, phi, theta', phi') and holding it ``hold_s`` s.
    name : str
        The device's name, as given on the command line.
    torque_limit : float
        The actuator's torque limit [N m].
    """

    make: Callable[[], Any]
    hand: Hand
    name: str
    torque_limit: float


def record(rig: RigLink, step: str, seconds: float, log: Path, *, x0: Any, hold_s: float = 0.0,
           dt: float = 1e-3, torque: np.ndarray | None = None) -> dict[str, Any]:  # fmt: skip
    """Play an open-loop torque sequence on the rig after a hand step, the safety layer on.

    Parameters
    ----------
    rig : RigLink
        The rig.
    step : str
        The hand step before the run (a key of :data:`HAND_STEPS`).
    seconds : float
        Length of the run [s] (of ``torque`` when given).
    log : path
        The run's CSV log (:class:`furutalab.hw.log.RunLog`).
    x0 : sequence of 4 floats
        Where the hand places the rig [rad, rad/s].
    hold_s : float
        How long the hand holds it after the run starts [s].
    dt : float
        Sample time [s].
    torque : array, optional
        The torque sequence [N m], one per sample; default zeros.

    Returns
    -------
    dict
        ``summary``: the loop's summary; ``columns``: the log's columns
        (:func:`~furutalab.hw.plot.read_log_columns`).
    """
    from furutalab.control.controllers import playback
    from furutalab.hw.loop import run_loop
    from furutalab.hw.plot import read_log_columns
    from furutalab.hw.safety import SafetyConfig

    u = np.zeros(int(round(seconds / dt))) if torque is None else np.asarray(torque, float)
    rig.hand(step, tuple(x0), hold_s)
    ctrl = playback(u, dt=dt, name=f"bringup-{step}")
    res = run_loop(rig.make(), ctrl, duration=u.size * dt, safety=SafetyConfig(rig.torque_limit, start="rest"),
                   log=log, excitation=u)  # fmt: skip
    return {"summary": res.summary, "columns": read_log_columns(log)}


def quarc_file(path: Path, t: np.ndarray, angle: np.ndarray, dt: float) -> Path:
    """Write a recorded angle as a two-column QUARC CSV (header ``"Time","data"``, six significant digits, rad).

    Parameters
    ----------
    path : path
        The file to write (atomically).
    t, angle : array
        The log's sample times [s] and the angle [rad].
    dt : float
        The file's sample time [s]. At each time of its grid the first sample at or after it is taken, so a period
        the loop skipped (a deadline miss, counted in its summary) takes the next sample's reading.

    Returns
    -------
    Path
        ``path``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = quarc_file(pathlib.Path(tempfile.mkdtemp()) / "a.csv", np.arange(5) * 1e-3, np.arange(5.0), 2e-3)
    >>> p.read_text().splitlines()
    ['"Time","data"', '0,0', '0.002,2', '0.004,4']
    """
    tt = np.asarray(t) - t[0]
    grid = np.arange(0.0, tt[-1] + 1e-9, dt)
    a = np.asarray(angle)[np.clip(np.searchsorted(tt, grid - 1e-7), 0, tt.size - 1)]
    rows = "\n".join(f"{x:.6g},{y:.6g}" for x, y in zip(grid, a, strict=True))
    return atomic_write_text(path, '"Time","data"\n' + rows + "\n")


def catch_summary(t: np.ndarray, phi: np.ndarray, band: float = 0.3) -> dict[str, float]:
    """When a run caught the pendulum and how long it then held it.

    Parameters
    ----------
    t, phi : array
        Sample times [s] and pendulum angle [rad, 0 upright].
    band : float
        The pendulum is up within this of upright [rad].

    Returns
    -------
    dict
        ``catch_time_s``: the first sample from which it stays up to the end of the run, from the run's start
        [s] (NaN when it does not end up); ``held_s``: from there to the end [s].

    Examples
    --------
    >>> t = np.arange(6.0)
    >>> catch_summary(t, np.array([3.1, 1.0, 0.1, 0.0, -0.1, 0.05]))
    {'catch_time_s': 2.0, 'held_s': 3.0}
    """
    from furutalab.sim.metrics import wrap_angle

    up = np.abs(wrap_angle(np.asarray(phi, float))) < band
    if up.size == 0 or not up[-1]:
        return {"catch_time_s": math.nan, "held_s": 0.0}
    i = up.size - int(np.argmax(~up[::-1])) if not up.all() else 0
    return {"catch_time_s": float(t[i] - t[0]), "held_s": float(t[-1] - t[i])}


def serial_rig(port: str, base: Any, *, counts: tuple[int, int], signs: tuple[int, int], hand: Hand,
               baud: int = 1_000_000) -> RigLink:  # fmt: skip
    """A serial rig (:class:`furutalab.hw.serial_rig.SerialDevice`) whose datasheet preset is ``base``.

    Parameters
    ----------
    port : str
        The serial port (or an emulator's pty).
    base : Rig
        The datasheet preset: its torque constant and limit.
    counts, signs : (int, int)
        Encoder counts per revolution and directions (arm, pendulum).
    hand : callable
        The hand steps (:func:`operator_hand`, or an emulator's).
    baud : int
        Baud rate.

    Returns
    -------
    RigLink
        The rig's link.
    """
    from furutalab.hw.serial_rig import SerialDevice

    hw = base.hardware

    def make() -> Any:
        return SerialDevice(port, k_t=hw.K_t, torque_limit=hw.torque_limit, counts=counts, signs=signs, baud=baud)

    return RigLink(make, hand, f"serial:{port}", hw.torque_limit)


def operator_hand(ask: Callable[[str], object] = input) -> Hand:
    """Hand steps asked of the operator: each step's instruction of :data:`HAND_STEPS`, then Enter.

    Parameters
    ----------
    ask : callable
        Shows the instruction and waits (default :func:`input`).

    Returns
    -------
    callable
        The :data:`Hand`.

    Examples
    --------
    >>> asked = []
    >>> operator_hand(asked.append)("raise", (0.0, 0.0, 0.0, 0.0), 0.0)
    >>> asked[0].startswith("hand step: lift the pendulum to upright") and asked[0].endswith("press Enter when ready")
    True
    """

    def hand(step: str, x0: tuple[float, float, float, float], hold_s: float) -> None:
        ask(f"hand step: {HAND_STEPS[step]}; press Enter when ready")

    return hand


def confirmed(rig: RigLink, ask: Hand) -> RigLink:
    """``rig`` with each hand step first confirmed by the operator (``ask``, e.g. :func:`operator_hand`).

    Parameters
    ----------
    rig : RigLink
        The rig (e.g. an emulated one, whose hand does the steps).
    ask : callable
        The operator's confirmation, a :data:`Hand`.

    Returns
    -------
    RigLink
        The same rig, its hand asking first.
    """

    def hand(step: str, x0: tuple[float, float, float, float], hold_s: float) -> None:
        ask(step, x0, hold_s)
        rig.hand(step, x0, hold_s)

    return RigLink(rig.make, hand, rig.name, rig.torque_limit)


class Emulated:
    """An emulated unknown rig on a pseudo-terminal, its firmware in a forked process.

    ``with Emulated(seed, preset) as rig:`` gives the :class:`RigLink` of its port (a serial rig on the preset's
    datasheet) and its emulated hand. The rig is :func:`furutalab.hw.unknown_rig.draw_rig` of the seed; the drawn
    values stay with the emulator, the bring-up sees only the port.

    Parameters
    ----------
    seed : int
        The draw's seed.
    preset : str
        The preset it is drawn around.
    """

    def __init__(self, seed: int, preset: str) -> None:
        self.seed, self.preset = int(seed), preset

    def __enter__(self) -> RigLink:
        from furutalab.hw.unknown_rig import UnknownRigEmulator, draw_rig
        from furutalab.plant.rig import Rig

        base = Rig.preset(self.preset)
        self._emu = UnknownRigEmulator(draw_rig(self.seed, self.preset), lockstep=False, process=True).start()
        enc = base.hardware.encoder_counts
        counts = enc if isinstance(enc, tuple) else (4096, 4096)
        rig = serial_rig(self._emu.port, base, counts=counts, signs=(1, 1), hand=self._emu.hand)
        return RigLink(rig.make, rig.hand, f"emulated:{self.seed}:{self.preset}", rig.torque_limit)

    def __exit__(self, *exc: Any) -> None:
        self._emu.stop()
