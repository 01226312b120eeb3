"""The open-hardware serial rig as a device: pyserial, the framed protocol of :mod:`furutalab.hw.protocol`
(docs/hardware.md, "The serial rig").

:meth:`SerialDevice.open` starts a session (a HELLO with a fresh session id, answered by a sample of that
session), then zeroes the encoders (a ZERO, confirmed by the sample that echoes its sequence number).
:meth:`SerialDevice.read` never waits by default: it drains what the port holds and returns the newest valid
sample, or the last one marked stale. From each sample it also derives the host-side fault bits of
:data:`furutalab.hw.devices.STATUS`: the command echo lagging, the amplifier not enabled although an enabling
command was acknowledged, a sample from another session.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

from furutalab.hw import protocol as pr
from furutalab.hw.devices import STATUS, DeviceError, Sample

__all__ = ["SerialDevice", "HANDSHAKE_S", "STARTUP_WAIT_S", "ECHO_LAG"]

#: how long open() waits for the firmware to answer the handshake [s]
HANDSHAKE_S = 2.0
#: how long each start-up sample may take to arrive [s]: the start-up check is not on the clock, so a host that is
#: briefly busy (or a slow USB link) does not look like a dead encoder; a silent rig still fails it
STARTUP_WAIT_S = 0.1
#: a sample whose echoed command sequence number is more than this many commands behind the last one sent lags
ECHO_LAG = 20


def _serial() -> Any:
    try:
        import serial
    except ImportError:
        raise DeviceError("the serial rig needs pyserial: pip install 'furutalab[hw]'") from None
    return serial


def _behind(a: int, b: int) -> int:
    """How many sequence numbers ``b`` is behind ``a`` (modulo 2^16, as a signed distance)."""
    d = (a - b) & 0xFFFF
    return d - 0x10000 if d >= 0x8000 else d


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
    baud : int
        The port's baud rate (a USB CDC port ignores it).
    timeout : float
        How long :meth:`read` may wait for a fresh sample [s]; 0 (the default, for real time): never, the newest
        sample already received is used. A lock-step test against the emulator waits.
    session : int or None
        The session id (1..65535) to start; None: a random one.
    name : str, optional
        The device's name (default ``serial:PORT``).

    Examples
    --------
    A run's first steps against the firmware emulator:

    >>> import furutalab as fl
    >>> from furutalab.hw.emulator import RigEmulator
    >>> rig = fl.Rig.preset("paper-rig")
    >>> with RigEmulator(rig) as emu:
    ...     dev = SerialDevice(emu.port, k_t=rig.hardware.K_t, torque_limit=1.0, timeout=0.05)
    ...     dev.open()  # HELLO, then ZERO
    ...     ok = all(s.fresh for s in dev.startup_samples(3))
    ...     dev.close()
    >>> ok, dev.counters()["crc_errors"]
    (True, 0)
    """

    def __init__(
        self, port: str, *, k_t: float, torque_limit: float, counts: tuple[int, int] = (4096, 4096),
        signs: tuple[int, int] = (1, 1), baud: int = 1_000_000, timeout: float = 0.0, name: str | None = None,
        session: int | None = None,
    ) -> None:  # fmt: skip
        self.port, self.k_t, self.torque_limit = port, float(k_t), float(torque_limit)
        self.counts, self.signs, self.baud, self.timeout = counts, signs, baud, timeout
        self.name = name or f"serial:{port}"
        self.session = session if session is not None else 1 + int.from_bytes(os.urandom(2), "little") % 0xFFFF
        self.parser = pr.Parser()
        self._seq = 0
        self._sent = -1  # sequence number of the last frame sent
        self._enabled = False
        self._enable_seq: int | None = None  # the first command sent with the amplifier enabled
        self._last: Sample | None = None
        self.stale = 0
        self._echo, self._session_ok = -1, False
        self._ser: Any = None

    def open(self) -> None:
        """Open the port and start a session: HELLO, then ZERO (each confirmed by the firmware's samples).

        Raises
        ------
        DeviceError
            The port cannot be opened, or the firmware does not answer within :data:`HANDSHAKE_S`.
        """
        serial = _serial()
        try:
            self._ser = serial.Serial(self.port, self.baud, timeout=0)
        except (serial.SerialException, OSError) as exc:
            raise DeviceError(f"cannot open the serial rig on {self.port!r}: {exc}") from None
        try:
            self._handshake()
        except BaseException:
            self.close()
            raise

    def _handshake(self) -> None:
        """HELLO until a sample of our session comes back, then ZERO until a sample echoes it (each frame sent
        again every 50 ms; a repeated HELLO of the same session is ignored by the firmware)."""
        self.parser = pr.Parser()
        self._seq = 0
        end = time.perf_counter() + HANDSHAKE_S
        for kind, payload in ((pr.HELLO, pr.hello_payload(self.session)), (pr.ZERO, b"")):
            first: int | None = None
            while not self._answered(kind, first):
                if time.perf_counter() > end:
                    raise DeviceError(f"the serial rig on {self.port!r} does not answer the handshake (no sample of "
                                      f"session {self.session} within {HANDSHAKE_S:g} s)")  # fmt: skip
                self._send(kind, payload)
                first = self._sent if first is None else first
                t_again = time.perf_counter() + 0.05
                while time.perf_counter() < t_again and not self._answered(kind, first):
                    self._fresh(0.01)

    def _answered(self, kind: int, first: int | None) -> bool:
        if first is None or not self._session_ok:
            return False
        return kind == pr.HELLO or _behind(self._echo, first) >= 0

    def _send(self, kind: int, payload: bytes) -> None:
        self._ser.write(pr.encode(kind, self._seq, payload))
        self._sent = self._seq
        self._seq = (self._seq + 1) & 0xFFFF

    def _sample(self, fr: pr.Frame) -> Sample:
        t_us, arm, pen, ma, status, echo, session = pr.parse_sample(fr.payload)
        self._echo, self._session_ok = echo, session == self.session
        th = self.signs[0] * arm * (2 * np.pi / self.counts[0])
        ph = np.pi + self.signs[1] * pen * (2 * np.pi / self.counts[1])
        if not self._session_ok:
            status |= STATUS["session"]
        elif _behind(self._sent, echo) > ECHO_LAG:
            status |= STATUS["echo_lag"]
        elif (self._enabled and self._enable_seq is not None and _behind(echo, self._enable_seq) >= 0
              and not status & STATUS["enabled"]):  # fmt: skip
            status |= STATUS["not_enabled"]
        return Sample(t_us * 1e-6, float(th), float(ph), True, ma * 1e-3, float("nan"), int(status))

    def read(self) -> Sample:
        """The newest valid sample received (waiting up to ``timeout``), else the last one marked stale.

        Returns
        -------
        Sample
            With the host-side status bits (echo lag, not enabled, session) added.

        Raises
        ------
        DeviceError
            The link is closed or fails.
        """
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
        """The newest valid sample received (older queued ones are skipped), waiting up to ``timeout`` s for one.
        Raises :class:`DeviceError` when the link is closed or fails."""
        if self._ser is None:
            raise DeviceError(f"the serial rig on {self.port!r} is closed")
        end = time.perf_counter() + timeout
        newest: Sample | None = None
        while True:
            try:
                waiting = self._ser.in_waiting
                data = self._ser.read(waiting) if waiting else b""
            except OSError as exc:  # pyserial's SerialException included
                raise DeviceError(f"the serial link on {self.port!r} failed: {exc}") from None
            for fr in self.parser.feed(data):
                if fr.kind == pr.SAMPLE:
                    newest = self._sample(fr)
            if newest is not None or time.perf_counter() >= end:
                break
            time.sleep(5e-5)
        if newest is not None:
            self._last = newest
        return newest

    def write(self, u: float) -> None:
        """Send a COMMAND: ``u`` as a current [mA] with the amplifier enabled, or mode off while disabled.

        Parameters
        ----------
        u : float
            The torque [N m], clipped to ``torque_limit``.

        Raises
        ------
        DeviceError
            The link fails.
        """
        ma = int(round(float(np.clip(u, -self.torque_limit, self.torque_limit)) / self.k_t * 1000))
        mode = pr.MODES["current"] if self._enabled else pr.MODES["off"]
        try:
            self._send(pr.COMMAND, pr.command_payload(mode, ma if self._enabled else 0, self._enabled))
        except OSError as exc:
            raise DeviceError(f"the serial link on {self.port!r} failed: {exc}") from None
        if self._enabled and self._enable_seq is None:
            self._enable_seq = self._sent

    def startup_samples(self, n: int) -> list[Sample]:
        """``n`` samples for the start-up check, each awaited for up to :data:`STARTUP_WAIT_S`.

        Not the real-time :attr:`timeout`: a sample that does not come is returned stale, and the check then
        refuses the run.

        Parameters
        ----------
        n : int
            How many.

        Returns
        -------
        list of Sample
            The samples (a zero command sent after each).
        """
        out = []
        for _ in range(n):
            out.append(self._read(max(self.timeout, STARTUP_WAIT_S)))
            self.write(0.0)
        return out

    def enable(self) -> None:
        """Enable the amplifier from the next command on."""
        self._enabled = True

    def disable(self) -> None:
        """Send a zero command with the amplifier off."""
        self._enabled = False
        self._enable_seq = None
        if self._ser is not None:
            self.write(0.0)

    def close(self) -> None:
        """Close the port."""
        if self._ser is not None:
            try:
                self._ser.close()
            finally:
                self._ser = None

    def counters(self) -> dict[str, int]:
        """The link's counters.

        Returns
        -------
        dict
            The parser's (:meth:`furutalab.hw.protocol.Parser.counters`) and ``stale_reads``.
        """
        return {**self.parser.counters(), "stale_reads": self.stale}
