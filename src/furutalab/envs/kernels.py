"""The compiled physics of the learning environments: many pendulums stepped in one kernel."""

from __future__ import annotations

import numpy as np
from numba import prange

from furutalab._jit import parallel_kernel
from furutalab.sim.engine import DIVERGE_LIMIT, params_tuple, rk4_step

__all__ = ["vec_physics"]


@parallel_kernel
def vec_physics(X, U, PV, dt, nsub, nphys, OK):  # pragma: no cover - compiled
    """Advance every environment ``i`` by ``nphys`` physics periods of ``dt`` [s] (``nsub`` RK4 sub-steps each)
    with its torque ``U[i]`` [N m] held: Eq. (1) with viscous friction (the nominal plant's own
    :func:`~furutalab.sim.engine.rk4_step`). ``OK[i]`` is False where the state left the finite range."""
    h = dt / nsub
    for i in prange(X.shape[0]):
        P = params_tuple(PV[i])
        th, ph, thd, phd = X[i, 0], X[i, 1], X[i, 2], X[i, 3]
        u = U[i]
        for _ in range(nphys):
            for _j in range(nsub):
                th, ph, thd, phd, _c = rk4_step(th, ph, thd, phd, h, u, 0.0, P)
        X[i, 0], X[i, 1], X[i, 2], X[i, 3] = th, ph, thd, phd
        ok = True
        for k in range(4):
            if not np.isfinite(X[i, k]) or abs(X[i, k]) > DIVERGE_LIMIT:
                ok = False
        OK[i] = ok


@parallel_kernel
def vec_outcome(X, U_frac, task, theta_max, OK, R, TERM, OBS):  # pragma: no cover - compiled
    """Reward, termination and observation of every environment (the formulas of docs/envs.md); ``task``: 0
    Balance, 1 SwingUp, 2 SwingUpBalance."""
    soft = 0.75 * theta_max
    for i in prange(X.shape[0]):
        th, ph, thd, phd = X[i, 0], X[i, 1], X[i, 2], X[i, 3]
        phw = ph - 2.0 * np.pi * np.floor((ph + np.pi) / (2.0 * np.pi))
        u = U_frac[i]
        if task == 0:
            r = 1.0 - (phw * phw + 0.1 * th * th + 0.01 * thd * thd + 0.01 * phd * phd + 0.1 * u * u)
        else:
            r = 0.5 * (1.0 + np.cos(phw)) - 0.1 * u * u
        if abs(th) > soft:
            r -= 10.0 * (abs(th) - soft) ** 2
        term = (not OK[i]) or abs(th) > theta_max
        if task == 0 and abs(phw) > 0.8:
            term = True
        if task == 1 and abs(phw) < 0.2 and abs(phd) < 2.0:
            term = True
        R[i] = r
        TERM[i] = term
        OBS[i, 0] = np.cos(th)
        OBS[i, 1] = np.sin(th)
        OBS[i, 2] = np.cos(ph)
        OBS[i, 3] = np.sin(ph)
        OBS[i, 4] = thd
        OBS[i, 5] = phd
