"""The batch engine in structure-of-arrays layout: runs in SIMD lanes, lanes in blocks, blocks over the cores.

For the nominal plant with viscous friction only (the Monte Carlo and campaign workload), a block of
:data:`LANES` runs advances together: the time loop is outside, the runs inside, and every per-run quantity is
an array over the block's lanes, so that LLVM vectorises the RK4 stages across runs (4 doubles per AVX2
register). The arithmetic per lane is :func:`furutalab.sim.engine.rk4_step`'s, so a batch run equals the single
run of the same plant (the tests check it to 1e-9 rad over 10 s). Blocks are always full: a short last block
repeats its last run in the spare lanes and discards them, so every run takes the same code path whatever the
batch size or the number of threads, and the results do not depend on either.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from furutalab._jit import inline_kernel, parallel_kernel
from furutalab.control.blocks import N_REG, REG_UAPP, controller_step
from furutalab.plant.model import P_BP, P_C, P_G, P_JARM, P_JPEN, P_L, P_M, P_R
from furutalab.sim.engine import (
    DIVERGE_LIMIT,
    SENSOR_FULL,
    STATUS_DIVERGED,
    STATUS_FELL,
    STATUS_OK,
    _fill_diverged,
    is_lq_chain,
    lq_chain,
    rk4_step,
)

__all__ = ["LANES", "run_batch_soa"]

#: runs per block (two AVX2 registers of doubles)
LANES = 8


@parallel_kernel
def run_batch_soa(
    X0, PV, n_steps, dt, nsub, dist, tlim, sensor, fall_angle, codes, PAR, poff, ST0, soff, goff, rec, X, Y, U, S,
    status, lanes,
):  # fmt: skip  # pragma: no cover - compiled
    """:func:`furutalab.sim.engine.run_batch` for nominal plants without Coulomb friction, in SoA blocks.

    ``lanes`` (:data:`LANES`) is an argument, not a constant, on purpose: with a trip count known at compile time
    LLVM unrolls the lane loops fully, and then no longer vectorises them.
    """
    R = X0.shape[0]
    nblk = (R + lanes - 1) // lanes
    for b in prange(nblk):
        _block(b * lanes, lanes, R, X0, PV, n_steps, dt, nsub, dist, tlim, sensor, fall_angle, codes, PAR, poff,
               ST0, soff, goff, rec, X, Y, U, S, status)  # fmt: skip


@inline_kernel
def _lanes(lo, L, R):  # pragma: no cover - compiled
    """The run of each lane of the block starting at ``lo`` (spare lanes repeat the last run)."""
    idx = np.empty(L, dtype=np.int64)
    for i in range(L):
        idx[i] = min(lo + i, R - 1)
    return idx


@inline_kernel
def _block(
    lo, L, R, X0, PV, n_steps, dt, nsub, dist, tlim, sensor, fall_angle, codes, PAR, poff, ST0, soff, goff, rec, X, Y,
    U, S, status,
):  # fmt: skip  # pragma: no cover - compiled
    idx = _lanes(lo, L, R)
    ny = 4 if sensor == SENSOR_FULL else 2
    nsig = S.shape[2]
    th, ph, thd, phd = np.empty(L), np.empty(L), np.empty(L), np.empty(L)
    JA, JP, M, RR, LL, C, G, BP = np.empty(L), np.empty(L), np.empty(L), np.empty(L), np.empty(L), np.empty(L), \
        np.empty(L), np.empty(L)  # fmt: skip
    ua, cmin = np.empty(L), np.empty(L)
    st = np.empty((L, ST0.shape[1]))
    par = np.empty((L, PAR.shape[1]))  # the lanes' own copy: a view of the shared PAR costs a contended atomic
    reg = np.zeros((L, N_REG))
    sig = np.zeros((L, max(nsig, 1)))
    y = np.empty((L, ny))
    code = np.zeros(L, dtype=np.int64)
    for i in range(L):
        r = idx[i]
        th[i], ph[i], thd[i], phd[i] = X0[r, 0], X0[r, 1], X0[r, 2], X0[r, 3]
        p = PV[r]
        JA[i], JP[i], M[i], RR[i], LL[i] = p[P_JARM], p[P_JPEN], p[P_M], p[P_R], p[P_L]
        C[i], G[i], BP[i] = p[P_C], p[P_G], p[P_BP]
        st[i] = ST0[r]
        par[i] = PAR[r]
    lq = is_lq_chain(codes, PAR[0], poff, sensor)
    cos_fall = np.cos(min(fall_angle, np.pi))
    h = dt / nsub
    valid = min(L, R - lo)
    for k in range(n_steps + 1):
        for i in range(L):
            y[i, 0], y[i, 1] = th[i], ph[i]
            if ny == 4:
                y[i, 2], y[i, 3] = thd[i], phd[i]
            if lq:
                sig[i, 0], u = lq_chain(th[i], ph[i], thd[i], phd[i], par[i], poff, st[i], soff)
                sig[i, 1] = u
                reg[i, REG_UAPP] = u
            else:
                u = controller_step(k * dt, y[i], codes, par[i], poff, st[i], soff, sig[i], goff, reg[i])
            ua[i] = min(max(u, -tlim), tlim)
        if k % rec == 0:
            j = k // rec
            for i in range(valid):
                if code[i] != STATUS_DIVERGED:
                    r = lo + i
                    X[r, j, 0], X[r, j, 1], X[r, j, 2], X[r, j, 3] = th[i], ph[i], thd[i], phd[i]
                    for q in range(ny):
                        Y[r, j, q] = y[i, q]
                    U[r, j] = ua[i]
                    for q in range(nsig):
                        S[r, j, q] = sig[i, q]
        for i in range(L):
            if code[i] == STATUS_OK and fall_angle > 0.0 and np.cos(ph[i]) < cos_fall:
                code[i] = STATUS_FELL
        if k == n_steps:
            break
        for i in range(L):
            cmin[i] = 1.0
        row = k * nsub
        for jj in range(nsub):
            d0, d1 = dist[row + jj, 0], dist[row + jj, 1]
            for i in range(L):  # the vectorised loop: one RK4 step in every lane
                P = (JA[i], JP[i], M[i], RR[i], LL[i], C[i], G[i], BP[i])
                th[i], ph[i], thd[i], phd[i], c0 = rk4_step(th[i], ph[i], thd[i], phd[i], h, ua[i] + d0, d1, P)
                cmin[i] = min(cmin[i], c0)
        for i in range(L):
            if code[i] != STATUS_DIVERGED:
                ok = abs(th[i]) <= DIVERGE_LIMIT and abs(ph[i]) <= DIVERGE_LIMIT
                ok = ok and abs(thd[i]) <= DIVERGE_LIMIT and abs(phd[i]) <= DIVERGE_LIMIT  # NaN fails too
                if not ok:
                    code[i] = STATUS_DIVERGED
                    if i < valid:
                        r = lo + i
                        _fill_diverged((k + rec) // rec, X[r], Y[r], U[r], S[r])
                    th[i], ph[i], thd[i], phd[i] = 0.0, 0.0, 0.0, 0.0  # keep the lane finite from here on
                elif code[i] == STATUS_OK and fall_angle > 0.0 and cmin[i] < cos_fall:
                    code[i] = STATUS_FELL
    for i in range(valid):
        status[lo + i] = code[i]
