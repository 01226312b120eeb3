"""Energy swing-up from the hanging position and the catch into a balance controller (Figs. 9 and 13).

The energy law of Astrom & Furuta (2000) commands an arm acceleration, realised by collocated partial
feedback linearisation of Eq. (1); a supervisor catches into the balance law (LQ, OFSMC or OFSMC/DO) and
falls back to swing-up if the pendulum is knocked over (docs/swingup.md):

    E(phi, phi') = G phi'^2 / 2 + m g l (cos phi - 1)          (0 upright at rest, -2 m g l hanging)
    dE/dt        = -m l R cos(phi) phi' theta''                  (+ m l^2 sin cos theta'^2 phi', neglected)
    a_ref        = sat_{a_max}(k_E (E - E_ref) tanh(phi' cos(phi) / eps)) - k_th theta - k_thd theta'

The filters and the DOB run continuously on the unwrapped angles, so nothing is re-initialised at the
switch; the balance law is seeded at the catch from the filter's rates, and the DOB estimate is faded in.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from furutalab._validate import real_scalar
from furutalab.control.blocks import (
    BLK_DOB,
    BLK_FC,
    BLK_LPF,
    BLK_SAT,
    BLK_SELECT,
    BLK_SWING,
    SWING_STATE,
    pack_swing,
)
from furutalab.control.controllers import Block, BuiltinController, build, lpf_block
from furutalab.control.tuned import BalanceDesign, parse_balance, parse_table, preset_name, shipped_design
from furutalab.errors import ParameterError
from furutalab.plant.model import plant_vector
from furutalab.plant.params import PendulumParams

__all__ = [
    "SwingUpDesign",
    "design",
    "build_swingup",
    "pendulum_energy",
    "arm_range",
    "actuator_limit",
    "catch_region",
    "guaranteed_accel",
    "parse_swing",
]


@dataclass(frozen=True)
class SwingUpDesign:
    """Gains of the energy swing-up and the supervisor's thresholds.

    Attributes
    ----------
    k_E : float
        Energy gain [(rad/s^2)/J].
    a_max : float
        Arm acceleration limit of the energy term [rad/s^2]; ``n = R a_max / g`` is Astrom & Furuta's ratio.
    E_ref : float
        Target energy [J] (0: upright at rest).
    k_theta : float
        Position gain of the weak arm PD that keeps theta bounded [1/s^2].
    k_theta_dot : float
        Rate gain of the arm PD [1/s].
    eps : float
        Width of the tanh that replaces sgn(phi' cos phi) [rad/s].
    catch_angle : float
        Cap on the catch region: catch only when also ``|wrap(phi)| < catch_angle`` [rad].
    catch_energy : float
        Cap on the catch region: catch only when also ``|E| / (2 m g l) < catch_energy`` [-].
    fall_angle : float
        Fall back to swing-up also when ``|wrap(phi)| > fall_angle`` [rad].
    theta_clip : float
        At the catch the balance law's arm reference is shifted so that its arm error is at most
        +-theta_clip [rad]; the shift then returns to zero at ``theta_rate``.
    theta_rate : float
        Rate at which the arm reference returns to zero after the catch [rad/s].
    fade_time : float
        The DOB estimate is faded in over this time after the catch [s].
    kick : float
        Start bias of the energy law's switching function, in units of ``eps``: from exact rest
        (``phi' = 0``) the law then still asks for ``tanh(kick)`` of its full acceleration [-].
    theta_max : float
        The arm's range [rad]: the barrier keeps ``|theta|`` inside it (docs/swingup.md).
    a_brake : float
        Deceleration the barrier plans with [rad/s^2] (below what the actuator can always give).
    k_v : float
        Gain of the barrier's arm-rate loop [1/s].
    k_apex : float
        Gain of the energy target's apex correction [-]: at each apex of the swing in the upper half-plane the
        target rises by ``k_apex m g l (1 - cos phi)``, the energy still missing (docs/swingup.md). 0 (off) by the
        default rule, which keeps the paper rig's tested behaviour; the tuned designs use 0.5.
    catch_level : float
        The catch region ``x^T P x < catch_level c_lin``, in units of ``c_lin``, the largest level of the balance
        law's LQ Lyapunov function on which the LQ torque stays within the actuator's limit
        (:func:`catch_region`) [-].
    fall_level : float
        The fall-back to swing-up ``x^T P x > fall_level c_lin`` [-].
    """

    k_E: float
    a_max: float
    E_ref: float = 0.0
    k_theta: float = 2.0
    k_theta_dot: float = 1.5
    eps: float = 0.05
    catch_angle: float = 1.0
    catch_energy: float = 0.25
    fall_angle: float = np.pi / 2
    theta_clip: float = 0.6
    fade_time: float = 0.2
    theta_rate: float = 0.3
    kick: float = 1.0
    theta_max: float = np.pi
    a_brake: float = 20.0
    k_v: float = 20.0
    catch_level: float = 8.0
    fall_level: float = 32.0
    k_apex: float = 0.0

    def __post_init__(self) -> None:
        for k, v in asdict(self).items():
            zero_ok = k in ("k_theta", "k_theta_dot", "fade_time", "theta_rate", "kick", "k_apex")
            signed = k == "E_ref"
            real_scalar(f"SwingUpDesign.{k}", v, nonnegative=zero_ok, positive=not (zero_ok or signed))
        if self.fall_angle <= self.catch_angle:
            raise ParameterError(
                f"fall_angle must exceed catch_angle = {self.catch_angle} (hysteresis), got {self.fall_angle}"
            )
        if self.fall_level <= self.catch_level:
            raise ParameterError(
                f"fall_level must exceed catch_level = {self.catch_level} (hysteresis), got {self.fall_level}"
            )


#: Astrom & Furuta's ratio n = R a_max / g [chosen, docs/swingup.md: 0.44 gives two pumping swings]
N_RATIO = 0.44
#: Energy gain per unit of normalised energy E / (2 m g l) [rad/s^2] [chosen]: docs/swingup.md
#: k_E = 200 (rad/s^2)/J on the paper's plant (2 m g l = 0.3767 J).
K_E_NORMALISED = 200.0 * 2 * 0.12 * 9.81 * 0.16


#: the arm's range [rad] on a rig whose model has no end stops: the QUBE-Servo's +-135 deg stops [lit, Quanser],
#: a conservative default for any rig
DEFAULT_ARM_RANGE = 0.75 * np.pi
#: the barrier's bound as a fraction of the arm's range, the margin for the barrier's lag, the catch transient
#: and the model error [chosen, docs/swingup.md]
ARM_MARGIN = 0.8
#: the largest |phi| [rad] at which sin(phi) is within 5 % of phi (0.95 phi = sin phi at 0.551): the catch
#: region stays where the linear design model holds
PHI_LINEAR = 0.551
#: the barrier plans with this fraction of the arm acceleration the actuator can always give [chosen]
BRAKE_FRACTION = 0.5


def actuator_limit(rig: Any, torque_limit: float) -> tuple[float, float]:
    """The torque the swing-up may command on ``rig`` and the back-EMF compensation gain.

    A voltage-driven motor (the QUBE-Servo) turns a command ``u`` into ``V = R_a u / K_t`` clipped to ``+-V_s``,
    and gives ``K_t (V - K_b theta') / R_a``: the command that reaches a torque ``tau`` is ``tau + b_emf theta'``
    with ``b_emf = K_t K_b / R_a`` [N m s/rad], and commands past ``K_t V_s / R_a`` [N m] are wasted. Other
    actuators: ``(torque_limit, 0)``.

    Parameters
    ----------
    rig : Rig, RigParams or None
        The rig (or its hardware); None for the nominal plant.
    torque_limit : float
        The controller's torque limit [N m].

    Returns
    -------
    limit : float
        The largest torque that reaches the plant [N m].
    b_emf : float
        The back-EMF gain ``K_t K_b / R_a`` [N m s/rad] (0 for a torque-driven actuator).

    Examples
    --------
    >>> from furutalab import Rig
    >>> from furutalab.control.swingup import actuator_limit
    >>> hw = Rig.preset("qube-servo-3").hardware
    >>> round(actuator_limit(hw, hw.torque_limit)[0], 4)  # K_t V_s / R_a, below K_t I_max
    0.0563
    """
    hw = getattr(rig, "hardware", rig)
    lim = real_scalar("torque_limit", torque_limit, positive=True)
    if hw is None or hw.actuator != "voltage":
        return lim, 0.0
    return min(lim, hw.K_t * hw.V_s / hw.R_a), hw.K_t * hw.K_b / hw.R_a


def guaranteed_accel(params: PendulumParams, torque: float) -> float:
    """Arm acceleration that ``torque`` gives in any pendulum state (velocity terms neglected).

    By the arm row of Eq. (1) under collocated linearisation, ``tau = (M11 - M12^2 / M22) a + M12 r2 / M22 - r1``;
    the effective inertia is at most ``E + m l^2`` and the gravity coupling at most ``m l R m g l / (2 G)``.

    Parameters
    ----------
    params : PendulumParams
        The plant.
    torque : float
        The torque available [N m].

    Returns
    -------
    float
        The acceleration [rad/s^2] (at least that of 10 % of ``torque`` on the effective inertia).

    Examples
    --------
    >>> from furutalab import PendulumParams
    >>> from furutalab.control.swingup import guaranteed_accel
    >>> guaranteed_accel(PendulumParams.preset("paper"), 4.0) > 0
    True
    """
    p = params
    coupling = p.m * p.l * p.R * p.m * p.g * p.l / (2.0 * p.G)
    return max(torque - coupling, 0.1 * torque) / (p.E + p.m * p.l**2)


def design(
    params: PendulumParams,
    *,
    rig: Any = None,
    torque_limit: float = 4.0,
    n_ratio: float = N_RATIO,
    **overrides: float,
) -> SwingUpDesign:
    """Default swing-up gains for ``params`` (on ``rig``, a Rig or its hardware, if given).

    Parameters
    ----------
    params : PendulumParams
        The nominal plant.
    rig : Rig or RigParams, optional
        The rig: its actuator limit, back-EMF and arm range.
    torque_limit : float
        The torque limit [N m] without a rig.
    n_ratio : float
        Astrom & Furuta's ratio ``n = R a_max / g`` [-].
    **overrides : float
        Any field of :class:`SwingUpDesign`.

    Returns
    -------
    SwingUpDesign
        The design.

    Notes
    -----
    ``a_max = n g / R`` and ``k_E = K_E_NORMALISED / (2 m g l)``: for the paper's plant a_max = 14.9 rad/s^2,
    k_E = 200 (rad/s^2)/J (docs/swingup.md). The barrier: ``theta_max`` is :data:`ARM_MARGIN` of the arm's
    range (:func:`arm_range`, default :data:`DEFAULT_ARM_RANGE`), ``a_brake`` :data:`BRAKE_FRACTION` of
    :func:`guaranteed_accel` at the actuator's limit (:func:`actuator_limit` of ``torque_limit``, the rig's
    ``K_t I_max`` on a rig). Any field of :class:`SwingUpDesign` may be overridden.

    Examples
    --------
    >>> from furutalab import Rig
    >>> from furutalab.control.swingup import design
    >>> rig = Rig.preset("qube-servo-3")
    >>> sw = design(rig.params, rig=rig)
    >>> round(sw.theta_max, 3), round(sw.a_brake)  # 0.8 x 135 deg; half the acceleration of 0.056 N m
    (1.885, 73)
    """
    n = real_scalar("n_ratio", n_ratio, positive=True)
    hw = getattr(rig, "hardware", rig)
    lim, _ = actuator_limit(hw, hw.torque_limit if hw is not None else torque_limit)
    base = {
        "k_E": K_E_NORMALISED / (2 * params.m * params.g * params.l),
        "a_max": n * params.g / params.R,
        "theta_max": ARM_MARGIN * arm_range(hw, DEFAULT_ARM_RANGE),
        "a_brake": BRAKE_FRACTION * guaranteed_accel(params, lim),
    }
    base.update(overrides)
    return SwingUpDesign(**base)


def catch_region(
    params: PendulumParams, torque_limit: float, weights: tuple[np.ndarray, float] | None = None
) -> tuple[np.ndarray, float]:
    """The balance law's region of attraction as a Lyapunov level set: ``(P, c_lin)``.

    ``P`` is the Riccati solution of the continuous LQ design (:func:`furutalab.control.lq.default_weights` for
    ``torque_limit``) on Eq. (2), so ``V = x^T P x`` decreases along the linear closed loop wherever the LQ torque
    ``-K x`` is unsaturated; ``c_lin = u_max^2 / (K P^-1 K^T)`` is the largest level on which ``|K x| <= u_max``
    (the maximum of ``K x`` on ``x^T P x = c`` is ``sqrt(c K P^-1 K^T)``), and at most the level on which
    ``|phi| <= PHI_LINEAR``, where Eq. (2)'s gravity term ``sin(phi)`` is within 5 % of linear (the maximum of
    ``phi`` on the level set is ``sqrt(c (P^-1)_22)``). Docs/swingup.md.

    The supervisor tests the pendulum's state only: the returned ``P`` is the shadow of the level set on the
    ``(phi, phi')`` plane, the Schur complement ``P_pp - P_pa P_aa^-1 P_ap`` (zero on the arm's rows), since the
    supervisor shifts the arm's reference at the catch and the arm's rate is the balance law's to remove.

    Parameters
    ----------
    params : PendulumParams
        The nominal plant.
    torque_limit : float
        The actuator's limit [N m].
    weights : (Q, R), optional
        LQ weights instead of :func:`furutalab.control.lq.default_weights` (a tuned balance law's,
        :class:`furutalab.control.tuned.BalanceDesign`).

    Returns
    -------
    P : ndarray, shape (4, 4)
        The level set's shadow on the pendulum's states (zero on the arm's rows).
    c_lin : float
        The level, in the units of ``x^T P x``.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import PendulumParams
    >>> from furutalab.control.swingup import catch_region
    >>> P, c = catch_region(PendulumParams.preset("paper"), 4.0)
    >>> bool(np.all(np.linalg.eigvalsh(P[1::2, 1::2]) > 0)) and c > 0
    True
    """
    from furutalab.control.lq import default_weights
    from furutalab.control.lq import design as lq_design
    from furutalab.plant.model import linearize

    lim = real_scalar("torque_limit", torque_limit, positive=True)
    d = lq_design(linearize(params), *(default_weights(lim) if weights is None else weights))
    K = d.K.reshape(1, 4)
    Pinv = np.linalg.inv(d.P)
    c = min(lim**2 / float((K @ Pinv @ K.T)[0, 0]), PHI_LINEAR**2 / float(Pinv[1, 1]))
    pen, arm = [1, 3], [0, 2]
    Pp = d.P[np.ix_(pen, pen)] - d.P[np.ix_(pen, arm)] @ np.linalg.solve(d.P[np.ix_(arm, arm)], d.P[np.ix_(arm, pen)])
    shadow = np.zeros((4, 4))
    shadow[np.ix_(pen, pen)] = 0.5 * (Pp + Pp.T)
    return shadow, c


def pendulum_energy(params: PendulumParams, phi: Any, phi_dot: Any) -> np.ndarray:
    """The pendulum's energy of the swing-up law, ``E = G phi'^2 / 2 + m g l (cos phi - 1)``.

    Parameters
    ----------
    params : PendulumParams
        The plant.
    phi : array_like
        Pendulum angle from upright [rad].
    phi_dot : array_like
        Pendulum rate [rad/s].

    Returns
    -------
    ndarray
        ``E`` [J]: 0 upright at rest, ``-2 m g l`` hanging at rest.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import PendulumParams
    >>> from furutalab.control.swingup import pendulum_energy
    >>> p = PendulumParams.preset("paper")
    >>> bool(np.isclose(pendulum_energy(p, np.pi, 0.0), -2 * p.m * p.g * p.l))
    True
    """
    return 0.5 * params.G * np.asarray(phi_dot) ** 2 + params.m * params.g * params.l * (np.cos(phi) - 1.0)


def arm_range(rig: Any, default: float) -> float:
    """The arm's range ``theta_max`` on ``rig``: its end stops' angle where it models them, else ``default``.

    Parameters
    ----------
    rig : Rig or RigParams
        The rig or its hardware.
    default : float
        The range without end stops [rad] (:data:`DEFAULT_ARM_RANGE`: the QUBE's +-135 deg).

    Returns
    -------
    float
        The range [rad].

    Examples
    --------
    >>> from furutalab import Rig
    >>> from furutalab.control.swingup import arm_range
    >>> rig = Rig.preset("qube-servo-3-identified")
    >>> arm_range(rig, 3.0) == rig.hardware.stops.angle  # its identified end stops (about 135 deg)
    True
    """
    hw = getattr(rig, "hardware", rig)
    stops = getattr(hw, "stops", None)
    return float(stops.angle) if stops is not None else real_scalar("default", default, positive=True)


def _swing_block(sw: SwingUpDesign, p: PendulumParams, dt: float, lim: float, b_emf: float, P: np.ndarray,
                 c_lin: float) -> Block:  # fmt: skip
    fields: dict[str, Any] = {k: v for k, v in asdict(sw).items() if k not in ("catch_level", "fall_level")}
    fields.update(dt=dt, torque_limit=lim, b_emf=b_emf, P=P, c_catch=sw.catch_level * c_lin)
    fields["c_fall"] = sw.fall_level * c_lin
    par = pack_swing(plant_vector(p), fields)
    return Block(BLK_SWING, par, np.zeros(SWING_STATE), ("mode", "energy", "u_swing"))


def _sources(balance: str, params: PendulumParams, hw: Any, swing: SwingUpDesign | None,
             bal: BalanceDesign | None, shipped: bool, dt: float = 1e-3) -> tuple[Any, Any, str, str]:  # fmt: skip
    """The swing-up and balance designs ``build_swingup`` uses, and where each came from."""
    src, bsrc = ("given" if swing is not None else "design rule"), ("given" if bal is not None else "design rule")
    if swing is not None or bal is not None or not shipped:
        return swing, bal, src, bsrc
    name = preset_name(params, hw)
    found = None if name is None else shipped_design(name, balance, dt)
    if found is None:
        return None, None, src, bsrc
    path, data = found
    sw = parse_swing(data.get("swingup"), str(path))
    label = f"shipped design {path.name}"
    if data.get("design", {}).get("controller") == balance and "balance" in data:
        return sw, parse_balance(data["balance"], str(path)), label, label
    return sw, None, label, bsrc


def parse_swing(table: Any, where: str) -> SwingUpDesign:
    """A ``[swingup]`` table of a design file as a :class:`SwingUpDesign`.

    Parameters
    ----------
    table : dict
        The table (field names to numbers).
    where : str
        What to name in an error (the file).

    Returns
    -------
    SwingUpDesign
        The design.

    Raises
    ------
    ParameterError
        One line naming ``where`` for a table that is not one, or an unknown field.
    """
    return parse_table(SwingUpDesign, table, where, "swingup")


def build_swingup(
    balance: str,
    params: PendulumParams,
    *,
    rig: Any = None,
    swing: SwingUpDesign | None = None,
    dt: float = 1e-3,
    balance_design: BalanceDesign | None = None,
    shipped: bool = True,
) -> BuiltinController:
    """Swing-up plus a balance controller (``"lq"``, ``"ofsmc"``, ``"ofsmc_do"``, ...) behind a supervisor.

    The program is: sensor filter (rates; angles too on a rig if the balance law uses them filtered; none for
    the full-state LQ on the nominal plant, which sees the true rates), DOB
    (on the unwrapped angles, every sample), swing-up and supervisor, balance law, friction compensation,
    output selection, torque limit. Logged: ``mode`` (0 swing-up, 1 balance), ``energy``, ``u_swing`` and the
    balance law's own signals.

    Parameters
    ----------
    balance : str
        The balance law (a name of :data:`furutalab.catalog.CONTROLLER_NAMES`).
    params : PendulumParams
        The nominal plant the controller is designed for.
    rig : Rig or RigParams, optional
        The rig (its hardware): sensor filter, delay, actuator limit and back-EMF, arm range.
    swing : SwingUpDesign, optional
        The swing-up gains and catch region. Without it (and without ``balance_design``), on a rig preset
        (``params`` and ``rig`` exactly a preset's) with a shipped tuned design
        (:func:`furutalab.control.tuned.shipped_design`, the one tuned for ``dt`` if shipped) and ``shipped``
        True, that design is used, its balance law's parameters too when it was tuned for ``balance``; else the
        rule :func:`design`.
    dt : float
        Sample time [s].
    balance_design : BalanceDesign, optional
        Tuned parameters of the balance law (:class:`furutalab.control.tuned.BalanceDesign`); default its
        design rules.
    shipped : bool
        False: never use a shipped design (the rules, as the paper's figures do).

    Returns
    -------
    BuiltinController
        Named ``swingup_<balance>``; ``description["swingup"]["source"]`` says where the swing-up came from
        (``"given"``, ``"design rule"`` or ``"shipped design RIG--CONTROLLER.toml"``) and
        ``description["balance_source"]`` where the balance law's parameters came from.

    """
    hw = getattr(rig, "hardware", rig)
    swing, balance_design, source, bal_source = _sources(balance, params, hw, swing, balance_design, shipped, dt)
    lim_bal = hw.torque_limit if hw is not None else 4.0
    opts = {} if balance_design is None else balance_design.options(lim_bal)
    bal = build(balance, params, dt=dt, rig=rig, **opts)
    lim, b_emf = actuator_limit(hw, float(bal.description["torque_limit"]))
    sw = design(params, rig=hw, torque_limit=lim) if swing is None else swing
    P, c_lin = catch_region(params, lim, None if balance_design is None else balance_design.options(lim)["weights"])
    blocks = list(bal.blocks)
    front = [b for b in blocks if b.code == BLK_LPF]
    if not front and bal.sensor != "full-state":  # encoders only: the rates come from the sensor filter
        front = [lpf_block(100.0, 0.7, dt, replace_angles=False)]
    dob = [b for b in blocks if b.code == BLK_DOB]
    fc = [b for b in blocks if b.code == BLK_FC]
    law = [b for b in blocks if b.code not in (BLK_LPF, BLK_DOB, BLK_FC, BLK_SAT)]
    sat = [b for b in blocks if b.code == BLK_SAT]
    program = (
        front
        + dob
        + [_swing_block(sw, params, dt, lim, b_emf, P, c_lin)]
        + law
        + fc
        + [Block(BLK_SELECT, np.zeros(1), np.zeros(0), ())]
        + sat
    )
    swing_desc = {**asdict(sw), "torque_limit": lim, "b_emf": b_emf, "c_lin": c_lin, "source": source}
    desc = {**bal.description, "balance_source": bal_source, "swingup": swing_desc}
    return BuiltinController(
        f"swingup_{balance}", program, dt=dt, sensor=bal.sensor, description=desc, n_measurements=bal.n_measurements
    )
