"""A fake ``quanser.hardware``: the HIL calls the QUBE back-end uses, as Quanser documents them, recorded in
``HIL.log``; a simulated QUBE-Servo behind them. The motor is driven by analog output 0 [V] when digital output 0
enables the amplifier; the simulated rig's voltage actuator (R-L motor with back-EMF ``K_b theta'``) turns the
voltage into torque. Faults can be injected: the amplifier-fault and stall inputs (``HIL.faults``: input channel
-> the read from which it is set), and the HIL watchdog expires by the wall clock (or at ``HIL.expire_at_read``),
after which the outputs take their expiration states and ``watchdog_reload`` returns False."""

from __future__ import annotations

import enum
import math
import time


class HILError(Exception):
    pass


class DigitalState(enum.IntEnum):
    LOW = 0
    HIGH = 1
    TRISTATE = 2


class HIL:
    log: list[tuple] = []
    instances: list[HIL] = []
    fail_open = False
    rig = None  # set by the test: a furutalab Rig whose simulated device stands behind the card
    faults: dict[int, int] = {}  # digital input channel -> the read from which it reads 1
    expire_at_read: int | None = None  # force the watchdog to expire at this read
    hand: tuple[int, float] | None = None  # (read, phi): from this read on a hand holds the pendulum at phi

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

        self.sim = SimDevice(HIL.rig, x0=(0.0, math.pi, 0.0, 0.0), lockstep=True) if HIL.rig is not None else None
        if self.sim is not None:
            self.sim.open()
            self.sim.enable()
        self.offset = [0, 0]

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
            self.offset = [self._raw(0) - buf[0], self._raw(1) - buf[1]]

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
        self._fill_other(other_buf)

    def _fill_encoders(self, channels, buf):
        if self.sim is not None:
            for i, ch in enumerate(channels):
                buf[i] = self._raw(ch) - self.offset[ch]

    def _fill_analog(self, buf):
        for i in range(len(buf)):
            buf[i] = (self.sim.x[4] / self.sim.rig.hardware.K_t) if self.sim is not None else 0.0

    def _fill_digital(self, channels, buf):
        for i, ch in enumerate(channels):
            at = HIL.faults.get(ch)
            buf[i] = 1 if at is not None and self.reads >= at else 0

    def _fill_other(self, buf):
        for i in range(len(buf)):
            buf[i] = (self.sim.x[2] / (2 * math.pi / 2048)) if self.sim is not None else 0.0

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
