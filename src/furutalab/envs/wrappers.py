"""Wrappers for sim-to-real training (docs/envs.md, "Sim-to-real"): an action limiter near the arm's stops and an
observation/action history."""

from __future__ import annotations

from collections import deque
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from furutalab.envs.batch import THETA_MAX
from furutalab.errors import ParameterError

__all__ = ["ArmLimitActionLimiter", "HistoryObservation"]


class ArmLimitActionLimiter(gymnasium.Wrapper):
    """Keep a policy off the arm's stops by scaling down the actions that push the arm further out.

    With the arm's predicted angle ``theta_p = theta + lookahead theta'`` (the observation's angle and rate) past
    ``start``, an action pushing further out is scaled down linearly to zero at ``stop``; past ``stop`` it
    becomes a full push back towards the centre. Actions towards the centre pass unchanged.

    Parameters
    ----------
    env : gymnasium.Env
        A furutalab task (its observation's first two entries are ``cos theta, sin theta``, the fifth ``theta'``).
    start : float
        Where the scaling starts [rad].
    stop : float
        Where an outward action reaches zero [rad] (default: the arm limit ``3 pi / 4`` minus 0.1 rad).
    lookahead : float
        The prediction horizon [s].

    Examples
    --------
    >>> import gymnasium as gym
    >>> import furutalab.envs
    >>> env = ArmLimitActionLimiter(gym.make("furutalab/Balance-v2"), start=0.5, stop=1.0)
    >>> _ = env.reset(seed=0)
    >>> env.limit([1.0])  # the arm at the centre: unchanged
    array([1.], dtype=float32)
    """

    def __init__(self, env: gymnasium.Env, start: float = 0.4 * np.pi, stop: float = THETA_MAX - 0.1,
                 lookahead: float = 0.25) -> None:  # fmt: skip
        super().__init__(env)
        if not 0 < start < stop or lookahead < 0:
            raise ParameterError(f"ArmLimitActionLimiter needs 0 < start < stop and lookahead >= 0, got "
                                 f"start={start:g}, stop={stop:g}, lookahead={lookahead:g}")  # fmt: skip
        box = env.action_space
        assert isinstance(box, spaces.Box)
        self.start, self.stop, self.lookahead, self.full = float(start), float(stop), float(lookahead), box.high
        self._obs = np.zeros(6)

    def reset(self, **kwargs: Any) -> tuple[Any, dict]:
        """Reset the wrapped environment.

        Parameters
        ----------
        **kwargs : Any
            ``seed`` and ``options`` of :meth:`gymnasium.Env.reset`.

        Returns
        -------
        tuple
            ``(observation, info)``.
        """
        obs, info = self.env.reset(**kwargs)
        self._obs = np.asarray(obs, dtype=np.float64)
        return obs, info

    def limit(self, action: Any) -> np.ndarray:
        """The limited action for the last observation.

        Parameters
        ----------
        action : array_like of shape (1,)
            The policy's action.

        Returns
        -------
        ndarray, shape (1,)
            The action passed on (float32).
        """
        a = np.asarray(action, dtype=np.float32).reshape(1).copy()
        o = self._obs
        th = float(np.arctan2(o[1], o[0]) + self.lookahead * o[4])
        if abs(th) >= self.stop:
            return (-np.sign(th) * self.full).astype(np.float32)
        if abs(th) > self.start and np.sign(a[0]) == np.sign(th):
            a *= (self.stop - abs(th)) / (self.stop - self.start)
        return a

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict]:
        """Step the wrapped environment with the limited action.

        Parameters
        ----------
        action : array_like of shape (1,)
            The policy's action.

        Returns
        -------
        tuple
            Gymnasium's ``(observation, reward, terminated, truncated, info)``.
        """
        obs, r, term, trunc, info = self.env.step(self.limit(action))
        self._obs = np.asarray(obs, dtype=np.float64)
        return obs, r, term, trunc, info


class HistoryObservation(gymnasium.Wrapper):
    """The observation with past observations and actions appended (for delays and unobserved lags).

    Newest first; at the start of an episode the first observation is repeated and the actions are zeros.

    Parameters
    ----------
    env : gymnasium.Env
        An environment with Box observation and action spaces.
    n_obs : int
        Observations in the stacked observation (the current one included), >= 1.
    n_actions : int
        Past actions appended (clipped to the action space), >= 0.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import furutalab.envs
    >>> env = HistoryObservation(gym.make("furutalab/Balance-v2"), n_obs=3, n_actions=2)
    >>> env.reset(seed=0)[0].shape  # 3 observations of 6, 2 actions of 1
    (20,)
    """

    def __init__(self, env: gymnasium.Env, n_obs: int = 2, n_actions: int = 1) -> None:
        super().__init__(env)
        if int(n_obs) < 1 or int(n_actions) < 0:
            raise ParameterError(f"HistoryObservation needs n_obs >= 1 and n_actions >= 0, got {n_obs}, {n_actions}")
        o, a = env.observation_space, env.action_space
        assert isinstance(o, spaces.Box) and isinstance(a, spaces.Box)
        self.n_obs, self.n_actions = int(n_obs), int(n_actions)
        lo = np.concatenate([np.tile(o.low, self.n_obs), np.tile(a.low, self.n_actions)]).astype(np.float32)
        hi = np.concatenate([np.tile(o.high, self.n_obs), np.tile(a.high, self.n_actions)]).astype(np.float32)
        self.observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self._obs: deque[np.ndarray] = deque(maxlen=self.n_obs)
        self._act: deque[np.ndarray] = deque(maxlen=max(self.n_actions, 1))
        self._zero = np.zeros(a.shape, dtype=np.float32)
        self._alo, self._ahi = a.low, a.high

    def _stack(self) -> np.ndarray:
        acts = list(self._act)[: self.n_actions]
        return np.concatenate([*self._obs, *acts]).astype(np.float32)

    def reset(self, **kwargs: Any) -> tuple[Any, dict]:
        """Reset the wrapped environment.

        Parameters
        ----------
        **kwargs : Any
            ``seed`` and ``options`` of :meth:`gymnasium.Env.reset`.

        Returns
        -------
        tuple
            ``(observation, info)``.
        """
        obs, info = self.env.reset(**kwargs)
        for _ in range(self.n_obs):
            self._obs.appendleft(np.asarray(obs, dtype=np.float32))
        for _ in range(self.n_actions):
            self._act.appendleft(self._zero)
        return self._stack(), info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict]:
        """Step the wrapped environment.

        Parameters
        ----------
        action : array_like of shape (1,)
            The policy's action.

        Returns
        -------
        tuple
            Gymnasium's ``(observation, reward, terminated, truncated, info)``.
        """
        obs, r, term, trunc, info = self.env.step(action)
        self._obs.appendleft(np.asarray(obs, dtype=np.float32))
        if self.n_actions:
            self._act.appendleft(np.clip(np.asarray(action, dtype=np.float32).reshape(self._zero.shape),
                                         self._alo, self._ahi))  # fmt: skip
        return self._stack(), r, term, trunc, info
