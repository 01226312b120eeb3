"""The state of ``n`` environments of one task as arrays, stepped and reset by :mod:`furutalab.envs.kernels`; the
single environment is a batch of one, the native vector environment a batch of ``num_envs`` (docs/envs.md).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from furutalab.envs import kernels as kn
from furutalab.envs.choice import KernelChoice, threads_usable
from furutalab.envs.tasks import TASKS, Task
from furutalab.errors import ParameterError
from furutalab.plant.params import PendulumParams
from furutalab.sim.soa import LANES, N_W

__all__ = [
    "TASK_CODES", "Batch", "AUTO_MIN_WORK", "RIG_COST", "DR_FIELDS", "THETA_MAX", "PHYS_DT", "SUBSTEPS", "check_rate",
]  # fmt: skip

THETA_MAX = 0.75 * np.pi
PHYS_DT = 1e-3
SUBSTEPS = 4
#: the work of one rig environment's physics period relative to a nominal one's (``benchmarks/bench_envs.py``:
#: about 770 against 70 ns on one core)
RIG_COST = 11
#: the least work per step (environments x physics periods x :data:`RIG_COST` on a rig) of a batch with
#: ``parallel=None`` that measures the parallel kernel against the serial one and keeps the faster
#: (:class:`furutalab.envs.choice.KernelChoice`); smaller batches, and every single environment, step serially.
#: 1024 is about 100 nominal or 10 rig environments at 100 Hz, where two idle cores begin to pay.
AUTO_MIN_WORK = 1024
#: rig environments per call of the compiled range kernel (and per task of the parallel kernel), at most
RIG_CHUNK = 64


#: the tasks' codes in the kernels
TASK_CODES = {"Balance": kn.TASK_BALANCE, "SwingUp": kn.TASK_SWINGUP, "SwingUpBalance": kn.TASK_SWINGUPBALANCE}

PLANT_FIELDS = ("J_arm", "J_pen", "m", "R", "l", "c", "b_p")
SENSOR_FIELDS = ("obs_noise", "rate_noise", "angle_bias", "rate_bias")
ACT_FIELDS = ("actuator_gain", "torque_limit")
RIG_FIELDS = ("delay", "encoder_counts", "friction")
#: domain-randomisation fields (docs/envs.md, "Domain randomisation")
DR_FIELDS = PLANT_FIELDS + SENSOR_FIELDS + ACT_FIELDS + RIG_FIELDS


def check_rate(agent_rate_hz: float | None, task: Task) -> int:
    """Physics periods per agent step for an agent rate.

    Parameters
    ----------
    agent_rate_hz : float or None
        50 to 1000 Hz, dividing 1 kHz into whole 1 ms periods; None: the task's default.
    task : Task
        The task.

    Returns
    -------
    int
        The 1 ms periods per agent step.

    Examples
    --------
    >>> check_rate(200, TASKS["Balance"]), check_rate(None, TASKS["Balance"])
    (5, 10)
    """
    rate = task.default_rate_hz if agent_rate_hz is None else float(agent_rate_hz)
    if not 50.0 <= rate <= 1000.0:
        raise ParameterError(f"agent_rate_hz must be in [50, 1000] Hz, got {rate:g}")
    n = round(1000.0 / rate)
    if abs(n * rate - 1000.0) > 1e-6 * rate:
        raise ParameterError(f"agent_rate_hz must divide 1000 Hz into whole 1 ms physics periods, got {rate:g}")
    return n


def _check_dr(dr: dict[str, Any] | None, rig: Any) -> dict[str, tuple[float, float]]:
    out = {}
    for k, v in (dr or {}).items():
        if k not in DR_FIELDS:
            raise ParameterError(f"domain_randomization: unknown field {k!r} (one of {list(DR_FIELDS)})")
        if not (isinstance(v, list | tuple) and len(v) == 2 and all(np.isfinite(v)) and v[0] <= v[1]):
            raise ParameterError(f"domain_randomization.{k} must be a finite range (lo, hi) with lo <= hi, got {v!r}")
        if k in RIG_FIELDS and rig is None:
            raise ParameterError(f"domain_randomization.{k} needs a rig (rig='paper-rig', ...), got rig=None")
        if k == "delay" and not 0 <= v[0] <= v[1] <= 1:
            raise ParameterError(f"domain_randomization.delay must be within (0, 1) samples, got {v!r}")
        if k == "encoder_counts" and v[0] < 4:
            raise ParameterError(f"domain_randomization.encoder_counts must be >= 4 counts, got {v!r}")
        if k == "friction" and (rig.hardware.friction is None or v[0] <= -1):
            raise ParameterError(f"domain_randomization.friction needs a rig with arm friction and lo > -1, got {v!r}")
        if k in ("actuator_gain", "torque_limit") and v[0] <= -1:
            raise ParameterError(f"domain_randomization.{k} is a relative error > -1, got {v!r}")
        if k in SENSOR_FIELDS[:2] and v[0] < 0:
            raise ParameterError(f"domain_randomization.{k} is a standard deviation >= 0, got {v!r}")
        out[k] = (float(v[0]), float(v[1]))
    return dict(sorted(out.items()))


def _base(rig: str | None) -> tuple[PendulumParams, Any]:
    if rig is None:
        return PendulumParams.preset("paper"), None
    from furutalab.plant.rig import Rig

    r = Rig.preset(rig)
    return r.params, r


class Batch:
    """``n`` environments of one task on the nominal plant or on a rig preset; see the module docstring.

    The per-environment arrays (``X``, ``OBS``, ``OUT``, ``CNT``, ...: :mod:`furutalab.envs.kernels`) are public
    to the environments of this package.

    Parameters
    ----------
    task : {"Balance", "SwingUp", "SwingUpBalance"}
        The task.
    n : int
        The number of environments.
    rig : str, optional
        A rig preset; None: the nominal plant.
    agent_rate_hz : float, optional
        The agent's rate (:func:`check_rate`).
    domain_randomization : dict, optional
        ``{field: (lo, hi)}`` of :data:`DR_FIELDS` (docs/envs.md).
    horizon : int, optional
        The step [agent steps] at which SwingUp's success bonus and every task's ``is_success`` count; default
        the task's horizon at the agent rate (the registry's ``max_episode_steps`` at the default rate).
    parallel : bool, optional
        Step over the cores; None: the faster of the serial and the parallel kernel, measured while stepping, for
        batches of at least :data:`AUTO_MIN_WORK` (the results are the same bits either way).

    Attributes
    ----------
    parallel : bool
        Whether the parallel kernel is in use.
    choice : KernelChoice or None
        The measured choice (``parallel=None`` and a batch large enough), else None.
    """

    def __init__(self, task: str, n: int, *, rig: str | None = None, agent_rate_hz: float | None = None,
                 domain_randomization: dict[str, Any] | None = None, horizon: int | None = None,
                 parallel: bool | None = None) -> None:  # fmt: skip
        from furutalab.sim.engine import plant_array

        if task not in TASKS:
            raise ParameterError(f"task must be one of {sorted(TASKS)}, got {task!r}")
        self.task = TASKS[task]
        self.code = TASK_CODES[task]
        self.n = n
        self.parallel = bool(parallel)
        self.rig_name = rig
        self.base, self.rig = _base(rig)
        self.limit = 4.0 if self.rig is None else float(self.rig.hardware.torque_limit)
        self.nphys = check_rate(agent_rate_hz, self.task)
        self.rate_hz = 1000.0 / self.nphys
        self.horizon = round(self.task.horizon_s * self.rate_hz) if horizon is None else int(horizon)
        self.dr = _check_dr(domain_randomization, self.rig)
        pv = plant_array(self.base) if self.rig is None else plant_array(self.base, self.rig.hardware.friction)
        self.X = np.zeros((n, 4))
        self.PV = np.tile(pv, (n, 1))
        self.SEN = np.zeros((n, kn.N_SEN))
        self.ACT = np.tile([1.0, self.limit], (n, 1))
        self.CNT = np.zeros((n, 4), dtype=np.int64)
        self.seeded = np.zeros(n, dtype=np.bool_)
        self.OUT = np.zeros((n, 3))
        self.OBS = np.zeros((n, 6), dtype=np.float32)
        self.U = np.zeros(n)
        self.params: list[PendulumParams] = [self.base] * n
        self._nan = np.full((n, 4), np.nan)
        self.WS = np.zeros(((n + LANES - 1) // LANES, N_W, LANES))
        self.chunk = min(RIG_CHUNK, -(-n // 16))  # 16 tasks for the parallel kernel from 16 rig environments on
        if self.rig is not None:
            self._rig_arrays()
        self.choice = self._choice() if parallel is None else None

    def _choice(self) -> KernelChoice | None:
        import numba

        threads = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]
        work = self.n * self.nphys * (1 if self.rig is None else RIG_COST)
        if work < AUTO_MIN_WORK or threads < 2 or not threads_usable():
            return None
        if self.rig is None:
            return KernelChoice(kn.step_nominal, kn.step_nominal_parallel)
        return KernelChoice(kn.step_rig, kn.step_rig_parallel)

    def _rig_arrays(self) -> None:
        from furutalab.control.blocks import n_registers
        from furutalab.control.controllers import BuiltinController, lpf_block
        from furutalab.plant.rig import NX_RIG, min_substeps, rig_vector

        n, hw = self.n, self.rig.hardware
        if self.rig.payload is not None:
            raise ParameterError(f"rig: the environments model rigs without payload, got {self.rig_name!r} with one")
        self.nsub = max(5, min_substeps(hw, PHYS_DT))
        self.XR = np.zeros((n, NX_RIG))
        self.PEND = np.zeros(n)
        rv = rig_vector(hw, 0, self.rig.payload, self.base)
        self.RV = np.tile(rv, (n, 1))
        self.filt = BuiltinController("lpf", [lpf_block(100.0, 0.7, PHYS_DT)], dt=PHYS_DT, sensor="encoders")
        f = self.filt
        self.ST0 = f.state0.copy()
        self.ST = np.tile(f.state0, (n, 1))
        self.SIG = np.zeros((n, max(len(f.signal_names), 1)))
        self.REG = np.zeros((n, n_registers(2)))
        self.Y = np.zeros((n, 2))

    def seed(self, i: int, rng: np.random.Generator) -> None:
        """Key environment ``i``'s counter-based draws (start states, noise) from its freshly seeded generator.

        Parameters
        ----------
        i : int
            The environment.
        rng : numpy.random.Generator
            Its generator.
        """
        self.CNT[i, kn.C_KEY] = int(rng.integers(0, 2**62))
        self.CNT[i, kn.C_EP] = -1
        self.seeded[i] = True

    def draw(self, i: int, rng: np.random.Generator) -> dict[str, float]:
        """Draw environment ``i``'s randomised plant, sensor and actuator.

        Parameters
        ----------
        i : int
            The environment.
        rng : numpy.random.Generator
            Its generator.

        Returns
        -------
        dict
            The drawn values by field (empty without randomisation).
        """
        if not self.dr:
            return {}
        from furutalab.sim.engine import plant_array

        d = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in self.dr.items()}
        if "encoder_counts" in d:
            d["encoder_counts"] = float(round(d["encoder_counts"]))
        if "delay" in d:
            d["delay"] = float(d["delay"] >= 0.5)
        p = self.base.replace(**{k: getattr(self.base, k) * (1 + d[k]) for k in PLANT_FIELDS if k in d})
        self.params[i] = p
        s = self.SEN[i]
        s[kn.SEN_ANG], s[kn.SEN_RATE] = d.get("obs_noise", 0.0), d.get("rate_noise", 0.0)
        s[kn.SEN_B0 : kn.SEN_B0 + 2] = d.get("angle_bias", 0.0)
        s[kn.SEN_B0 + 2 : kn.SEN_B0 + 4] = d.get("rate_bias", 0.0)
        self.ACT[i] = 1.0 + d.get("actuator_gain", 0.0), self.limit * (1.0 + d.get("torque_limit", 0.0))
        if self.rig is None:
            self.PV[i] = plant_array(p)
        else:
            self._draw_rig(i, p, d)
        return d

    def _draw_rig(self, i: int, p: PendulumParams, d: dict[str, float]) -> None:
        from furutalab.plant.rig import rig_vector
        from furutalab.sim.engine import plant_array

        hw = self.rig.hardware
        ch: dict[str, Any] = {}
        if "delay" in d:
            ch["delay_samples"] = int(d["delay"])
        if "encoder_counts" in d:
            ch["encoder_counts"] = int(d["encoder_counts"])
        if "friction" in d:
            f = hw.friction
            s = 1.0 + d["friction"]
            ch["friction"] = dataclasses.replace(f, T_c=f.T_c * s, T_s=None if f.T_s is None else f.T_s * s)
        hw = hw.replace(**ch) if ch else hw
        self.RV[i] = rig_vector(hw, 0, self.rig.payload, p)
        self.PV[i] = plant_array(p, hw.friction)

    def reset(self, mask: np.ndarray, x0: np.ndarray | None = None) -> None:
        """Start new episodes in the masked environments.

        Parameters
        ----------
        mask : ndarray of bool, shape (n,)
            The environments to reset.
        x0 : ndarray, shape (n, 4), optional
            Start states; a row whose first entry is NaN keeps the drawn start.
        """
        X0 = self._nan if x0 is None else x0
        if self.rig is None:
            kn.reset_nominal(mask, self.X, X0, self.task.hanging, self.SEN, self.CNT, self.OBS)
            return
        f = self.filt
        kn.reset_rig(mask, self.XR, self.PEND, self.X, X0, self.task.hanging, self.SEN, self.CNT, self.OBS, self.RV,
                    PHYS_DT, f.codes, f.par, f.poff, self.ST, self.ST0, f.soff, self.SIG, f.goff, self.REG,
                    self.Y)  # fmt: skip

    def step(self, live: np.ndarray) -> None:
        """One agent step of the live environments with the actions in ``self.U`` (in [-1, 1]).

        Parameters
        ----------
        live : ndarray of bool, shape (n,)
            The environments to step.
        """
        if self.rig is None:
            args: tuple[Any, ...] = (
                live, self.X, self.U, self.PV, PHYS_DT, SUBSTEPS, self.nphys, self.limit, self.ACT, self.code,
                THETA_MAX, self.horizon, self.SEN, self.CNT, self.OUT, self.OBS, self.WS)  # fmt: skip
            kernels = (kn.step_nominal, kn.step_nominal_parallel)
        else:
            f = self.filt
            args = (live, self.XR, self.PEND, self.X, self.U, self.PV, self.RV, PHYS_DT, self.nsub, self.nphys,
                    self.limit, self.ACT, self.code, THETA_MAX, self.horizon, self.SEN, self.CNT, self.OUT, self.OBS,
                    f.codes, f.par, f.poff, self.ST, f.soff, self.SIG, f.goff, self.REG, self.Y,
                    self.chunk)  # fmt: skip
            kernels = (kn.step_rig, kn.step_rig_parallel)
        if self.choice is None:
            kernels[self.parallel](*args)
            return
        self.choice(float(np.count_nonzero(live)), *args)
        self.parallel = bool(self.choice.choice)
