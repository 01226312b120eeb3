"""The runs of a spec through the compiled batch engine, and each run's metrics (docs/campaigns.md, "Results").

One implementation of "a campaign's run" serves the campaign chunks, the uncertainty radius and the worst-case
search, so the analyses run the campaign's own problem: its plant or rig, friction, disturbance group, starts and
per-run noise seeds.
"""

from __future__ import annotations

import functools
import json
from typing import Any

import numpy as np

from furutalab.campaign.spec import PARAMS, STATES, Spec, group_values, parse_spec

__all__ = ["run_seeds", "controller_of", "simulate_runs", "metrics", "run_chunk", "OUTCOMES"]

#: the ``outcome`` column's values
OUTCOMES = ("caught", "fell", "neither")


def run_seeds(seed: int, lo: int, hi: int) -> np.ndarray:
    """The rig sensor-noise seeds of runs ``lo .. hi - 1`` of a campaign: ``seed * 2**32 + run``.

    They are distinct for every (campaign seed, run id); ``simulate(rig, ctrl, scenario.replace(seed=s))``
    replays a run.

    Parameters
    ----------
    seed : int
        The campaign's seed (``Spec.seed``, in [0, 2**21)).
    lo, hi : int
        The run ids ``lo .. hi - 1``.

    Returns
    -------
    ndarray of int64, shape (hi - lo,)
        One seed per run.

    Examples
    --------
    >>> run_seeds(1, 0, 3).tolist()
    [4294967296, 4294967297, 4294967298]
    """
    return (np.int64(seed) << np.int64(32)) + np.arange(lo, hi, dtype=np.int64)


@functools.lru_cache(maxsize=16)
def _controller(spec_json: str, index: int) -> Any:
    from furutalab.control.blocks import BLK_SAT
    from furutalab.control.controllers import build
    from furutalab.control.tuned import parse_balance
    from furutalab.plant.params import PendulumParams
    from furutalab.plant.rig_file import load_rig

    spec = parse_spec(json.loads(spec_json))
    c = spec.controllers[index]
    if spec.plant in ("nominal", "linear"):
        ctrl = build(c["name"], PendulumParams.preset("paper"), dt=spec.dt, torque_limit=c.get("torque_limit"))
    else:
        rig = load_rig(spec.plant, "plant")
        opts = {}
        if "balance" in c:  # a tuned balance law (a design file's, docs/tuning.md)
            opts = parse_balance(c["balance"], c["design"]).options(c.get("torque_limit", rig.hardware.torque_limit))
        ctrl = build(c["name"], rig.params, dt=spec.dt, rig=rig.hardware, torque_limit=c.get("torque_limit"), **opts)
    sat = c.get("saturation", True)
    if sat is not True:  # the design's weights stay; only the software limit changes (false: none)
        for b, code in enumerate(ctrl.codes):
            if code == BLK_SAT:
                ctrl.par[ctrl.poff[b]] = 1e12 if sat is False else float(sat)
    return ctrl


def controller_of(spec: Spec, index: int) -> Any:
    """The built controller of ``spec.controllers[index]`` (designed on the spec's plant; cached per process).

    On the ``nominal`` and ``linear`` plants it is designed for the paper's parameters, on a rig preset for that
    rig (with the entry's tuned balance law, if any); a ``saturation`` entry replaces the software torque limit.

    Parameters
    ----------
    spec : Spec
        The campaign.
    index : int
        The entry's index in ``spec.controllers``.

    Returns
    -------
    furutalab.control.controllers.BuiltinController
        The controller, shared by every call with the same spec content and index in this process.
    """
    return _controller(json.dumps(spec.data, sort_keys=True), index)


def _scenario(spec: Spec, group: tuple[float, ...]) -> Any:
    from furutalab.plant.disturbances import Step, Tap
    from furutalab.sim.simulate import Scenario

    dist: list[Any] = []
    for d, v in zip(spec.disturbances, group[: len(spec.disturbances)], strict=True):
        if d["type"] == "tap":
            dist.append(
                Tap(d.get("axis", "pendulum"), float(d.get("t_start", 1.0)), float(v), float(d.get("width", 0.02)))
            )
        else:
            dist.append(Step(d.get("axis", "pendulum"), float(d.get("t_start", 1.0)), float(v), d.get("t_end")))
    sc = Scenario(t_final=spec.t_final, dt=spec.dt, substeps=spec.substeps,
                  disturbances=tuple(dist))  # fmt: skip
    if spec.plant == "linear":  # no fall on a linear plant: a run is judged by where it ends
        sc = sc.replace(fall_angle=None)
    return sc


def _plants(spec: Spec, t_c: float | None, errors: np.ndarray) -> tuple[list[Any], Any]:
    """One plant (or rig) per run from the relative parameter errors, and the friction to pass beside them."""
    from furutalab.plant.friction import ArmFriction
    from furutalab.plant.params import PendulumParams
    from furutalab.plant.rig import Rig
    from furutalab.plant.rig_file import load_rig

    rig = None if spec.plant in ("nominal", "linear") else load_rig(spec.plant, "plant")
    base = PendulumParams.preset("paper") if rig is None else rig.params
    hw, friction = (None if rig is None else rig.hardware), None
    if t_c is not None:
        if hw is not None:
            kind = hw.friction.kind if hw.friction is not None else "tanh"
            hw = hw.replace(friction=ArmFriction(kind, T_c=t_c) if t_c > 0 else None)
        elif t_c > 0:
            friction = ArmFriction("tanh", T_c=t_c)
    from furutalab.plant.model import linearize

    plants: list[Any] = []
    for e in errors:
        p = base.replace(**{k: getattr(base, k) * (1.0 + e[i]) for i, k in enumerate(PARAMS) if e[i] != 0.0})
        plants.append(linearize(p) if spec.plant == "linear" else p if hw is None else Rig(p, hw))
    return plants, friction


def simulate_runs(
    spec: Spec,
    controller: int,
    group: int,
    x0: np.ndarray,
    errors: np.ndarray,
    seeds: np.ndarray,
    *,
    record_every: int | None = None,
) -> tuple[Any, Any]:
    """Simulate runs of ``spec`` for one controller entry and disturbance group, through the batch engine.

    Each run has its own start, relative parameter errors (its plant or rig is the spec's with those errors) and
    noise seed; the plant, friction, disturbances, run length and saturation are the spec's.

    Parameters
    ----------
    spec : Spec
        The campaign.
    controller : int
        The entry's index in ``spec.controllers``.
    group : int
        The disturbance group's index in :func:`furutalab.campaign.spec.group_values`.
    x0 : ndarray, shape (n, 4)
        The start states in the order of :data:`furutalab.campaign.spec.STATES` [rad, rad, rad/s, rad/s].
    errors : ndarray, shape (n, 7)
        The relative parameter errors in the order of :data:`furutalab.campaign.spec.PARAMS`.
    seeds : ndarray of int, shape (n,)
        The rig sensor-noise seeds (:func:`run_seeds`).
    record_every : int, optional
        Record every this many samples; by default about 200 records per run.

    Returns
    -------
    b : furutalab.sim.results.BatchResult
        The runs' records (``b.t`` (m,) [s], ``b.x`` (n, m, 4), ``b.u`` (n, m) [N m], ``b.status`` (n,)).
    sc : furutalab.sim.simulate.Scenario
        The scenario they ran (no fall angle on the linear plant).

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab.campaign.spec import parse_spec
    >>> spec = parse_spec({"controllers": ["lq"], "plant": "linear", "t_final": 0.5})
    >>> x0 = np.array([[0.0, 0.1, 0.0, 0.0], [0.0, 0.3, 0.0, 0.0]])
    >>> b, sc = simulate_runs(spec, 0, 0, x0, np.zeros((2, 7)), run_seeds(0, 0, 2))
    >>> b.x.shape, b.u.shape, sc.n_steps
    ((2, 251, 4), (2, 251), 500)
    >>> metrics(spec, b, sc)["outcome"].tolist()  # the 0.3 rad start has not settled after 0.5 s
    ['caught', 'neither']
    """
    from furutalab.sim.simulate import simulate_batch

    values = group_values(spec)[group]
    t_c = float(values[-1]) if "friction" in spec.data else None
    plants, friction = _plants(spec, t_c, errors)
    sc = _scenario(spec, values)
    sat = spec.controllers[controller].get("saturation", True)
    if sat is not True and spec.plant in ("nominal", "linear"):  # the plant-side limit follows the software one
        sc = sc.replace(torque_limit=1e12 if sat is False else max(float(sat), sc.torque_limit))
    rec = max(1, sc.n_steps // 200) if record_every is None else record_every
    ctrl = controller_of(spec, controller)
    b = simulate_batch(plants, ctrl, sc, x0=x0, record_every=rec, friction=friction, seeds=seeds)
    return b, sc


def _settling(t: np.ndarray, phi: np.ndarray, band: float) -> np.ndarray:
    """Per run the first recorded time after which |phi| stays within ``band`` (NaN if it never does)."""
    out_ = np.abs(phi) >= band
    last = np.where(out_.any(axis=1), phi.shape[1] - 1 - np.argmax(out_[:, ::-1], axis=1), -1)
    ts = np.full(phi.shape[0], np.nan)
    settled = (last + 1 < phi.shape[1]) & ~np.isnan(phi[:, -1])
    ts[settled] = t[last[settled] + 1]
    return ts


def metrics(spec: Spec, b: Any, sc: Any) -> dict[str, np.ndarray]:
    """Per-run metrics of a batch (the Parquet schema's result columns, docs/campaigns.md, "Results").

    A run is ``caught`` when it ran to the end (status ``ok``) with ``|phi| < spec.success_band``,
    ``|theta| < spec.arm_band`` and both rates below ``20 * spec.success_band`` at the end; it ``fell`` when its
    status is ``fell`` or ``diverged``; otherwise its outcome is ``neither``.

    Parameters
    ----------
    spec : Spec
        The campaign (its success bands).
    b : furutalab.sim.results.BatchResult
        The runs (:func:`simulate_runs`).
    sc : furutalab.sim.simulate.Scenario
        The scenario they ran (its ``dt`` and ``fall_angle``).

    Returns
    -------
    dict of str to ndarray
        One value per run: ``status`` (str), ``outcome`` (one of :data:`OUTCOMES`), ``caught`` (bool),
        ``t_fall_s`` (when ``|phi|`` first passed the fall angle, NaN unless it fell) [s], ``settle_s`` (from when
        ``|phi|`` stays within the band, NaN if never) [s], ``phi_peak_rad``, ``phi_p2p_rad``, ``theta_peak_rad``,
        ``phi_end_rad``, ``theta_end_rad`` [rad], ``phi_dot_end_rad_s``, ``theta_dot_end_rad_s`` [rad/s],
        ``u_peak_Nm`` [N m] and ``effort_N2m2s`` (the integral of u^2 over the records) [N^2 m^2 s].
    """
    from furutalab.sim.metrics import wrap_angle

    phi = wrap_angle(b.x[:, :, 1])
    status = np.asarray(b.status).astype(str)
    end = b.x[:, -1, :]
    ok = status == "ok"
    rest = (np.abs(end[:, 3]) < 20 * spec.success_band) & (np.abs(end[:, 2]) < 20 * spec.success_band)
    caught = ok & (np.abs(wrap_angle(end[:, 1])) < spec.success_band) & (np.abs(end[:, 0]) < spec.arm_band) & rest
    fell = (status == "fell") | (status == "diverged")
    fall = sc.fall_angle if sc.fall_angle is not None else np.inf
    over = np.abs(phi) > fall
    t_fall = np.where(over.any(axis=1), b.t[np.argmax(over, axis=1)], np.nan)
    u = b.u
    dt_rec = sc.dt * b.record_every
    return {
        "status": status,
        "outcome": np.where(caught, OUTCOMES[0], np.where(fell, OUTCOMES[1], OUTCOMES[2])),
        "caught": caught,
        "t_fall_s": np.where(fell, t_fall, np.nan),
        "settle_s": _settling(b.t, phi, spec.success_band),
        "phi_peak_rad": np.nanmax(np.abs(phi), axis=1),
        "phi_p2p_rad": np.nanmax(phi, axis=1) - np.nanmin(phi, axis=1),
        "theta_peak_rad": np.nanmax(np.abs(b.x[:, :, 0]), axis=1),
        "phi_end_rad": wrap_angle(end[:, 1]),
        "theta_end_rad": end[:, 0],
        "phi_dot_end_rad_s": end[:, 3],
        "theta_dot_end_rad_s": end[:, 2],
        "u_peak_Nm": np.nanmax(np.abs(u), axis=1),
        "effort_N2m2s": np.nansum(u * u, axis=1) * dt_rec,
    }


def _group_columns(spec: Spec, group: int, n: int) -> dict[str, np.ndarray]:
    values = group_values(spec)[group]
    cols = {"group": np.full(n, group, dtype=np.int64)}
    for i, d in enumerate(spec.disturbances):
        cols[f"dist{i}_{'impulse_Nms' if d['type'] == 'tap' else 'amplitude_Nm'}"] = np.full(n, float(values[i]))
    cols["T_c"] = np.full(n, float(values[-1]) if "friction" in spec.data else 0.0)
    return cols


def run_chunk(
    spec_data: dict[str, Any], lo: int, controller: int, group: int, x0: np.ndarray, errors: np.ndarray,
    threads: int = 0,
) -> bytes:  # fmt: skip
    """Run one chunk of a campaign and return its results as Parquet bytes (what a Dask worker runs).

    Parameters
    ----------
    spec_data : dict
        The campaign's ``Spec.data`` (validated again here: it is what travels to the worker).
    lo : int
        The chunk's first run id (its runs are ``lo .. lo + n - 1``; their noise seeds follow, :func:`run_seeds`).
    controller : int
        The chunk's controller entry index.
    group : int
        The chunk's disturbance group index.
    x0 : ndarray, shape (n, 4)
        The runs' start states [rad, rad, rad/s, rad/s].
    errors : ndarray, shape (n, 7)
        The runs' relative parameter errors.
    threads : int, optional
        When > 0, the number of threads the compiled engine uses (one per Dask worker process); 0 leaves it.

    Returns
    -------
    bytes
        A zstd-compressed Parquet table of n rows: ``run``, ``seed``, ``controller`` (label),
        ``controller_index``, ``group``, the group's disturbance values ``distI_impulse_Nms`` (tap) or
        ``distI_amplitude_Nm`` (step) and ``T_c`` [N m], the starts ``theta0``, ``phi0``, ``theta_dot0``,
        ``phi_dot0``, the errors ``d_J_arm`` ... ``d_b_p``, and the columns of :func:`metrics`.
    """
    import io

    import pyarrow as pa
    import pyarrow.parquet as pq

    if threads > 0:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]
    spec = parse_spec(spec_data)
    n = x0.shape[0]
    seeds = run_seeds(spec.seed, lo, lo + n)
    b, sc = simulate_runs(spec, controller, group, x0, errors, seeds)
    c = spec.controllers[controller]
    cols: dict[str, Any] = {
        "run": np.arange(lo, lo + n, dtype=np.int64),
        "seed": seeds,
        "controller": np.full(n, c["label"]),
        "controller_index": np.full(n, controller, dtype=np.int64),
        **_group_columns(spec, group, n),
        **{f"{s}0": x0[:, i] for i, s in enumerate(STATES)},
        **{f"d_{k}": errors[:, i] for i, k in enumerate(PARAMS)},
        **metrics(spec, b, sc),
    }
    buf = io.BytesIO()
    pq.write_table(pa.table(cols), buf, compression="zstd")
    return buf.getvalue()
