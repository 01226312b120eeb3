"""Learning environments (Gymnasium, optional: ``pip install 'furutalab[gym]'``), docs/envs.md.

``import furutalab.envs.core`` needs gymnasium; :func:`register_envs` is the package's ``gymnasium.envs`` entry
point, so ``gymnasium.make("furutalab/Balance-v2")`` works once furutalab is installed.
"""

from __future__ import annotations

from furutalab.errors import MissingDependencyError

__all__ = ["register_envs"]


def register_envs() -> None:
    """Register the furutalab tasks with Gymnasium."""
    try:
        from furutalab.envs.registry import register_envs as _register
    except ImportError as exc:
        raise MissingDependencyError("the learning environments need gymnasium: pip install 'furutalab[gym]'") from exc
    _register()


# Gymnasium 1.x no longer reads plugin entry points: importing this module registers the tasks
# (``import furutalab.envs``, or ``gymnasium.make("furutalab.envs:furutalab/Balance-v2")``).
try:
    import gymnasium as _gymnasium  # noqa: F401
except ImportError:  # pragma: no cover - without the extra the tasks are simply not registered
    pass
else:
    register_envs()
