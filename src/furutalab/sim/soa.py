"""The batch engine in structure-of-arrays layout: runs in SIMD lanes, lanes in blocks, blocks over the cores.

For the nominal plant with viscous friction only (the Monte Carlo and campaign workload), a block of
:data:`LANES` runs advances together: the time loop is outside, the runs inside, and every per-run quantity is
an array over the block's lanes, so that LLVM vectorises the RK4 stages across runs (4 doubles per AVX2
register). The arithmetic per lane is :func:`furutalab.sim.engine.rk4_step`'s, so a batch run equals the single
run of the same plant (the tests check it to 1e-9 rad over 10 s). Blocks are always full: a short last block
repeats its last run in the spare lanes and discards them, so every run takes the same code path whatever the
batch size or the number of threads, and the results do not depend on either.

Each block runs in a kernel of its own (:data:`furutalab._jit.block_kernel`: not inlined into the parallel
driver, which keeps the parallel compiler's analysis and the first compilation short, and without reference
counting, which makes the per-lane views of its work arrays free). The parallel driver allocates those work
arrays (:func:`workspace`); the rig batch (:mod:`furutalab.sim.soa_rig`) uses the same layout and the same
recording and health checks.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from furutalab._jit import block_kernel, inline_kernel, parallel_kernel
from furutalab.control.blocks import N_REG, REG_UAPP, controller_step
from furutalab.plant.model import P_BP, P_C, P_G, P_JARM, P_JPEN, P_L, P_M, P_R
from furutalab.sim.engine import (
    DIVERGE_LIMIT,
    SENSOR_FULL,
    STATUS_DIVERGED,
    STATUS_FELL,
    STATUS_OK,
    fill_diverged,
    lq_chain,
    rk4_step,
    rk4_step_lanes,
)

__all__ = ["LANES", "run_batch_soa", "run_batch_soa_lq"]

#: runs per block (two AVX2 registers of doubles)
LANES = 8

#: rows of a block's lane work array: the state, the motor torque (rig), the applied command, the pending
#: (delayed) command, the sub-steps' minimum cos(phi), whether the last sub-step's shifted stages held (``W_OK``,
#: :func:`lanes_step`), the controllers' outputs (``W_UC``), the rig's two sensor-noise samples (``W_Z0``,
#: ``W_Z1``); then the 8 mechanical parameters (J_arm, J_pen, m, R, l, c, g, b_p)
W_TH, W_PH, W_THD, W_PHD, W_TAU, W_UCMD, W_PEND, W_CMIN, W_OK, W_UC, W_Z0, W_Z1 = range(12)
W_PAR = W_Z1 + 1
N_W = W_PAR + 8


@parallel_kernel
def run_batch_soa(
    X0, PV, n_steps, dt, nsub, dist, tlim, sensor, fall_angle, codes, PAR, poff, ST0, soff, goff, rec, X, Y, U, S,
    status, lanes,
):  # fmt: skip  # pragma: no cover - compiled
    """Run :func:`furutalab.sim.engine.run_batch` for nominal plants without Coulomb friction, in SoA blocks.

    The program runs in the interpreter (for the built-in LQ, :func:`run_batch_soa_lq`).

    ``lanes`` (:data:`LANES`) is an argument, not a constant, on purpose: with a trip count known at compile time
    LLVM unrolls the lane loops fully, and then no longer vectorises them (docs/simulation.md).

    Parameters
    ----------
    X0 : ndarray, shape (R, 4)
        Initial states of the ``R`` runs [rad, rad/s].
    PV : ndarray, shape (R, PV_SIZE)
        One plant vector per run (:func:`plant_array`).
    n_steps : int
        Periods in the run; records hold ``n_steps + 1`` samples (divided by ``rec``).
    dt : float
        Control period [s].
    nsub : int
        RK4 sub-steps per period.
    dist : ndarray, shape (n_rows, 2)
        Average disturbance torques on [arm, pendulum] [N m] per sub-step, row ``k * nsub + j``
        (:func:`furutalab.plant.disturbances.tabulate`).
    tlim : float
        Torque limit at the plant input [N m].
    sensor : int
        0: the controller measures the full state; 1: the encoder angles only.
    fall_angle : float
        A run whose ``|wrap(phi)|`` exceeds it [rad] is marked fallen (<= 0: never).
    codes : ndarray of int64
        The controller program's block codes (:mod:`furutalab.control.blocks`).
    PAR : ndarray, shape (R, n_par)
        Each run's controller parameters (the blocks' parameters, concatenated).
    poff : ndarray of int64
        Offset of each block's parameters in a row of ``PAR``.
    ST0 : ndarray, shape (R, n_state)
        Each run's initial controller state.
    soff : ndarray of int64
        Offset of each block's state in a row of ``ST0``.
    goff : ndarray of int64
        Offset of each block's recorded signals.
    rec : int
        Record every ``rec``-th sample.
    X, Y, U, S : ndarray
        Records per run, filled in place: states (R, n_rec, 4) [rad, rad/s], measurements (R, n_rec, ny),
        applied torque (R, n_rec) [N m], signals (R, n_rec, n_signals); NaN after a divergence.
    status : ndarray of int64, shape (R,)
        Written with each run's status code (index into :data:`STATUS_NAMES`).
    lanes : int
        Runs per SoA block (:data:`LANES`).
    """
    R = X0.shape[0]
    ny = 4 if sensor == SENSOR_FULL else 2
    for b in prange((R + lanes - 1) // lanes):
        W = workspace(lanes, ST0.shape[1], S.shape[2], PAR.shape[1], ny)
        _block(b * lanes, lanes, R, X0, PV, n_steps, dt, nsub, dist, tlim, sensor, fall_angle, codes, PAR, poff,
               ST0, soff, goff, rec, X, Y, U, S, status, W)  # fmt: skip


@parallel_kernel
def run_batch_soa_lq(
    X0, PV, n_steps, dt, nsub, dist, tlim, sensor, fall_angle, codes, PAR, poff, ST0, soff, goff, rec, X, Y, U, S,
    status, lanes,
):  # fmt: skip  # pragma: no cover - compiled
    """Run :func:`run_batch_soa` for the built-in LQ program, inlined.

    Kernels of their own for the reason given in :func:`furutalab.sim.engine.run_one_lq` (the first LQ batch
    compiles no controller block).

    Parameters
    ----------
    X0 : ndarray, shape (R, 4)
        Initial states of the ``R`` runs [rad, rad/s].
    PV : ndarray, shape (R, PV_SIZE)
        One plant vector per run (:func:`plant_array`).
    n_steps : int
        Periods in the run; records hold ``n_steps + 1`` samples (divided by ``rec``).
    dt : float
        Control period [s].
    nsub : int
        RK4 sub-steps per period.
    dist : ndarray, shape (n_rows, 2)
        Average disturbance torques on [arm, pendulum] [N m] per sub-step, row ``k * nsub + j``
        (:func:`furutalab.plant.disturbances.tabulate`).
    tlim : float
        Torque limit at the plant input [N m].
    sensor : int
        0: the controller measures the full state; 1: the encoder angles only.
    fall_angle : float
        A run whose ``|wrap(phi)|`` exceeds it [rad] is marked fallen (<= 0: never).
    codes : ndarray of int64
        The controller program's block codes (:mod:`furutalab.control.blocks`).
    PAR : ndarray, shape (R, n_par)
        Each run's controller parameters (the blocks' parameters, concatenated).
    poff : ndarray of int64
        Offset of each block's parameters in a row of ``PAR``.
    ST0 : ndarray, shape (R, n_state)
        Each run's initial controller state.
    soff : ndarray of int64
        Offset of each block's state in a row of ``ST0``.
    goff : ndarray of int64
        Offset of each block's recorded signals.
    rec : int
        Record every ``rec``-th sample.
    X, Y, U, S : ndarray
        Records per run, filled in place: states (R, n_rec, 4) [rad, rad/s], measurements (R, n_rec, ny),
        applied torque (R, n_rec) [N m], signals (R, n_rec, n_signals); NaN after a divergence.
    status : ndarray of int64, shape (R,)
        Written with each run's status code (index into :data:`STATUS_NAMES`).
    lanes : int
        Runs per SoA block (:data:`LANES`).
    """
    R = X0.shape[0]
    ny = 4 if sensor == SENSOR_FULL else 2
    for b in prange((R + lanes - 1) // lanes):
        W = workspace(lanes, ST0.shape[1], S.shape[2], PAR.shape[1], ny)
        _block_lq(b * lanes, lanes, R, X0, PV, n_steps, dt, nsub, dist, tlim, sensor, fall_angle, codes, PAR, poff,
                  ST0, soff, goff, rec, X, Y, U, S, status, W)  # fmt: skip


@inline_kernel
def workspace(L, nst, nsig, npar, ny):  # pragma: no cover - compiled
    """A block's work arrays: lane rows (``W_*``), controller state, registers, signals, measurements, status
    codes, run indices, a measurement scratch, and the lanes' controller parameters (a copy per block: the
    controller's calls read it through per-lane views, and a view of an array shared by the threads would make
    them contend on its reference count)."""
    return (
        np.zeros((N_W, L)),
        np.empty((L, nst)),
        np.zeros((L, N_REG)),
        np.zeros((L, max(nsig, 1))),
        np.zeros((L, ny)),
        np.zeros(L, dtype=np.int64),
        np.empty(L, dtype=np.int64),
        np.zeros(7),
        np.empty((L, npar)),
    )


@inline_kernel
def load_lanes(lo, L, R, X0, PV, ST0, PAR, W):  # pragma: no cover - compiled
    """Fill a block's work arrays for the runs ``lo .. lo + L - 1`` (spare lanes repeat the last run)."""
    lw, st, _, _, _, _, idx, _, par = W
    for i in range(L):
        idx[i] = min(lo + i, R - 1)
        r = idx[i]
        for q in range(4):
            lw[W_TH + q, i] = X0[r, q]
        lw[W_TAU, i] = 0.0
        p = PV[r]
        lw[W_PAR, i], lw[W_PAR + 1, i], lw[W_PAR + 2, i], lw[W_PAR + 3, i] = p[P_JARM], p[P_JPEN], p[P_M], p[P_R]
        lw[W_PAR + 4, i], lw[W_PAR + 5, i], lw[W_PAR + 6, i], lw[W_PAR + 7, i] = p[P_L], p[P_C], p[P_G], p[P_BP]
        for q in range(st.shape[1]):  # element by element: a slice copy would need a temporary
            st[i, q] = ST0[r, q]
        for q in range(par.shape[1]):
            par[i, q] = PAR[r, q]


@inline_kernel
def record(k, rec, lo, valid, W, X, Y, U, S, TA, ideal):  # pragma: no cover - compiled
    """Write every ``rec``-th sample of the live runs: state, measurement, command, signals, and the torque on
    the plant (``TA``: the command when ``ideal``, else the motor torque state)."""
    if k % rec != 0:
        return
    lw, _, _, sig, y, code, _, _, _ = W
    j = k // rec
    for i in range(valid):
        if code[i] != STATUS_DIVERGED:
            r = lo + i
            for q in range(4):
                X[r, j, q] = lw[W_TH + q, i]
            for q in range(Y.shape[2]):
                Y[r, j, q] = y[i, q]
            U[r, j] = lw[W_UCMD, i]
            TA[r, j] = lw[W_UCMD, i] if ideal else lw[W_TAU, i]
            for q in range(S.shape[2]):
                S[r, j, q] = sig[i, q]


@inline_kernel
def check_fall(W, fall_angle, cos_fall):  # pragma: no cover - compiled
    """Mark the live runs whose pendulum is past the fall angle at the last sample. Between samples the
    sub-steps' minimum cos(phi) (:func:`check_health`) covers every sample's state, the first sub-step's start."""
    lw, code = W[0], W[5]
    for i in range(code.size):
        if code[i] == STATUS_OK and fall_angle > 0.0 and np.cos(lw[W_PH, i]) < cos_fall:
            code[i] = STATUS_FELL


@inline_kernel
def check_health(k, rec, lo, valid, W, fall_angle, cos_fall, X, Y, U, S, TA):  # pragma: no cover - compiled
    """After a sample's sub-steps: mark diverged runs (their records from the next one on are NaN, the lane is
    reset to stay finite) and runs that fell between the samples (the sub-steps' minimum cos(phi))."""
    lw, code = W[0], W[5]
    for i in range(code.size):
        if code[i] == STATUS_DIVERGED:
            continue
        ok = abs(lw[W_TAU, i]) <= DIVERGE_LIMIT
        for q in range(4):
            ok = ok and abs(lw[W_TH + q, i]) <= DIVERGE_LIMIT  # NaN fails too
        if not ok:
            code[i] = STATUS_DIVERGED
            if i < valid:
                r = lo + i
                first = (k + rec) // rec
                fill_diverged(first, X[r], Y[r], U[r], S[r])
                TA[r, first:] = np.nan
            for q in range(5):
                lw[W_TH + q, i] = 0.0  # keep the lane finite from here on
        elif code[i] == STATUS_OK and fall_angle > 0.0 and lw[W_CMIN, i] < cos_fall:
            code[i] = STATUS_FELL


@block_kernel
def _block(
    lo, L, R, X0, PV, n_steps, dt, nsub, dist, tlim, sensor, fall_angle, codes, PAR, poff, ST0, soff, goff, rec, X, Y,
    U, S, status, W,
):  # fmt: skip  # pragma: no cover - compiled
    """One block of ``L`` runs from run ``lo`` with the program in the interpreter."""
    _block_body(lo, L, R, X0, PV, n_steps, dt, nsub, dist, tlim, sensor, fall_angle, codes, PAR, poff, ST0, soff, goff,
                rec, X, Y, U, S, status, W, False)  # fmt: skip


@block_kernel
def _block_lq(
    lo, L, R, X0, PV, n_steps, dt, nsub, dist, tlim, sensor, fall_angle, codes, PAR, poff, ST0, soff, goff, rec, X, Y,
    U, S, status, W,
):  # fmt: skip  # pragma: no cover - compiled
    """One block of ``L`` runs from run ``lo`` with the built-in LQ program."""
    _block_body(lo, L, R, X0, PV, n_steps, dt, nsub, dist, tlim, sensor, fall_angle, codes, PAR, poff, ST0, soff, goff,
                rec, X, Y, U, S, status, W, True)  # fmt: skip


@inline_kernel
def _block_body(
    lo, L, R, X0, PV, n_steps, dt, nsub, dist, tlim, sensor, fall_angle, codes, PAR, poff, ST0, soff, goff, rec, X, Y,
    U, S, status, W, lq,
):  # fmt: skip  # pragma: no cover - compiled
    """Per sample, each lane's controller; then the lanes' RK4 steps in one loop (the vectorised one). Inlined
    into :func:`_block` and :func:`_block_lq`, where ``lq`` is a constant (the branch not taken is pruned)."""
    load_lanes(lo, L, R, X0, PV, ST0, PAR, W)
    lw, st, reg, sig, y, code, _, _, par = W
    ny = y.shape[1]
    th, ph, thd, phd, ua, cmin, uc = lw[W_TH], lw[W_PH], lw[W_THD], lw[W_PHD], lw[W_UCMD], lw[W_CMIN], lw[W_UC]
    cos_fall = np.cos(min(fall_angle, np.pi))
    h = dt / nsub
    valid = min(L, R - lo)
    for k in range(n_steps + 1):
        for i in range(L):
            y[i, 0], y[i, 1] = th[i], ph[i]
            if ny == 4:
                y[i, 2], y[i, 3] = thd[i], phd[i]
            if lq:
                sig[i, 0], uc[i] = lq_chain(th[i], ph[i], thd[i], phd[i], par[i], poff, st[i], soff)
                sig[i, 1] = uc[i]
                reg[i, REG_UAPP] = uc[i]
            else:
                uc[i] = controller_step(k * dt, y[i], codes, par[i], poff, st[i], soff, sig[i], goff, reg[i])
        for i in range(L):
            ua[i] = min(max(uc[i], -tlim), tlim)
        record(k, rec, lo, valid, W, X, Y, U, S, U, True)
        if k == n_steps:
            check_fall(W, fall_angle, cos_fall)
            break
        for i in range(L):
            cmin[i] = 1.0
        row = k * nsub
        for jj in range(nsub):
            lanes_step(lw, h, dist[row + jj, 0], dist[row + jj, 1])
        check_health(k, rec, lo, valid, W, fall_angle, cos_fall, X, Y, U, S, U)
    for i in range(valid):
        status[lo + i] = code[i]


@inline_kernel
def lanes_step(lw, h, d0, d1):  # pragma: no cover - compiled
    """One RK4 sub-step of :func:`furutalab.sim.engine.rk4_step` in every lane of the work array ``lw``
    (torques ``u + d0`` on the arm, ``d1`` on the pendulum [N m]) and the lanes' minimum cos(phi) updated.

    The lane loop vectorises with every stage's sine and cosine shifted (:func:`~furutalab.sim.engine.
    rk4_step_lanes`); a lane whose stage increment was too large for the shift (rare: |phi'| beyond about
    400 rad/s at 0.25 ms) keeps its state there and is then redone by the single run's step, so each lane's
    result is :func:`~furutalab.sim.engine.rk4_step`'s.
    """
    th, ph, thd, phd, ua, cmin, ok = lw[W_TH], lw[W_PH], lw[W_THD], lw[W_PHD], lw[W_UCMD], lw[W_CMIN], lw[W_OK]
    JA, JP, M, RR = lw[W_PAR], lw[W_PAR + 1], lw[W_PAR + 2], lw[W_PAR + 3]
    LL, C, G, BP = lw[W_PAR + 4], lw[W_PAR + 5], lw[W_PAR + 6], lw[W_PAR + 7]
    for i in range(th.size):  # the vectorised loop (selects, no branches)
        P = (JA[i], JP[i], M[i], RR[i], LL[i], C[i], G[i], BP[i])
        x0, x1, x2, x3 = th[i], ph[i], thd[i], phd[i]
        n0, n1, n2, n3, c0, good = rk4_step_lanes(x0, x1, x2, x3, h, ua[i] + d0, d1, P)
        th[i] = n0 if good else x0
        ph[i] = n1 if good else x1
        thd[i] = n2 if good else x2
        phd[i] = n3 if good else x3
        ok[i] = good
        cmin[i] = min(cmin[i], c0)
    bad = False
    for i in range(th.size):
        bad |= ok[i] == 0.0
    if bad:  # the test first: else the redo would run every time
        for i in range(th.size):
            if ok[i] == 0.0:
                _redo_lane(lw, i, h, d0, d1)


@block_kernel
def _redo_lane(lw, i, h, d0, d1):  # pragma: no cover - compiled
    """:func:`lanes_step`'s fallback for lane ``i``: the single run's step. Out of line on purpose: a call keeps
    LLVM from if-converting the (rare) redo loop into a vector copy of the whole step, which would be run in every
    lane every time and would double the block's compilation."""
    P = (lw[W_PAR, i], lw[W_PAR + 1, i], lw[W_PAR + 2, i], lw[W_PAR + 3, i], lw[W_PAR + 4, i], lw[W_PAR + 5, i],
         lw[W_PAR + 6, i], lw[W_PAR + 7, i])  # fmt: skip
    th, ph, thd, phd = lw[W_TH, i], lw[W_PH, i], lw[W_THD, i], lw[W_PHD, i]
    lw[W_TH, i], lw[W_PH, i], lw[W_THD, i], lw[W_PHD, i], _c = rk4_step(th, ph, thd, phd, h, lw[W_UCMD, i] + d0, d1, P)
