"""The compiled closed loop: sensor, controller blocks, ZOH torque, RK4 sub-steps; batches over runs.

Everything here is numba-compiled with ``cache=True``; :mod:`furutalab.sim.simulate` is the public
front end. Rules (architecture note): the plant is continuous and integrated by classical RK4 with
an integer number of sub-steps per control period; the torque is held (ZOH) over the period; the
disturbance torque is constant over each sub-step at its exact sub-step average; the state is never
wrapped.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import prange
from numpy.typing import NDArray

from furutalab._jit import inline_kernel, kernel, parallel_kernel, scalar_kernel
from furutalab.control.blocks import (
    BLK_SAT,
    BLK_STATE_FB,
    N_REG,
    REG_UAPP,
    SFB_K,
    SFB_KPREV,
    SFB_REF,
    controller_step,
)
from furutalab.errors import DimensionError, ParameterError
from furutalab.numerics.layout import Layout
from furutalab.numerics.trig import sincos
from furutalab.plant.layouts import PLANT
from furutalab.plant.model import (
    FRIC_NONE,
    P_BP,
    P_C,
    P_FRIC_KIND,
    P_G,
    P_JARM,
    P_JPEN,
    P_L,
    P_M,
    P_R,
    LinearModel,
    accel,
    accel_friction,
    friction_tuple,
    plant_vector,
    terms,
)
from furutalab.plant.params import PendulumParams
from furutalab.plant.rig import (
    ACT_IDEAL,
    NX_RIG,
    R_DELAY,
    R_MODE,
    R_PAY,
    R_SEED,
    accel_payload,
    actuator_rate,
    actuator_tuple,
    dac,
    sense,
)
from furutalab.plant.rig_effects import R_EXTRA, joint_torques

__all__ = [
    "plant_array",
    "run_one",
    "run_batch",
    "advance",
    "STATUS_NAMES",
    "NominalPlant",
    "RigPlant",
    "Schedule",
    "Program",
    "Records",
    "BatchPlant",
    "BatchRig",
    "BatchProgram",
]

#: The engine's plant vector: the nonlinear parameters (:data:`furutalab.plant.layouts.PLANT`), then the plant kind
#: (0 nonlinear, 1 linear) and a linear model's ``A`` (4 x 4), ``Bd`` (4 x 2) and equilibrium ``x_eq``
PLANT_ARRAY = Layout("engine plant vector", (("plant", PLANT), ("kind", 1), ("A", 16), ("Bd", 8), ("x_eq", 4)))
PK_KIND, PK_A, PK_BD, PK_XEQ = PLANT_ARRAY.offsets("kind", "A", "Bd", "x_eq")
PV_SIZE = PLANT_ARRAY.size
KIND_NONLINEAR, KIND_LINEAR = 0, 1

SENSOR_FULL, SENSOR_ENCODERS = 0, 1
STATUS_OK, STATUS_FELL, STATUS_DIVERGED = 0, 1, 2
STATUS_NAMES = ("ok", "fell", "diverged")
DIVERGE_LIMIT = 1e6


# ------------------------------------------------------------------------ the loops' arguments, in bundles
# numba passes a NamedTuple of scalars and arrays as one argument, typed field by field (no copy, no boxing); the
# loops read its fields by name. A batch loop takes the per-run arrays stacked and builds each run's bundles.
class NominalPlant(NamedTuple):
    """The nominal plant of a loop, its input limit and its sensor.

    Parameters
    ----------
    pv : ndarray, shape (PV_SIZE,)
        Plant vector of :func:`plant_array`.
    torque_limit : float
        Torque limit at the plant input [N m].
    sensor : int
        ``SENSOR_FULL`` (the controller measures the state) or ``SENSOR_ENCODERS`` (the two angles).
    """

    pv: NDArray[np.float64]
    torque_limit: float
    sensor: int


class RigPlant(NamedTuple):
    """A rig plant and the key of its sensor noise.

    Parameters
    ----------
    pv : ndarray, shape (PV_SIZE,)
        Plant vector of :func:`plant_array`.
    rv : ndarray, shape (RIG_SIZE,)
        Rig vector of :func:`furutalab.plant.rig.rig_vector` (its ``seed`` field keys the noise).
    noise_run : int
        The run's noise counter (:func:`furutalab.plant.rig.normal_pair`).
    """

    pv: NDArray[np.float64]
    rv: NDArray[np.float64]
    noise_run: int


class Schedule(NamedTuple):
    """A run's time line, disturbances, fall test and record spacing.

    Parameters
    ----------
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
    rec : int
        Record every ``rec``-th sample.
    """

    n_steps: int
    dt: float
    nsub: int
    dist: NDArray[np.float64]
    fall_angle: float
    rec: int


class Program(NamedTuple):
    """A controller program (:class:`furutalab.control.controllers.BuiltinController`) and its scratch space.

    Parameters
    ----------
    codes : ndarray of int64
        The blocks' codes (:mod:`furutalab.control.blocks`).
    par : ndarray
        The blocks' parameters, concatenated (``BuiltinController.par_layout``).
    poff : ndarray of int64
        Offset of each block's parameters in ``par``.
    st : ndarray
        The blocks' states, updated in place.
    soff : ndarray of int64
        Offset of each block's state in ``st``.
    goff : ndarray of int64
        Offset of each block's signals in ``sig``.
    reg : ndarray
        The register file (:data:`furutalab.control.blocks.REGISTERS`), scratch.
    sig : ndarray
        The blocks' signals of the current sample, scratch.
    """

    codes: NDArray[np.int64]
    par: NDArray[np.float64]
    poff: NDArray[np.int64]
    st: NDArray[np.float64]
    soff: NDArray[np.int64]
    goff: NDArray[np.int64]
    reg: NDArray[np.float64]
    sig: NDArray[np.float64]


class Records(NamedTuple):
    """What a loop records every ``rec`` samples, filled in place; a batch stacks them over runs (axis 0).

    Parameters
    ----------
    X : ndarray, shape (n_rec, 4)
        States [rad, rad/s]; NaN after a divergence (as are the others).
    Y : ndarray, shape (n_rec, ny)
        Measurements.
    U : ndarray, shape (n_rec,)
        The applied torque (the amplifier command on a rig) [N m].
    S : ndarray, shape (n_rec, n_signals)
        The blocks' signals.
    TA : ndarray, shape (n_rec,)
        A rig's motor torque [N m] (an empty array for the nominal plant).
    PSI : ndarray, shape (n_rec,)
        A rig's slosh angle [rad] (an empty array for the nominal plant).
    """

    X: NDArray[np.float64]
    Y: NDArray[np.float64]
    U: NDArray[np.float64]
    S: NDArray[np.float64]
    TA: NDArray[np.float64]
    PSI: NDArray[np.float64]


class BatchPlant(NamedTuple):
    """The nominal plants of a batch.

    Parameters
    ----------
    X0 : ndarray, shape (R, 4)
        Initial states of the ``R`` runs [rad, rad/s].
    PV : ndarray, shape (R, PV_SIZE)
        One plant vector per run (:func:`plant_array`).
    torque_limit : float
        Torque limit at the plant input [N m], for every run.
    sensor : int
        The sensor code of every run (as in :class:`NominalPlant`).
    """

    X0: NDArray[np.float64]
    PV: NDArray[np.float64]
    torque_limit: float
    sensor: int


class BatchRig(NamedTuple):
    """The rigs of a batch.

    Parameters
    ----------
    X0 : ndarray, shape (R, 4) or (R, 6)
        Initial states (with the payload's slosh angle and rate) [rad, rad/s].
    PV : ndarray, shape (R, PV_SIZE)
        One plant vector per run.
    rv : ndarray, shape (RIG_SIZE,)
        The rig vector shared by the runs.
    NK : ndarray of int64, shape (R, 2)
        Each run's noise key ``(seed, counter)``.
    """

    X0: NDArray[np.float64]
    PV: NDArray[np.float64]
    rv: NDArray[np.float64]
    NK: NDArray[np.int64]


class BatchProgram(NamedTuple):
    """One controller program for every run of a batch, with each run's parameters and initial state.

    Parameters
    ----------
    codes : ndarray of int64
        The blocks' codes.
    PAR : ndarray, shape (R, n_par)
        Each run's controller parameters.
    poff : ndarray of int64
        Offset of each block's parameters in a row of ``PAR``.
    ST0 : ndarray, shape (R, n_state)
        Each run's initial controller state.
    soff : ndarray of int64
        Offset of each block's state in a row of ``ST0``.
    goff : ndarray of int64
        Offset of each block's recorded signals.
    """

    codes: NDArray[np.int64]
    PAR: NDArray[np.float64]
    poff: NDArray[np.int64]
    ST0: NDArray[np.float64]
    soff: NDArray[np.int64]
    goff: NDArray[np.int64]


def plant_array(plant: PendulumParams | LinearModel, friction: object = None) -> np.ndarray:
    """Pack a nonlinear (:class:`PendulumParams`) or linear (:class:`LinearModel`) plant for the loops.

    Parameters
    ----------
    plant : PendulumParams or LinearModel
        The Eq. (1) parameters, or a linearisation (Eq. 2) with 4 states.
    friction : furutalab.plant.friction.ArmFriction, optional
        Coulomb friction of the arm; the nonlinear plant only.

    Returns
    -------
    ndarray, shape (PV_SIZE,)
        The plant vector: the kernels' plant slots, the plant kind, and ``A``, ``Bd``, ``x_eq`` when linear.

    Raises
    ------
    ParameterError
        If ``plant`` is neither, or friction is given with a linear plant.
    DimensionError
        If a linear plant does not have 4 states.

    Examples
    --------
    >>> from furutalab import PendulumParams, linearize
    >>> from furutalab.sim.engine import PV_SIZE, plant_array
    >>> p = PendulumParams.preset("paper")
    >>> plant_array(p).shape == plant_array(linearize(p)).shape == (PV_SIZE,)
    True
    """
    if isinstance(plant, PendulumParams):
        return PLANT_ARRAY.pack({"plant": plant_vector(plant, friction), "kind": KIND_NONLINEAR}, fill=0.0)
    if isinstance(plant, LinearModel):
        if friction is not None:
            raise ParameterError("Coulomb friction needs the nonlinear plant (PendulumParams), not a LinearModel")
        if plant.A.shape != (4, 4):
            raise DimensionError(f"a linear plant must have 4 states, got A of shape {plant.A.shape}")
        return PLANT_ARRAY.pack({"kind": KIND_LINEAR, "A": plant.A, "Bd": plant.Bd, "x_eq": plant.x_eq}, fill=0.0)
    raise ParameterError(f"plant must be PendulumParams or LinearModel, got {type(plant).__name__}")


@inline_kernel
def _linear_rhs(x, ta, tp, pv, out):  # pragma: no cover - compiled
    for i in range(4):
        acc = pv[PK_BD + 2 * i] * ta + pv[PK_BD + 2 * i + 1] * tp
        for j in range(4):
            acc += pv[PK_A + 4 * i + j] * (x[j] - pv[PK_XEQ + j])
        out[i] = acc


#: Largest angle increment [rad] for which a stage's sin/cos come from the angle-addition formulas.
SHIFT_MAX = 0.05


@scalar_kernel
def _sincos_shift(s0, c0, d):  # pragma: no cover - compiled
    """``sin(phi + d), cos(phi + d)`` from ``s0 = sin(phi), c0 = cos(phi)`` by angle addition with
    Taylor series of ``sin d, cos d`` to d^7 / d^6: truncation < d^8/8! = 1e-15 for |d| <= 0.05."""
    d2 = d * d
    cd = 1.0 + d2 * (-0.5 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0)))
    sd = d * (1.0 + d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 + d2 * (-1.0 / 5040.0))))
    return s0 * cd + c0 * sd, c0 * cd - s0 * sd


@scalar_kernel
def _stage_sincos(s0, c0, phi0, phi):  # pragma: no cover - compiled
    d = phi - phi0
    if abs(d) <= SHIFT_MAX:
        return _sincos_shift(s0, c0, d)
    return sincos(phi)


@scalar_kernel
def _trig_single(s0, c0, phi0, phi):  # pragma: no cover - compiled
    """A stage's ``(sin, cos, ok)`` in a single run: :func:`_stage_sincos`; ``ok`` is always True."""
    s, c = _stage_sincos(s0, c0, phi0, phi)
    return s, c, True


@scalar_kernel
def _trig_lanes(s0, c0, phi0, phi):  # pragma: no cover - compiled
    """A stage's ``(sin, cos, ok)`` in a loop over SIMD lanes: always the angle-addition shift, which is
    :func:`_stage_sincos`'s bits when ``ok`` (``|phi - phi0| <= SHIFT_MAX``; False for NaN too).

    A loop over SIMD lanes computes both sides of a branch in every lane (if-conversion): with the fallback
    in the loop every stage would pay a full :func:`~furutalab.numerics.trig.sincos`. The lane loops therefore
    shift always and redo, with the single run's step, the rare lane whose ``ok`` is False.
    """
    d = phi - phi0
    s, c = _sincos_shift(s0, c0, d)
    return s, c, abs(d) <= SHIFT_MAX


@inline_kernel
def _rk4_linear(x, h, ta, tp, pv, k1, k2, k3, k4, xt):  # pragma: no cover - compiled
    """One classical RK4 step of the linear plant (in place)."""
    _linear_rhs(x, ta, tp, pv, k1)
    for i in range(4):
        xt[i] = x[i] + 0.5 * h * k1[i]
    _linear_rhs(xt, ta, tp, pv, k2)
    for i in range(4):
        xt[i] = x[i] + 0.5 * h * k2[i]
    _linear_rhs(xt, ta, tp, pv, k3)
    for i in range(4):
        xt[i] = x[i] + h * k3[i]
    _linear_rhs(xt, ta, tp, pv, k4)
    for i in range(4):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@inline_kernel
def _rk4(acc, x, h, ta, tp, pv, k1, k2, k3, k4, xt):  # pragma: no cover - compiled
    """One classical RK4 step of Eq. (1) with constant torques (in place); ``acc`` is the acceleration kernel.

    The stage values of sin/cos(phi) are shifted from the step's start by angle addition (exact to
    round-off for the small stage increments; direct evaluation otherwise): the sine and cosine are
    the longest link of the step's dependency chain.
    """
    phi0 = x[1]
    s0, c0 = sincos(phi0)
    acc(x, s0, c0, ta, tp, pv, k1)
    for i in range(4):
        xt[i] = x[i] + 0.5 * h * k1[i]
    s, c = _stage_sincos(s0, c0, phi0, xt[1])
    acc(xt, s, c, ta, tp, pv, k2)
    for i in range(4):
        xt[i] = x[i] + 0.5 * h * k2[i]
    s, c = _stage_sincos(s0, c0, phi0, xt[1])
    acc(xt, s, c, ta, tp, pv, k3)
    for i in range(4):
        xt[i] = x[i] + h * k3[i]
    s, c = _stage_sincos(s0, c0, phi0, xt[1])
    acc(xt, s, c, ta, tp, pv, k4)
    for i in range(4):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return c0


@scalar_kernel
def _acc(s, c, thd, phd, ta, tp, P):  # pragma: no cover - compiled
    """Accelerations of Eq. (1) (viscous friction) on scalars; ``P`` = (J_arm, J_pen, m, R, l, c, g, b_p)."""
    M11, M12, M22, r1, r2 = terms(s, c, thd, phd, ta, tp, P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7])
    inv_det = 1.0 / (M11 * M22 - M12 * M12)
    return (M22 * r1 - M12 * r2) * inv_det, (M11 * r2 - M12 * r1) * inv_det


@inline_kernel
def rk4_step(th, ph, thd, phd, h, ta, tp, P):  # pragma: no cover - compiled
    """One RK4 step of Eq. (1) with viscous friction, on scalars (the state stays in registers).

    Returns the new ``(theta, phi, theta', phi')`` and ``cos(phi)`` at the step's start. The stage angles'
    sine and cosine are shifted from the start's by angle addition (``_stage_sincos``).
    """
    th_n, ph_n, thd_n, phd_n, c0, _ok = _rk4_viscous(th, ph, thd, phd, h, ta, tp, P, _trig_single)
    return th_n, ph_n, thd_n, phd_n, c0


@inline_kernel
def rk4_step_lanes(th, ph, thd, phd, h, ta, tp, P):  # pragma: no cover - compiled
    """:func:`rk4_step` for a loop over SIMD lanes (:func:`_trig_lanes`): returns also ``ok``; where ``ok`` the
    result is :func:`rk4_step`'s bit for bit, elsewhere the caller must take :func:`rk4_step`'s."""
    return _rk4_viscous(th, ph, thd, phd, h, ta, tp, P, _trig_lanes)


@inline_kernel
def _rk4_viscous(th, ph, thd, phd, h, ta, tp, P, trig):  # pragma: no cover - compiled
    """The one RK4 body of :func:`rk4_step` and :func:`rk4_step_lanes`; ``trig`` is the stages' sine/cosine
    kernel (:func:`_trig_single` or :func:`_trig_lanes`), an argument so that each caller compiles only its own
    (a flag would compile both variants into every stage). Returns the new state, ``cos(phi)`` at the start, and
    whether every stage's shift held."""
    s0, c0 = sincos(ph)
    hh = 0.5 * h
    a1, b1 = _acc(s0, c0, thd, phd, ta, tp, P)
    t2, p2 = thd + hh * a1, phd + hh * b1
    s, c, ok2 = trig(s0, c0, ph, ph + hh * phd)
    a2, b2 = _acc(s, c, t2, p2, ta, tp, P)
    t3, p3 = thd + hh * a2, phd + hh * b2
    s, c, ok3 = trig(s0, c0, ph, ph + hh * p2)
    a3, b3 = _acc(s, c, t3, p3, ta, tp, P)
    t4, p4 = thd + h * a3, phd + h * b3
    s, c, ok4 = trig(s0, c0, ph, ph + h * p3)
    a4, b4 = _acc(s, c, t4, p4, ta, tp, P)
    h6 = h / 6.0
    th_n = th + h6 * (thd + 2.0 * t2 + 2.0 * t3 + t4)
    ph_n = ph + h6 * (phd + 2.0 * p2 + 2.0 * p3 + p4)
    thd_n = thd + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    phd_n = phd + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
    return th_n, ph_n, thd_n, phd_n, c0, ok2 & ok3 & ok4


@inline_kernel
def params_tuple(pv):  # pragma: no cover - compiled
    """The mechanical parameters of a plant vector as the tuple :func:`rk4_step` takes."""
    return (pv[P_JARM], pv[P_JPEN], pv[P_M], pv[P_R], pv[P_L], pv[P_C], pv[P_G], pv[P_BP])


@inline_kernel
def _period(x, u, dist, k, h, nsub, pv, k1, k2, k3, k4, xt):  # pragma: no cover - compiled
    """Integrate control period ``k`` in place (torque ``u`` held, disturbances per sub-step).

    Returns ``(ok, c_min)``: ok is False if the state left the finite range (diverged); ``c_min`` is the
    smallest cos(phi - phi_eq) at the sub-step boundaries inside the period, so that a fall between two
    samples is seen (``|wrap(phi)| > a`` exactly when ``cos(phi) < cos(a)``, for ``a <= pi``).
    """
    row = k * nsub
    c_min = 1.0
    if pv[PK_KIND] == KIND_LINEAR:
        for j in range(nsub):
            c_min = min(c_min, np.cos(x[1] - pv[PK_XEQ + 1]))
            _rk4_linear(x, h, u + dist[row + j, 0], dist[row + j, 1], pv, k1, k2, k3, k4, xt)
    elif pv[P_FRIC_KIND] == FRIC_NONE:  # the common case: no friction branches, the state in registers
        P = params_tuple(pv)
        th, ph, thd, phd = x[0], x[1], x[2], x[3]
        for j in range(nsub):
            th, ph, thd, phd, c0 = rk4_step(th, ph, thd, phd, h, u + dist[row + j, 0], dist[row + j, 1], P)
            c_min = min(c_min, c0)
        x[0], x[1], x[2], x[3] = th, ph, thd, phd
    else:
        for j in range(nsub):
            ta, tp = u + dist[row + j, 0], dist[row + j, 1]
            c_min = min(c_min, _rk4(accel, x, h, ta, tp, pv, k1, k2, k3, k4, xt))
    for i in range(4):
        if not np.isfinite(x[i]) or abs(x[i]) > DIVERGE_LIMIT:
            return False, c_min
    return True, c_min


@kernel
def advance(x, u, dist, k, dt, nsub, pv):  # pragma: no cover - compiled
    """Integrate one control period in place with the torque ``u`` held (ZOH), by ``nsub`` RK4 sub-steps.

    Compiled; the same period the loops integrate (docs/simulation.md).

    Parameters
    ----------
    x : ndarray, shape (4,)
        State ``[theta, phi, theta_dot, phi_dot]`` [rad, rad/s], advanced in place.
    u : float
        Arm torque held over the period [N m].
    dist : ndarray, shape (n_rows, 2)
        Average disturbance torques on [arm, pendulum] [N m] per sub-step, row ``k * nsub + j``.
    k : int
        Index of the period (selects the rows of ``dist``).
    dt : float
        Control period [s].
    nsub : int
        RK4 sub-steps per period.
    pv : ndarray, shape (PV_SIZE,)
        Plant vector of :func:`plant_array`.

    Returns
    -------
    ok : bool
        False if the state left the finite range (diverged).
    c_min : float
        Smallest ``cos(phi - phi_eq)`` at the sub-step boundaries, so that a fall inside the period is seen.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import PendulumParams, energy
    >>> from furutalab.sim.engine import advance, plant_array
    >>> p = PendulumParams.preset("paper").replace(c=1e-12)
    >>> x = np.array([0.0, 0.1, 0.0, 0.0])
    >>> ok, c_min = advance(x, 0.0, np.zeros((10, 2)), 0, 0.01, 10, plant_array(p))
    >>> bool(ok), abs(energy(p, x) - energy(p, [0.0, 0.1, 0.0, 0.0])) < 1e-9  # RK4 keeps the energy
    (True, True)
    """
    return _period(x, u, dist, k, dt / nsub, nsub, pv, np.empty(4), np.empty(4), np.empty(4), np.empty(4), np.empty(4))


@inline_kernel
def _measure(x, sensor, y):  # pragma: no cover - compiled
    if sensor == SENSOR_FULL:
        for i in range(4):
            y[i] = x[i]
    else:
        y[0] = x[0]
        y[1] = x[1]


@inline_kernel
def fallen(x, pv, fall_angle):  # pragma: no cover - compiled
    if fall_angle <= 0.0:
        return False
    d = x[1] - pv[PK_XEQ + 1] if pv[PK_KIND] == KIND_LINEAR else x[1]
    d = d - 2.0 * np.pi * np.floor((d + np.pi) / (2.0 * np.pi))
    return abs(d) > fall_angle


@inline_kernel
def fell_inside(c_min, fall_angle):  # pragma: no cover - compiled
    """Whether a sub-step boundary of the last period was past the fall angle (from ``_period``'s c_min)."""
    return fall_angle > 0.0 and c_min < np.cos(min(fall_angle, np.pi))


@inline_kernel
def fill_diverged(first, X, Y, U, S):  # pragma: no cover - compiled
    """Mark the records from sample ``first`` on as NaN (the run diverged before them)."""
    X[first:] = np.nan
    Y[first:] = np.nan
    U[first:] = np.nan
    S[first:] = np.nan


@kernel
def run_one(x, plant, sched, prog, out, k_from, k_to, status):  # pragma: no cover - compiled
    """Run samples ``k_from .. k_to - 1`` of one closed-loop run of ``sched.n_steps`` periods; return the status.

    ``x`` is the state at sample ``k_from`` and is advanced in place; ``status`` is the run's status so far.
    Fills the records ``out`` every ``sched.rec`` samples. A caller runs a long simulation in spans (so that an
    interrupt is honoured between them) or in one span ``0 .. n_steps + 1``. For the nonlinear plant without
    Coulomb friction, callers take :func:`run_one_fast` (the same arithmetic, the state in registers); the choice
    is made in Python, so that a first run compiles only the loop it needs (docs/simulation.md).

    Parameters
    ----------
    x : ndarray, shape (4,)
        State at sample ``k_from`` [rad, rad/s], advanced in place.
    plant : NominalPlant
        The plant vector, the torque limit at the plant input [N m], the sensor code.
    sched : Schedule
        Periods, sample time, sub-steps, disturbance table, fall angle, record spacing.
    prog : Program
        The controller program; its state, registers and signal row are updated in place.
    out : Records
        Records, filled in place (NaN after a divergence); ``TA`` and ``PSI`` are not used.
    k_from, k_to : int
        The span of samples to run.
    status : int
        The run's status code so far (index into :data:`STATUS_NAMES`).

    Returns
    -------
    int
        The status code after the span: 0 ok, 1 fell, 2 diverged (:data:`STATUS_NAMES`).
    """
    pv, tlim, sensor = plant.pv, plant.torque_limit, plant.sensor
    n_steps, dt, nsub, dist, fall_angle, rec = sched
    codes, par, poff, st, soff, goff, reg, sig = prog
    X, Y, U, S = out.X, out.Y, out.U, out.S
    ny = 4 if sensor == SENSOR_FULL else 2
    y = np.empty(ny)
    h = dt / nsub
    k1 = np.empty(4)
    k2 = np.empty(4)
    k3 = np.empty(4)
    k4 = np.empty(4)
    xt = np.empty(4)
    nsig = S.shape[1]
    for k in range(k_from, k_to):
        _measure(x, sensor, y)
        u = controller_step(k * dt, y, codes, par, poff, st, soff, sig, goff, reg)
        ua = min(max(u, -tlim), tlim)
        if k % rec == 0:
            i = k // rec
            for j in range(4):
                X[i, j] = x[j]
            for j in range(ny):
                Y[i, j] = y[j]
            U[i] = ua
            for j in range(nsig):
                S[i, j] = sig[j]
        if status == STATUS_OK and fallen(x, pv, fall_angle):
            status = STATUS_FELL
        if k == n_steps:
            break
        ok, c_min = _period(x, ua, dist, k, h, nsub, pv, k1, k2, k3, k4, xt)
        if not ok:
            fill_diverged((k + rec) // rec, X, Y, U, S)
            return STATUS_DIVERGED
        if status == STATUS_OK and fell_inside(c_min, fall_angle):
            status = STATUS_FELL
    return status


@inline_kernel
def is_lq_chain(codes, par, poff, sensor):  # pragma: no cover - compiled
    """Whether the program is the built-in full-state LQ: state feedback on 4 states, then the limit."""
    return (
        codes.size == 2
        and codes[0] == BLK_STATE_FB
        and codes[1] == BLK_SAT
        and sensor == SENSOR_FULL
        and (int(par[poff[0]]) == 4)
    )


@inline_kernel
def lq_chain(th, ph, thd, phd, par, poff, st, soff):  # pragma: no cover - compiled
    """The built-in LQ program without the interpreter: the arithmetic of ``_blk_state_fb`` then ``_blk_sat``.

    Returns ``(u_fb, u_sat)``; updates the block's state (its last output) as the block does.
    """
    p0 = poff[0]
    acc = -par[p0 + SFB_KPREV] * st[soff[0]]
    acc -= par[p0 + SFB_K] * (th - par[p0 + SFB_REF])
    acc -= par[p0 + SFB_K + 1] * (ph - par[p0 + SFB_REF + 1])
    acc -= par[p0 + SFB_K + 2] * (thd - par[p0 + SFB_REF + 2])
    acc -= par[p0 + SFB_K + 3] * (phd - par[p0 + SFB_REF + 3])
    st[soff[0]] = acc
    lim = par[poff[1]]
    return acc, min(max(acc, -lim), lim)


@kernel
def run_one_fast(x, plant, sched, prog, out, k_from, k_to, status):  # pragma: no cover - compiled
    """:func:`run_one` for the nonlinear plant with viscous friction only: the state in registers, records by a
    countdown; the program runs in the interpreter (for the built-in LQ, :func:`run_one_lq`)."""
    return _run_one_fast(x, plant, sched, prog, out, k_from, k_to, status, False)


@kernel
def run_one_lq(x, plant, sched, prog, out, k_from, k_to, status):  # pragma: no cover - compiled
    """:func:`run_one_fast` for the built-in LQ program (:func:`is_lq_chain`), inlined (:func:`lq_chain`).

    A kernel of its own, so that the first LQ run compiles no controller block and no interpreter: the loop is
    inlined here with the program kind a constant, and the branch not taken is removed before typing (with a
    run-time flag, or a literal argument of an out-of-line loop, numba types every branch first).
    """
    return _run_one_fast(x, plant, sched, prog, out, k_from, k_to, status, True)


@inline_kernel
def _run_one_fast(x, plant, sched, prog, out, k_from, k_to, status, lq):  # pragma: no cover - compiled
    """The loop of :func:`run_one_fast` and :func:`run_one_lq`, inlined into each (numba IR): there ``lq`` is a
    constant and the branch not taken is pruned before typing."""
    pv, tlim, sensor = plant.pv, plant.torque_limit, plant.sensor
    n_steps, dt, nsub, dist, fall_angle, rec = sched
    codes, par, poff, st, soff, goff, reg, sig = prog
    X, Y, U, S = out.X, out.Y, out.U, out.S
    ny = 4 if sensor == SENSOR_FULL else 2
    y = np.empty(ny)
    h = dt / nsub
    P = params_tuple(pv)
    cos_fall = np.cos(min(fall_angle, np.pi))
    th, ph, thd, phd = x[0], x[1], x[2], x[3]
    nsig = S.shape[1]
    nxt = ((k_from + rec - 1) // rec) * rec
    for k in range(k_from, k_to):
        y[0], y[1] = th, ph
        if ny == 4:
            y[2], y[3] = thd, phd
        if lq:
            sig[0], u = lq_chain(th, ph, thd, phd, par, poff, st, soff)
            sig[1] = u
            reg[REG_UAPP] = u
        else:
            u = controller_step(k * dt, y, codes, par, poff, st, soff, sig, goff, reg)
        ua = min(max(u, -tlim), tlim)
        if k == nxt:
            i = k // rec
            X[i, 0], X[i, 1], X[i, 2], X[i, 3] = th, ph, thd, phd
            for j in range(ny):
                Y[i, j] = y[j]
            U[i] = ua
            for j in range(nsig):
                S[i, j] = sig[j]
            nxt += rec
        if k == n_steps:  # earlier samples: the first sub-step's c0 below is cos(phi) of the sample's state
            if status == STATUS_OK and fall_angle > 0.0 and np.cos(ph) < cos_fall:
                status = STATUS_FELL
            break
        c_min = 1.0
        row = k * nsub
        for j in range(nsub):
            th, ph, thd, phd, c0 = rk4_step(th, ph, thd, phd, h, ua + dist[row + j, 0], dist[row + j, 1], P)
            c_min = min(c_min, c0)
        if not (_finite(th) and _finite(ph) and _finite(thd) and _finite(phd)):
            x[0], x[1], x[2], x[3] = th, ph, thd, phd
            fill_diverged((k + rec) // rec, X, Y, U, S)
            return STATUS_DIVERGED
        if status == STATUS_OK and fall_angle > 0.0 and c_min < cos_fall:
            status = STATUS_FELL
    x[0], x[1], x[2], x[3] = th, ph, thd, phd
    return status


@inline_kernel
def _finite(v):  # pragma: no cover - compiled
    return np.isfinite(v) and abs(v) <= DIVERGE_LIMIT


@parallel_kernel
def run_batch(plants, sched, progs, out, status):  # pragma: no cover - compiled
    """Run many independent closed loops in parallel (one plant vector, controller parameters and x0 per run).

    Each run is :func:`run_one` over its whole span; compiled with ``parallel=True`` (docs/simulation.md).

    Parameters
    ----------
    plants : BatchPlant
        Initial states ``X0`` (R, 4) [rad, rad/s] and plant vectors ``PV`` (R, PV_SIZE) of the ``R`` runs
        (:func:`plant_array`); the torque limit [N m] and sensor code of all.
    sched : Schedule
        Periods, sample time, sub-steps, disturbance table, fall angle, record spacing, shared by the runs.
    progs : BatchProgram
        The controller program, with each run's parameters ``PAR`` (R, n_par) and initial state ``ST0``.
    out : Records
        Records per run, filled in place: ``X`` (R, n_rec, 4), ``Y`` (R, n_rec, ny), ``U`` (R, n_rec), ``S``
        (R, n_rec, n_signals); NaN after a divergence. ``TA`` and ``PSI`` are not used.
    status : ndarray of int64, shape (R,)
        Written with each run's status code (index into :data:`STATUS_NAMES`).
    """
    # every bundle is taken apart before the parallel loop and rebuilt in its body: a NamedTuple that crosses
    # into the loop body (numba's gufunc of the prange) is mistyped by the parfor lowering (numba 0.61-0.68)
    X0, PV, tlim, sensor = plants
    n_steps, dt, nsub, dist, fall_angle, rec = sched
    codes, PAR, poff, ST0, soff, goff = progs
    X, Y, U, S, TA, PSI = out
    R = X0.shape[0]
    nsig = max(S.shape[2], 1)
    for r in prange(R):
        prog = Program(codes, PAR[r], poff, ST0[r].copy(), soff, goff, np.zeros(N_REG), np.zeros(nsig))
        plant = NominalPlant(PV[r], tlim, sensor)
        sch = Schedule(n_steps, dt, nsub, dist, fall_angle, rec)
        records = Records(X[r], Y[r], U[r], S[r], TA, PSI)
        status[r] = run_one(X0[r].copy(), plant, sch, prog, records, 0, n_steps + 1, STATUS_OK)


# ------------------------------------------------------------------------------- the rig loop
@inline_kernel
def _payload_derivative(x, u_cmd, d_arm, d_pen, pv, rv, out):  # pragma: no cover - compiled
    """The rates of the rig state with a payload: :func:`furutalab.plant.rig.accel_payload`, the joint effects,
    the actuator."""
    xa, xp = _effects(x[0], x[2], x[3], rv, rv[R_EXTRA] > 0.5)
    accel_payload(x, x[4] + d_arm + xa, d_pen + xp, pv, rv, out)
    out[4] = 0.0 if rv[R_MODE] == ACT_IDEAL else actuator_rate(x[4], u_cmd, x[2], actuator_tuple(rv))


@inline_kernel
def _rk4_payload(x, h, u_cmd, d_arm, d_pen, pv, rv, k1, k2, k3, k4, xt):  # pragma: no cover - compiled
    """RK4 of the rig state with a payload ``[theta, phi, theta', phi', tau_motor, psi, psi']``; returns
    cos(phi) at the step start."""
    _, c0 = sincos(x[1])  # as the other rig steps take it
    _payload_derivative(x, u_cmd, d_arm, d_pen, pv, rv, k1)
    for i in range(NX_RIG):
        xt[i] = x[i] + 0.5 * h * k1[i]
    _payload_derivative(xt, u_cmd, d_arm, d_pen, pv, rv, k2)
    for i in range(NX_RIG):
        xt[i] = x[i] + 0.5 * h * k2[i]
    _payload_derivative(xt, u_cmd, d_arm, d_pen, pv, rv, k3)
    for i in range(NX_RIG):
        xt[i] = x[i] + h * k3[i]
    _payload_derivative(xt, u_cmd, d_arm, d_pen, pv, rv, k4)
    for i in range(NX_RIG):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return c0


@kernel
def advance_rig(x, u_cmd, dist, k, dt, nsub, pv, rv, payload):  # pragma: no cover - compiled
    """One control period of the rig plant ``x = [theta, phi, theta', phi', tau_motor, psi, psi']`` with the
    amplifier command ``u_cmd`` held; returns ``(ok, c_min)`` as ``_period`` does. ``payload`` is
    :func:`payload_arg` of ``rv``."""
    b = np.empty((5, NX_RIG))
    return _advance_rig(x, u_cmd, dist, k, dt / nsub, nsub, pv, rv, b[0], b[1], b[2], b[3], b[4], payload)


def payload_arg(rv: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """The ``payload`` argument of the rig loops for the rig vector ``rv``: ``rv`` itself if the rig carries a
    payload, else None. numba prunes a branch on ``payload is None`` before it types anything, so a rig without
    a payload never compiles the payload's model (``plant.rig.accel_payload`` and its linear solve: 12 s of a
    first rig run); a run-time flag would compile it for every rig."""
    return rv if rv[R_PAY] > 0.5 else None


@scalar_kernel
def _effects(th, thd, phd, rv, extra):  # pragma: no cover - compiled
    """The real-rig joint torques (cable, stops, pendulum dry friction) if ``extra``, else zeros."""
    if extra:
        return joint_torques(th, thd, phd, rv)
    return 0.0, 0.0


@inline_kernel
def rk4_rig_step(th, ph, thd, phd, tau, h, u_cmd, d_arm, d_pen, P, F, A, rv, extra):  # pragma: no cover - compiled
    """One RK4 step of the rig without payload on scalars: Eq. (1) with friction, the real-rig effects and the
    motor torque state.

    The same stage structure as :func:`rk4_step`; returns the new state and ``cos(phi)`` at the step's start.
    ``F``: the friction tuple (:func:`furutalab.plant.model.friction_tuple`), ``A``: the actuator tuple
    (:func:`furutalab.plant.rig.actuator_tuple`), ``extra``: whether the real-rig joint effects of ``rv`` are on.
    A caller that passes a constant friction kind and ``extra = False`` gets a loop body without calls, which
    vectorises across runs (:mod:`furutalab.sim.soa_rig`).
    """
    r = _rk4_rig_stages(th, ph, thd, phd, tau, h, u_cmd, d_arm, d_pen, P, F, A, rv, extra, _trig_single)
    return r[0], r[1], r[2], r[3], r[4], r[5]


@inline_kernel
def rk4_rig_step_lanes(th, ph, thd, phd, tau, h, u_cmd, d_arm, d_pen, P, F, A, rv, extra):  # pragma: no cover
    """:func:`rk4_rig_step` for a loop over SIMD lanes, as :func:`rk4_step_lanes` for :func:`rk4_step`."""
    return _rk4_rig_stages(th, ph, thd, phd, tau, h, u_cmd, d_arm, d_pen, P, F, A, rv, extra, _trig_lanes)


@inline_kernel
def _rk4_rig_stages(th, ph, thd, phd, tau, h, u_cmd, d_arm, d_pen, P, F, A, rv, extra, trig):  # pragma: no cover
    """The one RK4 body of :func:`rk4_rig_step` and :func:`rk4_rig_step_lanes`, ``trig`` as in
    :func:`_rk4_viscous`."""
    ideal = A[0] == ACT_IDEAL
    hh = 0.5 * h
    s0, c0 = sincos(ph)
    xa, xp = _effects(th, thd, phd, rv, extra)
    a1, b1 = accel_friction(s0, c0, thd, phd, tau + d_arm + xa, d_pen + xp, P, F)
    e1 = 0.0 if ideal else actuator_rate(tau, u_cmd, thd, A)
    t2, p2, q2 = thd + hh * a1, phd + hh * b1, tau + hh * e1
    s, c, ok2 = trig(s0, c0, ph, ph + hh * phd)
    xa, xp = _effects(th + hh * thd, t2, p2, rv, extra)
    a2, b2 = accel_friction(s, c, t2, p2, q2 + d_arm + xa, d_pen + xp, P, F)
    e2 = 0.0 if ideal else actuator_rate(q2, u_cmd, t2, A)
    t3, p3, q3 = thd + hh * a2, phd + hh * b2, tau + hh * e2
    s, c, ok3 = trig(s0, c0, ph, ph + hh * p2)
    xa, xp = _effects(th + hh * t2, t3, p3, rv, extra)
    a3, b3 = accel_friction(s, c, t3, p3, q3 + d_arm + xa, d_pen + xp, P, F)
    e3 = 0.0 if ideal else actuator_rate(q3, u_cmd, t3, A)
    t4, p4, q4 = thd + h * a3, phd + h * b3, tau + h * e3
    s, c, ok4 = trig(s0, c0, ph, ph + h * p3)
    xa, xp = _effects(th + h * t3, t4, p4, rv, extra)
    a4, b4 = accel_friction(s, c, t4, p4, q4 + d_arm + xa, d_pen + xp, P, F)
    e4 = 0.0 if ideal else actuator_rate(q4, u_cmd, t4, A)
    h6 = h / 6.0
    return (
        th + h6 * (thd + 2.0 * t2 + 2.0 * t3 + t4),
        ph + h6 * (phd + 2.0 * p2 + 2.0 * p3 + p4),
        thd + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
        phd + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
        tau + h6 * (e1 + 2.0 * e2 + 2.0 * e3 + e4),
        c0,
        ok2 & ok3 & ok4,
    )


@kernel
def _advance_payload(x, u_cmd, dist, row, h, nsub, pv, rv, k1, k2, k3, k4, xt):  # pragma: no cover - compiled
    """:func:`_advance_rig`'s sub-steps for a rig with a payload (the state in ``x``); returns the sub-steps'
    minimum cos(phi). Out of line, and compiled only for a rig with a payload (:func:`payload_arg`)."""
    c_min = 1.0
    for j in range(nsub):
        c0 = _rk4_payload(x, h, u_cmd, dist[row + j, 0], dist[row + j, 1], pv, rv, k1, k2, k3, k4, xt)
        c_min = min(c_min, c0)
    return c_min


@inline_kernel
def _advance_rig(x, u_cmd, dist, k, h, nsub, pv, rv, k1, k2, k3, k4, xt, payload):  # pragma: no cover - compiled
    """:func:`advance_rig` with the stage buffers given. An ideal actuator without payload or Coulomb friction
    takes the nominal plant's :func:`rk4_step` (so that a rig with every effect off is the nominal simulator)."""
    if rv[R_MODE] == ACT_IDEAL:
        x[4] = u_cmd
    row = k * nsub
    c_min = 1.0
    if payload is not None:  # pruned at compile time for a rig without payload (payload_arg)
        c_min = _advance_payload(x, u_cmd, dist, row, h, nsub, pv, rv, k1, k2, k3, k4, xt)
    elif pv[P_FRIC_KIND] == FRIC_NONE and rv[R_MODE] == ACT_IDEAL and rv[R_EXTRA] < 0.5:
        P = params_tuple(pv)
        th, ph, thd, phd = x[0], x[1], x[2], x[3]
        for j in range(nsub):
            th, ph, thd, phd, c0 = rk4_step(th, ph, thd, phd, h, u_cmd + dist[row + j, 0], dist[row + j, 1], P)
            c_min = min(c_min, c0)
        x[0], x[1], x[2], x[3] = th, ph, thd, phd
    else:  # no payload: the state in registers
        P, F, A, extra = params_tuple(pv), friction_tuple(pv), actuator_tuple(rv), rv[R_EXTRA] > 0.5
        th, ph, thd, phd, tau = x[0], x[1], x[2], x[3], x[4]
        for j in range(nsub):
            th, ph, thd, phd, tau, c0 = rk4_rig_step(
                th, ph, thd, phd, tau, h, u_cmd, dist[row + j, 0], dist[row + j, 1], P, F, A, rv, extra
            )
            c_min = min(c_min, c0)
        x[0], x[1], x[2], x[3], x[4] = th, ph, thd, phd, tau
    for i in range(NX_RIG):
        if not np.isfinite(x[i]) or abs(x[i]) > DIVERGE_LIMIT:
            return False, c_min
    return True, c_min


@kernel
def rig_state(x0):  # pragma: no cover - compiled
    """The rig's integration state ``[theta, phi, theta', phi', tau_motor, psi, psi']`` for a start ``x0``
    (``[theta, phi, theta', phi']``, optionally followed by the payload's ``psi, psi'``)."""
    x = np.zeros(NX_RIG)
    for i in range(4):
        x[i] = x0[i]
    if x0.size >= 6:
        x[5] = x0[4]
        x[6] = x0[5]
    return x


@kernel
def run_rig_one(x, pending, rig, sched, prog, out, k_from, k_to, status, payload):  # pragma: no cover - compiled
    """One closed-loop run on the rig: sense (quantise, noise), control, DAC, delay, actuator + plant.

    Samples ``k_from .. k_to - 1``, as :func:`run_one`: ``x`` is the rig state (:func:`rig_state`) at ``k_from``;
    ``pending[0]`` the command on its way through a one-sample delay; both are advanced in place. ``rig`` is a
    :class:`RigPlant`, ``sched``, ``prog`` and ``out`` as for :func:`run_one`; records also the motor torque in
    ``out.TA`` and the slosh angle in ``out.PSI``. ``payload``: :func:`payload_arg` (an argument of its own, so
    that numba prunes the payload's model before typing when it is None).
    """
    pv, rv, run = rig
    n_steps, dt, nsub, dist, fall_angle, rec = sched
    codes, par, poff, st, soff, goff, reg, sig = prog
    X, Y, U, S, TA, PSI = out
    y = np.empty(2)
    nsig = S.shape[1]
    b = np.empty((5, NX_RIG))
    h = dt / nsub
    for k in range(k_from, k_to):
        sense(x, rv, run, k, y)
        c = controller_step(k * dt, y, codes, par, poff, st, soff, sig, goff, reg)
        q = dac(c, rv)
        if rv[R_DELAY] > 0.5:
            u_cmd = pending[0]
            pending[0] = q
        else:
            u_cmd = q
        if k % rec == 0:
            i = k // rec
            for j in range(4):
                X[i, j] = x[j]
            Y[i, 0] = y[0]
            Y[i, 1] = y[1]
            U[i] = u_cmd
            TA[i] = u_cmd if rv[R_MODE] == ACT_IDEAL else x[4]
            PSI[i] = x[5]
            for j in range(nsig):
                S[i, j] = sig[j]
        if status == STATUS_OK and fallen(x, pv, fall_angle):
            status = STATUS_FELL
        if k == n_steps:
            break
        ok, c_min = _advance_rig(x, u_cmd, dist, k, h, nsub, pv, rv, b[0], b[1], b[2], b[3], b[4], payload)
        if status == STATUS_OK and ok and fell_inside(c_min, fall_angle):
            status = STATUS_FELL
        if not ok:
            first = (k + rec) // rec
            fill_diverged(first, X, Y, U, S)
            TA[first:] = np.nan
            PSI[first:] = np.nan
            return STATUS_DIVERGED
    return status


@parallel_kernel
def run_rig_batch(rigs, sched, progs, out, status, payload):  # pragma: no cover - compiled
    """Many rig runs in parallel; run ``r`` draws its own noise, keyed by ``rigs.NK[r] = (seed, counter)``
    (:func:`furutalab.plant.rig.normal_pair`: counter-based, so independent of the order and the threads).
    ``rigs`` is a :class:`BatchRig`, ``progs`` a :class:`BatchProgram`, ``out`` the stacked :class:`Records`;
    ``payload``: :func:`payload_arg`."""
    X0, PV, rv, NK = rigs  # taken apart before the parallel loop and rebuilt in its body, as in run_batch
    n_steps, dt, nsub, dist, fall_angle, rec = sched
    codes, PAR, poff, ST0, soff, goff = progs
    X, Y, U, S, TA, PSI = out
    R = X0.shape[0]
    nsig = max(S.shape[2], 1)
    for r in prange(R):
        prog = Program(codes, PAR[r], poff, ST0[r].copy(), soff, goff, np.zeros(N_REG), np.zeros(nsig))
        rvr = rv.copy()
        rvr[R_SEED] = float(NK[r, 0])
        sch = Schedule(n_steps, dt, nsub, dist, fall_angle, rec)
        records = Records(X[r], Y[r], U[r], S[r], TA[r], PSI[r])
        status[r] = run_rig_one(
            rig_state(X0[r]), np.zeros(1), RigPlant(PV[r], rvr, NK[r, 1]), sch, prog, records, 0, n_steps + 1,
            STATUS_OK, payload,
        )  # fmt: skip
