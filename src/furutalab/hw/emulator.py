"""A firmware emulator: the serial rig's firmware, speaking the real protocol over a pseudo-terminal pair, with a
simulated rig behind it (docs/hardware.md, "Testing without hardware").

It does what ``firmware/furuta_rig/furuta_rig.ino`` does: every period it reads the encoders (here: the simulated
rig's angles, rounded to counts, the pendulum counted from where it hung at power-up), sends a
:data:`~furutalab.hw.protocol.SAMPLE`, and applies the newest valid :data:`~furutalab.hw.protocol.COMMAND`; a
command older than the last one applied is never applied, and with no valid command for ``watchdog_s`` the
amplifier is disabled. ``lockstep=True`` advances the rig one period per command received (deterministic, for
tests); otherwise it runs on its own 1 kHz clock. Until the host first enables the amplifier, the emulated
hand holds the rig at ``x0`` (as :class:`~furutalab.hw.devices.SimDevice` does), so a pendulum started near
upright passes the host's start-up check. :class:`Faults` injects what a real link does.
"""

from __future__ import annotations

import contextlib
import os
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
    """Faults on the emulator's side of the link (every N-th frame; 0: never)."""

    corrupt_every: int = 0  # flip a byte of the frame (its CRC then fails)
    drop_every: int = 0  # drop a byte of the frame
    insert_every: int = 0  # insert a junk byte before the frame
    duplicate_every: int = 0  # send a frame twice (the second is out of order)
    stop_after: int | None = None  # stop answering after this many samples
    latency_s: float = 0.0


class RigEmulator:
    """The emulated serial rig on a pty; :attr:`port` is the path the host opens."""

    def __init__(
        self, rig: Any, *, dt: float = 1e-3, x0: Any = (0.0, np.pi, 0.0, 0.0), counts: tuple[int, int] = (4096, 4096),
        lockstep: bool = True, watchdog_s: float = 0.05, faults: Faults | None = None, seed: int = 0,
        process: bool = False,
    ) -> None:  # fmt: skip
        from furutalab.hw.devices import SimDevice

        self.sim = SimDevice(rig.__class__(rig.params, rig.hardware.replace(encoder_counts=None, noise_std=0.0)),
                             dt=dt, x0=x0, seed=seed, lockstep=True)  # fmt: skip
        self.dt, self.counts, self.lockstep = dt, counts, lockstep
        self.k_t = rig.hardware.K_t
        self.watchdog_s, self.faults = watchdog_s, faults or Faults()
        self.parser = pr.Parser()
        self.applied_seqs: list[int] = []
        self.enabled = False
        self.held = True  # the hand holds the rig at x0 until the first enabled command
        self.watchdog_tripped = False
        self._stop = threading.Event()
        self.master, slave = os.openpty()
        tty.setraw(slave)
        tty.setraw(self.master)
        self.port = os.ttyname(slave)
        self._slave = slave
        self._seq = 0
        self._sent = 0
        self._t_last_cmd = time.perf_counter()
        self._last_cmd_seq = 0
        self.process = process
        self.thread: Any = None

    def start(self) -> RigEmulator:
        """Run the firmware in a thread, or (``process=True``, for real-time runs: no shared interpreter lock
        with the host's loop) in a forked process."""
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
    def _counts(self) -> tuple[int, int]:
        x = self.sim.x
        sa, sp = 2 * np.pi / self.counts[0], 2 * np.pi / self.counts[1]
        return int(np.floor(x[0] / sa + 0.5)), int(np.floor((x[1] - np.pi) / sp + 0.5))

    def _send_sample(self) -> None:
        f = self.faults
        if f.stop_after is not None and self._sent >= f.stop_after:
            return
        arm, pen = self._counts()
        status = (pr.STATUS["enabled"] if self.enabled else 0) | (pr.STATUS["watchdog"] if self.watchdog_tripped else 0)
        cur = int(round(self.sim.x[4] / self.k_t * 1000)) if self.sim.rig.hardware.actuator != "ideal" else 0
        t_us = int(round(self.sim.k * self.dt * 1e6)) if self.sim.k >= 0 else 0
        frame = bytearray(pr.encode(pr.SAMPLE, self._seq, pr.sample_payload(t_us, arm, pen, cur, status,
                                                                            self._last_cmd_seq)))  # fmt: skip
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
        except OSError:
            self._stop.set()

    def _receive(self, timeout: float) -> bool:
        """Read bytes for up to ``timeout`` s; apply the newest valid command. True if one was applied."""
        import select

        end = time.perf_counter() + timeout
        got = False
        while not self._stop.is_set():
            left = end - time.perf_counter()
            if left <= 0 and not got:
                return False
            r, _, _ = select.select([self.master], [], [], max(left, 0.0))
            if not r:
                return got
            try:
                data = os.read(self.master, 4096)
            except OSError:
                self._stop.set()
                return got
            for fr in self.parser.feed(data):
                if fr.kind == pr.ZERO:  # the host (re)connects: answer at once with the present sample
                    self._send_sample()
                elif fr.kind == pr.COMMAND:
                    mode, value, enable = pr.parse_command(fr.payload)
                    u = self.k_t * value / 1000.0 if mode == pr.MODES["current"] else 0.0
                    self.enabled = bool(enable) and mode != pr.MODES["off"]
                    self.held = self.held and not self.enabled
                    self.sim.write(u if self.enabled else 0.0)
                    self.applied_seqs.append(fr.seq)
                    self._last_cmd_seq = fr.seq
                    self._t_last_cmd = time.perf_counter()
                    self.watchdog_tripped = False
                    got = True
            if got and self.lockstep:
                return True
        return got

    def _watchdog(self) -> None:
        if time.perf_counter() - self._t_last_cmd > self.watchdog_s:
            self.watchdog_tripped = True
            self.enabled = False
            self.sim.write(0.0)

    def _run(self) -> None:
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
            self._send_sample()
