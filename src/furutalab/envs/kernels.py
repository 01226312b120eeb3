"""The compiled core of the learning environments: physics, sensing, rewards, terminations and resets of many
environments in one call (docs/envs.md, "Rewards" and "Threading").

Every kernel takes the whole batch and a mask; a single environment is a batch of one. Each step kernel exists
twice, serial (``kernel``) and parallel (``parallel_kernel``) over the same inline body, so both give the same
bits: a batch measures one against the other (:class:`furutalab.envs.choice.KernelChoice`) from
:data:`furutalab.envs.batch.AUTO_MIN_WORK` on, and smaller batches and a single environment never start numba's
thread pool (which stalls single environments and is not safe across ``fork``).

Per-environment arrays (``n`` rows): ``CNT[i] = [key, episode, step, physics step]`` (int64; ``key`` seeds the
counter-based random numbers of :func:`furutalab.plant.rig.normal_pair`), ``SEN[i]`` the observation's extra
noise and bias (:data:`SEN_ANG` ...), ``OUT`` the float results (reward, termination cause, success).
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from furutalab._jit import block_kernel, inline_kernel, kernel, parallel_kernel
from furutalab.control.blocks import REG_Y0, controller_step
from furutalab.plant.model import P_BP, P_C, P_G, P_JARM, P_JPEN, P_L, P_M, P_R, friction_tuple
from furutalab.plant.rig import ACT_IDEAL, R_DELAY, R_MODE, R_NOISE, actuator_tuple, dac, normal_pair, sense_noise
from furutalab.plant.rig_effects import R_EXTRA
from furutalab.sim.engine import DIVERGE_LIMIT, params_tuple, rk4_rig_step
from furutalab.sim.soa import W_CMIN, W_PAR, W_PH, W_PHD, W_TH, W_THD, W_UCMD, lanes_step

__all__ = [
    "TASK_BALANCE", "TASK_SWINGUP", "TASK_SWINGUPBALANCE", "CAUSES", "RATE_MAX",
    "step_nominal", "step_nominal_parallel", "step_rig", "step_rig_parallel", "reset_nominal", "reset_rig",
    "measured_step", "measured_observation",
]  # fmt: skip

TASK_BALANCE, TASK_SWINGUP, TASK_SWINGUPBALANCE = 0, 1, 2
#: termination causes, by code (0: none)
CAUSE_NONE, CAUSE_SUCCESS, CAUSE_FALL, CAUSE_ARM, CAUSE_DIVERGED, CAUSE_SAFETY = range(6)
CAUSES = ("", "success", "fall", "arm_limit", "diverged", "safety")
#: bound of the observed rates [rad/s] (the observation is clipped to it)
RATE_MAX = 50.0
#: success and fall tests [rad], [rad/s]
UP_ANGLE, UP_RATE, FALL_ANGLE = 0.2, 2.0, 0.8
#: rows of SEN: noise of the observed angles [rad] and rates [rad/s], biases of theta, phi, theta', phi'
SEN_ANG, SEN_RATE, SEN_B0 = 0, 1, 2
N_SEN = 6
#: columns of CNT and of OUT
C_KEY, C_EP, C_K, C_KK = 0, 1, 2, 3
O_R, O_CAUSE, O_SUCC = 0, 1, 2
#: offsets of the counter-based draws in a (key, episode) stream: the start state, the observation noise
K_START, K_OBS = 1 << 40, 1 << 41


@inline_kernel
def _wrap(a):  # pragma: no cover - compiled
    return a - 2.0 * np.pi * np.floor((a + np.pi) / (2.0 * np.pi))


@inline_kernel
def _outcome(task, th, ph, thd, phd, u, ok, theta_max, k, horizon):  # pragma: no cover - compiled
    """Reward, termination cause and success of one agent step (docs/envs.md, "Rewards"): every per-step reward
    is in [0, 1]; SwingUp's success adds the steps left of the horizon (the most the rest could have paid)."""
    phw = _wrap(ph)
    soft = 0.75 * theta_max
    arm = 1.0
    if abs(th) > soft:
        d = (abs(th) - soft) / (theta_max - soft)
        arm = max(0.0, 1.0 - d * d)
    upright = abs(phw) < UP_ANGLE and abs(phd) < UP_RATE
    cause = CAUSE_NONE
    if not ok:
        cause = CAUSE_DIVERGED
    elif abs(th) > theta_max:
        cause = CAUSE_ARM
    elif task == TASK_BALANCE and abs(phw) > FALL_ANGLE:
        cause = CAUSE_FALL
    elif task == TASK_SWINGUP and upright:
        cause = CAUSE_SUCCESS
    if task == TASK_BALANCE:
        r = math.exp(-(phw * phw + 0.1 * th * th + 0.01 * thd * thd + 0.01 * phd * phd))
    else:
        r = 0.5 * (1.0 + math.cos(phw)) * math.exp(-(phd * phd + 0.25 * thd * thd) / 8.0)
    r *= (1.0 - 0.1 * u * u) * arm
    if cause == CAUSE_DIVERGED:
        r = 0.0
    if cause == CAUSE_SUCCESS:
        r += max(horizon - k, 0)
    succ = cause == CAUSE_SUCCESS or (
        cause == CAUSE_NONE and k >= horizon and (task == TASK_BALANCE or (task == TASK_SWINGUPBALANCE and upright))
    )
    return r, cause, succ


@inline_kernel
def _observe(i, m0, m1, m2, m3, SEN, CNT, OBS):  # pragma: no cover - compiled
    """The observation of environment ``i`` from its measured state, with its extra noise and bias, clipped."""
    z0, z1, z2, z3 = 0.0, 0.0, 0.0, 0.0
    if SEN[i, SEN_ANG] > 0.0 or SEN[i, SEN_RATE] > 0.0:
        z0, z1 = normal_pair(CNT[i, C_KEY], CNT[i, C_EP], K_OBS + 2 * CNT[i, C_K])
        z2, z3 = normal_pair(CNT[i, C_KEY], CNT[i, C_EP], K_OBS + 2 * CNT[i, C_K] + 1)
    th = m0 + SEN[i, SEN_B0] + SEN[i, SEN_ANG] * z0
    ph = m1 + SEN[i, SEN_B0 + 1] + SEN[i, SEN_ANG] * z1
    thd = m2 + SEN[i, SEN_B0 + 2] + SEN[i, SEN_RATE] * z2
    phd = m3 + SEN[i, SEN_B0 + 3] + SEN[i, SEN_RATE] * z3
    OBS[i, 0] = math.cos(th)
    OBS[i, 1] = math.sin(th)
    OBS[i, 2] = math.cos(ph)
    OBS[i, 3] = math.sin(ph)
    OBS[i, 4] = min(max(thd, -RATE_MAX), RATE_MAX)
    OBS[i, 5] = min(max(phd, -RATE_MAX), RATE_MAX)


@inline_kernel
def _torque(i, U, limit, ACT):  # pragma: no cover - compiled
    """The torque [N m] of action ``U[i]`` (in [-1, 1] of ``limit``) through the environment's actuator gain
    ``ACT[i, 0]`` and torque limit ``ACT[i, 1]``."""
    return min(max(U[i] * limit * ACT[i, 0], -ACT[i, 1]), ACT[i, 1])


@inline_kernel
def _finish(i, task, X, U, ok, theta_max, horizon, CNT, OUT):  # pragma: no cover - compiled
    CNT[i, C_K] += 1
    r, cause, succ = _outcome(task, X[i, 0], X[i, 1], X[i, 2], X[i, 3], U[i], ok, theta_max, CNT[i, C_K], horizon)
    OUT[i, O_R] = r
    OUT[i, O_CAUSE] = cause
    OUT[i, O_SUCC] = 1.0 if succ else 0.0


@block_kernel
def _nominal_block(lo, L, LIVE, X, U, PV, dt, nsub, nphys, limit, ACT, task, theta_max, horizon, SEN, CNT, OUT, OBS,
                   lw):  # fmt: skip  # pragma: no cover - compiled
    """One agent step of the nominal environments ``lo .. lo + L - 1`` in the SIMD lanes of the work array ``lw``
    (:func:`furutalab.sim.soa.lanes_step`: ``nphys`` periods of ``nsub`` RK4 sub-steps of Eq. (1), each lane
    :func:`~furutalab.sim.engine.rk4_step`'s bits) with each torque held. The block is always full (a short last
    block repeats its last environment in the spare lanes, and discards them), so every environment takes the
    same code path whatever the batch size: a single environment equals the vector environment's bit for bit."""
    n = X.shape[0]
    for j in range(L):
        i = min(lo + j, n - 1)
        lw[W_TH, j], lw[W_PH, j], lw[W_THD, j], lw[W_PHD, j] = X[i, 0], X[i, 1], X[i, 2], X[i, 3]
        lw[W_UCMD, j] = _torque(i, U, limit, ACT)
        lw[W_CMIN, j] = 1.0
        lw[W_PAR, j], lw[W_PAR + 1, j], lw[W_PAR + 2, j], lw[W_PAR + 3, j] = (
            PV[i, P_JARM],
            PV[i, P_JPEN],
            PV[i, P_M],
            PV[i, P_R],
        )
        lw[W_PAR + 4, j], lw[W_PAR + 5, j], lw[W_PAR + 6, j], lw[W_PAR + 7, j] = (
            PV[i, P_L],
            PV[i, P_C],
            PV[i, P_G],
            PV[i, P_BP],
        )
    h = dt / nsub
    for _ in range(nphys * nsub):
        lanes_step(lw, h, 0.0, 0.0)
    for j in range(L):
        i = lo + j
        if i >= n or not LIVE[i]:
            continue
        X[i, 0], X[i, 1], X[i, 2], X[i, 3] = lw[W_TH, j], lw[W_PH, j], lw[W_THD, j], lw[W_PHD, j]
        ok = True
        for k in range(4):
            if not np.isfinite(X[i, k]) or abs(X[i, k]) > DIVERGE_LIMIT:
                ok = False
        CNT[i, C_KK] += nphys
        _finish(i, task, X, U, ok, theta_max, horizon, CNT, OUT)
        _observe(i, X[i, 0], X[i, 1], X[i, 2], X[i, 3], SEN, CNT, OBS)


@kernel
def step_nominal(LIVE, X, U, PV, dt, nsub, nphys, limit, ACT, task, theta_max, horizon, SEN, CNT, OUT, OBS, WS):
    """One agent step of every live nominal environment (serial), in SIMD lane blocks.

    Parameters
    ----------
    LIVE : ndarray of bool, shape (n,)
        The environments to step.
    X : ndarray, shape (n, 4)
        The true states [rad, rad/s], updated.
    U : ndarray, shape (n,)
        The actions, in [-1, 1] of ``limit``.
    PV : ndarray, shape (n, PV_SIZE)
        The plant vectors (:func:`furutalab.sim.engine.plant_array`).
    dt : float
        The physics period [s] (1 ms).
    nsub : int
        RK4 sub-steps per period.
    nphys : int
        Periods per agent step.
    limit : float
        The torque limit [N m] (action 1).
    ACT : ndarray, shape (n, 2)
        Each environment's actuator gain and torque limit [N m].
    task : int
        :data:`TASK_BALANCE`, :data:`TASK_SWINGUP` or :data:`TASK_SWINGUPBALANCE`.
    theta_max : float
        The arm limit [rad].
    horizon : int
        The task's horizon [agent steps].
    SEN : ndarray, shape (n, N_SEN)
        The observations' extra noise and biases.
    CNT : ndarray of int64, shape (n, 4)
        Key, episode, agent step and physics step of each environment (updated).
    OUT : ndarray, shape (n, 3)
        Written: reward, termination cause (:data:`CAUSES`), success.
    OBS : ndarray of float32, shape (n, 6)
        Written: the observations.
    WS : ndarray, shape (blocks, N_W, lanes)
        A work array per block of lanes (:data:`furutalab.sim.soa.N_W`).
    """  # pragma: no cover - compiled
    L = WS.shape[2]
    for b in range(WS.shape[0]):
        _nominal_block(b * L, L, LIVE, X, U, PV, dt, nsub, nphys, limit, ACT, task, theta_max, horizon, SEN, CNT,
                       OUT, OBS, WS[b])  # fmt: skip


@parallel_kernel
def step_nominal_parallel(LIVE, X, U, PV, dt, nsub, nphys, limit, ACT, task, theta_max, horizon, SEN, CNT, OUT, OBS,
                          WS):  # fmt: skip  # pragma: no cover - compiled
    """:func:`step_nominal` with the blocks over the cores.

    Parameters
    ----------
    LIVE : ndarray of bool, shape (n,)
        The environments to step.
    X : ndarray, shape (n, 4)
        The true states [rad, rad/s], updated.
    U : ndarray, shape (n,)
        The actions, in [-1, 1] of ``limit``.
    PV : ndarray, shape (n, PV_SIZE)
        The plant vectors (:func:`furutalab.sim.engine.plant_array`).
    dt : float
        The physics period [s] (1 ms).
    nsub : int
        RK4 sub-steps per period.
    nphys : int
        Periods per agent step.
    limit : float
        The torque limit [N m] (action 1).
    ACT : ndarray, shape (n, 2)
        Each environment's actuator gain and torque limit [N m].
    task : int
        :data:`TASK_BALANCE`, :data:`TASK_SWINGUP` or :data:`TASK_SWINGUPBALANCE`.
    theta_max : float
        The arm limit [rad].
    horizon : int
        The task's horizon [agent steps].
    SEN : ndarray, shape (n, N_SEN)
        The observations' extra noise and biases.
    CNT : ndarray of int64, shape (n, 4)
        Key, episode, agent step and physics step of each environment (updated).
    OUT : ndarray, shape (n, 3)
        Written: reward, termination cause (:data:`CAUSES`), success.
    OBS : ndarray of float32, shape (n, 6)
        Written: the observations.
    WS : ndarray, shape (blocks, N_W, lanes)
        A work array per block of lanes (:data:`furutalab.sim.soa.N_W`).
    """
    L = WS.shape[2]
    for b in prange(WS.shape[0]):
        _nominal_block(b * L, L, LIVE, X, U, PV, dt, nsub, nphys, limit, ACT, task, theta_max, horizon, SEN, CNT,
                       OUT, OBS, WS[b])  # fmt: skip


@inline_kernel
def _start(i, X, CNT, hanging):  # pragma: no cover - compiled
    """A new episode's start state of environment ``i``: the pendulum within 0.1 rad of upright, or within 0.05
    rad of hanging, at rest; drawn from the environment's (key, episode) stream (uniform by the normal's CDF)."""
    CNT[i, C_EP] += 1
    CNT[i, C_K] = 0
    CNT[i, C_KK] = 0
    z, _z = normal_pair(CNT[i, C_KEY], CNT[i, C_EP], K_START)
    v = 2.0 * (0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))) - 1.0
    X[i, 0] = 0.0
    X[i, 1] = np.pi + 0.05 * v if hanging else 0.1 * v
    X[i, 2] = 0.0
    X[i, 3] = 0.0


@kernel
def reset_nominal(MASK, X, X0, hanging, SEN, CNT, OBS):  # pragma: no cover - compiled
    """Start a new episode in every masked environment: the drawn start, or ``X0[i]`` where it is finite.

    Parameters
    ----------
    MASK : ndarray of bool, shape (n,)
        The environments to reset.
    X : ndarray, shape (n, 4)
        The states, written [rad, rad/s].
    X0 : ndarray, shape (n, 4)
        Start states; rows starting with NaN keep the drawn start.
    hanging : bool
        Start hanging (else near upright).
    SEN : ndarray, shape (n, N_SEN)
        The observations' extra noise and biases.
    CNT : ndarray of int64, shape (n, 4)
        The counters (the episode advances, the steps restart).
    OBS : ndarray of float32, shape (n, 6)
        Written: the first observations.
    """
    for i in range(X.shape[0]):
        if MASK[i]:
            _start(i, X, CNT, hanging)
            if np.isfinite(X0[i, 0]):
                for j in range(4):
                    X[i, j] = X0[i, j]
            _observe(i, X[i, 0], X[i, 1], X[i, 2], X[i, 3], SEN, CNT, OBS)


@inline_kernel
def _sense_filter(i, XR, RV, CNT, dt, codes, par, poff, ST, soff, SIG, goff, REG, Y):  # pragma: no cover
    """Sample the encoders of rig environment ``i`` (quantised, noisy) and run the paper's sensor filter;
    the filtered ``[theta, phi, theta', phi']`` are then in ``REG[i, REG_Y0:]``."""
    z0, z1 = 0.0, 0.0
    if RV[i, R_NOISE] > 0.0:
        z0, z1 = normal_pair(CNT[i, C_KEY], CNT[i, C_EP], CNT[i, C_KK])
    sense_noise(XR[i], RV[i], z0, z1, Y[i])
    controller_step(CNT[i, C_KK] * dt, Y[i], codes, par, poff, ST[i], soff, SIG[i], goff, REG[i])


@inline_kernel
def _rig_one(i, XR, PEND, X, U, PV, RV, dt, nsub, nphys, limit, ACT, task, theta_max, horizon, SEN, CNT, OUT, OBS,
             codes, par, poff, ST, soff, SIG, goff, REG, Y):  # fmt: skip  # pragma: no cover - compiled
    """One agent step of rig environment ``i`` (a rig without payload): per 1 ms period the DAC, the computation
    delay, ``nsub`` sub-steps of :func:`~furutalab.sim.engine.rk4_rig_step` (the rig's plant; the state stays in
    registers and nothing is allocated), the divergence test, the encoders and the sensor filter."""
    P, F, A, rv = params_tuple(PV[i]), friction_tuple(PV[i]), actuator_tuple(RV[i]), RV[i]
    extra = rv[R_EXTRA] > 0.5
    ideal = rv[R_MODE] == ACT_IDEAL
    x = XR[i]
    th, ph, thd, phd, tau = x[0], x[1], x[2], x[3], x[4]
    h = dt / nsub
    ok = True
    for _ in range(nphys):
        q = dac(_torque(i, U, limit, ACT), rv)
        cmd = q
        if rv[R_DELAY] > 0.5:
            cmd = PEND[i]
            PEND[i] = q
        if ideal:
            tau = cmd
        for _s in range(nsub):
            th, ph, thd, phd, tau, _c = rk4_rig_step(th, ph, thd, phd, tau, h, cmd, 0.0, 0.0, P, F, A, rv, extra)
        x[0], x[1], x[2], x[3], x[4] = th, ph, thd, phd, tau
        CNT[i, C_KK] += 1
        for j in range(5):
            ok = ok and abs(x[j]) <= DIVERGE_LIMIT  # NaN fails too
        if not ok:
            break
        _sense_filter(i, XR, RV, CNT, dt, codes, par, poff, ST, soff, SIG, goff, REG, Y)
    for j in range(4):
        X[i, j] = x[j]
    _finish(i, task, X, U, ok, theta_max, horizon, CNT, OUT)
    m = REG[i]
    _observe(i, m[REG_Y0], m[REG_Y0 + 1], m[REG_Y0 + 2], m[REG_Y0 + 3], SEN, CNT, OBS)


@block_kernel
def _rig_range(lo, hi, LIVE, XR, PEND, X, U, PV, RV, dt, nsub, nphys, limit, ACT, task, theta_max, horizon, SEN, CNT,
               OUT, OBS, codes, par, poff, ST, soff, SIG, goff, REG, Y):  # fmt: skip  # pragma: no cover - compiled
    """:func:`_rig_one` for the live environments ``lo .. hi - 1``: a kernel of its own without reference counting
    (the per-environment views are then free of atomic operations)."""
    for i in range(lo, hi):
        if LIVE[i]:
            _rig_one(i, XR, PEND, X, U, PV, RV, dt, nsub, nphys, limit, ACT, task, theta_max, horizon, SEN, CNT, OUT,
                     OBS, codes, par, poff, ST, soff, SIG, goff, REG, Y)  # fmt: skip


@kernel
def step_rig(LIVE, XR, PEND, X, U, PV, RV, dt, nsub, nphys, limit, ACT, task, theta_max, horizon, SEN, CNT, OUT, OBS,
             codes, par, poff, ST, soff, SIG, goff, REG, Y, chunk):  # fmt: skip  # pragma: no cover - compiled
    """One agent step of every live rig environment (serial), for rigs without payload (every preset).

    Parameters
    ----------
    LIVE : ndarray of bool, shape (n,)
        The environments to step.
    X : ndarray, shape (n, 4)
        The true states [rad, rad/s], updated.
    U : ndarray, shape (n,)
        The actions, in [-1, 1] of ``limit``.
    PV : ndarray, shape (n, PV_SIZE)
        The plant vectors (:func:`furutalab.sim.engine.plant_array`).
    dt : float
        The physics period [s] (1 ms).
    nsub : int
        RK4 sub-steps per period.
    nphys : int
        Periods per agent step.
    limit : float
        The torque limit [N m] (action 1).
    ACT : ndarray, shape (n, 2)
        Each environment's actuator gain and torque limit [N m].
    task : int
        :data:`TASK_BALANCE`, :data:`TASK_SWINGUP` or :data:`TASK_SWINGUPBALANCE`.
    theta_max : float
        The arm limit [rad].
    horizon : int
        The task's horizon [agent steps].
    SEN : ndarray, shape (n, N_SEN)
        The observations' extra noise and biases.
    CNT : ndarray of int64, shape (n, 4)
        Key, episode, agent step and physics step of each environment (updated).
    OUT : ndarray, shape (n, 3)
        Written: reward, termination cause (:data:`CAUSES`), success.
    OBS : ndarray of float32, shape (n, 6)
        Written: the observations.
    XR : ndarray, shape (n, NX_RIG)
        The rig states (:data:`furutalab.plant.rig.NX_RIG`), updated.
    PEND : ndarray, shape (n,)
        The delayed commands.
    RV : ndarray, shape (n, RIG_SIZE)
        The rig vectors (:func:`furutalab.plant.rig.rig_vector`).
    codes, par, poff, soff, goff : ndarray
        The sensor filter's program (:class:`furutalab.control.controllers.BuiltinController`).
    ST : ndarray, shape (n, n_state)
        The filters' states.
    SIG : ndarray, shape (n, n_signals)
        The filters' signals.
    REG : ndarray, shape (n, n_registers)
        The filters' registers (the filtered state from ``REG_Y0``).
    Y : ndarray, shape (n, 2)
        The encoder samples.
    chunk : int
        Environments per call of the range kernel.
    """
    n = XR.shape[0]
    for b in range((n + chunk - 1) // chunk):
        _rig_range(b * chunk, min(n, (b + 1) * chunk), LIVE, XR, PEND, X, U, PV, RV, dt, nsub, nphys, limit, ACT,
                   task, theta_max, horizon, SEN, CNT, OUT, OBS, codes, par, poff, ST, soff, SIG, goff, REG,
                   Y)  # fmt: skip


@parallel_kernel
def step_rig_parallel(LIVE, XR, PEND, X, U, PV, RV, dt, nsub, nphys, limit, ACT, task, theta_max, horizon, SEN, CNT,
                      OUT, OBS, codes, par, poff, ST, soff, SIG, goff, REG, Y, chunk):  # fmt: skip
    """:func:`step_rig` with the chunks of ``chunk`` environments over the cores.

    Parameters
    ----------
    LIVE : ndarray of bool, shape (n,)
        The environments to step.
    X : ndarray, shape (n, 4)
        The true states [rad, rad/s], updated.
    U : ndarray, shape (n,)
        The actions, in [-1, 1] of ``limit``.
    PV : ndarray, shape (n, PV_SIZE)
        The plant vectors (:func:`furutalab.sim.engine.plant_array`).
    dt : float
        The physics period [s] (1 ms).
    nsub : int
        RK4 sub-steps per period.
    nphys : int
        Periods per agent step.
    limit : float
        The torque limit [N m] (action 1).
    ACT : ndarray, shape (n, 2)
        Each environment's actuator gain and torque limit [N m].
    task : int
        :data:`TASK_BALANCE`, :data:`TASK_SWINGUP` or :data:`TASK_SWINGUPBALANCE`.
    theta_max : float
        The arm limit [rad].
    horizon : int
        The task's horizon [agent steps].
    SEN : ndarray, shape (n, N_SEN)
        The observations' extra noise and biases.
    CNT : ndarray of int64, shape (n, 4)
        Key, episode, agent step and physics step of each environment (updated).
    OUT : ndarray, shape (n, 3)
        Written: reward, termination cause (:data:`CAUSES`), success.
    OBS : ndarray of float32, shape (n, 6)
        Written: the observations.
    XR : ndarray, shape (n, NX_RIG)
        The rig states (:data:`furutalab.plant.rig.NX_RIG`), updated.
    PEND : ndarray, shape (n,)
        The delayed commands.
    RV : ndarray, shape (n, RIG_SIZE)
        The rig vectors (:func:`furutalab.plant.rig.rig_vector`).
    codes, par, poff, soff, goff : ndarray
        The sensor filter's program (:class:`furutalab.control.controllers.BuiltinController`).
    ST : ndarray, shape (n, n_state)
        The filters' states.
    SIG : ndarray, shape (n, n_signals)
        The filters' signals.
    REG : ndarray, shape (n, n_registers)
        The filters' registers (the filtered state from ``REG_Y0``).
    Y : ndarray, shape (n, 2)
        The encoder samples.
    chunk : int
        Environments per task of the parallel loop.
    """  # pragma: no cover - compiled
    n = XR.shape[0]
    for b in prange((n + chunk - 1) // chunk):
        _rig_range(b * chunk, min(n, (b + 1) * chunk), LIVE, XR, PEND, X, U, PV, RV, dt, nsub, nphys, limit, ACT,
                   task, theta_max, horizon, SEN, CNT, OUT, OBS, codes, par, poff, ST, soff, SIG, goff, REG,
                   Y)  # fmt: skip


@kernel
def reset_rig(MASK, XR, PEND, X, X0, hanging, SEN, CNT, OBS, RV, dt, codes, par, poff, ST, ST0, soff, SIG, goff,
              REG, Y):  # fmt: skip  # pragma: no cover - compiled
    """:func:`reset_nominal` for rig environments.

    The rig state, the delayed command and the sensor filter restart, and the first observation is the filter's
    start on the first encoder sample.

    Parameters
    ----------
    MASK : ndarray of bool, shape (n,)
        The environments to reset.
    XR : ndarray, shape (n, NX_RIG)
        The rig states, written.
    PEND : ndarray, shape (n,)
        The delayed commands, zeroed.
    X : ndarray, shape (n, 4)
        The states, written [rad, rad/s].
    X0 : ndarray, shape (n, 4)
        Start states; rows starting with NaN keep the drawn start.
    hanging : bool
        Start hanging (else near upright).
    SEN : ndarray, shape (n, N_SEN)
        The observations' extra noise and biases.
    CNT : ndarray of int64, shape (n, 4)
        The counters.
    OBS : ndarray of float32, shape (n, 6)
        Written: the first observations.
    RV : ndarray, shape (n, RIG_SIZE)
        The rig vectors.
    dt : float
        The physics period [s].
    codes, par, poff, soff, goff : ndarray
        The sensor filter's program.
    ST : ndarray, shape (n, n_state)
        The filters' states, restarted from ``ST0``.
    ST0 : ndarray, shape (n_state,)
        The filter's initial state.
    SIG, REG, Y : ndarray
        The filters' signals, registers and encoder samples (per environment).
    """
    for i in range(XR.shape[0]):
        if MASK[i]:
            _start(i, X, CNT, hanging)
            if np.isfinite(X0[i, 0]):
                for j in range(4):
                    X[i, j] = X0[i, j]
            for j in range(XR.shape[1]):
                XR[i, j] = X[i, j] if j < 4 else 0.0
            PEND[i] = 0.0
            for j in range(ST.shape[1]):
                ST[i, j] = ST0[j]
            _sense_filter(i, XR, RV, CNT, dt, codes, par, poff, ST, soff, SIG, goff, REG, Y)
            m = REG[i]
            _observe(i, m[REG_Y0], m[REG_Y0 + 1], m[REG_Y0 + 2], m[REG_Y0 + 3], SEN, CNT, OBS)


@kernel
def measured_step(task, M, U, ok, theta_max, horizon, SEN, CNT, OUT, OBS):  # pragma: no cover - compiled
    """Reward, cause, success and observation of environment 0 from its measured state (the real device's).

    Parameters
    ----------
    task : int
        The task's code.
    M : ndarray, shape (1, 4)
        The measured (filtered) state [rad, rad/s].
    U : ndarray, shape (1,)
        The action, in [-1, 1].
    ok : bool
        False: the run diverged.
    theta_max : float
        The arm limit [rad].
    horizon : int
        The task's horizon [agent steps].
    SEN : ndarray, shape (1, N_SEN)
        The observation's extra noise and biases.
    CNT : ndarray of int64, shape (1, 4)
        The counters (the agent step advances).
    OUT : ndarray, shape (1, 3)
        Written: reward, termination cause, success.
    OBS : ndarray of float32, shape (1, 6)
        Written: the observation.
    """
    _finish(0, task, M, U, ok, theta_max, horizon, CNT, OUT)
    _observe(0, M[0, 0], M[0, 1], M[0, 2], M[0, 3], SEN, CNT, OBS)


@kernel
def measured_observation(M, SEN, CNT, OBS):  # pragma: no cover - compiled
    """The observation of environment 0 from its measured state.

    Parameters
    ----------
    M : ndarray, shape (1, 4)
        The measured (filtered) state [rad, rad/s].
    SEN : ndarray, shape (1, N_SEN)
        The observation's extra noise and biases.
    CNT : ndarray of int64, shape (1, 4)
        The counters.
    OBS : ndarray of float32, shape (1, 6)
        Written: the observation.
    """
    _observe(0, M[0, 0], M[0, 1], M[0, 2], M[0, 3], SEN, CNT, OBS)
