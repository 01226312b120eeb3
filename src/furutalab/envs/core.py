"""Registered Gymnasium tasks with rig realism, domain randomisation, rendering and a native vector
environment (docs/envs.md). Gymnasium is an optional extra: ``pip install 'furutalab[gym]'``.

Every agent step holds the action for ``physics_steps_per_step`` whole 1 ms physics periods.

* Observation ``[cos theta, sin theta, cos phi, sin phi, theta', phi']`` (rad/s), ``phi = 0`` upright: the true
  state on the nominal plant; on a rig the encoder angles (quantised, noisy) through the paper's sensor filter.
* Action: the arm torque [N m] in ``[-limit, limit]``, or ``[-1, 1]`` with ``normalize_actions=True``.
* Reward per agent step (docs/envs.md): Balance ``1 - (phi^2 + 0.1 theta^2 + 0.01 theta'^2 + 0.01 phi'^2 +
  0.1 (u/limit)^2)``; SwingUp and SwingUpBalance ``(1 + cos phi) / 2 - 0.1 (u/limit)^2``; all minus
  ``10 (|theta| - 0.75 theta_max)^2`` near the arm's limit ``theta_max = 3 pi / 4``.
* Termination: the arm past ``theta_max``; Balance also a fall (``|phi| > 0.8`` rad); SwingUp also success
  (``|phi| < 0.2`` rad, ``|phi'| < 2`` rad/s). Truncation at the task's horizon.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from furutalab.errors import ParameterError
from furutalab.plant.params import PendulumParams

__all__ = ["FurutaEnv", "FurutaVectorEnv", "TASKS", "Task", "register_envs"]

THETA_MAX = 0.75 * np.pi
PHYS_DT = 1e-3
SUBSTEPS = 4


@dataclass(frozen=True)
class Task:
    name: str
    start: str  # "upright" | "hanging"
    horizon_s: float
    default_rate_hz: float


TASK_CODES = {"Balance": 0, "SwingUp": 1, "SwingUpBalance": 2}

TASKS = {
    "Balance": Task("Balance", "upright", 5.0, 100.0),
    "SwingUp": Task("SwingUp", "hanging", 10.0, 100.0),
    "SwingUpBalance": Task("SwingUpBalance", "hanging", 20.0, 100.0),
}

#: domain-randomisation fields: the relative errors of PendulumParams fields, and the observation noise [rad]
DR_FIELDS = ("J_arm", "J_pen", "m", "R", "l", "c", "b_p", "obs_noise")


def _check_dr(dr: dict[str, Any] | None) -> dict[str, tuple[float, float]]:
    out = {}
    for k, v in (dr or {}).items():
        if k not in DR_FIELDS:
            raise ParameterError(f"domain_randomization: unknown field {k!r} (one of {list(DR_FIELDS)})")
        if not (isinstance(v, list | tuple) and len(v) == 2 and v[0] <= v[1]):
            raise ParameterError(f"domain_randomization.{k} must be a range (lo, hi) with lo <= hi, got {v!r}")
        out[k] = (float(v[0]), float(v[1]))
    return dict(sorted(out.items()))


def _base(rig: str | None) -> tuple[PendulumParams, Any]:
    if rig is None:
        return PendulumParams.preset("paper"), None
    from furutalab.plant.rig import Rig

    r = Rig.preset(rig)
    return r.params, r


class _Episode:
    """One environment's draw and physics state (shared by the single and the vector environment)."""

    def __init__(self, task: Task, base: PendulumParams, rig: Any, dr: dict[str, tuple[float, float]]) -> None:
        self.task, self.base, self.rig, self.dr = task, base, rig, dr

    def reset(self, rng: np.random.Generator) -> dict[str, float]:
        from furutalab.sim.engine import plant_array

        drawn = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in self.dr.items()}
        p = self.base.replace(**{k: getattr(self.base, k) * (1 + v) for k, v in drawn.items() if k != "obs_noise"})
        self.params = p
        self.noise = drawn.get("obs_noise", 0.0)
        self.pv = plant_array(p)
        phi0 = rng.uniform(-0.1, 0.1) if self.task.start == "upright" else np.pi + rng.uniform(-0.05, 0.05)
        self.x = np.array([0.0, phi0, 0.0, 0.0])
        if self.rig is not None:
            self._rig_reset(p)
        return drawn

    def _rig_reset(self, p: PendulumParams) -> None:
        from furutalab.control.controllers import BuiltinController, lpf_block
        from furutalab.plant.rig import NX_RIG, min_substeps, rig_vector
        from furutalab.sim.engine import plant_array

        hw = self.rig.hardware
        self.rv = rig_vector(hw, 0, None, p)
        self.rpv = plant_array(p, hw.friction)
        self.nsub = max(5, min_substeps(hw, PHYS_DT))
        self.xr = np.zeros(NX_RIG)
        self.xr[:4] = self.x
        self.pending = 0.0
        self.kk = 0
        self.filt = BuiltinController("lpf", [lpf_block(100.0, 0.7, PHYS_DT)], dt=PHYS_DT, sensor="encoders")
        self.filt.reset()
        self._sense()

    def _sense(self) -> None:
        from furutalab.plant.rig import sense

        y = np.empty(2)
        sense(self.xr, self.rv, 0, self.kk, y)
        self.filt.step(self.kk * PHYS_DT, y)
        s = self.filt.signals()
        self.obs_state = np.array([s["theta_f"], s["phi_f"], s["theta_dot_f"], s["phi_dot_f"]])

    def rig_step(self, u: float, nphys: int) -> bool:
        from furutalab.plant.rig import dac
        from furutalab.sim.engine import advance_rig, payload_arg

        dist = np.zeros((self.nsub, 2))
        pay = payload_arg(self.rv)
        for _ in range(nphys):
            q = dac(u, self.rv)
            cmd, self.pending = (self.pending, q) if self.rig.hardware.delay_samples else (q, self.pending)
            ok, _ = advance_rig(self.xr, cmd, dist, 0, PHYS_DT, self.nsub, self.rpv, self.rv, pay)
            self.kk += 1
            if not ok:
                return False
            self._sense()
        self.x = self.xr[:4].copy()
        return True

    def observe(self, rng: np.random.Generator) -> np.ndarray:
        th, ph, thd, phd = self.obs_state if self.rig is not None else self.x
        if self.noise > 0:
            th, ph = th + rng.normal(0, self.noise), ph + rng.normal(0, self.noise)
        return np.array([np.cos(th), np.sin(th), np.cos(ph), np.sin(ph), thd, phd], dtype=np.float32)


def _steps(agent_rate_hz: float | None, task: Task) -> int:
    rate = task.default_rate_hz if agent_rate_hz is None else float(agent_rate_hz)
    if not 50.0 <= rate <= 1000.0:
        raise ParameterError(f"agent_rate_hz must be in [50, 1000] Hz, got {rate:g}")
    n = round(1000.0 / rate)
    if abs(n * rate - 1000.0) > 1e-6 * rate:
        raise ParameterError(f"agent_rate_hz must divide 1000 Hz into whole 1 ms physics periods, got {rate:g}")
    return n


class FurutaEnv(gymnasium.Env):
    """One Furuta pendulum task (see the module docstring); registered as ``furutalab/<Task>-v1``."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 30}

    def __init__(
        self, task: str = "Balance", *, rig: str | None = None, agent_rate_hz: float | None = None,
        normalize_actions: bool = False, domain_randomization: dict[str, Any] | None = None,
        render_mode: str | None = None,
    ) -> None:  # fmt: skip
        if task not in TASKS:
            raise ParameterError(f"task must be one of {sorted(TASKS)}, got {task!r}")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ParameterError(f"render_mode must be None, 'rgb_array' or 'human', got {render_mode!r}")
        self.task = TASKS[task]
        self.rig_name = rig
        base, rigobj = _base(rig)
        self.limit = 4.0 if rigobj is None else float(rigobj.hardware.torque_limit)
        self.physics_steps_per_step = _steps(agent_rate_hz, self.task)
        self.max_steps = round(self.task.horizon_s / (self.physics_steps_per_step * PHYS_DT))
        self.normalize = normalize_actions
        self.ep = _Episode(self.task, base, rigobj, _check_dr(domain_randomization))
        hi = np.array([1, 1, 1, 1, np.inf, np.inf], dtype=np.float32)
        self.observation_space = spaces.Box(-hi, hi, dtype=np.float32)
        a = 1.0 if normalize_actions else self.limit
        self.action_space = spaces.Box(-a, a, shape=(1,), dtype=np.float32)
        self.render_mode = render_mode
        self._U, self._OK = np.zeros(1), np.ones(1, dtype=np.bool_)
        self.k = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict]:
        """Start an episode: draw the randomised plant, then the start state (``options["x0"]`` overrides it)."""
        super().reset(seed=seed)
        drawn = self.ep.reset(self.np_random)
        if options and "x0" in options:
            self.ep.x = np.asarray(options["x0"], float).copy()
        self.k = 0
        return self.ep.observe(self.np_random), {"randomized": drawn, "state": self.ep.x.copy()}

    def _torque(self, action: Any) -> float:
        a = float(np.asarray(action, dtype=np.float64).reshape(-1)[0])
        return float(np.clip(a * self.limit if self.normalize else a, -self.limit, self.limit))

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        """Hold the action for ``physics_steps_per_step`` periods; return the Gymnasium 1.x five-tuple."""
        from furutalab.envs.kernels import vec_outcome, vec_physics

        u = self._torque(action)
        if self.ep.rig is not None:
            ok = self.ep.rig_step(u, self.physics_steps_per_step)
            self._OK[0] = ok
        else:
            X = self.ep.x[None, :].copy()
            self._U[0] = u
            vec_physics(X, self._U, self.ep.pv[None, :], PHYS_DT, SUBSTEPS, self.physics_steps_per_step, self._OK)
            self.ep.x = X[0]
        self.k += 1
        R, T, O = np.zeros(1), np.zeros(1, dtype=np.bool_), np.zeros((1, 6))
        vec_outcome(self.ep.x[None, :], np.array([u / self.limit]), TASK_CODES[self.task.name], THETA_MAX, self._OK,
                    R, T, O)  # fmt: skip
        term = bool(T[0])
        trunc = self.k >= self.max_steps and not term
        if self.render_mode == "human":
            self.render()
        obs = (
            self.ep.observe(self.np_random)
            if (self.ep.rig is not None or self.ep.noise > 0)
            else O[0].astype(np.float32)
        )
        return obs, float(R[0]), term, trunc, {"state": self.ep.x.copy()}

    def render(self) -> Any:
        """The frame (``rgb_array``) or a window update (``human``)."""
        from furutalab.envs.render import draw

        frame = draw(self.ep.x, self.ep.params)
        if self.render_mode == "human":
            from furutalab.envs.render import show

            show(frame)
            return None
        return frame


class FurutaVectorEnv(gymnasium.vector.VectorEnv):
    """``num_envs`` tasks stepped together in one compiled kernel (nominal plant), with Gymnasium 1.x's
    next-step autoreset; on a rig the sub-environments step one after another (the rig's effects per env)."""

    metadata = {"autoreset_mode": gymnasium.vector.AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, task: str = "Balance", num_envs: int = 1, **kwargs: Any) -> None:
        if int(num_envs) < 1:
            raise ParameterError(f"num_envs must be >= 1, got {num_envs}")
        self.num_envs = int(num_envs)
        self.envs = [FurutaEnv(task, **kwargs) for _ in range(self.num_envs)]
        e0 = self.envs[0]
        self.single_observation_space = e0.observation_space
        self.single_action_space = e0.action_space
        self.observation_space = gymnasium.vector.utils.batch_space(e0.observation_space, self.num_envs)
        self.action_space = gymnasium.vector.utils.batch_space(e0.action_space, self.num_envs)
        self.physics_steps_per_step = e0.physics_steps_per_step
        self._needs_reset = np.zeros(self.num_envs, dtype=np.bool_)
        self._X = np.zeros((self.num_envs, 4))
        self._PV = np.zeros((self.num_envs, e0.ep.pv.size if hasattr(e0.ep, "pv") else 18))
        self._U = np.zeros(self.num_envs)
        self._OK = np.ones(self.num_envs, dtype=np.bool_)
        self._k = np.zeros(self.num_envs, dtype=np.int64)

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict]:
        """Reset every sub-environment; an int ``seed`` seeds sub-environment ``i`` with ``seed + i``."""
        seeds = [None] * self.num_envs if seed is None else (
            [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed))  # fmt: skip
        obs = np.zeros((self.num_envs, 6), dtype=np.float32)
        for i, (e, s) in enumerate(zip(self.envs, seeds, strict=True)):
            obs[i], _ = e.reset(seed=s)
        self._sync()
        self._needs_reset[:] = False
        self._k[:] = 0
        return obs, {}

    def _sync(self) -> None:
        if self._PV.shape[1] != self.envs[0].ep.pv.size:
            self._PV = np.zeros((self.num_envs, self.envs[0].ep.pv.size))
        for i, e in enumerate(self.envs):
            self._X[i] = e.ep.x
            self._PV[i] = e.ep.pv

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict]:
        """Step every sub-environment; one that ended on the previous step is reset instead (next-step
        autoreset: reward 0, not terminated, not truncated)."""
        from furutalab.envs.kernels import vec_outcome, vec_physics

        e0 = self.envs[0]
        a = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1)[:, 0]
        self._U[:] = np.clip(a * e0.limit if e0.normalize else a, -e0.limit, e0.limit)
        live = ~self._needs_reset
        self._U[~live] = 0.0
        if e0.ep.rig is None:
            vec_physics(self._X, self._U, self._PV, PHYS_DT, SUBSTEPS, self.physics_steps_per_step, self._OK)
        else:
            for j in np.nonzero(live)[0]:
                self._OK[j] = self.envs[j].ep.rig_step(float(self._U[j]), self.physics_steps_per_step)
                self._X[j] = self.envs[j].ep.x
        rew = np.zeros(self.num_envs)
        term = np.zeros(self.num_envs, dtype=np.bool_)
        obs64 = np.zeros((self.num_envs, 6))
        vec_outcome(self._X, self._U / e0.limit, TASK_CODES[e0.task.name], THETA_MAX, self._OK, rew, term, obs64)
        self._k += live.astype(np.int64)
        trunc = live & (self._k >= e0.max_steps) & ~term
        term &= live
        obs = obs64.astype(np.float32)
        for i in range(self.num_envs):
            e = self.envs[i]
            if not live[i]:  # next-step autoreset: this step only resets the sub-environment
                obs[i], _ = e.reset()
                self._X[i], self._PV[i] = e.ep.x, e.ep.pv
                self._k[i] = 0
                rew[i] = 0.0
            elif e.ep.rig is not None or e.ep.noise > 0:
                e.ep.x = self._X[i].copy()
                obs[i] = e.ep.observe(e.np_random)
        self._needs_reset = term | trunc
        return obs, rew, term, trunc, {}


def _single(task: str) -> Any:
    def make(**kwargs: Any) -> FurutaEnv:
        return FurutaEnv(task, **kwargs)

    return make


def _vector(task: str) -> Any:
    def make(num_envs: int = 1, **kwargs: Any) -> FurutaVectorEnv:
        return FurutaVectorEnv(task, num_envs, **kwargs)

    return make


def register_envs() -> None:
    """Register ``furutalab/Balance-v1``, ``furutalab/SwingUp-v1`` and ``furutalab/SwingUpBalance-v1`` (the
    package's ``gymnasium.envs`` entry point calls this)."""
    for name in TASKS:
        env_id = f"furutalab/{name}-v1"
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point=f"furutalab.envs.core:make_{name.lower()}",
            vector_entry_point=f"furutalab.envs.core:make_{name.lower()}_vector",
            max_episode_steps=None,
        )


make_balance, make_swingup, make_swingupbalance = (_single(t) for t in TASKS)
make_balance_vector, make_swingup_vector, make_swingupbalance_vector = (_vector(t) for t in TASKS)
