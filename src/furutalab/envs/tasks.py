"""The tasks' fixed settings, without the compiled core: what the registry needs, so that ``import
furutalab.envs`` (which registers the tasks with Gymnasium) loads neither numba nor the kernels; they load with
the first environment made (docs/envs.md).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Task", "TASKS", "VERSION"]

#: the tasks' version (``furutalab/Balance-v2`` ...)
VERSION = "v2"


@dataclass(frozen=True)
class Task:
    """A task's fixed settings.

    Parameters
    ----------
    name : str
        ``"Balance"``, ``"SwingUp"`` or ``"SwingUpBalance"``.
    hanging : bool
        Whether episodes start hanging (else near upright).
    horizon_s : float
        The episode's horizon [s].
    default_rate_hz : float
        The agent's default rate [Hz].

    Examples
    --------
    >>> t = TASKS["SwingUpBalance"]
    >>> round(t.horizon_s * t.default_rate_hz)  # the registry's max_episode_steps
    2000
    """

    name: str
    hanging: bool
    horizon_s: float
    default_rate_hz: float = 100.0


TASKS = {
    "Balance": Task("Balance", False, 5.0),
    "SwingUp": Task("SwingUp", True, 10.0),
    "SwingUpBalance": Task("SwingUpBalance", True, 20.0),
}
