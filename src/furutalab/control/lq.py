"""Linear-quadratic (LQ) state-feedback designs: continuous, discrete (ZOH) and delay-augmented."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray
from scipy.signal import cont2discrete

from furutalab._validate import real_scalar, square
from furutalab.errors import DesignError
from furutalab.plant.model import LinearModel

__all__ = ["LQDesign", "design", "default_weights", "DEFAULT_Q", "DEFAULT_R"]

#: Default state weight on ``[theta, phi, theta_dot, phi_dot]`` [chosen].
#: Chosen so that the full-state LQ regulates from phi(0) = 0.37 rad on the paper's plant with a
#: peak torque below the 4 N m limit: K = [-0.447, -10.28, -0.580, -1.564], so the torque at t = 0 is
#: ``|K_phi| * 0.37`` = 3.80 N m (5 % headroom, no saturation); phi settles (2 % band) in 2.7 s and theta in
#: 2.3 s, with closed-loop poles of modulus 6.7 and 2.2 rad/s. The heavier weights Q = diag(1, 10, 0.01, 0.01), R = 1
#: Q = diag(1, 10, 0.01, 0.01), R = 1 ask for 4.98 N m at t = 0 and saturate.
DEFAULT_Q: NDArray[np.float64] = np.diag([1.0, 1.0, 0.01, 0.01])
#: Default input weight [chosen], see :data:`DEFAULT_Q`.
DEFAULT_R: float = 5.0


def default_weights(torque_limit: float = 4.0) -> tuple[NDArray[np.float64], float]:
    """Return the default LQ weights for a torque limit: :data:`DEFAULT_Q` and ``DEFAULT_R (4 / limit)^2``.

    Scaling R with the square of the limit keeps the torque the design asks for in the same proportion to
    what the actuator can give, so the same rule serves the paper's 4 N m motor and a QUBE-Servo's 0.05 N m.

    Parameters
    ----------
    torque_limit : float
        The actuator's torque limit [N m], > 0.

    Returns
    -------
    Q : ndarray, shape (4, 4)
        State weight on ``[theta, phi, theta_dot, phi_dot]`` (a copy of :data:`DEFAULT_Q`).
    R : float
        Input weight [1/(N m)^2 relative to Q].

    Raises
    ------
    ParameterError
        If ``torque_limit`` is not a positive number.

    Examples
    --------
    >>> from furutalab.control.lq import default_weights
    >>> default_weights(4.0)[1], default_weights(2.0)[1]
    (5.0, 20.0)
    """
    lim = real_scalar("torque_limit", torque_limit, positive=True)
    return DEFAULT_Q.copy(), DEFAULT_R * (4.0 / lim) ** 2


@dataclass(frozen=True)
class LQDesign:
    """A state-feedback gain ``u = -K x`` and its certificates, made by :func:`design` (docs/ofsmc.md).

    Parameters
    ----------
    K : ndarray, shape (1, n)
        Gain [N m per state unit]. With ``delay=True`` the last entry multiplies ``u_{k-1}``.
    P : ndarray, shape (n, n)
        Riccati solution; the optimal cost from ``x0`` is ``x0^T P x0`` [J s for the continuous case].
    Q, R : ndarray
        Weights used.
    poles : ndarray
        Closed-loop eigenvalues: of ``A - B K`` [rad/s] (continuous) or of ``Ad - Bd K`` (discrete).
    dt : float or None
        Sample time [s] of a discrete design; None for the continuous design.
    delay : bool
        True if the design includes a one-sample computation delay (state ``[x; u_{k-1}]``).
    """

    K: NDArray[np.float64]
    P: NDArray[np.float64]
    Q: NDArray[np.float64]
    R: NDArray[np.float64]
    poles: NDArray[Any]
    dt: float | None
    delay: bool

    @property
    def kind(self) -> str:
        """``"continuous"``, ``"discrete"`` or ``"discrete+delay"``."""
        if self.dt is None:
            return "continuous"
        return "discrete+delay" if self.delay else "discrete"


def design(
    model: LinearModel,
    Q: ArrayLike | None = None,
    R: ArrayLike | float | None = None,
    *,
    dt: float | None = None,
    delay: bool = False,
) -> LQDesign:
    """Design an LQ regulator for ``model``.

    Parameters
    ----------
    model : LinearModel
        Plant linearisation (:func:`furutalab.plant.model.linearize`).
    Q : array_like, shape (n, n), optional
        State weight (default :data:`DEFAULT_Q`). With ``delay=True`` an (n+1)-square Q may be given;
        an n-square Q is padded with a tiny 1e-6 weight on ``u_{k-1}`` (docs/rig.md).
    R : float or array_like, shape (1, 1), optional
        Input weight (default :data:`DEFAULT_R`).
    dt : float, optional
        Sample time [s]. If given, the design is discrete on the ZOH model (scipy ``cont2discrete``)
        and solved with ``solve_discrete_are``; otherwise continuous (``solve_continuous_are``).
    delay : bool
        Augment the discrete model with a one-sample computation delay. Needs ``dt``.

    Returns
    -------
    LQDesign
        The gain, the Riccati solution, the weights and the closed-loop poles.

    Raises
    ------
    DesignError
        If ``delay`` is set without ``dt``, Q is not symmetric positive semi-definite, R is not positive, or
        the Riccati equation has no stabilising solution.
    DimensionError
        If Q or R has the wrong shape.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import PendulumParams, linearize, lq
    >>> d = lq.design(linearize(PendulumParams.preset("paper")), np.diag([1, 10, 0.01, 0.01]), 1.0)
    >>> np.round(d.K, 4)
    array([[ -1.    , -13.4534,  -0.9229,  -2.0027]])
    """
    A, B = model.A, model.B
    n = A.shape[0]
    Qm = np.asarray(DEFAULT_Q if Q is None else Q, dtype=np.float64)
    Rm = np.atleast_2d(np.asarray(DEFAULT_R if R is None else R, dtype=np.float64))
    if delay and dt is None:
        raise DesignError("delay=True needs a sample time dt (the delay is one sample)")
    n_aug = n + 1 if delay else n
    if delay and Qm.shape == (n, n):
        Qm = sla.block_diag(Qm, 1e-6)
    Qm = square("Q", Qm, n_aug)
    Rm = square("R", Rm, 1)
    if not np.allclose(Qm, Qm.T) or np.min(np.linalg.eigvalsh(0.5 * (Qm + Qm.T))) < -1e-12:
        raise DesignError(f"Q must be symmetric positive semi-definite, got eigenvalues {np.linalg.eigvalsh(Qm)}")
    if Rm[0, 0] <= 0:
        raise DesignError(f"R must be positive definite, got {Rm[0, 0]}")
    try:
        if dt is None:
            P = sla.solve_continuous_are(A, B, Qm, Rm)
            K = np.linalg.solve(Rm, B.T @ P)
            poles = np.linalg.eigvals(A - B @ K)
        else:
            Ts = real_scalar("dt", dt, positive=True)
            Ad, Bd, *_ = cont2discrete((A, B, np.eye(n), np.zeros((n, 1))), Ts, method="zoh")
            if delay:
                Ad = np.block([[Ad, Bd], [np.zeros((1, n)), np.zeros((1, 1))]])
                Bd = np.vstack([np.zeros((n, 1)), np.ones((1, 1))])
            P = sla.solve_discrete_are(Ad, Bd, Qm, Rm)
            K = np.linalg.solve(Rm + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
            poles = np.linalg.eigvals(Ad - Bd @ K)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"LQ Riccati equation has no stabilising solution: {exc}") from exc
    return LQDesign(K=K, P=P, Q=Qm, R=Rm, poles=poles, dt=None if dt is None else float(dt), delay=delay)
