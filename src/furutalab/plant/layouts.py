"""The packed vectors of the plant layer, declared once (docs/compiled.md, "Packed vectors").

* :data:`PLANT`: the plant vector of :func:`furutalab.plant.model.plant_vector`, Eq. (1)'s parameters (Table 1) in
  the order of :meth:`PendulumParams.to_array`, then the arm's Coulomb friction
  (:class:`furutalab.plant.friction.ArmFriction`);
* :data:`RIG`: the rig vector of :func:`furutalab.plant.rig.rig_vector`, the actuator, DAC, encoders, noise,
  delay and noise seed, then a tip payload (:data:`PAYLOAD`) and the real-rig effects (:data:`EFFECTS`).

:mod:`furutalab.plant.model`, :mod:`furutalab.plant.rig` and :mod:`furutalab.plant.rig_effects` derive their
module-level offsets (``P_*``, ``R_*``) from these declarations.
"""

from __future__ import annotations

from furutalab.numerics.layout import Layout

__all__ = ["PLANT", "PAYLOAD", "EFFECTS", "RIG"]

#: Eq. (1)'s parameters [SI], then the arm friction: kind (0 none, 1 tanh, 2 Karnopp), T_c, T_s [N m], v_eps,
#: v_stick [rad/s], tau_stick [s]
PLANT = Layout.scalars(
    "plant vector",
    ("J_arm", "J_pen", "m", "R", "l", "c", "g", "b_p", "fric_kind", "T_c", "T_s", "v_eps", "v_stick", "tau_stick"),
)

#: the water tip (:class:`furutalab.plant.rig.WaterTip`): a flag (1 when present), the fixed tip mass [kg] and its
#: distance from the pivot [m], the slosh mass [kg], the slosh pendulum's length [m] and its damping [N m s/rad]
PAYLOAD = Layout.scalars("payload", ("on", "m_fixed", "l_fixed", "m_slosh", "l_slosh", "b_slosh"))

#: the real-rig effects (:mod:`furutalab.plant.rig_effects`): a flag (1 when a joint effect is on), the cable's
#: stiffness and rest angle, the end stops' angle, stiffness and damping, the pendulum bearing's dry friction and
#: its velocity scale, the amplifier's dead band and the host's compensation of it
EFFECTS = Layout.scalars(
    "rig effects",
    ("on", "k_cable", "theta_rest", "stop", "k_stop", "d_stop", "T_pen", "v_eps_pen", "db_width", "db_comp"),
)

#: actuator mode (0 ideal, 1 current, 2 voltage), K_t, R_a, L_a, I_max, V_s, tau_current, the DAC step [N m], the
#: encoders' steps [rad], the noise standard deviation [rad], the delay [samples], K_b, the noise seed; the payload,
#: then the effects
RIG = Layout(
    "rig vector",
    (
        *Layout.scalars(
            "rig actuator and sensing",
            ("mode", "K_t", "R_a", "L_a", "I_max", "V_s", "tau_current", "dac_step", "enc_theta", "enc_phi",
             "noise", "delay", "K_b", "seed"),
        ).fields,
        ("payload", PAYLOAD),
        ("effects", EFFECTS),
    ),
)  # fmt: skip
