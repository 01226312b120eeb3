"""The rig batch in structure-of-arrays layout: :func:`furutalab.sim.engine.run_rig_one` over SIMD lanes.

The layout of :mod:`furutalab.sim.soa` applied to the simulated rig without payload, Karnopp arm friction (the
paper rig, the campaigns' rig) and without the real-rig joint effects; :func:`soa_friction` says which loop a
rig takes. Per sample, the sensor noise of all lanes is drawn in one loop; then each lane senses (quantised,
noisy encoders), runs its controller and its command path (DAC, delay) on its own, scalar code as a
microcontroller would; then the physics, one RK4 sub-step of :func:`furutalab.sim.engine.rk4_rig_step` in every
lane, runs in one loop over the lanes, which vectorises (4 lanes per AVX2 register). The friction law is a
compile-time constant of each loop, so that no ``np.tanh`` of another law is left in the loop body (a call
cannot be vectorised). The arithmetic per lane is the single run's, so a batch run equals
:func:`furutalab.simulate` of the same rig to 1e-9 rad (tested). Blocks are always full (spare lanes repeat the
last run), so the results do not depend on the batch size or the number of threads. Other rigs (viscous or tanh
friction, cable and stops, a payload) take :func:`furutalab.sim.engine.run_rig_batch`, run after run: with the
QUBE-Servo presets' voltage-mode motor the vectorised and the scalar code differ in the last bit, which the
encoder quantisation turns into a different count seconds later, so that loop would not equal the single run.
"""

from __future__ import annotations

import numpy as np
from numba import literally, prange

from furutalab._jit import block_kernel, inline_kernel, parallel_kernel
from furutalab.control.blocks import controller_step
from furutalab.plant.model import FRIC_KARNOPP, friction_tuple
from furutalab.plant.rig import (
    ACT_IDEAL,
    R_DELAY,
    R_MODE,
    R_NOISE,
    actuator_tuple,
    dac,
    normal_pair,
    sense_noise,
)
from furutalab.sim.engine import rk4_rig_step, rk4_rig_step_lanes
from furutalab.sim.soa import (
    W_CMIN,
    W_OK,
    W_PAR,
    W_PEND,
    W_PH,
    W_PHD,
    W_TAU,
    W_TH,
    W_THD,
    W_UCMD,
    W_Z0,
    W_Z1,
    check_fall,
    check_health,
    load_lanes,
    record,
    workspace,
)

__all__ = ["run_rig_batch_karnopp", "soa_friction"]


@parallel_kernel
def run_rig_batch_karnopp(
    X0, PV, rv, NK, n_steps, dt, nsub, dist, fall_angle, codes, PAR, poff, ST0, soff, goff, rec, X, Y, U, S, TA,
    status, lanes,
):  # fmt: skip  # pragma: no cover - compiled
    """Run :func:`furutalab.sim.engine.run_rig_batch` for the paper rig, in SoA blocks of ``lanes`` runs.

    For a rig without payload, with Karnopp friction and no real-rig joint effects; ``lanes`` is an argument for
    the reason given in :func:`furutalab.sim.soa.run_batch_soa`.

    The friction law is a compile-time constant here, so the other laws' code (``np.tanh``) folds away: the physics
    loop has no calls left in it and vectorises across the lanes. Only the loop a batch needs is compiled
    (docs/rig.md, docs/simulation.md).

    Parameters
    ----------
    X0 : ndarray, shape (R, 4)
        Initial states ``[theta, phi, theta_dot, phi_dot]`` of the ``R`` runs [rad, rad/s] (motor torque 0).
    PV : ndarray, shape (R, PV_SIZE)
        One plant vector per run (:func:`furutalab.sim.engine.plant_array`).
    rv : ndarray, shape (RIG_SIZE,)
        The rig vector (:func:`furutalab.plant.rig.rig_vector`), shared by the runs.
    NK : ndarray, shape (runs, 2)
        Each run's noise key ``(seed, counter)`` for the counter-based sensor noise
        (:func:`furutalab.plant.rig.normal_pair`): a run's noise depends on its key, not its lane.
    n_steps : int
        Periods in the run; records hold ``n_steps + 1`` samples (divided by ``rec``).
    dt : float
        Control period [s].
    nsub : int
        RK4 sub-steps per period.
    dist : ndarray, shape (n_rows, 2)
        Average disturbance torques on [arm, pendulum] [N m] per sub-step, row ``k * nsub + j``
        (:func:`furutalab.plant.disturbances.tabulate`).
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
    TA : ndarray, shape (R, n_rec)
        Records of the torque on the arm [N m] (the motor's, after DAC and actuator), filled in place; here
        ``U`` records the controller's command.
    status : ndarray of int64, shape (R,)
        Written with each run's status code (index into :data:`STATUS_NAMES`).
    lanes : int
        Runs per SoA block (:data:`LANES`).
    """
    R = X0.shape[0]
    for b in prange((R + lanes - 1) // lanes):
        W = workspace(lanes, ST0.shape[1], S.shape[2], PAR.shape[1], 2)
        _rig_block_fixed(b * lanes, lanes, R, X0, PV, rv, NK, n_steps, dt, nsub, dist, fall_angle, codes, PAR,
                         poff, ST0, soff, goff, rec, X, Y, U, S, TA, status, W, FRIC_KARNOPP, False)  # fmt: skip


def soa_friction(kind: int, extra: bool, payload: bool) -> int | None:
    """Choose the friction law whose SoA loop runs a rig batch, or None for the run-after-run loop.

    Parameters
    ----------
    kind : int
        The arm friction law's code (``FRIC_NONE``, ``FRIC_TANH``, ``FRIC_KARNOPP``).
    extra : bool
        Whether the rig has real-rig joint effects (cable, end stops, ...).
    payload : bool
        Whether the rig carries a payload.

    Returns
    -------
    int or None
        ``FRIC_KARNOPP`` when the SoA loop applies, None otherwise (another law, joint effects or a payload).

    Examples
    --------
    >>> from furutalab.plant.model import FRIC_KARNOPP, FRIC_TANH
    >>> soa_friction(FRIC_KARNOPP, False, False) == FRIC_KARNOPP, soa_friction(FRIC_TANH, False, False)
    (True, None)
    """
    if extra or payload or kind != FRIC_KARNOPP:
        return None
    return kind


@block_kernel
def _rig_block_fixed(
    lo, L, R, X0, PV, rv, NK, n_steps, dt, nsub, dist, fall_angle, codes, PAR, poff, ST0, soff, goff, rec, X, Y, U,
    S, TA, status, W, kind, extra,
):  # fmt: skip  # pragma: no cover - compiled
    """One block of ``L`` runs from run ``lo``, compiled for one friction law and effects setting (literal
    arguments): per sample, each lane senses and runs its controller and command path; then the lanes' RK4
    sub-steps run in one loop.

    A kernel of its own, and its body not an inlined function: numba's inlining copies a callee's IR block by
    block, each copy with the whole scope, which for a function of this size cost seconds of the first
    compilation (``furutalab._jit.scalar_kernel``). Without reference counting, which keeps the per-lane views
    free.
    """
    literally(kind)
    literally(extra)
    load_lanes(lo, L, R, X0, PV, ST0, PAR, W)
    lw, st, reg, sig, y, code, idx, xs, par = W
    th, ph, thd, phd, tau = lw[W_TH], lw[W_PH], lw[W_THD], lw[W_PHD], lw[W_TAU]
    ucmd, pending, cmin, ok, z0, z1 = lw[W_UCMD], lw[W_PEND], lw[W_CMIN], lw[W_OK], lw[W_Z0], lw[W_Z1]
    JA, JP, M, RR = lw[W_PAR], lw[W_PAR + 1], lw[W_PAR + 2], lw[W_PAR + 3]
    LL, C, G, BP = lw[W_PAR + 4], lw[W_PAR + 5], lw[W_PAR + 6], lw[W_PAR + 7]
    Fv = friction_tuple(PV[idx[0]])
    F = (float(kind), Fv[1], Fv[2], Fv[3], Fv[4], Fv[5])  # the kind as a constant: the other laws' code folds away
    A = actuator_tuple(rv)
    ideal = rv[R_MODE] == ACT_IDEAL
    delay = rv[R_DELAY] > 0.5
    cos_fall = np.cos(min(fall_angle, np.pi))
    h = dt / nsub
    valid = min(L, R - lo)
    noisy = rv[R_NOISE] > 0.0
    for k in range(n_steps + 1):
        if noisy:  # the lanes' noise first, in a loop of its own (straight-line code: the lanes overlap)
            for i in range(L):
                z0[i], z1[i] = normal_pair(NK[idx[i], 0], NK[idx[i], 1], k)
        for i in range(L):
            xs[0], xs[1] = th[i], ph[i]
            sense_noise(xs, rv, z0[i], z1[i], y[i])
            q = dac(controller_step(k * dt, y[i], codes, par[i], poff, st[i], soff, sig[i], goff, reg[i]), rv)
            if delay:
                ucmd[i] = pending[i]
                pending[i] = q
            else:
                ucmd[i] = q
        record(k, rec, lo, valid, W, X, Y, U, S, TA, ideal)
        if k == n_steps:
            check_fall(W, fall_angle, cos_fall)
            break
        for i in range(L):
            cmin[i] = 1.0
            if ideal:
                tau[i] = ucmd[i]
        row = k * nsub
        for jj in range(nsub):
            d0, d1 = dist[row + jj, 0], dist[row + jj, 1]
            _rig_lanes(th, ph, thd, phd, tau, cmin, ok, ucmd, d0, d1, h, JA, JP, M, RR, LL, C, G, BP, F, A, rv, extra)
        check_health(k, rec, lo, valid, W, fall_angle, cos_fall, X, Y, U, S, TA)
    for i in range(valid):
        status[lo + i] = code[i]


@inline_kernel
def _rig_lanes(
    th, ph, thd, phd, tau, cmin, ok, ucmd, d0, d1, h, JA, JP, M, RR, LL, C, G, BP, F, A, rv, extra
):  # fmt: skip  # pragma: no cover - compiled
    """One RK4 sub-step of the rig (:func:`rk4_rig_step`) in every lane: vectorised with the stages' sine and
    cosine shifted, the rare lane the shift does not hold for redone by the single run's step, as in
    :func:`furutalab.sim.soa.lanes_step`."""
    for i in range(th.size):
        P = (JA[i], JP[i], M[i], RR[i], LL[i], C[i], G[i], BP[i])
        x0, x1, x2, x3, x4 = th[i], ph[i], thd[i], phd[i], tau[i]
        n0, n1, n2, n3, n4, c0, good = rk4_rig_step_lanes(x0, x1, x2, x3, x4, h, ucmd[i], d0, d1, P, F, A, rv, extra)
        th[i] = n0 if good else x0
        ph[i] = n1 if good else x1
        thd[i] = n2 if good else x2
        phd[i] = n3 if good else x3
        tau[i] = n4 if good else x4
        ok[i] = good
        cmin[i] = min(cmin[i], c0)
    bad = False
    for i in range(th.size):
        bad |= ok[i] == 0.0
    if bad:
        for i in range(th.size):
            if ok[i] == 0.0:
                _redo_rig_lane(th, ph, thd, phd, tau, ucmd, i, d0, d1, h, JA, JP, M, RR, LL, C, G, BP, F, A, rv, extra)


@block_kernel
def _redo_rig_lane(
    th, ph, thd, phd, tau, ucmd, i, d0, d1, h, JA, JP, M, RR, LL, C, G, BP, F, A, rv, extra
):  # fmt: skip  # pragma: no cover - compiled
    """:func:`_rig_lanes`' fallback for lane ``i``, out of line for the reason given in
    :func:`furutalab.sim.soa._redo_lane`."""
    P = (JA[i], JP[i], M[i], RR[i], LL[i], C[i], G[i], BP[i])
    th[i], ph[i], thd[i], phd[i], tau[i], _c = rk4_rig_step(
        th[i], ph[i], thd[i], phd[i], tau[i], h, ucmd[i], d0, d1, P, F, A, rv, extra
    )
