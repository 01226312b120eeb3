"""Quanser QUBE-Servo 2 and 3 through Quanser's HIL Python API, ``quanser.hardware`` (docs/hardware.md,
"QUBE-Servo").

The API comes with Quanser's SDK, not from PyPI, and is imported when the device opens. The QUBE's channels, as
Quanser documents them for the ``qube_servo2_usb`` and ``qube_servo3_usb`` boards: analog output 0 drives the
motor voltage; encoder inputs 0 (motor/arm) and 1 (pendulum), 2048 counts per revolution in quadrature;
digital output 0 enables the amplifier; digital inputs 0, 1, 2 are amplifier fault, stall detected and stall
error; analog input 0 is the motor current [A]; other input 14000 is the motor's tachometer [counts/s]; other
outputs 11000-11002 are the LED's red, green and blue. The torque command becomes a voltage through the rig's
motor model, ``V = R_a u / K_t`` (plus the back-EMF ``K_b theta'`` from the tachometer), clipped to ``+-V_s``.
The HIL watchdog (``watchdog_set_analog_expiration_state``, ``watchdog_set_digital_expiration_state``,
``watchdog_start``, reloaded every period with ``watchdog_reload``) makes the card zero the motor by itself when
the host stops.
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


def _LOW(qh: Any) -> int:  # noqa: N802 - Quanser's name
    """``DigitalState.LOW`` (0 in Quanser's C API, ``DIGITAL_STATE_LOW``)."""
    return int(getattr(getattr(qh, "DigitalState", None), "LOW", 0))


def _hil() -> Any:
    """The ``quanser.hardware`` module."""
    try:
        import quanser.hardware as qh
    except ImportError:
        raise DeviceError(
            "the QUBE back-end needs Quanser's HIL Python API (quanser.hardware), which comes with the Quanser SDK "
            "(https://github.com/quanser/quanser_sdk_linux or QUARC); install it, then run again"
        ) from None
    return qh


class QubeDevice:
    """A QUBE-Servo 2 (``"qube2"``) or 3 (``"qube3"``) as a :class:`~furutalab.hw.devices.Device`.

    ``rig`` gives the motor model (``R_a``, ``K_t``, ``K_b``, ``V_s``) and the torque limit
    ``K_t min(I_max, V_s / R_a)``, the one the controller is designed for (``furutalab run`` builds it so) and the
    safety layer enforces; the QUBE-Servo 3's default is the identified preset ``qube-servo-3-identified``. Each
    period is one ``HIL.read`` of every input (encoders, current, amplifier-fault and stall flags, tachometer) and
    one ``write_analog`` plus a reload of the HIL watchdog: if the host stops (a hang, a kill) for ``watchdog_s``,
    the card itself sets the motor to 0 V and the amplifier's enable low. The amplifier-fault and stall inputs
    and an expired watchdog are reported as the status bits ``fault``, ``stall`` and ``hil_watchdog`` of
    :data:`furutalab.hw.devices.STATUS`, which trip the run.
    """

    def __init__(
        self, model: str = "qube3", *, rig: Any = None, identifier: str = "0", signs: tuple[int, int] = (1, 1),
        watchdog_s: float = 0.1,
    ) -> None:  # fmt: skip
        from furutalab.plant.rig import Rig

        if model not in BOARDS:
            raise DeviceError(f"model must be one of {sorted(BOARDS)}, got {model!r}")
        self.model, self.identifier, self.signs, self.watchdog_s = model, identifier, signs, float(watchdog_s)
        self.rig = rig or Rig.preset("qube-servo-3-identified" if model == "qube3" else "qube-servo-2")
        hw = self.rig.hardware
        self.torque_limit = hw.K_t * min(hw.I_max, hw.V_s / hw.R_a)
        self.name = model
        self.card: Any = None
        self._enabled = False
        self._expired = False
        self._tach = 0.0
        self._ch = {k: array.array("I", v) for k, v in (("ai", [0]), ("enc", [0, 1]), ("di", [0, 1, 2]),
                                                       ("other", [TACH]), ("ao", [0]), ("do", [0]))}  # fmt: skip
        self._buf: dict[str, Any] = {"ai": array.array("d", [0.0]), "enc": array.array("i", [0, 0]),
                                     "di": array.array("b", [0, 0, 0]), "other": array.array("d", [0.0])}  # fmt: skip

    def open(self) -> None:
        qh = _hil()
        try:
            self.card = qh.HIL(BOARDS[self.model], self.identifier)
        except Exception as exc:  # HILError: no board, busy, driver
            raise DeviceError(
                f"cannot open the {self.model} ({BOARDS[self.model]} #{self.identifier}): {exc}"
            ) from None
        c = self._ch
        self._write_voltage(0.0)
        self.card.write_digital(c["do"], 1, array.array("b", [0]))
        # the HIL watchdog: on expiry the card itself drives 0 V and disables the amplifier
        self.card.watchdog_set_analog_expiration_state(c["ao"], 1, array.array("d", [0.0]))
        self.card.watchdog_set_digital_expiration_state(c["do"], 1, array.array("i", [_LOW(qh)]))
        # calibrate: theta = 0 where the arm is, phi = pi with the pendulum hanging at rest
        self.card.set_encoder_counts(c["enc"], 2, array.array("i", [0, 0]))
        self._led(0.0, 0.0, 1.0)
        self.card.watchdog_start(self.watchdog_s)

    def _write_voltage(self, v: float) -> None:
        self.card.write_analog(self._ch["ao"], 1, array.array("d", [v]))

    def _led(self, r: float, g: float, b: float) -> None:
        self.card.write_other(array.array("I", list(LED)), 3, array.array("d", [r, g, b]))

    def read(self) -> Sample:
        from furutalab.hw.devices import STATUS

        c, b = self._ch, self._buf
        self.card.read(c["ai"], 1, c["enc"], 2, c["di"], 3, c["other"], 1, b["ai"], b["enc"], b["di"], b["other"])
        step = 2 * np.pi / COUNTS
        self._tach = self.signs[0] * b["other"][0] * step
        dig = b["di"]
        status = (STATUS["enabled"] if self._enabled else 0) | (STATUS["fault"] if dig[0] else 0)
        status |= (STATUS["stall"] if dig[1] or dig[2] else 0) | (STATUS["hil_watchdog"] if self._expired else 0)
        th = self.signs[0] * b["enc"][0] * step
        ph = np.pi + self.signs[1] * b["enc"][1] * step
        return Sample(0.0, float(th), float(ph), True, float(b["ai"][0]), float(self._tach), status)

    def write(self, u: float) -> None:
        hw = self.rig.hardware
        v = hw.R_a * float(u) / hw.K_t + hw.K_b * self._tach if self._enabled else 0.0
        self._write_voltage(float(np.clip(v, -hw.V_s, hw.V_s)))
        if not self.card.watchdog_reload():  # False: it had expired (the outputs are in their expiration states)
            self._expired = True

    def startup_samples(self, n: int) -> list[Sample]:
        import time

        out = []
        for _ in range(n):
            out.append(self.read())
            self.write(0.0)
            time.sleep(1e-3)
        return out

    def enable(self) -> None:
        self.card.write_digital(self._ch["do"], 1, array.array("b", [1]))
        self._enabled = True
        self._led(0.0, 1.0, 0.0)

    def disable(self) -> None:
        self._enabled = False
        if self.card is not None:
            self._write_voltage(0.0)
            self.card.write_digital(self._ch["do"], 1, array.array("b", [0]))
            self._led(1.0, 0.0, 0.0)

    def close(self) -> None:
        if self.card is not None:
            self.disable()
            self.card.watchdog_stop()
            self.card.close()
            self.card = None
