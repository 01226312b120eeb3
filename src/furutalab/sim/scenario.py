"""The scenario of a simulation: start state, duration, control period, sub-steps, limits and disturbances, and
its TOML form (``furutalab simulate --scenario``; docs/simulation.md)."""

from __future__ import annotations

import math
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from furutalab._validate import array, integer, real_scalar, replace_fields
from furutalab.errors import ParameterError
from furutalab.plant.disturbances import Disturbance, Profile, Step, Tap, from_dict, tabulate

__all__ = ["Scenario"]


@dataclass(frozen=True)
class Scenario:
    """What to simulate: initial state, duration, sampling, disturbances and the actuator limit.

    Parameters
    ----------
    x0 : sequence of 4 floats
        Initial state ``[theta, phi, theta_dot, phi_dot]`` [rad, rad/s].
    t_final : float
        Duration [s]; an integer multiple of ``dt``.
    dt : float
        Control period [s] (the paper's 1 ms).
    substeps : int
        RK4 sub-steps per control period (the plant step is ``dt / substeps``).
    disturbances : tuple
        :class:`~furutalab.plant.disturbances.Step`, :class:`~furutalab.plant.disturbances.Tap` or
        :class:`~furutalab.plant.disturbances.Profile` torques.
    torque_limit : float
        The actuator's torque limit [N m]; 4 N m is the simulated rig's motor (docs/rig.md).
    fall_angle : float or None
        A run whose wrapped ``|phi|`` exceeds this [rad] gets status ``"fell"``; None disables.
    name : str
        Label.
    seed : int
        Seed of any randomness in the run (stored in the result's metadata).
    """

    x0: tuple[float, float, float, float] = (0.0, 0.37, 0.0, 0.0)
    t_final: float = 10.0
    dt: float = 1e-3
    substeps: int = 4
    disturbances: tuple[Disturbance, ...] = ()
    torque_limit: float = 4.0
    fall_angle: float | None = math.pi / 2
    name: str = ""
    seed: int = 0

    def __post_init__(self) -> None:
        x0 = array("Scenario.x0", self.x0, (4,))
        object.__setattr__(self, "x0", tuple(float(v) for v in x0))
        dt = real_scalar("Scenario.dt", self.dt, positive=True)
        tf = real_scalar("Scenario.t_final", self.t_final, positive=True)
        n = round(tf / dt)
        if n < 1 or abs(n * dt - tf) > 1e-9 * max(tf, 1.0):
            raise ParameterError(f"Scenario.t_final must be an integer multiple of dt = {dt}, got {tf}")
        integer("Scenario.substeps", self.substeps, minimum=1)
        real_scalar("Scenario.torque_limit", self.torque_limit, positive=True)
        if self.fall_angle is not None:
            real_scalar("Scenario.fall_angle", self.fall_angle, positive=True)
        integer("Scenario.seed", self.seed, minimum=0)
        if isinstance(self.disturbances, (str, bytes, dict)) or not isinstance(self.disturbances, Sequence):
            raise ParameterError(
                "Scenario.disturbances must be a sequence of Step, Tap or Profile (empty for none), "
                f"got {type(self.disturbances).__name__} {self.disturbances!r}"
            )
        dist = tuple(self.disturbances)
        for d in dist:
            if not isinstance(d, (Step, Tap, Profile)):
                raise ParameterError(f"Scenario.disturbances must hold Step, Tap or Profile, got {d!r}")
            start = getattr(d, "t_start", 0.0)
            if start >= tf:
                raise ParameterError(
                    f"a disturbance starting at t_start = {start} s is never applied in a run of t_final = {tf} s"
                )
        object.__setattr__(self, "disturbances", dist)

    @property
    def n_steps(self) -> int:
        """Number of control periods."""
        return round(self.t_final / self.dt)

    def replace(self, **changes: Any) -> Scenario:
        """Copy with some fields changed (validated again).

        Parameters
        ----------
        **changes
            Field name -> new value.

        Returns
        -------
        Scenario
            The new scenario.
        """
        return replace_fields(self, changes)

    def disturbance_table(self) -> NDArray[np.float64]:
        """Sub-step averages of the disturbance torques.

        Returns
        -------
        ndarray, shape (n_steps * substeps, 2)
            Arm and pendulum torque [N m], averaged over each RK4 sub-step.
        """
        m = self.n_steps * self.substeps
        edges = np.arange(m + 1) * (self.dt / self.substeps)
        return tabulate(self.disturbances, edges.astype(np.float64))

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-ready dict (profiles are recorded by name only).

        Returns
        -------
        dict
            Field name -> value, as :meth:`from_dict` reads it.
        """
        return {
            "x0": list(self.x0),
            "t_final": self.t_final,
            "dt": self.dt,
            "substeps": self.substeps,
            "disturbances": [d.to_dict() for d in self.disturbances],
            "torque_limit": self.torque_limit,
            "fall_angle": self.fall_angle,
            "name": self.name,
            "seed": self.seed,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Scenario:
        """Build from a dict such as a TOML table.

        Parameters
        ----------
        data : dict
            Field names -> values; ``phi0`` [rad] may stand in for ``x0``; ``disturbances`` a list of tables.

        Returns
        -------
        Scenario
            The checked scenario.
        """
        d = dict(data)
        names = {f.name for f in fields(cls)}
        if "phi0" in d:
            if "x0" in d:
                raise ParameterError("give either x0 or phi0 in a scenario, not both")
            d["x0"] = (0.0, real_scalar("phi0", d.pop("phi0")), 0.0, 0.0)
        unknown = sorted(set(d) - names)
        if unknown:
            raise ParameterError(f"unknown scenario key(s) {unknown}; known: {sorted(names | {'phi0'})}")
        if "disturbances" in d:
            items = d["disturbances"]
            if not isinstance(items, (list, tuple)):
                raise ParameterError(
                    "disturbances must be a list of tables ([[disturbances]] in TOML, one per disturbance), "
                    f"got {type(items).__name__} {items!r}"
                )
            d["disturbances"] = tuple(x if isinstance(x, (Step, Tap, Profile)) else from_dict(x) for x in items)
        return cls(**d)

    @classmethod
    def from_toml(cls, path: str | Path) -> Scenario:
        """Read a scenario file: top-level keys as in :meth:`from_dict`, ``[[disturbances]]`` tables.

        Parameters
        ----------
        path : path
            The TOML file (README, "A scenario file").

        Returns
        -------
        Scenario
            The checked scenario.
        """
        p = Path(path)
        try:
            data = tomllib.loads(p.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ParameterError(f"scenario file {str(p)!r} does not exist") from None
        except IsADirectoryError:
            raise ParameterError(f"scenario file {str(p)!r} is a directory") from None
        except UnicodeDecodeError:
            raise ParameterError(f"scenario file {str(p)!r} is not UTF-8 text (a TOML file is)") from None
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"scenario file {str(p)!r} is not valid TOML: {exc}") from None
        if "scenario" in data:
            if set(data) != {"scenario"} or not isinstance(data["scenario"], dict):
                raise ParameterError(
                    f"scenario file {str(p)!r}: with a [scenario] table, nothing may stand beside it, "
                    f"got {sorted(set(data) - {'scenario'})}"
                )
            data = data["scenario"]
        return cls.from_dict(data)

    def memory_bytes(self, *, n_signals: int = 0, runs: int = 1, record_every: int = 1) -> int:
        """Memory a simulation of this scenario allocates [bytes].

        The disturbance table (two torques per sub-step) and the records (state, measurements, torque and
        signals per recorded sample and run).

        Parameters
        ----------
        n_signals : int
            The controller's logged signals.
        runs : int
            Runs of a batch.
        record_every : int
            Every how many samples a batch records.

        Returns
        -------
        int
            Bytes.
        """
        table = self.n_steps * self.substeps * 2 * 8
        records = runs * (self.n_steps // record_every + 1) * (4 + 4 + 3 + n_signals) * 8
        return int(table + records)
