"""Sampled-data simulation: :class:`Scenario`, :func:`simulate`, :func:`simulate_batch` and results."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from furutalab._validate import integer
from furutalab._version import __version__
from furutalab.control.blocks import N_REG
from furutalab.control.controllers import BuiltinController
from furutalab.errors import DimensionError, ParameterError, SimulationError
from furutalab.plant.friction import ArmFriction
from furutalab.plant.model import P_FRIC_KIND, LinearModel
from furutalab.plant.params import PendulumParams
from furutalab.plant.rig import Rig, rig_vector
from furutalab.plant.rig_effects import R_EXTRA
from furutalab.sim.engine import (
    SENSOR_ENCODERS,
    SENSOR_FULL,
    STATUS_DIVERGED,
    STATUS_NAMES,
    STATUS_OK,
    BatchPlant,
    BatchProgram,
    BatchRig,
    NominalPlant,
    Program,
    Records,
    RigPlant,
    Schedule,
    advance,
    is_lq_chain,
    plant_array,
    run_batch,
    run_one,
    run_one_fast,
    run_one_lq,
)
from furutalab.sim.results import BatchResult, Plant, SimResult, plant_dict
from furutalab.sim.scenario import Scenario

# Scenario, SimResult and BatchResult are importable from here too (their homes: sim.scenario, sim.results)
__all__ = ["simulate", "simulate_batch"]


def _sensor_code(sensor: str) -> int:
    if sensor == "full-state":
        return SENSOR_FULL
    if sensor == "encoders":
        return SENSOR_ENCODERS
    raise ParameterError(f"controller.sensor must be 'encoders' or 'full-state', got {sensor!r}")


def _check_plant(plant: Any) -> None:
    if not isinstance(plant, (PendulumParams, LinearModel, Rig)):
        raise ParameterError(
            "plant must be a PendulumParams, LinearModel or Rig (e.g. PendulumParams.preset('paper')), "
            f"got {type(plant).__name__} {plant!r}"
        )


def _check_controller(controller: Any) -> None:
    if not callable(getattr(controller, "reset", None)) or not callable(getattr(controller, "step", None)):
        raise ParameterError(f"controller must have reset() and step(t, y), got {type(controller).__name__}")


def _check_dt(controller: Any, scenario: Scenario) -> None:
    cdt = getattr(controller, "dt", None)
    if cdt is not None and not math.isclose(float(cdt), scenario.dt, rel_tol=1e-9):
        raise ParameterError(f"controller.dt = {cdt} s must equal Scenario.dt = {scenario.dt} s")


def _metadata(plant: Plant, scenario: Scenario, controller: Any, friction: ArmFriction | None) -> dict[str, Any]:
    return {
        "friction": None if friction is None else friction.to_dict(),
        "params": plant_dict(plant),
        "scenario": scenario.to_dict(),
        "version": __version__,
        "seed": scenario.seed,
        "controller": getattr(controller, "description", {"type": type(controller).__name__}),
    }


def _torque(value: Any, t: float) -> float:
    """A user controller's command as a float: a real number (or a one-element numeric array), finite."""
    v = value
    if isinstance(v, np.ndarray) and v.size == 1 and v.dtype.kind in "iuf":
        v = v.reshape(()).item()
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise SimulationError(
            f"controller.step must return one torque as a real number [N m], got {type(value).__name__} "
            f"{value!r} at t = {t:g} s"
        )
    u = float(v)
    if not math.isfinite(u):
        raise SimulationError(f"controller.step returned a non-finite torque {u} at t = {t:g} s")
    return u


def _check_memory(sc: Scenario, *, n_signals: int, runs: int = 1, record_every: int = 1) -> None:
    """Refuse a simulation that would allocate more than half of this machine's memory, before allocating."""
    need = sc.memory_bytes(n_signals=n_signals, runs=runs, record_every=record_every)
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        total = 16 * 2**30
    if need > total // 2:
        raise ParameterError(
            f"this simulation needs {need / 2**30:.3g} GiB ({runs} run(s) of {sc.n_steps} samples, "
            f"{sc.substeps} sub-steps, {n_signals} signals), more than half of this machine's "
            f"{total / 2**30:.3g} GiB; shorten t_final, lower substeps, or record less (record_every)"
        )


#: samples per call into the compiled loop: Ctrl-C is honoured between calls (well under a second apart)
SPAN = 50_000


def _spans(n_steps: int) -> list[tuple[int, int]]:
    """The sample ranges ``[k0, k1)`` that cover samples 0 .. n_steps in calls of at most :data:`SPAN`."""
    return [(k, min(k + SPAN, n_steps + 1)) for k in range(0, n_steps + 1, SPAN)]


def _fall(scenario: Scenario) -> float:
    return -1.0 if scenario.fall_angle is None else float(scenario.fall_angle)


def _schedule(sc: Scenario, dist: NDArray[np.float64], rec: int = 1) -> Schedule:
    """The compiled loops' time line for ``sc`` and its disturbance table (ints and floats, as compiled for)."""
    return Schedule(int(sc.n_steps), float(sc.dt), int(sc.substeps), dist, _fall(sc), int(rec))


def _program(c: BuiltinController, reg: NDArray[np.float64], sig: NDArray[np.float64]) -> Program:
    """The compiled loops' bundle of a built-in controller (its state array is updated in place)."""
    return Program(c.codes, c.par, c.poff, c.state, c.soff, c.goff, reg, sig)


#: the records a nominal loop leaves unused (a rig's motor torque and slosh angle)
_NO_RECORD = np.empty(0)


def simulate(
    plant: Plant, controller: Any, scenario: Scenario | None = None, *, friction: ArmFriction | None = None
) -> SimResult:
    """Simulate the sampled-data closed loop.

    Parameters
    ----------
    plant : PendulumParams or LinearModel
        The nonlinear plant of Eq. (1), or a linear model (integrated in the same way).
    controller : BuiltinController or object with ``reset()`` and ``step(t, y) -> u``
        Built-in controllers run in the compiled engine; any other object runs on a Python loop
        that integrates the plant with the same compiled RK4 step.
    scenario : Scenario, optional
        Default: ``Scenario()`` (phi(0) = 0.37 rad, 10 s, 1 ms, 4 RK4 sub-steps, 4 N m).
    friction : ArmFriction, optional
        Coulomb friction of the arm joint (tanh or Karnopp stick-slip); the viscous part is ``params.c``.

    Returns
    -------
    SimResult

    Raises
    ------
    SimulationError
        If the state becomes non-finite (or exceeds 1e6): the message gives the time.

    Examples
    --------
    >>> import furutalab as fl
    >>> p = fl.PendulumParams.preset("paper")
    >>> res = fl.simulate(p, fl.build("ofsmc_do", p), fl.Scenario(x0=(0, 0.37, 0, 0), t_final=8))
    >>> res.status, bool(abs(res.x[-1, 1]) < 1e-3)
    ('ok', True)
    """
    sc = Scenario() if scenario is None else scenario
    if not isinstance(sc, Scenario):
        raise ParameterError(f"scenario must be a Scenario, got {type(sc).__name__}")
    _check_plant(plant)
    _check_controller(controller)
    if isinstance(plant, Rig):
        return _simulate_rig(plant, controller, sc, friction)
    pv = plant_array(plant, friction)
    _check_dt(controller, sc)
    _check_memory(sc, n_signals=len(getattr(controller, "signal_names", ())))
    sensor = getattr(controller, "sensor", "encoders")
    scode = _sensor_code(sensor)
    ny = 4 if scode == SENSOR_FULL else 2
    n = sc.n_steps
    dist = sc.disturbance_table()
    x0 = np.array(sc.x0)
    X = np.empty((n + 1, 4))
    Y = np.empty((n + 1, ny))
    U = np.empty(n + 1)
    controller.reset()
    if isinstance(controller, BuiltinController):
        c, names = controller, controller.signal_names
        S = np.empty((n + 1, len(names)))
        sig, reg, x = np.zeros(max(len(names), 1)), np.zeros(N_REG), x0.copy()
        bundles = (NominalPlant(pv, float(sc.torque_limit), scode), _schedule(sc, dist), _program(c, reg, sig))
        out = Records(X, Y, U, S, _NO_RECORD, _NO_RECORD)
        loop = run_one
        if _is_fast(pv):
            loop = run_one_lq if is_lq_chain(c.codes, c.par, c.poff, scode) else run_one_fast
        status = _in_spans(lambda k0, k1, code: loop(x, *bundles, out, k0, k1, code), n)
        signals = {nm: S[:, i].copy() for i, nm in enumerate(names)}
    else:
        status, signals = _simulate_python(pv, controller, sc, dist, scode, X, Y, U)
    if status == "diverged":
        k = int(np.argmax(~np.isfinite(X[:, 0])))
        raise SimulationError(f"the state diverged (non-finite or > 1e6) near t = {k * sc.dt:.4f} s")
    return _result(sc, X, Y, U, signals, status, controller, sensor, _metadata(plant, sc, controller, friction))


def _is_fast(pv: NDArray[np.float64]) -> bool:
    """Whether a plant vector takes the register-resident loops: the nonlinear plant, viscous friction only."""
    from furutalab.plant.model import FRIC_NONE
    from furutalab.sim.engine import KIND_LINEAR, PK_KIND

    return bool(pv[PK_KIND] != KIND_LINEAR and pv[P_FRIC_KIND] == FRIC_NONE)


def _in_spans(call: Any, n_steps: int) -> str:
    """Run ``call(k_from, k_to, status) -> status`` over the spans of a run; the final status's name."""
    code = STATUS_OK
    for k0, k1 in _spans(n_steps):
        code = call(k0, k1, code)
        if code == STATUS_DIVERGED:
            break
    return STATUS_NAMES[code]


def _result(
    sc: Scenario, X: Any, Y: Any, U: Any, signals: dict[str, Any], status: str, controller: Any, sensor: str,
    meta: dict[str, Any],
) -> SimResult:  # fmt: skip
    return SimResult(
        t=np.arange(sc.n_steps + 1) * sc.dt,
        x=X,
        y=Y,
        u=U,
        signals=signals,
        status=status,
        controller=getattr(controller, "name", type(controller).__name__),
        sensor=sensor,
        metadata=meta,
    )


def _rig_inputs(rig: Rig, controller: Any, friction: ArmFriction | None) -> NDArray[np.float64]:
    if friction is not None:
        raise ParameterError("a Rig carries its own friction (RigParams.friction); do not pass friction= as well")
    sensor = getattr(controller, "sensor", "encoders")
    if sensor != "encoders":
        raise ParameterError(
            f"a controller with sensor={sensor!r} cannot run on the rig, which measures the two encoder angles "
            "only; build it for the rig (furutalab.build(..., rig=...): velocities from the sensor filter)"
        )
    lim = getattr(controller, "description", {}).get("torque_limit")
    have = rig.hardware.torque_limit
    if lim is not None and lim > have * (1 + 1e-9):
        raise ParameterError(
            f"controller {getattr(controller, 'name', '')!r} was built for a {lim:g} N m torque limit, but this rig's "
            f"actuator gives at most {have:.4g} N m; build it for the rig: build(name, rig.params, rig=rig.hardware)"
        )
    return plant_array(rig.params, rig.hardware.friction)


def _check_scenario_on_rig(sc: Scenario) -> None:
    if sc.torque_limit != Scenario.torque_limit:
        raise ParameterError(
            f"Scenario.torque_limit = {sc.torque_limit:g} N m does not apply on a Rig: its actuator "
            "(RigParams: K_t I_max, or the supply voltage) limits the torque; leave torque_limit at its default"
        )


def _check_substeps(rig: Rig, sc: Scenario) -> None:
    from furutalab.plant.rig import min_substeps

    _check_scenario_on_rig(sc)
    need = min_substeps(rig.hardware, sc.dt)
    if sc.substeps < need:
        raise ParameterError(
            f"Scenario.substeps must be >= {need} for this rig's actuator time constant "
            f"(RK4 step <= tau), got {sc.substeps}"
        )


def _simulate_rig(rig: Rig, controller: Any, sc: Scenario, friction: ArmFriction | None) -> SimResult:
    """The rig: sensing, DAC, delay and actuator around Eq. (1); compiled for built-in controllers."""
    from furutalab.sim.engine import payload_arg, rig_state, run_rig_one

    pv = _rig_inputs(rig, controller, friction)
    _check_dt(controller, sc)
    _check_substeps(rig, sc)
    _check_memory(sc, n_signals=len(getattr(controller, "signal_names", ())))
    rv = rig_vector(rig.hardware, sc.seed, rig.payload, rig.params)
    n = sc.n_steps
    dist = sc.disturbance_table()
    X, Y, U, TA = np.empty((n + 1, 4)), np.empty((n + 1, 2)), np.empty(n + 1), np.empty(n + 1)
    PSI = np.empty(n + 1)
    controller.reset()
    if isinstance(controller, BuiltinController):
        c, names = controller, controller.signal_names
        S = np.empty((n + 1, len(names)))
        x, pend = rig_state(np.array(sc.x0)), np.zeros(1)
        reg, sig = np.zeros(N_REG), np.zeros(max(len(names), 1))
        bundles = (RigPlant(pv, rv, 0), _schedule(sc, dist), _program(c, reg, sig), Records(X, Y, U, S, TA, PSI))
        payload = payload_arg(rv)
        status = _in_spans(lambda k0, k1, code: run_rig_one(x, pend, *bundles, k0, k1, code, payload), n)
        signals = {nm: S[:, i].copy() for i, nm in enumerate(names)}
    else:
        status, signals = _simulate_rig_python(rig, controller, sc, pv, rv, dist, X, Y, U, TA, PSI)
    if status == "diverged":
        raise SimulationError("the rig state diverged (non-finite or > 1e6)")
    signals["tau_motor"] = TA
    if rig.payload is not None:
        signals["psi"] = PSI
    meta = _metadata(rig.params, sc, controller, rig.hardware.friction)
    meta["hardware"] = rig.hardware.to_dict()
    return _result(sc, X, Y, U, signals, status, controller, "encoders", meta)


def _simulate_rig_python(
    rig: Rig, controller: Any, sc: Scenario, pv: Any, rv: Any, dist: Any, X: Any, Y: Any, U: Any, TA: Any, PSI: Any
) -> tuple[str, dict[str, NDArray[np.float64]]]:
    """The slow path on a rig, for user controllers: Python loop, the same compiled sensing and plant step."""
    from furutalab.plant.rig import NX_RIG, dac, sense
    from furutalab.sim.engine import advance_rig, fallen, fell_inside, payload_arg

    n = sc.n_steps
    x = np.zeros(NX_RIG)
    x[:4] = sc.x0
    y = np.empty(2)
    pending = 0.0
    status = "ok"
    logged: dict[str, list[float]] = {}
    has_signals = callable(getattr(controller, "signals", None))
    for k in range(n + 1):
        sense(x, rv, 0, k, y)
        q = dac(_torque(controller.step(k * sc.dt, y.copy()), k * sc.dt), rv)
        u_cmd, pending = (pending, q) if rig.hardware.delay_samples else (q, pending)
        X[k], Y[k], U[k] = x[:4], y, u_cmd
        TA[k] = u_cmd if rig.hardware.actuator == "ideal" else x[4]
        PSI[k] = x[5]
        if has_signals:
            for name, v in controller.signals().items():
                logged.setdefault(name, []).append(float(v))
        if status == "ok" and fallen(x, pv, _fall(sc)):
            status = "fell"
        if k == n:
            break
        ok, c_min = advance_rig(x, u_cmd, dist, k, sc.dt, sc.substeps, pv, rv, payload_arg(rv))
        if not ok:
            return "diverged", {}
        if status == "ok" and fell_inside(c_min, _fall(sc)):
            status = "fell"
    return status, {k: np.asarray(v) for k, v in logged.items()}


def _simulate_python(
    pv: NDArray[np.float64],
    controller: Any,
    sc: Scenario,
    dist: NDArray[np.float64],
    scode: int,
    X: NDArray[np.float64],
    Y: NDArray[np.float64],
    U: NDArray[np.float64],
) -> tuple[str, dict[str, NDArray[np.float64]]]:
    """The slow path for user controllers: Python loop, same compiled plant step."""
    from furutalab.sim.engine import fallen, fell_inside

    n = sc.n_steps
    x = np.array(sc.x0)
    lim = float(sc.torque_limit)
    status = "ok"
    logged: dict[str, list[float]] = {}
    has_signals = callable(getattr(controller, "signals", None))
    for k in range(n + 1):
        y = x.copy() if scode == SENSOR_FULL else x[:2].copy()
        u = _torque(controller.step(k * sc.dt, y), k * sc.dt)
        ua = min(max(u, -lim), lim)
        X[k], Y[k], U[k] = x, y, ua
        if has_signals:
            for name, v in controller.signals().items():
                logged.setdefault(name, []).append(float(v))
        if status == "ok" and fallen(x, pv, _fall(sc)):
            status = "fell"
        if k == n:
            break
        ok, c_min = advance(x, ua, dist, k, sc.dt, sc.substeps, pv)
        if not ok:
            X[k + 1 :] = np.nan
            return "diverged", {}
        if status == "ok" and fell_inside(c_min, _fall(sc)):
            status = "fell"
    return status, {k: np.asarray(v) for k, v in logged.items()}


def simulate_batch(
    plants: Plant | Sequence[Plant],
    controller: BuiltinController | Sequence[BuiltinController],
    scenario: Scenario | None = None,
    *,
    x0: ArrayLike | None = None,
    record_every: int = 1,
    friction: ArmFriction | None = None,
    seeds: ArrayLike | None = None,
) -> BatchResult:
    """Run many closed loops in parallel in the compiled engine (both cores).

    Parameters
    ----------
    plants : plant or sequence of plants
        One plant per run (or one plant for all runs).
    controller : BuiltinController or sequence of them
        One controller for every run (designed once, e.g. on the nominal model), or one per run;
        several controllers must have the same block structure (the same builder and sizes).
    scenario : Scenario, optional
        Shared duration, sampling, disturbances and limits; its ``x0`` is the default start.
    x0 : array_like, shape (4,) or (runs, 4), optional
        Initial states per run.
    record_every : int
        Keep every k-th sample (memory: runs x N / k x 4 floats).
    friction : ArmFriction, optional
        Coulomb friction of the arm joint, for every run.
    seeds : array_like of int, shape (runs,), optional
        The rig's sensor-noise seed of each run, integers in [0, 2**53): run ``r`` then draws exactly the noise
        of ``simulate(rig, controller, scenario.replace(seed=seeds[r]))``, whatever its position in the batch,
        the batch size or the number of threads, so callers that split runs into batches (campaigns, tuners)
        get the same results however they split them. Without it, run ``r`` draws the noise keyed by
        ``(scenario.seed, r)``: reproducible, but tied to the run's index in this batch (run 0 equals
        ``simulate`` with ``scenario.seed``). Only rigs with sensor noise use it; ideal plants ignore it.
        The noise is counter-based (``furutalab.plant.rig.normal_pair``, docs/rig.md).

    Returns
    -------
    BatchResult
        ``status`` per run; diverged runs are a status here, not an exception.

    Examples
    --------
    >>> import furutalab as fl
    >>> p = fl.PendulumParams.preset("paper")
    >>> plants = [p.perturb(seed, 0.2) for seed in range(8)]  # +-20 % on every parameter
    >>> b = fl.simulate_batch(plants, fl.build("lq", p), fl.Scenario(t_final=5), record_every=10)
    >>> b.runs, b.fell_rate, b.x.shape
    (8, 0.0, (8, 501, 4))
    """
    sc = Scenario() if scenario is None else scenario
    if not isinstance(sc, Scenario):
        raise ParameterError(f"scenario must be a Scenario, got {type(sc).__name__}")
    rec = integer("record_every", record_every, minimum=1)
    plist, rigs = _batch_plants(plants)
    clist = _batch_controllers(controller, sc)
    X0 = np.array(sc.x0)[None, :] if x0 is None else _batch_x0(x0)
    runs = max(len(plist), len(clist), X0.shape[0])
    for name, count in (("plants", len(plist)), ("controllers", len(clist)), ("x0", X0.shape[0])):
        if count not in (1, runs):
            raise DimensionError(f"{name} must have 1 or {runs} entries (the number of runs), got {count}")
    NK = _noise_keys(seeds, runs, sc.seed)
    ref = clist[0]
    if rigs:
        _check_substeps(rigs[0], sc)
        pv = np.array([_rig_inputs(r, ref, friction) for r in rigs])
    else:
        pv = np.array([plant_array(p, friction) for p in plist])
    _check_memory(sc, n_signals=len(ref.signal_names), runs=runs, record_every=rec)
    PV = np.broadcast_to(pv, (runs, pv.shape[1])).copy()
    PAR = np.broadcast_to(np.array([c.par for c in clist]), (runs, ref.par.size)).copy()
    ST0 = np.broadcast_to(np.array([c.state0 for c in clist]), (runs, ref.state0.size)).copy()
    X0b = np.broadcast_to(X0, (runs, 4)).copy()
    scode = _sensor_code(ref.sensor)
    ny = 4 if scode == SENSOR_FULL else 2
    n = sc.n_steps
    nrec = n // rec + 1
    X = np.empty((runs, nrec, 4))
    Y = np.empty((runs, nrec, ny))
    U = np.empty((runs, nrec))
    names = ref.signal_names
    S = np.empty((runs, nrec, len(names)))
    status = np.zeros(runs, dtype=np.int64)
    signals: dict[str, NDArray[Any]] = {}
    common = (n, sc.dt, sc.substeps, sc.disturbance_table())
    blocks = (ref.codes, PAR, ref.poff, ST0, ref.soff, ref.goff, rec, X, Y, U, S)
    sched = _schedule(sc, common[3], rec)
    if rigs:
        from furutalab.plant.model import FRIC_KARNOPP
        from furutalab.sim import soa_rig
        from furutalab.sim.engine import payload_arg, run_rig_batch
        from furutalab.sim.soa import LANES

        TA = np.empty((runs, nrec))
        rv = rig_vector(rigs[0].hardware, sc.seed, rigs[0].payload, rigs[0].params)
        law = soa_rig.soa_friction(int(PV[0, P_FRIC_KIND]), bool(rv[R_EXTRA] > 0.5), rigs[0].payload is not None)
        PSI = np.empty((runs, nrec) if law is None else (0, 0))  # the slosh angle: only the run-after-run loop
        for lo, hi in _run_chunks(runs, n):
            head = (X0b[lo:hi], PV[lo:hi], rv, NK[lo:hi], *common, _fall(sc), *_rows(blocks, lo, hi), TA[lo:hi])
            if law == FRIC_KARNOPP:
                soa_rig.run_rig_batch_karnopp(*head, status[lo:hi], LANES)
            else:
                rigs_b = BatchRig(X0b[lo:hi], PV[lo:hi], rv, NK[lo:hi])
                out = Records(X[lo:hi], Y[lo:hi], U[lo:hi], S[lo:hi], TA[lo:hi], PSI[lo:hi])
                run_rig_batch(rigs_b, sched, _batch_program(ref, PAR[lo:hi], ST0[lo:hi]), out, status[lo:hi],
                              payload_arg(rv))  # fmt: skip
        signals["tau_motor"] = TA
        if rigs[0].payload is not None:
            signals["psi"] = PSI
    else:
        from furutalab.sim.soa import LANES, run_batch_soa, run_batch_soa_lq

        soa = all(_is_fast(v) for v in PV)
        soa_loop = run_batch_soa_lq if is_lq_chain(ref.codes, PAR[0], ref.poff, scode) else run_batch_soa
        for lo, hi in _run_chunks(runs, n):
            args = (X0b[lo:hi], PV[lo:hi], *common, float(sc.torque_limit), scode, _fall(sc), *_rows(blocks, lo, hi))
            if soa:
                soa_loop(*args, status[lo:hi], LANES)
            else:
                plants_b = BatchPlant(X0b[lo:hi], PV[lo:hi], float(sc.torque_limit), scode)
                out = Records(X[lo:hi], Y[lo:hi], U[lo:hi], S[lo:hi], _NO_RECORD, _NO_RECORD)
                run_batch(plants_b, sched, _batch_program(ref, PAR[lo:hi], ST0[lo:hi]), out, status[lo:hi])
    plist_full = tuple(plist * runs if len(plist) == 1 else plist)
    return BatchResult(
        t=np.arange(nrec) * sc.dt * rec,
        x=X,
        y=Y,
        u=U,
        signals={**{nm: S[:, :, i] for i, nm in enumerate(names)}, **signals},
        status=tuple(STATUS_NAMES[int(s)] for s in status),
        controller=ref.name,
        sensor=ref.sensor,
        params=plist_full,
        x0=X0b,
        record_every=rec,
        metadata={
            **_metadata(plist[0], sc, ref, friction),
            "hardware": rigs[0].hardware.to_dict() if rigs else None,
            "diverged": int(np.sum(status == STATUS_DIVERGED)),
        },
    )


def _batch_plants(plants: Any) -> tuple[list[Any], list[Rig]]:
    plist: list[Any] = [plants] if isinstance(plants, (PendulumParams, LinearModel, Rig)) else list(plants)
    if not plist:
        raise ParameterError("plants must hold at least one plant, got an empty sequence")
    for p in plist:
        _check_plant(p)
    rigs = [p for p in plist if isinstance(p, Rig)]
    if rigs and len(rigs) != len(plist):
        raise ParameterError("simulate_batch plants must be all Rig objects or none")
    if rigs and any(r.hardware != rigs[0].hardware or r.payload != rigs[0].payload for r in rigs):
        raise ParameterError("the Rig plants of one batch must share their RigParams (vary the PendulumParams)")
    return plist, rigs


def _batch_controllers(controller: Any, sc: Scenario) -> list[BuiltinController]:
    clist = [controller] if isinstance(controller, BuiltinController) else controller
    if not isinstance(clist, (list, tuple)) or not clist:
        raise ParameterError(
            f"simulate_batch needs built-in controllers (one, or a non-empty list), got {type(controller).__name__}"
        )
    for c in clist:
        if not isinstance(c, BuiltinController):
            raise ParameterError(f"simulate_batch needs built-in controllers, got {type(c).__name__}")
        _check_dt(c, sc)
    ref = clist[0]
    for c in clist[1:]:
        same = np.array_equal(c.codes, ref.codes) and c.par.size == ref.par.size and c.state0.size == ref.state0.size
        if not same or c.sensor != ref.sensor:
            raise ParameterError("all controllers of a batch must have the same block structure and sensor")
    return list(clist)


def _batch_x0(x0: ArrayLike) -> NDArray[np.float64]:
    X0 = np.atleast_2d(np.asarray(x0, dtype=np.float64))
    if X0.ndim != 2 or X0.shape[1] != 4:
        raise DimensionError(f"x0 must have shape (4,) or (runs, 4), got {np.shape(x0)}")
    if not np.all(np.isfinite(X0)):
        raise ParameterError("x0 must contain only finite values")
    return X0


def _noise_keys(seeds: ArrayLike | None, runs: int, seed: int) -> NDArray[np.int64]:
    """Per run the (seed, counter) pair its sensor noise is keyed by (:func:`simulate_batch`'s ``seeds``)."""
    NK = np.zeros((runs, 2), dtype=np.int64)
    if seeds is None:
        NK[:, 0], NK[:, 1] = seed, np.arange(runs)
        return NK
    s = np.asarray(seeds)
    if s.shape != (runs,) or s.dtype.kind not in "iu":
        raise DimensionError(f"seeds must be {runs} integers (one per run), got shape {s.shape} of {s.dtype}")
    if s.size and (s.min() < 0 or s.max() >= 2**53):
        raise ParameterError(f"seeds must be integers in [0, 2**53), got values in [{s.min()}, {s.max()}]")
    NK[:, 0] = s
    return NK


def _rows(arrays: tuple[Any, ...], lo: int, hi: int) -> tuple[Any, ...]:
    """The per-run arrays of a batch call sliced to runs lo..hi-1 (shared ones passed through)."""
    codes, PAR, poff, ST0, soff, goff, rec, X, Y, U, S = arrays
    return codes, PAR[lo:hi], poff, ST0[lo:hi], soff, goff, rec, X[lo:hi], Y[lo:hi], U[lo:hi], S[lo:hi]


def _batch_program(ref: BuiltinController, PAR: NDArray[np.float64], ST0: NDArray[np.float64]) -> BatchProgram:
    """The batch loops' bundle of one program with each run's parameters and initial state."""
    return BatchProgram(ref.codes, PAR, ref.poff, ST0, ref.soff, ref.goff)


def _run_chunks(runs: int, n_steps: int) -> list[tuple[int, int]]:
    """Groups of runs, so that Ctrl-C is honoured between calls: about 32 SPAN samples in all, and a whole
    number of SoA blocks per thread (at least four each), so that no thread idles."""
    import numba

    from furutalab.sim.soa import LANES

    unit = LANES * numba.get_num_threads()
    per = max(4 * unit, (32 * SPAN) // max(n_steps, 1))
    per = -(-per // unit) * unit
    return [(lo, min(lo + per, runs)) for lo in range(0, runs, per)]
