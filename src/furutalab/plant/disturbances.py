"""External torques on either axis: steps, half-sine taps and arbitrary profiles.

The simulator holds each disturbance constant over one RK4 sub-step, at its **exact average over
that sub-step**. So a tap shorter than a sub-step still delivers its whole impulse: no pulse falls
between sub-steps unseen (compare python-control issue #1152).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from furutalab._validate import real_scalar
from furutalab.errors import ParameterError

__all__ = ["Step", "Tap", "Profile", "Disturbance", "tabulate", "AXES"]

AXES: dict[str, int] = {"arm": 0, "pendulum": 1}
Axis = Literal["arm", "pendulum"]


def _axis(value: object) -> int:
    if value not in AXES:
        raise ParameterError(f"axis must be one of {sorted(AXES)}, got {value!r}")
    return AXES[str(value)]


@dataclass(frozen=True)
class Step:
    """A constant torque ``amplitude`` [N m] on ``axis`` from ``t_start`` to ``t_end`` [s] (None: forever).

    Theory (how disturbances enter Eq. (1) and are averaged per sub-step): docs/simulation.md.

    Parameters
    ----------
    axis : {"arm", "pendulum"}
        The axis the torque acts on.
    t_start : float
        Start [s], >= 0.
    amplitude : float
        Torque [N m] (may be negative).
    t_end : float, optional
        End [s], > ``t_start``; ``None`` holds the step to the end of the run.

    Raises
    ------
    ParameterError
        If ``axis`` is unknown, a time is negative or not finite, or ``t_end <= t_start``.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import Step
    >>> Step("arm", t_start=1.0, amplitude=0.5, t_end=3.0).integral(np.array([0.0, 2.0, 5.0])).tolist()
    [0.0, 0.5, 1.0]
    """

    axis: Axis
    t_start: float
    amplitude: float
    t_end: float | None = None

    def __post_init__(self) -> None:
        _axis(self.axis)
        real_scalar("Step.t_start", self.t_start, nonnegative=True)
        real_scalar("Step.amplitude", self.amplitude)
        if self.t_end is not None and real_scalar("Step.t_end", self.t_end) <= self.t_start:
            raise ParameterError(f"Step.t_end must be > t_start = {self.t_start}, got {self.t_end}")

    def integral(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the integral of the torque from 0 to ``t`` [N m s].

        Parameters
        ----------
        t : ndarray
            Times [s].

        Returns
        -------
        ndarray
            The impulse delivered up to each time [N m s].
        """
        end = np.inf if self.t_end is None else self.t_end
        return self.amplitude * (np.clip(t, self.t_start, end) - self.t_start)

    def to_dict(self) -> dict[str, Any]:
        """Return the disturbance as a scenario-file table (``[[disturbances]]`` in TOML).

        Returns
        -------
        dict
            ``type`` and the fields.
        """
        return {
            "type": "step",
            "axis": self.axis,
            "t_start": self.t_start,
            "amplitude": self.amplitude,
            "t_end": self.t_end,
        }


@dataclass(frozen=True)
class Tap:
    """A half-sine torque pulse on ``axis``: ``A sin(pi (t - t_start)/width)`` for ``width`` seconds.

    Parameters
    ----------
    axis : {"arm", "pendulum"}
    t_start : float
        Start of the pulse [s].
    impulse : float
        The pulse's impulse ``2 A width / pi`` [N m s] (may be negative).
    width : float
        Duration [s]; 20 ms is a finger tap (docs/rig.md).
    """

    axis: Axis
    t_start: float
    impulse: float
    width: float = 0.02

    def __post_init__(self) -> None:
        _axis(self.axis)
        real_scalar("Tap.t_start", self.t_start, nonnegative=True)
        real_scalar("Tap.impulse", self.impulse)
        real_scalar("Tap.width", self.width, positive=True)

    @property
    def amplitude(self) -> float:
        """Peak torque [N m]."""
        return self.impulse * np.pi / (2.0 * self.width)

    def integral(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the integral of the torque from 0 to ``t`` [N m s] (exact).

        Parameters
        ----------
        t : ndarray
            Times [s].

        Returns
        -------
        ndarray
            The impulse delivered up to each time [N m s].

        Examples
        --------
        >>> import numpy as np
        >>> from furutalab import Tap
        >>> float(Tap("pendulum", t_start=0.1, impulse=0.004).integral(np.array([1.0]))[0])
        0.004
        """
        tau = np.clip(t - self.t_start, 0.0, self.width)
        return self.amplitude * self.width / np.pi * (1.0 - np.cos(np.pi * tau / self.width))

    def to_dict(self) -> dict[str, Any]:
        """Return the disturbance as a scenario-file table (``[[disturbances]]`` in TOML).

        Returns
        -------
        dict
            ``type`` and the fields.
        """
        return {
            "type": "tap",
            "axis": self.axis,
            "t_start": self.t_start,
            "impulse": self.impulse,
            "width": self.width,
        }


@dataclass(frozen=True)
class Profile:
    """An arbitrary torque ``func(t)`` [N m] on ``axis``; averaged per sub-step by 3-point Gauss-Legendre.

    ``func`` should be smooth on the scale of a sub-step; for pulses use :class:`Tap`, which is exact.

    Parameters
    ----------
    axis : {"arm", "pendulum"}
        The axis the torque acts on.
    func : callable
        ``func(t)`` [N m] of the time [s]; called on arrays of times when it accepts them, else per time.
    name : str
        A label for messages and scenario files (the function itself is not saved).

    Raises
    ------
    ParameterError
        If ``axis`` is unknown or ``func`` is not callable.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import Profile
    >>> Profile("arm", lambda t: 2.0 * t).average(np.array([0.0, 1.0, 3.0])).tolist()
    [1.0, 4.0]
    """

    axis: Axis
    func: Callable[[float], float] = field(compare=False)
    name: str = "profile"

    def __post_init__(self) -> None:
        _axis(self.axis)
        if not callable(self.func):
            raise ParameterError(f"Profile.func must be callable, got {type(self.func).__name__}")

    def average(self, edges: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the average torque over each interval ``[edges[i], edges[i+1]]``.

        Parameters
        ----------
        edges : ndarray, shape (N + 1,)
            Increasing interval edges [s].

        Returns
        -------
        ndarray, shape (N,)
            Average torques [N m] (3-point Gauss-Legendre, exact for polynomials up to degree 5).

        Raises
        ------
        ParameterError
            If ``func`` returns a non-finite torque.
        """
        a, b = edges[:-1], edges[1:]
        mid, half = 0.5 * (a + b), 0.5 * (b - a)
        nodes = np.array([-np.sqrt(0.6), 0.0, np.sqrt(0.6)])
        weights = np.array([5.0, 8.0, 5.0]) / 18.0
        out = np.zeros_like(mid)
        for xi, wi in zip(nodes, weights, strict=True):
            ts = mid + half * xi
            try:
                vals = np.asarray(self.func(ts), dtype=np.float64)
                if vals.shape != ts.shape:
                    raise ValueError
            except (TypeError, ValueError):
                vals = np.array([float(self.func(float(t))) for t in ts])
            out += wi * vals
        if not np.all(np.isfinite(out)):
            raise ParameterError(f"Profile {self.name!r}: func returned a non-finite torque")
        return out

    def to_dict(self) -> dict[str, Any]:
        """Return the disturbance as a scenario-file table (``[[disturbances]]`` in TOML).

        Returns
        -------
        dict
            ``type`` and the fields; only the name of the function, which a file cannot hold.
        """
        return {"type": "profile", "axis": self.axis, "name": self.name}


Disturbance = Step | Tap | Profile


def tabulate(disturbances: Sequence[Disturbance], edges: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the average torque on [arm, pendulum] over every sub-step ``[edges[i], edges[i+1]]``.

    This is the table the engine holds constant over each RK4 sub-step (docs/simulation.md).

    Parameters
    ----------
    disturbances : sequence of Step, Tap or Profile
        The disturbances; torques on the same axis add up.
    edges : ndarray, shape (N + 1,)
        Increasing sub-step edges [s].

    Returns
    -------
    ndarray, shape (N, 2)
        Average torques on [arm, pendulum] [N m].

    Raises
    ------
    ParameterError
        If an item is not a Step, Tap or Profile.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import Tap
    >>> from furutalab.plant.disturbances import tabulate
    >>> edges = np.linspace(0.0, 1.0, 11)
    >>> table = tabulate([Tap("pendulum", t_start=0.52, impulse=0.004, width=0.02)], edges)
    >>> round(float(table[:, 1] @ np.diff(edges)), 12)  # a tap inside one sub-step keeps its impulse
    0.004
    """
    h = np.diff(edges)
    table = np.zeros((len(h), 2))
    for d in disturbances:
        ax = AXES[d.axis]
        if isinstance(d, Profile):
            table[:, ax] += d.average(edges)
        elif isinstance(d, (Step, Tap)):
            table[:, ax] += np.diff(d.integral(edges)) / h
        else:
            raise ParameterError(f"disturbances must be Step, Tap or Profile objects, got {type(d).__name__}")
    return table


def from_dict(data: dict[str, Any]) -> Disturbance:
    """Build a :class:`Step` or :class:`Tap` from a scenario-file table."""
    if not isinstance(data, dict):
        raise ParameterError(
            f"each disturbance must be a table (TOML [[disturbances]]) with a type, got {type(data).__name__} {data!r}"
        )
    kind = data.get("type")
    rest = {k: v for k, v in data.items() if k != "type"}
    try:
        if kind == "step":
            return Step(**rest)
        if kind == "tap":
            return Tap(**rest)
    except TypeError as exc:
        raise ParameterError(f"disturbance {data!r}: {exc}") from None
    raise ParameterError(f"disturbance type must be 'step' or 'tap', got {kind!r}")
