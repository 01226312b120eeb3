"""Quanser QUBE-Servo 2 and 3 through Quanser's HIL Python API, ``quanser.hardware`` (docs/hardware.md,
"QUBE-Servo").

The API comes with Quanser's SDK, not from PyPI, and is imported when the device opens. The QUBE's channels, as
Quanser documents them for the ``qube_servo2_usb`` and ``qube_servo3_usb`` boards: analog output 0 drives the
motor voltage; encoder inputs 0 (motor/arm) and 1 (pendulum), 2048 counts per revolution in quadrature;
digital output 0 enables the amplifier; digital inputs 0, 1, 2 are amplifier fault, stall detected and stall
error; analog input 0 is the motor current [A]; other input 14000 is the motor's tachometer [counts/s]; other
outputs 11000-11002 are the LED's red, green and blue. The torque command becomes a voltage through the rig's
motor model, ``V = R_a u / K_t`` (plus the back-EMF ``K_b theta'`` from the tachometer), clipped to ``+-V_s``.
"""

from __future__ import annotations

import array
from typing import Any

import numpy as np

from furutalab.hw.devices import DeviceError, Sample

__all__ = ["QubeDevice", "BOARDS"]

BOARDS = {"qube2": "qube_servo2_usb", "qube3": "qube_servo3_usb"}
COUNTS = 2048
TACH = 14000
LED = (11000, 11001, 11002)


def _hil() -> Any:
    try:
        from quanser.hardware import HIL
    except ImportError:
        raise DeviceError(
            "the QUBE back-end needs Quanser's HIL Python API (quanser.hardware), which comes with the Quanser SDK "
            "(https://github.com/quanser/quanser_sdk_linux or QUARC); install it, then run again"
        ) from None
    return HIL


class QubeDevice:
    """A QUBE-Servo 2 (``"qube2"``) or 3 (``"qube3"``) as a :class:`~furutalab.hw.devices.Device`.

    ``rig`` gives the motor model (``R_a``, ``K_t``, ``K_b``, ``V_s``) and the torque limit; the QUBE-Servo 3's
    default is the identified preset ``qube-servo-3-identified``.
    """

    def __init__(self, model: str = "qube3", *, rig: Any = None, identifier: str = "0", signs=(1, 1)) -> None:
        from furutalab.plant.rig import Rig

        if model not in BOARDS:
            raise DeviceError(f"model must be one of {sorted(BOARDS)}, got {model!r}")
        self.model, self.identifier, self.signs = model, identifier, signs
        self.rig = rig or Rig.preset("qube-servo-3-identified" if model == "qube3" else "qube-servo-2")
        hw = self.rig.hardware
        self.torque_limit = hw.K_t * min(hw.I_max, hw.V_s / hw.R_a)
        self.name = model
        self.card: Any = None
        self._enabled = False
        self._tach = 0.0

    def open(self) -> None:
        HIL = _hil()
        try:
            self.card = HIL(BOARDS[self.model], self.identifier)
        except Exception as exc:  # HILError: no board, busy, driver
            raise DeviceError(
                f"cannot open the {self.model} ({BOARDS[self.model]} #{self.identifier}): {exc}"
            ) from None
        self._write_voltage(0.0)
        self.card.write_digital(array.array("I", [0]), 1, array.array("b", [0]))
        # calibrate: theta = 0 where the arm is, phi = pi with the pendulum hanging at rest
        self.card.set_encoder_counts(array.array("I", [0, 1]), 2, array.array("i", [0, 0]))
        self._led(0.0, 0.0, 1.0)

    def _write_voltage(self, v: float) -> None:
        self.card.write_analog(array.array("I", [0]), 1, array.array("d", [v]))

    def _led(self, r: float, g: float, b: float) -> None:
        self.card.write_other(array.array("I", list(LED)), 3, array.array("d", [r, g, b]))

    def read(self) -> Sample:
        enc = array.array("i", [0, 0])
        self.card.read_encoder(array.array("I", [0, 1]), 2, enc)
        other = array.array("d", [0.0])
        self.card.read_other(array.array("I", [TACH]), 1, other)
        cur = array.array("d", [0.0])
        self.card.read_analog(array.array("I", [0]), 1, cur)
        dig = array.array("b", [0, 0, 0])
        self.card.read_digital(array.array("I", [0, 1, 2]), 3, dig)
        step = 2 * np.pi / COUNTS
        self._tach = self.signs[0] * other[0] * step
        status = (1 if self._enabled else 0) | (4 if dig[0] or dig[2] else 0) | (32 if dig[1] else 0)
        th = self.signs[0] * enc[0] * step
        ph = np.pi + self.signs[1] * enc[1] * step
        return Sample(0.0, float(th), float(ph), True, float(cur[0]), float(self._tach), status)

    def write(self, u: float) -> None:
        hw = self.rig.hardware
        v = hw.R_a * float(u) / hw.K_t + hw.K_b * self._tach if self._enabled else 0.0
        self._write_voltage(float(np.clip(v, -hw.V_s, hw.V_s)))

    def startup_samples(self, n: int) -> list[Sample]:
        import time

        out = []
        for _ in range(n):
            out.append(self.read())
            time.sleep(1e-3)
        return out

    def enable(self) -> None:
        self.card.write_digital(array.array("I", [0]), 1, array.array("b", [1]))
        self._enabled = True
        self._led(0.0, 1.0, 0.0)

    def disable(self) -> None:
        self._enabled = False
        if self.card is not None:
            self._write_voltage(0.0)
            self.card.write_digital(array.array("I", [0]), 1, array.array("b", [0]))
            self._led(1.0, 0.0, 0.0)

    def close(self) -> None:
        if self.card is not None:
            self.disable()
            self.card.close()
            self.card = None
