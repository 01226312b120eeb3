"""The paper's experiments as data: a registry of named comparisons, and the code that runs them.

Each :class:`Experiment` names a scenario, the controllers compared on it, the metrics reported, and
the figure it reproduces. :func:`run_experiment` designs every controller for the given parameters,
simulates them on the same plant and scenario, and writes the figure and metrics table.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._io import atomic_write_text
from .controllers import CONTROLLER_NAMES, build
from .disturbances import Tap
from .errors import ParameterError
from .friction import ArmFriction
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
    steady_from : float, optional
        Start of the "steady" window for peak-to-peak and offset metrics [s].
    friction : ArmFriction, optional
        Coulomb friction of the plant's arm joint.
    make_scenario : callable, optional
        ``params -> Scenario`` for experiments whose scenario depends on the plant (the tap impulses are
        calibrated on the LQ baseline of the given parameters); then ``scenario`` is ignored.
    """

    id: str
    title: str
    figure: str
    scenario: Scenario | None
    controllers: tuple[str, ...]
    metrics: tuple[str, ...]
    steady_from: float | None = None
    friction: ArmFriction | None = None
    make_scenario: Callable[[PendulumParams], Scenario] | None = None

    def scenario_for(self, params: PendulumParams) -> Scenario:
        """The scenario to run with ``params``."""
        if self.make_scenario is not None:
            return self.make_scenario(params)
        assert self.scenario is not None
        return self.scenario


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

#: Peak pendulum deflections the paper's taps produce (Section 4.1: "0.05 rad near 2 sec and 0.1 rad near
#: 3.5 sec"), read as the peak deflection under the LQ baseline on the nominal plant [rad].
TAP_DEFLECTIONS = ((2.0, 0.05), (3.5, 0.10))
TAP_WIDTH = 0.02


def tap_deflection_per_impulse(params: PendulumParams, *, width: float = TAP_WIDTH) -> float:
    """Peak |phi| [rad] per N m s of a half-sine pendulum tap under the default LQ, from upright rest.

    The loop is linear for small taps, so one small probe tap gives the ratio. Calibrated once for the
    paper's plant with :data:`furutalab.lq.DEFAULT_Q`: 14.96 rad/(N m s), so the Fig. 8 taps are
    3.342e-3 and 6.683e-3 N m s (the design note's heavier LQ gives 18.60 and 2.687e-3/5.375e-3; a test
    keeps this note in step with the code). Each impulse is calibrated on its own; the second tap
    arrives while the first has not quite died out, so its measured peak differs slightly.
    """
    probe = 1e-4
    sc = Scenario(x0=(0.0, 0.0, 0.0, 0.0), t_final=1.5, disturbances=(Tap("pendulum", 0.1, probe, width),))
    r = simulate(params, build("lq", params), sc)
    return float(np.max(np.abs(r.x[:, 1])) / probe)


def tap_scenario(params: PendulumParams, *, t_final: float = 8.0) -> Scenario:
    """Fig. 8: two pendulum taps, impulses calibrated so the LQ baseline deflects 0.05 and 0.10 rad."""
    k = tap_deflection_per_impulse(params)
    taps = tuple(Tap("pendulum", t0, defl / k, TAP_WIDTH) for t0, defl in TAP_DEFLECTIONS)
    return Scenario(x0=(0.0, 0.0, 0.0, 0.0), t_final=t_final, disturbances=taps, name="fig08_taps")


EXPERIMENTS: dict[str, Experiment] = {
    "fig07_initial": Experiment(
        id="fig07_initial",
        title="Regulation from phi(0) = 0.37 rad, nominal nonlinear plant",
        figure="Fig. 7",
        scenario=Scenario(x0=(0.0, 0.37, 0.0, 0.0), t_final=8.0, dt=1e-3, substeps=4, name="fig07_initial"),
        controllers=("lq", "ofsmc", "ofsmc_do"),
        metrics=_FIG07_METRICS,
    ),
    "fig08_taps": Experiment(
        id="fig08_taps",
        title="Two pendulum taps (0.05 rad at 2.0 s, 0.10 rad at 3.5 s under LQ), nominal plant",
        figure="Fig. 8",
        scenario=None,
        make_scenario=tap_scenario,
        controllers=("lq", "ofsmc", "ofsmc_do"),
        metrics=(
            "tap1_phi_peak_rad",
            "tap2_phi_peak_rad",
            "tap2_phi_settling_s",
            "theta_max_abs_rad",
            "theta_p2p_rad",
            "theta_offset_rad",
            "u_peak_nm",
            "u_tv_nm",
        ),
        steady_from=6.0,
    ),
    "friction": Experiment(
        id="friction",
        title="Coulomb friction T_c = 0.1 N m (Karnopp, T_s = 0.12 N m) on the arm, phi(0) = 0.05 rad",
        figure="Fig. 3 / Section 3.2",
        scenario=Scenario(x0=(0.0, 0.05, 0.0, 0.0), t_final=12.0, name="friction"),
        friction=ArmFriction("karnopp", T_c=0.10, T_s=0.12),
        controllers=("lq", "lq_fc", "ofsmc", "ofsmc_fc", "ofsmc_do", "ofsmc_do_fc"),
        metrics=("theta_p2p_rad", "theta_offset_rad", "phi_p2p_rad", "u_tv_nm"),
        steady_from=6.0,
    ),
}


def experiment_metrics(result: SimResult, scenario: Scenario, *, steady_from: float | None = None) -> dict[str, Any]:
    """:func:`furutalab.metrics.summarize` plus the tap metrics: peak |phi| within 1 s after each tap
    (``tap<i>_phi_peak_rad``) and the settling time after it (``tap<i>_phi_settling_s``, 2 % of the peak)."""
    from .metrics import settling_time, summarize, wrap_angle

    m: dict[str, Any] = summarize(result, steady_from=steady_from)
    taps = [d for d in scenario.disturbances if isinstance(d, Tap)]
    phi = wrap_angle(result.x[:, 1])
    for i, tap in enumerate(taps, start=1):
        end = taps[i].t_start if i < len(taps) else result.t[-1] + 1.0
        w = (result.t >= tap.t_start) & (result.t < min(end, tap.t_start + 1.0))
        seg = (result.t >= tap.t_start) & (result.t < end)
        m[f"tap{i}_phi_peak_rad"] = float(np.max(np.abs(phi[w])))
        m[f"tap{i}_phi_settling_s"] = settling_time(result.t[seg], phi[seg]) - tap.t_start
    return m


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
    sc = exp.scenario_for(p)
    results: dict[str, SimResult] = {}
    rows: dict[str, dict[str, float]] = {}
    for n in names:
        ctrl = build(n, p, dt=sc.dt, torque_limit=sc.torque_limit)
        r = simulate(p, ctrl, sc, friction=exp.friction)
        results[n] = r
        m = experiment_metrics(r, sc, steady_from=exp.steady_from)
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
