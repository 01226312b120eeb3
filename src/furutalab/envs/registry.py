"""Registration of the tasks with Gymnasium, and their factories (the registry's entry points).

``furutalab/Balance-v2``, ``furutalab/SwingUp-v2``, ``furutalab/SwingUpBalance-v2`` make a :class:`FurutaEnv`
(:func:`gymnasium.make`) or a :class:`~furutalab.envs.vector.FurutaVectorEnv` (:func:`gymnasium.make_vec` with
``vectorization_mode="vector_entry_point"``); ``furutalab/Real-v1`` wraps a hardware device (docs/envs.md).
"""

from __future__ import annotations

from typing import Any

import gymnasium

from furutalab.envs.tasks import TASKS, VERSION

__all__ = ["register_envs"]


def _single(task: str) -> Any:
    def make(**kwargs: Any) -> Any:
        from furutalab.envs.core import FurutaEnv  # the compiled core loads with the first environment

        return FurutaEnv(task, **kwargs)

    return make


def _vector(task: str) -> Any:
    def make(num_envs: int = 1, **kwargs: Any) -> Any:
        from furutalab.envs.vector import FurutaVectorEnv

        return FurutaVectorEnv(task, num_envs, **kwargs)

    return make


def register_envs() -> None:
    """Register the tasks with Gymnasium (the package's ``gymnasium.envs`` entry point).

    ``furutalab/Balance-v2``, ``furutalab/SwingUp-v2`` and ``furutalab/SwingUpBalance-v2`` (with
    ``max_episode_steps``: Gymnasium's ``TimeLimit`` truncates) and ``furutalab/Real-v1`` (a hardware device).
    The ``-v1`` tasks are retired (their swing-up rewards paid for spinning): Gymnasium's ``make`` names ``-v2``."""
    for name, t in TASKS.items():
        env_id = f"furutalab/{name}-{VERSION}"
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id, entry_point=f"furutalab.envs.registry:make_{name.lower()}",
                vector_entry_point=f"furutalab.envs.registry:make_{name.lower()}_vector",
                max_episode_steps=round(t.horizon_s * t.default_rate_hz),
            )  # fmt: skip
    if "furutalab/Real-v1" not in gymnasium.registry:
        gymnasium.register(id="furutalab/Real-v1", entry_point="furutalab.envs.real:FurutaRealEnv")


make_balance, make_swingup, make_swingupbalance = (_single(t) for t in TASKS)
make_balance_vector, make_swingup_vector, make_swingupbalance_vector = (_vector(t) for t in TASKS)
