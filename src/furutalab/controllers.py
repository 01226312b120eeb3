"""Runtime controllers built from designs: a small program of compiled blocks.

A built-in controller is a sequence of *blocks* (state feedback, OFSMC, saturation, ...). Each block
has a parameter vector, a state vector and named signals. The same compiled function,
:func:`controller_step`, runs the blocks both inside the fast engine and when a user calls
``controller.step(t, y)`` by hand (for instance on hardware): there is one implementation of each
control law.

The user-side protocol is any object with ``reset()`` and ``step(t, y) -> u``; optional attributes
``dt`` [s], ``sensor`` (``"encoders"`` or ``"full-state"``) and ``signals()`` (a dict of floats logged
each sample).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._jit import kernel
from ._validate import array, real_scalar
from .errors import DimensionError, ParameterError
from .lq import LQDesign

__all__ = [
    "Controller",
    "Block",
    "BuiltinController",
    "build_lq",
    "controller_step",
    "SENSORS",
]

SENSORS = ("encoders", "full-state", "outputs")

# Register file shared by the blocks of one controller.
REG_U, REG_T, REG_UAPP, REG_LIM = 0, 1, 2, 3
N_REG = 4

BLK_STATE_FB, BLK_SAT, BLK_OFSMC = 1, 2, 3

# Header of the OFSMC block's parameter vector (then the matrices, row-major, see build_ofsmc).
OF_M, OF_P, OF_NW, OF_EXT, OF_DT, OF_RHO0, OF_RHOK1, OF_DELTA, OF_ZLIM, OF_START = range(10)
OF_HEADER = 10


@runtime_checkable
class Controller(Protocol):
    """What :func:`furutalab.simulate` needs from a controller."""

    def reset(self) -> None:
        """Return to the initial state."""

    def step(self, t: float, y: NDArray[np.float64]) -> float:
        """Return the torque command [N m] at time ``t`` [s] for measurement ``y``."""


# --------------------------------------------------------------------------------------------- blocks
@kernel
def _blk_state_fb(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """``u += -K (y - y_ref)``; par = [ny, K(ny), y_ref(ny)]; signal: u_fb."""
    ny = int(par[p0])
    acc = 0.0
    for i in range(ny):
        acc -= par[p0 + 1 + i] * (y[i] - par[p0 + 1 + ny + i])
    sig[g0] = acc
    reg[REG_U] += acc


@kernel
def _blk_sat(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """Software torque limit: ``u = clip(u, -lim, lim)``; par = [lim]; signal: u_sat."""
    lim = par[p0]
    u = min(max(reg[REG_U], -lim), lim)
    reg[REG_U] = u
    reg[REG_UAPP] = u
    sig[g0] = u


@kernel
def _blk_ofsmc(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """Compensator-based OFSMC in measured coordinates (ofsmc.md Sections 6-7).

    Per sample: read y_k; advance the compensator w from t_k-1 to t_k (first-order hold on measured
    channels, zero-order hold on the integrator channel); compute v = u_L + u_n; with dynamic extension
    output the held torque zeta_k and set zeta_k+1 = sat(zeta_k + dt v). Signals: s, zeta, u_L, u_n
    (m each). State: [w (nw), y_prev (pa), zeta (m), started (1)], then scratch space
    [y_a (pa), w_new (nw), s (m), u_L (m), P s (m)] so that no array is allocated per sample.
    """
    m = int(par[p0 + OF_M])
    p = int(par[p0 + OF_P])
    nw = int(par[p0 + OF_NW])
    ext = par[p0 + OF_EXT] > 0.5
    dt = par[p0 + OF_DT]
    rho0 = par[p0 + OF_RHO0]
    rhok1 = par[p0 + OF_RHOK1]
    delta = par[p0 + OF_DELTA]
    zlim = par[p0 + OF_ZLIM]
    pa = p + m if ext else p
    o = p0 + OF_HEADER
    o_ad = o
    o_b0 = o_ad + nw * nw
    o_b1 = o_b0 + nw * pa
    o_w0 = o_b1 + nw * pa
    o_gw = o_w0 + nw * pa
    o_gy = o_gw + m * nw
    o_sw = o_gy + m * pa
    o_sy = o_sw + m * nw
    o_p = o_sy + m * pa
    o_li = o_p + m * m
    o_z0 = o_li + m * m
    s_w = s0
    s_yp = s_w + nw
    s_z = s_yp + pa
    s_flag = s_z + m
    scr = s_flag + 1
    ya = st[scr : scr + pa]
    wn = st[scr + pa : scr + pa + nw]
    sv = st[scr + pa + nw : scr + pa + nw + m]
    uL = st[scr + pa + nw + m : scr + pa + nw + 2 * m]
    ps = st[scr + pa + nw + 2 * m : scr + pa + nw + 3 * m]
    for i in range(p):
        ya[i] = y[i]
    if st[s_flag] < 0.5:
        # warm start: zeta_0 (0, or on the surface s(0) = 0), then w_0 = W0 y_a,0
        if ext:
            for j in range(m):
                z = 0.0
                if par[p0 + OF_START] > 0.5:
                    for i in range(p):
                        z += par[o_z0 + j * p + i] * y[i]
                st[s_z + j] = min(max(z, -zlim), zlim)
        for i in range(m if ext else 0):
            ya[p + i] = st[s_z + i]
        for i in range(nw):
            acc = 0.0
            for j in range(pa):
                acc += par[o_w0 + i * pa + j] * ya[j]
            st[s_w + i] = acc
        st[s_flag] = 1.0
    else:
        for i in range(m if ext else 0):
            ya[p + i] = st[s_z + i]
        for i in range(nw):
            acc = 0.0
            for j in range(nw):
                acc += par[o_ad + i * nw + j] * st[s_w + j]
            for j in range(pa):
                acc += par[o_b0 + i * pa + j] * st[s_yp + j] + par[o_b1 + i * pa + j] * ya[j]
            wn[i] = acc
        for i in range(nw):
            st[s_w + i] = wn[i]
    for j in range(pa):
        st[s_yp + j] = ya[j]
    # sliding variable, linear part, unit vector
    nuL = 0.0
    for i in range(m):
        a = 0.0
        b = 0.0
        for j in range(nw):
            a += par[o_sw + i * nw + j] * st[s_w + j]
            b += par[o_gw + i * nw + j] * st[s_w + j]
        for j in range(pa):
            a += par[o_sy + i * pa + j] * ya[j]
            b += par[o_gy + i * pa + j] * ya[j]
        sv[i] = a
        uL[i] = b
        nuL += b * b
    nps = 0.0
    for i in range(m):
        acc = 0.0
        for j in range(m):
            acc += par[o_p + i * m + j] * sv[j]
        ps[i] = acc
        nps += acc * acc
    nps = np.sqrt(nps)
    rho = rho0 + rhok1 * np.sqrt(nuL)
    den = nps + delta
    for i in range(m):
        un = 0.0
        if den > 0.0 and rho > 0.0:
            for j in range(m):
                un -= par[o_li + i * m + j] * ps[j]
            un *= rho / den
        v = uL[i] + un
        sig[g0 + i] = sv[i]
        sig[g0 + 2 * m + i] = uL[i]
        sig[g0 + 3 * m + i] = un
        if ext:
            out = st[s_z + i]
            sig[g0 + m + i] = out
            st[s_z + i] = min(max(out + dt * v, -zlim), zlim)
        else:
            out = v
            sig[g0 + m + i] = 0.0
        if i == 0:
            reg[REG_U] += out


@kernel
def controller_step(t, y, codes, par, poff, st, soff, sig, goff, reg):  # pragma: no cover - compiled
    """Run every block of one controller for one sample; returns the torque command [N m]."""
    reg[REG_U] = 0.0
    reg[REG_T] = t
    for b in range(codes.size):
        c = codes[b]
        if c == BLK_STATE_FB:
            _blk_state_fb(par, poff[b], st, soff[b], sig, goff[b], y, reg)
        elif c == BLK_SAT:
            _blk_sat(par, poff[b], st, soff[b], sig, goff[b], y, reg)
        elif c == BLK_OFSMC:
            _blk_ofsmc(par, poff[b], st, soff[b], sig, goff[b], y, reg)
    return reg[REG_U]


# ------------------------------------------------------------------------------------ Python side
@dataclass(frozen=True)
class Block:
    """One compiled block: its code, parameters, initial state and signal names."""

    code: int
    par: NDArray[np.float64]
    state0: NDArray[np.float64]
    signals: tuple[str, ...]


class BuiltinController:
    """A controller made of compiled blocks; runs in the fast engine and stands alone.

    Parameters
    ----------
    name : str
        Label used in results and figures (``"lq"``, ``"ofsmc"``, ...).
    blocks : sequence of Block
        The program, run in order every sample.
    dt : float
        Sample time [s] the controller was designed for.
    sensor : {"encoders", "full-state", "outputs"}
        What ``y`` holds: the two encoder angles, the true state (a baseline that is not
        implementable on the rig, labelled as such in results), or the outputs of a general system
        (``n_measurements`` of them; such a controller is stepped by hand, not in the pendulum engine).
    description : dict
        JSON-ready design summary stored in result metadata.
    """

    def __init__(
        self,
        name: str,
        blocks: Sequence[Block],
        *,
        dt: float,
        sensor: str,
        description: dict[str, Any] | None = None,
        n_measurements: int | None = None,
    ) -> None:
        if sensor not in SENSORS:
            raise ParameterError(f"sensor must be one of {SENSORS}, got {sensor!r}")
        self.name = name
        self.dt = real_scalar("dt", dt, positive=True)
        self.sensor = sensor
        self.description = dict(description or {})
        self.blocks = tuple(blocks)
        self.codes = np.array([b.code for b in self.blocks], dtype=np.int64)
        self.par = np.concatenate([b.par for b in self.blocks] + [np.zeros(1)])
        self.poff = np.cumsum([0] + [b.par.size for b in self.blocks])[:-1].astype(np.int64)
        self.state0 = np.concatenate([b.state0 for b in self.blocks] + [np.zeros(1)])
        self.soff = np.cumsum([0] + [b.state0.size for b in self.blocks])[:-1].astype(np.int64)
        names: list[str] = []
        for b in self.blocks:
            names.extend(b.signals)
        self.signal_names = tuple(names)
        self.goff = np.cumsum([0] + [len(b.signals) for b in self.blocks])[:-1].astype(np.int64)
        default_ny = {"encoders": 2, "full-state": 4}.get(sensor)
        if n_measurements is None and default_ny is None:
            raise ParameterError("sensor='outputs' needs n_measurements")
        self.n_measurements = int(n_measurements if n_measurements is not None else default_ny)  # type: ignore[arg-type]
        self.state = self.state0.copy()
        self._sig = np.zeros(max(len(names), 1))
        self._reg = np.zeros(N_REG)

    def reset(self) -> None:
        """Return every block to its initial state."""
        self.state[:] = self.state0
        self._sig[:] = 0.0
        self._reg[:] = 0.0

    def step(self, t: float, y: ArrayLike) -> float:
        """Torque command [N m] for measurement ``y`` at time ``t`` [s] (one sample)."""
        ys = np.asarray(y, dtype=np.float64)
        if ys.shape != (self.n_measurements,):
            raise DimensionError(f"y must have shape ({self.n_measurements},), got {ys.shape}")
        return float(
            controller_step(
                float(t),
                ys,
                self.codes,
                self.par,
                self.poff,
                self.state,
                self.soff,
                self._sig,
                self.goff,
                self._reg,
            )
        )

    def signals(self) -> dict[str, float]:
        """The named internal signals of the last :meth:`step`."""
        return {n: float(v) for n, v in zip(self.signal_names, self._sig, strict=False)}

    def __repr__(self) -> str:
        return f"BuiltinController(name={self.name!r}, sensor={self.sensor!r}, dt={self.dt})"


def build_lq(
    lq_design: LQDesign,
    *,
    torque_limit: float = 4.0,
    dt: float = 1e-3,
    x_ref: ArrayLike | None = None,
) -> BuiltinController:
    """Full-state LQ controller ``u = sat(-K (x - x_ref))`` (the paper's baseline).

    Parameters
    ----------
    lq_design : LQDesign
        From :func:`furutalab.lq.design` (continuous or discrete, without delay).
    torque_limit : float
        Software torque limit [N m].
    dt : float
        Sample time [s]; must equal the design's ``dt`` for a discrete design.
    x_ref : array_like, shape (4,), optional
        Set point (default upright at rest).
    """
    if lq_design.delay:
        raise ParameterError("build_lq takes a design without delay; use the rig's delay-aware builder")
    if lq_design.dt is not None and not np.isclose(lq_design.dt, dt):
        raise ParameterError(f"dt must equal the discrete design's dt = {lq_design.dt}, got {dt}")
    lim = real_scalar("torque_limit", torque_limit, positive=True)
    K = lq_design.K.ravel()
    if K.size != 4:
        raise DimensionError(f"lq_design.K must have 4 entries for the pendulum, got {K.size}")
    ref = np.zeros(4) if x_ref is None else array("x_ref", x_ref, (4,))
    fb = Block(BLK_STATE_FB, np.concatenate([[4.0], K, ref]), np.zeros(0), ("u_fb",))
    sat = Block(BLK_SAT, np.array([lim]), np.zeros(0), ("u_sat",))
    desc = {
        "law": "LQ state feedback",
        "kind": lq_design.kind,
        "K": K.tolist(),
        "poles": [[z.real, z.imag] for z in lq_design.poles],
        "torque_limit": lim,
    }
    return BuiltinController("lq", (fb, sat), dt=dt, sensor="full-state", description=desc)


def _fo_hold_discretise(Aw: np.ndarray, Bw: np.ndarray, dt: float, foh: np.ndarray):
    """Exact discretisation of w' = Aw w + Bw y (ofsmc.md Section 7): per input channel first-order
    (triangle) hold where ``foh`` is True, zero-order hold elsewhere. Returns (Ad, B_prev, B_now) with
    w_k = Ad w_k-1 + B_prev y_k-1 + B_now y_k."""
    from scipy.linalg import expm

    nw, pa = Bw.shape
    M = np.zeros((nw + 2 * pa, nw + 2 * pa))
    M[:nw, :nw] = Aw
    M[:nw, nw : nw + pa] = Bw
    M[nw : nw + pa, nw + pa :] = np.eye(pa)
    E = expm(M * dt)
    E11, E12, E13 = E[:nw, :nw], E[:nw, nw : nw + pa], E[:nw, nw + pa :]
    B_prev = np.where(foh[None, :], E12 - E13 / dt, E12)
    B_now = np.where(foh[None, :], E13 / dt, 0.0)
    return E11, B_prev, B_now


def build_ofsmc(
    design: Any,
    *,
    dt: float = 1e-3,
    torque_limit: float = 4.0,
    extension: bool = True,
    hold: str = "foh",
    start: str = "zero",
    name: str = "ofsmc",
) -> BuiltinController:
    """Runtime OFSMC from an :class:`furutalab.ofsmc.OFSMCDesign` (design note Sections 6-7).

    Parameters
    ----------
    design : OFSMCDesign
        For the pendulum, the dynamically extended design (:func:`furutalab.ofsmc.design_pendulum`): its
        last measured output is the torque integrator ``zeta``.
    dt : float
        Sample time [s].
    torque_limit : float
        Limit on the output torque [N m]; with extension the integrator ``zeta`` is clamped to it
        (anti-windup: ``zeta`` is always the torque actually commanded).
    extension : bool
        True: the design's last ``m`` outputs are the integrator ``zeta`` (held torque, ZOH channel); the
        controller then measures ``p - m`` encoder channels. False: ``u = v`` directly.
    hold : {"foh", "zoh"}
        Discretisation of the compensator on the measured channels (FOH recommended; ZOH for comparison).
    start : {"zero", "on-surface"}
        Initial ``zeta``: 0, or the value that puts ``s(0) = 0``. The compensator is always warm-started
        from the first measurement (``w_0 = W0 y_0``, the state guess ``pinv(C) y_0`` at rest).
    """
    if hold not in ("foh", "zoh"):
        raise ParameterError(f"hold must be 'foh' or 'zoh', got {hold!r}")
    if start not in ("zero", "on-surface"):
        raise ParameterError(f"start must be 'zero' or 'on-surface', got {start!r}")
    Ts = real_scalar("dt", dt, positive=True)
    lim = real_scalar("torque_limit", torque_limit, positive=True)
    m, pa, nw = design.m, design.p, design.n - design.p
    p = pa - m if extension else pa
    if p < 1:
        raise ParameterError(f"extension=True needs more outputs than inputs, got p = {pa}, m = {m}")
    foh = np.array([hold == "foh"] * p + [False] * (pa - p))
    Ad, B0, B1 = _fo_hold_discretise(design.Aw, design.Bw, Ts, foh)
    Z0 = np.zeros((m, p))
    if extension:
        Ms = design.Sw @ design.W0 + design.Sy  # s(0) = Ms [y; zeta]
        Z0 = -np.linalg.solve(Ms[:, p:], Ms[:, :p])
    Linv = np.linalg.inv(design.Lambda)
    header = np.zeros(OF_HEADER)
    header[[OF_M, OF_P, OF_NW, OF_EXT, OF_DT, OF_RHO0, OF_RHOK1, OF_DELTA, OF_ZLIM, OF_START]] = [
        m,
        p,
        nw,
        float(extension),
        Ts,
        design.rho0,
        design.rho_k1,
        design.delta,
        lim,
        float(start == "on-surface"),
    ]
    par = np.concatenate(
        [header]
        + [
            np.asarray(a, dtype=np.float64).ravel()
            for a in (Ad, B0, B1, design.W0, design.Gw, design.Gy, design.Sw, design.Sy, design.P, Linv, Z0)
        ]
    )
    st0 = np.zeros(nw + pa + m + 1 + pa + nw + 3 * m)  # state, then scratch (see _blk_ofsmc)
    sfx = [""] if m == 1 else [f"[{i}]" for i in range(m)]
    sigs = tuple(f"{nm}{x}" for nm in ("s", "zeta", "u_L", "u_n") for x in sfx)
    blocks = [Block(BLK_OFSMC, par, st0, sigs), Block(BLK_SAT, np.array([lim]), np.zeros(0), ("u_sat",))]
    desc = {
        **design.summary(),
        "dt": Ts,
        "hold": hold,
        "start": start,
        "extension": extension,
        "torque_limit": lim,
    }
    sensor = "encoders" if p == 2 else "outputs"
    return BuiltinController(name, blocks, dt=Ts, sensor=sensor, description=desc, n_measurements=p)


CONTROLLER_NAMES = ("lq", "ofsmc")


def build(name: str, params: Any, *, dt: float = 1e-3, torque_limit: float = 4.0) -> BuiltinController:
    """Design and build a named controller with its default tuning for ``params``.

    Parameters
    ----------
    name : {"lq", "ofsmc"}
        ``"lq"``: continuous full-state LQ with :data:`furutalab.lq.DEFAULT_Q`/``DEFAULT_R``.
        ``"ofsmc"``: the encoder-only OFSMC by dynamic extension, :func:`furutalab.ofsmc.design_pendulum`
        with its default poles, FOH compensator, warm start, ``zeta(0) = 0``.
    params : PendulumParams
        The plant the controller is designed for (the nominal model).
    dt, torque_limit : float
        Sample time [s] and software torque limit [N m].
    """
    from .lq import design as lq_design
    from .model import linearize
    from .ofsmc import design_pendulum

    if name not in CONTROLLER_NAMES:
        raise ParameterError(f"controller must be one of {CONTROLLER_NAMES}, got {name!r}")
    if name == "ofsmc":
        return build_ofsmc(design_pendulum(params), dt=dt, torque_limit=torque_limit)
    model = linearize(params)
    return build_lq(lq_design(model), torque_limit=torque_limit, dt=dt)
