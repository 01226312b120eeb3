"""The paper's experiments as data: a registry of named comparisons, and the code that runs them.

Each :class:`Experiment` names a scenario, the controllers compared on it, the metrics reported, and
the figure it reproduces. :func:`run_experiment` designs every controller for the given parameters,
simulates them on the same plant and scenario, and writes the figure and metrics table.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from furutalab._io import atomic_write_text
from furutalab.control.controllers import CONTROLLER_NAMES, build
from furutalab.errors import ParameterError
from furutalab.plant.disturbances import Tap
from furutalab.plant.friction import ArmFriction
from furutalab.plant.params import PendulumParams
from furutalab.plant.rig import WaterTip
from furutalab.sim.metrics import aggregate
from furutalab.sim.simulate import Scenario, SimResult, simulate

__all__ = ["Experiment", "ExperimentResult", "EXPERIMENTS", "run_experiment", "metrics_table"]


@dataclass(frozen=True)
class Experiment:
    """One of the paper's comparisons (Section 4, Figs. 7-11; docs/claims.md).

    Parameters
    ----------
    id : str
        Stable identifier (``"fig07_initial"``), also the key in ``results.json``.
    title, figure : str
        Human title and the paper's figure it reproduces.
    scenario : Scenario or None
        The scenario every controller runs (None when ``make_scenario`` builds it).
    controllers : tuple of str
        Controller names (:data:`furutalab.control.controllers.CONTROLLER_NAMES`), compared on the same plant.
    metrics : tuple of str
        Metric names (from :func:`furutalab.sim.metrics.summarize`) shown in the table.
    steady_from : float, optional
        Start of the "steady" window for peak-to-peak and offset metrics [s].
    friction : ArmFriction, optional
        Coulomb friction of the plant's arm joint.
    make_scenario : callable, optional
        ``params -> Scenario`` for experiments whose scenario depends on the plant (the tap impulses are
        calibrated on the LQ baseline of the given parameters); then ``scenario`` is ignored.
    rig : str, optional
        A rig preset (:data:`furutalab.plant.rig.RIG_PRESETS`): the experiment runs on the simulated hardware,
        over several noise realisations (seeds), with controllers built for that rig.
    payload : WaterTip, optional
        A payload on the pendulum tip (the water tip of Fig. 11).
    swingup : bool
        The controllers start with the energy swing-up and catch into the named balance law; on a rig each
        seed also draws the start angle phi(0) = pi +- U(0.01, 0.05) rad.
    plant_error : dict, optional
        Nominal experiments: relative errors of the simulated plant against the design model, by field of
        PendulumParams (``{"J_arm": -0.08}``: the plant's arm inertia is 8 % below the model's).

    Examples
    --------
    >>> from furutalab import PendulumParams
    >>> from furutalab.paper.experiments import EXPERIMENTS
    >>> exp = EXPERIMENTS["fig07_initial"]
    >>> exp.figure, exp.controllers
    ('Fig. 7', ('lq', 'ofsmc', 'ofsmc_do'))
    >>> exp.plant_for(PendulumParams.preset("paper")) == PendulumParams.preset("paper")  # no model error
    True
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
    rig: str | None = None
    payload: Any = None
    swingup: bool = False
    plant_error: dict[str, float] | None = None

    def plant_for(self, params: PendulumParams) -> PendulumParams:
        """Return the simulated plant: ``params`` with :attr:`plant_error` applied.

        Parameters
        ----------
        params : PendulumParams
            The design model (the controllers are still designed for it).

        Returns
        -------
        PendulumParams
            ``params`` with each field of ``plant_error`` scaled by ``1 + error``.
        """
        if not self.plant_error:
            return params
        return params.replace(**{k: getattr(params, k) * (1.0 + e) for k, e in self.plant_error.items()})

    def scenario_for(self, params: PendulumParams) -> Scenario:
        """Return the scenario to run with ``params``.

        Parameters
        ----------
        params : PendulumParams
            The design model (tap impulses are calibrated on it).

        Returns
        -------
        Scenario
            ``make_scenario(params)``, or the fixed ``scenario``.
        """
        if self.make_scenario is not None:
            return self.make_scenario(params)
        assert self.scenario is not None
        return self.scenario


@dataclass(frozen=True)
class ExperimentResult:
    """Results of :func:`run_experiment`.

    Parameters
    ----------
    experiment : Experiment
        The experiment that was run (with any controller override).
    results : dict
        One representative :class:`SimResult` per controller (the first seed).
    metrics, spread : dict
        Per controller, the mean and the standard deviation of each metric over the runs (spread 0 for a
        deterministic nominal experiment).
    runs : int
        Number of runs (noise realisations) per controller.
    files : dict of str to pathlib.Path
        The files written (figure, metrics CSV, one ``.npz`` per controller), by kind.
    notes : tuple of str
        What a reader must know to read the numbers (for example a friction compensator given the plant's
        exact Coulomb torque: perfect knowledge).
    """

    experiment: Experiment
    results: dict[str, SimResult]
    metrics: dict[str, dict[str, float]]
    spread: dict[str, dict[str, float]] = field(default_factory=dict)
    runs: int = 1
    files: dict[str, Path] = field(default_factory=dict)
    notes: tuple[str, ...] = ()


_FIG07_METRICS = (
    "phi_overshoot_pct",
    "phi_settling_s",
    "theta_settling_s",
    "u_peak_nm",
    "theta_max_abs_rad",
    "u_tv_nm",
    "phi_p2p_rad",
    "theta_p2p_rad",
)

#: Peak pendulum deflections the paper's taps produce (Section 4.1: "0.05 rad near 2 sec and 0.1 rad near
#: 3.5 sec"), read as the peak deflection under the LQ baseline on the nominal plant [rad].
TAP_DEFLECTIONS = ((2.0, 0.05), (3.5, 0.10))
TAP_WIDTH = 0.02


def tap_deflection_per_impulse(params: PendulumParams, *, width: float = TAP_WIDTH) -> float:
    """Peak |phi| [rad] per N m s of a half-sine pendulum tap under the default LQ, from upright rest.

    The loop is linear for small taps, so one small probe tap gives the ratio. Calibrated once for the
    paper's plant with :data:`furutalab.control.lq.DEFAULT_Q`: 14.96 rad/(N m s), so the Fig. 8 taps are
    3.342e-3 and 6.683e-3 N m s (the heavier LQ of docs/ofsmc.md gives 18.60 and 2.687e-3/5.375e-3; a test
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


def rig_tap_scenario(params: PendulumParams) -> Scenario:
    """Fig. 12: the two Fig. 8 impulses, 2 s apart (t = 2 s and 4 s), on the rig (5 sub-steps)."""
    k = tap_deflection_per_impulse(params)
    taps = tuple(
        Tap("pendulum", t0, defl / k, TAP_WIDTH) for t0, (_, defl) in zip((2.0, 4.0), TAP_DEFLECTIONS, strict=True)
    )
    return Scenario(x0=(0.0, 0.0, 0.0, 0.0), t_final=7.0, substeps=5, disturbances=taps, name="fig12_rig_taps")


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
    "fig10_rig_initial": Experiment(
        id="fig10_rig_initial",
        title="phi(0) = 0.37 rad on the simulated rig (encoders, noise, delay, friction, current-mode motor)",
        figure="Fig. 10",
        scenario=Scenario(x0=(0.0, 0.37, 0.0, 0.0), t_final=8.0, substeps=5, name="fig10_rig_initial"),
        rig="paper-rig",
        controllers=("lq", "ofsmc", "ofsmc_do"),
        metrics=(
            "phi_overshoot_pct",
            "phi_settling_s",
            "theta_max_abs_rad",
            "theta_p2p_rad",
            "phi_p2p_rad",
            "u_peak_nm",
            "du_rms_nm",
        ),
        steady_from=4.0,
    ),
    "fig11_rig_water_tip": Experiment(
        id="fig11_rig_water_tip",
        title="60 g water tip (fixed mass + slosh pendulum) on the simulated rig, phi(0) = 0.1 rad",
        figure="Fig. 11",
        scenario=Scenario(x0=(0.0, 0.1, 0.0, 0.0), t_final=6.0, substeps=5, name="fig11_rig_water_tip"),
        rig="paper-rig",
        payload=WaterTip(),
        controllers=("lq", "ofsmc", "ofsmc_do"),
        metrics=("theta_p2p_rad", "phi_p2p_rad", "psi_p2p_rad", "theta_max_abs_rad", "du_rms_nm"),
        steady_from=2.0,
    ),
    "fig12_rig_taps": Experiment(
        id="fig12_rig_taps",
        title="Taps every 2 s, twice, on the simulated rig (the impulses of Fig. 8)",
        figure="Fig. 12",
        scenario=None,
        make_scenario=lambda p: rig_tap_scenario(p),
        rig="paper-rig",
        controllers=("lq", "ofsmc", "ofsmc_do"),
        metrics=(
            "tap1_phi_peak_rad",
            "tap2_phi_peak_rad",
            "tap2_phi_settling_s",
            "theta_max_abs_rad",
            "theta_p2p_rad",
            "phi_p2p_rad",
            "du_rms_nm",
        ),
        steady_from=5.0,
    ),
    "fig09_swingup": Experiment(
        id="fig09_swingup",
        title="Swing-up from the hanging position and catch, nominal plant",
        figure="Fig. 9",
        scenario=Scenario(x0=(0.0, np.pi - 0.05, 0.0, 0.0), t_final=8.0, fall_angle=None, name="fig09_swingup"),
        swingup=True,
        controllers=("lq", "ofsmc", "ofsmc_do"),
        metrics=(
            "catch_time_s",
            "swingup_settle_s",
            "success_rate",
            "theta_excursion_rad",
            "theta_final_rad",
            "u_peak_nm",
            "mode_switches",
        ),
        steady_from=6.0,
    ),
    "fig13_rig_swingup": Experiment(
        id="fig13_rig_swingup",
        title="Swing-up and catch on the simulated rig, phi(0) = pi +- 0.05 rad",
        figure="Fig. 13",
        scenario=Scenario(
            x0=(0.0, np.pi - 0.05, 0.0, 0.0), t_final=8.0, substeps=5, fall_angle=None, name="fig13_rig_swingup"
        ),
        rig="paper-rig",
        swingup=True,
        controllers=("lq", "ofsmc", "ofsmc_do"),
        metrics=(
            "catch_time_s",
            "swingup_settle_s",
            "success_rate",
            "theta_excursion_rad",
            "theta_final_rad",
            "u_peak_nm",
            "mode_switches",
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
    """:func:`furutalab.sim.metrics.summarize` plus the tap metrics: peak |phi| within 1 s after each tap
    (``tap<i>_phi_peak_rad``) and the settling time after it (``tap<i>_phi_settling_s``, 2 % of the peak)."""
    from furutalab.sim.metrics import settling_time, summarize, wrap_angle

    m: dict[str, Any] = summarize(result, steady_from=steady_from)
    # one tap per instant: a strike on both links at once (the paper's setup) is one tap of the metrics
    taps = list({d.t_start: d for d in sorted((d for d in scenario.disturbances if isinstance(d, Tap)),
                                               key=lambda d: d.t_start)}.values())  # fmt: skip
    if result.status == "diverged":  # no trajectory to measure: NaN, excluded from means and counted
        nan = float("nan")
        m.update({f"tap{i}_{k}": nan for i in range(1, len(taps) + 1) for k in ("phi_peak_rad", "phi_settling_s")})
        if "mode" in result.signals:
            m.update({k: nan for k in ("catch_time_s", "swingup_settle_s", "mode_switches", "theta_excursion_rad")})
            m["success_rate"] = 0.0
        return m
    if "mode" in result.signals:
        m.update(swingup_metrics(result))
    if "psi" in result.signals:
        t_ss = result.t[-1] / 2 if steady_from is None else steady_from
        psi = result.signals["psi"][result.t >= t_ss]
        m["psi_p2p_rad"] = float(np.ptp(psi))
    phi = wrap_angle(result.x[:, 1])
    for i, tap in enumerate(taps, start=1):
        end = taps[i].t_start if i < len(taps) else result.t[-1] + 1.0
        w = (result.t >= tap.t_start) & (result.t < min(end, tap.t_start + 1.0))
        seg = (result.t >= tap.t_start) & (result.t < end)
        m[f"tap{i}_phi_peak_rad"] = float(np.max(np.abs(phi[w])))
        m[f"tap{i}_phi_settling_s"] = settling_time(result.t[seg], phi[seg]) - tap.t_start
    return m


def swingup_metrics(result: SimResult, *, band: float = 0.05) -> dict[str, float]:
    """Catch time (first switch to balance) [s], settle time (|wrap(phi)| < band for the rest of the run) [s],
    success (balancing at the end: balance mode and |wrap(phi)| < band over the last second), mode switches,
    and the arm excursion [rad]."""
    from furutalab.sim.metrics import wrap_angle

    t, mode = result.t, result.signals["mode"]
    phi = np.abs(wrap_angle(result.x[:, 1]))
    caught = np.nonzero(mode > 0.5)[0]
    out = np.nonzero(phi >= band)[0]
    settle = float(t[out[-1] + 1]) if out.size and out[-1] + 1 < t.size else (float(t[0]) if not out.size else np.inf)
    last = t >= t[-1] - 1.0
    ok = bool(np.all(mode[last] > 0.5) and np.all(phi[last] < band))
    return {
        "catch_time_s": float(t[caught[0]]) if caught.size else float("inf"),
        "swingup_settle_s": settle,
        "success_rate": float(ok),
        "mode_switches": float(np.sum(np.abs(np.diff(mode)) > 0.5)),
        "theta_excursion_rad": float(np.max(np.abs(result.x[:, 0]))),
    }


def metrics_table(
    rows: dict[str, dict[str, float]], keys: Sequence[str], spread: dict[str, dict[str, float]] | None = None
) -> str:
    """Format a fixed-width text table, one row per controller (``mean +- std`` when a spread is given).

    Parameters
    ----------
    rows : dict of str to dict of str to float
        Per controller, the metrics by name.
    keys : sequence of str
        The metrics shown, as columns.
    spread : dict of str to dict of str to float, optional
        Per controller, the standard deviation of each metric.

    Returns
    -------
    str
        The table, a header line then one line per controller.

    Examples
    --------
    >>> print(metrics_table({"lq": {"u_peak_nm": 3.8}}, ["u_peak_nm"]))
    controller            u_peak_nm
    lq                          3.8
    """
    w = 22 if spread else 18
    head = "controller   " + "  ".join(f"{k:>{w}s}" for k in keys)
    lines = [head]
    for name, m in rows.items():
        if spread:
            cells = [f"{m[k]:.4g} ± {spread[name][k]:.2g}" for k in keys]
        else:
            cells = [f"{m[k]:.4g}" for k in keys]
        lines.append(f"{name:11s}  " + "  ".join(f"{c:>{w}s}" for c in cells))
    return "\n".join(lines)


def _csv(rows: dict[str, dict[str, float]], keys: Sequence[str], spread: dict[str, dict[str, float]]) -> str:
    out = ["controller," + ",".join(f"{k}_mean,{k}_std" for k in keys)]
    out += [name + "," + ",".join(f"{m[k]:.6g},{spread[name][k]:.6g}" for k in keys) for name, m in rows.items()]
    return "\n".join(out) + "\n"


def run_experiment(
    experiment: str | Experiment,
    params: PendulumParams | None = None,
    *,
    controllers: Sequence[str] | None = None,
    out_dir: str | Path | None = None,
    seeds: int | None = None,
    variants: dict[str, str] | None = None,
) -> ExperimentResult:
    """Run one registered experiment: design each controller for ``params``, simulate, tabulate, plot.

    Parameters
    ----------
    experiment : str or Experiment
        An id of :data:`EXPERIMENTS` or an :class:`Experiment`.
    params : PendulumParams, optional
        Plant and design model (default: the ``"paper"`` preset, or the rig preset's parameters).
    controllers : sequence of str, optional
        Override the experiment's controller list.
    out_dir : path, optional
        If given, writes ``<id>.png``, ``<id>_metrics.csv`` and one ``<id>_<controller>.npz`` per controller
        (its first run).
    seeds : int, optional
        Noise realisations per controller on a rig (default 20; the same seeds for every controller).
        Nominal experiments are deterministic and run once.
    variants : dict, optional
        Run another controller under a label: ``{"lq": "lq_siso"}`` runs lq_siso and reports it as "lq" (the
        paper's setup, :mod:`furutalab.paper.setups`).

    Returns
    -------
    ExperimentResult
        A representative run, the metrics' means and spreads per controller, and the files written.

    Raises
    ------
    ParameterError
        If the experiment id or a controller name is unknown, or ``seeds`` is not a positive int.
    """
    from furutalab._validate import integer
    from furutalab.plant.rig import Rig
    from furutalab.sim.simulate import simulate_batch

    if isinstance(experiment, str):
        if experiment not in EXPERIMENTS:
            raise ParameterError(f"experiment must be one of {sorted(EXPERIMENTS)}, got {experiment!r}")
        exp = EXPERIMENTS[experiment]
    else:
        exp = experiment
    names = tuple(exp.controllers if controllers is None else controllers)
    alias = dict(variants or {})
    for n in (*names, *alias.values()):
        if n not in CONTROLLER_NAMES:
            raise ParameterError(f"controllers must be among {CONTROLLER_NAMES}, got {n!r}")
    rig = None
    if exp.rig is not None:
        preset = Rig.preset(exp.rig)
        rig = preset if params is None else Rig(params, preset.hardware)
        if exp.payload is not None:
            # the 3-DOF payload model takes the smooth (tanh) Coulomb friction (docs/rig.md)
            fr = rig.hardware.friction
            tanh = None if fr is None else ArmFriction("tanh", T_c=fr.T_c)
            rig = Rig(rig.params, rig.hardware.replace(friction=tanh), payload=exp.payload)
        p = rig.params
    else:
        p = PendulumParams.preset("paper") if params is None else params
    runs = 1 if rig is None else integer("seeds", 20 if seeds is None else seeds, minimum=1)
    sc = exp.scenario_for(p)
    results: dict[str, SimResult] = {}
    rows: dict[str, dict[str, float]] = {}
    spread: dict[str, dict[str, float]] = {}
    for n in names:
        kind = alias.get(n, n)
        if exp.swingup:
            from furutalab.control.swingup import build_swingup

            ctrl = build_swingup(kind, p, rig=None if rig is None else rig.hardware, dt=sc.dt, shipped=False)
        elif rig is None:
            ctrl = build(kind, p, dt=sc.dt, torque_limit=sc.torque_limit)
        else:
            ctrl = build(kind, p, dt=sc.dt, rig=rig.hardware)
        if rig is None:
            r = simulate(exp.plant_for(p), ctrl, sc, friction=exp.friction)
            results[n] = r
            per_run = [experiment_metrics(r, sc, steady_from=exp.steady_from)]
        else:
            x0 = None
            if exp.swingup:
                rng = np.random.default_rng(sc.seed)
                sgn = np.where(np.arange(runs) % 2 == 0, -1.0, 1.0)
                x0 = np.tile(np.array(sc.x0), (runs, 1))
                x0[:, 1] = np.pi + sgn * rng.uniform(0.01, 0.05, runs)
            b = simulate_batch([rig] * runs, ctrl, sc, x0=x0)
            per_run = [experiment_metrics(b.run(i), sc, steady_from=exp.steady_from) for i in range(runs)]
            results[n] = b.run(0)
        keys = (*exp.metrics, "fell_rate")
        for m in per_run:
            m["fell_rate"] = m["fell"]
        agg = {k: aggregate([m.get(k, float("nan")) for m in per_run]) for k in keys}
        rows[n] = {k: a[0] for k, a in agg.items()}
        rows[n]["diverged_runs"] = float(sum(m["diverged"] for m in per_run))
        spread[n] = {k: a[1] for k, a in agg.items()}
        spread[n]["diverged_runs"] = 0.0
    files: dict[str, Path] = {}
    if out_dir is not None:
        from furutalab.viz.plots import plot_results

        d = Path(out_dir)
        d.mkdir(parents=True, exist_ok=True)
        for n, r in results.items():
            files[f"run_{n}"] = r.save(d / f"{exp.id}_{n}.npz")
        files["metrics"] = atomic_write_text(
            d / f"{exp.id}_metrics.csv", _csv(rows, (*exp.metrics, "fell_rate"), spread)
        )
        title = f"{exp.figure}: {exp.title}" + (f" (first of {runs} seeds)" if runs > 1 else "")
        plot_results(list(results.values()), path=d / f"{exp.id}.png", title=title)
        files["figure"] = d / f"{exp.id}.png"
    notes = _notes(names, exp.friction if rig is None else rig.hardware.friction)
    return ExperimentResult(
        experiment=exp, results=results, metrics=rows, spread=spread, runs=runs, files=files, notes=notes
    )


def _notes(names: Sequence[str], friction: ArmFriction | None) -> tuple[str, ...]:
    """Label the cases of perfect knowledge: a friction compensator whose estimate is the plant's own T_c."""
    from furutalab.control.controllers import DEFAULT_T_C_HAT

    t_hat = DEFAULT_T_C_HAT  # and a rig's own T_c on a rig (furutalab.control.controllers.rig_coulomb)
    if friction is None or not any(n.endswith("_fc") for n in names):
        return ()
    if math.isclose(t_hat, friction.T_c, rel_tol=1e-9):
        return (
            f"(Friction compensation with T_c_hat = {t_hat:g} N m, the plant's own T_c: perfect knowledge; "
            "identification estimates it within its interval, see the identification section.)",
        )
    return (f"(Friction compensation with T_c_hat = {t_hat:g} N m against the plant's T_c = {friction.T_c:g} N m.)",)
