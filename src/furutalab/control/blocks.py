"""The compiled blocks of built-in controllers and the function that runs them (numba, cached).

A controller program is a sequence of blocks; each has a parameter vector, a state vector, named signals and
access to a small register file shared by the blocks of one controller. :func:`controller_step` runs them in
order for one sample. The Python side (:mod:`furutalab.control.controllers`) builds the programs from designs.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from furutalab._jit import exact_inline_kernel, exact_kernel, inline_kernel
from furutalab.numerics.layout import Layout
from furutalab.numerics.trig import sincos_inline, tanh_inline
from furutalab.plant.layouts import PLANT
from furutalab.plant.model import P_BP, P_C, P_G, P_JARM, P_JPEN, P_L, P_M, P_R, PLANT_SIZE, terms

#: The register file shared by the blocks of one controller. ``u``: the torque command being built; ``t``: the
#: time; ``u_applied``: the final (software-saturated) command of the last sample; ``vel``: the arm-rate estimate
#: of the balance law (for friction compensation); ``d_hat``: the DOB's estimate; ``spare``: unused (kept, so the
#: offsets stay those of the C export); the swing-up supervisor's ``mode`` (0 swing-up, 1 balance), its torque
#: ``u_swing``, a one-sample request ``reseed`` to re-seed the balance law at the catch, and ``dob_off``, the DOB
#: suppression (1 = off, faded to 0 after the catch); last, ``y``: the working measurement the blocks read,
#: [theta, phi, theta_dot, phi_dot] for the pendulum (a front-end filter may overwrite it with filtered angles and
#: velocity estimates), or all p outputs of a general system (then ``y`` has p entries, see :func:`registers`).
REGISTERS = Layout(
    "register file",
    (("u", 1), ("t", 1), ("u_applied", 1), ("vel", 1), ("d_hat", 1), ("spare", 5), ("mode", 1), ("u_swing", 1),
     ("reseed", 1), ("dob_off", 1), ("y", 4)),
)  # fmt: skip
REG_U, REG_T, REG_UAPP, REG_VEL, REG_DHAT = REGISTERS.offsets("u", "t", "u_applied", "vel", "d_hat")
REG_MODE, REG_USW, REG_RESEED, REG_DOB_OFF = REGISTERS.offsets("mode", "u_swing", "reseed", "dob_off")
REG_Y0 = REGISTERS.offset("y")
#: size of the register file of a pendulum controller (four working-measurement slots)
N_REG = REGISTERS.size


def registers(n_measurements: int) -> Layout:
    """The register file of a controller that reads ``n_measurements`` outputs (at least four ``y`` slots).

    Parameters
    ----------
    n_measurements : int
        Number of measured outputs.

    Returns
    -------
    Layout
        :data:`REGISTERS` with ``y`` of ``max(4, n_measurements)`` entries.

    Examples
    --------
    >>> from furutalab.control.blocks import N_REG, registers
    >>> registers(2).size == N_REG, registers(6).field_size("y")
    (True, 6)
    """
    return Layout("register file", (*REGISTERS.fields[:-1], ("y", max(4, int(n_measurements)))))


def n_registers(n_measurements: int) -> int:
    """Size of the register file of a controller that reads ``n_measurements`` outputs.

    Parameters
    ----------
    n_measurements : int
        Number of measured outputs.

    Returns
    -------
    int
        ``registers(n_measurements).size``.
    """
    return registers(n_measurements).size


BLK_STATE_FB, BLK_SAT, BLK_OFSMC, BLK_DOB, BLK_FC, BLK_LPF, BLK_SWING, BLK_SELECT = 1, 2, 3, 4, 5, 6, 7, 8
BLK_TABLE, BLK_VEL_PI = 9, 10

# ------------------------------------------------------------------------------------------ layouts
# Each block's parameter vector is declared once here; the Python builders pack with `pack_*` and the kernels read
# through the same names and sizes.

#: OFSMC header (scalars), then the matrices of OFSMC_MATRICES, row-major, with the sizes of `ofsmc_sizes`
OFSMC_HEADER = ("m", "p", "nw", "ext", "dt", "rho0", "rho_k1", "delta", "zlim", "start", "zdelay", "vel")
OFSMC_HEAD = Layout.scalars("OFSMC header", OFSMC_HEADER)
OF_M, OF_P, OF_NW, OF_EXT, OF_DT, OF_RHO0, OF_RHOK1, OF_DELTA, OF_ZLIM, OF_START, OF_ZDELAY, OF_VEL = (
    OFSMC_HEAD.offsets(*OFSMC_HEADER)
)
OF_HEADER = OFSMC_HEAD.size
OFSMC_MATRICES = ("Ad", "B0", "B1", "W0", "Gw", "Gy", "Sw", "Sy", "P", "Linv", "Z0", "vw", "vy", "Wx")
#: (m, p, nw) of every built-in pendulum design, with the dynamic extension: one torque, the two encoder angles, a
#: compensator of order n - p = 2. The block runs these with the sizes as compile-time constants (docs/simulation.md,
#: "The compiled engine", controller blocks), any other design with the sizes read from its parameters.
OF_PENDULUM = (1, 2, 2)


@inline_kernel
def ofsmc_sizes(m, p, nw, pa):  # pragma: no cover - compiled
    """Sizes of the OFSMC matrices, in the order of :data:`OFSMC_MATRICES`.

    Parameters
    ----------
    m, p, nw : int
        Inputs, measured outputs, compensator order.
    pa : int
        Channels feeding the compensator: ``p + m`` with the dynamic extension, else ``p``.

    Returns
    -------
    tuple of int
        The number of entries of each matrix (row-major).

    Examples
    --------
    >>> from furutalab.control.blocks import ofsmc_sizes
    >>> ofsmc_sizes.py_func(1, 2, 2, 3)[:3]  # Ad (nw x nw), B0 and B1 (nw x pa)
    (4, 6, 6)
    """
    return (
        nw * nw,
        nw * pa,
        nw * pa,
        nw * pa,
        m * nw,
        m * pa,
        m * nw,
        m * pa,
        m * m,
        m * m,
        m * p,
        nw,
        pa,
        nw * (4 + m),
    )


#: swing-up block: the plant vector of the design model (furutalab.plant.model.plant_vector), then these
SWING_FIELDS = (
    "k_E",
    "a_max",
    "E_ref",
    "k_theta",
    "k_theta_dot",
    "eps",
    "catch_angle",
    "catch_energy",
    "fall_angle",
    "theta_clip",
    "fade_time",
    "dt",
    "torque_limit",
    "theta_rate",
    "kick",
    "theta_max",
    "a_brake",
    "k_v",
    "b_emf",
    "c_catch",
    "c_fall",
    "k_apex",
    "P",
)
#: entries of each swing-up field: scalars, then the catch region's 4 x 4 Lyapunov matrix P (row-major)
SWING_SIZES = (1,) * (len(SWING_FIELDS) - 1) + (16,)
#: the swing-up block's parameters: the design model's plant vector (:data:`furutalab.plant.layouts.PLANT`), then
#: :data:`SWING_FIELDS`
SWING = Layout("swing-up parameters", (("plant", PLANT), *zip(SWING_FIELDS, SWING_SIZES, strict=True)))
SW_KE, SW_AMAX, SW_EREF, SW_KTH, SW_KTHD, SW_EPS, SW_CANG, SW_CEN, SW_FANG, SW_CLIP, SW_FADE, SW_DT, SW_LIM, SW_RATE = (
    SWING.offsets(*SWING_FIELDS[:14])
)
SW_KICK, SW_THMAX, SW_ABRK, SW_KV, SW_BEMF, SW_CCATCH, SW_CFALL, SW_KAPEX, SW_P = SWING.offsets(*SWING_FIELDS[14:])
#: the swing-up block's state: mode, phi offset, fade time, theta offset, the energy target's apex correction, and
#: the sign of phi' last seen beyond the apex detector's dead band
SWING_STATE = 6
#: dead band of the apex detector on phi', in units of the energy law's eps [chosen: above the rate estimate's
#: quantisation noise on a 2048-count encoder]
APEX_BAND = 10.0


#: DOB: header, then the filter polynomials (in z^-1) of DOB_ARRAYS with the sizes of `dob_sizes`
DOB_HEADER = ("ny", "nu", "delay")
DOB_HEAD = Layout.scalars("DOB header", DOB_HEADER)
DOB_ARRAYS = ("b_theta", "b_phi", "a_y", "b_u", "a_u")
#: (ny, nu) of the built-in Q filter (third order, torque path of the fifth order), run with constant sizes
DOB_PENDULUM = (3, 5)


@inline_kernel
def dob_sizes(ny, nu):  # pragma: no cover - compiled
    """Sizes of :data:`DOB_ARRAYS`: the angle paths share one denominator of order ny, the torque path order nu.

    Parameters
    ----------
    ny, nu : int
        Orders of the angle paths' and the torque path's filters.

    Returns
    -------
    tuple of int
        ``(ny + 1, ny + 1, ny + 1, nu + 1, nu + 1)`` coefficients.
    """
    return (ny + 1, ny + 1, ny + 1, nu + 1, nu + 1)


#: sensor filter: per axis [angle_f, rate_f] = C z + D u, z+ = A z + B u; z_ss = (I - A)^-1 B; replace_angles
LPF_FIELDS = ("A", "B", "C", "D", "z_ss", "replace_angles")
LPF_SIZES = (4, 2, 4, 2, 2, 1)
LPF = Layout("sensor filter parameters", tuple(zip(LPF_FIELDS, LPF_SIZES, strict=True)))
LPF_A, LPF_B, LPF_C, LPF_D, LPF_ZSS, LPF_REPLACE = LPF.offsets(*LPF_FIELDS)

#: the blocks with a fixed number of parameters: the software torque limit [N m], the friction compensator's
#: ``T_c_hat`` [N m] and ramp width ``v_c`` [rad/s], the selector (one unused entry)
SAT = Layout.scalars("torque limit parameters", ("limit",))
FC = Layout.scalars("friction compensation parameters", ("T_c_hat", "v_c"))
SELECT = Layout.scalars("selector parameters", ("unused",))


def ofsmc_layout(m: int, p: int, nw: int, ext: bool) -> Layout:
    """The OFSMC block's parameters for a design of ``m`` inputs, ``p`` outputs and compensator order ``nw``.

    Parameters
    ----------
    m, p, nw : int
        Inputs, measured outputs, compensator order.
    ext : bool
        Whether the design has the dynamic extension (then ``pa = p + m`` channels feed the compensator).

    Returns
    -------
    Layout
        ``header`` (:data:`OFSMC_HEAD`), then :data:`OFSMC_MATRICES` with the sizes of :func:`ofsmc_sizes`, the
        offsets the block's kernel computes.

    Examples
    --------
    >>> from furutalab.control.blocks import OF_HEADER, ofsmc_layout
    >>> lay = ofsmc_layout(1, 2, 2, True)
    >>> lay.offset("Ad") == OF_HEADER, lay.field_size("B0")  # nw x (p + m)
    (True, 6)
    """
    pa = p + m if ext else p
    sizes = ofsmc_sizes.py_func(m, p, nw, pa)
    return Layout("OFSMC parameters", (("header", OFSMC_HEAD), *zip(OFSMC_MATRICES, sizes, strict=True)))


def dob_layout(ny: int, nu: int) -> Layout:
    """The DOB block's parameters for Q filters of order ``ny`` (angle paths) and ``nu`` (torque path).

    Parameters
    ----------
    ny, nu : int
        The filters' orders.

    Returns
    -------
    Layout
        ``header`` (:data:`DOB_HEADER`), then :data:`DOB_ARRAYS` with the sizes of :func:`dob_sizes`.

    Examples
    --------
    >>> from furutalab.control.blocks import dob_layout
    >>> dob_layout(3, 5).size  # 3 header entries, 3 x 4 angle-path and 2 x 6 torque-path coefficients
    27
    """
    sizes = dob_sizes.py_func(int(ny), int(nu))
    return Layout("DOB parameters", (("header", DOB_HEAD), *zip(DOB_ARRAYS, sizes, strict=True)))


def state_fb_layout(ny: int) -> Layout:
    """The state-feedback block's parameters: ``ny``, the gain ``K``, the reference ``y_ref`` and ``k_prev``.

    Parameters
    ----------
    ny : int
        Number of fed-back measurements.

    Returns
    -------
    Layout
        ``(("ny", 1), ("K", ny), ("y_ref", ny), ("k_prev", 1))``.

    Examples
    --------
    >>> from furutalab.control.blocks import state_fb_layout
    >>> state_fb_layout(4).offsets("K", "y_ref", "k_prev")
    (1, 5, 9)
    """
    return Layout("state feedback parameters", (("ny", 1), ("K", ny), ("y_ref", ny), ("k_prev", 1)))


def table_layout(n: int) -> Layout:
    """The torque table's parameters: its length ``n``, then the ``n`` torques [N m].

    Parameters
    ----------
    n : int
        Number of entries.

    Returns
    -------
    Layout
        ``(("n", 1), ("u", n))``.
    """
    return Layout("torque table parameters", (("n", 1), ("u", n)))


def vel_pi_layout(n_levels: int) -> Layout:
    """The velocity PI loop's parameters: ``k_p``, ``T_i`` [s], ``dt`` [s], ``hold`` [s], ``n_levels``, the levels.

    Parameters
    ----------
    n_levels : int
        Number of set points of the staircase.

    Returns
    -------
    Layout
        The scalars, then ``("levels", n_levels)`` [rad/s].
    """
    head = tuple((n, 1) for n in ("k_p", "T_i", "dt", "hold", "n_levels"))
    return Layout("velocity PI parameters", (*head, ("levels", n_levels)))


#: the built-in full-state LQ (four states): where the state-feedback block and the engine's LQ loop
#: (``furutalab.sim.engine.lq_chain``) read the gain, the reference and the delay gain
SFB4 = state_fb_layout(4)
SFB_K, SFB_REF, SFB_KPREV = SFB4.offsets("K", "y_ref", "k_prev")


def pack(names: tuple[str, ...], values: dict[str, Any], sizes: tuple[int, ...] | None = None) -> NDArray[np.float64]:
    """Concatenate ``values`` in the declared order of ``names``; with ``sizes``, check every entry's size.

    Parameters
    ----------
    names : tuple of str
        The fields, in order.
    values : dict
        A value per field.
    sizes : tuple of int, optional
        Each field's number of entries; without it any size is taken.

    Returns
    -------
    ndarray
        The values, flattened and concatenated.

    Raises
    ------
    DimensionError
        If a field is missing or unexpected, or has the wrong size.
    """
    if sizes is None:
        sizes = tuple(np.asarray(values[n]).size if n in values else 1 for n in names)
    return Layout("block parameters", tuple(zip(names, sizes, strict=True))).pack(values)


def pack_ofsmc(header: dict[str, float], matrices: dict[str, Any]) -> NDArray[np.float64]:
    """The OFSMC parameter vector: :data:`OFSMC_HEADER` then :data:`OFSMC_MATRICES` (:func:`ofsmc_layout`).

    Parameters
    ----------
    header : dict of str to float
        The fields of :data:`OFSMC_HEADER`.
    matrices : dict of str to array_like
        The matrices of :data:`OFSMC_MATRICES`, of the sizes of :func:`ofsmc_sizes`.

    Returns
    -------
    ndarray
        The block's parameters.

    Raises
    ------
    DimensionError
        If a field is missing or unexpected, or a matrix has the wrong size.
    """
    lay = ofsmc_layout(int(header["m"]), int(header["p"]), int(header["nw"]), header["ext"] > 0.5)
    return lay.pack({"header": OFSMC_HEAD.pack(header), **matrices})


def pack_dob(header: dict[str, float], arrays: dict[str, Any]) -> NDArray[np.float64]:
    """The DOB parameter vector: :data:`DOB_HEADER` then :data:`DOB_ARRAYS` (:func:`dob_layout`).

    Parameters
    ----------
    header : dict of str to float
        ``ny``, ``nu`` (the filters' orders) and ``delay`` (0 or 1 sample).
    arrays : dict of str to array_like
        The filter polynomials of :data:`DOB_ARRAYS`.

    Returns
    -------
    ndarray
        The block's parameters.

    Raises
    ------
    DimensionError
        If a field is missing or unexpected, or an array has the wrong size.
    """
    lay = dob_layout(int(header["ny"]), int(header["nu"]))
    return lay.pack({"header": DOB_HEAD.pack(header), **arrays})


def pack_swing(plant: NDArray[np.float64], fields: dict[str, float]) -> NDArray[np.float64]:
    """The swing-up parameter vector (:data:`SWING`): the design model's plant vector, then :data:`SWING_FIELDS`.

    Parameters
    ----------
    plant : ndarray, shape (PLANT_SIZE,)
        The design model's plant vector (:func:`furutalab.plant.model.plant_vector`).
    fields : dict
        The fields of :data:`SWING_FIELDS` (``P``: the catch region's 4 x 4 matrix).

    Returns
    -------
    ndarray
        The block's parameters (``SWING.size`` entries).

    Raises
    ------
    DimensionError
        If the plant vector or a field has the wrong size, or a field is missing or unexpected.
    """
    return SWING.pack({"plant": plant, **fields})


# --------------------------------------------------------------------------------------------- blocks
@exact_kernel
def _blk_state_fb(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """``u += -K (y - y_ref) - k_prev u_prev``; par = [ny, K(ny), y_ref(ny), k_prev]; state = [u_prev].

    ``u_prev`` is this block's own previous output (the outer-loop command), the extra state of a
    delay-augmented design; ``k_prev = 0`` without delay. Signal: u_fb.
    """
    ny = int(par[p0])
    if reg[REG_RESEED] > 0.5:
        st[s0] = reg[REG_UAPP]  # bumpless hand-over: the delayed command is the torque now on its way
    acc = -par[p0 + SFB_K + 2 * ny] * st[s0]
    for i in range(ny):
        acc -= par[p0 + SFB_K + i] * (y[REG_Y0 + i] - par[p0 + SFB_K + ny + i])
    st[s0] = acc
    sig[g0] = acc
    reg[REG_U] += acc
    if ny >= 3:
        reg[REG_VEL] = y[REG_Y0 + 2]


@exact_kernel
def _blk_sat(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """Software torque limit: ``u = clip(u, -lim, lim)``; par = [lim]; signal: u_sat."""
    lim = par[p0]
    u = min(max(reg[REG_U], -lim), lim)
    reg[REG_U] = u
    reg[REG_UAPP] = u
    sig[g0] = u


@inline_kernel
def _of_offsets(par, p0, m, p, nw, ext):  # pragma: no cover - compiled
    """Start of each matrix of :data:`OFSMC_MATRICES` in ``par`` (from :func:`ofsmc_sizes`)."""
    pa = p + m if ext else p
    sz = ofsmc_sizes(m, p, nw, pa)
    o0 = p0 + OF_HEADER
    o1 = o0 + sz[0]
    o2 = o1 + sz[1]
    o3 = o2 + sz[2]
    o4 = o3 + sz[3]
    o5 = o4 + sz[4]
    o6 = o5 + sz[5]
    o7 = o6 + sz[6]
    o8 = o7 + sz[7]
    o9 = o8 + sz[8]
    o10 = o9 + sz[9]
    o11 = o10 + sz[10]
    o12 = o11 + sz[11]
    o13 = o12 + sz[12]
    return (o0, o1, o2, o3, o4, o5, o6, o7, o8, o9, o10, o11, o12, o13)


@exact_kernel
def _of_matvec(par, o, cols, v, v0, i):  # pragma: no cover - compiled
    """Row ``i`` of the row-major matrix with ``cols`` columns at ``par[o:]`` times ``v[v0:v0 + cols]``.

    Vectors are passed as (array, offset), never as slices: a slice costs a reference count per sample. A strict
    kernel, compiled once and inlined by LLVM (where the sizes are constants it then unrolls the loop), not by
    numba: its thirteen IR copies were most of the block's compilation. Strict like the blocks, so the bits do not
    depend on whether LLVM inlines it.
    """
    acc = 0.0
    for j in range(cols):
        acc += par[o + i * cols + j] * v[v0 + j]
    return acc


@inline_kernel
def _of_reseed(par, p0, o, st, s_w, s_yp, s_z, s_zp, s_flag, m, p, nw, pa, zlim, y, reg):  # pragma: no cover
    """Hand-over from swing-up: zeta = the torque now commanded, w from the front end's state estimate."""
    o_wx = o[13]
    for j in range(m):
        st[s_z + j] = min(max(reg[REG_UAPP], -zlim), zlim)
        st[s_zp + j] = st[s_z + j]
    for i in range(nw):
        acc = par[o_wx + i * (4 + m) + 4] * st[s_z]
        for j in range(4):
            acc += par[o_wx + i * (4 + m) + j] * y[REG_Y0 + j]
        st[s_w + i] = acc
    for i in range(p):
        st[s_yp + i] = y[REG_Y0 + i]
    for i in range(m):
        st[s_yp + p + i] = st[s_z + i]
    st[s_flag] = 2.0  # seeded: skip the warm start and this sample's compensator update


@inline_kernel
def _of_start_zeta(par, p0, o, st, s_z, s_zp, m, p, zlim, y):  # pragma: no cover - compiled
    """First sample with extension: zeta_0 = 0, or the value that puts s(0) = 0."""
    for j in range(m):
        z = _of_matvec(par, o[10], p, y, REG_Y0, j) if par[p0 + OF_START] > 0.5 else 0.0
        st[s_z + j] = min(max(z, -zlim), zlim)
        st[s_zp + j] = 0.0


@inline_kernel
def _of_advance(par, o, st, s_w, s_yp, nw, pa, s_ya, s_wn):  # pragma: no cover - compiled
    """w_k = Ad w_k-1 + B0 y_k-1 + B1 y_k (first-order hold on the measured channels)."""
    for i in range(nw):
        acc = _of_matvec(par, o[0], nw, st, s_w, i) + _of_matvec(par, o[1], pa, st, s_yp, i)
        st[s_wn + i] = acc + _of_matvec(par, o[2], pa, st, s_ya, i)
    for i in range(nw):
        st[s_w + i] = st[s_wn + i]


@exact_kernel
def _blk_ofsmc(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """Compensator-based OFSMC in measured coordinates (docs/ofsmc.md, sections 3 and 5).

    Per sample: read y_k; advance the compensator w from t_k-1 to t_k (first-order hold on measured
    channels, zero-order hold on the integrator channel); compute v = u_L + u_n; with dynamic extension
    output the held torque zeta_k and set zeta_k+1 = sat(zeta_k + dt v). Signals: s, zeta, u_L, u_n
    (m each), and u (m) for m > 1. State: [w (nw), y_prev (pa), zeta (m), started (1), zeta_prev (m)], then
    scratch space [y_a (pa), w_new (nw), s (m), u_L (m), P s (m)] so that no array is allocated per sample.
    """
    m = int(par[p0 + OF_M])
    p = int(par[p0 + OF_P])
    nw = int(par[p0 + OF_NW])
    ext = par[p0 + OF_EXT] > 0.5
    if ext and m == OF_PENDULUM[0] and p == OF_PENDULUM[1] and nw == OF_PENDULUM[2]:
        _of_pendulum(par, p0, st, s0, sig, g0, y, reg)
    else:
        _of_general(par, p0, st, s0, sig, g0, y, reg, m, p, nw, ext)


@exact_kernel
def _of_pendulum(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """:func:`_of_sample` with the sizes of :data:`OF_PENDULUM` as constants. The two bodies are kernels of their
    own: inlined side by side into one block, numba's IR inlining (which copies each callee with the whole scope of
    its caller) took 31 s instead of 7 s to compile them."""
    _of_sample(par, p0, st, s0, sig, g0, y, reg, OF_PENDULUM[0], OF_PENDULUM[1], OF_PENDULUM[2], True)


@exact_kernel
def _of_general(par, p0, st, s0, sig, g0, y, reg, m, p, nw, ext):  # pragma: no cover - compiled
    """:func:`_of_sample` with the sizes as read from the parameters (any design other than the built-in)."""
    _of_sample(par, p0, st, s0, sig, g0, y, reg, m, p, nw, ext)


@inline_kernel
def _of_sample(par, p0, st, s0, sig, g0, y, reg, m, p, nw, ext):  # pragma: no cover - compiled
    """:func:`_blk_ofsmc` for the sizes ``m, p, nw`` and extension ``ext``. Inlined with constant sizes, its
    loops (two or three terms each) unroll: the built-in design then runs in about a third of the time (45 ns
    instead of 120 ns per sample, measured on a 2-vCPU AMD EPYC)."""
    zlim = par[p0 + OF_ZLIM]
    zdelay = par[p0 + OF_ZDELAY] > 0.5
    pa = p + m if ext else p
    o = _of_offsets(par, p0, m, p, nw, ext)
    s_w = s0
    s_yp = s_w + nw
    s_z = s_yp + pa
    s_flag = s_z + m
    s_zp = s_flag + 1
    scr = s_zp + m  # scratch: y_a (pa), w_new (nw), s (m), u_L (m), P s (m)
    s_ya, s_wn = scr, scr + pa
    for i in range(p):
        st[s_ya + i] = y[REG_Y0 + i]
    if reg[REG_RESEED] > 0.5 and ext:
        _of_reseed(par, p0, o, st, s_w, s_yp, s_z, s_zp, s_flag, m, p, nw, pa, zlim, y, reg)
    if st[s_flag] < 0.5 and ext:
        _of_start_zeta(par, p0, o, st, s_z, s_zp, m, p, zlim, y)
    for i in range(m if ext else 0):
        st[s_ya + p + i] = st[s_zp + i] if zdelay else st[s_z + i]
    if st[s_flag] > 1.5:
        st[s_flag] = 1.0
    elif st[s_flag] < 0.5:  # warm start: w_0 = W0 y_a,0 (the state guess pinv(C) y at rest)
        for i in range(nw):
            st[s_w + i] = _of_matvec(par, o[3], pa, st, s_ya, i)
        st[s_flag] = 1.0
    else:
        _of_advance(par, o, st, s_w, s_yp, nw, pa, s_ya, s_wn)
    for j in range(pa):
        st[s_yp + j] = st[s_ya + j]
    _of_law(par, p0, o, st, s_w, s_z, s_zp, scr, m, nw, pa, ext, zlim, sig, g0, reg)


@inline_kernel
def _of_law(par, p0, o, st, s_w, s_z, s_zp, scr, m, nw, pa, ext, zlim, sig, g0, reg):  # pragma: no cover
    """Sliding variable s, linear part u_L, unit vector u_n; the extension's integrator; the signals."""
    s_ya = scr
    s_sv = scr + pa + nw
    s_ul = s_sv + m
    s_ps = s_ul + m
    nuL = 0.0
    for i in range(m):
        st[s_sv + i] = _of_matvec(par, o[6], nw, st, s_w, i) + _of_matvec(par, o[7], pa, st, s_ya, i)
        st[s_ul + i] = _of_matvec(par, o[4], nw, st, s_w, i) + _of_matvec(par, o[5], pa, st, s_ya, i)
        nuL += st[s_ul + i] * st[s_ul + i]
    nps = 0.0
    for i in range(m):
        st[s_ps + i] = _of_matvec(par, o[8], m, st, s_sv, i)
        nps += st[s_ps + i] * st[s_ps + i]
    nps = np.sqrt(nps)
    if par[p0 + OF_VEL] > 0.5:
        reg[REG_VEL] = _of_matvec(par, o[11], nw, st, s_w, 0) + _of_matvec(par, o[12], pa, st, s_ya, 0)
    rho = par[p0 + OF_RHO0] + par[p0 + OF_RHOK1] * np.sqrt(nuL)
    den = nps + par[p0 + OF_DELTA]
    dt = par[p0 + OF_DT]
    for i in range(m):
        un = 0.0
        if den > 0.0 and rho > 0.0:
            un = -_of_matvec(par, o[9], m, st, s_ps, i) * rho / den
        v = st[s_ul + i] + un
        sig[g0 + i] = st[s_sv + i]
        sig[g0 + 2 * m + i] = st[s_ul + i]
        sig[g0 + 3 * m + i] = un
        if ext:
            out = st[s_z + i]
            sig[g0 + m + i] = out
            st[s_zp + i] = out
            st[s_z + i] = min(max(out + dt * v, -zlim), zlim)
        else:
            out = v
            sig[g0 + m + i] = 0.0
        if i == 0:
            reg[REG_U] += out
        if m > 1:
            # every channel of a multi-input design is limited here (channel 0 also by the limit block)
            sig[g0 + 4 * m + i] = min(max(out, -zlim), zlim)


@exact_kernel
def _blk_dob(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """Disturbance observer (dob.py): d_hat = Q P_n^-1 [theta, phi] - Q u_app; u -= gain * d_hat.

    par = [ny, nu, delay, b_theta (ny+1), b_phi (ny+1), a_y (ny+1), b_u (nu+1), a_u (nu+1)]
    state = [z_y (ny), z_u (nu), started, u_mem, gain]; signal: d_hat.
    The torque path is fed the torque on the plant during the last period (the final command of the
    previous sample, or of the one before with a one-sample delay), then read: it is strictly proper.
    """
    ny = int(par[p0])
    nu = int(par[p0 + 1])
    if ny == DOB_PENDULUM[0] and nu == DOB_PENDULUM[1]:
        _dob_sample(par, p0, st, s0, sig, g0, y, reg, DOB_PENDULUM[0], DOB_PENDULUM[1])
    else:
        _dob_sample(par, p0, st, s0, sig, g0, y, reg, ny, nu)


@inline_kernel
def _dob_sample(par, p0, st, s0, sig, g0, y, reg, ny, nu):  # pragma: no cover - compiled
    """:func:`_blk_dob` for filter orders ``ny, nu`` (constants for the built-in filter, as in :func:`_of_sample`)."""
    delay = int(par[p0 + 2])
    sz = dob_sizes(ny, nu)
    o_bt = p0 + len(DOB_HEADER)
    o_bp = o_bt + sz[0]
    o_ay = o_bp + sz[1]
    o_bu = o_ay + sz[2]
    o_au = o_bu + sz[3]
    zy = s0  # the angle paths' filter state st[zy : zy + ny], then the torque path's st[zu : zu + nu]
    zu = s0 + ny
    i_flag = s0 + ny + nu
    i_mem = i_flag + 1
    i_gain = i_mem + 1
    th = y[REG_Y0 + 0]
    ph = y[REG_Y0 + 1]
    if st[i_flag] < 0.5:
        # angle paths at their DC steady state for the first measurement (their DC gain is 0)
        sb = 0.0
        sa = 0.0
        for j in range(ny + 1):
            sb += par[o_bt + j] * th + par[o_bp + j] * ph
            sa += par[o_ay + j]
        yss = sb / sa
        for i in range(ny):
            acc = 0.0
            for j in range(i + 1, ny + 1):
                acc += par[o_bt + j] * th + par[o_bp + j] * ph - par[o_ay + j] * yss
            st[zy + i] = acc
        for i in range(nu):
            st[zu + i] = 0.0
        st[i_flag] = 1.0
        st[i_mem] = 0.0
    else:
        u_prev = reg[REG_UAPP]
        u_plant = st[i_mem] if delay == 1 else u_prev
        st[i_mem] = u_prev
        # feed the torque of the last period into the torque path (output discarded: it was due then)
        xk = u_plant
        yk = par[o_bu] * xk + st[zu + 0]
        for i in range(nu - 1):
            st[zu + i] = par[o_bu + i + 1] * xk - par[o_au + i + 1] * yk + st[zu + i + 1]
        st[zu + nu - 1] = par[o_bu + nu] * xk - par[o_au + nu] * yk
    qu = st[zu + 0]
    # angle paths (common denominator), fed with y_k
    yy = par[o_bt] * th + par[o_bp] * ph + st[zy + 0]
    for i in range(ny - 1):
        st[zy + i] = par[o_bt + i + 1] * th + par[o_bp + i + 1] * ph - par[o_ay + i + 1] * yy + st[zy + i + 1]
    st[zy + ny - 1] = par[o_bt + ny] * th + par[o_bp + ny] * ph - par[o_ay + ny] * yy
    dh = yy - qu
    sig[g0] = dh
    reg[REG_DHAT] = dh
    reg[REG_U] -= st[i_gain] * (1.0 - reg[REG_DOB_OFF]) * dh


@exact_kernel
def _blk_fc(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """Coulomb friction compensation ``u += T_c_hat sat(v_hat / v_c)`` (docs/dob.md); par = [T_c_hat, v_c]."""
    r = reg[REG_VEL] / par[p0 + 1]
    r = min(max(r, -1.0), 1.0)
    u = par[p0] * r
    sig[g0] = u
    reg[REG_U] += u


@exact_kernel
def _blk_lpf(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """The paper's sensor filter as a discrete state-variable filter on both angles (Section 4).

    Per axis ``[angle_f, rate_f] = C z + D u``, ``z+ = A z + B u`` (Tustin of ``x1' = x2``,
    ``x2' = wn^2 (u - x1) - 2 zeta wn x2``); started at the DC steady state of the first measurement.
    par = [A (4), B (2), C (4), D (2), (I - A)^-1 B (2), replace_angles]; state = [z_theta, z_phi, started].
    Writes the rate estimates into the working measurement [.., .., theta_dot_f, phi_dot_f] (and the arm rate
    into REG_VEL), and with replace_angles also the filtered angles. Signals: filtered angles and rates.
    """
    o_a = p0 + LPF_A
    o_b = p0 + LPF_B
    o_c = p0 + LPF_C
    o_d = p0 + LPF_D
    o_ss = p0 + LPF_ZSS
    if st[s0 + 4] < 0.5:
        for ax in range(2):
            st[s0 + 2 * ax] = par[o_ss] * y[REG_Y0 + ax]
            st[s0 + 2 * ax + 1] = par[o_ss + 1] * y[REG_Y0 + ax]
        st[s0 + 4] = 1.0
    for ax in range(2):
        u = y[REG_Y0 + ax]
        z0 = st[s0 + 2 * ax]
        z1 = st[s0 + 2 * ax + 1]
        yf = par[o_c] * z0 + par[o_c + 1] * z1 + par[o_d] * u
        vf = par[o_c + 2] * z0 + par[o_c + 3] * z1 + par[o_d + 1] * u
        st[s0 + 2 * ax] = par[o_a] * z0 + par[o_a + 1] * z1 + par[o_b] * u
        st[s0 + 2 * ax + 1] = par[o_a + 2] * z0 + par[o_a + 3] * z1 + par[o_b + 1] * u
        if par[p0 + LPF_REPLACE] > 0.5:
            y[REG_Y0 + ax] = yf
        y[REG_Y0 + 2 + ax] = vf
        sig[g0 + ax] = yf
        sig[g0 + 2 + ax] = vf
    reg[REG_VEL] = y[REG_Y0 + 2]


@inline_kernel
def _sw_level(par, p0, th, ph, thd, phd):  # pragma: no cover - compiled
    """``V = x^T P x`` of the catch region at ``x = [theta, phi, theta', phi']`` (docs/swingup.md)."""
    o = p0 + SW_P
    x = (th, ph, thd, phd)
    v = 0.0
    for i in range(4):
        for j in range(4):
            v += par[o + 4 * i + j] * x[i] * x[j]
    return v


@inline_kernel
def _sw_accel(par, p0, E, E_ref, th, thd, phd, cp):  # pragma: no cover - compiled
    """The commanded arm acceleration: the energy law with its start bias, the arm PD, then the arm-range
    barrier ``a_lo <= a <= a_hi`` with ``a_hi = k_v (sqrt(2 a_brake (theta_max - theta)) - theta')`` (and its
    mirror), so the arm can always brake before ``+-theta_max``."""
    eps = par[p0 + SW_EPS]
    a = par[p0 + SW_KE] * (E - E_ref) * tanh_inline((phd * cp + par[p0 + SW_KICK] * eps) / eps)
    a = min(max(a, -par[p0 + SW_AMAX]), par[p0 + SW_AMAX]) - par[p0 + SW_KTH] * th - par[p0 + SW_KTHD] * thd
    v_lo, v_hi = _sw_brake(par, p0, th)
    kv = par[p0 + SW_KV]
    return min(max(a, kv * (v_lo - thd)), kv * (v_hi - thd))


@inline_kernel
def _sw_brake(par, p0, th):  # pragma: no cover - compiled
    """The braking curve: the arm rates ``(v_lo, v_hi)`` from which the arm still stops before ``-+theta_max``
    with deceleration ``a_brake``."""
    thmax, abrk = par[p0 + SW_THMAX], par[p0 + SW_ABRK]
    return -np.sqrt(2.0 * abrk * max(thmax + th, 0.0)), np.sqrt(2.0 * abrk * max(thmax - th, 0.0))


@inline_kernel
def _sw_apex(par, p0, st, s0, phd, cp, mgl, mode):  # pragma: no cover - compiled
    """Energy target correction at each apex in the upper half-plane during swing-up: the pendulum is at rest
    there, so ``mgl (1 - cos phi)`` is its true energy shortfall whatever the model error in ``G``; the target
    rises by ``k_apex`` times it (capped at ``m g l``). An apex is a sign change of phi' beyond +-APEX_BAND eps."""
    band = APEX_BAND * par[p0 + SW_EPS]
    sgn = 1.0 if phd > band else (-1.0 if phd < -band else 0.0)
    if sgn != 0.0:
        if mode < 0.5 and cp > 0.0 and sgn * st[s0 + 5] < 0.0:
            st[s0 + 4] = min(st[s0 + 4] + par[p0 + SW_KAPEX] * mgl * (1.0 - cp), mgl)
        st[s0 + 5] = sgn


@exact_kernel
def _blk_swing(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """Energy swing-up (Astrom & Furuta 2000) and the catch / fall-back supervisor (docs/swingup.md).

    Reads [theta, phi (unwrapped), theta', phi'] from the working measurement. Computes the arm acceleration of
    :func:`_sw_accel` (energy law, arm PD, arm-range barrier), realised by collocated partial feedback
    linearisation of Eq. (1) (the plant's own kernel on the design model); the command adds the back-EMF
    compensation ``b_emf theta'`` of a voltage-driven motor and is saturated at the actuator's limit. Catches
    when the balance law's Lyapunov level ``V(x) = x^T P x`` (at the wrapped phi and the arm error clipped to
    +-theta_clip) is below c_catch, |wrap(phi)| < catch_angle, |E| / (2 m g l) < catch_energy and the arm's rate
    is inside the barrier's braking curve (else the catch would fall back at once, every other sample); falls back
    when V > c_fall or |wrap(phi)| > fall_angle, or when the arm's rate leaves the barrier's braking curve (the
    arm would pass its range: the swing-up's barrier then brakes it). In balance mode it rewrites the working
    phi to its wrapped value for the balance law behind it and shifts theta by an offset that holds the arm error within
    +-theta_clip at the catch and then returns to zero at theta_rate (so the balance law sees a continuous,
    consistent arm angle); it requests a re-seed at the catch and fades the DOB in. Signals: mode, energy,
    u_swing. The energy target is corrected at each apex (:func:`_sw_apex`). par = [the design model's plant
    vector, SWING_FIELDS]; state = [mode, phi_offset, fade_t, theta_offset, E_bias, phd_sign] (SWING_STATE).
    """
    pv = par[p0 : p0 + PLANT_SIZE]
    th, ph, thd, phd = y[REG_Y0 + 0], y[REG_Y0 + 1], y[REG_Y0 + 2], y[REG_Y0 + 3]
    sp, cp = sincos_inline(ph)  # the C export computes the same bits (numerics.trig)
    M11, M12, M22, r1, r2 = terms(sp, cp, thd, phd, 0.0, 0.0, pv[P_JARM], pv[P_JPEN], pv[P_M], pv[P_R], pv[P_L],
                                  pv[P_C], pv[P_G], pv[P_BP])  # fmt: skip
    mgl = pv[P_M] * pv[P_G] * pv[P_L]
    E = 0.5 * M22 * phd * phd + mgl * (cp - 1.0)
    a = _sw_accel(par, p0, E, par[p0 + SW_EREF] + st[s0 + 4], th, thd, phd, cp)
    phdd = (r2 - M12 * a) / M22  # the pendulum row of Eq. (1) with theta'' = a
    lim = par[p0 + SW_LIM]
    tau = min(max(M11 * a + M12 * phdd - r1 + par[p0 + SW_BEMF] * thd, -lim), lim)  # the arm row gives the torque
    wrapped = ph - 2.0 * np.pi * np.floor((ph + np.pi) / (2.0 * np.pi))
    reg[REG_RESEED] = 0.0
    mode = st[s0]
    clip = par[p0 + SW_CLIP]
    v_lo, v_hi = _sw_brake(par, p0, th)
    if mode < 0.5:
        the = min(max(th, -clip), clip)
        v = _sw_level(par, p0, the, wrapped, thd, phd)
        near = abs(wrapped) < par[p0 + SW_CANG] and abs(E) / (2.0 * mgl) < par[p0 + SW_CEN]
        if near and v < par[p0 + SW_CCATCH] and v_lo <= thd <= v_hi:  # not while the barrier must brake the arm
            mode = 1.0
            st[s0 + 1] = ph - wrapped
            st[s0 + 2] = 0.0
            st[s0 + 3] = th - the
            reg[REG_RESEED] = 1.0
    else:
        the = min(max(th - st[s0 + 3], -clip), clip)
        v = _sw_level(par, p0, the, wrapped, thd, phd)
        if abs(wrapped) > par[p0 + SW_FANG] or v > par[p0 + SW_CFALL] or thd > v_hi or thd < v_lo:
            mode = 0.0  # knocked over, or the arm would pass its range: the swing-up's barrier brakes it
    _sw_apex(par, p0, st, s0, phd, cp, mgl, mode)
    st[s0] = mode
    reg[REG_MODE] = mode
    reg[REG_USW] = tau
    if mode > 0.5:
        dt, fade = par[p0 + SW_DT], par[p0 + SW_FADE]
        st[s0 + 2] += dt
        reg[REG_DOB_OFF] = max(0.0, 1.0 - st[s0 + 2] / fade) if fade > 0.0 else 0.0
        y[REG_Y0 + 1] = ph - st[s0 + 1]
        off = st[s0 + 3]
        step = par[p0 + SW_RATE] * dt
        off = off - step if off > step else (off + step if off < -step else 0.0)
        st[s0 + 3] = off
        y[REG_Y0 + 0] = th - off
    else:
        reg[REG_DOB_OFF] = 1.0
    sig[g0] = mode
    sig[g0 + 1] = E
    sig[g0 + 2] = tau


@exact_kernel
def _blk_table(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """Play back a torque table, one entry per sample (an excitation); par = [n, u_0 .. u_n-1]; state = [k]."""
    n = int(par[p0])
    k = int(st[s0])
    u = par[p0 + 1 + min(k, n - 1)]
    st[s0] = k + 1
    sig[g0] = u
    reg[REG_U] += u


@exact_kernel
def _blk_vel_pi(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """PI loop on the arm-rate estimate y[REG_Y0 + 2] through a staircase of set points (friction identification).

    par = [k_p, T_i, dt, hold, n_levels, levels...]; state = [integral, k]. Signals: v_ref, v_hat.
    """
    kp, ti, dt, hold = par[p0], par[p0 + 1], par[p0 + 2], par[p0 + 3]
    nl = int(par[p0 + 4])
    k = st[s0 + 1]
    j = min(int(k * dt / hold + 1e-9), nl - 1)
    v_ref = par[p0 + 5 + j]
    e = v_ref - y[REG_Y0 + 2]
    st[s0] += e * dt
    st[s0 + 1] = k + 1.0
    u = kp * (e + st[s0] / ti)
    sig[g0] = v_ref
    sig[g0 + 1] = y[REG_Y0 + 2]
    reg[REG_U] += u


@exact_kernel
def _blk_select(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """In swing-up mode the swing-up torque replaces the balance law's output (placed before the limit)."""
    if reg[REG_MODE] < 0.5:
        reg[REG_U] = reg[REG_USW]


@exact_inline_kernel
def controller_step(t, y, codes, par, poff, st, soff, sig, goff, reg):  # pragma: no cover - compiled
    """Run every block of one controller for one sample.

    The blocks read (and a front-end filter rewrites) the working measurement ``reg[REG_Y0:]``, a copy of
    ``y`` padded with zeros to four entries; ``reg`` holds ``n_registers(y.size)`` slots (:func:`registers`).

    Parameters
    ----------
    t : float
        Time [s] (written to the register ``t``).
    y : ndarray
        The measurement (two angles [rad], the state, or a general system's outputs).
    codes : ndarray of int64
        The blocks' codes (``BLK_*``), run in order.
    par : ndarray
        The blocks' parameters, concatenated (each block's in its layout).
    poff : ndarray of int64
        Offset of each block's parameters in ``par``.
    st : ndarray
        The blocks' states, updated in place.
    soff : ndarray of int64
        Offset of each block's state in ``st``.
    sig : ndarray
        The blocks' signals, written.
    goff : ndarray of int64
        Offset of each block's signals in ``sig``.
    reg : ndarray
        The register file (:data:`REGISTERS`), scratch.

    Returns
    -------
    float
        The torque command ``reg[REG_U]`` [N m].
    """
    reg[REG_U] = 0.0
    reg[REG_T] = t
    for i in range(reg.size - REG_Y0):
        reg[REG_Y0 + i] = y[i] if i < y.size else 0.0
    for b in range(codes.size):
        c = codes[b]
        if c == BLK_STATE_FB:
            _blk_state_fb(par, poff[b], st, soff[b], sig, goff[b], reg, reg)
        elif c == BLK_SAT:
            _blk_sat(par, poff[b], st, soff[b], sig, goff[b], reg, reg)
        elif c == BLK_OFSMC:
            _blk_ofsmc(par, poff[b], st, soff[b], sig, goff[b], reg, reg)
        elif c == BLK_DOB:
            _blk_dob(par, poff[b], st, soff[b], sig, goff[b], reg, reg)
        elif c == BLK_FC:
            _blk_fc(par, poff[b], st, soff[b], sig, goff[b], reg, reg)
        elif c == BLK_LPF:
            _blk_lpf(par, poff[b], st, soff[b], sig, goff[b], reg, reg)
        elif c == BLK_SWING:
            _blk_swing(par, poff[b], st, soff[b], sig, goff[b], reg, reg)
        elif c == BLK_SELECT:
            _blk_select(par, poff[b], st, soff[b], sig, goff[b], reg, reg)
        elif c == BLK_TABLE:
            _blk_table(par, poff[b], st, soff[b], sig, goff[b], reg, reg)
        elif c == BLK_VEL_PI:
            _blk_vel_pi(par, poff[b], st, soff[b], sig, goff[b], reg, reg)
    return reg[REG_U]
