"""The open-hardware serial rig as a device: pyserial, the framed protocol of :mod:`furutalab.hw.protocol`
(docs/hardware.md, "The serial rig")."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from furutalab.hw import protocol as pr
from furutalab.hw.devices import DeviceError, Sample

__all__ = ["SerialDevice", "HANDSHAKE_S", "STARTUP_WAIT_S"]

#: how long open() waits for the firmware's first sample [s]
HANDSHAKE_S = 1.0
#: how long each start-up sample may take to arrive [s]: the start-up check is not on the clock, so a host that is
#: briefly busy (or a slow USB link) does not look like a dead encoder; a silent rig still fails it
STARTUP_WAIT_S = 0.1


def _serial() -> Any:
    try:
        import serial
    except ImportError:
        raise DeviceError("the serial rig needs pyserial: pip install 'furutalab[hw]'") from None
    return serial


class SerialDevice:
    """A rig with two quadrature encoders and a current-mode driver behind a microcontroller on a serial port.

    Parameters
    ----------
    port : str
        The serial device (``/dev/ttyACM0``, ``COM3``) or a pty path of the emulator.
    k_t : float
        The driver's torque constant [N m/A]: a torque command ``u`` is sent as ``u / k_t`` in mA.
    torque_limit : float
        [N m].
    counts : (int, int)
        Counts per revolution of the arm and pendulum encoders.
    signs : (int, int)
        +1 or -1: the direction of each encoder's counts relative to furutalab's theta and phi.
    timeout : float
        How long :meth:`read` waits for a fresh sample [s] before returning a stale one.
    """

    def __init__(
        self, port: str, *, k_t: float, torque_limit: float, counts: tuple[int, int] = (4096, 4096),
        signs: tuple[int, int] = (1, 1), baud: int = 1_000_000, timeout: float = 0.05, name: str | None = None,
    ) -> None:  # fmt: skip
        self.port, self.k_t, self.torque_limit = port, float(k_t), float(torque_limit)
        self.counts, self.signs, self.baud, self.timeout = counts, signs, baud, timeout
        self.name = name or f"serial:{port}"
        self.parser = pr.Parser()
        self._seq = 0
        self._enabled = False
        self._last: Sample | None = None
        self.stale = 0
        self._ser: Any = None

    def open(self) -> None:
        serial = _serial()
        try:
            self._ser = serial.Serial(self.port, self.baud, timeout=0)
        except (serial.SerialException, OSError) as exc:
            raise DeviceError(f"cannot open the serial rig on {self.port!r}: {exc}") from None
        # handshake: ZERO (calibrate, and answer with a sample) until the firmware answers
        end = time.perf_counter() + HANDSHAKE_S
        while time.perf_counter() < end:
            self._send(pr.ZERO, b"")
            if self._fresh(self.timeout) is not None:
                return
        self.close()
        raise DeviceError(f"the serial rig on {self.port!r} does not answer (no sample within {HANDSHAKE_S:g} s)")

    def _send(self, kind: int, payload: bytes) -> None:
        self._ser.write(pr.encode(kind, self._seq, payload))
        self._seq = (self._seq + 1) & 0xFFFF

    def _sample(self, fr: pr.Frame) -> Sample:
        t_us, arm, pen, ma, status, _ = pr.parse_sample(fr.payload)
        th = self.signs[0] * arm * (2 * np.pi / self.counts[0])
        ph = np.pi + self.signs[1] * pen * (2 * np.pi / self.counts[1])
        return Sample(t_us * 1e-6, float(th), float(ph), True, ma * 1e-3, float("nan"), int(status))

    def read(self) -> Sample:
        return self._read(self.timeout)

    def _read(self, timeout: float) -> Sample:
        """The newest sample within ``timeout`` s, else the last one marked stale (and counted)."""
        newest = self._fresh(timeout)
        if newest is None:
            self.stale += 1
            last = self._last or Sample(0.0, 0.0, np.pi, False)
            return Sample(last.t, last.theta, last.phi, False, last.current, last.tach, last.status)
        return newest

    def _fresh(self, timeout: float) -> Sample | None:
        """The newest valid sample that arrives within ``timeout`` s (older queued ones are skipped)."""
        end = time.perf_counter() + timeout
        newest: Sample | None = None
        while True:
            data = self._ser.read(self._ser.in_waiting or 1)
            for fr in self.parser.feed(data):
                if fr.kind == pr.SAMPLE:
                    newest = self._sample(fr)
            if newest is not None and not self._ser.in_waiting:
                break
            if time.perf_counter() > end:
                break
            if not data:
                time.sleep(5e-5)
        if newest is not None:
            self._last = newest
        return newest

    def write(self, u: float) -> None:
        ma = int(round(float(np.clip(u, -self.torque_limit, self.torque_limit)) / self.k_t * 1000))
        mode = pr.MODES["current"] if self._enabled else pr.MODES["off"]
        self._send(pr.COMMAND, pr.command_payload(mode, ma if self._enabled else 0, self._enabled))

    def startup_samples(self, n: int) -> list[Sample]:
        """``n`` samples for the start-up check, each awaited for up to :data:`STARTUP_WAIT_S` (not the real-time
        :attr:`timeout`); a sample that does not come is returned stale, and the check then refuses the run."""
        out = []
        for _ in range(n):
            out.append(self._read(max(self.timeout, STARTUP_WAIT_S)))
            self.write(0.0)
        return out

    def enable(self) -> None:
        self._enabled = True

    def disable(self) -> None:
        self._enabled = False
        if self._ser is not None:
            self.write(0.0)

    def close(self) -> None:
        if self._ser is not None:
            self._ser.close()
            self._ser = None

    def counters(self) -> dict[str, int]:
        return {**self.parser.counters(), "stale_reads": self.stale}
