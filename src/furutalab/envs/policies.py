"""Reference policies: the package's controllers as observation -> action maps at the agent's rate."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["LQPolicy", "state_from_obs"]


def state_from_obs(obs: np.ndarray) -> np.ndarray:
    """``[theta, phi, theta', phi']`` from an observation ``[cos theta, sin theta, cos phi, sin phi, theta', phi']``."""
    o = np.asarray(obs, dtype=np.float64)
    return np.array([np.arctan2(o[1], o[0]), np.arctan2(o[3], o[2]), o[4], o[5]])


class LQPolicy:
    """LQ balance as a policy: the discrete LQ design for the agent's sample time (the default weights for the
    environment's torque limit), ``u = -K x``, in the env's action units."""

    def __init__(self, env: Any) -> None:
        from furutalab import lq
        from furutalab.plant.model import linearize

        e = getattr(env, "unwrapped", env)
        dt = e.physics_steps_per_step * 1e-3
        self.K = lq.design(linearize(e.ep.base), *lq.default_weights(e.limit), dt=dt).K.ravel()
        self.scale = 1.0 / e.limit if e.normalize else 1.0
        self.limit = e.limit

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        u = -float(self.K @ state_from_obs(obs))
        return np.array([np.clip(u, -self.limit, self.limit) * self.scale], dtype=np.float32)
