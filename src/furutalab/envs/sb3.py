"""The native vector environment as a Stable-Baselines3 ``VecEnv`` (optional: ``pip install 'furutalab[rl]'``),
so SB3 trains on it without a ``SyncVectorEnv`` or ``DummyVecEnv`` in between (docs/envs.md).

Examples
--------
>>> from furutalab.envs.sb3 import FurutaSB3VecEnv  # doctest: +SKIP
>>> from stable_baselines3 import PPO  # doctest: +SKIP
>>> PPO("MlpPolicy", FurutaSB3VecEnv("Balance", 8)).learn(10_000)  # doctest: +SKIP
"""

from __future__ import annotations

from typing import Any

import numpy as np

from furutalab.errors import MissingDependencyError

try:
    from stable_baselines3.common.vec_env import VecEnv
except ImportError as exc:  # pragma: no cover - depends on the extra
    raise MissingDependencyError("the SB3 adapter needs stable-baselines3: pip install 'furutalab[rl]'") from exc

from gymnasium.vector import AutoresetMode

from furutalab.envs.vector import FurutaVectorEnv

__all__ = ["FurutaSB3VecEnv"]


class FurutaSB3VecEnv(VecEnv):
    """``num_envs`` environments of one task with SB3's conventions.

    Same-step autoreset, ``infos[i]["terminal_observation"]`` and ``"TimeLimit.truncated"`` at an episode's end
    (with ``"is_success"`` and ``"termination"``).

    Parameters
    ----------
    task : {"Balance", "SwingUp", "SwingUpBalance"}
        The task.
    num_envs : int
        The number of sub-environments.
    **kwargs : Any
        The other keywords of :class:`~furutalab.envs.vector.FurutaVectorEnv` (not ``autoreset_mode``).
    """

    def __init__(self, task: str = "Balance", num_envs: int = 8, **kwargs: Any) -> None:
        self.venv = FurutaVectorEnv(task, num_envs, autoreset_mode=AutoresetMode.SAME_STEP, **kwargs)
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self.render_mode = None
        self._actions = np.zeros((num_envs, 1), np.float32)

    def reset(self) -> np.ndarray:
        """Reset every sub-environment (with the seeds of SB3's ``seed()``, if set).

        Returns
        -------
        ndarray, shape (num_envs, 6)
            The observations.
        """
        seeds = list(self._seeds) if any(s is not None for s in self._seeds) else None
        obs, _ = self.venv.reset(seed=seeds)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Store the actions for :meth:`step_wait`.

        Parameters
        ----------
        actions : ndarray, shape (num_envs, 1)
            The actions.
        """
        self._actions = np.asarray(actions).reshape(self.num_envs, 1)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        """Step every sub-environment with the stored actions.

        Returns
        -------
        obs : ndarray, shape (num_envs, 6)
            The observations (a finished episode's sub-environment already reset).
        rewards : ndarray of float32, shape (num_envs,)
            The rewards.
        dones : ndarray of bool, shape (num_envs,)
            The episodes that ended (terminated or truncated).
        infos : list of dict
            Per sub-environment; at an episode's end ``terminal_observation``, ``TimeLimit.truncated``,
            ``is_success`` and ``termination``.
        """
        obs, rew, term, trunc, info = self.venv.step(self._actions)
        done = term | trunc
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if done.any():
            fin = info["final_info"]
            for i in np.flatnonzero(done):
                infos[i] = {"terminal_observation": info["final_obs"][i], "TimeLimit.truncated": bool(trunc[i]),
                            "is_success": bool(fin["is_success"][i]), "termination": fin["termination"][i]}  # fmt: skip
        return obs, rew.astype(np.float32), done, infos

    def close(self) -> None:
        """Close the vector environment."""
        self.venv.close()

    def _indices(self, indices: Any) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [int(indices)] if isinstance(indices, int | np.integer) else [int(i) for i in indices]

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """An attribute of the vector environment, once per requested index.

        Parameters
        ----------
        attr_name : str
            The attribute.
        indices : int or sequence of int, optional
            Sub-environments (default all).

        Returns
        -------
        list
            The value, once per index.
        """
        return [getattr(self.venv, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        """Set an attribute of the vector environment (shared by every sub-environment).

        Parameters
        ----------
        attr_name : str
            The attribute.
        value : Any
            Its value.
        indices : int or sequence of int, optional
            Ignored: the attribute is the batch's.
        """
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list[Any]:
        """Call a method of the vector environment, once per requested index.

        Parameters
        ----------
        method_name : str
            The method.
        *args : Any
            Its positional arguments.
        indices : int or sequence of int, optional
            Sub-environments (default all).
        **kwargs : Any
            Its keyword arguments.

        Returns
        -------
        list
            The results, once per index.
        """
        return [getattr(self.venv, method_name)(*args, **kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        """Whether the sub-environments are wrapped in ``wrapper_class``: never (there are no wrappers).

        Parameters
        ----------
        wrapper_class : type
            A Gymnasium wrapper class.
        indices : int or sequence of int, optional
            Sub-environments (default all).

        Returns
        -------
        list of bool
            False, once per index.
        """
        return [False for _ in self._indices(indices)]

    def get_images(self) -> list[np.ndarray | None]:
        """No images (the adapter does not render).

        Returns
        -------
        list of None
            One None per sub-environment.
        """
        return [None for _ in range(self.num_envs)]
