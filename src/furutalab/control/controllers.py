"""Runtime controllers built from designs: a small program of compiled blocks (:mod:`furutalab.control.blocks`).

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
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from furutalab._validate import array, real_scalar
from furutalab.catalog import CONTROLLER_NAMES
from furutalab.control.blocks import (
    BLK_DOB,
    BLK_FC,
    BLK_LPF,
    BLK_OFSMC,
    BLK_SAT,
    BLK_STATE_FB,
    BLK_TABLE,
    BLK_VEL_PI,
    FC,
    LPF,
    OFSMC_MATRICES,
    SAT,
    controller_step,
    n_registers,
    pack_dob,
    pack_ofsmc,
    state_fb_layout,
    table_layout,
    vel_pi_layout,
)
from furutalab.control.lq import LQDesign
from furutalab.errors import DimensionError, ParameterError
from furutalab.numerics.layout import Layout

if TYPE_CHECKING:
    from furutalab.control.dob import DOBDesign
    from furutalab.control.ofsmc import OFSMCDesign
    from furutalab.plant.friction import FrictionCompensator
    from furutalab.plant.params import PendulumParams
    from furutalab.plant.rig import Rig, RigParams

__all__ = [
    "Controller",
    "Block",
    "BuiltinController",
    "build_lq",
    "program_layout",
    "controller_step",
    "SENSORS",
    "STATUS_OK",
    "FAULT_MEASUREMENT",
    "FAULT_STATE",
]

SENSORS = ("encoders", "full-state", "outputs")
#: :attr:`BuiltinController.status` (and the exported C step's return value): running normally; latched after a
#: non-finite measurement; latched after a non-finite state or command (docs/codegen.md, "Faults")
STATUS_OK, FAULT_MEASUREMENT, FAULT_STATE = 0, 1, 2


@runtime_checkable
class Controller(Protocol):
    """What :func:`furutalab.sim.simulate` needs from a controller: ``reset()`` and ``step(t, y)``.

    Parameters
    ----------
    *args, **kwargs
        Whatever the implementing class takes.
    """

    def reset(self) -> None:
        """Return to the initial state."""

    def step(self, t: float, y: NDArray[np.float64]) -> float:
        """Return the torque command [N m] at time ``t`` [s] for measurement ``y``.

        Parameters
        ----------
        t : float
            Time [s].
        y : ndarray
            The measurement (the encoder angles [rad], or the state for a full-state controller).

        Returns
        -------
        float
            The torque command [N m].
        """


# ------------------------------------------------------------------------------------ Python side
@dataclass(frozen=True)
class Block:
    """One compiled block: its code, parameters, initial state and signal names.

    Parameters
    ----------
    code : int
        The block's code (``BLK_*`` of :mod:`furutalab.control.blocks`).
    par : ndarray
        Its parameters, in its layout (e.g. :data:`furutalab.control.blocks.LPF`).
    state0 : ndarray
        Its initial state.
    signals : tuple of str
        The names of the signals it logs.
    """

    code: int
    par: NDArray[np.float64]
    state0: NDArray[np.float64]
    signals: tuple[str, ...]


def program_layout(name: str, sizes: Sequence[int]) -> Layout:
    """The layout of a program's concatenated block vectors.

    Block ``i``'s vector is field ``"i"``; a last ``"spare"`` entry keeps the vector non-empty.

    Parameters
    ----------
    name : str
        What the vector is (``"controller parameters"``, ``"controller state"``).
    sizes : sequence of int
        Each block's number of entries, in program order.

    Returns
    -------
    Layout
        The fields ``"0"``, ``"1"``, ... and ``"spare"``; their offsets are the program's ``poff`` / ``soff``.

    Examples
    --------
    >>> from furutalab.control.controllers import program_layout
    >>> program_layout("controller parameters", [10, 1]).offsets("0", "1", "spare")
    (0, 10, 11)
    """
    return Layout(name, (*((str(i), int(n)) for i, n in enumerate(sizes)), ("spare", 1)))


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
    n_measurements : int, optional
        Number of measured outputs (needed for ``sensor="outputs"``; 2 or 4 otherwise).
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
        #: the program's parameter and state vectors: each block's at its place, then one spare entry
        self.par_layout = program_layout("controller parameters", [b.par.size for b in self.blocks])
        self.state_layout = program_layout("controller state", [b.state0.size for b in self.blocks])
        self.par = self.par_layout.pack({str(i): b.par for i, b in enumerate(self.blocks)}, fill=0.0)
        self.poff = np.array([self.par_layout.offset(str(i)) for i in range(len(self.blocks))], dtype=np.int64)
        self.state0 = self.state_layout.pack({str(i): b.state0 for i, b in enumerate(self.blocks)}, fill=0.0)
        self.soff = np.array([self.state_layout.offset(str(i)) for i in range(len(self.blocks))], dtype=np.int64)
        names: list[str] = []
        for b in self.blocks:
            names.extend(b.signals)
        self.signal_names = tuple(names)
        self.goff = np.cumsum([0] + [len(b.signals) for b in self.blocks])[:-1].astype(np.int64)
        self._u_index = np.array([i for i, nm in enumerate(names) if nm.startswith("u[")], dtype=np.int64)
        default_ny = {"encoders": 2, "full-state": 4}.get(sensor)
        if n_measurements is None and default_ny is None:
            raise ParameterError("sensor='outputs' needs n_measurements")
        self.n_measurements = int(n_measurements if n_measurements is not None else default_ny)  # type: ignore[arg-type]
        self.state = self.state0.copy()
        self._sig = np.zeros(max(len(names), 1))
        self._reg = np.zeros(n_registers(self.n_measurements))
        self.status = STATUS_OK

    def reset(self) -> None:
        """Return every block to its initial state (and clear a latched fault)."""
        self.state[:] = self.state0
        self._sig[:] = 0.0
        self._reg[:] = 0.0
        self.status = STATUS_OK

    def step(self, t: float, y: ArrayLike) -> Any:
        """Run one sample: the command for measurement ``y`` at time ``t``.

        A non-finite measurement, or a step that leaves a non-finite number in the state or the command, latches
        a fault: the command is 0 from that sample on and :attr:`status` is
        :data:`FAULT_MEASUREMENT` or :data:`FAULT_STATE` until :meth:`reset` (the exported C step returns the same
        code, docs/codegen.md).

        Parameters
        ----------
        t : float
            Time [s].
        y : array_like, shape (n_measurements,)
            The measurement (encoder angles [rad], the state, or the outputs of a general system).

        Returns
        -------
        float or ndarray
            The torque [N m]; for a multi-input OFSMC design, the input vector (its signals ``u[0]``, ...).

        Raises
        ------
        ParameterError, DimensionError
            If ``y`` is not ``n_measurements`` real numbers.
        """
        try:
            ys = np.asarray(y, dtype=np.float64)
        except (TypeError, ValueError):
            raise ParameterError(f"y must be {self.n_measurements} real numbers, got {y!r}") from None
        if ys.shape != (self.n_measurements,):
            raise DimensionError(f"y must have shape ({self.n_measurements},), got {ys.shape}")
        if self.status == STATUS_OK and not np.isfinite(ys).all():
            self.status = FAULT_MEASUREMENT
        if self.status != STATUS_OK:
            return np.zeros(self._u_index.size) if self._u_index.size else 0.0
        u = float(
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
        out = self._sig[self._u_index].copy() if self._u_index.size else u
        if not (np.isfinite(self.state).all() and np.isfinite(out).all()):
            self.status = FAULT_STATE
            return np.zeros(self._u_index.size) if self._u_index.size else 0.0
        return out

    def signals(self) -> dict[str, float]:
        """The named internal signals of the last :meth:`step`.

        Returns
        -------
        dict of str to float
            Signal name to value.
        """
        return {n: float(v) for n, v in zip(self.signal_names, self._sig, strict=False)}

    def __repr__(self) -> str:
        return f"BuiltinController(name={self.name!r}, sensor={self.sensor!r}, dt={self.dt})"


def lpf_block(omega_n: float = 100.0, zeta: float = 0.7, dt: float = 1e-3, *, replace_angles: bool = True) -> Block:
    """The paper's sensor low-pass filter (Section 4: 100 rad/s, zeta = 0.7) as a front-end block.

    A state-variable filter per angle, ``x1' = x2``, ``x2' = wn^2 (u - x1) - 2 zeta wn x2``, discretised by
    Tustin (scipy ``cont2discrete``, bilinear); ``x1`` is the filtered angle and ``x2`` the filtered rate,
    the velocity estimate of the LQ baseline and the friction compensator on the rig. The transfer function
    to ``x1`` is ``F(s) = wn^2 / (s^2 + 2 zeta wn s + wn^2)``. With ``replace_angles=False`` the blocks after
    it keep the raw angles and only the rate estimates are added.
    """
    from scipy.signal import cont2discrete

    wn = real_scalar("omega_n", omega_n, positive=True)
    z = real_scalar("zeta", zeta, positive=True)
    Ts = real_scalar("dt", dt, positive=True)
    A = np.array([[0.0, 1.0], [-(wn**2), -2 * z * wn]])
    B = np.array([[0.0], [wn**2]])
    Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, np.eye(2), np.zeros((2, 1))), Ts, method="bilinear")
    zss = np.linalg.solve(np.eye(2) - Ad, Bd)[:, 0]
    values = {"A": Ad, "B": Bd, "C": Cd, "D": Dd, "z_ss": zss, "replace_angles": float(replace_angles)}
    par = LPF.pack(values)
    return Block(BLK_LPF, par, np.zeros(5), ("theta_f", "phi_f", "theta_dot_f", "phi_dot_f"))


def playback(u: ArrayLike, *, dt: float = 1e-3, name: str = "playback") -> BuiltinController:
    """A controller that plays back a torque sequence ``u`` [N m], one entry per sample (an excitation to run
    open loop on the rig or on hardware); the last entry is held."""
    a = np.asarray(u, dtype=np.float64).ravel()
    if a.size == 0 or not np.all(np.isfinite(a)):
        raise ParameterError(f"u must be a non-empty finite sequence, got {a.size} values")
    blk = Block(BLK_TABLE, table_layout(a.size).pack({"n": a.size, "u": a}), np.zeros(1), ("u_table",))
    return BuiltinController(name, [blk], dt=dt, sensor="encoders")


def velocity_staircase(
    levels: ArrayLike, *, hold: float = 2.0, kp: float = 1.0, ti: float = 0.2, dt: float = 1e-3
) -> BuiltinController:
    """PI velocity control on the sensor filter's arm rate through a staircase of set points [rad/s], each
    held ``hold`` s (docs/identification.md: K_p = 1 N m s/rad, T_i = 0.2 s)."""
    lv = np.asarray(levels, dtype=np.float64).ravel()
    par = vel_pi_layout(lv.size).pack({"k_p": kp, "T_i": ti, "dt": dt, "hold": hold, "n_levels": lv.size, "levels": lv})
    blocks = [lpf_block(100.0, 0.7, dt), Block(BLK_VEL_PI, par, np.zeros(2), ("v_ref", "v_hat"))]
    return BuiltinController("velocity_staircase", blocks, dt=dt, sensor="encoders")


def _dob_block(dob: Any) -> Block:
    """Compiled block of a :class:`furutalab.control.dob.DOBDesign`."""
    ny, nu = dob.y_den.size - 1, dob.u_den.size - 1
    arrays = {"b_theta": dob.y_num_theta, "b_phi": dob.y_num_phi, "a_y": dob.y_den, "b_u": dob.u_num, "a_u": dob.u_den}
    par = pack_dob({"ny": ny, "nu": nu, "delay": dob.delay}, arrays)
    st0 = np.zeros(ny + nu + 3)
    st0[-1] = 1.0  # gain (a supervisor may fade it in)
    return Block(BLK_DOB, par.astype(np.float64), st0, ("d_hat",))


def _state_fb(K: NDArray[np.float64], ref: NDArray[np.float64], k_prev: float) -> NDArray[np.float64]:
    """The state-feedback block's parameters (:func:`furutalab.control.blocks.state_fb_layout`)."""
    return state_fb_layout(K.size).pack({"ny": K.size, "K": K, "y_ref": ref, "k_prev": k_prev})


def _fc_block(fc: Any) -> Block:
    return Block(BLK_FC, FC.pack({"T_c_hat": fc.T_c_hat, "v_c": fc.v_c}), np.zeros(0), ("u_fc",))


def assemble(
    name: str,
    balance: Sequence[Block],
    *,
    dt: float,
    sensor: str,
    torque_limit: float,
    dob: Any = None,
    friction_comp: Any = None,
    description: dict[str, Any] | None = None,
    n_measurements: int | None = None,
) -> BuiltinController:
    """Compose a controller: balance law, then the DOB (``u -= d_hat``), then friction compensation, then
    the software torque limit (Fig. 4)."""
    lim = real_scalar("torque_limit", torque_limit, positive=True)
    blocks = list(balance)
    desc = dict(description or {})
    if dob is not None:
        if not np.isclose(dob.dt, dt):
            raise ParameterError(f"the DOB was discretised for dt = {dob.dt}, but the controller runs at {dt}")
        blocks.append(_dob_block(dob))
        desc["dob"] = dob.summary()
    if friction_comp is not None:
        blocks.append(_fc_block(friction_comp))
        desc["friction_comp"] = friction_comp.to_dict()
    blocks.append(Block(BLK_SAT, SAT.pack({"limit": lim}), np.zeros(0), ("u_sat",)))
    desc["torque_limit"] = lim
    return BuiltinController(name, blocks, dt=dt, sensor=sensor, description=desc, n_measurements=n_measurements)


def build_lq(
    lq_design: LQDesign,
    *,
    torque_limit: float = 4.0,
    dt: float = 1e-3,
    x_ref: ArrayLike | None = None,
    dob: DOBDesign | None = None,
    friction_comp: FrictionCompensator | None = None,
    name: str | None = None,
) -> BuiltinController:
    """Full-state LQ controller ``u = sat(-K (x - x_ref) [- d_hat] [+ u_fc])`` (the paper's baseline).

    Parameters
    ----------
    lq_design : LQDesign
        From :func:`furutalab.control.lq.design` (continuous or discrete, without delay).
    torque_limit : float
        Software torque limit [N m].
    dt : float
        Sample time [s]; must equal the design's ``dt`` for a discrete design.
    x_ref : array_like, shape (4,), optional
        Set point (default upright at rest).
    dob : DOBDesign, optional
        Add the disturbance observer (LQ/DO).
    friction_comp : FrictionCompensator, optional
        Add Coulomb friction compensation driven by the (true) arm rate.
    name : str, optional
        The controller's label (default ``"lq"``, with the modifiers' suffixes).

    Returns
    -------
    BuiltinController
        State feedback, the optional DOB and friction compensation, the software torque limit.

    Examples
    --------
    >>> from furutalab import PendulumParams, build_lq, linearize, lq
    >>> d = lq.design(linearize(PendulumParams.preset("paper")), *lq.default_weights(4.0))
    >>> ctrl = build_lq(d, torque_limit=4.0)
    >>> ctrl.name, ctrl.sensor
    ('lq', 'full-state')
    """
    if not isinstance(lq_design, LQDesign):
        raise ParameterError(f"lq_design must be an LQDesign (furutalab.lq.design), got {type(lq_design).__name__}")
    if lq_design.delay:
        raise ParameterError("build_lq takes a design without delay; use the rig's delay-aware builder")
    if lq_design.dt is not None and not np.isclose(lq_design.dt, dt):
        raise ParameterError(f"dt must equal the discrete design's dt = {lq_design.dt}, got {dt}")
    K = lq_design.K.ravel()
    if K.size != 4:
        raise DimensionError(f"lq_design.K must have 4 entries for the pendulum, got {K.size}")
    ref = np.zeros(4) if x_ref is None else array("x_ref", x_ref, (4,))
    fb = Block(BLK_STATE_FB, _state_fb(K, ref, 0.0), np.zeros(1), ("u_fb",))
    desc = {
        "law": "LQ state feedback",
        "kind": lq_design.kind,
        "K": K.tolist(),
        "poles": [[z.real, z.imag] for z in lq_design.poles],
    }
    label = name or "lq" + ("_do" if dob is not None else "") + ("_fc" if friction_comp is not None else "")
    return assemble(
        label,
        [fb],
        dt=dt,
        sensor="full-state",
        torque_limit=torque_limit,
        dob=dob,
        friction_comp=friction_comp,
        description=desc,
    )


def _fo_hold_discretise(Aw: np.ndarray, Bw: np.ndarray, dt: float, foh: np.ndarray):
    """Exact discretisation of w' = Aw w + Bw y (docs/ofsmc.md): per input channel first-order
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
    design: OFSMCDesign,
    *,
    dt: float = 1e-3,
    torque_limit: float = 4.0,
    extension: bool = True,
    hold: str = "foh",
    start: str = "zero",
    name: str | None = None,
    dob: DOBDesign | None = None,
    friction_comp: FrictionCompensator | None = None,
    velocity_index: int | None = 2,
    delay: int = 0,
    front_end: Block | None = None,
) -> BuiltinController:
    """Runtime OFSMC from an :class:`furutalab.control.ofsmc.OFSMCDesign` (docs/ofsmc.md).

    Parameters
    ----------
    design : OFSMCDesign
        For the pendulum, the dynamically extended design (:func:`furutalab.control.ofsmc.design_pendulum`): its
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
    dob : DOBDesign, optional
        Add the disturbance observer: torque ``= zeta - d_hat`` (OFSMC/DO, Fig. 4).
    friction_comp : FrictionCompensator, optional
        Add Coulomb friction compensation driven by the compensator's arm-rate estimate.
    velocity_index : int or None
        Which state of the design's model is the arm rate (2 for the extended pendulum); its estimate
        from the compensator drives friction compensation. None: keep the front end's estimate.
    delay : {0, 1}
        Samples of computation delay between the controller and the plant. With 1, the compensator's
        integrator channel is fed the torque actually on the plant (the previous ``zeta``).
    front_end : Block, optional
        A measurement front end run first (the rig's sensor filter, :func:`lpf_block`).

    Examples
    --------
    >>> from furutalab import PendulumParams, build_ofsmc, ofsmc
    >>> ctrl = build_ofsmc(ofsmc.design_pendulum(PendulumParams.preset("paper")))
    >>> ctrl.n_measurements, ctrl.signal_names[:2]
    (2, ('s', 'zeta'))
    """
    from furutalab.control.ofsmc import OFSMCDesign

    if not isinstance(design, OFSMCDesign):
        raise ParameterError(f"design must be an OFSMCDesign (furutalab.ofsmc.design), got {type(design).__name__}")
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
    Wx = design.compensator_from_state() if (extension and design.n == 4 + m) else np.zeros((nw, 4 + m))
    Ew, Ey = design.state_estimate()
    vw = Ew[velocity_index] if velocity_index is not None else np.zeros(nw)
    vy = Ey[velocity_index] if velocity_index is not None else np.zeros(pa)
    header = {
        "m": m,
        "p": p,
        "nw": nw,
        "ext": float(extension),
        "dt": Ts,
        "rho0": design.rho0,
        "rho_k1": design.rho_k1,
        "delta": design.delta,
        "zlim": lim,
        "start": float(start == "on-surface"),
        "zdelay": float(delay),
        "vel": float(velocity_index is not None),
    }
    mats = (Ad, B0, B1, design.W0, design.Gw, design.Gy, design.Sw, design.Sy, design.P, Linv, Z0, vw, vy, Wx)
    par = pack_ofsmc(header, dict(zip(OFSMC_MATRICES, mats, strict=True)))
    st0 = np.zeros(nw + pa + m + 1 + m + pa + nw + 3 * m)  # state, then scratch (see _blk_ofsmc)
    sfx = [""] if m == 1 else [f"[{i}]" for i in range(m)]
    names = ("s", "zeta", "u_L", "u_n") + (("u",) if m > 1 else ())
    sigs = tuple(f"{nm}{x}" for nm in names for x in sfx)
    desc = {**design.summary(), "dt": Ts, "hold": hold, "start": start, "extension": extension}
    sensor = "encoders" if p == 2 else "outputs"
    label = name or "ofsmc" + ("_do" if dob is not None else "") + ("_fc" if friction_comp is not None else "")
    return assemble(
        label,
        ([] if front_end is None else [front_end]) + [Block(BLK_OFSMC, par, st0, sigs)],
        dt=Ts,
        sensor=sensor,
        torque_limit=lim,
        dob=dob,
        friction_comp=friction_comp,
        description=desc,
        n_measurements=p,
    )



#: lq_siso's weight on the arm angle relative to the pendulum's: the smallest round value for which the
#: Riccati equation has a stabilising solution with a margin (at zero the arm's double integrator is
#: undetectable in the cost and its closed-loop pole stays at 0); docs/claims.md, "The paper's setup"
SISO_ARM_WEIGHT = 1e-4


def siso_weights(torque_limit: float) -> tuple[NDArray[np.float64], float]:
    """lq_siso's weights: the pendulum channel's weight of :func:`furutalab.control.lq.default_weights`, the
    arm angle at :data:`SISO_ARM_WEIGHT` of it, no rate weights; the same R."""
    from furutalab.control.lq import default_weights

    Q, R = default_weights(torque_limit)
    return np.diag([SISO_ARM_WEIGHT * Q[1, 1], Q[1, 1], 0.0, 0.0]), R


#: The largest ``dt |lambda|`` accepted for the fastest open-loop pole ``lambda``: the unstable mode then grows
#: by at most ``e^0.5 = 1.65`` per period between samples (sampled-data rule of thumb; docs/simulation.md).
MAX_DT_POLE = 0.5


def check_sample_time(dt: float, params: PendulumParams) -> float:
    """``dt`` checked against the plant: positive and finite, and ``dt |lambda|max <=`` :data:`MAX_DT_POLE`.

    Parameters
    ----------
    dt : float
        Control period [s].
    params : PendulumParams
        The plant (its open-loop poles, Eq. 2).

    Returns
    -------
    float
        ``dt``.

    Raises
    ------
    ParameterError
        ``dt`` is not a positive number, or too long to control the plant's fastest mode.

    Examples
    --------
    >>> from furutalab import PendulumParams
    >>> check_sample_time(1e-3, PendulumParams.preset("paper"))
    0.001
    >>> try:
    ...     check_sample_time(10.0, PendulumParams.preset("paper"))
    ... except ValueError as e:
    ...     print(str(e)[:49])
    dt must be at most 0.0743 s for this plant (0.5 /
    """
    from furutalab.plant.model import linearize

    dt = real_scalar("dt", dt, positive=True)
    fastest = float(np.max(np.abs(linearize(params).poles)))
    if fastest > 0 and dt * fastest > MAX_DT_POLE:
        raise ParameterError(
            f"dt must be at most {MAX_DT_POLE / fastest:.3g} s for this plant ({MAX_DT_POLE:g} / its fastest "
            f"open-loop pole, {fastest:.3g} rad/s), got {dt:g}"
        )
    return dt


#: the ``_fc`` variants' Coulomb estimate on the nominal plant [N m] (docs/identification.md)
DEFAULT_T_C_HAT = 0.10


def rig_coulomb(rig: RigParams | None) -> float:
    """The Coulomb torque [N m] a ``_fc`` controller compensates on ``rig``: its arm friction model's ``T_c``
    (0 without Coulomb friction); :data:`DEFAULT_T_C_HAT` for the nominal plant (``rig`` None)."""
    if rig is None:
        return DEFAULT_T_C_HAT
    return 0.0 if rig.friction is None else float(rig.friction.T_c)


def rig_ramp(rig: RigParams | None) -> float:
    """Width [rad/s] of the ``_fc`` compensator's ramp through zero: the rig's own ``v_eps`` where its friction law
    is the smooth ``T_c tanh(v / v_eps)`` (an identified rig's), so that the compensation has the friction's
    slope at rest; else the :class:`~furutalab.plant.friction.FrictionCompensator` default."""
    from furutalab.plant.friction import FrictionCompensator

    if rig is not None and rig.friction is not None and rig.friction.kind == "tanh":
        return float(rig.friction.v_eps)
    return float(FrictionCompensator.v_c)


def build(
    name: str,
    params: PendulumParams,
    *,
    dt: float = 1e-3,
    torque_limit: float | None = None,
    T_c_hat: float | None = None,
    dob_options: dict[str, Any] | None = None,
    rig: RigParams | Rig | None = None,
    rig_angles: str = "filtered",
    weights: tuple[ArrayLike, float] | None = None,
    ofsmc_options: dict[str, Any] | None = None,
) -> BuiltinController:
    """Design and build a named controller with its default tuning for the nominal ``params``.

    Parameters
    ----------
    name : str
        One of :data:`CONTROLLER_NAMES`:

        * ``"lq"``: LQ with :func:`furutalab.control.lq.default_weights` for the torque limit. On the nominal plant
          it is the continuous design fed the true state (a baseline, not implementable with encoders); for a rig
          it is the discrete design on the ZOH model, augmented with the rig's computation delay, fed the
          sensor filter's angles and rates;
        * ``"ofsmc"``: the encoder-only OFSMC by dynamic extension (:func:`furutalab.control.ofsmc.design_pendulum`,
          default poles, FOH compensator, warm start, ``zeta(0) = 0``);
        * suffix ``_do``: plus the disturbance observer (:func:`furutalab.control.dob.design`, defaults: Eq. 32 with
          alpha = 0.3, beta = 46, 'simo' inverse; on a rig fed the applied torque through the delay, and
          'lpf-matched' when it sees filtered angles);
        * suffix ``_fc``: plus Coulomb friction compensation with estimate ``T_c_hat``;
        * ``"lq_siso"`` (the paper's "LQ ... designed as a SISO system", nominal plant): LQ that weights the
          pendulum angle only, with the arm angle at :data:`SISO_ARM_WEIGHT` of it, fed the true state;
        * ``"lq_naive"`` (a rig only, as a 2003 lab would have run it): the continuous default LQ gain applied
          every period to the sensor filter's angles and rates, with no delay compensation.
    params : PendulumParams
        The nominal model the controller is designed for.
    dt : float
        Sample time [s].
    torque_limit : float, optional
        Software torque limit [N m]; default 4 N m, or the rig's ``K_t I_max``.
    T_c_hat : float, optional
        Coulomb friction estimate [N m] for the ``_fc`` variants. Default: on a rig, its friction model's
        ``T_c`` (the identified one on an identified preset; 0 on a rig without Coulomb friction), with the
        ramp :func:`rig_ramp`; on the
        nominal plant :data:`DEFAULT_T_C_HAT` (the staircase identification, docs/identification.md, finds
        0.100 on the simulated rig). It must stay below the torque limit.
    dob_options : dict, optional
        Keyword arguments for :func:`furutalab.control.dob.design` (``q``, ``inverse``, ...).
    rig : RigParams, optional
        Build for this rig: a sensor-filter front end (:func:`lpf_block`, 100 rad/s, zeta 0.7) and designs
        that account for its computation delay.
    rig_angles : {"filtered", "raw"}
        On a rig, whether the OFSMC (and its DOB) see the filtered or the raw encoder angles (the rates
        always come from the filter).
    weights : (Q, R), optional
        LQ weights (``Q`` 4 x 4 or its diagonal, ``R`` > 0) instead of
        :func:`furutalab.control.lq.default_weights`: the LQ gain, and for ``ofsmc*`` the sliding poles (the
        closed-loop poles of that LQ design); a tuned design's (docs/tuning.md).
    ofsmc_options : dict, optional
        Keyword arguments for :func:`furutalab.control.ofsmc.design_pendulum` (``rho``, ``delta``,
        ``compensator_poles``, ...).

    Examples
    --------
    >>> from furutalab import PendulumParams, Rig, build
    >>> build("ofsmc_do", PendulumParams.preset("paper"))
    BuiltinController(name='ofsmc_do', sensor='encoders', dt=0.001)
    >>> rig = Rig.preset("paper-rig")
    >>> build("lq", rig.params, rig=rig).sensor  # on a rig: filtered encoder angles, delay-aware
    'encoders'
    """
    from furutalab.errors import DesignError
    from furutalab.plant.params import PendulumParams
    from furutalab.plant.rig import Rig, RigParams

    if name not in CONTROLLER_NAMES:
        raise ParameterError(f"controller must be one of {CONTROLLER_NAMES}, got {name!r}")
    if not isinstance(params, PendulumParams):
        raise ParameterError(
            "params must be a PendulumParams (e.g. PendulumParams.preset('paper') or Rig.preset(...).params), "
            f"got {type(params).__name__} {params!r}"
        )
    if isinstance(rig, Rig):
        rig = rig.hardware
    if rig is not None and not isinstance(rig, RigParams):
        raise ParameterError(f"rig must be a RigParams or a Rig, got {type(rig).__name__}")
    if rig_angles not in ("filtered", "raw"):
        raise ParameterError(f"rig_angles must be 'filtered' or 'raw', got {rig_angles!r}")
    check_sample_time(dt, params)
    if torque_limit is not None:
        real_scalar("torque_limit", torque_limit, positive=True)
    tc = rig_coulomb(rig) if T_c_hat is None else real_scalar("T_c_hat", T_c_hat, nonnegative=True)
    lim_fc = torque_limit if torque_limit is not None else (4.0 if rig is None else rig.torque_limit)
    if name.endswith("_fc") and tc >= lim_fc:
        raise ParameterError(
            f"T_c_hat must be below the torque limit {lim_fc:g} N m (compensation would saturate), got {tc:g} N m"
        )
    try:
        return _build(name, params, dt, torque_limit, tc, dob_options, rig, rig_angles, _weights(weights),
                      dict(ofsmc_options or {}))  # fmt: skip
    except DesignError as exc:
        lim = torque_limit if torque_limit is not None else (4.0 if rig is None else rig.torque_limit)
        raise DesignError(
            f"cannot design {name!r} for torque_limit = {lim:g} N m and dt = {dt:g} s: {exc} "
            "(the default weights scale with the torque limit; give one near the actuator's)"
        ) from exc


def _weights(weights: Any) -> tuple[np.ndarray, float] | None:
    """``build``'s ``weights`` checked: ``(Q, R)`` with ``Q`` 4 x 4 (or its diagonal) and ``R`` > 0."""
    if weights is None:
        return None
    try:
        Q, R = weights
    except (TypeError, ValueError):
        raise ParameterError(f"weights must be a pair (Q, R), got {weights!r}") from None
    q = np.asarray(Q, dtype=np.float64)
    q = np.diag(q) if q.shape == (4,) else array("weights Q", q, (4, 4))
    return q, real_scalar("weights R", R, positive=True)


def _build(
    name: str,
    params: Any,
    dt: float,
    torque_limit: float | None,
    T_c_hat: float,
    dob_options: dict[str, Any] | None,
    rig: Any,
    rig_angles: str,
    weights: tuple[np.ndarray, float] | None = None,
    ofsmc_options: dict[str, Any] | None = None,
) -> BuiltinController:
    """:func:`build` after its arguments are checked."""
    from furutalab.control.dob import design as dob_design
    from furutalab.control.lq import default_weights
    from furutalab.control.lq import design as lq_design
    from furutalab.control.ofsmc import design_pendulum
    from furutalab.plant.friction import FrictionCompensator
    from furutalab.plant.model import linearize

    base, *mods = name.split("_")
    if name == "lq_naive" and rig is None:
        raise ParameterError("lq_naive is the paper-style LQ for a rig: give rig=")
    if name == "lq_siso" and rig is not None:
        raise ParameterError("lq_siso is the paper-style LQ on the nominal plant; on a rig use lq_naive")
    fc = FrictionCompensator(T_c_hat, v_c=rig_ramp(rig)) if "fc" in mods else None
    delay = 0 if rig is None else int(rig.delay_samples)
    lim = float(torque_limit if torque_limit is not None else (4.0 if rig is None else rig.torque_limit))
    filtered = rig is not None and (base == "lq" or rig_angles == "filtered")
    dob = None
    if "do" in mods:
        opts = {"angles": "lpf-matched" if filtered else "raw", "delay": delay, **(dob_options or {})}
        dob = dob_design(params, dt=dt, **opts)
    lin = linearize(params)
    Q, R = default_weights(lim) if weights is None else weights
    sm = dict(ofsmc_options or {})
    if weights is not None and base == "ofsmc":
        sm.setdefault("sliding_poles", lq_design(lin, Q, R).poles)
    if rig is None:
        if base == "ofsmc":
            design = design_pendulum(params, torque_limit=lim, **sm)
            return build_ofsmc(design, dt=dt, torque_limit=lim, dob=dob, friction_comp=fc, name=name)
        if "siso" in mods:
            Q, R = siso_weights(lim)
        return build_lq(lq_design(lin, Q, R), torque_limit=lim, dt=dt, dob=dob, friction_comp=fc, name=name)
    front = lpf_block(100.0, 0.7, dt, replace_angles=filtered)
    if "naive" in mods:
        K = lq_design(lin, Q, R).K.ravel()  # the continuous gain, as if the loop were continuous and undelayed
        fb = Block(BLK_STATE_FB, _state_fb(K, np.zeros(4), 0.0), np.zeros(1), ("u_fb",))
        desc = {"law": "continuous LQ gain on the sensor filter's angles and rates, no delay compensation",
                "kind": "continuous", "K": K.tolist()}  # fmt: skip
        return assemble(name, [front, fb], dt=dt, sensor="encoders", torque_limit=lim, description=desc)
    if base == "ofsmc":
        return build_ofsmc(
            design_pendulum(params, torque_limit=lim, **sm),
            dt=dt,
            torque_limit=lim,
            dob=dob,
            friction_comp=fc,
            name=name,
            velocity_index=None,
            delay=delay,
            front_end=front,
        )
    d = lq_design(lin, Q, R, dt=dt, delay=bool(delay))
    K = d.K.ravel()
    fb = Block(BLK_STATE_FB, _state_fb(K[:4], np.zeros(4), K[4] if delay else 0.0), np.zeros(1), ("u_fb",))
    desc = {
        "law": "LQ on the sensor filter's angles and rates",
        "kind": d.kind,
        "K": K.tolist(),
        "poles": [[z.real, z.imag] for z in d.poles],
    }
    return assemble(
        name, [front, fb], dt=dt, sensor="encoders", torque_limit=lim, dob=dob, friction_comp=fc, description=desc
    )
