"""Quanser's published linear model of the QUBE-Servo rotary pendulum, and furutalab's model in its units
(docs/rig.md, "QUBE-Servo presets against the vendor's model").

Quanser's model takes the state ``[theta, alpha, theta', alpha']`` with ``alpha = 0`` upright and positive the
other way round from furutalab's ``phi`` (``alpha = -phi``), and the motor voltage as input. It writes the arm's
inertia as ``J_r = m_r L_r^2 / 12`` and the pendulum's as ``J_p = m_p L_p^2 / 12`` about its centre, with the
pendulum's centre of mass at ``L_p / 2``; then ``J_t = J_r J_p + m_p (L_p/2)^2 J_r + J_p m_p L_r^2`` is the
``E G - F^2`` of :func:`furutalab.plant.model.linearize` and the two models agree term by term.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from furutalab.plant.rig import Rig
from furutalab.plant.rig_linear import linearize_rig

__all__ = ["quanser_model", "voltage_model", "lqr_gain", "SIGN"]

#: furutalab's state in Quanser's coordinates: ``x_quanser = SIGN * x_furutalab`` (alpha = -phi)
SIGN = np.array([1.0, -1.0, 1.0, -1.0])


def quanser_model(
    Rm: float, km: float, mr: float, Lr: float, mp: float, Lp: float, Dr: float, Dp: float, g: float = 9.81
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return Quanser's linear rotary-pendulum model ``x' = A x + B V_m`` (state and units as the module says).

    Theory and the comparison with furutalab's presets: docs/rig.md.

    Parameters
    ----------
    Rm : float
        Motor terminal resistance [ohm].
    km : float
        Motor back-EMF (= torque) constant [V s/rad].
    mr : float
        Arm mass [kg].
    Lr : float
        Arm length [m].
    mp : float
        Pendulum mass [kg].
    Lp : float
        Pendulum length [m] (centre of mass at ``Lp / 2``).
    Dr : float
        Viscous damping of the arm [N m s/rad].
    Dp : float
        Viscous damping of the pendulum [N m s/rad].
    g : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    A : ndarray, shape (4, 4)
        State matrix for ``[theta, alpha, theta', alpha']`` [rad, rad/s].
    B : ndarray, shape (4, 1)
        Input matrix for the motor voltage ``V_m`` [V].

    Examples
    --------
    >>> import numpy as np
    >>> A, B = quanser_model(8.4, 0.042, 0.095, 0.085, 0.024, 0.129, 1e-3, 5e-5)
    >>> np.round(lqr_gain(A, B), 2)  # the gain of Quanser's QUBE-Servo 2 balance example, Q = I, R = 1
    array([-1.  , 35.3 , -1.5 ,  3.11])
    """
    Jr, Jp, l = mr * Lr**2 / 12, mp * Lp**2 / 12, Lp / 2
    Jt = Jr * Jp + mp * l**2 * Jr + Jp * mp * Lr**2
    A = np.array(
        [
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, mp**2 * l**2 * Lr * g / Jt, -Dr * (Jp + mp * l**2) / Jt, -mp * l * Lr * Dp / Jt],
            [0.0, mp * g * l * (Jr + mp * Lr**2) / Jt, -mp * l * Lr * Dr / Jt, -Dp * (Jr + mp * Lr**2) / Jt],
        ]
    )
    B = np.array([0.0, 0.0, (Jp + mp * l**2) / Jt, mp * l * Lr / Jt])
    A[2, 2] -= km**2 / Rm * B[2]
    A[3, 2] -= km**2 / Rm * B[3]
    return A, (km / Rm * B)[:, None]


def voltage_model(rig: Rig) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return furutalab's upright linearisation of ``rig`` with the voltage as input, in Quanser's coordinates.

    The motor gives the torque ``K_t (V - K_b theta') / R_a`` (inductance neglected); the mechanics are Eq. (2)
    with the rig's cable spring and small-signal friction (:func:`furutalab.plant.rig_linear.linearize_rig`), the
    states mapped by :data:`SIGN` (docs/rig.md).

    Parameters
    ----------
    rig : Rig
        The rig; its ``params`` and ``hardware`` (``K_t`` [N m/A], ``K_b`` [V s/rad], ``R_a`` [ohm]) are used.

    Returns
    -------
    A : ndarray, shape (4, 4)
        State matrix for ``[theta, alpha, theta', alpha']`` [rad, rad/s].
    B : ndarray, shape (4, 1)
        Input matrix for the motor voltage [V].

    Examples
    --------
    >>> from furutalab.plant.rig import Rig
    >>> A, B = voltage_model(Rig.preset("qube-servo-2"))
    >>> A.shape, B.shape
    ((4, 4), (4, 1))
    """
    lin = linearize_rig(rig, "upright", actuator=False)
    hw = rig.hardware
    T = np.diag(SIGN)
    A = T @ lin.A @ T
    B = T @ lin.B
    A[:, 2] -= hw.K_t * hw.K_b / hw.R_a * B[:, 0]
    return A, B * hw.K_t / hw.R_a


def lqr_gain(A: NDArray[np.float64], B: NDArray[np.float64], q: float = 1.0, r: float = 1.0) -> NDArray[np.float64]:
    """Return the LQR gain ``K`` (``u = -K x``) for ``Q = q I`` and ``R = r I`` (python-control).

    Parameters
    ----------
    A : ndarray, shape (n, n)
        State matrix.
    B : ndarray, shape (n, m)
        Input matrix.
    q : float
        Weight of every state in ``Q = q I``.
    r : float
        Weight of every input in ``R = r I``.

    Returns
    -------
    ndarray
        The gain, flattened (length ``n`` for one input).
    """
    import control

    K, _, _ = control.lqr(A, B, q * np.eye(A.shape[0]), r * np.eye(B.shape[1]))
    return np.asarray(K).ravel()
