"""Random test systems in the output-feedback canonical form, with known invariant zeros."""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla


def random_stable(rng: np.random.Generator, k: int, lo: float = 0.5, hi: float = 6.0) -> np.ndarray:
    """k poles with real parts in [-hi, -lo], as conjugate pairs where possible."""
    out: list[complex] = []
    while len(out) < k:
        if k - len(out) >= 2 and rng.random() < 0.5:
            re, im = -rng.uniform(lo, hi), rng.uniform(0.2, 3.0)
            out += [complex(re, im), complex(re, -im)]
        else:
            out.append(complex(-rng.uniform(lo, hi), 0.0))
    return np.array(out)


def well_conditioned(rng: np.random.Generator, n: int) -> np.ndarray:
    """Orthogonal times a modest diagonal scaling (cond <= 4): keeps eigenvalue numerics honest."""
    Q = np.linalg.qr(rng.standard_normal((n, n)))[0]
    return Q @ np.diag(rng.uniform(0.5, 2.0, n))


def system_with_zeros(rng: np.random.Generator, n: int, m: int, p: int, zeros: np.ndarray):
    """A random (A, B, C) whose invariant zeros are exactly ``zeros`` (built in canonical coordinates)."""
    r = len(zeros)
    q = n - p - r
    assert q >= 0 and m <= p < n
    A11o = _real_matrix_with_eigs(rng, zeros)
    A = rng.standard_normal((n, n))
    A[:r, :r] = A11o
    A[r : n - m, :r] = 0.0  # A11 structure: zero block under A11o
    B = np.vstack([np.zeros((n - m, m)), rng.standard_normal((m, m)) + 2 * np.eye(m)])
    T = np.linalg.qr(rng.standard_normal((p, p)))[0]
    C = np.hstack([np.zeros((p, n - p)), T])
    Tt = well_conditioned(rng, n)
    Ti = np.linalg.inv(Tt)
    return Ti @ A @ Tt, Ti @ B, C @ Tt


def _real_matrix_with_eigs(rng: np.random.Generator, eigs: np.ndarray) -> np.ndarray:
    blocks = []
    used = np.zeros(len(eigs), bool)
    for i, z in enumerate(eigs):
        if used[i]:
            continue
        used[i] = True
        if abs(z.imag) > 0:
            j = next(k for k in range(len(eigs)) if not used[k] and np.isclose(eigs[k], z.conjugate()))
            used[j] = True
            blocks.append(np.array([[z.real, z.imag], [-z.imag, z.real]]))
        else:
            blocks.append(np.array([[z.real]]))
    if not blocks:
        return np.zeros((0, 0))
    M = sla.block_diag(*blocks)
    V = well_conditioned(rng, M.shape[0])
    return V @ M @ np.linalg.inv(V)
