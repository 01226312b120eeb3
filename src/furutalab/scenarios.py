"""The paper's experiments as data: a registry of named comparisons, and the code that runs them.

Each :class:`Experiment` names a scenario, the controllers compared on it, the metrics reported, and
the figure it reproduces. :func:`run_experiment` designs every controller for the given parameters,
simulates them on the same plant and scenario, and writes the figure and metrics table.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ._io import atomic_write_text
from .controllers import CONTROLLER_NAMES, build
from .errors import ParameterError
from .params import PendulumParams
from .simulate import Scenario, SimResult, simulate

__all__ = ["Experiment", "ExperimentResult", "EXPERIMENTS", "run_experiment", "metrics_table"]


@dataclass(frozen=True)
class Experiment:
    """One of the paper's comparisons.

    Attributes
    ----------
    id : str
        Stable identifier (``"fig07_initial"``), also the key in ``results.json``.
    title, figure : str
        Human title and the paper's figure it reproduces.
    scenario : Scenario
    controllers : tuple of str
        Controller names (:data:`furutalab.controllers.CONTROLLER_NAMES`), compared on the same plant.
    metrics : tuple of str
        Metric names (from :func:`furutalab.metrics.summarize`) shown in the table.
    """

    id: str
    title: str
    figure: str
    scenario: Scenario
    controllers: tuple[str, ...]
    metrics: tuple[str, ...]
    steady_from: float | None = None


@dataclass(frozen=True)
class ExperimentResult:
    """Results of :func:`run_experiment`: one :class:`SimResult` and one metrics dict per controller."""

    experiment: Experiment
    results: dict[str, SimResult]
    metrics: dict[str, dict[str, float]]
    files: dict[str, Path] = field(default_factory=dict)


_FIG07_METRICS = (
    "phi_overshoot_pct",
    "phi_settling_s",
    "theta_settling_s",
    "u_peak_nm",
    "theta_max_abs_rad",
    "u_tv_nm",
)

EXPERIMENTS: dict[str, Experiment] = {
    "fig07_initial": Experiment(
        id="fig07_initial",
        title="Regulation from phi(0) = 0.37 rad, nominal nonlinear plant",
        figure="Fig. 7",
        scenario=Scenario(x0=(0.0, 0.37, 0.0, 0.0), t_final=8.0, dt=1e-3, substeps=4, name="fig07_initial"),
        controllers=("lq", "ofsmc"),
        metrics=_FIG07_METRICS,
    ),
}


def metrics_table(rows: dict[str, dict[str, float]], keys: Sequence[str]) -> str:
    """A fixed-width text table, one row per controller."""
    head = "controller  " + "  ".join(f"{k:>18s}" for k in keys)
    lines = [head] + [f"{name:10s}  " + "  ".join(f"{m[k]:18.4g}" for k in keys) for name, m in rows.items()]
    return "\n".join(lines)


def _csv(rows: dict[str, dict[str, float]], keys: Sequence[str]) -> str:
    out = ["controller," + ",".join(keys)]
    out += [name + "," + ",".join(f"{m[k]:.6g}" for k in keys) for name, m in rows.items()]
    return "\n".join(out) + "\n"


def run_experiment(
    experiment: str | Experiment,
    params: PendulumParams | None = None,
    *,
    controllers: Sequence[str] | None = None,
    out_dir: str | Path | None = None,
) -> ExperimentResult:
    """Run one registered experiment: design each controller for ``params``, simulate, tabulate, plot.

    Parameters
    ----------
    experiment : str or Experiment
        An id of :data:`EXPERIMENTS` or an :class:`Experiment`.
    params : PendulumParams, optional
        Plant and design model (default: the ``"paper"`` preset).
    controllers : sequence of str, optional
        Override the experiment's controller list.
    out_dir : path, optional
        If given, writes ``<id>.png``, ``<id>_metrics.csv`` and one ``<id>_<controller>.npz`` per run.
    """
    if isinstance(experiment, str):
        if experiment not in EXPERIMENTS:
            raise ParameterError(f"experiment must be one of {sorted(EXPERIMENTS)}, got {experiment!r}")
        exp = EXPERIMENTS[experiment]
    else:
        exp = experiment
    p = PendulumParams.preset("paper") if params is None else params
    names = tuple(exp.controllers if controllers is None else controllers)
    for n in names:
        if n not in CONTROLLER_NAMES:
            raise ParameterError(f"controllers must be among {CONTROLLER_NAMES}, got {n!r}")
    sc = exp.scenario
    results: dict[str, SimResult] = {}
    rows: dict[str, dict[str, float]] = {}
    for n in names:
        ctrl = build(n, p, dt=sc.dt, torque_limit=sc.torque_limit)
        r = simulate(p, ctrl, sc)
        results[n] = r
        m: dict[str, Any] = r.metrics()
        rows[n] = {k: float(m[k]) for k in exp.metrics}
    files: dict[str, Path] = {}
    if out_dir is not None:
        from .plots import plot_results

        d = Path(out_dir)
        d.mkdir(parents=True, exist_ok=True)
        for n, r in results.items():
            files[f"run_{n}"] = r.save(d / f"{exp.id}_{n}.npz")
        files["metrics"] = atomic_write_text(d / f"{exp.id}_metrics.csv", _csv(rows, exp.metrics))
        fig = plot_results(list(results.values()), path=d / f"{exp.id}.png", title=f"{exp.figure}: {exp.title}")
        files["figure"] = d / f"{exp.id}.png"
        import matplotlib.pyplot as plt

        plt.close(fig)
    return ExperimentResult(experiment=exp, results=results, metrics=rows, files=files)
