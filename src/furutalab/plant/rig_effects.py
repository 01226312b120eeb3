"""Effects of real rigs beyond friction and the actuator: the encoder cable's spring, the arm's end stops, dry
friction in the pendulum bearing, and an amplifier dead band with its compensation (docs/rig.md, "Effects of
real rigs").

Each is off (``None``) by default, since the paper's rig has none of them; the QUBE-Servo presets switch them
on. They enter the rig's equations of motion as joint torques, computed at every RK4 stage by
:func:`joint_torques`:

* cable: ``-k (theta - theta_rest)`` on the arm (a torsional spring, potential ``k (theta - theta_rest)^2 / 2``);
* end stops at ``+-angle``: past the stop by ``delta``, ``-k_s delta - d_s theta'``, pushing only, where
  ``d_s = 2 zeta sqrt(k_s J_eff)`` with ``zeta`` chosen so that the contact's restitution is ``e``
  (:func:`contact_restitution`) for the arm's effective inertia ``J_eff = E - F^2 / G`` (an impulsive torque on
  the arm moves the free pendulum too);
* pendulum bearing: ``-T_c tanh(phi' / v_eps)`` (smooth Coulomb, as the arm's ``"tanh"`` friction);
* dead band (on the command path, after the DAC): commands with ``|u| <= width`` give no output, larger ones
  ``u - sgn(u) width``; the host's compensation adds ``sgn(u) compensation`` to every non-zero command first.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from furutalab._jit import inline_kernel, scalar_kernel
from furutalab._validate import real_scalar
from furutalab.errors import ParameterError

__all__ = ["Cable", "EndStops", "PendulumFriction", "DeadBand", "restitution_zeta", "contact_restitution"]

# slots of the rig vector (after the actuator and payload slots of furutalab.plant.rig)
R_EXTRA, R_KCAB, R_THREST, R_STOP, R_KSTOP, R_DSTOP, R_TCP, R_VEPSP, R_DBW, R_DBC = range(20, 30)
N_EFFECTS = 10


@dataclass(frozen=True)
class Cable:
    """The encoder cable's torsional spring on the arm.

    Parameters
    ----------
    stiffness : float
        ``k`` [N m/rad], >= 0.
    rest : float
        Rest angle ``theta_rest`` [rad] at which the cable exerts no torque.
    """

    stiffness: float
    rest: float = 0.0

    def __post_init__(self) -> None:
        real_scalar("Cable.stiffness", self.stiffness, nonnegative=True)
        real_scalar("Cable.rest", self.rest)

    def to_dict(self) -> dict[str, Any]:
        """The effect as a JSON-ready dict of its fields.

        Returns
        -------
        dict
            Field name -> value (SI units).
        """
        return {"stiffness": self.stiffness, "rest": self.rest}


def contact_restitution(zeta: float) -> float:
    """Coefficient of restitution of a push-only linear spring-damper contact.

    In units of the contact's natural frequency the penetration is ``delta = exp(-zeta t) sin(w_d t) / w_d`` for
    unit impact speed; the contact torque ``delta + 2 zeta delta'`` first reaches zero at
    ``w_d t* = pi - atan2(2 zeta w_d, 1 - 2 zeta^2)``, where the arm leaves with speed ``-delta'(t*)``.

    Parameters
    ----------
    zeta : float
        The contact's damping ratio, below 1.

    Returns
    -------
    float
        The restitution, the ratio of the leaving to the arriving speed.

    Examples
    --------
    >>> contact_restitution(0.0)
    1.0
    """
    wd = np.sqrt(1.0 - zeta * zeta)
    th = np.pi - np.arctan2(2.0 * zeta * wd, 1.0 - 2.0 * zeta * zeta)
    return float(-np.exp(-zeta * th / wd) * (np.cos(th) - zeta / wd * np.sin(th)))


#: the smallest restitution the push-only linear contact reaches below critical damping
MIN_RESTITUTION = 0.15


def restitution_zeta(e: float) -> float:
    """Damping ratio of the push-only linear spring-damper contact with restitution ``e``.

    :func:`contact_restitution` inverted.

    Parameters
    ----------
    e : float
        The restitution, ``MIN_RESTITUTION <= e <= 1``.

    Returns
    -------
    float
        The damping ratio ``zeta``.

    Examples
    --------
    >>> restitution_zeta(1.0)
    0.0
    >>> round(contact_restitution(restitution_zeta(0.5)), 12)
    0.5
    """
    if e >= 1.0:
        return 0.0
    return float(brentq(lambda z: contact_restitution(z) - e, 0.0, 0.999, xtol=1e-14))


@dataclass(frozen=True)
class EndStops:
    """Mechanical stops of the arm at ``+-angle``: a stiff spring-damper contact.

    Parameters
    ----------
    angle : float
        Where the contact starts [rad] (QUBE-Servo: 135 deg).
    stiffness : float
        Contact stiffness ``k_s`` [N m/rad].
    restitution : float
        Coefficient of restitution ``e`` in [0.15, 1]: the rebound speed over the impact speed (a push-only
        linear contact cannot lose more below critical damping).
    """

    angle: float = 0.75 * np.pi
    stiffness: float = 5.0
    restitution: float = 0.5

    def __post_init__(self) -> None:
        real_scalar("EndStops.angle", self.angle, positive=True)
        real_scalar("EndStops.stiffness", self.stiffness, positive=True)
        e = real_scalar("EndStops.restitution", self.restitution, positive=True)
        if not MIN_RESTITUTION <= e <= 1.0:
            raise ParameterError(f"EndStops.restitution must be in [{MIN_RESTITUTION}, 1], got {e:g}")

    def damping(self, inertia: float) -> float:
        """The contact's damping ``d_s = 2 zeta sqrt(k_s J_eff)`` [N m s/rad].

        Parameters
        ----------
        inertia : float
            The arm's effective inertia ``J_eff`` [kg m^2].

        Returns
        -------
        float
            ``d_s`` [N m s/rad], with ``zeta`` from :func:`restitution_zeta`.
        """
        return 2.0 * restitution_zeta(self.restitution) * float(np.sqrt(self.stiffness * inertia))

    def to_dict(self) -> dict[str, Any]:
        """The effect as a JSON-ready dict of its fields.

        Returns
        -------
        dict
            Field name -> value (SI units).
        """
        return {"angle": self.angle, "stiffness": self.stiffness, "restitution": self.restitution}


@dataclass(frozen=True)
class PendulumFriction:
    """Dry (Coulomb) friction in the pendulum bearing, ``T_c tanh(phi' / v_eps)`` [N m].

    Parameters
    ----------
    T_c : float
        The dry friction torque [N m], >= 0.
    v_eps : float
        The speed scale of the smoothed sign [rad/s], > 0.
    """

    T_c: float
    v_eps: float = 0.01

    def __post_init__(self) -> None:
        real_scalar("PendulumFriction.T_c", self.T_c, nonnegative=True)
        real_scalar("PendulumFriction.v_eps", self.v_eps, positive=True)

    def to_dict(self) -> dict[str, Any]:
        """The effect as a JSON-ready dict of its fields.

        Returns
        -------
        dict
            Field name -> value (SI units).
        """
        return {"T_c": self.T_c, "v_eps": self.v_eps}


@dataclass(frozen=True)
class DeadBand:
    """The amplifier's dead band and the host's compensation of it.

    Parameters
    ----------
    width : float
        Commands with ``|u| <= width`` give no output [N m of command], >= 0.
    compensation : float
        Added as ``sgn(u) compensation`` to every non-zero command by the host [N m], >= 0.
    """

    width: float
    compensation: float = 0.0

    def __post_init__(self) -> None:
        real_scalar("DeadBand.width", self.width, nonnegative=True)
        real_scalar("DeadBand.compensation", self.compensation, nonnegative=True)

    def to_dict(self) -> dict[str, Any]:
        """The effect as a JSON-ready dict of its fields.

        Returns
        -------
        dict
            Field name -> value (SI units).
        """
        return {"width": self.width, "compensation": self.compensation}


def write_effects(v: np.ndarray, hw: Any, inertia: float) -> None:
    """Fill the effect slots of a rig vector from a :class:`~furutalab.plant.rig.RigParams`; ``inertia`` is
    the arm's effective inertia for the stops' damping [kg m^2]."""
    if hw.cable is not None:
        v[R_KCAB], v[R_THREST] = hw.cable.stiffness, hw.cable.rest
    if hw.stops is not None:
        v[R_STOP], v[R_KSTOP], v[R_DSTOP] = hw.stops.angle, hw.stops.stiffness, hw.stops.damping(inertia)
    if hw.pendulum_friction is not None:
        v[R_TCP], v[R_VEPSP] = hw.pendulum_friction.T_c, hw.pendulum_friction.v_eps
    if hw.deadband is not None:
        v[R_DBW], v[R_DBC] = hw.deadband.width, hw.deadband.compensation
    v[R_EXTRA] = float(v[R_KCAB] != 0.0 or v[R_STOP] > 0.0 or v[R_TCP] > 0.0)


# ----------------------------------------------------------------------------- compiled pieces
@scalar_kernel
def joint_torques(th, thd, phd, rv):  # pragma: no cover - compiled
    """The cable, end-stop and pendulum dry-friction torques ``(tau_arm, tau_pen)`` [N m] at a state."""
    ta = -rv[R_KCAB] * (th - rv[R_THREST])
    lim = rv[R_STOP]
    if lim > 0.0:
        if th > lim:
            ta += min(-rv[R_KSTOP] * (th - lim) - rv[R_DSTOP] * thd, 0.0)
        elif th < -lim:
            ta += max(-rv[R_KSTOP] * (th + lim) - rv[R_DSTOP] * thd, 0.0)
    tp = 0.0
    if rv[R_TCP] > 0.0:
        tp = -rv[R_TCP] * np.tanh(phd / rv[R_VEPSP])
    return ta, tp


@inline_kernel
def deadband(u, rv):  # pragma: no cover - compiled
    """The amplifier's dead band on a command that the host has compensated (see the module docstring)."""
    w = rv[R_DBW]
    if w <= 0.0:
        return u
    if abs(u) <= w:
        return 0.0
    return u - w if u > 0.0 else u + w


@inline_kernel
def precompensate(u, rv):  # pragma: no cover - compiled
    """The host's dead-band compensation ``u + sgn(u) compensation``."""
    comp = rv[R_DBC]
    if comp <= 0.0 or u == 0.0:
        return u
    return u + comp if u > 0.0 else u - comp


def effects_energy(hw: Any, theta: np.ndarray) -> np.ndarray:
    """Potential energy [J] stored in the cable and the end-stop springs at arm angles ``theta`` [rad]."""
    th = np.asarray(theta, float)
    E = np.zeros_like(th)
    if hw.cable is not None:
        E += 0.5 * hw.cable.stiffness * (th - hw.cable.rest) ** 2
    if hw.stops is not None:
        over = np.maximum(np.abs(th) - hw.stops.angle, 0.0)
        E += 0.5 * hw.stops.stiffness * over**2
    return E
