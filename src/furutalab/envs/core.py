"""The registered Gymnasium tasks (docs/envs.md). Gymnasium is an optional extra: ``pip install 'furutalab[gym]'``.

Every agent step holds the action for ``physics_steps_per_step`` whole 1 ms physics periods.

* Observation ``[cos theta, sin theta, cos phi, sin phi, theta', phi']`` (rates in rad/s, clipped to
  ``+-RATE_MAX``), ``phi = 0`` upright: the true state on the nominal plant; on a rig the encoder angles (quantised,
  noisy) through the paper's sensor filter.
* Action: in ``[-1, 1]`` of the torque limit (``normalize_actions=False``: the torque in N m); clipped; a NaN or
  a wrong shape is refused.
* Reward, termination and ``info`` (``state``, ``is_success``, ``termination``): docs/envs.md, "Rewards".
  Truncation is Gymnasium's ``TimeLimit`` (``max_episode_steps`` in the registry).

Examples
--------
>>> import gymnasium as gym
>>> import furutalab.envs
>>> env = gym.make("furutalab/Balance-v2")
>>> env.spec.max_episode_steps, env.metadata["render_fps"]
(500, 100.0)
>>> obs, info = env.reset(seed=0)
>>> obs.shape, sorted(info)
((6,), ['state'])
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from furutalab.envs.batch import Batch
from furutalab.envs.kernels import CAUSES, RATE_MAX
from furutalab.envs.tasks import VERSION
from furutalab.errors import DimensionError, FurutalabError, ParameterError

__all__ = ["FurutaEnv", "ResetNeededError", "observation_space", "check_action", "VERSION"]


class ResetNeededError(FurutalabError, gymnasium.error.ResetNeeded):
    """``step()`` or ``render()`` before ``reset()``."""


def observation_space() -> spaces.Box:
    """The observation space of every task.

    Returns
    -------
    gymnasium.spaces.Box
        ``[cos theta, sin theta, cos phi, sin phi, theta', phi']`` (float32), the rates within ``+-RATE_MAX``
        rad/s.

    Examples
    --------
    >>> observation_space().high
    array([ 1.,  1.,  1.,  1., 50., 50.], dtype=float32)
    """
    hi = np.array([1, 1, 1, 1, RATE_MAX, RATE_MAX], dtype=np.float32)
    return spaces.Box(-hi, hi, dtype=np.float32)


def check_action(action: Any) -> float:
    """The one number of an action; a wrong shape or a non-finite value is refused.

    Parameters
    ----------
    action : float or array_like of shape (1,)
        The agent's action.

    Returns
    -------
    float
        Its value.

    Raises
    ------
    DimensionError
        If it is not one number.
    ParameterError
        If it is NaN or infinite.

    Examples
    --------
    >>> check_action(np.array([0.5], dtype=np.float32))
    0.5
    """
    if type(action) is np.ndarray and action.shape == (1,):
        v = float(action[0])
    else:
        a = np.asarray(action)
        if a.shape not in ((), (1,)) or not (np.issubdtype(a.dtype, np.number) or a.dtype == np.bool_):
            raise DimensionError(f"action must be one number of shape (1,), got shape {a.shape} ({a.dtype})")
        v = float(a.reshape(-1)[0])
    if not math.isfinite(v):
        raise ParameterError(f"action must be finite, got {v}")
    return v


class FurutaEnv(gymnasium.Env):
    """One Furuta pendulum task (see the module docstring); registered as ``furutalab/<Task>-v2``.

    Parameters
    ----------
    task : {"Balance", "SwingUp", "SwingUpBalance"}
        The task.
    rig : str, optional
        A rig preset (``"paper-rig"``, ``"qube-servo-3"``, ...); None: the nominal plant.
    agent_rate_hz : float, optional
        The agent's rate, 50 to 1000 Hz dividing 1 kHz (default 100 Hz).
    normalize_actions : bool
        Actions in ``[-1, 1]`` of the torque limit (default), else in N m.
    domain_randomization : dict, optional
        ``{field: (lo, hi)}`` drawn at every reset (docs/envs.md, "Domain randomisation").
    render_mode : {None, "rgb_array", "human"}
        What :meth:`render` does: return a frame, or show it in a window (every step).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 100.0}

    def __init__(
        self, task: str = "Balance", *, rig: str | None = None, agent_rate_hz: float | None = None,
        normalize_actions: bool = True, domain_randomization: dict[str, Any] | None = None,
        render_mode: str | None = None,
    ) -> None:  # fmt: skip
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ParameterError(f"render_mode must be None, 'rgb_array' or 'human', got {render_mode!r}")
        self.b = Batch(task, 1, rig=rig, agent_rate_hz=agent_rate_hz, domain_randomization=domain_randomization)
        self.metadata = {**type(self).metadata, "render_fps": self.b.rate_hz}
        self.observation_space = observation_space()
        self.normalize = bool(normalize_actions)
        a = 1.0 if self.normalize else self.b.limit
        self.action_space = spaces.Box(-a, a, shape=(1,), dtype=np.float32)
        self.render_mode = render_mode
        self._all = np.ones(1, dtype=np.bool_)
        self._started = False

    @property
    def task(self) -> str:
        """The task's name."""
        return self.b.task.name

    @property
    def limit(self) -> float:
        """The torque limit [N m]."""
        return self.b.limit

    @property
    def physics_steps_per_step(self) -> int:
        """The 1 ms physics periods per agent step."""
        return self.b.nphys

    @property
    def horizon(self) -> int:
        """The task's horizon [agent steps] (the registry's ``max_episode_steps`` at 100 Hz)."""
        return self.b.horizon

    @property
    def state(self) -> np.ndarray:
        """The true state ``[theta, phi, theta', phi']``."""
        return self.b.X[0].copy()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict]:
        """Start an episode: draw the randomised plant, then the start state.

        Parameters
        ----------
        seed : int, optional
            Seeds the environment's generator (the randomisation and the counter-based draws).
        options : dict, optional
            ``{"x0": [theta, phi, theta', phi']}`` overrides the drawn start [rad, rad/s].

        Returns
        -------
        observation : ndarray, shape (6,)
            The first observation.
        info : dict
            ``state`` (the true state) and, with randomisation, ``randomized`` (the drawn values).
        """
        super().reset(seed=seed)
        b = self.b
        if seed is not None or not b.seeded[0]:
            b.seed(0, self.np_random)
        drawn = b.draw(0, self.np_random)
        x0 = None
        if options and "x0" in options:
            x0 = np.asarray(options["x0"], dtype=np.float64).reshape(1, -1)
            if x0.shape != (1, 4) or not np.all(np.isfinite(x0)):
                raise ParameterError(f"options['x0'] must be 4 finite numbers [theta, phi, theta', phi'], got {x0}")
        b.reset(self._all, x0)
        self._started = True
        info: dict[str, Any] = {"state": b.X[0].copy()}
        if b.dr:
            info["randomized"] = drawn
        return b.OBS[0].copy(), info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        """Hold the action for ``physics_steps_per_step`` periods.

        Parameters
        ----------
        action : array_like of shape (1,)
            In ``[-1, 1]`` of the torque limit (or N m without normalised actions); clipped.

        Returns
        -------
        observation : ndarray, shape (6,)
            The next observation.
        reward : float
            In [0, 1] per step (SwingUp's success adds the steps left of the horizon).
        terminated : bool
            The episode ended (success, fall, arm limit, divergence).
        truncated : bool
            Always False here (Gymnasium's ``TimeLimit`` truncates).
        info : dict
            ``state``, ``is_success`` and ``termination`` (the cause, "" while running).
        """
        if not self._started:
            raise ResetNeededError("call reset() before step()")
        v = check_action(action)
        b = self.b
        b.U[0] = min(max(v if self.normalize else v / b.limit, -1.0), 1.0)
        b.step(self._all)
        cause = int(b.OUT[0, 1])
        if self.render_mode == "human":
            self.render()
        info = {"state": b.X[0].copy(), "is_success": bool(b.OUT[0, 2]), "termination": CAUSES[cause]}
        return b.OBS[0].copy(), float(b.OUT[0, 0]), cause != 0, False, info

    def render(self) -> Any:
        """Draw the current state.

        Returns
        -------
        ndarray or None
            The frame, ``(H, W, 3)`` uint8 (``rgb_array``); None (``human``: the window is updated).
        """
        from furutalab.envs.render import draw, show

        if not self._started:
            raise ResetNeededError("call reset() before render()")
        if self.render_mode is None:
            raise ParameterError("render() needs render_mode='rgb_array' or 'human', got render_mode=None")
        frame = draw(self.b.X[0], self.b.params[0])
        if self.render_mode == "human":
            show(frame)
            return None
        return frame
