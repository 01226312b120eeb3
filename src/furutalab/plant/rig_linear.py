"""The linearisation of a rig with its hardware effects (docs/identification.md, "The identified rig,
linearised").

:func:`furutalab.plant.model.linearize` linearises Eq. (1) with the viscous ``c`` and ``b_p`` of the
:class:`~furutalab.plant.params.PendulumParams`. A rig adds, about the equilibrium (the arm at the cable's rest
angle):

* the encoder cable's spring: an arm torque ``-k_cable (theta - theta_rest)``;
* the small-signal slope of a smooth (tanh) friction law, ``T_c / v_eps`` [N m s/rad], on the arm and on the
  pendulum bearing (a Karnopp law sticks at zero speed and has no small-signal slope: refused);
* a voltage-driven motor's back-EMF damping ``K_t K_b / R_a`` on the arm (the command ``u`` is the torque the
  motor gives at standstill, the rig's convention).

Each enters the arm / pendulum rows through the inverse inertia matrix (the columns of ``Bd``).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Literal

from furutalab.errors import ParameterError
from furutalab.plant.model import LinearModel, linearize
from furutalab.plant.rig import Rig

__all__ = ["linearize_rig", "small_signal_damping"]


def small_signal_damping(rig: Rig, *, actuator: bool = True) -> tuple[float, float]:
    """The arm's and the pendulum's small-signal damping from the rig's hardware [N m s/rad].

    Beyond the ``c`` and ``b_p`` of its params: the friction laws' slopes at zero speed and, with
    ``actuator``, a voltage amplifier's back-EMF ``K_t K_b / R_a``.

    Parameters
    ----------
    rig : Rig
        The rig.
    actuator : bool
        Include the back-EMF damping of a voltage amplifier.

    Returns
    -------
    tuple of float
        The arm's and the pendulum's damping [N m s/rad].

    Raises
    ------
    ParameterError
        The arm friction is a Karnopp law (no slope at zero speed).

    Examples
    --------
    >>> arm, pen = small_signal_damping(Rig.preset("qube-servo-3"))
    >>> round(arm, 6), pen  # the back-EMF's k_m^2 / R_m alone
    (0.000237, 0.0)
    """
    hw = rig.hardware
    arm = pen = 0.0
    if hw.friction is not None and hw.friction.kind == "tanh":
        arm += hw.friction.T_c / hw.friction.v_eps
    elif hw.friction is not None and hw.friction.kind == "karnopp" and hw.friction.T_c > 0:
        raise ParameterError(
            "rig.hardware.friction is a Karnopp law, which sticks at zero speed and has no small-signal slope; "
            "linearise a rig with a tanh (or no) arm friction"
        )
    if hw.pendulum_friction is not None:
        pen += hw.pendulum_friction.T_c / hw.pendulum_friction.v_eps
    if actuator and hw.actuator == "voltage":
        arm += hw.K_t * hw.K_b / hw.R_a
    return arm, pen


def linearize_rig(rig: Rig, about: Literal["upright", "hanging"] = "upright", *, actuator: bool = True) -> LinearModel:
    """Linearise ``rig`` about an equilibrium with its cable spring and small-signal damping.

    The terms of the module's list are added to :func:`~furutalab.plant.model.linearize`'s Eq. (1) model.

    Parameters
    ----------
    rig : Rig
        The rig.
    about : {"upright", "hanging"}
        The equilibrium.
    actuator : bool
        Include the back-EMF damping (``False`` for a model that adds it itself).

    Returns
    -------
    LinearModel
        ``A``, ``B``, ``Bd`` and the equilibrium ``x_eq`` (the arm at the cable's rest angle).

    Examples
    --------
    >>> rig = Rig.preset("qube-servo-3-identified")
    >>> lin = linearize_rig(rig, "hanging")
    >>> bool(lin.A[2, 0] < 0), bool(lin.x_eq[0] == rig.hardware.cable.rest)  # the cable pulls the arm back
    (True, True)
    """
    lin = linearize(rig.params, about)
    arm, pen = small_signal_damping(rig, actuator=actuator)
    A = lin.A.copy()
    A[2:, 2] -= lin.Bd[2:, 0] * arm
    A[2:, 3] -= lin.Bd[2:, 1] * pen
    x_eq = lin.x_eq.copy()
    cable = rig.hardware.cable
    if cable is not None:
        A[2:, 0] -= lin.Bd[2:, 0] * cable.stiffness
        x_eq[0] = cable.rest
    return replace(lin, A=A, x_eq=x_eq)
