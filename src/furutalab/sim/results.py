"""Results of :func:`furutalab.sim.simulate.simulate` (:class:`SimResult`) and of
:func:`~furutalab.sim.simulate.simulate_batch` (:class:`BatchResult`), with their files (``.npz``, CSV)."""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeAlias

import numpy as np
from numpy.typing import NDArray

from furutalab._io import atomic_write, atomic_write_text
from furutalab.errors import ParameterError
from furutalab.plant.model import LinearModel
from furutalab.plant.params import PendulumParams
from furutalab.plant.rig import Rig

__all__ = ["SimResult", "BatchResult", "Plant", "plant_dict"]

#: What :func:`~furutalab.sim.simulate.simulate` runs: the nonlinear model, a linear model or a rig.
Plant: TypeAlias = PendulumParams | LinearModel | Rig


def plant_dict(plant: Plant) -> dict[str, Any]:
    """The mechanical parameters of a plant as stored in results.

    Parameters
    ----------
    plant : PendulumParams, LinearModel or Rig
        The simulated plant.

    Returns
    -------
    dict
        :meth:`PendulumParams.to_dict` (of the rig's mechanics for a rig), or ``{"linear": True, "about": ...}``.
    """
    if isinstance(plant, LinearModel):
        return {"linear": True, "about": plant.about}
    return (plant.params if isinstance(plant, Rig) else plant).to_dict()


def _jsonable(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


@dataclass(frozen=True)
class SimResult:
    """One simulated run, time-major.

    Attributes
    ----------
    t : ndarray, shape (N+1,)
        Sample times [s].
    x : ndarray, shape (N+1, 4)
        Plant state at the samples.
    y : ndarray, shape (N+1, p)
        What the controller saw (``p = 2`` encoders, 4 for a full-state baseline).
    u : ndarray, shape (N+1,)
        Torque applied over ``[t_k, t_k+1)`` [N m] (the last one is computed but not applied).
    signals : dict of str to ndarray
        The controller's named internal signals (``s``, ``zeta``, ``d_hat``, ...).
    status : {"ok", "fell", "diverged"}
    controller : str
        The controller's name.
    sensor : str
        What it measured; ``"full-state"`` marks a baseline that is not implementable on the rig.
    metadata : dict
        Parameters, scenario, controller description, package version, seed.
    """

    t: NDArray[Any]
    x: NDArray[Any]
    y: NDArray[Any]
    u: NDArray[Any]
    signals: dict[str, NDArray[Any]]
    status: str
    controller: str
    sensor: str
    metadata: dict[str, Any] = field(default_factory=dict)

    def save(self, path: str | Path) -> Path:
        """Write an ``.npz`` (arrays plus JSON metadata), atomically.

        Parameters
        ----------
        path : path
            The file (``furutalab animate`` and :meth:`load` read it).

        Returns
        -------
        Path
            ``path``.
        """
        arrays: dict[str, Any] = {"t": self.t, "x": self.x, "y": self.y, "u": self.u}
        arrays.update({f"signal:{k}": v for k, v in self.signals.items()})
        meta = {
            "status": self.status,
            "controller": self.controller,
            "sensor": self.sensor,
            "metadata": self.metadata,
        }
        arrays["metadata_json"] = np.array(json.dumps(meta, default=_jsonable))

        def write(f: Any) -> None:
            buf = io.BytesIO()
            np.savez_compressed(buf, **arrays)
            f.write(buf.getvalue())

        return atomic_write(path, write)

    @classmethod
    def load(cls, path: str | Path) -> SimResult:
        """Read a file written by :meth:`save`.

        Parameters
        ----------
        path : path
            An ``.npz`` of :meth:`save` (or of a batch run's :meth:`BatchResult.run`).

        Returns
        -------
        SimResult
            The run.
        """
        try:
            with np.load(Path(path), allow_pickle=False) as z:
                meta = json.loads(str(z["metadata_json"]))
                sig = {k.split(":", 1)[1]: z[k] for k in z.files if k.startswith("signal:")}
                return cls(
                    t=z["t"],
                    x=z["x"],
                    y=z["y"],
                    u=z["u"],
                    signals=sig,
                    status=meta["status"],
                    controller=meta["controller"],
                    sensor=meta["sensor"],
                    metadata=meta["metadata"],
                )
        except FileNotFoundError:
            raise ParameterError(f"result file {str(path)!r} does not exist") from None
        except (KeyError, ValueError, OSError, EOFError, zipfile.BadZipFile, TypeError) as exc:
            why = str(exc) or type(exc).__name__
            raise ParameterError(
                f"{str(path)!r} is not a furutalab result file (empty, truncated or other): {why}"
            ) from None

    def to_csv(self, path: str | Path) -> Path:
        """Write ``t, theta, phi, theta_dot, phi_dot, u`` and the signals as CSV, atomically.

        Parameters
        ----------
        path : path
            The CSV file (a header line; s, rad, rad/s, N m).

        Returns
        -------
        Path
            ``path``.
        """
        cols = [self.t[:, None], self.x, self.u[:, None]] + [v.reshape(len(self.t), -1) for v in self.signals.values()]
        header = ["t_s", "theta_rad", "phi_rad", "theta_dot_rad_s", "phi_dot_rad_s", "u_nm", *self.signals]
        buf = io.StringIO()
        np.savetxt(buf, np.hstack(cols), delimiter=",", header=",".join(header), comments="", fmt="%.10g")
        return atomic_write_text(path, buf.getvalue())

    def metrics(self) -> dict[str, float]:
        """Standard metrics (:func:`furutalab.sim.metrics.summarize`).

        Returns
        -------
        dict
            Metric name (ending in its unit) -> value.
        """
        from furutalab.sim.metrics import summarize

        return summarize(self)



@dataclass(frozen=True)
class BatchResult:
    """Many runs of one controller structure; arrays are ``(runs, N_rec, ...)``.

    ``record_every`` > 1 keeps every k-th sample only (to bound memory in large Monte Carlo runs).

    Attributes
    ----------
    t : ndarray, shape (N_rec,)
        Recorded sample times [s].
    x : ndarray, shape (runs, N_rec, 4)
        Plant states.
    y : ndarray, shape (runs, N_rec, p)
        What the controllers saw.
    u : ndarray, shape (runs, N_rec)
        Applied torques [N m].
    signals : dict of str to ndarray
        The controllers' named signals, ``(runs, N_rec, ...)``.
    status : tuple of str
        Each run's ``"ok"``, ``"fell"`` or ``"diverged"``.
    controller : str
        The controller's name.
    sensor : str
        What it measured.
    params : tuple
        Each run's plant parameters.
    x0 : ndarray, shape (runs, 4)
        Each run's start state.
    record_every : int
        Samples per record.
    metadata : dict
        Scenario, controller description, package version.
    """

    t: NDArray[Any]
    x: NDArray[Any]
    y: NDArray[Any]
    u: NDArray[Any]
    signals: dict[str, NDArray[Any]]
    status: tuple[str, ...]
    controller: str
    sensor: str
    params: tuple[PendulumParams | LinearModel, ...]
    x0: NDArray[Any]
    record_every: int
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def runs(self) -> int:
        """Number of runs."""
        return self.x.shape[0]

    @property
    def fell_rate(self) -> float:
        """Fraction of runs with status ``"fell"`` or ``"diverged"``."""
        return float(np.mean([s != "ok" for s in self.status]))

    def run(self, i: int) -> SimResult:
        """Run ``i`` as a :class:`SimResult`.

        Parameters
        ----------
        i : int
            The run's index, in ``range(runs)``.

        Returns
        -------
        SimResult
            Its records (every ``record_every``-th sample), with its parameters in the metadata.
        """
        return SimResult(
            t=self.t,
            x=self.x[i],
            y=self.y[i],
            u=self.u[i],
            signals={k: v[i] for k, v in self.signals.items()},
            status=self.status[i],
            controller=self.controller,
            sensor=self.sensor,
            metadata={**self.metadata, "run": i, "params": plant_dict(self.params[i])},
        )

    def metrics(self) -> list[dict[str, float]]:
        """:func:`furutalab.sim.metrics.summarize` of every run.

        Returns
        -------
        list of dict
            One metrics dict per run.
        """
        return [self.run(i).metrics() for i in range(self.runs)]


# ---------------------------------------------------------------------------------- simulation
