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
    """``num_envs`` environments of ``task`` (the keywords of :class:`~furutalab.envs.vector.FurutaVectorEnv`) with
    SB3's conventions: same-step autoreset, ``infos[i]["terminal_observation"]`` and ``"TimeLimit.truncated"``
    at an episode's end (with ``"is_success"`` and ``"termination"``)."""

    def __init__(self, task: str = "Balance", num_envs: int = 8, **kwargs: Any) -> None:
        self.venv = FurutaVectorEnv(task, num_envs, autoreset_mode=AutoresetMode.SAME_STEP, **kwargs)
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self.render_mode = None
        self._actions = np.zeros((num_envs, 1), np.float32)

    def reset(self) -> np.ndarray:
        seeds = list(self._seeds) if any(s is not None for s in self._seeds) else None
        obs, _ = self.venv.reset(seed=seeds)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs, 1)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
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
        self.venv.close()

    def _indices(self, indices: Any) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [int(indices)] if isinstance(indices, int | np.integer) else [int(i) for i in indices]

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """An attribute of the vector environment, once per requested index."""
        return [getattr(self.venv, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list[Any]:
        return [getattr(self.venv, method_name)(*args, **kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> list[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]
