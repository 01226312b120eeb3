"""The device interface and the simulated device (docs/hardware.md, "Devices").

Every device speaks SI units and furutalab's conventions: the arm angle ``theta`` and the pendulum angle ``phi``
in rad, ``phi = 0`` upright and ``phi = pi`` hanging, positive torque turning the arm towards positive
``theta``. A device is calibrated at :meth:`Device.open` with the pendulum hanging at rest: the pendulum
encoder's count there is ``phi = pi``, the arm's is ``theta = 0``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from furutalab.errors import ParameterError

__all__ = ["Sample", "Device", "SimDevice", "DeviceError", "STATUS", "FAULT_BITS"]

#: status bits of a :class:`Sample`. The low five are the serial firmware's own (furutalab.hw.protocol); the
#: others are set by the host-side device from what it observes (docs/hardware.md, "Faults")
STATUS = {
    "enabled": 1, "watchdog": 2, "fault": 4, "estop": 8, "stale_command": 16, "stall": 32, "not_enabled": 64,
    "echo_lag": 128, "session": 256, "hil_watchdog": 512,
}  # fmt: skip
#: the bits that trip a run, and what the trip says
FAULT_BITS = {
    "watchdog": "the device's watchdog disabled the amplifier",
    "fault": "the amplifier reports a fault",
    "estop": "the emergency stop is pressed",
    "stall": "the amplifier reports a stall",
    "not_enabled": "the amplifier is not enabled although enabling was asked and acknowledged",
    "echo_lag": "the device's echo of the command sequence lags",
    "session": "the device left the session (reset, or another host)",
    "hil_watchdog": "the HIL watchdog expired",
}


class DeviceError(ParameterError):
    """A device that cannot be opened or does not answer."""


@dataclass(frozen=True)
class Sample:
    """One reading of a device.

    Parameters
    ----------
    t : float
        Time on the device's clock [s].
    theta, phi : float
        The arm's and the pendulum's angles [rad] (``phi = 0`` upright).
    fresh : bool
        False: no new sample this period; the fields are the last sample's.
    current : float
        The motor current [A] (NaN: not measured).
    tach : float
        The arm's rate from a tachometer [rad/s] (NaN: none).
    status : int
        :data:`STATUS` bits.
    """

    t: float
    theta: float
    phi: float
    fresh: bool = True
    current: float = float("nan")  # motor current [A]
    tach: float = float("nan")  # arm rate from a tachometer [rad/s]
    status: int = 0  # device status flags (furutalab.hw.protocol.STATUS for the serial rig)


@runtime_checkable
class Device(Protocol):
    """What the real-time loop drives: a ``name``, a ``torque_limit`` [N m] and the methods below.

    Parameters
    ----------
    *args, **kwargs
        A protocol is not instantiated; devices implement it (:class:`SimDevice`,
        :class:`~furutalab.hw.serial_rig.SerialDevice`, :class:`~furutalab.hw.qube.QubeDevice`).

    Examples
    --------
    >>> import furutalab as fl
    >>> isinstance(SimDevice(fl.Rig.preset("paper-rig")), Device)
    True
    """

    name: str
    torque_limit: float

    def open(self) -> None:
        """Connect and calibrate (with the pendulum hanging at rest: ``theta = 0``, ``phi = pi``), amplifier off."""

    def close(self) -> None:
        """Amplifier off, disconnect."""

    def read(self) -> Sample:
        """The newest sample, never waiting past the period (a missing one comes back with ``fresh=False``).

        Returns
        -------
        Sample
            The reading.
        """

    def write(self, u: float) -> None:
        """Command the torque ``u``.

        Parameters
        ----------
        u : float
            [N m], converted by the device to its units.
        """

    def startup_samples(self, n: int) -> list[Sample]:
        """Samples for the start-up check, the amplifier off (each may be awaited longer than a period).

        Parameters
        ----------
        n : int
            How many.

        Returns
        -------
        list of Sample
            The samples.
        """

    def enable(self) -> None:
        """Enable the amplifier."""

    def disable(self) -> None:
        """Zero command, amplifier off."""


class SimDevice:
    """Any rig preset as a device: the simulated rig's sensing, DAC, delay and plant step.

    Parameters
    ----------
    rig : Rig
        The simulated rig.
    dt : float
        The period [s].
    x0 : array_like
        The state ``(theta, phi, theta', phi')`` the simulated hand holds the rig at until first enabled.
    substeps : int, optional
        Integration substeps per period (default: the rig's minimum, at least 5).
    seed : int
        The rig's noise seed.
    lockstep : bool
        See below.
    name : str
        The device's name (the summary's ``device``).

    Notes
    -----
    ``lockstep=True`` advances the plant by exactly one period per :meth:`read` (after the first), with no wall
    clock, so that a run equals :func:`furutalab.simulate` on the same rig; ``lockstep=False`` advances it by the
    wall-clock time elapsed since the previous read, in whole periods (the command held meanwhile). Until the
    amplifier is first enabled the rig is held at ``x0`` (a hand holding the pendulum for the start-up check;
    :meth:`hold` moves the hand) and the plant does not advance, so the gap between the start-up check and the
    first period is not simulated.
    """

    def __init__(
        self, rig: Any, *, dt: float = 1e-3, x0: Any = (0.0, np.pi, 0.0, 0.0), substeps: int | None = None,
        seed: int = 0, lockstep: bool = True, name: str = "sim",
    ) -> None:  # fmt: skip
        from furutalab.plant.rig import min_substeps, rig_vector
        from furutalab.sim.engine import plant_array

        self.rig, self.dt, self.lockstep, self.name = rig, float(dt), lockstep, name
        self.x0 = np.asarray(x0, float)
        self.substeps = substeps or max(5, min_substeps(rig.hardware, dt))
        self.torque_limit = rig.hardware.torque_limit
        self._pv = plant_array(rig.params, rig.hardware.friction)
        self._rv = rig_vector(rig.hardware, seed, rig.payload, rig.params)
        self._dist = np.zeros((self.substeps, 2))  # no disturbance (advance_rig reads rows k * nsub + j; k = 0)
        self.enabled = False
        self.is_open = False
        self.calls: list[str] = []

    def open(self) -> None:
        """The plant at ``x0``, held; the compiled kernels loaded."""
        from furutalab.plant.rig import NX_RIG

        self.x = np.zeros(NX_RIG)
        self.x[:4] = self.x0
        self.k = -1
        self.pending = 0.0
        self.u_cmd = 0.0
        self.u = 0.0
        self._t_wall = time.perf_counter()
        self.applied = 0.0
        self.held = True
        self.is_open = True
        self.calls.append("open")
        self.warm()

    def hold(self, x: Any) -> None:
        """The simulated hand places the rig at a state and holds it there until the amplifier is first enabled.

        Parameters
        ----------
        x : array_like
            ``(theta, phi, theta', phi')``, e.g. the pendulum lifted to upright.
        """
        if not self.held:
            raise DeviceError("the rig is no longer held: the amplifier was enabled")
        self.x0 = np.asarray(x, float)
        self.x[:4] = self.x0

    def warm(self) -> None:
        """Load the compiled kernels now, not in the first period of the loop."""
        from furutalab.plant.rig import NX_RIG, dac, sense
        from furutalab.sim.engine import advance_rig, payload_arg

        x = self.x.copy() if hasattr(self, "x") else np.zeros(NX_RIG)
        x[:4] = self.x0
        advance_rig(x, dac(0.0, self._rv), self._dist, 0, self.dt, self.substeps, self._pv, self._rv,
                    payload_arg(self._rv))  # fmt: skip
        sense(x, self._rv, 0, 0, np.empty(2))

    def _advance(self) -> None:
        from furutalab.plant.rig import ACT_IDEAL, R_MODE, dac
        from furutalab.sim.engine import advance_rig, payload_arg

        q = dac(self.u if self.enabled else 0.0, self._rv)
        if self.rig.hardware.delay_samples:
            self.u_cmd, self.pending = self.pending, q
        else:
            self.u_cmd = q
        ok, _ = advance_rig(self.x, self.u_cmd, self._dist, 0, self.dt, self.substeps, self._pv, self._rv,
                            payload_arg(self._rv))  # fmt: skip
        if not ok:
            raise DeviceError("the simulated rig diverged")
        self.applied = self.u_cmd if self._rv[R_MODE] == ACT_IDEAL else self.x[4]

    def read(self) -> Sample:
        """Advance the plant (one period in lock-step; the wall-clock periods elapsed otherwise) and sense it.

        Returns
        -------
        Sample
            The reading.
        """
        from furutalab.plant.rig import sense

        if not self.is_open:
            raise DeviceError("read() before open()")
        if self.held and self.enabled:  # the hand lets go: the first sample of the run is the held state
            self.held = False
            self.k = -1
        steps = 1
        if self.held or self.k < 0:  # held, or the first sample after the hand let go: no time has passed
            steps = 0
            self._t_wall = time.perf_counter()
        elif not self.lockstep:
            now = time.perf_counter()
            steps = max(int((now - self._t_wall) / self.dt + 0.5), 1)
            self._t_wall += steps * self.dt
        for _ in range(steps):
            self._advance()
            self.k += 1
        if self.k < 0:
            self.k = 0
        y = np.empty(2)
        sense(self.x, self._rv, 0, self.k, y)
        cur = (self.x[4] / self.rig.hardware.K_t) if self.rig.hardware.actuator != "ideal" else float("nan")
        return Sample(self.k * self.dt, float(y[0]), float(y[1]), True, float(cur), float(self.x[2]))

    def write(self, u: float) -> None:
        """Hold the torque ``u`` [N m] from the next period on (applied only while enabled).

        Parameters
        ----------
        u : float
            [N m].
        """
        self.u = float(u)

    def startup_samples(self, n: int) -> list[Sample]:
        """The start-up check's samples: the present reading ``n`` times.

        The simulated hand holds the rig at ``x0`` until the amplifier is enabled, so the run stays aligned with
        ``simulate()``.

        Parameters
        ----------
        n : int
            How many.

        Returns
        -------
        list of Sample
            The samples.
        """
        return [self.read() for _ in range(n)]

    def enable(self) -> None:
        """Enable the amplifier (the hand lets go)."""
        self.enabled = True
        self.calls.append("enable")

    def disable(self) -> None:
        """Zero command, amplifier off."""
        self.enabled = False
        self.u = 0.0
        self.calls.append("disable")

    def close(self) -> None:
        """Disable and close."""
        self.disable()
        self.is_open = False
        self.calls.append("close")
