"""Identification experiments on a (simulated) rig and the whole-rig identification."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from furutalab.errors import ParameterError
from furutalab.ident.compression import FRF, TSP, compress, tsp
from furutalab.ident.configs import arm_locked, arm_only
from furutalab.ident.fits import Estimate, fit_arm_frf, fit_staircase, identify_params
from furutalab.ident.recording import Recording, estimates_summary
from furutalab.plant.params import PendulumParams


# ------------------------------------------------------------------------------------ experiments
def run_staircase(
    rig: Any,
    *,
    levels: Sequence[float] = (0.5, 1, 2, 3, 4, 5, -0.5, -1, -2, -3, -4, -5),
    hold: float = 2.0,
    kp: float = 1.0,
    ti: float = 0.2,
    seed: int = 0,
) -> tuple[NDArray[np.float64], NDArray[np.float64], Recording]:
    """Friction staircase (docs/identification.md), pendulum removed: a PI velocity loop (K_p [N m s/rad], T_i [s])
    holds each level for ``hold`` s; returns the speed (the slope of the measured arm angle) and the mean torque
    over the last half of each level (:func:`staircase_from_recording`), and the recording."""
    from furutalab.control.controllers import velocity_staircase
    from furutalab.plant.rig import Rig
    from furutalab.sim.simulate import Scenario, simulate

    dt = 1e-3
    plant = Rig(arm_only(rig.params), rig.hardware)
    ctrl = velocity_staircase(levels, hold=hold, kp=kp, ti=ti, dt=dt)
    n_sub = max(5, _substeps(rig))
    r = simulate(
        plant,
        ctrl,
        Scenario(x0=(0, 0, 0, 0), t_final=hold * len(levels), dt=dt, substeps=n_sub, fall_angle=None, seed=seed),
    )
    cmd = _commands(r, rig)
    rec = Recording(
        t=r.t, u=cmd, theta=r.y[:, 0], phi=r.y[:, 1], meta={"dt": dt, "hold_s": hold, "levels": float(len(levels))}
    )
    vs, taus = staircase_from_recording(rec)  # the one estimator, the same as from a recording file
    return vs, taus, rec


def staircase_from_recording(rec: Recording) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per-level mean speed (slope of theta over the second half of each level) and mean torque from a
    staircase recording (metadata ``hold_s`` and ``levels``)."""
    try:
        hold, n = float(rec.meta["hold_s"]), int(rec.meta["levels"])
    except KeyError as exc:
        raise ParameterError(
            f"the staircase recording lacks {exc.args[0]!r} (a '# {exc.args[0]} = value' line)"
        ) from None
    vs, taus = [], []
    for k in range(n):
        w = (rec.t >= rec.t[0] + k * hold + hold / 2) & (rec.t < rec.t[0] + (k + 1) * hold)
        if np.count_nonzero(w) < 3:
            raise ParameterError(f"the staircase recording is too short for {n} levels of {hold} s")
        vs.append(float(np.polyfit(rec.t[w], rec.theta[w], 1)[0]))
        taus.append(float(np.mean(rec.u[w])))
    return np.array(vs), np.array(taus)


def _substeps(rig: Any) -> int:
    from furutalab.plant.rig import min_substeps

    return min_substeps(rig.hardware, 1e-3)


def _commands(result: Any, rig: Any) -> NDArray[np.float64]:
    """The torque commands as a logger on the controller side records them (before the computation delay)."""
    u = result.u
    d = int(rig.hardware.delay_samples)
    return np.concatenate([u[d:], np.repeat(u[-1:], d)]) if d else u.copy()


def run_tsp(rig: Any, excitation: TSP, *, bias: float, seed: int = 0) -> Recording:
    """Apply a TSP (plus a constant bias torque) to the rig with the pendulum removed; returns the recording
    (the commands, and the encoder angles) with the excitation's settings as metadata."""
    from furutalab.plant.rig import Rig
    from furutalab.sim.simulate import Scenario, simulate

    u = excitation.signal(bias)
    n = u.size
    plant = Rig(arm_only(rig.params), rig.hardware)
    from furutalab.control.controllers import playback

    r = simulate(
        plant,
        playback(u, dt=excitation.dt),
        Scenario(
            x0=(0, 0, 0, 0),
            t_final=n * excitation.dt,
            dt=excitation.dt,
            substeps=max(5, _substeps(rig)),
            fall_angle=None,
            seed=seed,
        ),
    )
    cmd = _commands(r, rig)[:n]
    meta = {
        "dt": excitation.dt,
        "period_samples": float(excitation.n),
        "periods": float(excitation.periods),
        "band_lo_hz": excitation.band[0],
        "band_hi_hz": excitation.band[1],
        "bias_nm": bias,
        "actuator_lag_s": rig.hardware.tau_current if rig.hardware.actuator == "current" else 0.0,
        "delay_samples": float(rig.hardware.delay_samples),
    }
    return Recording(t=r.t[:n], u=cmd, theta=r.y[:n, 0], phi=r.y[:n, 1], meta=meta)


def run_free_oscillation(rig: Any, *, delta0: float = 0.1, t_final: float = 20.0, seed: int = 0) -> Recording:
    """Release the hanging pendulum from ``delta0`` rad with the arm locked; record the encoders."""
    from furutalab.plant.rig import Rig
    from furutalab.sim.simulate import Scenario, simulate

    plant = Rig(arm_locked(rig.params), rig.hardware)
    from furutalab.control.controllers import playback

    r = simulate(
        plant,
        playback(np.zeros(1)),
        Scenario(
            x0=(0, np.pi + delta0, 0, 0), t_final=t_final, substeps=max(5, _substeps(rig)), fall_angle=None, seed=seed
        ),
    )
    return Recording(t=r.t, u=np.zeros_like(r.t), theta=r.y[:, 0], phi=r.y[:, 1], meta={"dt": 1e-3})


def frf_from_recording(rec: Recording, *, excitation: TSP | None = None) -> FRF:
    """Compress a TSP recording (settings from its metadata)."""
    try:
        n, periods, dt = int(rec.meta["period_samples"]), int(rec.meta["periods"]), float(rec.meta["dt"])
    except KeyError as exc:
        raise ParameterError(
            f"the recording lacks the excitation setting {exc.args[0]!r} (a '# {exc.args[0]} = value' line in the CSV)"
        ) from None
    if not np.any(rec.u != rec.u[0]):
        raise ParameterError("the recording's torque column u is constant: there is no excitation to identify from")
    if not np.any(rec.theta != rec.theta[0]):
        raise ParameterError(
            "the recording's arm angle theta never changes: is the arm encoder connected, and did the motor move?"
        )
    if n < 16 or periods < 2 or n * periods > rec.u.size:
        raise ParameterError(
            f"the recording's excitation settings (period_samples = {n}, periods = {periods}) need at least two "
            f"periods of at least 16 samples within its {rec.u.size} samples"
        )
    excited = None if excitation is None else excitation.excited
    return compress(rec.u, rec.theta, n, periods, dt, excited=excited)


@dataclass(frozen=True)
class Identification:
    """Results of :func:`identify_rig`: estimates by name, the recordings, the FRF and the staircase."""

    estimates: dict[str, Estimate]
    frf: FRF
    staircase: tuple[NDArray[np.float64], NDArray[np.float64]]
    recordings: dict[str, Recording]
    params: PendulumParams
    lag: float
    delay: int

    def table(self) -> str:
        return estimates_summary(list(self.estimates.values()))


def identify_frf(rec: Recording, *, true: tuple[float, float] | None = None) -> tuple[Estimate, Estimate, FRF]:
    """J_arm and c from a TSP recording (its metadata gives the actuator lag and delay)."""
    frf = frf_from_recording(rec)
    lag = float(rec.meta.get("actuator_lag_s", 0.0))
    delay = int(rec.meta.get("delay_samples", 0))
    J, c, _ = fit_arm_frf(frf, lag=lag, delay=delay, true=true)
    return J, c, frf


def fit_pendulum_viscous(
    rec: Recording, rig: Any, *, true: tuple[float, float] | None = None
) -> tuple[Estimate, Estimate]:
    """``J_pen`` and ``b_p`` from a free-oscillation recording of furutalab's format (arm locked), by output
    error through the simulated rig (:func:`furutalab.ident.realfits.fit_pendulum`, viscous bearing; the simulated
    rig's m, l, g are exact)."""
    import dataclasses

    from furutalab.ident.realfits import fit_pendulum, free_oscillation_recording
    from furutalab.ident.splits import EXACT

    delta = rec.phi - np.pi * np.round(np.median(rec.phi) / np.pi)
    f = fit_pendulum(free_oscillation_recording(rec.t, delta), rig, friction="viscous", tolerance=EXACT, validate=False)
    est = f.estimates()
    tv = (None, None) if true is None else true
    return (dataclasses.replace(est["J_pen"], true=tv[0]), dataclasses.replace(est["b_p"], true=tv[1]))


def identify_rig(rig: Any, *, seed: int = 0, kind: Literal["lin", "log"] = "log", v0: float = 3.0) -> Identification:
    """The whole procedure on a (simulated) rig: staircase -> T_c, c; TSP with bias -> J_arm, c; free
    oscillation -> J_pen, b_p. Estimates carry the true values of the simulated rig for comparison."""
    p = rig.params
    fr = rig.hardware.friction
    T_true = None if fr is None else fr.T_c
    vs, taus, rec_s = run_staircase(rig, seed=seed)
    Tc, c_s, _ = fit_staircase(vs, taus, true=None if T_true is None else (T_true, p.c))
    exc = tsp(kind=kind, peak=0.5 if kind == "lin" else 1.0)
    rec_t = run_tsp(rig, exc, bias=Tc.value + c_s.value * v0, seed=seed + 1)
    J, c_f, frf = identify_frf(rec_t, true=(p.J_arm, p.c))
    rec_f = run_free_oscillation(rig, seed=seed + 2)
    Jp, bp = fit_pendulum_viscous(rec_f, rig, true=(p.J_pen, p.b_p))
    c_s = Estimate("c_staircase", c_s.value, c_s.ci95, c_s.method, c_s.residual_rms, c_s.true)
    est = {"J_arm": J, "c": c_f, "T_c": Tc, "c_staircase": c_s, "J_pen": Jp, "b_p": bp}
    return Identification(
        estimates=est,
        frf=frf,
        staircase=(vs, taus),
        recordings={"staircase": rec_s, "tsp": rec_t, "free_oscillation": rec_f},
        params=identify_params(est, p),
        lag=float(rec_t.meta["actuator_lag_s"]),
        delay=int(rec_t.meta["delay_samples"]),
    )
