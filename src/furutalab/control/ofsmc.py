"""Edwards-Spurgeon compensator-based output-feedback sliding mode control (OFSMC), Section 3.1.

The design follows the docs/ofsmc.md step by step (its Sections 3-7), for any
``(A, B, C)`` that meets the assumptions:

* A1: rank B = m, rank C = p, **rank CB = m** (relative degree one);
* A2: the invariant zeros of ``(A, B, C)`` lie in the open left half plane;
* A3: ``(A, B)`` is controllable.

The paper's pendulum measured by its encoders has ``CB = 0`` and is refused; :func:`design_pendulum`
applies the remedy of the note's Section 12, a torque integrator ``zeta' = v`` whose output ``zeta`` is
treated as a third measurement (dynamic extension).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray
from scipy.signal import place_poles

from furutalab._validate import array, real_scalar
from furutalab.errors import DesignError, DimensionError

__all__ = [
    "OFSMCDesign",
    "CanonicalForm",
    "design",
    "design_pendulum",
    "invariant_zeros",
    "canonical_form",
    "extend_with_integrator",
    "spectrum_residuals",
]

Mat = NDArray[Any]


# --------------------------------------------------------------------------- invariant zeros
def _rosenbrock(A: Mat, B: Mat, C: Mat, D: Mat, s: complex) -> NDArray[np.complex128]:
    n = A.shape[0]
    return np.block([[s * np.eye(n) - A, -B], [C, D]])


def invariant_zeros(
    A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike | None = None, *, tol: float = 1e-8
) -> NDArray[np.complex128]:
    """Invariant zeros of ``(A, B, C, D)``: the ``s`` where the Rosenbrock matrix loses rank.

    Parameters
    ----------
    A, B, C : array_like
        State-space matrices, shapes (n, n), (n, m), (p, n) with ``p >= m``.
    D : array_like, optional
        Feed-through (p, m); zero if omitted.
    tol : float
        Relative rank threshold on ``sigma_min / sigma_max`` of the Rosenbrock matrix.

    Returns
    -------
    ndarray of complex
        The invariant zeros, sorted (empty when there are none).

    Raises
    ------
    DimensionError
        If the shapes do not match or ``p < m``.

    Notes
    -----
    For a square system the zeros are the finite generalised eigenvalues of the pencil
    ``([[A, B], [C, D]], [[I, 0], [0, 0]])``. A tall system (p > m) is first squared down by a random
    orthonormal ``W`` (its zeros contain the invariant zeros); the candidates are then kept only where
    the *original* Rosenbrock matrix ``[[sI - A, -B], [C, D]]`` loses column rank.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import ofsmc
    >>> A, B, C = np.array([[0, 1], [-2, -3.0]]), np.array([[0], [1.0]]), np.array([[1, 1.0]])
    >>> np.round(ofsmc.invariant_zeros(A, B, C).real, 9)  # (s + 1) / ((s + 1)(s + 2))
    array([-1.])
    """
    A_, B_, C_ = (
        np.atleast_2d(np.asarray(A, float)),
        np.atleast_2d(np.asarray(B, float)),
        np.atleast_2d(np.asarray(C, float)),
    )
    n, m, p = A_.shape[0], B_.shape[1], C_.shape[0]
    D_ = np.zeros((p, m)) if D is None else np.atleast_2d(np.asarray(D, float))
    if A_.shape != (n, n) or B_.shape[0] != n or C_.shape[1] != n or D_.shape != (p, m):
        raise DimensionError(
            f"A, B, C, D must have shapes (n,n), (n,m), (p,n), (p,m); got {A_.shape}, "
            f"{B_.shape}, {C_.shape}, {D_.shape}"
        )
    if p < m:
        raise DimensionError(f"invariant_zeros needs p >= m, got p = {p}, m = {m}")
    rng = np.random.default_rng(12345)
    W = np.linalg.qr(rng.standard_normal((p, p)))[0][:m, :] if p > m else np.eye(m)
    Cs, Ds = W @ C_, W @ D_
    M = np.block([[A_, B_], [Cs, Ds]])
    N = sla.block_diag(np.eye(n), np.zeros((m, m)))
    ev = sla.eig(M, N, right=False, homogeneous_eigvals=True)
    alpha, beta = ev[0], ev[1]
    finite = np.abs(beta) > 1e-10 * np.maximum(np.abs(alpha), 1.0)
    cand = alpha[finite] / beta[finite]
    if p == m:
        return np.sort_complex(cand)
    keep = []
    scale = max(1.0, float(np.linalg.norm(np.block([[A_, B_], [C_, D_]]), 2)))
    for z in cand:
        sv = np.linalg.svd(_rosenbrock(A_, B_, C_, D_, z), compute_uv=False)
        if sv[-1] <= tol * max(scale, abs(z)):
            keep.append(z)
    return np.sort_complex(np.array(keep, dtype=complex))


# --------------------------------------------------------------------------- canonical form
@dataclass(frozen=True)
class CanonicalForm:
    """The output-feedback canonical form ``x_new = T_t x`` (docs/ofsmc.md), made by :func:`canonical_form`.

    ``B_new = [0; B2]``, ``C_new = [0 T]`` with T orthogonal, and the top-left block of ``A_new`` is
    ``[[A11o, A12o, A121m], [0, A22o, A122m], [0, A21o, A22m]]`` with ``eig(A11o)`` the invariant zeros.

    Parameters
    ----------
    T_c, T_b, T_o : ndarray, shape (n, n)
        The successive changes of coordinates of steps 1-5 (output, input, zero-dynamics split).
    T : ndarray, shape (p, p)
        The orthogonal block of ``C_new = [0 T]``.
    T_t : ndarray, shape (n, n)
        Their product, ``x_new = T_t x``.
    A, B, C : ndarray
        The system in canonical coordinates (``A_new, B_new, C_new``).
    B2 : ndarray, shape (m, m)
        The nonsingular bottom block of ``B_new``.
    n, m, p, r : int
        Numbers of states, inputs, outputs and invariant zeros.
    """

    T_c: Mat
    T: Mat
    T_b: Mat
    T_o: Mat
    T_t: Mat
    A: Mat
    B: Mat
    C: Mat
    B2: Mat
    n: int
    m: int
    p: int
    r: int

    @property
    def q(self) -> int:
        """Order of the sliding-surface compensator, ``n - p - r``."""
        return self.n - self.p - self.r

    def residuals(self) -> dict[str, float]:
        """Return the structural residuals (all at round-off level for a valid form), before zeroing.

        Returns
        -------
        dict of str to float
            Residual name to its size.
        """
        return dict(self._residuals)

    _residuals: dict[str, float] = field(default_factory=dict, repr=False)


def _rank(M: Mat, rel: float = 1e-9) -> int:
    if M.size == 0:
        return 0
    s = np.linalg.svd(M, compute_uv=False)
    return int(np.sum(s > rel * max(s[0], 1e-300))) if s[0] > 0 else 0


def canonical_form(A: Mat, B: Mat, C: Mat) -> CanonicalForm:
    """Compute the output-feedback canonical form of Section 3.1 (docs/ofsmc.md, steps 1-5).

    Needs ``rank(CB) = m``, which :func:`design` checks first.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        State matrix.
    B : ndarray, shape (n, m)
        Input matrix.
    C : ndarray, shape (p, n)
        Output matrix.

    Returns
    -------
    CanonicalForm
        The transformations and the system in canonical coordinates.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import ofsmc
    >>> A, B, C = np.array([[0, 1], [-2, -3.0]]), np.array([[0], [1.0]]), np.array([[1, 1.0]])
    >>> ct = ofsmc.canonical_form(A, B, C)
    >>> ct.r, ct.q, max(ct.residuals().values()) < 1e-12
    (1, 0, True)
    """
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    Nc = sla.null_space(C)  # n x (n-p), orthonormal
    T_c = np.vstack([Nc.T, C])
    Bc1 = Nc.T @ B
    CB = C @ B
    Q, R = np.linalg.qr(CB, mode="complete")
    T = np.hstack([Q[:, m:], Q[:, :m]])
    B2 = R[:m, :m]
    Em = np.hstack([np.zeros((m, p - m)), np.eye(m)])
    T_b = np.block([[np.eye(n - p), -Bc1 @ np.linalg.solve(B2, Em @ T.T)], [np.zeros((p, n - p)), T.T]])
    Tbc = T_b @ T_c
    A1 = Tbc @ A @ np.linalg.inv(Tbc)
    A_aa = A1[: n - p, : n - p]
    A_ba = A1[n - p : n - m, : n - p]
    if p == m or n == p:
        rho_o = 0 if p == m else n - p
        T_o = np.eye(n - p)
        r = n - p - rho_o if p == m else 0
        if p == m:
            r = n - m
    else:
        O = np.vstack([A_ba @ np.linalg.matrix_power(A_aa, k) for k in range(n - p)])
        _, sv, Vt = np.linalg.svd(O)
        rho_o = int(np.sum(sv > 1e-6 * sv[0])) if sv[0] > 0 else 0
        V = Vt.T
        T_o = np.hstack([V[:, rho_o:], V[:, :rho_o]])
        r = n - p - rho_o
    T3 = sla.block_diag(T_o.T, np.eye(p))
    T_t = T3 @ Tbc
    Ti = np.linalg.inv(T_t)
    An, Bn, Cn = T_t @ A @ Ti, T_t @ B, C @ Ti
    scale_a = max(1.0, np.linalg.norm(An))
    res = {
        "B_new_zero_block": float(np.max(np.abs(Bn[: n - m]), initial=0.0) / max(1.0, np.linalg.norm(Bn))),
        "C_new_zero_block": float(np.max(np.abs(Cn[:, : n - p]), initial=0.0) / max(1.0, np.linalg.norm(Cn))),
        "C_new_is_T": float(np.max(np.abs(Cn[:, n - p :] - T))),
        "T_orthogonal": float(np.max(np.abs(T.T @ T - np.eye(p)))),
        "A_new_zero_block": float(np.max(np.abs(An[r : n - m, :r]), initial=0.0) / scale_a),
    }
    Bn[: n - m] = 0.0
    Cn[:, : n - p] = 0.0
    An[r : n - m, :r] = 0.0
    return CanonicalForm(
        T_c=T_c, T=T, T_b=T_b, T_o=T_o, T_t=T_t, A=An, B=Bn, C=Cn, B2=B2, n=n, m=m, p=p, r=r, _residuals=res
    )


# --------------------------------------------------------------------------- pole placement
def _place(A: Mat, B: Mat, poles: NDArray[Any], what: str) -> Mat:
    """Gain K with eig(A - B K) = poles (scipy place_poles; python-control's Ackermann for repeated poles, m = 1)."""
    n = A.shape[0]
    if n == 0:
        return np.zeros((B.shape[1], 0))
    try:
        return np.asarray(place_poles(A, B, poles, method="YT").gain_matrix)
    except ValueError as exc:
        if B.shape[1] == 1:
            import control

            return np.real(np.atleast_2d(np.asarray(control.acker(A, B, poles), dtype=complex)))
        raise DesignError(f"{what}: pole placement failed ({exc})") from exc


def _poles(name: str, value: ArrayLike, count: int) -> NDArray[np.complex128]:
    z = np.atleast_1d(np.asarray(value, dtype=complex))
    if z.ndim != 1 or z.size != count:
        raise DesignError(
            f"{name} must hold {count} poles (n - m - r for the sliding poles, n - p - r for the "
            f"compensator), got {z.size}"
        )
    if np.any(~np.isfinite(z)):
        raise DesignError(f"{name} must be finite, got {z}")
    if np.any(z.real >= 0):
        raise DesignError(f"{name} must lie in the open left half plane, got {z}")
    if not np.allclose(
        np.sort_complex(z), np.sort_complex(z.conj()), atol=1e-12 * max(1.0, float(np.abs(z).max(initial=0.0)))
    ):
        raise DesignError(f"{name} must be closed under complex conjugation, got {z}")
    return z


def spectrum_residuals(M: Mat, expected: NDArray[Any]) -> NDArray[np.float64]:
    """Return ``sigma_min(M - lambda I) / max(1, ||M||)`` for each expected eigenvalue lambda.

    A certificate that each ``lambda`` is an eigenvalue of ``M``, which does not need the eigenvalues computed.

    Parameters
    ----------
    M : ndarray, shape (k, k)
        A square matrix.
    expected : ndarray
        The eigenvalues ``M`` should have.

    Returns
    -------
    ndarray of float
        One relative residual per expected eigenvalue (round-off level when it is one).

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import ofsmc
    >>> ofsmc.spectrum_residuals(np.diag([-1.0, -2.0]), np.array([-1.0, -3.0])).tolist()
    [0.0, 0.5]
    """
    if M.shape[0] == 0:
        return np.zeros(0)
    nrm = max(1.0, float(np.linalg.norm(M, 2)))
    eye = np.eye(M.shape[0])
    return np.array([np.linalg.svd(M - lam * eye, compute_uv=False)[-1] / nrm for lam in expected])


def _charpoly_error(M: Mat, expected: NDArray[Any]) -> float:
    if M.shape[0] == 0:
        return 0.0
    c1 = np.real(np.poly(np.linalg.eigvals(M)))
    c2 = np.real(np.poly(expected))
    scale = np.maximum(np.abs(c2), 1.0)
    return float(np.max(np.abs(c1 - c2) / scale))


# --------------------------------------------------------------------------- the design
@dataclass(frozen=True)
class OFSMCDesign:
    """A compensator-based OFSMC design and its certificates (docs/ofsmc.md).

    Coordinates: canonical-form matrices (``K, L, H, D1, D2, S, A_hat``) and the runtime form in
    measured coordinates, which is what runs::

        w'  = Aw w + Bw y               (w = [z_r; x_c], n - p states)
        u_L = Gw w + Gy y
        s   = Sw w + Sy y
        u   = u_L - rho(t) Lambda^-1 P s / (||P s|| + delta)
        rho(t) = rho0 + rho_k1 ||u_L||    (Section 6 bound; rho_k1 = 0 for a constant rho)

    Parameters
    ----------
    A, B, C : ndarray
        The plant the design is for, shapes (n, n), (n, m), (p, n).
    canonical : CanonicalForm
        Its canonical form.
    r, q : int
        Number of invariant zeros; order of the sliding-surface compensator ``n - p - r``.
    invariant_zeros : ndarray
        ``eig(A11o)``.
    kimura_davison : bool
        Whether ``m + p >= n - r + 1`` holds (reported; the design does not need it).
    sliding_poles, compensator_poles : ndarray
        The requested poles of the sliding motion and of the compensator [rad/s].
    K, L, H, D, F, Fc, S, Lambda, A_hat, B_hat, P, Phi : ndarray
        As in the note; ``D`` and ``F`` in measured coordinates (``x_c' = H x_c + D y``,
        ``s = F y + Fc x_c``).
    F2 : ndarray, shape (m, m)
        The nonsingular matrix of the surface, ``Lambda = F2 B2``.
    Aw, Bw, Gw, Gy, Sw, Sy : ndarray
        Runtime form in measured coordinates.
    W0 : ndarray
        Warm start ``w_0 = W0 y_0`` (the state guess ``pinv(C) y_0``, i.e. at rest).
    rho0, rho_k1, delta : float
        Unit-vector gain [units of u] and its smoothing constant (Eq. 29).
    sliding_eigenvalues, closed_loop_eigenvalues : ndarray
        Computed independently from the original-coordinate matrices (x, x_c) and (x, w).
    expected_closed_loop : ndarray
        What the linear closed loop's spectrum should be: sliding poles, compensator poles, ``eig(Phi)`` and
        the invariant zeros.
    sliding_residuals, closed_loop_residuals : ndarray
        ``sigma_min(M - lambda I)/||M||`` for each requested eigenvalue.
    sliding_charpoly_error, closed_loop_charpoly_error : float
        Relative coefficient error of the characteristic polynomials (multiplicities included).
    """

    A: Mat
    B: Mat
    C: Mat
    canonical: CanonicalForm
    r: int
    q: int
    invariant_zeros: NDArray[Any]
    kimura_davison: bool
    sliding_poles: NDArray[Any]
    compensator_poles: NDArray[Any]
    K: Mat
    L: Mat
    H: Mat
    D: Mat
    F: Mat
    Fc: Mat
    F2: Mat
    S: Mat
    Lambda: Mat
    A_hat: Mat
    B_hat: Mat
    Phi: Mat
    P: Mat
    Aw: Mat
    Bw: Mat
    Gw: Mat
    Gy: Mat
    Sw: Mat
    Sy: Mat
    W0: Mat
    rho0: float
    rho_k1: float
    delta: float
    sliding_eigenvalues: NDArray[Any]
    closed_loop_eigenvalues: NDArray[Any]
    expected_closed_loop: NDArray[Any]
    sliding_residuals: NDArray[np.float64]
    closed_loop_residuals: NDArray[np.float64]
    sliding_charpoly_error: float
    closed_loop_charpoly_error: float

    @property
    def n(self) -> int:
        """Number of plant states."""
        return self.A.shape[0]

    @property
    def m(self) -> int:
        """Number of inputs."""
        return self.B.shape[1]

    @property
    def p(self) -> int:
        """Number of outputs."""
        return self.C.shape[0]

    def closed_loop_matrix(self, *, linearised_unit_vector: bool = False) -> Mat:
        """Return ``A_cl`` of plant plus compensator ``(x, w)`` with ``u = u_L`` (optionally u_n linearised).

        Parameters
        ----------
        linearised_unit_vector : bool
            Add the unit-vector term linearised about s = 0, ``-rho0/delta Lambda^-1 P s`` (Eq. 29 with
            ``||P s|| << delta``).

        Returns
        -------
        ndarray, shape (2n - p, 2n - p)
            The closed-loop matrix in the original coordinates ``(x, w)``.
        """
        Gw, Gy = self.Gw, self.Gy
        if linearised_unit_vector and self.delta > 0:
            k = self.rho0 / self.delta * np.linalg.solve(self.Lambda, self.P)
            Gw, Gy = Gw - k @ self.Sw, Gy - k @ self.Sy
        A, B, C = self.A, self.B, self.C
        return np.block([[A + B @ Gy @ C, B @ Gw], [self.Bw @ C, self.Aw]])

    def equivalent_state_feedback(self) -> Mat:
        """Return the surface ``s = 0`` with an exact compensator as a map of the state, ``s = S_x x``.

        For a dynamically extended plant (last state = the torque integrator) ``s = 0`` then reads
        ``x_last = -K_eq x_rest``, an equivalent state feedback.

        Returns
        -------
        ndarray, shape (m, n)
            ``S_x = Sw Wx + Sy C``, on the manifold where the compensator is exact.
        """
        M = self.compensator_from_state()  # w = M x when the compensator is exact
        return np.asarray(self.Sw @ M + self.Sy @ self.C)

    def compensator_from_state(self) -> Mat:
        """Return ``Wx`` with ``w = Wx x`` for a known state x (original coordinates): ``[x_r; x_11 + L x_12]``.

        Used to seed the compensator from another estimate (the sensor filter's rates at a swing-up catch).

        Returns
        -------
        ndarray, shape (n - p, n)
            The map from the state to the compensator state.
        """
        return _compensator_map(self.canonical, self.L) @ self.canonical.T_t

    def state_estimate(self) -> tuple[Mat, Mat]:
        """Return ``(Ew, Ey)`` with the state estimate ``x_hat = Ew w + Ey y`` in the original coordinates.

        In canonical coordinates ``x_hat = [z_r; x_c - L x_12; x_12; x_2]`` with ``[x_12; x_2] = T^T y``.

        Returns
        -------
        Ew : ndarray, shape (n, n - p)
            Weight of the compensator state.
        Ey : ndarray, shape (n, p)
            Weight of the measurement.
        """
        ct = self.canonical
        n, p, m, r, q = ct.n, ct.p, ct.m, ct.r, self.q
        Mw = np.zeros((n, n - p))
        Mw[: n - p, : n - p] = np.eye(n - p)
        My = np.zeros((n, p))
        My[r : r + q, : p - m] = -self.L
        My[n - p :, :] = np.eye(p)
        Ti = np.linalg.inv(ct.T_t)
        return Ti @ Mw, Ti @ My @ ct.T.T

    def summary(self) -> dict[str, Any]:
        """Return a JSON-ready summary (dimensions, poles, certificates, runtime matrices).

        Returns
        -------
        dict
            Complex poles as ``[re, im]`` pairs, matrices as nested lists.
        """

        def cl(z: NDArray[Any]) -> list[list[float]]:
            return [[float(v.real), float(v.imag)] for v in np.atleast_1d(z)]

        return {
            "law": "Edwards-Spurgeon compensator-based OFSMC",
            "n": self.n,
            "m": self.m,
            "p": self.p,
            "r": self.r,
            "q": self.q,
            "kimura_davison": self.kimura_davison,
            "sliding_poles": cl(self.sliding_poles),
            "compensator_poles": cl(self.compensator_poles),
            "Phi": self.Phi.tolist(),
            "rho0": self.rho0,
            "rho_k1": self.rho_k1,
            "delta": self.delta,
            "sliding_residual_max": float(np.max(self.sliding_residuals, initial=0.0)),
            "closed_loop_residual_max": float(np.max(self.closed_loop_residuals, initial=0.0)),
            "Aw": self.Aw.tolist(),
            "Bw": self.Bw.tolist(),
            "Gw": self.Gw.tolist(),
            "Gy": self.Gy.tolist(),
            "Sw": self.Sw.tolist(),
            "Sy": self.Sy.tolist(),
            "F": self.F.tolist(),
            "Fc": self.Fc.tolist(),
        }


def _compensator_map(ct: CanonicalForm, L: Mat) -> Mat:
    """``Wt`` with ``w = Wt x_new = [x_r; x_11 + L x_12]`` in canonical coordinates (the exact compensator)."""
    n, p, r, q = ct.n, ct.p, ct.r, ct.q
    Wt = np.zeros((n - p, n))
    Wt[:r, :r] = np.eye(r)
    Wt[r:, r : r + q] = np.eye(q)
    Wt[r:, n - p : n - ct.m] = L
    return Wt


def _mat(name: str, value: ArrayLike) -> Mat:
    a = np.asarray(value, dtype=np.float64)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise DimensionError(f"{name} must be a 2-D matrix, got shape {np.shape(value)}")
    return array(name, a, a.shape)


def design(
    A: ArrayLike,
    B: ArrayLike,
    C: ArrayLike,
    *,
    sliding_poles: ArrayLike,
    compensator_poles: ArrayLike | None = None,
    Phi: ArrayLike | float | None = None,
    rho: float | None = None,
    delta: float = 1e-3,
    F2: ArrayLike | None = None,
    uncertainty: tuple[float, float, float] | None = None,
) -> OFSMCDesign:
    """Design a compensator-based OFSMC for ``x' = A x + B (u + xi)``, ``y = C x`` (Section 3.1).

    Parameters
    ----------
    A, B, C : array_like
        Shapes (n, n), (n, m), (p, n) with ``m <= p < n``.
    sliding_poles : array_like
        ``n - m - r`` poles of the reduced sliding motion, ``eig(A~11 - A122 K)``.
    compensator_poles : array_like
        ``q = n - p - r`` poles of the compensator (reduced-order observer), ``eig(A22o + L A21o)``.
        May be omitted when q = 0.
    Phi : array_like (m, m) or float, optional
        Hurwitz matrix of the reaching dynamics ``s' = Phi s`` (default ``-2 max|Re sliding_poles| I``; for a
        square system without sliding poles, twice the fastest invariant zero).
    rho : float, optional
        Constant unit-vector gain [units of u]. Give either ``rho`` or ``uncertainty``; neither means 0.
    delta : float
        Smoothing constant of the unit vector, Eq. (29) (0: the discontinuous Ryan-Corless law).
    F2 : array_like (m, m), optional
        Any nonsingular matrix (default ``B2^-1`` so that ``Lambda = I``).
    uncertainty : (k1, alpha, gamma), optional
        Matched uncertainty bound ``||xi|| <= k1 ||u|| + alpha`` and margin ``gamma > 0``; then
        ``rho(t) = (k1 ||Lambda|| ||u_L|| + ||Lambda|| alpha + gamma) / (1 - k1 kappa(Lambda))`` (Section 6,
        the corrected Eq. 27-28).

    Returns
    -------
    OFSMCDesign
        The canonical-form and runtime matrices, the gains and the spectral certificates.

    Raises
    ------
    DesignError
        When an assumption fails (the message names it and what was found), or the design inputs are
        of the wrong size, not stable, or not conjugate-closed.

    Examples
    --------
    A second-order plant whose output has a zero at -1 (``r = 1``):

    >>> import numpy as np
    >>> from furutalab import ofsmc
    >>> A, B, C = np.array([[0, 1], [-2, -3.0]]), np.array([[0], [1.0]]), np.array([[1, 1.0]])
    >>> d = ofsmc.design(A, B, C, sliding_poles=[], rho=1.0)
    >>> (d.n, d.m, d.p, d.r, d.q), np.round(d.invariant_zeros.real, 6)
    ((2, 1, 1, 1, 0), array([-1.]))
    """
    A_, B_, C_ = _check_triple(A, B, C)
    n, m, p = A_.shape[0], B_.shape[1], C_.shape[0]
    ct = canonical_form(A_, B_, C_)
    r, q = ct.r, n - p - ct.r
    b = _partition(ct, n, m, p)
    zeros = np.linalg.eigvals(b["A11o"]) if r else np.zeros(0, dtype=complex)
    if r and np.max(zeros.real) >= -1e-9 * max(1.0, np.abs(zeros).max()):  # A2
        raise DesignError(
            f"assumption A2 fails: the invariant zeros {np.round(zeros, 6).tolist()} are not all in the open left "
            "half plane (non-minimum-phase): no sliding surface built from y is stable"
        )
    lam_s = _poles("sliding_poles", sliding_poles, n - m - r)
    lam_o = _poles("compensator_poles", [] if compensator_poles is None else compensator_poles, q)
    surf = _surface(ct, b, lam_s, lam_o, F2, m, p, r, q)
    Phim = _phi(Phi, m, lam_s, zeros)
    law = _control_law(ct, b, surf, Phim, n, m, p, r, q)
    rho0, rho_k1 = _rho(rho, uncertainty, law["Lambda"])
    # warm start: w0 = [x_r; x_11 + L x_12] of the state guess pinv(C) y
    W0 = _compensator_map(ct, surf["L"]) @ ct.T_t @ np.linalg.pinv(C_)
    certs = _certificates(A_, B_, C_, surf, law, zeros, lam_s, lam_o, Phim, q)
    return OFSMCDesign(
        A=A_,
        B=B_,
        C=C_,
        canonical=ct,
        r=r,
        q=q,
        invariant_zeros=zeros,
        kimura_davison=bool(m + p >= n - r + 1),
        sliding_poles=lam_s,
        compensator_poles=lam_o,
        **{k: surf[k] for k in ("K", "L", "H", "D", "F", "Fc", "F2")},
        **law,
        Phi=Phim,
        P=sla.solve_continuous_lyapunov(Phim.T, -np.eye(m)),
        W0=W0,
        rho0=rho0,
        rho_k1=rho_k1,
        delta=real_scalar("delta", delta, nonnegative=True),
        **certs,
    )


def _check_triple(A: ArrayLike, B: ArrayLike, C: ArrayLike) -> tuple[Mat, Mat, Mat]:
    """Shapes, then assumptions A1 (ranks, relative degree one) and A3 (controllability)."""
    import control

    A_, B_, C_ = _mat("A", A), _mat("B", B), _mat("C", C)
    n, m, p = A_.shape[0], B_.shape[1], C_.shape[0]
    if A_.shape != (n, n):
        raise DimensionError(f"A must be square, got shape {A_.shape}")
    if B_.shape[0] != n:
        raise DimensionError(f"B must have shape ({n}, m), got {B_.shape}")
    if C_.shape[1] != n:
        raise DimensionError(f"C must have shape (p, {n}), got {C_.shape}")
    if not m <= p < n:
        raise DesignError(f"the method needs m <= p < n, got n = {n}, m = {m}, p = {p}")
    if _rank(B_) != m:
        raise DesignError(f"assumption A1 fails: rank B = {_rank(B_)} but must equal m = {m}")
    if _rank(C_) != p:
        raise DesignError(f"assumption A1 fails: rank C = {_rank(C_)} but must equal p = {p}")
    rcb = _rank(C_ @ B_)
    if rcb != m:
        raise DesignError(
            f"assumption A1 fails: rank(CB) = {rcb} but must equal m = {m}: the output has relative degree > 1 "
            "(for the pendulum measured by its encoders CB = 0). Use dynamic extension: an integrator in front "
            "of the input whose state is measured (ofsmc.extend_with_integrator / ofsmc.design_pendulum)."
        )
    rc = _rank(np.asarray(control.ctrb(A_, B_)))
    if rc != n:
        raise DesignError(f"assumption A3 fails: (A, B) is not controllable, rank of [B AB ...] = {rc} < n = {n}")
    return A_, B_, C_


def _partition(ct: CanonicalForm, n: int, m: int, p: int) -> dict[str, Mat]:
    """The blocks of the canonical A (docs/ofsmc.md, section 1; the paper's notation, ``o`` for the circle)."""
    An, r = ct.A, ct.r
    i_r, i_11, i_12 = slice(0, r), slice(r, n - p), slice(n - p, n - m)
    A11, A12, A21 = An[: n - m, : n - m], An[: n - m, n - m :], An[n - m :, : n - m]
    return {
        "A11o": A11[i_r, i_r],
        "A12o": A11[i_r, i_11],
        "A22o": A11[i_11, i_11],
        "A21o": A11[i_12, i_11],
        "A121m": A11[i_r, i_12],
        "A122m": A11[i_11, i_12],
        "A22m": A11[i_12, i_12],
        "A121": A12[i_r, :],
        "A122": A12[r:, :],
        "A1221": A12[i_11, :],
        "A1222": A12[i_12, :],
        "A211": A21[:, i_r],
        "A212": A21[:, i_11],
        "A213": A21[:, i_12],
        "A22": An[n - m :, n - m :],
        "At11": A11[r:, r:],
    }


def _surface(
    ct: CanonicalForm, b: dict[str, Mat], lam_s: Any, lam_o: Any, F2: ArrayLike | None, m: int, p: int, r: int, q: int
) -> dict[str, Any]:
    """Sliding surface: K places the sliding poles, L the compensator (observer) poles; then H, D, F, Fc."""
    K = _place(b["At11"], b["A122"], lam_s, "sliding poles")
    K1, K2 = K[:, :q], K[:, q:]
    L = -_place(b["A22o"].T, b["A21o"].T, lam_o, "compensator poles").T if q else np.zeros((0, p - m))
    H = b["A22o"] + L @ b["A21o"]
    D1 = b["A122m"] + L @ b["A22m"] - H @ L
    D2 = b["A1221"] + L @ b["A1222"]
    if F2 is None:
        F2m = np.linalg.inv(ct.B2)
    else:
        F2m = _mat("F2", F2)
        if F2m.shape != (m, m) or _rank(F2m) != m:
            raise DesignError(f"F2 must be a nonsingular ({m}, {m}) matrix, got shape {F2m.shape}")
    Kc, Ky = K1, K2 - K1 @ L
    T = ct.T
    return {
        "K": K,
        "L": L,
        "H": H,
        "D1": D1,
        "D2": D2,
        "D": np.hstack([D1, D2]) @ T.T,
        "Kc": Kc,
        "Ky": Ky,
        "F2": F2m,
        "F": F2m @ np.hstack([Ky, np.eye(m)]) @ T.T,
        "Fc": F2m @ Kc,
    }


def _phi(Phi: ArrayLike | float | None, m: int, lam_s: Any, zeros: Any) -> Mat:
    """The reaching dynamics ``s' = Phi s``: Hurwitz, (m, m); default ``-2 max|Re lambda| I``."""
    if Phi is None:
        fastest = np.abs(np.concatenate([lam_s, zeros]).real)
        Phim = -2.0 * float(fastest.max(initial=0.5)) * np.eye(m)
    elif np.ndim(Phi) == 0:
        Phim = real_scalar("Phi", Phi) * np.eye(m)
    else:
        Phim = _mat("Phi", Phi)
    if Phim.shape != (m, m):
        raise DesignError(f"Phi must be ({m}, {m}), got {Phim.shape}")
    if np.max(np.linalg.eigvals(Phim).real) >= 0:
        raise DesignError(f"Phi must be Hurwitz, got eigenvalues {np.linalg.eigvals(Phim)}")
    return Phim


def _control_law(
    ct: CanonicalForm, b: dict[str, Mat], s: dict[str, Mat], Phim: Mat, n: int, m: int, p: int, r: int, q: int
) -> dict[str, Any]:
    """The control law in canonical coordinates (S, A_hat, B_hat, Lambda) and in measured ones (Aw ... Sy)."""
    L = s["L"]
    S = s["F2"] @ np.hstack([np.zeros((m, r)), s["Kc"], s["Ky"], np.eye(m)])
    A_hat = np.block(
        [
            [b["A11o"], b["A12o"], b["A121m"] - b["A12o"] @ L, b["A121"]],
            [np.zeros((q, r)), s["H"], s["D1"], s["D2"]],
            [np.zeros((p - m, r)), b["A21o"], b["A22m"] - b["A21o"] @ L, b["A1222"]],
            [b["A211"], b["A212"], b["A213"] - b["A212"] @ L, b["A22"]],
        ]
    )
    B_hat = np.vstack([np.zeros((n - m, m)), ct.B2])
    Lam = S @ B_hat
    G = -np.linalg.inv(Lam) @ (S @ A_hat - Phim @ S)
    nw, T = n - p, ct.T
    return {
        "S": S,
        "Lambda": Lam,
        "A_hat": A_hat,
        "B_hat": B_hat,
        "Aw": A_hat[:nw, :nw],
        "Bw": A_hat[:nw, nw:] @ T.T,
        "Gw": G[:, :nw],
        "Gy": G[:, nw:] @ T.T,
        "Sw": S[:, :nw],
        "Sy": S[:, nw:] @ T.T,
    }


def _rho(rho: float | None, uncertainty: tuple[float, float, float] | None, Lam: Mat) -> tuple[float, float]:
    """The unit-vector gain ``rho = rho0 + rho_k1 |u_L|``: given, or from the bound of Eqs. (27)-(28)."""
    if rho is not None and uncertainty is not None:
        raise DesignError("give either rho or uncertainty, not both")
    if uncertainty is None:
        return (0.0 if rho is None else real_scalar("rho", rho, nonnegative=True)), 0.0
    if len(uncertainty) != 3:
        raise DesignError(f"uncertainty must be (k1, alpha, gamma), got {uncertainty!r}")
    k1 = real_scalar("uncertainty k1", uncertainty[0], nonnegative=True)
    alpha = real_scalar("uncertainty alpha", uncertainty[1], nonnegative=True)
    gamma = real_scalar("uncertainty gamma", uncertainty[2], positive=True)
    nl, kappa = np.linalg.norm(Lam, 2), np.linalg.cond(Lam, 2)
    if k1 * kappa >= 1.0:
        raise DesignError(
            f"the uncertainty bound needs k1 kappa(Lambda) < 1, got {k1} x {kappa:.4g} = "
            f"{k1 * kappa:.4g}: the input uncertainty is too large for this F2"
        )
    return float((nl * alpha + gamma) / (1.0 - k1 * kappa)), float(k1 * nl / (1.0 - k1 * kappa))


def _certificates(
    A_: Mat, B_: Mat, C_: Mat, s: dict[str, Mat], law: dict[str, Mat], zeros: Any, lam_s: Any, lam_o: Any,
    Phim: Mat, q: int,
) -> dict[str, Any]:  # fmt: skip
    """Spectra of the sliding motion and of the linear closed loop, rebuilt in the original coordinates."""
    n, m = B_.shape
    A_aug = np.block([[A_, np.zeros((n, q))], [s["D"] @ C_, s["H"]]])
    B_aug = np.vstack([B_, np.zeros((q, m))])
    S_aug = np.hstack([s["F"] @ C_, s["Fc"]])
    A_eq = (np.eye(n + q) - B_aug @ np.linalg.solve(S_aug @ B_aug, S_aug)) @ A_aug
    Nsurf = sla.null_space(S_aug)
    A_slide = Nsurf.T @ A_eq @ Nsurf
    expected_slide = np.concatenate([zeros, lam_s, lam_o])
    A_cl = np.block([[A_ + B_ @ law["Gy"] @ C_, B_ @ law["Gw"]], [law["Bw"] @ C_, law["Aw"]]])
    expected_cl = np.concatenate([lam_s, zeros, zeros, lam_o, np.linalg.eigvals(Phim)])
    return {
        "sliding_eigenvalues": np.linalg.eigvals(A_slide),
        "closed_loop_eigenvalues": np.linalg.eigvals(A_cl),
        "expected_closed_loop": expected_cl,
        "sliding_residuals": spectrum_residuals(A_slide, expected_slide),
        "closed_loop_residuals": spectrum_residuals(A_cl, expected_cl),
        "sliding_charpoly_error": _charpoly_error(A_slide, expected_slide),
        "closed_loop_charpoly_error": _charpoly_error(A_cl, expected_cl),
    }


def extend_with_integrator(A: ArrayLike, B: ArrayLike, C: ArrayLike, *, a: float = 0.0) -> tuple[Mat, Mat, Mat]:
    """Dynamic extension (docs/ofsmc.md): ``zeta' = -a zeta + v``, input ``zeta``, ``y_a = [y; zeta]``.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m)
        Input matrix.
    C : array_like, shape (p, n)
        Output matrix.
    a : float
        Leak of the integrator [1/s] (0: a pure integrator, as in the paper's pendulum design).

    Returns
    -------
    A_a : ndarray, shape (n + m, n + m)
        ``[[A, B], [0, -a I]]``.
    B_a : ndarray, shape (n + m, m)
        ``[0; I]``.
    C_a : ndarray, shape (p + m, n + m)
        ``[[C, 0], [0, I]]``.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import PendulumParams, linearize, ofsmc
    >>> lin = linearize(PendulumParams.preset("paper"))
    >>> Aa, Ba, Ca = ofsmc.extend_with_integrator(lin.A, lin.B, lin.C)
    >>> Aa.shape, int(np.linalg.matrix_rank(Ca @ Ba))  # relative degree one after the extension
    ((5, 5), 1)
    """
    A_, B_, C_ = _mat("A", A), _mat("B", B), _mat("C", C)
    n, m, p = A_.shape[0], B_.shape[1], C_.shape[0]
    Aa = np.block([[A_, B_], [np.zeros((m, n)), -a * np.eye(m)]])
    Ba = np.vstack([np.zeros((n, m)), np.eye(m)])
    Ca = np.block([[C_, np.zeros((p, m))], [np.zeros((m, n)), np.eye(m)]])
    return Aa, Ba, Ca


#: Compensator poles of the pendulum's OFSMC, as multiples of the fastest sliding pole's modulus w
#: [chosen]: (-3.0 w, -3.6 w). The velocity estimate then converges well within the sliding transient,
#: yet for the paper's plant (w = 6.76 rad/s: poles -20.3, -24.3 rad/s) |pole| x Ts = 0.024 <= 0.05 at
#: 1 ms (docs/ofsmc.md) and the compensator gains (|D| ~ 540) keep encoder noise moderate.
PENDULUM_COMPENSATOR_FACTORS = (3.0, 3.6)
#: Reaching dynamics Phi = -6 w [chosen]: six times the fastest sliding pole (the note's reference design,
#: -40 1/s for the paper's plant).
PENDULUM_PHI_FACTOR = 6.0
#: Unit-vector gain [N m/s] and smoothing [N m] per N m of torque limit [chosen; the note's reference
#: rho = 5 N m/s and delta = 1e-3 for 4 N m]: with them, (|Phi| + rho lambda_max(P)/delta) Ts = 0.10 <= 0.2.
PENDULUM_RHO_PER_NM = 5.0 / 4.0
PENDULUM_DELTA_PER_NM = 1e-3 / 4.0


def design_pendulum(
    params: Any,
    *,
    sliding_poles: Sequence[complex] | None = None,
    compensator_poles: Sequence[complex] | None = None,
    Phi: float | None = None,
    rho: float | None = None,
    delta: float | None = None,
    torque_limit: float = 4.0,
) -> OFSMCDesign:
    """The pendulum's OFSMC by dynamic extension (docs/ofsmc.md).

    The plant measured by its encoders has CB = 0; a torque integrator ``zeta' = v`` makes
    ``y_a = [theta, phi, zeta]`` with ``rank(C_a B_a) = 1`` and no invariant zeros, so
    ``(n, m, p, r, q) = (5, 1, 3, 0, 2)``.

    Parameters
    ----------
    params : PendulumParams
        The nominal plant.
    sliding_poles : 4 poles, optional
        Default: the closed-loop poles of the default LQ design for this torque limit
        (:func:`furutalab.control.lq.default_weights`). Then, on ``s = 0``, the torque equals that LQ law applied to
        the estimated state (:meth:`OFSMCDesign.equivalent_state_feedback`), which regulates from
        phi(0) = 0.37 rad within the 4 N m limit on the paper's plant.
    compensator_poles, Phi : optional
        Defaults scale with the fastest sliding pole w: :data:`PENDULUM_COMPENSATOR_FACTORS`,
        :data:`PENDULUM_PHI_FACTOR`.
    rho, delta : float, optional
        Unit-vector gain [N m/s: the extension's input is the torque rate] and smoothing [N m]; defaults
        scale with ``torque_limit`` (:data:`PENDULUM_RHO_PER_NM`, :data:`PENDULUM_DELTA_PER_NM`).
    torque_limit : float
        The torque limit [N m] the defaults are scaled for.

    Returns
    -------
    OFSMCDesign
        The design for the extended plant ``(5, 1, 3)``; its input is the torque rate [N m/s].

    Raises
    ------
    DesignError
        When a design input is of the wrong size or not stable.
    ParameterError
        If ``torque_limit`` is not positive.

    Examples
    --------
    >>> from furutalab import PendulumParams, ofsmc
    >>> d = ofsmc.design_pendulum(PendulumParams.preset("paper"))
    >>> d.n, d.m, d.p, d.r, d.q  # extended by the torque integrator: y_a = [theta, phi, zeta]
    (5, 1, 3, 0, 2)
    """
    from furutalab.control.lq import default_weights
    from furutalab.control.lq import design as lq_design
    from furutalab.plant.model import linearize

    lin = linearize(params)
    lim = real_scalar("torque_limit", torque_limit, positive=True)
    if sliding_poles is None:
        Q, R = default_weights(lim)
        poles = lq_design(lin, Q, R).poles
    else:
        poles = np.asarray(sliding_poles, dtype=complex)
    w = float(np.max(np.abs(poles)))
    comp = (-PENDULUM_COMPENSATOR_FACTORS[0] * w, -PENDULUM_COMPENSATOR_FACTORS[1] * w)
    Aa, Ba, Ca = extend_with_integrator(lin.A, lin.B, lin.C)
    return design(
        Aa,
        Ba,
        Ca,
        sliding_poles=poles,
        compensator_poles=comp if compensator_poles is None else compensator_poles,
        Phi=-PENDULUM_PHI_FACTOR * w if Phi is None else Phi,
        rho=PENDULUM_RHO_PER_NM * lim if rho is None else rho,
        delta=PENDULUM_DELTA_PER_NM * lim if delta is None else delta,
    )
