"""A fake ``quanser.hardware``: the HIL calls the QUBE back-end uses, as Quanser documents them, recorded in
``HIL.log``; a simulated QUBE-Servo behind them (its motor driven by analog output 0 when digital output 0
enables the amplifier)."""

from __future__ import annotations

import math


class HILError(Exception):
    pass


class HIL:
    log: list[tuple] = []
    instances: list[HIL] = []
    fail_open = False
    rig = None  # set by the test: a furutalab Rig whose simulated device stands behind the card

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

    def write_analog(self, channels, n, buf):
        self._check(channels, n, buf)
        HIL.log.append(("write_analog", tuple(channels), tuple(buf)))
        self.volts = buf[0]

    def write_digital(self, channels, n, buf):
        self._check(channels, n, buf)
        HIL.log.append(("write_digital", tuple(channels), tuple(buf)))
        self.enabled = bool(buf[0])

    def write_other(self, channels, n, buf):
        self._check(channels, n, buf)
        HIL.log.append(("write_other", tuple(channels), tuple(buf)))

    def set_encoder_counts(self, channels, n, buf):
        self._check(channels, n, buf)
        HIL.log.append(("set_encoder_counts", tuple(channels), tuple(buf)))
        if self.sim is not None:
            self.offset = [self._raw(0) - buf[0], self._raw(1) - buf[1]]

    def _raw(self, ch):
        step = 2 * math.pi / 2048
        x = self.sim.x
        return int(math.floor((x[0] if ch == 0 else x[1] - math.pi) / step + 0.5))

    def read_encoder(self, channels, n, buf):
        self._check(channels, n, buf)
        HIL.log.append(("read_encoder", tuple(channels)))
        if self.sim is not None:
            hw = self.sim.rig.hardware
            self.sim.write(self.volts * hw.K_t / hw.R_a if self.enabled else 0.0)  # the amplifier's voltage
            self.sim.read()
            for i, ch in enumerate(channels):
                buf[i] = self._raw(ch) - self.offset[ch]

    def read_other(self, channels, n, buf):
        self._check(channels, n, buf)
        HIL.log.append(("read_other", tuple(channels)))
        for i in range(n):
            buf[i] = (self.sim.x[2] / (2 * math.pi / 2048)) if self.sim is not None else 0.0

    def read_analog(self, channels, n, buf):
        self._check(channels, n, buf)
        HIL.log.append(("read_analog", tuple(channels)))
        for i in range(n):
            buf[i] = (self.sim.x[4] / self.sim.rig.hardware.K_t) if self.sim is not None else 0.0

    def read_digital(self, channels, n, buf):
        self._check(channels, n, buf)
        HIL.log.append(("read_digital", tuple(channels)))
        for i in range(n):
            buf[i] = 0

    def close(self):
        HIL.log.append(("close",))
        self.closed = True
