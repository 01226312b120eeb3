"""The nonlinear Lagrangian model of Eq. (1), its linearisation (Eq. 2) and transfer functions.

State ``x = [theta, phi, theta_dot, phi_dot]`` (arm angle, pendulum angle from upright, rates) [rad, rad/s];
input ``u`` = arm torque [N m]. External torques may act on both axes.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from furutalab._jit import inline_kernel, kernel, scalar_kernel
from furutalab._validate import array
from furutalab.errors import ParameterError
from furutalab.plant.layouts import PLANT
from furutalab.plant.params import PendulumParams

__all__ = [
    "THETA",
    "PHI",
    "THETA_DOT",
    "PHI_DOT",
    "N_STATES",
    "LinearModel",
    "mass_matrix",
    "coriolis_matrix",
    "gravity_vector",
    "state_derivative",
    "energy",
    "linearize",
    "transfer_functions",
    "plant_vector",
    "accel",
    "accel_viscous",
    "rhs",
]

THETA, PHI, THETA_DOT, PHI_DOT = 0, 1, 2, 3
N_STATES = 4

# Offsets of the plant vector the compiled kernels read, from its declaration (furutalab.plant.layouts.PLANT).
P_JARM, P_JPEN, P_M, P_R, P_L, P_C, P_G, P_BP = PLANT.offsets("J_arm", "J_pen", "m", "R", "l", "c", "g", "b_p")
P_FRIC_KIND, P_TC, P_TS, P_VEPS, P_VSTICK, P_TAUSTICK = PLANT.offsets(
    "fric_kind", "T_c", "T_s", "v_eps", "v_stick", "tau_stick"
)
PLANT_SIZE = PLANT.size
FRIC_NONE, FRIC_TANH, FRIC_KARNOPP = 0, 1, 2


def plant_vector(params: PendulumParams, friction: Any = None) -> NDArray[np.float64]:
    """Pack ``params`` (and an optional arm friction) into the plant vector the compiled kernels read.

    Parameters
    ----------
    params : PendulumParams
        The Eq. (1) parameters (Table 1).
    friction : furutalab.plant.friction.ArmFriction, optional
        Coulomb friction of the arm joint; ``None`` leaves the viscous ``c`` only.

    Returns
    -------
    ndarray, shape (14,)
        ``params.to_array()`` in slots 0-7, then the friction kind and constants (zeros without friction).

    Examples
    --------
    >>> from furutalab import PendulumParams
    >>> from furutalab.plant.model import plant_vector
    >>> p = PendulumParams.preset("paper")
    >>> v = plant_vector(p)
    >>> v.shape, bool((v[:8] == p.to_array()).all()), float(v[8:].sum())
    ((14,), True, 0.0)
    """
    mech = {f.name: getattr(params, f.name) for f in fields(params)}
    return PLANT.pack({**mech, **({} if friction is None else friction.plant_fields())}, fill=0.0)


@inline_kernel
def _terms(x, sphi, cphi, tau_arm, tau_pen, p):  # pragma: no cover - compiled
    """Eq. (1) as ``M(phi) [theta'', phi''] = [r1, r2]`` with viscous friction only: returns M11, M12, M22, r1, r2."""
    return terms(sphi, cphi, x[2], x[3], tau_arm, tau_pen, p[P_JARM], p[P_JPEN], p[P_M], p[P_R], p[P_L], p[P_C],
                 p[P_G], p[P_BP])  # fmt: skip


@inline_kernel
def terms(sphi, cphi, thd, phd, tau_arm, tau_pen, J_arm, J_pen, m, R, l, c, g, b_p):  # pragma: no cover - compiled
    """Eq. (1) on scalars (docs/model.md): the mass matrix ``M11, M12, M22`` and the right-hand sides ``r1, r2``.

    The one implementation of Eq. (1): every compiled path (the array kernels, the fast scalar and
    vectorised integrators, the swing-up's feedback linearisation) calls it.

    Parameters
    ----------
    sphi, cphi : float
        ``sin(phi)`` and ``cos(phi)``.
    thd, phd : float
        Arm and pendulum rates [rad/s].
    tau_arm, tau_pen : float
        Torques on the arm and on the pendulum [N m].
    J_arm, J_pen, m, R, l, c, g, b_p : float
        The fields of :class:`PendulumParams` [SI units].

    Returns
    -------
    M11, M12, M22 : float
        The mass matrix [kg m^2].
    r1, r2 : float
        The right-hand sides [N m]: torques less friction, Coriolis, centrifugal and gravity terms.

    Examples
    --------
    >>> from furutalab.plant.model import terms
    >>> M11, M12, M22, r1, r2 = terms.py_func(0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.083, 0.0015, 0.12, 0.29, 0.16,
    ...                                     0.126, 9.81, 0.0)
    >>> round(M11, 6), round(M12, 6), r1, r2  # upright at rest: E, F, the torque, no gravity torque
    (0.093092, 0.005568, 1.0, 0.0)
    """
    ml2 = m * l * l
    mlR = m * l * R
    M11 = J_arm + m * R * R + ml2 * sphi * sphi
    M12 = mlR * cphi
    M22 = J_pen + ml2
    r1 = tau_arm - c * thd - 2.0 * ml2 * sphi * cphi * phd * thd + mlR * sphi * phd * phd
    r2 = tau_pen + ml2 * sphi * cphi * thd * thd + m * g * l * sphi - b_p * phd
    return M11, M12, M22, r1, r2


@inline_kernel
def _solve(x, M11, M12, M22, r1, r2, out):  # pragma: no cover - compiled
    inv_det = 1.0 / (M11 * M22 - M12 * M12)
    out[0] = x[2]
    out[1] = x[3]
    out[2] = (M22 * r1 - M12 * r2) * inv_det
    out[3] = (M11 * r2 - M12 * r1) * inv_det


@inline_kernel
def accel_viscous(x, sphi, cphi, tau_arm, tau_pen, p, out):  # pragma: no cover - compiled
    """Solve Eq. (1) for the accelerations, viscous friction only, given ``sin(phi)`` and ``cos(phi)``.

    Compiled, inlined into the loops (docs/model.md).

    Parameters
    ----------
    x : ndarray, shape (4,)
        State ``[theta, phi, theta_dot, phi_dot]`` [rad, rad, rad/s, rad/s].
    sphi, cphi : float
        ``sin(phi)`` and ``cos(phi)`` of the state's pendulum angle.
    tau_arm : float
        Torque on the arm [N m] (the input ``u`` plus any disturbance).
    tau_pen : float
        External torque on the pendulum [N m].
    p : ndarray, shape (14,)
        Plant vector of :func:`plant_vector`; its friction slots are ignored.
    out : ndarray, shape (4,)
        Written with ``dx/dt`` [rad/s, rad/s, rad/s^2, rad/s^2].
    """
    M11, M12, M22, r1, r2 = _terms(x, sphi, cphi, tau_arm, tau_pen, p)
    _solve(x, M11, M12, M22, r1, r2, out)


@inline_kernel
def friction_tuple(p):  # pragma: no cover - compiled
    """Return the arm friction of a plant vector as the tuple :func:`accel_friction` takes.

    Parameters
    ----------
    p : ndarray, shape (14,)
        Plant vector of :func:`plant_vector`.

    Returns
    -------
    tuple of float
        ``(kind, T_c, T_s, v_eps, v_stick, tau_stick)`` [-, N m, N m, rad/s, rad/s, s].
    """
    return (p[P_FRIC_KIND], p[P_TC], p[P_TS], p[P_VEPS], p[P_VSTICK], p[P_TAUSTICK])


@inline_kernel
def accel(x, sphi, cphi, tau_arm, tau_pen, p, out):  # pragma: no cover - compiled
    """Solve Eq. (1) for the accelerations with the arm's Coulomb friction model of ``p``.

    Compiled, inlined into the loops; friction laws in :mod:`furutalab.plant.friction` (docs/model.md).

    Parameters
    ----------
    x : ndarray, shape (4,)
        State ``[theta, phi, theta_dot, phi_dot]`` [rad, rad, rad/s, rad/s].
    sphi, cphi : float
        ``sin(phi)`` and ``cos(phi)`` of the state's pendulum angle.
    tau_arm : float
        Torque on the arm [N m] (the input ``u`` plus any disturbance).
    tau_pen : float
        External torque on the pendulum [N m].
    p : ndarray, shape (14,)
        Plant vector of :func:`plant_vector`, friction slots included.
    out : ndarray, shape (4,)
        Written with ``dx/dt`` [rad/s, rad/s, rad/s^2, rad/s^2].
    """
    P = (p[P_JARM], p[P_JPEN], p[P_M], p[P_R], p[P_L], p[P_C], p[P_G], p[P_BP])
    F = friction_tuple(p)
    out[0] = x[2]
    out[1] = x[3]
    out[2], out[3] = accel_friction(sphi, cphi, x[2], x[3], tau_arm, tau_pen, P, F)


@scalar_kernel
def accel_friction(sphi, cphi, thd, phd, tau_arm, tau_pen, P, F):  # pragma: no cover - compiled
    """``(theta'', phi'')`` of Eq. (1) with the arm's Coulomb friction, on scalars.

    ``P = (J_arm, J_pen, m, R, l, c, g, b_p)``; ``F = (kind, T_c, T_s, v_eps, v_stick, tau_stick)`` as packed by
    :func:`plant_vector` (docs/dob.md, friction). Karnopp: while ``|theta'| < v_stick``, the arm stays stuck
    (``theta'' = -theta' / tau_stick``) if the friction torque that needs is within ``T_s``.

    Parameters
    ----------
    sphi, cphi : float
        ``sin(phi)`` and ``cos(phi)``.
    thd, phd : float
        Arm and pendulum rates [rad/s].
    tau_arm, tau_pen : float
        Torques on the arm and on the pendulum [N m].
    P : tuple of float
        ``(J_arm, J_pen, m, R, l, c, g, b_p)``.
    F : tuple of float
        ``(kind, T_c, T_s, v_eps, v_stick, tau_stick)`` (:func:`friction_tuple`).

    Returns
    -------
    theta_ddot, phi_ddot : float
        The accelerations [rad/s^2].
    """
    M11, M12, M22, r1, r2 = terms(sphi, cphi, thd, phd, tau_arm, tau_pen, P[0], P[1], P[2], P[3], P[4], P[5], P[6],
                                  P[7])  # fmt: skip
    kind = F[0]
    if kind == FRIC_TANH:
        r1 -= F[1] * np.tanh(thd / F[3])
    elif kind == FRIC_KARNOPP:
        # branch-free (selects), so that loops over runs vectorise: the stuck candidate is always computed
        slow = abs(thd) < F[4]
        a_stuck = -thd / F[5]
        phdd_stuck = (r2 - M12 * a_stuck) / M22
        f = r1 - M11 * a_stuck - M12 * phdd_stuck
        stuck = slow & (abs(f) <= F[2])
        v = f if slow else thd
        r1 -= F[1] * (1.0 if v > 0.0 else -1.0)
        inv_det = 1.0 / (M11 * M22 - M12 * M12)
        a, b = (M22 * r1 - M12 * r2) * inv_det, (M11 * r2 - M12 * r1) * inv_det
        return (a_stuck if stuck else a), (phdd_stuck if stuck else b)
    inv_det = 1.0 / (M11 * M22 - M12 * M12)
    return (M22 * r1 - M12 * r2) * inv_det, (M11 * r2 - M12 * r1) * inv_det


@kernel
def rhs(x, tau_arm, tau_pen, p, out):  # pragma: no cover - compiled
    """Write ``dx/dt`` of Eq. (1) into ``out`` (compiled kernel; friction from ``p``).

    Parameters
    ----------
    x : ndarray, shape (4,)
        State ``[theta, phi, theta_dot, phi_dot]`` [rad, rad, rad/s, rad/s].
    tau_arm : float
        Torque on the arm [N m].
    tau_pen : float
        External torque on the pendulum [N m].
    p : ndarray, shape (14,)
        Plant vector of :func:`plant_vector`.
    out : ndarray, shape (4,)
        Written with ``dx/dt`` [rad/s, rad/s, rad/s^2, rad/s^2].

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import PendulumParams
    >>> from furutalab.plant.model import plant_vector, rhs
    >>> out = np.empty(4)
    >>> rhs(np.array([0.0, 0.0, 1.0, 0.0]), 0.0, 0.0, plant_vector(PendulumParams.preset("paper")), out)
    >>> float(out[0])
    1.0
    """
    accel(x, np.sin(x[1]), np.cos(x[1]), tau_arm, tau_pen, p, out)


def _state(x: ArrayLike, name: str = "x") -> NDArray[np.float64]:
    return array(name, x, (N_STATES,))


def mass_matrix(params: PendulumParams, phi: float) -> NDArray[np.float64]:
    """Return the mass matrix ``M(phi)`` of Eq. (1) [kg m^2].

    Parameters
    ----------
    params : PendulumParams
        The Eq. (1) parameters.
    phi : float
        Pendulum angle from upright [rad].

    Returns
    -------
    ndarray, shape (2, 2)
        ``[[J_arm + m (R^2 + l^2 sin^2 phi), m l R cos phi], [m l R cos phi, J_pen + m l^2]]``.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import PendulumParams
    >>> from furutalab.plant.model import mass_matrix
    >>> p = PendulumParams.preset("paper")
    >>> M = mass_matrix(p, 0.0)
    >>> bool(np.isclose(np.linalg.det(M), p.Delta))  # Eq. (2)'s Delta = E G - F^2
    True
    """
    p = params
    s, c = np.sin(phi), np.cos(phi)
    return np.array(
        [[p.J_arm + p.m * (p.R**2 + p.l**2 * s**2), p.F * c], [p.F * c, p.G]],
        dtype=np.float64,
    )


def coriolis_matrix(params: PendulumParams, x: ArrayLike) -> NDArray[np.float64]:
    """Return the velocity (Coriolis and centrifugal) matrix of Eq. (1), viscous ``c`` and ``b_p`` included.

    Parameters
    ----------
    params : PendulumParams
        The Eq. (1) parameters.
    x : array_like, shape (4,)
        State ``[theta, phi, theta_dot, phi_dot]`` [rad, rad, rad/s, rad/s].

    Returns
    -------
    ndarray, shape (2, 2)
        ``C(x)`` [N m s/rad], so that ``M q'' + C q' + g(phi) = tau``.

    Raises
    ------
    DimensionError
        If ``x`` does not have shape (4,).
    ParameterError
        If ``x`` has a non-finite entry.

    Examples
    --------
    >>> from furutalab import PendulumParams
    >>> from furutalab.plant.model import coriolis_matrix
    >>> coriolis_matrix(PendulumParams.preset("paper"), [0.0, 0.0, 0.0, 0.0]).tolist()  # at rest: friction only
    [[0.126, -0.0], [-0.0, 0.0]]
    """
    p = params
    xs = _state(x)
    s, c = np.sin(xs[PHI]), np.cos(xs[PHI])
    thd, phd = xs[THETA_DOT], xs[PHI_DOT]
    return np.array(
        [
            [p.c + p.m * p.l**2 * np.sin(2 * xs[PHI]) * phd, -p.F * s * phd],
            [-p.m * p.l**2 * s * c * thd, p.b_p],
        ],
        dtype=np.float64,
    )


def gravity_vector(params: PendulumParams, phi: float) -> NDArray[np.float64]:
    """Return the gravity term of Eq. (1), ``[0, -m g l sin(phi)]`` [N m].

    Parameters
    ----------
    params : PendulumParams
        The Eq. (1) parameters.
    phi : float
        Pendulum angle from upright [rad].

    Returns
    -------
    ndarray, shape (2,)
        Gravity torques on [arm, pendulum] [N m].

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import PendulumParams
    >>> from furutalab.plant.model import gravity_vector
    >>> np.round(gravity_vector(PendulumParams.preset("paper"), np.pi / 2), 5)
    array([ 0.     , -0.18835])
    """
    return np.array([0.0, -params.m * params.g * params.l * np.sin(phi)])


def state_derivative(
    params: PendulumParams, x: ArrayLike, u: float = 0.0, tau_pen: float = 0.0, *, friction: Any = None
) -> NDArray[np.float64]:
    """Return ``dx/dt`` of Eq. (1) for arm torque ``u`` and an external pendulum torque ``tau_pen``.

    This calls the same compiled kernel that the simulator integrates (docs/model.md).

    Parameters
    ----------
    params : PendulumParams
        The Eq. (1) parameters.
    x : array_like, shape (4,)
        State ``[theta, phi, theta_dot, phi_dot]`` [rad, rad, rad/s, rad/s].
    u : float
        Arm torque [N m].
    tau_pen : float
        External torque on the pendulum [N m].
    friction : furutalab.plant.friction.ArmFriction, optional
        Coulomb friction of the arm joint (on top of the viscous ``c``).

    Returns
    -------
    ndarray, shape (4,)
        ``[theta_dot, phi_dot, theta_ddot, phi_ddot]`` [rad/s, rad/s, rad/s^2, rad/s^2].

    Raises
    ------
    DimensionError
        If ``x`` does not have shape (4,).
    ParameterError
        If ``x`` has a non-finite entry.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import PendulumParams, linearize, state_derivative
    >>> p = PendulumParams.preset("paper")
    >>> x = np.array([0.0, 1e-6, 0.0, 0.0])
    >>> bool(np.allclose(state_derivative(p, x, 0.01), linearize(p).A @ x + linearize(p).B[:, 0] * 0.01))
    True
    """
    xs = _state(x)
    out = np.empty(N_STATES)
    rhs(xs, float(u), float(tau_pen), plant_vector(params, friction), out)
    return out


def energy(params: PendulumParams, x: ArrayLike) -> NDArray[np.float64] | float:
    """Total mechanical energy [J]: kinetic energy of Eq. (1) plus ``m g l cos(phi)``.

    Parameters
    ----------
    params : PendulumParams
        The Eq. (1) parameters.
    x : array_like, shape (4,) or (N, 4)
        One state ``[theta, phi, theta_dot, phi_dot]`` [rad, rad/s] or a trajectory of them.

    Returns
    -------
    float or ndarray, shape (N,)
        The energy [J]; a float for one state.

    Raises
    ------
    ParameterError
        If ``x`` has neither shape.

    Examples
    --------
    >>> from furutalab import PendulumParams, energy
    >>> p = PendulumParams.preset("paper")
    >>> round(float(energy(p, [0.0, 0.0, 0.0, 0.0])), 6)  # upright at rest: m g l
    0.188352
    """
    xs = np.asarray(x, dtype=np.float64)
    if xs.shape[-1] != N_STATES or xs.ndim not in (1, 2):
        raise ParameterError(f"x must have shape (4,) or (N, 4), got {xs.shape}")
    p = params
    phi, thd, phd = xs[..., PHI], xs[..., THETA_DOT], xs[..., PHI_DOT]
    M11 = p.J_arm + p.m * (p.R**2 + p.l**2 * np.sin(phi) ** 2)
    T = 0.5 * (M11 * thd**2 + 2.0 * p.F * np.cos(phi) * thd * phd + p.G * phd**2)
    V = p.m * p.g * p.l * np.cos(phi)
    e = T + V
    return float(e) if xs.ndim == 1 else e


@dataclass(frozen=True)
class LinearModel:
    """A linearisation ``dx = A dx + B du (+ Bd d)``, ``y = C dx + D du`` about ``x_eq`` (Eq. 2).

    Made by :func:`linearize`; theory in docs/model.md.

    Parameters
    ----------
    A, B, C, D : ndarray
        State-space matrices, shapes (4, 4), (4, 1), (2, 4), (2, 1); ``C = [I_2 0]`` (the encoders measure
        both angles).
    Bd : ndarray, shape (4, 2)
        Input matrix of external torques on [arm, pendulum] [N m].
    x_eq : ndarray, shape (4,)
        The equilibrium (``[0, 0, 0, 0]`` upright, ``[0, pi, 0, 0]`` hanging).
    about : str
        ``"upright"`` or ``"hanging"``.
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: NDArray[np.float64]
    Bd: NDArray[np.float64]
    x_eq: NDArray[np.float64]
    about: str

    def to_control(self) -> Any:
        """Return the model as a python-control ``StateSpace`` (input u; outputs theta, phi).

        Returns
        -------
        control.StateSpace
            With named input ``u``, outputs ``theta, phi`` and states.
        """
        import control

        return control.ss(
            self.A,
            self.B,
            self.C,
            self.D,
            inputs=["u"],
            outputs=["theta", "phi"],
            states=["theta", "phi", "theta_dot", "phi_dot"],
        )

    @property
    def poles(self) -> NDArray[Any]:
        """Open-loop eigenvalues [rad/s]."""
        return np.linalg.eigvals(self.A)

    def is_controllable(self) -> bool:
        """Tell whether ``(A, B)`` is controllable, by the rank of ``[B, AB, A^2 B, A^3 B]``.

        Returns
        -------
        bool
            True when the controllability matrix has full rank 4.

        Examples
        --------
        >>> from furutalab import PendulumParams, linearize
        >>> linearize(PendulumParams.preset("paper")).is_controllable()
        True
        """
        n = self.A.shape[0]
        ctrb = np.hstack([np.linalg.matrix_power(self.A, k) @ self.B for k in range(n)])
        return bool(np.linalg.matrix_rank(ctrb) == n)


def _about(params: PendulumParams, about: str) -> tuple[float, float, float, float, float, float]:
    """E, F, G, H, c, b_p of the linearisation about the upright or the hanging equilibrium (F, H change sign)."""
    if about not in ("upright", "hanging"):
        raise ParameterError(f"about must be 'upright' or 'hanging', got {about!r}")
    if not isinstance(params, PendulumParams):
        raise ParameterError(f"params must be a PendulumParams, got {type(params).__name__} {params!r}")
    sgn = 1.0 if about == "upright" else -1.0
    return params.E, sgn * params.F, params.G, sgn * params.H, params.c, params.b_p


def linearize(params: PendulumParams, about: Literal["upright", "hanging"] = "upright") -> LinearModel:
    """Linearise Eq. (1) about the upright or the hanging equilibrium (Eq. 2).

    With ``E = J_arm + m R^2``, ``F = m l R``, ``G = J_pen + m l^2``, ``H = -m g l`` and
    ``Delta = E G - F^2``, upright::

        A = [[0, 0, 1, 0], [0, 0, 0, 1],
             [0,  F H/Delta, -c G/Delta,  F b_p/Delta],
             [0, -E H/Delta,  c F/Delta, -E b_p/Delta]]
        B = [0, 0, G/Delta, -F/Delta]^T

    Notes
    -----
    **Erratum in Eq. (2) of the paper:** B(3) is printed as ``G/(F^2 - E G)``, which is negative.
    The correct entry is ``+G/(E G - F^2)`` (positive torque accelerates the arm positively);
    B(4) = ``F/(F^2 - E G)`` and the printed A are right. A controller tuned on the printed B
    leaves the true plant unstable (docs/ofsmc.md).
    Hanging (``phi = pi``), the signs of F and H flip in the formulas above. Theory: docs/model.md.

    Parameters
    ----------
    params : PendulumParams
        The Eq. (1) parameters.
    about : {"upright", "hanging"}
        The equilibrium, ``phi = 0`` or ``phi = pi``.

    Returns
    -------
    LinearModel
        ``A, B, C, D``, the disturbance input ``Bd`` and the equilibrium.

    Raises
    ------
    ParameterError
        If ``about`` is neither, or ``params`` is not a :class:`PendulumParams`.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import PendulumParams, linearize
    >>> lin = linearize(PendulumParams.preset("paper"))
    >>> np.round(lin.B.ravel(), 3)  # B(3) > 0: the paper's printed sign is wrong
    array([  0.   ,   0.   ,  11.586, -14.11 ])
    >>> np.round(np.sort(lin.poles.real), 3)
    array([-6.733, -1.349,  0.   ,  6.622])
    """
    E, F, G, H, c, bp = _about(params, about)
    Dl = E * G - F * F
    A = np.array(
        [
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, F * H / Dl, -c * G / Dl, F * bp / Dl],
            [0.0, -E * H / Dl, c * F / Dl, -E * bp / Dl],
        ]
    )
    Bd = np.array([[0.0, 0.0], [0.0, 0.0], [G / Dl, -F / Dl], [-F / Dl, E / Dl]])
    B = Bd[:, :1].copy()
    C = np.hstack([np.eye(2), np.zeros((2, 2))])
    x_eq = np.array([0.0, 0.0 if about == "upright" else np.pi, 0.0, 0.0])
    return LinearModel(A=A, B=B, C=C, D=np.zeros((2, 1)), Bd=Bd, x_eq=x_eq, about=about)


def transfer_functions(params: PendulumParams, about: Literal["upright", "hanging"] = "upright") -> tuple[Any, Any]:
    """Transfer functions ``theta/u`` and ``phi/u`` [rad/(N m)] as python-control objects.

    From the polynomial matrix ``[[E s^2 + c s, F s^2], [F s^2, G s^2 + b_p s + H]]`` of the
    linearised Eq. (1)::

        theta/u = (G s^2 + b_p s + H) / den,    phi/u = -F s^2 / den,
        den = s [Delta s^3 + (c G + E b_p) s^2 + (E H + c b_p) s + c H]

    Upright, ``theta/u`` has the zeros ``+-sqrt(-H/G)`` (one in the right half plane, non-minimum
    phase) when ``b_p = 0``. Theory: docs/model.md.

    Parameters
    ----------
    params : PendulumParams
        The Eq. (1) parameters.
    about : {"upright", "hanging"}
        The equilibrium, ``phi = 0`` or ``phi = pi``.

    Returns
    -------
    theta_u : control.TransferFunction
        ``theta/u`` [rad/(N m)].
    phi_u : control.TransferFunction
        ``phi/u`` [rad/(N m)].

    Raises
    ------
    ParameterError
        If ``about`` is neither, or ``params`` is not a :class:`PendulumParams`.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import PendulumParams, transfer_functions
    >>> p = PendulumParams.preset("paper")
    >>> theta_u, _ = transfer_functions(p)
    >>> bool(np.allclose(sorted(theta_u.zeros().real), [-np.sqrt(-p.H / p.G), np.sqrt(-p.H / p.G)]))
    True
    """
    import control

    E, F, G, H, c, bp = _about(params, about)
    den = np.polymul([1.0, 0.0], [E * G - F * F, c * G + E * bp, E * H + c * bp, c * H])
    theta_u = control.tf([G, bp, H], den, inputs="u", outputs="theta")
    phi_u = control.tf([-F, 0.0, 0.0], den, inputs="u", outputs="phi")
    return theta_u, phi_u
