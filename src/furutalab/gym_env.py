"""The first, minimal Gymnasium environment of the pendulum (optional: ``pip install furutalab[gym]``), kept for
compatibility; the registered tasks with rig realism and the native vector environment are in
:mod:`furutalab.envs` (docs/envs.md).

Observation ``[cos theta, sin theta, cos phi, sin phi, theta', phi']`` (``phi = 0`` upright), action the arm
torque [N m] in ``[-limit, limit]``, one control period per step (RK4 sub-steps with the torque held, the
same compiled plant step as :func:`furutalab.sim.simulate`). Reward ``-(phi^2 + 0.1 theta^2 + 0.01 theta'^2 +
0.01 phi'^2 + 0.001 u^2)`` with ``phi`` wrapped. ``task="balance"`` starts near upright and terminates when
``|phi| > pi/2``; ``task="swingup"`` starts hanging and only truncates.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from furutalab.errors import MissingDependencyError, ParameterError
from furutalab.plant.params import PendulumParams

__all__ = ["make_env"]


def _gym() -> Any:
    try:
        import gymnasium
    except ImportError as exc:
        raise MissingDependencyError(
            "the Gymnasium environment needs the optional dependency gymnasium: pip install 'furutalab[gym]'"
        ) from exc
    return gymnasium


def make_env(
    params: PendulumParams | None = None,
    *,
    task: str = "balance",
    dt: float = 1e-3,
    substeps: int = 4,
    torque_limit: float = 4.0,
    max_steps: int = 5000,
) -> Any:
    """Create the environment (a ``gymnasium.Env``); see the module docstring."""
    gymnasium = _gym()
    from gymnasium import spaces

    from furutalab.sim.engine import advance, plant_array
    from furutalab.sim.metrics import wrap_angle

    if task not in ("balance", "swingup"):
        raise ParameterError(f"task must be 'balance' or 'swingup', got {task!r}")
    p = PendulumParams.preset("paper") if params is None else params
    pv = plant_array(p)

    class FurutaEnv(gymnasium.Env):  # type: ignore[name-defined]
        metadata: dict[str, Any] = {"render_modes": []}

        def __init__(self) -> None:
            hi = np.array([1, 1, 1, 1, np.inf, np.inf], dtype=np.float32)
            self.observation_space = spaces.Box(-hi, hi, dtype=np.float32)
            self.action_space = spaces.Box(-torque_limit, torque_limit, shape=(1,), dtype=np.float32)
            self._dist = np.zeros((substeps, 2))
            self.x = np.zeros(4)
            self.k = 0

        def _obs(self) -> np.ndarray:
            th, ph, thd, phd = self.x
            return np.array([np.cos(th), np.sin(th), np.cos(ph), np.sin(ph), thd, phd], dtype=np.float32)

        def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict]:
            super().reset(seed=seed)
            r = self.np_random
            phi0 = r.uniform(-0.1, 0.1) if task == "balance" else np.pi + r.uniform(-0.05, 0.05)
            self.x = np.array([0.0, phi0, 0.0, 0.0])
            if options and "x0" in options:
                self.x = np.asarray(options["x0"], dtype=np.float64).copy()
            self.k = 0
            return self._obs(), {"state": self.x.copy()}

        def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
            u = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], -torque_limit, torque_limit))
            ok, _ = advance(self.x, u, self._dist, 0, dt, substeps, pv)
            self.k += 1
            th, ph, thd, phd = self.x
            phw = float(wrap_angle(ph))
            reward = -(phw**2 + 0.1 * th**2 + 0.01 * thd**2 + 0.01 * phd**2 + 0.001 * u**2)
            terminated = (not ok) or (task == "balance" and abs(phw) > np.pi / 2)
            truncated = self.k >= max_steps
            return self._obs(), float(reward), bool(terminated), bool(truncated), {"state": self.x.copy()}

    return FurutaEnv()
