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
from furutalab.control.blocks import BLK_DOB, BLK_FC, BLK_LPF, BLK_SAT, BLK_SELECT, BLK_SWING, pack_swing
from furutalab.control.controllers import Block, BuiltinController, build, lpf_block
from furutalab.errors import ParameterError
from furutalab.plant.model import plant_vector
from furutalab.plant.params import PendulumParams

__all__ = ["SwingUpDesign", "design", "build_swingup", "pendulum_energy"]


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
    k_theta, k_theta_dot : float
        The weak arm PD [1/s^2, 1/s] that keeps theta bounded.
    eps : float
        Width of the tanh that replaces sgn(phi' cos phi) [rad/s].
    catch_angle, catch_energy : float
        Catch when ``|wrap(phi)| < catch_angle`` [rad] and ``|E| / (2 m g l) < catch_energy``.
    fall_angle : float
        Fall back to swing-up when ``|wrap(phi)| > fall_angle`` [rad] (hysteresis against the catch angle).
    theta_clip : float
        At the catch the balance law's arm reference is shifted so that its arm error is at most
        +-theta_clip [rad]; the shift then returns to zero at ``theta_rate``.
    theta_rate : float
        Rate at which the arm reference returns to zero after the catch [rad/s].
    fade_time : float
        The DOB estimate is faded in over this time after the catch [s].
    """

    k_E: float
    a_max: float
    E_ref: float = 0.0
    k_theta: float = 2.0
    k_theta_dot: float = 1.5
    eps: float = 0.05
    catch_angle: float = 0.35
    catch_energy: float = 0.10
    fall_angle: float = 0.8
    theta_clip: float = 0.6
    fade_time: float = 0.2
    theta_rate: float = 0.3

    def __post_init__(self) -> None:
        for k, v in asdict(self).items():
            zero_ok = k in ("E_ref", "k_theta", "k_theta_dot", "fade_time", "theta_rate")
            real_scalar(f"SwingUpDesign.{k}", v, nonnegative=zero_ok, positive=not zero_ok)
        if self.fall_angle <= self.catch_angle:
            raise ParameterError(
                f"fall_angle must exceed catch_angle = {self.catch_angle} (hysteresis), got {self.fall_angle}"
            )


#: Astrom & Furuta's ratio n = R a_max / g [chosen, docs/swingup.md: 0.44 gives two pumping swings]
N_RATIO = 0.44
#: Energy gain per unit of normalised energy E / (2 m g l) [rad/s^2] [chosen]: docs/swingup.md
#: k_E = 200 (rad/s^2)/J on the paper's plant (2 m g l = 0.3767 J).
K_E_NORMALISED = 200.0 * 2 * 0.12 * 9.81 * 0.16


def design(params: PendulumParams, *, n_ratio: float = N_RATIO, **overrides: float) -> SwingUpDesign:
    """Default swing-up gains for ``params``: ``a_max = n g / R`` and ``k_E = K_E_NORMALISED / (2 m g l)``.

    For the paper's plant this is docs/swingup.md: a_max = 14.9 rad/s^2, k_E = 200 (rad/s^2)/J. Any field of
    :class:`SwingUpDesign` may be overridden.
    """
    n = real_scalar("n_ratio", n_ratio, positive=True)
    base = {"k_E": K_E_NORMALISED / (2 * params.m * params.g * params.l), "a_max": n * params.g / params.R}
    base.update(overrides)
    return SwingUpDesign(**base)


def pendulum_energy(params: PendulumParams, phi: Any, phi_dot: Any) -> np.ndarray:
    """``E = G phi'^2 / 2 + m g l (cos phi - 1)`` [J], the pendulum's energy of the swing-up law."""
    return 0.5 * params.G * np.asarray(phi_dot) ** 2 + params.m * params.g * params.l * (np.cos(phi) - 1.0)


def _swing_block(sw: SwingUpDesign, p: PendulumParams, dt: float, lim: float) -> Block:
    fields = {
        "k_E": sw.k_E,
        "a_max": sw.a_max,
        "E_ref": sw.E_ref,
        "k_theta": sw.k_theta,
        "k_theta_dot": sw.k_theta_dot,
        "eps": sw.eps,
        "catch_angle": sw.catch_angle,
        "catch_energy": sw.catch_energy,
        "fall_angle": sw.fall_angle,
        "theta_clip": sw.theta_clip,
        "fade_time": sw.fade_time,
        "dt": dt,
        "torque_limit": lim,
        "theta_rate": sw.theta_rate,
    }
    par = pack_swing(plant_vector(p), fields)
    return Block(BLK_SWING, par, np.zeros(4), ("mode", "energy", "u_swing"))


def build_swingup(
    balance: str,
    params: PendulumParams,
    *,
    rig: Any = None,
    swing: SwingUpDesign | None = None,
    dt: float = 1e-3,
) -> BuiltinController:
    """Swing-up plus a balance controller (``"lq"``, ``"ofsmc"``, ``"ofsmc_do"``, ...) behind a supervisor.

    The program is: sensor filter (rates; angles too on a rig if the balance law uses them filtered; none for
    the full-state LQ on the nominal plant, which sees the true rates), DOB
    (on the unwrapped angles, every sample), swing-up and supervisor, balance law, friction compensation,
    output selection, torque limit. Logged: ``mode`` (0 swing-up, 1 balance), ``energy``, ``u_swing`` and the
    balance law's own signals.
    """
    bal = build(balance, params, dt=dt, rig=rig)
    lim = float(bal.description["torque_limit"])
    sw = design(params) if swing is None else swing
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
        + [_swing_block(sw, params, dt, lim)]
        + law
        + fc
        + [Block(BLK_SELECT, np.zeros(1), np.zeros(0), ())]
        + sat
    )
    desc = {**bal.description, "swingup": asdict(sw)}
    return BuiltinController(
        f"swingup_{balance}", program, dt=dt, sensor=bal.sensor, description=desc, n_measurements=bal.n_measurements
    )
