"""A firmware emulator: the serial rig's firmware, speaking the real protocol over a pseudo-terminal pair, with a
simulated rig behind it (docs/hardware.md, "Testing without hardware"). It does what
``firmware/furuta_rig/furuta_rig.ino`` does: every period it reads the encoders (here: the simulated rig's angles,
rounded to counts, from where they were at power-up or the last ZERO), sends a
:data:`~furutalab.hw.protocol.SAMPLE`, and applies the newest valid :data:`~furutalab.hw.protocol.COMMAND`. Frames
count only inside a session: a :data:`~furutalab.hw.protocol.HELLO` with a new session id starts one (whatever its
sequence number: the host may number from 0 again on a rig that stayed powered), disables the amplifier and is
answered at once; after it, a frame whose sequence number is not newer than the last one applied is never applied (a
duplicate included), and with no valid command for ``watchdog_s`` the amplifier is disabled and the watchdog bit
set. It stays powered across host sessions: one emulator serves consecutive runs. ``lockstep=True`` advances the rig
one period per command received (deterministic, for tests); otherwise it runs on its own 1 kHz clock. An emulated
hand stands in for the operator: at each HELLO it lets the pendulum hang at rest (for the host's ZERO), after the
ZERO it lifts it to ``x0`` and holds it there until the host enables the amplifier (as
:class:`~furutalab.hw.devices.SimDevice` does), so a pendulum started near upright engages a balance-only start.
:class:`Faults` injects what a real link does.
"""

from __future__ import annotations

import contextlib
import os
import struct
import threading
import time
import tty
from dataclasses import dataclass
from typing import Any

import numpy as np

from furutalab.hw import protocol as pr

__all__ = ["Faults", "RigEmulator"]


@dataclass
class Faults:
    """Faults on the emulator's side of the link.

    Parameters
    ----------
    corrupt_every, drop_every, insert_every, duplicate_every : int
        Every N-th sample frame (0: never): flip a byte (its CRC then fails), drop a byte, insert a junk byte
        before it, send it twice (the second is out of order).
    stop_after : int, optional
        Stop answering after this many samples.
    latency_s : float
        Delay each sample by this long [s].
    status_after : (int, int), optional
        ``(n, bits)``: from the n-th sample on, set these status bits.
    refuse_enable_after : int, optional
        From this many samples on, commands no longer enable the amplifier.
    freeze_echo_after : int, optional
        From this many samples on, the echoed command sequence number stops advancing.
    close_after : int, optional
        Close the link (the pty) after this many samples.
    """

    corrupt_every: int = 0  # flip a byte of the frame (its CRC then fails)
    drop_every: int = 0  # drop a byte of the frame
    insert_every: int = 0  # insert a junk byte before the frame
    duplicate_every: int = 0  # send a frame twice (the second is out of order)
    stop_after: int | None = None  # stop answering after this many samples
    latency_s: float = 0.0
    status_after: tuple[int, int] | None = None  # (n, bits): from the n-th sample on, set these status bits
    refuse_enable_after: int | None = None  # from this many samples on, commands no longer enable the amplifier
    freeze_echo_after: int | None = None  # from this many samples on, the echoed command sequence stops advancing
    close_after: int | None = None  # close the link (the pty) after this many samples


class RigEmulator:
    """The emulated serial rig on a pty; :attr:`port` is the path the host opens.

    Parameters
    ----------
    rig : Rig
        The simulated rig behind the firmware (its encoders exact, no noise).
    dt : float
        The firmware's period [s].
    x0 : array_like
        Where the emulated hand holds the rig after the host's ZERO, until the host enables the amplifier.
    counts : (int, int)
        The encoders' counts per revolution.
    lockstep : bool
        One period per command received (deterministic, for tests); False: the firmware's own clock (after a
        stall of its process it simulates the periods it missed and sends only the present period's sample).
    watchdog_s : float
        The firmware's watchdog: no valid command this long [s] disables the amplifier.
    faults : Faults, optional
        What the link does wrong.
    seed : int
        The rig's noise seed.
    process : bool
        Run the firmware in a forked process (at a real-time priority, on the first CPU) rather than a thread.

    Examples
    --------
    >>> import furutalab as fl
    >>> from furutalab.hw.serial_rig import SerialDevice
    >>> rig = fl.Rig.preset("paper-rig")
    >>> with RigEmulator(rig) as emu:
    ...     dev = SerialDevice(emu.port, k_t=rig.hardware.K_t, torque_limit=1.0, timeout=0.05, session=7)
    ...     dev.open()
    ...     s = dev.read()
    ...     dev.close()
    >>> emu.sessions, emu.zeroed, s.fresh
    ([7], 1, True)
    """

    def __init__(
        self, rig: Any, *, dt: float = 1e-3, x0: Any = (0.0, np.pi, 0.0, 0.0), counts: tuple[int, int] = (4096, 4096),
        lockstep: bool = True, watchdog_s: float = 0.05, faults: Faults | None = None, seed: int = 0,
        process: bool = False,
    ) -> None:  # fmt: skip
        from furutalab.hw.devices import SimDevice

        self.sim = SimDevice(rig.__class__(rig.params, rig.hardware.replace(encoder_counts=None, noise_std=0.0)),
                             dt=dt, x0=x0, seed=seed, lockstep=True)  # fmt: skip
        self.dt, self.counts, self.lockstep = dt, counts, lockstep
        self.x0 = np.asarray(x0, float)
        self.k_t = rig.hardware.K_t
        self.watchdog_s, self.faults = watchdog_s, faults or Faults()
        self.parser = pr.Parser(order=False)  # the sequence rule is the session's, below
        self.session = 0  # 0: none yet (as after power-up)
        self._last_seq = 0
        self._offset = (0, 0)
        self.sessions: list[int] = []
        self.out_of_order = 0
        self.zeroed = 0
        self.dropped_frames = 0
        self.applied_seqs: list[int] = []
        self.enabled = False
        self.held = True  # the hand holds the rig at x0 until the first enabled command
        self.watchdog_tripped = False
        self._stop = threading.Event()
        self.master, slave = os.openpty()
        tty.setraw(slave)
        tty.setraw(self.master)
        os.set_blocking(self.master, False)  # a host that does not read loses samples; the firmware never waits
        self.port = os.ttyname(slave)
        self._slave = slave
        self._seq = 0
        self._sent = 0
        self._t_last_cmd = time.perf_counter()
        self._echo = 0
        self.process = process
        self.thread: Any = None

    def start(self) -> RigEmulator:
        """Run the firmware in a thread, or (``process=True``) in a forked process.

        A process shares no interpreter lock with the host's loop (for real-time runs).

        Returns
        -------
        RigEmulator
            Itself.
        """
        self.sim.open()
        self.sim.enable()
        if self.process:
            import multiprocessing as mp

            self.thread = mp.get_context("fork").Process(target=self._run, daemon=True)
        else:
            self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()
        return self

    def stop(self) -> None:
        """Stop the firmware and close the pty."""
        self._stop.set()
        if self.process and self.thread is not None:
            self.thread.terminate()
        self.thread.join(timeout=2.0)
        for fd in (self.master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)

    def __enter__(self) -> RigEmulator:
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.stop()

    # ------------------------------------------------------------------ firmware
    def _raw(self) -> tuple[int, int]:
        x = self.sim.x
        sa, sp = 2 * np.pi / self.counts[0], 2 * np.pi / self.counts[1]
        return int(np.floor(x[0] / sa + 0.5)), int(np.floor((x[1] - np.pi) / sp + 0.5))

    def _counts(self) -> tuple[int, int]:
        a, p = self._raw()
        return a - self._offset[0], p - self._offset[1]

    def _after(self, n: int | None) -> bool:
        return n is not None and self._sent >= n

    def _status(self) -> int:
        st = (pr.STATUS["enabled"] if self.enabled else 0) | (pr.STATUS["watchdog"] if self.watchdog_tripped else 0)
        if self.faults.status_after is not None and self._after(self.faults.status_after[0]):
            st |= self.faults.status_after[1]
        return st

    def _send_sample(self) -> None:
        f = self.faults
        if self._after(f.stop_after):
            return
        if self._after(f.close_after):
            self._stop.set()
            with contextlib.suppress(OSError):
                os.close(self.master)
            return
        arm, pen = self._counts()
        cur = int(round(self.sim.x[4] / self.k_t * 1000)) if self.sim.rig.hardware.actuator != "ideal" else 0
        t_us = int(round(self.sim.k * self.dt * 1e6)) if self.sim.k >= 0 else 0
        if not self._after(f.freeze_echo_after):
            self._echo = self._last_seq
        payload = pr.sample_payload(t_us, arm, pen, cur, self._status(), self._echo, self.session)
        frame = bytearray(pr.encode(pr.SAMPLE, self._seq, payload))
        self._seq += 1
        self._sent += 1
        n = self._sent
        if f.corrupt_every and n % f.corrupt_every == 0:
            frame[7] ^= 0x5A
        if f.drop_every and n % f.drop_every == 0:
            del frame[5]
        if f.insert_every and n % f.insert_every == 0:
            frame = bytearray(b"\x42\xa5") + frame
        if f.latency_s:
            time.sleep(f.latency_s)
        data = bytes(frame) * (2 if f.duplicate_every and n % f.duplicate_every == 0 else 1)
        try:
            os.write(self.master, data)
        except BlockingIOError:  # the host does not read: the sample is lost, as on a real link
            self.dropped_frames += 1
        except OSError:
            self._stop.set()

    def _receive(self, timeout: float) -> bool:
        """Read bytes for up to ``timeout`` s; apply the newest valid command. True if one was applied."""
        import select

        end = time.perf_counter() + timeout
        got = False
        while not self._stop.is_set():
            left = end - time.perf_counter()  # late already: still read what has arrived, without waiting
            r, _, _ = select.select([self.master], [], [], max(left, 0.0))
            if not r:
                return got
            try:
                data = os.read(self.master, 4096)
            except BlockingIOError:
                return got
            except OSError:
                self._stop.set()
                return got
            for fr in self.parser.feed(data):
                got = self._frame(fr) or got
            if got and self.lockstep:
                return True
        return got

    def _frame(self, fr: pr.Frame) -> bool:
        """The firmware's rule for one valid frame; True if it was a command applied."""
        if fr.kind == pr.HELLO and len(fr.payload) == 2:
            (sid,) = struct.unpack("<H", fr.payload)
            if sid == self.session or sid == 0:  # a duplicate of the running session's HELLO
                return False
            self.session, self._last_seq, self.enabled, self.watchdog_tripped = sid, fr.seq, False, False
            self.sessions.append(sid)
            self.sim.write(0.0)
            self.held = True  # the hand takes the pendulum: it hangs at rest for the host's ZERO
            self.sim.x[1:4] = (np.pi, 0.0, 0.0)
            self.sim.x[4:] = 0.0
            self._t_last_cmd = time.perf_counter()
            self._send_sample()
            return False
        if not self.session:
            return False
        if not 0 < ((fr.seq - self._last_seq) & 0xFFFF) < 0x8000:  # not newer: never applied
            self.out_of_order += 1
            return False
        if fr.kind == pr.ZERO:
            self._last_seq = fr.seq
            self._offset = self._raw()
            self.zeroed += 1
            if self.held:  # then lifts it to x0 (relative to the arm's new zero) and holds it until enabled
                self.sim.x[0] += self.x0[0]
                self.sim.x[1:4] = self.x0[1:]
            self._send_sample()
            return False
        if fr.kind != pr.COMMAND or len(fr.payload) != 4:
            return False
        mode, value, enable = pr.parse_command(fr.payload)
        u = self.k_t * value / 1000.0 if mode == pr.MODES["current"] else 0.0
        self.enabled = bool(enable) and mode == pr.MODES["current"] and not self._after(self.faults.refuse_enable_after)
        self.held = self.held and not self.enabled
        self.sim.write(u if self.enabled else 0.0)
        self.applied_seqs.append(fr.seq)
        self._last_seq = fr.seq
        self._t_last_cmd = time.perf_counter()
        self.watchdog_tripped = False
        return True

    def _watchdog(self) -> None:
        if self.session and time.perf_counter() - self._t_last_cmd > self.watchdog_s:
            self.watchdog_tripped = True
            self.enabled = False
            self.sim.write(0.0)

    def _run(self) -> None:
        if self.process:  # a microcontroller has its CPU to itself: the first one, at a real-time priority above
            from furutalab.hw.realtime import FIFO_PRIORITY, realtime  # every host loop's (others' included)

            with realtime(cpu="first", priority=FIFO_PRIORITY + 10, quiet=True):
                self._firmware()
        else:
            self._firmware()

    def _firmware(self) -> None:
        self.sim.read()
        self._send_sample()
        t_next = time.perf_counter() + self.dt
        while not self._stop.is_set():
            if self.lockstep:
                if not self._receive(self.watchdog_s):
                    self._watchdog()
            else:
                self._receive(max(t_next - time.perf_counter(), 0.0))
                self._watchdog()
                t_next += self.dt
            if not self.held:
                self.sim.read()  # one period with the command now held
            # a stalled emulator catches up on the periods it missed without sending their samples: a real rig's
            # physics does not stall, so the host sees the arm where it is now, not a burst of past samples that
            # reads as a several-fold speed
            if self.lockstep or time.perf_counter() < t_next:
                self._send_sample()
