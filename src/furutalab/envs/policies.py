"""Reference policies: the package's controllers as observation -> action maps at the agent's rate."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["LQPolicy", "ControllerPolicy", "state_from_obs", "episode_return"]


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


class ControllerPolicy:
    """A built-in controller as a policy at the agent's rate: ``name`` (``"ofsmc_do"``, ``"lq"``, ...) designed for
    the environment's nominal model and torque limit with the agent's sample time, optionally behind the
    energy swing-up supervisor. The pendulum angle is unwrapped across steps, as an encoder counts it; call
    :meth:`reset` at the start of every episode."""

    def __init__(self, env: Any, name: str = "ofsmc_do", *, swingup: bool = False) -> None:
        from furutalab.control.controllers import build
        from furutalab.control.swingup import build_swingup

        e = getattr(env, "unwrapped", env)
        dt = e.physics_steps_per_step * 1e-3
        p = e.ep.base
        self.ctrl = build_swingup(name, p, dt=dt) if swingup else build(name, p, dt=dt, torque_limit=e.limit)
        self.full = self.ctrl.sensor == "full-state"
        self.dt, self.limit = dt, e.limit
        self.scale = 1.0 / e.limit if e.normalize else 1.0
        self.reset()

    def reset(self) -> None:
        self.ctrl.reset()
        self.k = 0
        self._phi: float | None = None
        self._turns = 0.0

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = state_from_obs(obs)
        if self._phi is not None:
            self._turns -= 2 * np.pi * np.round((x[1] - self._phi) / (2 * np.pi))
        self._phi = float(x[1])
        x[1] += self._turns
        u = float(np.atleast_1d(self.ctrl.step(self.k * self.dt, x if self.full else x[:2]))[0])
        self.k += 1
        return np.array([np.clip(u, -self.limit, self.limit) * self.scale], dtype=np.float32)


def episode_return(env: Any, policy: Any, seed: int) -> tuple[float, bool]:
    """Run one episode of ``policy`` (reset first when it has ``reset()``) from ``env.reset(seed=seed)``; returns
    its total reward and whether it ended terminated (rather than truncated)."""
    obs, _ = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    total, term = 0.0, False
    for _ in range(getattr(env, "unwrapped", env).max_steps):
        obs, r, term, trunc, _ = env.step(policy(obs))
        total += float(r)
        if term or trunc:
            break
    return total, bool(term)
