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
from numba import njit
from numpy.typing import ArrayLike, NDArray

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

SENSORS = ("encoders", "full-state")

# Register file shared by the blocks of one controller.
REG_U, REG_T, REG_UAPP, REG_LIM = 0, 1, 2, 3
N_REG = 4

BLK_STATE_FB, BLK_SAT = 1, 2


@runtime_checkable
class Controller(Protocol):
    """What :func:`furutalab.simulate` needs from a controller."""

    def reset(self) -> None:
        """Return to the initial state."""

    def step(self, t: float, y: NDArray[np.float64]) -> float:
        """Return the torque command [N m] at time ``t`` [s] for measurement ``y``."""


# --------------------------------------------------------------------------------------------- blocks
@njit(cache=True)
def _blk_state_fb(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """``u += -K (y - y_ref)``; par = [ny, K(ny), y_ref(ny)]; signal: u_fb."""
    ny = int(par[p0])
    acc = 0.0
    for i in range(ny):
        acc -= par[p0 + 1 + i] * (y[i] - par[p0 + 1 + ny + i])
    sig[g0] = acc
    reg[REG_U] += acc


@njit(cache=True)
def _blk_sat(par, p0, st, s0, sig, g0, y, reg):  # pragma: no cover - compiled
    """Software torque limit: ``u = clip(u, -lim, lim)``; par = [lim]; signal: u_sat."""
    lim = par[p0]
    u = min(max(reg[REG_U], -lim), lim)
    reg[REG_U] = u
    reg[REG_UAPP] = u
    sig[g0] = u


@njit(cache=True)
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
    sensor : {"encoders", "full-state"}
        What ``y`` holds: the two encoder angles, or the true state (a baseline that is not
        implementable on the rig, labelled as such in results).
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
        self.state = self.state0.copy()
        self._sig = np.zeros(max(len(names), 1))
        self._reg = np.zeros(N_REG)

    @property
    def n_measurements(self) -> int:
        """Length of ``y``: 2 for encoders, 4 for the full state."""
        return 2 if self.sensor == "encoders" else 4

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


CONTROLLER_NAMES = ("lq",)


def build(name: str, params: Any, *, dt: float = 1e-3, torque_limit: float = 4.0) -> BuiltinController:
    """Design and build a named controller with its default tuning for ``params``.

    Parameters
    ----------
    name : {"lq"}
        ``"lq"``: continuous full-state LQ with :data:`furutalab.lq.DEFAULT_Q`/``DEFAULT_R``.
    params : PendulumParams
        The plant the controller is designed for (the nominal model).
    dt, torque_limit : float
        Sample time [s] and software torque limit [N m].
    """
    from .lq import design as lq_design
    from .model import linearize

    if name not in CONTROLLER_NAMES:
        raise ParameterError(f"controller must be one of {CONTROLLER_NAMES}, got {name!r}")
    model = linearize(params)
    return build_lq(lq_design(model), torque_limit=torque_limit, dt=dt)
