"""An emulated unknown rig (docs/bringup.md): a rig drawn at random around a preset, behind the serial firmware
emulator, with an emulated operator's hand for the bring-up's hand steps.

:func:`draw_rig` draws the hidden truth from a seed: independent uniform relative errors ``U(-spread, spread)``
(20 % by default) on the inertias ``J_arm`` and ``J_pen``, the damping ``c`` and ``b_p``, the arm's Coulomb
friction, the encoder cable's stiffness and rest angle, and the motor's resistance and torque constant, with the
real-rig effects on (a rig without a cable or end stops gets the identified QUBE-Servo 3's, scaled to its arm).
The masses and lengths (``m``, ``R``, ``l``, ``g``) stay the datasheet's: a lab measures them with a scale and a
ruler. :class:`UnknownRigEmulator` plays that rig on a pseudo-terminal; the caller keeps the truth (the
bring-up only ever sees the port). Its hand takes the positions a bring-up asks of an operator
(:data:`HANDS`): it is told, before the host opens each session, what the next step needs.
"""

from __future__ import annotations

import multiprocessing as mp
import time
from typing import Any

import numpy as np

from furutalab.errors import ParameterError
from furutalab.hw.emulator import RigEmulator

__all__ = ["draw_rig", "truth_values", "UnknownRigEmulator", "HANDS", "SPREAD"]

#: the default relative spread of the drawn parameters
SPREAD = 0.2
#: the hand positions: (code, what the hand does after the host's ZERO, how the motor is wired)
HANDS = {
    "hang": 0,  # the pendulum hangs at rest, the arm free, the amplifier connected
    "free-oscillation": 1,  # the arm held still, the pendulum deflected, released when the run starts
    "cable-return": 2,  # the motor disconnected, the arm pushed aside, released a moment after the run starts
    "raise": 3,  # the pendulum lifted near upright and held until the amplifier is enabled
}
_DRAWN = ("J_arm", "J_pen", "c", "b_p", "T_arm", "k_cable", "theta_rest", "R_m", "k_m")


def _effects(base: Any) -> Any:
    """``base`` with a cable and end stops (the identified QUBE-Servo 3's, the cable scaled to the arm)."""
    from furutalab.plant.rig import Rig
    from furutalab.plant.rig_effects import Cable

    q = Rig.preset("qube-servo-3-identified")
    hw = base.hardware
    ch: dict[str, Any] = {}
    if hw.cable is None:
        assert q.hardware.cable is not None
        k = q.hardware.cable.stiffness * base.params.E / q.params.E  # the QUBE's cable frequency
        ch["cable"] = Cable(k, q.hardware.cable.rest)
    if hw.stops is None:
        ch["stops"] = q.hardware.stops
    if base.params.c == 0.0:
        return Rig(base.params.replace(c=q.params.c * base.params.E / q.params.E), hw.replace(**ch))
    return Rig(base.params, hw.replace(**ch))


def truth_values(rig: Any) -> dict[str, float]:
    """The values of a rig that an identification may estimate, by the identification's names.

    Parameters
    ----------
    rig : Rig
        The rig.

    Returns
    -------
    dict
        ``J_arm``, ``J_pen``, ``c``, ``b_p``, ``E = J_arm + m R^2``, ``R_m``, ``k_m``, ``T_arm``, the cable's
        ``k_cable`` and ``theta_rest``, the ratios ``k/E``, ``c/E`` and ``T_arm/E`` the cable return identifies,
        and ``G = J_pen + m l^2``, ``mgl/G`` and ``b_p/G`` the free oscillation identifies.

    Examples
    --------
    >>> v = truth_values(draw_rig(0, spread=0.0))
    >>> bool(abs(v["k/E"] * v["E"] - v["k_cable"]) < 1e-15)
    True
    """
    p, hw = rig.params, rig.hardware
    v = {"J_arm": p.J_arm, "J_pen": p.J_pen, "c": p.c, "b_p": p.b_p, "E": p.E, "R_m": hw.R_a, "k_m": hw.K_t}
    if hw.cable is not None:
        v.update(k_cable=hw.cable.stiffness, theta_rest=hw.cable.rest, **{"k/E": hw.cable.stiffness / p.E})
    v["c/E"] = p.c / p.E
    v["T_arm"] = hw.friction.T_c if hw.friction is not None else 0.0
    v["T_arm/E"] = v["T_arm"] / p.E
    G = p.J_pen + p.m * p.l**2  # the hanging pendulum's inertia about its pivot
    v.update(G=G, **{"mgl/G": p.m * p.g * p.l / G, "b_p/G": p.b_p / G})
    return {k: float(x) for k, x in v.items()}


def draw_rig(seed: int, preset: str = "qube-servo-3", spread: float = SPREAD) -> Any:
    """The hidden rig of a seed: a preset with the real-rig effects on and its parameters drawn around it.

    Parameters
    ----------
    seed : int
        The draw's seed (:func:`numpy.random.default_rng`).
    preset : str
        The rig preset it is drawn around.
    spread : float
        The relative errors are independent and uniform in ``[-spread, spread]``, in [0, 1).

    Returns
    -------
    Rig
        The preset with a cable and end stops (the identified QUBE-Servo 3's, the cable scaled to the arm, where
        it has none) and ``J_arm``, ``J_pen``, ``c``, ``b_p``, the arm's Coulomb friction, the cable's stiffness
        and rest angle, the motor's resistance and torque constant each off by its drawn error.

    Raises
    ------
    ParameterError
        If ``spread`` is outside [0, 1) or ``preset`` is not a preset.

    Examples
    --------
    >>> from furutalab.plant.rig import Rig
    >>> rig = draw_rig(1)
    >>> r = rig.params.J_pen / Rig.preset("qube-servo-3").params.J_pen
    >>> bool(0.8 <= r <= 1.2) and rig.hardware.cable is not None and rig.hardware.stops is not None
    True
    >>> draw_rig(1) == draw_rig(1)
    True
    """
    from furutalab.plant.friction import ArmFriction
    from furutalab.plant.rig import Rig
    from furutalab.plant.rig_effects import Cable

    if not 0.0 <= spread < 1.0:
        raise ParameterError(f"spread must be in [0, 1), got {spread!r}")
    base = _effects(Rig.preset(preset))
    e = dict(zip(_DRAWN, 1.0 + np.random.default_rng(int(seed)).uniform(-spread, spread, len(_DRAWN)), strict=True))
    p, hw = base.params, base.hardware
    p = p.replace(J_arm=p.J_arm * e["J_arm"], J_pen=p.J_pen * e["J_pen"], c=p.c * e["c"], b_p=p.b_p * e["b_p"])
    assert hw.cable is not None
    ch: dict[str, Any] = {"cable": Cable(hw.cable.stiffness * e["k_cable"], hw.cable.rest * e["theta_rest"]),
                          "R_a": hw.R_a * e["R_m"], "K_t": hw.K_t * e["k_m"], "K_b": hw.K_b * e["k_m"]}  # fmt: skip
    if hw.friction is not None:
        f = hw.friction
        ch["friction"] = ArmFriction(f.kind, T_c=f.T_c * e["T_arm"], T_s=f.T_s * e["T_arm"], v_eps=f.v_eps)
    return Rig(p, hw.replace(**ch))


class UnknownRigEmulator(RigEmulator):
    """The firmware emulator (:class:`~furutalab.hw.emulator.RigEmulator`) on a drawn rig, with a hand.

    :meth:`hand` sets what the emulated operator does at the host's next session (a key of :data:`HANDS`) and
    where: ``x0`` is the state the hand sets after the host's ZERO (arm angle relative to that zero). While the
    hand holds the arm (``"free-oscillation"``) the rig is simulated with the arm locked; while the motor is
    disconnected (``"cable-return"``) with no motor current (commands are not applied). Before each session the
    hand brings the arm back to the middle of its range. The hand's orders cross into the firmware's process
    through shared memory, so ``process=True`` works.

    Parameters
    ----------
    rig : Rig
        The rig it plays (:func:`draw_rig`).
    **kw
        The emulator's keywords (``lockstep``, ``process``, ``dt``, ...); ``counts`` defaults to the rig's encoders.
    """

    def __init__(self, rig: Any, **kw: Any) -> None:
        from furutalab.hw.devices import SimDevice
        from furutalab.ident.configs import arm_locked
        from furutalab.plant.rig import Rig, RigParams

        self._sims: dict[int, Any] = {}
        self._mode = HANDS["hang"]
        self._hold_s = 0.0
        self._release_at: float | None = None
        self._held = True
        self._order = mp.get_context("fork").Array("d", [float(HANDS["hang"]), 0.0, np.pi, 0.0, 0.0, 0.0])
        kw.setdefault("counts", rig.hardware.encoder_counts or (4096, 4096))
        super().__init__(rig, **kw)  # sets self.sim: the connected rig
        hw = rig.hardware
        locked = Rig(arm_locked(rig.params), RigParams.ideal().replace(pendulum_friction=hw.pendulum_friction))
        open_circuit = Rig(rig.params, hw.replace(actuator="ideal", dac_bits=None, delay_samples=0, noise_std=0.0,
                                                 encoder_counts=None))  # fmt: skip
        for mode, r in ((HANDS["free-oscillation"], locked), (HANDS["cable-return"], open_circuit)):
            self._sims[mode] = SimDevice(r, dt=self.dt, x0=self.x0, lockstep=True)

    # the active simulated rig: the base class reads and writes self.sim
    @property
    def sim(self) -> Any:
        """The simulated rig in the hand's present configuration (a :class:`~furutalab.hw.devices.SimDevice`)."""
        return self._sims[self._mode if self._mode in self._sims else HANDS["hang"]]

    @sim.setter
    def sim(self, value: Any) -> None:
        self._sims[HANDS["hang"]] = value

    @property
    def held(self) -> bool:
        """The hand still holds the rig (until enabled, and ``hold_s`` after it for a cable return)."""
        if self._held:
            return True
        return self._release_at is not None and time.perf_counter() < self._release_at

    @held.setter
    def held(self, value: bool) -> None:
        if self._held and not value and self._hold_s > 0:
            self._release_at = time.perf_counter() + self._hold_s
        self._held = bool(value)

    def hand(self, action: str, x0: Any = (0.0, np.pi, 0.0, 0.0), hold_s: float = 0.0) -> None:
        """Tell the hand what to do at the host's next session.

        Parameters
        ----------
        action : str
            A key of :data:`HANDS`.
        x0 : sequence of 4 floats
            The state the hand sets after the host's ZERO (arm angle from that zero) [rad, rad/s].
        hold_s : float
            For a cable return: how long the hand holds the arm after the amplifier is enabled [s].
        """
        if action not in HANDS:
            raise ParameterError(f"hand action must be one of {sorted(HANDS)}, got {action!r}")
        self._order[:] = [float(HANDS[action]), *map(float, x0), float(hold_s)]

    def start(self) -> UnknownRigEmulator:
        """Start the firmware (every simulated configuration opened first).

        Returns
        -------
        UnknownRigEmulator
            ``self``.
        """
        for s in self._sims.values():
            s.open()
            s.enable()
        super().start()
        return self

    def _switch(self, mode: int) -> None:
        old = self.sim
        self._mode = mode
        new = self.sim
        if new is not old:
            new.x[:] = 0.0
            new.x[:4] = old.x[:4]
            new.k = old.k
        new.x[0], new.x[2] = 0.0, 0.0  # the hand centres the arm before each session

    def _run(self) -> None:
        if self.process:  # the forked firmware ends with the default action, whatever the host's handler
            import signal

            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        super()._run()

    def _frame(self, fr: Any) -> bool:
        from furutalab.hw import protocol as pr

        if (
            fr.kind == pr.HELLO
            and len(fr.payload) == 2
            and fr.payload not in (b"\0\0", self.session.to_bytes(2, "little"))
        ):
            o = list(self._order[:])
            self._switch(int(o[0]))
            self.x0 = np.array(o[1:5])
            self._hold_s = o[5] if int(o[0]) == HANDS["cable-return"] else 0.0
            self._release_at = None
        applied = super()._frame(fr)
        if self._mode == HANDS["cable-return"]:
            self.sim.write(0.0)  # the motor is disconnected: nothing the host sends reaches it
        return applied
