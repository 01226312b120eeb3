"""Friction of the arm joint in the plant, and the controller's Coulomb-friction compensator (Fig. 3).

Arm joint: ``tau_f = c theta_dot + T_c sgn(theta_dot)`` ("Coulomb + viscous", Fig. 3), with the viscous
part ``c`` in :class:`~furutalab.plant.params.PendulumParams` and the Coulomb part here, as

* ``"tanh"``: ``T_c tanh(theta_dot / v_eps)`` (smooth; no true stiction, creeps under any torque);
* ``"karnopp"``: stick-slip (Karnopp 1985). Inside ``|theta_dot| < v_stick`` the joint sticks while the
  torque needed to hold it is at most ``T_s``: the friction then supplies that torque plus a term
  that brings the residual rate to zero with time constant ``tau_stick``; otherwise it slips with
  ``T_c sgn(.)``.

The pendulum bearing has viscous damping ``b_p`` (a field of PendulumParams). Values of the design
docs/dob.md [chosen]: T_c = 0.10 N m, T_s = 0.12 N m.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from furutalab._validate import real_scalar
from furutalab.errors import ParameterError
from furutalab.plant.layouts import PLANT

__all__ = ["ArmFriction", "FrictionCompensator"]

KINDS = ("none", "tanh", "karnopp")


@dataclass(frozen=True)
class ArmFriction:
    """Coulomb friction of the arm joint (the viscous part is ``PendulumParams.c``).

    Parameters
    ----------
    kind : {"none", "tanh", "karnopp"}
    T_c : float
        Coulomb (sliding) friction torque [N m].
    T_s : float
        Break-away (static) torque [N m], ``>= T_c``; Karnopp only. Default ``1.2 T_c`` (docs/dob.md).
    v_eps : float
        Velocity scale of the tanh model [rad/s] (0.01: stiffness T_c / v_eps, fine for RK4 at 0.25 ms).
    v_stick : float
        Half-width of the Karnopp stick band [rad/s].
    tau_stick : float
        Time constant with which a stuck joint's residual rate is brought to zero [s].
    """

    kind: Literal["none", "tanh", "karnopp"] = "karnopp"
    T_c: float = 0.10
    T_s: float | None = None
    v_eps: float = 0.01
    v_stick: float = 1e-3
    tau_stick: float = 1e-3

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ParameterError(f"ArmFriction.kind must be one of {KINDS}, got {self.kind!r}")
        real_scalar("ArmFriction.T_c", self.T_c, nonnegative=True)
        ts = 1.2 * self.T_c if self.T_s is None else real_scalar("ArmFriction.T_s", self.T_s, nonnegative=True)
        if ts < self.T_c:
            raise ParameterError(f"ArmFriction.T_s must be >= T_c = {self.T_c}, got {ts}")
        object.__setattr__(self, "T_s", float(ts))
        real_scalar("ArmFriction.v_eps", self.v_eps, positive=True)
        real_scalar("ArmFriction.v_stick", self.v_stick, positive=True)
        real_scalar("ArmFriction.tau_stick", self.tau_stick, positive=True)

    def plant_fields(self) -> dict[str, float]:
        """The friction fields of the plant vector (:data:`furutalab.plant.layouts.PLANT`), by name.

        Returns
        -------
        dict of str to float
            ``fric_kind`` (0 none, 1 tanh, 2 Karnopp), ``T_c``, ``T_s`` [N m], ``v_eps``, ``v_stick`` [rad/s],
            ``tau_stick`` [s].
        """
        return {
            "fric_kind": float(KINDS.index(self.kind)),
            "T_c": self.T_c,
            "T_s": float(self.T_s),  # type: ignore[arg-type]
            "v_eps": self.v_eps,
            "v_stick": self.v_stick,
            "tau_stick": self.tau_stick,
        }

    def write(self, pv: np.ndarray) -> None:
        """Write the friction slots of a plant vector in place (:meth:`plant_fields` at their declared offsets).

        Parameters
        ----------
        pv : ndarray, shape (PLANT_SIZE,)
            A plant vector (:func:`furutalab.plant.model.plant_vector`), written in place.
        """
        for name, value in self.plant_fields().items():
            pv[PLANT.offset(name)] = value

    def torque(self, v: Any) -> np.ndarray:
        """Sliding friction curve ``T_c sgn(v)`` (tanh-smoothed for ``"tanh"``) [N m] (Fig. 3, without c v).

        Parameters
        ----------
        v : array_like
            Arm rates [rad/s].

        Returns
        -------
        ndarray
            The friction torques [N m] (zeros for ``"none"``).

        Examples
        --------
        >>> from furutalab.plant.friction import ArmFriction
        >>> ArmFriction("karnopp", T_c=0.1).torque([-1.0, 0.0, 2.0]).tolist()
        [-0.1, 0.0, 0.1]
        """
        vv = np.asarray(v, dtype=np.float64)
        if self.kind == "none":
            return np.zeros_like(vv)
        if self.kind == "tanh":
            return self.T_c * np.tanh(vv / self.v_eps)
        return self.T_c * np.sign(vv)

    def to_dict(self) -> dict[str, Any]:
        """Return the fields as a JSON-ready dict.

        Returns
        -------
        dict of str to float
            Field name to value.
        """
        return {
            "kind": self.kind,
            "T_c": self.T_c,
            "T_s": self.T_s,
            "v_eps": self.v_eps,
            "v_stick": self.v_stick,
            "tau_stick": self.tau_stick,
        }


@dataclass(frozen=True)
class FrictionCompensator:
    """Coulomb friction compensation in the controller, ``u_fc = T_c_hat sat(v_hat / v_c)`` (docs/dob.md).

    Parameters
    ----------
    T_c_hat : float
        Estimated Coulomb torque [N m] (e.g. from the staircase test).
    v_c : float
        Width of the linear ramp through zero [rad/s]: avoids chattering on a noisy rate estimate.

    Notes
    -----
    The viscous part is not compensated: it is in the design model (2). ``v_hat`` is the balance law's
    arm-rate estimate (the compensator's for OFSMC, the measured state for the full-state LQ).
    """

    T_c_hat: float
    v_c: float = 0.05

    def __post_init__(self) -> None:
        real_scalar("FrictionCompensator.T_c_hat", self.T_c_hat, nonnegative=True)
        real_scalar("FrictionCompensator.v_c", self.v_c, positive=True)

    def to_dict(self) -> dict[str, Any]:
        """Return the fields as a JSON-ready dict.

        Returns
        -------
        dict of str to float
            Field name to value.
        """
        return {"T_c_hat": self.T_c_hat, "v_c": self.v_c}
