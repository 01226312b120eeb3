"""A fake ``quanser.hardware``: the HIL calls the QUBE back-end uses, as Quanser documents them, recorded in
``HIL.log``; a simulated QUBE-Servo behind them. The motor is driven by analog output 0 [V] when digital output 0
enables the amplifier; the simulated rig's voltage actuator (R-L motor with back-EMF ``K_b theta'``) turns the
voltage into torque. Faults can be injected: the amplifier-fault and stall inputs (``HIL.faults``: input channel
-> the read from which it is set), and the HIL watchdog expires by the wall clock (or at ``HIL.expire_at_read``),
after which the outputs take their expiration states and ``watchdog_reload`` returns False.

The reader task (``task_create_reader`` ... ``task_read``) samples on the card's own clock: a tick every
``1 / frequency`` s of the wall clock from ``task_start``, each one period of the simulated QUBE (with the voltage
last written); ``task_read`` waits for the next unread sample. Samples the host is too late for overflow the
task's buffer: overwritten and counted (``task_get_buffer_overflows``) with ``OVERWRITE_ON_OVERFLOW``, else
``task_read`` raises -111 (QERR_BUFFER_OVERFLOW). ``HIL.no_tasks``: a card without reader tasks;
``HIL.no_overwrite``: one without the overwrite mode; ``HIL.host_stall = (read, seconds)``: at that
``task_read`` the host is descheduled for that long (the samples it misses overflow)."""

from __future__ import annotations

import collections
import enum
import math
import time

MAX_STRING_LENGTH = 2048


class HILError(Exception):
    pass


class DigitalState(enum.IntEnum):
    LOW = 0
    HIGH = 1
    TRISTATE = 2


class Clock(enum.IntEnum):
    SYSTEM_CLOCK_1 = -1
    HARDWARE_CLOCK_0 = 0
    HARDWARE_CLOCK_1 = 1


class BufferOverflowMode(enum.IntEnum):
    ERROR_ON_OVERFLOW = 0
    OVERWRITE_ON_OVERFLOW = 1
    DISCARD_ON_OVERFLOW = 2


class _Task:
    def __init__(self, size, channels):
        self.size, self.channels = size, channels
        self.mode = BufferOverflowMode.ERROR_ON_OVERFLOW
        self.buffer = collections.deque()
        self.t0 = self.period = None
        self.ticks = 0  # samples taken
        self.overflows = 0
        self.overflowed = False


class HIL:
    INFINITE = 2**32 - 1
    log: list[tuple] = []
    instances: list[HIL] = []
    fail_open = False
    rig = None  # set by the test: a furutalab Rig whose simulated device stands behind the card
    faults: dict[int, int] = {}  # digital input channel -> the read from which it reads 1
    expire_at_read: int | None = None  # force the watchdog to expire at this read
    hand: tuple[int, float] | None = None  # (read, phi): from this read on a hand holds the pendulum at phi
    arm0 = 0.0  # where the arm is at power-up [rad from the middle of its end stops]
    no_tasks = False
    no_overwrite = False
    host_stall: tuple[int, float] | None = None
    read_error_at: int | None = None  # from this task_read on, the board is gone (unplugged)
    pendulum_channel = 1  # the encoder input the pendulum is wired to (the arm's is 0; others read 0)

    def __init__(self, card_type: str, card_identifier: str = "0") -> None:
        if HIL.fail_open:
            raise HILError(f"no {card_type} board #{card_identifier} found")
        if card_type not in ("qube_servo2_usb", "qube_servo3_usb"):
            raise HILError(f"unknown board type {card_type}")
        HIL.log.append(("open", card_type, card_identifier))
        HIL.instances.append(self)
        self.enabled = False
        self.volts = 0.0
        self.closed = False
        self.reads = 0
        self.wd_timeout: float | None = None
        self.wd_last = 0.0
        self.wd_expired = False
        self.wd_states: dict[str, tuple] = {}
        self.volts_applied: list[float] = []
        from furutalab.hw.devices import SimDevice

        self.sim = SimDevice(HIL.rig, x0=(HIL.arm0, math.pi, 0.0, 0.0), lockstep=True) if HIL.rig is not None else None
        if self.sim is not None:
            self.sim.open()
            self.sim.enable()
        self.offset = {}
        self.options = None
        self.task_reads = 0

    def set_card_specific_options(self, options, max_length):
        HIL.log.append(("set_card_specific_options", options))
        if len(options) >= max_length:
            raise HILError("the options string is too long")
        self.options = options

    def _check(self, channels, n, buf):
        if self.closed:
            raise HILError("the card is closed")
        if len(channels) != n or len(buf) != n:
            raise HILError(f"{n} channels but buffers of {len(channels)} and {len(buf)}")

    # ------------------------------------------------------------------ outputs
    def write_analog(self, channels, n, buf):
        self._check(channels, n, buf)
        HIL.log.append(("write_analog", tuple(channels), tuple(buf)))
        if not self.wd_expired:
            self.volts = buf[0]

    def write_digital(self, channels, n, buf):
        self._check(channels, n, buf)
        HIL.log.append(("write_digital", tuple(channels), tuple(buf)))
        if not self.wd_expired:
            self.enabled = bool(buf[0])

    def write_other(self, channels, n, buf):
        self._check(channels, n, buf)
        HIL.log.append(("write_other", tuple(channels), tuple(buf)))

    def set_encoder_counts(self, channels, n, buf):
        self._check(channels, n, buf)
        HIL.log.append(("set_encoder_counts", tuple(channels), tuple(buf)))
        if self.sim is not None:
            self.offset = {ch: self._raw(ch) - buf[i] for i, ch in enumerate(channels)}

    # ------------------------------------------------------------------ the watchdog
    def watchdog_set_analog_expiration_state(self, channels, n, buf):
        self._check(channels, n, buf)
        HIL.log.append(("watchdog_set_analog_expiration_state", tuple(channels), tuple(buf)))
        self.wd_states["analog"] = tuple(buf)

    def watchdog_set_digital_expiration_state(self, channels, n, buf):
        self._check(channels, n, buf)
        HIL.log.append(("watchdog_set_digital_expiration_state", tuple(channels), tuple(buf)))
        self.wd_states["digital"] = tuple(buf)

    def watchdog_start(self, timeout):
        HIL.log.append(("watchdog_start", timeout))
        self.wd_timeout, self.wd_last = float(timeout), time.perf_counter()

    def _expire(self):
        if self.wd_timeout is None or self.wd_expired:
            return
        late = time.perf_counter() - self.wd_last > self.wd_timeout
        if late or (HIL.expire_at_read is not None and self.reads >= HIL.expire_at_read):
            self.wd_expired = True
            self.volts = self.wd_states.get("analog", (0.0,))[0]
            self.enabled = bool(self.wd_states.get("digital", (0,))[0])

    def watchdog_reload(self):
        self._expire()
        HIL.log.append(("watchdog_reload",))
        if self.wd_expired:
            return False
        self.wd_last = time.perf_counter()
        return True

    def watchdog_is_expired(self):
        self._expire()
        return self.wd_expired

    def watchdog_stop(self):
        HIL.log.append(("watchdog_stop",))
        self.wd_timeout = None

    # ------------------------------------------------------------------ inputs
    def _raw(self, ch):
        step = 2 * math.pi / 2048
        x = self.sim.x
        if ch not in (0, HIL.pendulum_channel):
            return 0
        return int(math.floor((x[0] if ch == 0 else x[1] - math.pi) / step + 0.5))

    def _advance(self):
        """One period of the simulated QUBE: the amplifier's voltage drives the motor, then a sample."""
        self.reads += 1
        self._expire()
        if self.sim is None:
            return
        hw = self.sim.rig.hardware
        v = self.volts if self.enabled else 0.0
        self.volts_applied.append(v)
        self.sim.write(v * hw.K_t / hw.R_a)  # the simulated voltage actuator applies V = R_a u / K_t
        if HIL.hand is not None and self.reads >= HIL.hand[0] and not self.enabled:
            self.sim.x[1:4] = (HIL.hand[1], 0.0, 0.0)  # a hand holds the pendulum there, still
        self.sim.read()

    def read(self, ai, n_ai, enc, n_enc, di, n_di, other, n_other, ai_buf, enc_buf, di_buf, other_buf):
        """One read of every input, as ``HIL.read`` does."""
        for ch, n, buf in ((ai, n_ai, ai_buf), (enc, n_enc, enc_buf), (di, n_di, di_buf), (other, n_other, other_buf)):
            self._check(ch, n, buf)
        HIL.log.append(("read", tuple(ai), tuple(enc), tuple(di), tuple(other)))
        self._advance()
        self._fill_encoders(enc, enc_buf)
        self._fill_analog(ai_buf)
        self._fill_digital(di, di_buf)
        self._fill_other(other, other_buf)

    def _fill_encoders(self, channels, buf):
        if self.sim is not None:
            for i, ch in enumerate(channels):
                buf[i] = self._raw(ch) - self.offset.get(ch, 0)

    def _fill_analog(self, buf):
        for i in range(len(buf)):
            buf[i] = (self.sim.x[4] / self.sim.rig.hardware.K_t) if self.sim is not None else 0.0

    def _fill_digital(self, channels, buf):
        for i, ch in enumerate(channels):
            at = HIL.faults.get(ch)
            buf[i] = 1 if at is not None and self.reads >= at else 0

    def _fill_other(self, channels, buf):
        """14000, 14001: the arm's and the pendulum's rates [counts/s]."""
        for i, ch in enumerate(channels):
            rate = self.sim.x[2 if ch == 14000 else 3] if self.sim is not None else 0.0
            buf[i] = rate / (2 * math.pi / 2048)

    def task_create_reader(self, size, ai, n_ai, enc, n_enc, di, n_di, other, n_other):
        HIL.log.append(("task_create_reader", size, tuple(ai), tuple(enc), tuple(di), tuple(other)))
        if HIL.no_tasks:
            raise HILError("-1 (QERR_NOT_SUPPORTED): the card has no reader tasks")
        return _Task(size, (tuple(ai), tuple(enc), tuple(di), tuple(other)))

    def task_set_buffer_overflow_mode(self, task, mode):
        HIL.log.append(("task_set_buffer_overflow_mode", int(mode)))
        if HIL.no_overwrite:
            raise HILError("-1 (QERR_NOT_SUPPORTED): no such buffer overflow mode")
        task.mode = BufferOverflowMode(mode)

    def task_start(self, task, clock, frequency, num_samples):
        HIL.log.append(("task_start", int(clock), float(frequency), num_samples))
        task.t0, task.period = time.perf_counter(), 1.0 / frequency

    def _tick(self, task):
        """The samples the card's clock has taken since the last call, into the task's buffer."""
        due = int((time.perf_counter() - task.t0) / task.period)
        while task.ticks < due:
            task.ticks += 1
            self._advance()
            ai, enc, di, other = (array_of(len(c)) for c in task.channels)
            self._fill_encoders(task.channels[1], enc)
            self._fill_analog(ai)
            self._fill_digital(task.channels[2], di)
            self._fill_other(task.channels[3], other)
            if len(task.buffer) == task.size:
                if task.mode == BufferOverflowMode.OVERWRITE_ON_OVERFLOW:
                    task.buffer.popleft()
                    task.overflows += 1
                else:
                    task.overflowed = True
                    continue
            task.buffer.append((ai, enc, di, other))

    def task_read(self, task, n, ai_buf, enc_buf, di_buf, other_buf):
        self.task_reads += 1
        HIL.log.append(("task_read",))
        if self.closed:
            raise HILError("the card is closed")
        if HIL.read_error_at is not None and self.task_reads >= HIL.read_error_at:
            raise HILError("-1073 (QERR_BOARD_NOT_CONNECTED): the board was disconnected")
        if HIL.host_stall is not None and self.task_reads == HIL.host_stall[0]:
            time.sleep(HIL.host_stall[1])
        while True:
            self._tick(task)
            if task.overflowed:
                raise HILError("-111 (QERR_BUFFER_OVERFLOW): the task's buffer overflowed")
            if task.buffer:
                break
            time.sleep(max(task.t0 + (task.ticks + 1) * task.period - time.perf_counter(), 0.0))
        for dst, src in zip((ai_buf, enc_buf, di_buf, other_buf), task.buffer.popleft(), strict=True):
            for i, v in enumerate(src):
                dst[i] = type(dst[i])(v)
        return 1

    def task_get_buffer_overflows(self, task):
        return task.overflows

    def task_stop(self, task):
        HIL.log.append(("task_stop",))

    def task_delete(self, task):
        HIL.log.append(("task_delete",))

    def read_encoder(self, channels, n, buf):
        self._check(channels, n, buf)
        HIL.log.append(("read_encoder", tuple(channels)))
        self._advance()
        self._fill_encoders(channels, buf)

    def read_digital(self, channels, n, buf):
        self._check(channels, n, buf)
        HIL.log.append(("read_digital", tuple(channels)))
        self._fill_digital(channels, buf)

    def close(self):
        HIL.log.append(("close",))
        self.closed = True


def array_of(n):
    return [0.0] * n
