"""The simulated rig: actuator, DAC, encoders, sensor noise and timing around the plant of Eq. (1).

What the controller sees on the rig is what it would see on hardware: quantised, noisy encoder angles
once per period, and its torque command reaches the arm through a DAC, an optional one-sample
computation delay and a current-controlled (or voltage-driven) motor. The defaults, and why, are in
``docs/rig.md`` [chosen unless marked]:

======================  ======================================  ===============================
effect                  default                                  source
======================  ======================================  ===============================
actuator                current mode, 0.3 ms current-loop lag    chosen (docs/rig.md)
motor                   K_t = K_b = 0.5 N m/A, R_a = 2 Ohm,      chosen (docs/rig.md): a direct-drive
                        L_a = 2 mH, I_max = 8 A, V_s = 48 V      torque motor, 4 N m peak
DAC                     12 bit over +-K_t I_max (2 mN m)         chosen (docs/rig.md)
encoders                4096 counts/rev, both axes               lit. (US Digital S1, SRV02-E)
sensor noise            2e-4 rad (white, per sample)             chosen (docs/rig.md)
computation delay       1 sample                                 chosen (docs/rig.md)
arm friction            Karnopp, T_c = 0.10, T_s = 0.12 N m      chosen (docs/dob.md)
pendulum bearing        b_p = 5e-4 N m s/rad                     chosen (docs/dob.md; QUBE-Servo 2
                                                                 D_p [lit])
======================  ======================================  ===============================

Rig scenarios use 5 RK4 sub-steps per period (0.2 ms, docs/rig.md); the rig's actuator limit ``K_t I_max``
(with the back-EMF-dependent current limit) replaces ``Scenario.torque_limit``, which must stay at its default.

The paper's 100 rad/s, zeta = 0.7 sensor filter runs in the controller (a front-end block, see
:func:`furutalab.control.controllers.lpf_block`), so the same controller object runs on hardware.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, fields
from typing import Any, Literal

import numpy as np

from furutalab._jit import inline_kernel, kernel, scalar_kernel
from furutalab._validate import integer, real_scalar, replace_fields
from furutalab.catalog import DATA_RIG_NAMES
from furutalab.catalog import rig_names as rig_names  # re-exported: the names of RIG_PRESETS and DATA_PRESETS
from furutalab.errors import ParameterError
from furutalab.numerics.trig import log_normal, sincos
from furutalab.plant.friction import ArmFriction
from furutalab.plant.identified import IDENTIFIED, identified_data
from furutalab.plant.layouts import PAYLOAD, RIG
from furutalab.plant.model import P_BP, P_C, P_FRIC_KIND, P_G, P_JARM, P_JPEN, P_L, P_M, P_R, P_TC, P_VEPS
from furutalab.plant.params import PendulumParams
from furutalab.plant.rig_effects import (
    Cable,
    DeadBand,
    EndStops,
    PendulumFriction,
    deadband,
    effect_fields,
    precompensate,
)

__all__ = [
    "RigParams",
    "Rig",
    "WaterTip",
    "RIG_PRESETS",
    "rig_vector",
    "normal_noise",
    "payload_energy",
    "apply_values",
    "identified_preset",
]

ACTUATORS = ("ideal", "current", "voltage")
ACT_IDEAL, ACT_CURRENT, ACT_VOLTAGE = 0, 1, 2

# offsets of the rig vector, from its declaration (furutalab.plant.layouts.RIG)
R_MODE, R_KT, R_RA, R_LA, R_IMAX, R_VS, R_TAUI, R_DAC, R_ENC_TH, R_ENC_PH, R_NOISE, R_DELAY, R_KB, R_SEED = (
    RIG.offsets("mode", "K_t", "R_a", "L_a", "I_max", "V_s", "tau_current", "dac_step", "enc_theta", "enc_phi",
                "noise", "delay", "K_b", "seed")
)  # fmt: skip
R_PAY, R_MF, R_LF, R_MS, R_LS, R_BS = RIG.offsets(*(f"payload.{n}" for n in PAYLOAD.names))
RIG_SIZE = RIG.size  # the last N_EFFECTS entries: the real-rig effects (furutalab.plant.rig_effects)
#: rig state layout: [theta, phi, theta', phi', tau_motor, psi, psi']
NX_RIG = 7


_EFFECTS = {"cable": Cable, "stops": EndStops, "pendulum_friction": PendulumFriction, "deadband": DeadBand}


@dataclass(frozen=True)
class RigParams:
    """The non-ideal effects of the simulated rig (see the module table for defaults and sources).

    Parameters
    ----------
    actuator : {"current", "voltage", "ideal"}
        ``"current"``: a current-controlled amplifier, first-order lag ``tau_current`` on the torque, and a
        current limit reduced by back-EMF headroom ``(V_s - K_b |theta'|) / R_a``. ``"voltage"``: the
        amplifier applies ``V = R_a u / K_t`` (clipped to ``+-V_s``) to the full R-L-back-EMF motor, which
        adds ``K_t K_b / R_a`` of damping. ``"ideal"``: torque = command (clipped to ``K_t I_max``).
    K_t, K_b : float
        Torque constant [N m/A] and back-EMF constant [V s/rad].
    R_a, L_a : float
        Armature resistance [Ohm] and inductance [H].
    I_max : float
        Amplifier current limit [A]; the torque limit is ``K_t I_max``.
    V_s : float
        Supply voltage [V].
    tau_current : float
        Current-loop time constant [s] (current mode).
    dac_bits : int or None
        DAC resolution over ``+-K_t I_max``; None: no quantisation.
    encoder_counts : int or (int, int) or None
        Counts per revolution (arm, pendulum); None: no quantisation.
    noise_std : float
        Standard deviation of white noise added to each angle sample [rad].
    delay_samples : {0, 1}
        Computation delay: the torque computed from y_k acts during [t_k+1, t_k+2).
    friction : ArmFriction or None
        Coulomb friction of the arm joint.
    cable, stops, pendulum_friction, deadband : optional
        Effects of real rigs (:mod:`furutalab.plant.rig_effects`): the encoder cable's spring, the arm's end
        stops, dry friction in the pendulum bearing, the amplifier's dead band. None: absent.
    """

    actuator: Literal["current", "voltage", "ideal"] = "current"
    K_t: float = 0.5
    K_b: float = 0.5
    R_a: float = 2.0
    L_a: float = 2e-3
    I_max: float = 8.0
    V_s: float = 48.0
    tau_current: float = 3e-4
    dac_bits: int | None = 12
    encoder_counts: int | tuple[int, int] | None = 4096
    noise_std: float = 2e-4
    delay_samples: int = 1
    friction: ArmFriction | None = field(default_factory=lambda: ArmFriction("karnopp", T_c=0.10, T_s=0.12))
    cable: Cable | None = None
    stops: EndStops | None = None
    pendulum_friction: PendulumFriction | None = None
    deadband: DeadBand | None = None

    def __post_init__(self) -> None:
        if self.actuator not in ACTUATORS:
            raise ParameterError(f"RigParams.actuator must be one of {ACTUATORS}, got {self.actuator!r}")
        for name in ("K_t", "K_b", "R_a", "L_a", "I_max", "V_s", "tau_current"):
            real_scalar(f"RigParams.{name}", getattr(self, name), positive=True)
        real_scalar("RigParams.noise_std", self.noise_std, nonnegative=True)
        if self.dac_bits is not None:
            integer("RigParams.dac_bits", self.dac_bits, minimum=2)
        enc = self.encoder_counts
        if enc is not None:
            pair = enc if isinstance(enc, tuple) else (enc, enc)
            if len(pair) != 2:
                raise ParameterError(f"RigParams.encoder_counts must be an int or (arm, pendulum), got {enc!r}")
            for c in pair:
                integer("RigParams.encoder_counts", c, minimum=4)
            object.__setattr__(self, "encoder_counts", (int(pair[0]), int(pair[1])))
        d = integer("RigParams.delay_samples", self.delay_samples, minimum=0)
        if d > 1:
            raise ParameterError(f"RigParams.delay_samples must be 0 or 1, got {d}")
        if self.friction is not None and not isinstance(self.friction, ArmFriction):
            raise ParameterError(f"RigParams.friction must be an ArmFriction or None, got {self.friction!r}")
        for name, cls in _EFFECTS.items():
            v = getattr(self, name)
            if v is not None and not isinstance(v, cls):
                raise ParameterError(f"RigParams.{name} must be a {cls.__name__} or None, got {v!r}")

    @property
    def torque_limit(self) -> float:
        """``K_t I_max`` [N m]."""
        return self.K_t * self.I_max

    @classmethod
    def ideal(cls) -> RigParams:
        """Return rig effects with every non-ideal effect switched off (the rig reproduces the nominal simulator).

        Returns
        -------
        RigParams
            Ideal actuator, no DAC, encoders, noise, delay or friction, an unbounded current.

        Examples
        --------
        >>> from furutalab.plant.rig import RigParams
        >>> ideal = RigParams.ideal()
        >>> ideal.actuator, ideal.noise_std, ideal.delay_samples
        ('ideal', 0.0, 0)
        """
        return cls(
            actuator="ideal",
            dac_bits=None,
            encoder_counts=None,
            noise_std=0.0,
            delay_samples=0,
            friction=None,
            I_max=2e9,
        )

    def replace(self, **changes: Any) -> RigParams:
        """Return a copy with some fields changed (validated again).

        Parameters
        ----------
        **changes : Any
            New values of fields, by name.

        Returns
        -------
        RigParams
            The changed copy.

        Raises
        ------
        ParameterError
            If a name is not a field or a value breaks the field's rule.
        """
        return replace_fields(self, changes)

    def to_dict(self) -> dict[str, Any]:
        """Return the fields as a JSON-ready dict (effects as their own dicts, None when absent).

        Returns
        -------
        dict
            Field name to value.
        """
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        for name in ("friction", *_EFFECTS):
            d[name] = None if getattr(self, name) is None else getattr(self, name).to_dict()
        d["encoder_counts"] = None if self.encoder_counts is None else list(self.encoder_counts)  # type: ignore[arg-type]
        return d


@dataclass(frozen=True)
class WaterTip:
    """The paper's 60 g water tip (Fig. 11): a fixed tip mass plus an equivalent slosh pendulum.

    The liquid in a cylindrical container of radius ``a`` filled to depth ``h`` is replaced by its
    first-mode equivalent (Abramson, NASA SP-106; Ibrahim 2005): a sloshing mass ``m_s`` on a pendulum of
    length ``L_s = g / omega_s^2`` with ``omega_s^2 = (g xi / a) tanh(xi h / a)``, ``xi = 1.841``, and
    ``m_s / m = 2 a tanh(xi h / a) / (xi (xi^2 - 1) h)``; the rest is fixed at the tip (distance ``2 l``).
    The slosh pendulum hangs from a hinge ``L_s`` above the tip; its angle ``psi`` is measured from the rod,
    so the liquid surface is level when ``phi + psi = 0``. Defaults [chosen, docs/rig.md]: a = 20 mm,
    h = 30 mm, damping ratio 0.01, so omega_s = 29.9 rad/s, L_s = 10.95 mm, m_s = 18.0 g, fixed 42.0 g.

    Parameters
    ----------
    mass : float
        Total mass of the tip, container and liquid [kg].
    radius : float
        Container radius ``a`` [m].
    depth : float
        Liquid depth ``h`` [m].
    zeta : float
        Damping ratio of the slosh mode, >= 0.
    xi : float
        First root of the Bessel function derivative ``J_1'`` (1.841), the first slosh mode.

    Raises
    ------
    ParameterError
        If a length, the mass or ``xi`` is not positive, or ``zeta`` is negative.

    Examples
    --------
    >>> from furutalab.plant.rig import WaterTip
    >>> tip = WaterTip()
    >>> round(tip.omega(), 1), round(1e3 * tip.slosh_mass(), 1)
    (29.9, 18.0)
    """

    mass: float = 0.060
    radius: float = 0.020
    depth: float = 0.030
    zeta: float = 0.01
    xi: float = 1.841

    def __post_init__(self) -> None:
        for name in ("mass", "radius", "depth", "xi"):
            real_scalar(f"WaterTip.{name}", getattr(self, name), positive=True)
        real_scalar("WaterTip.zeta", self.zeta, nonnegative=True)

    def omega(self, g: float = 9.81) -> float:
        """Return the first slosh-mode frequency ``omega_s`` [rad/s].

        Parameters
        ----------
        g : float
            Gravitational acceleration [m/s^2].

        Returns
        -------
        float
            ``sqrt((g xi / a) tanh(xi h / a))`` [rad/s].
        """
        return float(np.sqrt(g * self.xi / self.radius * np.tanh(self.xi * self.depth / self.radius)))

    def slosh_mass(self) -> float:
        """Return the sloshing mass ``m_s`` [kg] of the first mode.

        Returns
        -------
        float
            ``m 2 a tanh(xi h / a) / (xi (xi^2 - 1) h)`` [kg].
        """
        x, a, h = self.xi, self.radius, self.depth
        return float(self.mass * 2 * a * np.tanh(x * h / a) / (x * (x * x - 1) * h))

    def fields(self, params: PendulumParams) -> dict[str, float]:
        """The payload fields of a rig vector (:data:`furutalab.plant.layouts.PAYLOAD`), by name.

        Parameters
        ----------
        params : PendulumParams
            The pendulum (its ``l`` places the tip at ``2 l``, its ``g`` sets the slosh length).

        Returns
        -------
        dict of str to float
            The flag ``on`` (1), the fixed mass [kg] and its distance [m], the slosh mass [kg], its pendulum's
            length [m] and damping [N m s/rad].

        Examples
        --------
        >>> from furutalab import PendulumParams
        >>> from furutalab.plant.rig import WaterTip
        >>> f = WaterTip().fields(PendulumParams.preset("paper"))
        >>> round(1e3 * (f["m_fixed"] + f["m_slosh"]), 6)  # the tip's whole mass [g]
        60.0
        """
        w = self.omega(params.g)
        ms = self.slosh_mass()
        Ls = params.g / w**2
        b = 2 * self.zeta * w * ms * Ls**2
        return {"on": 1.0, "m_fixed": self.mass - ms, "l_fixed": 2 * params.l, "m_slosh": ms, "l_slosh": Ls,
                "b_slosh": b}  # fmt: skip

    def write(self, v: np.ndarray, params: PendulumParams) -> None:
        """Fill the payload slots of a rig vector in place (:meth:`fields` at their declared place).

        Parameters
        ----------
        v : ndarray, shape (RIG_SIZE,)
            The rig vector, written in place.
        params : PendulumParams
            The pendulum (its ``l`` places the tip at ``2 l``, its ``g`` sets the slosh length).
        """
        v[RIG.slice("payload")] = PAYLOAD.pack(self.fields(params))

    def to_dict(self) -> dict[str, Any]:
        """Return the fields as a JSON-ready dict.

        Returns
        -------
        dict of str to float
            Field name to value [kg, m].
        """
        return {"mass": self.mass, "radius": self.radius, "depth": self.depth, "zeta": self.zeta, "xi": self.xi}


@dataclass(frozen=True)
class Rig:
    """A simulated rig: the Eq. (1) mechanics, the hardware effects around them, and an optional tip payload.

    With a payload the plant has a third degree of freedom, the slosh angle (docs/rig.md).

    Parameters
    ----------
    params : PendulumParams
        The mechanical parameters of Eq. (1).
    hardware : RigParams
        Actuator, DAC, encoders, noise, delay and friction around the plant.
    payload : WaterTip, optional
        A liquid payload on the pendulum tip (the paper's Fig. 11).
    """

    params: PendulumParams
    hardware: RigParams = field(default_factory=RigParams)
    payload: WaterTip | None = None

    @classmethod
    def preset(cls, name: str = "paper-rig") -> Rig:
        """Return a named rig (see :data:`RIG_PRESETS`).

        Parameters
        ----------
        name : str
            A key of :data:`RIG_PRESETS`, or ``"qube-servo-3-identified"`` (built from the shipped data).

        Returns
        -------
        Rig
            The preset rig.

        Raises
        ------
        ParameterError
            If ``name`` is not a preset.

        Examples
        --------
        >>> from furutalab import Rig
        >>> rig = Rig.preset("qube-servo-3")
        >>> rig.hardware.actuator, round(rig.hardware.torque_limit, 4)
        ('voltage', 0.076)
        """
        if name in DATA_PRESETS:
            return identified_preset(name)
        try:
            return RIG_PRESETS[name]
        except KeyError:
            raise ParameterError(
                f"rig preset must be one of {sorted([*RIG_PRESETS, *DATA_PRESETS])}, got {name!r}"
            ) from None

    def to_dict(self) -> dict[str, Any]:
        """Return the rig as a JSON-ready dict of its three parts.

        Returns
        -------
        dict
            ``params``, ``hardware`` and ``payload`` (None without one), each as its own dict.
        """
        return {
            "params": self.params.to_dict(),
            "hardware": self.hardware.to_dict(),
            "payload": None if self.payload is None else self.payload.to_dict(),
        }


def _qube(Rm: float, km: float, Lm: float, Jm: float) -> Rig:
    """A Quanser QUBE-Servo with its rotary-pendulum module (published parameters, see RIG_PRESETS)."""
    mr, Lr, mp, Lp = 0.095, 0.085, 0.024, 0.129  # arm and pendulum link [lit, Quanser]
    mh, rh = 0.0106, 0.0111  # module attachment hub [lit]
    params = PendulumParams(
        J_arm=mr * Lr**2 / 12 + Jm + 0.5 * mh * rh**2,  # the vendor's arm convention, rotor, hub (docs/rig.md)
        J_pen=mp * Lp**2 / 12,  # link about its centre of mass
        m=mp,
        R=Lr,
        l=Lp / 2,
        c=1e-3,
        b_p=5e-5,  # the vendor's b_r and b_p [lit, Quanser's linear model], which the recordings support
        g=9.81,
    )
    rig = RigParams(
        actuator="voltage",
        K_t=km,
        K_b=km,
        R_a=Rm,
        L_a=Lm,
        I_max=1.8,
        V_s=10.0,
        dac_bits=12,
        encoder_counts=2048,
        noise_std=0.0,
        delay_samples=1,
        friction=None,
    )
    return Rig(params, rig)


#: Named rigs.
#:
#: * ``"paper-rig"``: Table 1 with the pendulum bearing damping b_p = 5e-4 N m s/rad [chosen] and the design
#:   note's direct-drive current-mode motor (the module table above).
#: * ``"qube-servo-2"``: Quanser QUBE-Servo 2: R_m = 8.4 Ohm, k_t = k_m = 0.042, L_m = 1.16 mH, J_m = 4e-6 kg m^2,
#:   arm 0.095 kg / 0.085 m, link 0.024 kg / 0.129 m [lit, Quanser parameter files]; the arm's inertia in
#:   the vendor's convention m_r L_r^2 / 12 plus rotor and hub, and the vendor's damping b_r = 1e-3,
#:   b_p = 5e-5 N m s/rad, because the QUBE-Servo 3 recordings support them (docs/rig.md: identified
#:   J_arm = 7.6e-5 against 5.9e-5 for /12 and 2.3e-4 for /3; arm damping 1.0e-3; pendulum bearing below
#:   5e-5); 2048 counts/rev encoders [lit]; voltage drive, +-10 V [lit], peak current 1.8 A [assumed equal to
#:   the QUBE-Servo 3]; no Coulomb friction, cable or stops (see "qube-servo-3-identified") and no analog
#:   noise (digital encoders) [chosen]; one-sample delay [chosen].
#: * ``"qube-servo-3"``: as the QUBE-Servo 2 with R_m = 7.5 Ohm, k_t = k_m = 0.0422, L_m = 1.15 mH,
#:   J_m = 1.4e-6 kg m^2, peak stall current 1.8 A [lit, QUBE-Servo 3 user manual, Table 2.2].
#: * ``"qube-servo-3-identified"``: the QUBE-Servo 3 identified from the shipped recordings (cable, end stops,
#:   friction), see :mod:`furutalab.plant.identified`; each field's provenance is recorded.
#:
#: The QUBE motors' electrical time constant (L/R = 0.14 ms) needs >= 8 RK4 sub-steps per 1 ms period.
RIG_PRESETS: dict[str, Rig] = {
    "paper-rig": Rig(PendulumParams.preset("paper").replace(b_p=5e-4), RigParams()),
    "qube-servo-2": _qube(8.4, 0.042, 1.16e-3, 4.0e-6),
    "qube-servo-3": _qube(7.5, 0.0422, 1.15e-3, 1.4e-6),
}
#: presets built from data files on first use (furutalab.plant.identified)
DATA_PRESETS = DATA_RIG_NAMES


def apply_values(rig: Rig, values: dict[str, float]) -> Rig:
    """Return ``rig`` with identified values put in.

    Parameters
    ----------
    rig : Rig
        The rig to change.
    values : dict of str to float
        ``J_pen``, ``b_p``, ``J_arm``, ``c`` (PendulumParams), ``T_pen`` (pendulum dry friction), ``k_cable`` and
        ``theta_rest`` (cable), ``T_arm`` and ``v_arm`` (arm friction ``T tanh(v / v_arm)``, or its slope
        ``c_arm = T_arm / v_arm`` and ``v_arm``), ``stop_angle``, ``k_stop``, ``restitution`` (end stops),
        ``R_m`` and ``k_m`` (motor) [SI units]; other names are ignored.

    Returns
    -------
    Rig
        The changed rig (the payload kept).

    Examples
    --------
    >>> from furutalab.plant.rig import Rig, apply_values
    >>> apply_values(Rig.preset("qube-servo-3"), {"k_cable": 0.01}).hardware.cable.stiffness
    0.01
    """
    p, hw = rig.params, rig.hardware
    pk = {k: values[k] for k in ("J_pen", "b_p", "J_arm", "c") if k in values}
    p = p.replace(**pk)
    ch: dict[str, Any] = {}
    if "T_pen" in values:
        ch["pendulum_friction"] = PendulumFriction(values["T_pen"]) if values["T_pen"] > 0 else None
    if "k_cable" in values:
        ch["cable"] = Cable(values["k_cable"], values.get("theta_rest", 0.0))
    if "c_arm" in values and "T_arm" not in values:  # the friction's low-speed slope: T_arm = c_arm v_arm
        values = {**values, "T_arm": values["c_arm"] * values.get("v_arm", 0.01)}
    if "T_arm" in values:
        v_arm = values.get("v_arm", 0.01)
        ch["friction"] = ArmFriction("tanh", T_c=values["T_arm"], v_eps=v_arm) if values["T_arm"] > 0 else None
    if "k_stop" in values:
        old = hw.stops or EndStops()
        angle = values.get("stop_angle", old.angle)
        ch["stops"] = EndStops(angle, values["k_stop"], values.get("restitution", old.restitution))
    if "R_m" in values:
        ch["R_a"] = values["R_m"]
    if "k_m" in values:
        ch["K_t"] = ch["K_b"] = values["k_m"]
    return Rig(p, hw.replace(**ch), rig.payload)


@functools.cache
def identified_preset(name: str) -> Rig:
    """The identified rig ``name``: its datasheet preset with the identified values put in.

    Examples
    --------
    >>> rig = identified_preset("qube-servo-3-identified")
    >>> rig.hardware.cable is not None and rig.hardware.stops is not None
    True
    """
    return apply_values(RIG_PRESETS[IDENTIFIED[name][0]], identified_data(name)["values"])


def min_substeps(rig: RigParams, dt: float) -> int:
    """Fewest RK4 sub-steps per period that resolve the actuator's time constant (h <= tau)."""
    tau = rig.L_a / rig.R_a if rig.actuator == "voltage" else rig.tau_current
    return 1 if rig.actuator == "ideal" else int(np.ceil(dt / tau - 1e-9))


def rig_vector(
    rig: RigParams, seed: int, payload: WaterTip | None = None, params: PendulumParams | None = None
) -> np.ndarray:
    """Pack the rig effects (and a payload, which needs the pendulum's ``params``) for the compiled loop.

    Parameters
    ----------
    rig : RigParams
        The hardware effects.
    seed : int
        Seed of the counter-based sensor noise, stored in the vector.
    payload : WaterTip, optional
        A tip payload; it needs ``params``.
    params : PendulumParams, optional
        The pendulum's parameters; needed by a payload and by end stops (the arm's effective inertia).

    Returns
    -------
    ndarray, shape (RIG_SIZE,)
        The rig vector the compiled rig loop reads.

    Raises
    ------
    ParameterError
        If a payload or end stops are given without ``params``.

    Examples
    --------
    >>> from furutalab.plant.rig import RIG_SIZE, RigParams, rig_vector
    >>> rig_vector(RigParams(), seed=0).shape == (RIG_SIZE,)
    True
    """
    if payload is not None and params is None:
        raise ParameterError("a payload needs the pendulum parameters")
    if params is None and rig.stops is not None:
        raise ParameterError("end stops need the pendulum parameters (the arm's effective inertia)")
    enc = (0.0, 0.0) if rig.encoder_counts is None else tuple(2 * np.pi / c for c in rig.encoder_counts)  # type: ignore[union-attr]
    values = {
        "mode": ACTUATORS.index(rig.actuator), "K_t": rig.K_t, "R_a": rig.R_a, "L_a": rig.L_a, "I_max": rig.I_max,
        "V_s": rig.V_s, "tau_current": rig.tau_current,
        "dac_step": 0.0 if rig.dac_bits is None else 2.0 * rig.torque_limit / 2**rig.dac_bits,
        "enc_theta": enc[0], "enc_phi": enc[1], "noise": rig.noise_std, "delay": rig.delay_samples, "K_b": rig.K_b,
        "seed": float(seed),
        "payload": PAYLOAD.pack({} if payload is None else payload.fields(params), fill=0.0),  # type: ignore[arg-type]
        "effects": effect_fields(rig, 0.0 if params is None else params.E - params.F**2 / params.G),
    }  # fmt: skip
    return RIG.pack(values)


# ----------------------------------------------------------------------------- compiled pieces
@scalar_kernel
def _splitmix(z):  # pragma: no cover - compiled
    z = (z + np.uint64(0x9E3779B97F4A7C15)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    z = ((z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    z = ((z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    return z ^ (z >> np.uint64(31))


@inline_kernel
def normal_pair(seed, run, k):  # pragma: no cover - compiled
    """Two independent standard normal samples that depend only on (seed, run, sample ``k``): counter-based
    (splitmix64 hashing), so runs are reproducible in any order and in parallel; one Box-Muller transform gives
    both (``r cos a``, ``r sin a``), one per encoder channel (docs/rig.md).

    An inline kernel, and its logarithm :func:`furutalab.numerics.trig.log_normal` rather than ``np.log``: so the SoA
    rig batch's loop that draws the noise of all its lanes compiles to straight-line code without calls (10 ns a
    pair instead of 40 ns, measured). The bits do not depend on the machine's libm either."""
    key = _splitmix(np.uint64(seed) * np.uint64(0x100000001B3) + np.uint64(run))
    h1 = _splitmix(key ^ np.uint64(k))
    h2 = _splitmix(h1)
    u1 = (float(h1 >> np.uint64(11)) + 0.5) * (1.0 / 9007199254740992.0)  # in (0, 1): log(u1) is finite
    u2 = float(h2 >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    r = np.sqrt(-2.0 * log_normal(u1))
    s, c = sincos(2.0 * np.pi * u2)
    return r * c, r * s


@kernel
def normal_noise(seed, run, k, channel):  # pragma: no cover - compiled
    """Channel ``channel`` (0 or 1) of :func:`normal_pair`: the sensor noise of one encoder at one sample.

    Parameters
    ----------
    seed : int
        The noise seed (the rig vector's ``seed`` field).
    run : int
        The run's noise counter.
    k : int
        The sample.
    channel : {0, 1}
        The encoder: 0 arm, 1 pendulum.

    Returns
    -------
    float
        A standard normal sample.

    Examples
    --------
    >>> normal_noise(7, 0, 100, 1) == normal_noise(7, 0, 100, 1) != normal_noise(7, 0, 100, 0)
    True
    """
    z0, z1 = normal_pair(seed, run, k)
    return z0 if channel == 0 else z1


@inline_kernel
def sense(x, rv, run, k, y):  # pragma: no cover - compiled
    """Encoder quantisation ``round(angle / step) step`` and additive white noise on both angles."""
    z0, z1 = normal_pair(int(rv[R_SEED]), run, k) if rv[R_NOISE] > 0.0 else (0.0, 0.0)
    sense_noise(x, rv, z0, z1, y)


@inline_kernel
def sense_noise(x, rv, z0, z1, y):  # pragma: no cover - compiled
    """:func:`sense` with the standard normal samples ``z0, z1`` of :func:`normal_pair` given (ignored without
    noise): the SoA rig batch draws them for all its lanes in a loop of their own."""
    for ax in range(2):
        a = x[ax]
        step = rv[R_ENC_TH + ax]
        if step > 0.0:
            a = np.floor(a / step + 0.5) * step
        if rv[R_NOISE] > 0.0:
            a += rv[R_NOISE] * (z0 if ax == 0 else z1)
        y[ax] = a


@inline_kernel
def dac(u, rv):  # pragma: no cover - compiled
    """The command path: the host's dead-band compensation, the DAC (quantise the command to its step and clip
    it to ``+-K_t I_max``), and the amplifier's dead band."""
    u = precompensate(u, rv)
    lim = rv[R_KT] * rv[R_IMAX]
    q = rv[R_DAC]
    if q > 0.0:
        u = np.floor(u / q + 0.5) * q
    return deadband(min(max(u, -lim), lim), rv)


@inline_kernel
def actuator_tuple(rv):  # pragma: no cover - compiled
    """The actuator's fields of a rig vector as the tuple :func:`actuator_rate` takes: ``(mode, K_t, K_b, R_a, L_a,
    I_max, V_s, tau_current)`` (scalars, so that the loops over runs keep them in registers)."""
    return (rv[R_MODE], rv[R_KT], rv[R_KB], rv[R_RA], rv[R_LA], rv[R_IMAX], rv[R_VS], rv[R_TAUI])


@scalar_kernel
def actuator_rate(tau, u_cmd, thd, A):  # pragma: no cover - compiled
    """``d tau / dt`` [N m/s] of the motor torque state for the held command ``u_cmd`` (current/voltage modes);
    ``A`` from :func:`actuator_tuple`."""
    mode, kt, kb, ra, la, imax, vs, taui = A
    if mode == ACT_VOLTAGE:
        v = min(max(ra * u_cmd / kt, -vs), vs)
        i = tau / kt
        return kt * (v - ra * i - kb * thd) / la
    headroom = (vs - kb * abs(thd)) / ra
    ilim = max(min(imax, headroom), 0.0)
    target = min(max(u_cmd, -kt * ilim), kt * ilim)
    return (target - tau) / taui


@inline_kernel
def _point_mass(m, R, a, a_p, a_s, a_pp, a_ps, a_ss, b_p, b_s, b_pp, b_ps, b_ss, g, thd, phd, psd, M, f):
    """Add a point mass at ``R e_arm + a e_tan + b e_z`` (a, b functions of phi, psi) to ``M q'' = f``.

    Jacobian rows (radial, tangential, vertical) over (theta, phi, psi): [-a, 0, 0], [R, a_phi, a_psi],
    [0, b_phi, b_psi]; the velocity terms of the acceleration are h_r = -2 a' theta' - R theta'^2,
    h_t = a_qq - a theta'^2, h_z = b_qq; gravity is -m g e_z.
    """  # pragma: no cover - compiled
    ad = a_p * phd + a_s * psd
    hr = -2.0 * ad * thd - R * thd * thd
    ht = a_pp * phd * phd + 2.0 * a_ps * phd * psd + a_ss * psd * psd - a * thd * thd
    hz = b_pp * phd * phd + 2.0 * b_ps * phd * psd + b_ss * psd * psd
    J = ((-a, 0.0, 0.0), (R, a_p, a_s), (0.0, b_p, b_s))
    h = (hr, ht, hz)
    for i in range(3):
        for j in range(3):
            M[i, j] += m * (J[0][i] * J[0][j] + J[1][i] * J[1][j] + J[2][i] * J[2][j])
        f[i] -= m * (J[0][i] * h[0] + J[1][i] * h[1] + J[2][i] * h[2])
    f[1] -= m * g * b_p
    f[2] -= m * g * b_s


@inline_kernel
def payload_geometry(phi, psi, Lf, Ls):  # pragma: no cover - compiled
    """Tangential offset and height of the slosh bob and their first/second derivatives in (phi, psi)."""
    sp, cp = np.sin(phi), np.cos(phi)
    sq, cq = np.sin(phi + psi), np.cos(phi + psi)
    L = Lf + Ls
    a = L * sp - Ls * sq
    b = L * cp - Ls * cq
    a_p, a_s = L * cp - Ls * cq, -Ls * cq
    b_p, b_s = -L * sp + Ls * sq, Ls * sq
    a_pp, a_ps, a_ss = -L * sp + Ls * sq, Ls * sq, Ls * sq
    b_pp, b_ps, b_ss = -L * cp + Ls * cq, Ls * cq, Ls * cq
    return a, b, a_p, a_s, a_pp, a_ps, a_ss, b_p, b_s, b_pp, b_ps, b_ss


@kernel
def accel_payload(x, tau_arm, tau_pen, pv, rv, out):  # pragma: no cover - compiled
    """The 3-DOF rig plant (theta, phi, psi): Eq. (1) for the rod plus the fixed tip mass and the slosh bob.

    ``x = [theta, phi, theta', phi', tau, psi, psi']``; writes the rates of x (the tau entry untouched).
    Arm friction: viscous and smooth Coulomb (tanh) only.
    """
    phi, thd, phd, psi, psd = x[1], x[2], x[3], x[5], x[6]
    m, R, l, g = pv[P_M], pv[P_R], pv[P_L], pv[P_G]
    sp, cp = np.sin(phi), np.cos(phi)
    M = np.zeros((3, 3))
    f = np.zeros(3)
    ml2, mlR = m * l * l, m * l * R
    M[0, 0] = pv[P_JARM] + m * R * R + ml2 * sp * sp
    M[0, 1] = M[1, 0] = mlR * cp
    M[1, 1] = pv[P_JPEN] + ml2
    f[0] = tau_arm - pv[P_C] * thd - 2.0 * ml2 * sp * cp * phd * thd + mlR * sp * phd * phd
    if pv[P_FRIC_KIND] != 0.0:
        f[0] -= pv[P_TC] * np.tanh(thd / pv[P_VEPS])
    f[1] = tau_pen + ml2 * sp * cp * thd * thd + m * g * l * sp - pv[P_BP] * phd
    f[2] = -rv[R_BS] * psd
    Lf, Ls = rv[R_LF], rv[R_LS]
    # fixed water mass at the tip
    _point_mass(
        rv[R_MF],
        R,
        Lf * sp,
        Lf * cp,
        0.0,
        -Lf * sp,
        0.0,
        0.0,
        -Lf * sp,
        0.0,
        -Lf * cp,
        0.0,
        0.0,
        g,
        thd,
        phd,
        psd,
        M,
        f,
    )
    a, b, a_p, a_s, a_pp, a_ps, a_ss, b_p, b_s, b_pp, b_ps, b_ss = payload_geometry(phi, psi, Lf, Ls)
    _point_mass(rv[R_MS], R, a, a_p, a_s, a_pp, a_ps, a_ss, b_p, b_s, b_pp, b_ps, b_ss, g, thd, phd, psd, M, f)
    q = np.linalg.solve(M, f)
    out[0] = thd
    out[1] = phd
    out[2] = q[0]
    out[3] = q[1]
    out[5] = psd
    out[6] = q[2]


def payload_energy(params: PendulumParams, tip: WaterTip, x: np.ndarray) -> np.ndarray:
    """Total mechanical energy [J] of the 3-DOF rig plant for states ``x`` (N, 7), from the point positions.

    Independent of the equations of motion: kinetic energy of Eq. (1)'s rod plus ``m v^2 / 2`` of each
    point mass from its velocity in the rotating frame, potential energy from the heights.

    Parameters
    ----------
    params : PendulumParams
        The rod's Eq. (1) parameters.
    tip : WaterTip
        The payload (fixed tip mass and slosh bob).
    x : ndarray, shape (N, 7)
        Rig states ``[theta, phi, theta_dot, phi_dot, tau, psi, psi_dot]`` [rad, rad/s, N m]; ``tau``, the
        motor torque state, is not used.

    Returns
    -------
    ndarray, shape (N,)
        The energy [J] (conserved without friction, damping and input).

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import PendulumParams
    >>> from furutalab.plant.rig import WaterTip, payload_energy
    >>> p = PendulumParams.preset("paper")
    >>> e = payload_energy(p, WaterTip(), np.zeros((1, 7)))  # upright at rest: potential energy only
    >>> bool(e[0] > float(p.m * p.g * p.l))
    True
    """
    from furutalab.plant.model import energy

    v = tip.fields(params)
    th_d, ph, ph_d, ps, ps_d = x[:, 2], x[:, 1], x[:, 3], x[:, 5], x[:, 6]
    E = np.asarray(energy(params, x[:, :4]))
    Lf, Ls, R = v["l_fixed"], v["l_slosh"], params.R
    pts = [
        (v["m_fixed"], Lf * np.sin(ph), Lf * np.cos(ph), Lf * np.cos(ph) * ph_d, -Lf * np.sin(ph) * ph_d),
    ]
    L = Lf + Ls
    a = L * np.sin(ph) - Ls * np.sin(ph + ps)
    b = L * np.cos(ph) - Ls * np.cos(ph + ps)
    ad = L * np.cos(ph) * ph_d - Ls * np.cos(ph + ps) * (ph_d + ps_d)
    bd = -L * np.sin(ph) * ph_d + Ls * np.sin(ph + ps) * (ph_d + ps_d)
    pts.append((v["m_slosh"], a, b, ad, bd))
    for m, a_, b_, ad_, bd_ in pts:
        vr, vt, vz = -a_ * th_d, R * th_d + ad_, bd_
        E = E + 0.5 * m * (vr**2 + vt**2 + vz**2) + m * params.g * b_
    return E
