"""Reference policies: the package's controllers as observation -> action maps at the agent's rate."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["LQPolicy", "ControllerPolicy", "SpinningPolicy", "state_from_obs", "episode_return"]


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
        self.K = lq.design(linearize(e.b.base), *lq.default_weights(e.limit), dt=dt).K.ravel()
        self.scale = 1.0 / e.limit if e.normalize else 1.0
        self.limit = e.limit

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        u = -float(self.K @ state_from_obs(obs))
        return np.array([np.clip(u, -self.limit, self.limit) * self.scale], dtype=np.float32)


class ControllerPolicy:
    """A built-in controller as a policy at the agent's rate: ``name`` (``"ofsmc_do"``, ``"lq"``, ...) designed for
    the environment's nominal model and torque limit with the agent's sample time, optionally behind the
    energy swing-up supervisor. The design is the full-state one on the nominal model fed the observation's
    (on a rig: filtered) rates, with the environment's torque limit for the balance law alone; the swing-up
    supervisor takes the builder's default limit (``build_swingup`` has no torque-limit argument; the
    environment clips to its own), so on the QUBE presets it does not swing up (docs/envs.md). The pendulum angle
    is unwrapped across steps, as an encoder counts it; call
    :meth:`reset` at the start of every episode."""

    def __init__(self, env: Any, name: str = "ofsmc_do", *, swingup: bool = False) -> None:
        from furutalab.control.controllers import build
        from furutalab.control.swingup import build_swingup

        e = getattr(env, "unwrapped", env)
        dt = e.physics_steps_per_step * 1e-3
        p = e.b.base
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
    """Run one episode of ``policy`` (reset first when it has ``reset()``) from ``env.reset(seed=seed)`` until it
    terminates or is truncated (``env`` needs a ``TimeLimit``: ``gymnasium.make``); returns its total reward and
    whether it ended terminated."""
    obs, _ = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    total, term, trunc = 0.0, False, False
    while not (term or trunc):
        obs, r, term, trunc, _ = env.step(policy(obs))
        total += float(r)
    return total, bool(term)


class SpinningPolicy:
    """The policy a gamed swing-up reward pays for: pump the pendulum's energy (:func:`pendulum_energy
    <furutalab.control.swingup.pendulum_energy>`, 0 upright) towards ``energy_ratio m g l`` above upright, so it
    keeps spinning, with at most ``pump`` of the torque limit, the arm held near the centre by a PD term (``kp``,
    ``kd`` of the torque limit per rad, rad/s). The rewards of docs/envs.md must score it below the reference
    swing-up."""

    def __init__(self, env: Any, energy_ratio: float = 0.3, *, gain: float = 20.0, pump: float = 0.3,
                 kp: float = 1.0, kd: float = 0.05) -> None:  # fmt: skip
        e = getattr(env, "unwrapped", env)
        p = e.b.base
        self.p, self.target = p, energy_ratio * p.m * p.g * p.l
        self.gain, self.limit = gain, e.limit
        self.pump, self.kp, self.kd = pump * e.limit, kp * e.limit, kd * e.limit
        self.scale = 1.0 / e.limit if e.normalize else 1.0

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        from furutalab.control.swingup import pendulum_energy

        th, ph, thd, phd = state_from_obs(obs)
        en = float(pendulum_energy(self.p, ph, phd))
        pump = np.clip(self.gain * (self.target - en) * np.tanh(phd * np.cos(ph) / 0.1), -self.pump, self.pump)
        u = np.clip(pump - self.kp * th - self.kd * thd, -self.limit, self.limit)
        return np.array([u * self.scale], dtype=np.float32)
