"""Quanser QUBE-Servo 2 and 3 through Quanser's HIL Python API, ``quanser.hardware`` (docs/hardware.md,
"QUBE-Servo").

The API comes with Quanser's SDK, not from PyPI, and is imported when the device opens. The QUBE's channels, as
Quanser documents them for the ``qube_servo2_usb`` and ``qube_servo3_usb`` boards (:class:`QubeChannels`): analog
output 0 drives the motor voltage; encoder inputs 0 (motor/arm) and 1 (pendulum), 2048 counts per revolution in
quadrature; digital output 0 enables the amplifier; digital inputs 0, 1, 2 are amplifier fault, stall detected and
stall error; analog input 0 is the motor current [A]; other input 14000 is the motor's tachometer [counts/s]
(14001 the pendulum's, on the QUBE-Servo 3); other outputs 11000-11002 are the LED's red, green and blue. The
QUBE-Servo 3 also takes card-specific options (``set_card_specific_options``, :data:`CARD_OPTIONS`). The torque
command becomes a voltage through the rig's motor model, ``V = R_a u / K_t`` (plus the back-EMF ``K_b theta'``
from the tachometer), clipped to ``+-V_s``. The HIL watchdog (``watchdog_set_analog_expiration_state``,
``watchdog_set_digital_expiration_state``, ``watchdog_start``, reloaded every period with ``watchdog_reload``)
makes the card zero the motor by itself when the host stops.

With ``clock="hardware"`` (the default) the inputs are sampled by a reader task on the card's own timer
(``task_create_reader``, ``task_set_buffer_overflow_mode`` with overwrite, ``task_start`` on
``Clock.HARDWARE_CLOCK_0``): each :meth:`QubeDevice.read` is a ``task_read`` that returns when the card has taken
its next sample, so the loop's period comes from the card, not from the host's sleep, and samples the host was
too late for are counted (``task_get_buffer_overflows``) as skipped periods. A card without reader tasks, or whose
task cannot overwrite on overflow (the default mode fails on any hiccup of the host longer than the buffer), falls
back to one immediate ``HIL.read`` a period on the host's clock, and the run's summary says so.
"""

from __future__ import annotations

import array
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from furutalab.errors import ParameterError
from furutalab.hw.devices import DeviceError, Sample

__all__ = ["QubeDevice", "QubeChannels", "BOARDS", "CARD_OPTIONS", "parse_qube", "parse_card_options"]

BOARDS = {"qube2": "qube_servo2_usb", "qube3": "qube_servo3_usb"}
COUNTS = 2048
#: the QUBE-Servo 3's card-specific options: name -> (lowest, highest, Quanser's default); the analog output
#: stays in voltage mode (``pwm_en=0``), which the torque-to-voltage conversion assumes
CARD_OPTIONS = {
    "deadband_compensation": (0.0, 2.0, 0.3),
    "pwm_en": (0.0, 0.0, 0.0),
    "enc0_velocity": (0.1, 100.0, 3.0),
    "enc1_velocity": (0.1, 100.0, 3.0),
    "min_diode_compensation": (0.0, 2.0, 0.3),
    "max_diode_compensation": (0.0, 5.0, 1.5),
}
#: the reader task's buffer [samples]: small, so a late host acts on at most one old sample
TASK_BUFFER = 2


@dataclass(frozen=True)
class QubeChannels:
    """The HIL channels of a QUBE-Servo (Quanser's numbering); ``None``: not read (or not written).

    Parameters
    ----------
    motor : int
        Analog output: the motor voltage [V].
    enable : int
        Digital output: the amplifier's enable.
    arm_encoder, pendulum_encoder : int
        Encoder inputs.
    fault, stall, stall_error : int or None
        Digital inputs: amplifier fault, stall detected, stall error (a stall for about 3 s).
    current : int or None
        Analog input: the motor current [A].
    tach, pendulum_tach : int or None
        Other inputs: the arm's and the pendulum's rates [counts/s] (the QUBE-Servo 3 has both, 14000 and 14001).
    led : int or None
        Other outputs ``led``, ``led + 1``, ``led + 2``: the LED's red, green, blue.

    Examples
    --------
    >>> QubeChannels(current=None).check().current is None
    True
    """

    motor: int = 0  # analog output: the motor voltage [V]
    enable: int = 0  # digital output: the amplifier's enable
    arm_encoder: int = 0
    pendulum_encoder: int = 1
    fault: int | None = 0  # digital input: amplifier fault
    stall: int | None = 1  # digital input: stall detected
    stall_error: int | None = 2  # digital input: stall error (a stall for ~3 s)
    current: int | None = 0  # analog input: the motor current [A]
    tach: int | None = 14000  # other input: the arm's rate [counts/s]
    pendulum_tach: int | None = None  # other input: the pendulum's rate [counts/s] (QUBE-Servo 3: 14001)
    led: int | None = 11000  # other outputs led, led + 1, led + 2: red, green, blue

    def check(self) -> QubeChannels:
        """Check that no channel is negative and no input is read twice.

        Returns
        -------
        QubeChannels
            Itself.

        Raises
        ------
        ParameterError
            Naming the channel.
        """
        for f in fields(self):
            v = getattr(self, f.name)
            if v is not None and (not isinstance(v, int) or v < 0):
                raise ParameterError(f"QUBE channel {f.name} must be a channel number >= 0 or none, got {v!r}")
        if self.arm_encoder == self.pendulum_encoder:
            raise ParameterError(f"QUBE channels arm_encoder and pendulum_encoder are both {self.arm_encoder}")
        dis = [v for v in (self.fault, self.stall, self.stall_error) if v is not None]
        if len(set(dis)) != len(dis):
            raise ParameterError(f"QUBE channels fault, stall and stall_error must differ, got {dis}")
        if self.tach is not None and self.tach == self.pendulum_tach:
            raise ParameterError(f"QUBE channels tach and pendulum_tach are both {self.tach}")
        return self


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


def _const(qh: Any, group: str, name: str, default: int) -> int:
    """A constant of the API (``DigitalState.LOW``, ``Clock.HARDWARE_CLOCK_0``, ...), or C's value."""
    return int(getattr(getattr(qh, group, None), name, default))


def parse_card_options(text: str) -> str:
    """The QUBE-Servo 3's card-specific options, checked against :data:`CARD_OPTIONS`.

    Parameters
    ----------
    text : str
        ``name=value;...`` (empty: Quanser's defaults).

    Returns
    -------
    str
        Every option, Quanser's defaults where not given, in the form ``set_card_specific_options`` takes.

    Raises
    ------
    ParameterError
        An unknown name, a value out of range (``pwm_en`` must stay 0), min above max diode compensation.

    Examples
    --------
    >>> parse_card_options("deadband_compensation=0.5").split(";")[:2]
    ['deadband_compensation=0.5', 'pwm_en=0']
    """
    got: dict[str, float] = {}
    for item in filter(None, (p.strip() for p in text.split(";"))):
        name, eq, value = item.partition("=")
        if not eq or name.strip() not in CARD_OPTIONS:
            raise ParameterError(f"--card-options: {item!r} is not NAME=VALUE with NAME one of {list(CARD_OPTIONS)}")
        lo, hi, _ = CARD_OPTIONS[name.strip()]
        try:
            v = float(value)
        except ValueError:
            raise ParameterError(f"--card-options: {name.strip()} must be a number, got {value!r}") from None
        if not lo <= v <= hi:
            rule = (
                "0 (voltage mode; furutalab converts torque to volts)"
                if name.strip() == "pwm_en"
                else f"in [{lo:g}, {hi:g}]"
            )
            raise ParameterError(f"--card-options: {name.strip()} must be {rule}, got {value.strip()}")
        got[name.strip()] = v
    opts = {k: got.get(k, d) for k, (_, _, d) in CARD_OPTIONS.items()}
    if opts["min_diode_compensation"] > opts["max_diode_compensation"]:
        raise ParameterError(f"--card-options: min_diode_compensation {opts['min_diode_compensation']:g} exceeds "
                             f"max_diode_compensation {opts['max_diode_compensation']:g}")  # fmt: skip
    return ";".join(f"{k}={v:g}" for k, v in opts.items())


_INT_KEYS = {f.name for f in fields(QubeChannels)}


def parse_qube(spec: str) -> dict[str, Any]:
    """``qube2`` / ``qube3`` with optional ``:KEY=VALUE,...`` as :class:`QubeDevice`'s keyword arguments.

    Parameters
    ----------
    spec : str
        The ``--device`` string.

    Returns
    -------
    dict
        ``model``, ``channels`` and those of ``identifier``, ``clock``, ``counts``, ``signs`` given.

    Raises
    ------
    ParameterError
        One line naming the key, the rule and what was given.

    Notes
    -----
    Keys: ``id`` (the board identifier, e.g. ``0`` or ``0@tcpip://localhost:18923`` for Quanser's virtual
    QUBE), ``clock`` (``hardware`` or ``host``), ``counts`` (``N`` or ``ARM/PEND`` counts per revolution),
    ``signs`` (``ARM/PEND``, each +1 or -1) and the channels of :class:`QubeChannels` (a number, or ``none``).

    Examples
    --------
    >>> kw = parse_qube("qube3:id=1,tach=none,counts=2048/4096")
    >>> kw["identifier"], kw["channels"].tach, kw["counts"]
    ('1', None, (2048, 4096))
    """
    model, _, rest = spec.partition(":")
    if model not in BOARDS:
        raise ParameterError(f"--device must start with one of {sorted(BOARDS)} for a QUBE, got {spec!r}")
    kw: dict[str, Any] = {"model": model}
    ch = QubeChannels(pendulum_tach=14001 if model == "qube3" else None)
    for item in filter(None, rest.split(",")):
        key, eq, val = item.partition("=")
        if not eq or not val:
            raise ParameterError(f"--device {model}: {item!r} is not KEY=VALUE")
        if key == "id":
            kw["identifier"] = val
        elif key == "clock":
            if val not in ("hardware", "host"):
                raise ParameterError(f"--device {model}: clock must be 'hardware' or 'host', got {val!r}")
            kw["clock"] = val
        elif key in ("counts", "signs"):
            kw[key] = _pair_of(model, key, val)
        elif key in _INT_KEYS:
            ch = replace(ch, **{key: _channel(model, key, val)})  # type: ignore[arg-type]
        else:
            raise ParameterError(f"--device {model}: unknown key {key!r}; keys are id, clock, counts, signs, "
                                 f"{', '.join(sorted(_INT_KEYS))}")  # fmt: skip
    try:
        kw["channels"] = ch.check()
    except ParameterError as exc:
        raise ParameterError(f"--device {model}: {exc}") from None
    return kw


def _channel(model: str, key: str, val: str) -> int | None:
    if val == "none" and key not in ("motor", "enable", "arm_encoder", "pendulum_encoder"):
        return None
    if not val.isdigit():
        raise ParameterError(f"--device {model}: {key} must be a channel number >= 0"
                             f"{' or none' if key not in ('motor', 'enable') else ''}, got {val!r}")  # fmt: skip
    return int(val)


def _pair_of(model: str, key: str, val: str) -> tuple[int, int]:
    parts = val.split("/")
    try:
        a, b = (int(parts[0]), int(parts[-1])) if len(parts) in (1, 2) else (0, 0)
    except ValueError:
        a = b = 0
    ok = (a in (1, -1) and b in (1, -1)) if key == "signs" else (a > 0 and b > 0 and len(parts) in (1, 2))
    if not ok or len(parts) not in (1, 2):
        rule = "ARM/PEND, each 1 or -1" if key == "signs" else "N or ARM/PEND, positive integers"
        raise ParameterError(f"--device {model}: {key} must be {rule}, got {val!r}")
    return a, b


class QubeDevice:
    """A QUBE-Servo 2 (``"qube2"``) or 3 (``"qube3"``) as a :class:`~furutalab.hw.devices.Device`.

    Parameters
    ----------
    model : str
        ``"qube2"`` or ``"qube3"``.
    rig : Rig, optional
        The motor model and torque limit (below); default: the model's preset.
    identifier : str
        The board's (``"0"``, or ``"0@tcpip://localhost:18923"`` for a virtual QUBE).
    signs : (int, int)
        The encoders' directions (+1 or -1) relative to ``theta`` and ``phi``.
    watchdog_s : float
        The HIL watchdog's timeout [s].
    counts : (int, int)
        The encoders' counts per revolution.
    channels : QubeChannels, optional
        The HIL channels (default: Quanser's, with the pendulum's tachometer on the QUBE-Servo 3).
    card_options : str, optional
        The QUBE-Servo 3's card-specific options (:func:`parse_card_options`; None: Quanser's defaults).
    clock : str
        ``"hardware"``: the reader task on the card's clock (falling back to the host's); ``"host"``: immediate
        reads.
    rate : float
        The reader task's sampling rate [Hz] (the loop's).

    Notes
    -----
    ``rig`` gives the motor model (``R_a``, ``K_t``, ``K_b``, ``V_s``) and the torque limit
    ``K_t min(I_max, V_s / R_a)``, the one the controller is designed for (``furutalab run`` builds it so) and the
    safety layer enforces; the QUBE-Servo 3's default is the identified preset ``qube-servo-3-identified``. Each
    period is one read of every input (encoders, current, amplifier-fault and stall flags, tachometers: a
    ``task_read`` of the hardware-clocked reader task, or one ``HIL.read``) and one ``write_analog`` plus a reload
    of the HIL watchdog: if the host stops (a hang, a kill) for ``watchdog_s``, the card itself sets the motor to
    0 V and the amplifier's enable low. The amplifier-fault and stall inputs and an expired watchdog are reported
    as the status bits ``fault``, ``stall`` and ``hil_watchdog`` of :data:`furutalab.hw.devices.STATUS`, which trip
    the run.
    """

    def __init__(
        self, model: str = "qube3", *, rig: Any = None, identifier: str = "0", signs: tuple[int, int] = (1, 1),
        watchdog_s: float = 0.1, counts: tuple[int, int] = (COUNTS, COUNTS), channels: QubeChannels | None = None,
        card_options: str | None = None, clock: str = "hardware", rate: float = 1000.0,
    ) -> None:  # fmt: skip
        from furutalab.plant.rig import Rig

        if model not in BOARDS:
            raise DeviceError(f"model must be one of {sorted(BOARDS)}, got {model!r}")
        if clock not in ("hardware", "host"):
            raise DeviceError(f"clock must be 'hardware' or 'host', got {clock!r}")
        if card_options is not None and model != "qube3":
            raise DeviceError("--card-options: only the QUBE-Servo 3 (qube3) takes card-specific options")
        self.model, self.identifier, self.signs, self.watchdog_s = model, identifier, signs, float(watchdog_s)
        self.counts, self.clock, self.rate = counts, clock, float(rate)
        self.ch = (channels or QubeChannels(pendulum_tach=14001 if model == "qube3" else None)).check()
        self.card_options = parse_card_options(card_options or "") if model == "qube3" else None
        self.rig = rig or Rig.preset("qube-servo-3-identified" if model == "qube3" else "qube-servo-2")
        hw = self.rig.hardware
        self.torque_limit = hw.K_t * min(hw.I_max, hw.V_s / hw.R_a)
        self.name = model
        self.card: Any = None
        self.task: Any = None
        self.clocked = False
        self.clock_source = "host"
        self.tick = -1  # the card's index of the last sample read (reader task)
        self._overflows = self._reads = 0
        self._enabled = False
        self._expired = False
        self._tach = 0.0
        self._qh: Any = None
        c = self.ch
        other = [v for v in (c.tach, c.pendulum_tach) if v is not None]
        di = [v for v in (c.fault, c.stall, c.stall_error) if v is not None]
        self._ch = {"ai": array.array("I", [c.current] if c.current is not None else []),
                    "enc": array.array("I", [c.arm_encoder, c.pendulum_encoder]), "di": array.array("I", di),
                    "other": array.array("I", other), "ao": array.array("I", [c.motor]),
                    "do": array.array("I", [c.enable])}  # fmt: skip
        self._buf: dict[str, Any] = {"ai": array.array("d", [0.0] * len(self._ch["ai"])),
                                     "enc": array.array("i", [0, 0]), "di": array.array("b", [0] * len(di)),
                                     "other": array.array("d", [0.0] * len(other))}  # fmt: skip
        self._di_bits = self._status_map()

    def _status_map(self) -> list[int]:
        from furutalab.hw.devices import STATUS

        c = self.ch
        return [STATUS["fault"] if v == c.fault else STATUS["stall"]
                for v in (c.fault, c.stall, c.stall_error) if v is not None]  # fmt: skip

    def open(self) -> None:
        """Open the board: its options, 0 V, the amplifier off, the watchdog, the encoders zeroed, the reader task.

        The HIL watchdog's expiration states are 0 V and the enable low; the reader task falls back to the host's
        clock on a card without one.

        Raises
        ------
        DeviceError
            The board cannot be opened (or the SDK is missing).
        """
        qh = self._qh = _hil()
        try:
            self.card = qh.HIL(BOARDS[self.model], self.identifier)
        except Exception as exc:  # HILError: no board, busy, driver
            raise DeviceError(
                f"cannot open the {self.model} ({BOARDS[self.model]} #{self.identifier}): {exc}"
            ) from None
        c = self._ch
        if self.card_options is not None:
            self.card.set_card_specific_options(self.card_options, int(getattr(qh, "MAX_STRING_LENGTH", 1024)))
        self._write_voltage(0.0)
        self.card.write_digital(c["do"], 1, array.array("b", [0]))
        # the HIL watchdog: on expiry the card itself drives 0 V and disables the amplifier
        self.card.watchdog_set_analog_expiration_state(c["ao"], 1, array.array("d", [0.0]))
        self.card.watchdog_set_digital_expiration_state(
            c["do"], 1, array.array("i", [_const(qh, "DigitalState", "LOW", 0)])
        )
        # calibrate: theta = 0 where the arm is, phi = pi with the pendulum hanging at rest
        self.card.set_encoder_counts(c["enc"], 2, array.array("i", [0, 0]))
        self._led(0.0, 0.0, 1.0)
        if self.clock == "hardware":
            self._start_task(qh)
        self.card.watchdog_start(self.watchdog_s)

    def _start_task(self, qh: Any) -> None:
        """The reader task on the card's timer, overwriting on overflow; on a card without tasks, the host's clock."""
        c = self._ch
        try:
            self.task = self.card.task_create_reader(TASK_BUFFER, c["ai"], len(c["ai"]), c["enc"], 2, c["di"],
                                                     len(c["di"]), c["other"], len(c["other"]))  # fmt: skip
        except Exception as exc:  # HILError: the card has no reader tasks
            self.clock_source = f"host (the {self.model} has no hardware-clocked reader task: {exc})"
            return
        try:
            mode = _const(qh, "BufferOverflowMode", "OVERWRITE_ON_OVERFLOW", 1)
            self.card.task_set_buffer_overflow_mode(self.task, mode)
        except Exception as exc:  # noqa: BLE001 - the default mode fails the run on any 2-period hiccup of the host
            self.card.task_delete(self.task)
            self.task = None
            self.clock_source = f"host (the {self.model}'s reader task cannot overwrite on overflow: {exc})"
            return
        infinite = int(getattr(getattr(qh, "HIL", None), "INFINITE", 2**32 - 1))
        self.card.task_start(self.task, _const(qh, "Clock", "HARDWARE_CLOCK_0", 0), self.rate, infinite)
        self.clocked = True
        self.clock_source = f"hardware (HIL reader task on HARDWARE_CLOCK_0 at {self.rate:g} Hz, overwrite on overflow)"

    def _write_voltage(self, v: float) -> None:
        self.card.write_analog(self._ch["ao"], 1, array.array("d", [v]))

    def _led(self, r: float, g: float, b: float) -> None:
        if self.ch.led is not None:
            led = self.ch.led
            self.card.write_other(array.array("I", [led, led + 1, led + 2]), 3, array.array("d", [r, g, b]))

    def _read_inputs(self) -> None:
        c, b = self._ch, self._buf
        try:
            if self.clocked:
                self.card.task_read(self.task, 1, b["ai"], b["enc"], b["di"], b["other"])
                self._reads += 1
                self._overflows = int(self.card.task_get_buffer_overflows(self.task))
                self.tick = self._reads + self._overflows - 1
            else:
                self.card.read(c["ai"], len(c["ai"]), c["enc"], 2, c["di"], len(c["di"]), c["other"],
                               len(c["other"]), b["ai"], b["enc"], b["di"], b["other"])  # fmt: skip
        except Exception as exc:  # HILError: a lost board, a buffer overflow in error mode
            raise DeviceError(f"the {self.model}'s HIL read failed: {exc}") from None

    def read(self) -> Sample:
        """One sample of every input (with the reader task: the card's next one, waited for).

        Returns
        -------
        Sample
            Angles, current, the arm's tachometer rate, and the status bits (fault, stall, HIL watchdog).

        Raises
        ------
        DeviceError
            The HIL read failed (a lost board).
        """
        from furutalab.hw.devices import STATUS

        self._read_inputs()
        b, c = self._buf, self.ch
        other = list(b["other"])
        if c.tach is not None:
            self._tach = self.signs[0] * other.pop(0) * 2 * np.pi / self.counts[0]
        tach = self._tach if c.tach is not None else float("nan")
        status = (STATUS["enabled"] if self._enabled else 0) | (STATUS["hil_watchdog"] if self._expired else 0)
        for bit, v in zip(self._di_bits, b["di"], strict=True):
            status |= bit if v else 0
        th = self.signs[0] * b["enc"][0] * 2 * np.pi / self.counts[0]
        ph = np.pi + self.signs[1] * b["enc"][1] * 2 * np.pi / self.counts[1]
        cur = float(b["ai"][0]) if c.current is not None else float("nan")
        t = self.tick / self.rate if self.clocked else 0.0
        return Sample(t, float(th), float(ph), True, cur, float(tach), status)

    def write(self, u: float) -> None:
        """The torque as a voltage (back-EMF compensated from the tachometer), and the watchdog's reload.

        Parameters
        ----------
        u : float
            [N m]; 0 V while disabled.
        """
        hw = self.rig.hardware
        v = hw.R_a * float(u) / hw.K_t + hw.K_b * self._tach if self._enabled else 0.0
        self._write_voltage(float(np.clip(v, -hw.V_s, hw.V_s)))
        if not self.card.watchdog_reload():  # False: it had expired (the outputs are in their expiration states)
            self._expired = True

    def startup_samples(self, n: int) -> list[Sample]:
        """Samples a millisecond apart (the card's periods with the reader task), each followed by 0 V.

        Parameters
        ----------
        n : int
            How many.

        Returns
        -------
        list of Sample
            The samples.
        """
        import time

        out = []
        for _ in range(n):
            out.append(self.read())
            self.write(0.0)
            if not self.clocked:
                time.sleep(1e-3)
        return out

    def enable(self) -> None:
        """The amplifier's enable high; the LED green."""
        self.card.write_digital(self._ch["do"], 1, array.array("b", [1]))
        self._enabled = True
        self._led(0.0, 1.0, 0.0)

    def disable(self) -> None:
        """0 V, the amplifier's enable low; the LED red."""
        self._enabled = False
        if self.card is not None:
            self._write_voltage(0.0)
            self.card.write_digital(self._ch["do"], 1, array.array("b", [0]))
            self._led(1.0, 0.0, 0.0)

    def close(self) -> None:
        """Disable, stop and delete the reader task, stop the watchdog, close the board."""
        if self.card is not None:
            self.disable()
            if self.task is not None:
                self.card.task_stop(self.task)
                self.card.task_delete(self.task)
                self.task = None
            self.card.watchdog_stop()
            self.card.close()
            self.card = None

    def counters(self) -> dict[str, int]:
        """The reader task's counter.

        Returns
        -------
        dict
            ``task_overflows``: samples the host was too late for (empty without the task).
        """
        return {"task_overflows": self._overflows} if self.clocked else {}
