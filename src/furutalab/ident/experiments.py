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
    """Run the friction staircase (Fig. 3) on a simulated rig with the pendulum removed.

    A PI velocity loop holds each speed level for ``hold`` s at 1 kHz (docs/identification.md section 4); the
    speed (the slope of the measured arm angle) and the mean torque over the last half of each level come from
    :func:`staircase_from_recording`, the same estimator as for a recording file.

    Parameters
    ----------
    rig : Rig
        The simulated rig (:class:`furutalab.plant.rig.Rig`): its parameters and hardware effects.
    levels : sequence of float
        Speed set points, in order [rad/s].
    hold : float
        Time per level [s].
    kp : float
        Proportional gain of the velocity loop [N m s/rad].
    ti : float
        Integral time of the velocity loop [s].
    seed : int
        Seed of the simulated sensor noise.

    Returns
    -------
    v : ndarray, shape (len(levels),)
        Measured speed per level [rad/s].
    tau : ndarray, shape (len(levels),)
        Mean torque command per level [N m].
    recording : Recording
        The commands and encoder angles, with metadata ``dt``, ``hold_s`` and ``levels``.
    """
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
    """Per-level speed and mean torque from a friction staircase recording.

    Parameters
    ----------
    rec : Recording
        The staircase, with metadata ``hold_s`` (time per level [s]) and ``levels`` (their number).

    Returns
    -------
    v : ndarray, shape (levels,)
        Speed per level [rad/s]: the slope of a line through theta over the second half of the level.
    tau : ndarray, shape (levels,)
        Mean torque command over the same window [N m].

    Raises
    ------
    ParameterError
        When ``hold_s`` or ``levels`` is missing, or a level's second half holds fewer than 3 samples.
    """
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
    """Apply a TSP plus a constant bias torque to a simulated rig with the pendulum removed.

    Parameters
    ----------
    rig : Rig
        The simulated rig (:class:`furutalab.plant.rig.Rig`): its parameters and hardware effects.
    excitation : TSP
        The excitation (:func:`~furutalab.ident.compression.tsp`), played at its ``dt``.
    bias : float
        Constant torque added to it [N m], so the arm turns one way (docs/identification.md section 2).
    seed : int
        Seed of the simulated sensor noise.

    Returns
    -------
    Recording
        ``periods * n`` samples of the torque commands (as logged before the computation delay) and the
        encoder angles, with metadata ``dt``, ``period_samples``, ``periods``, ``band_lo_hz``, ``band_hi_hz``,
        ``bias_nm``, ``actuator_lag_s`` and ``delay_samples``.
    """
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
    """Release the hanging pendulum from ``delta0`` rad with the arm locked; record the encoders.

    Parameters
    ----------
    rig : Rig
        The simulated rig (:class:`furutalab.plant.rig.Rig`): its parameters and hardware effects.
    delta0 : float
        Initial angle from the hanging rest [rad].
    t_final : float
        Length of the recording [s].
    seed : int
        Seed of the simulated sensor noise.

    Returns
    -------
    Recording
        Zero torque, the arm and pendulum angles [rad] (phi near pi: hanging) at 1 kHz, metadata ``dt``.
    """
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
    """Compress a TSP recording into the arm's FRF (settings from its metadata).

    Parameters
    ----------
    rec : Recording
        A TSP recording with metadata ``period_samples``, ``periods`` and ``dt``.
    excitation : TSP, optional
        The excitation played, whose excited bins are used; by default they are found from the torque's
        spectrum (:func:`~furutalab.ident.compression.compress`).

    Returns
    -------
    FRF
        Arm angle over torque [rad/(N m)] on the excited bins.

    Raises
    ------
    ParameterError
        When a setting is missing, the torque or arm angle is constant, or the settings do not give two
        periods of at least 16 samples within the recording.
    """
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
    """Results of :func:`identify_rig`: estimates by name, the recordings, the FRF and the staircase.

    Attributes
    ----------
    estimates : dict of str to Estimate
        ``J_arm``, ``c`` (from the FRF), ``T_c``, ``c_staircase`` (from the staircase), ``J_pen``, ``b_p``.
    frf : FRF
        The compressed arm response.
    staircase : tuple of ndarray
        ``(v [rad/s], tau [N m])`` per staircase level.
    recordings : dict of str to Recording
        ``"staircase"``, ``"tsp"`` and ``"free_oscillation"``.
    params : PendulumParams
        The rig's parameters with the fitted ``J_arm``, ``c``, ``J_pen``, ``b_p``.
    lag : float
        Actuator lag used in the FRF fit [s].
    delay : int
        Computation delay used in the FRF fit [samples].
    """

    estimates: dict[str, Estimate]
    frf: FRF
    staircase: tuple[NDArray[np.float64], NDArray[np.float64]]
    recordings: dict[str, Recording]
    params: PendulumParams
    lag: float
    delay: int

    def table(self) -> str:
        """The estimates as a text table.

        Returns
        -------
        str
            :func:`~furutalab.ident.recording.estimates_summary` of all estimates.
        """
        return estimates_summary(list(self.estimates.values()))


def identify_frf(rec: Recording, *, true: tuple[float, float] | None = None) -> tuple[Estimate, Estimate, FRF]:
    """J_arm and c from a TSP recording (its metadata gives the actuator lag and delay).

    Parameters
    ----------
    rec : Recording
        A TSP recording (see :func:`frf_from_recording`); ``actuator_lag_s`` [s] and ``delay_samples``
        default to 0 when absent.
    true : tuple of float, optional
        True ``(J_arm, c)`` to carry into the estimates.

    Returns
    -------
    J_arm : Estimate
        Arm inertia [kg m^2].
    c : Estimate
        Viscous arm friction [N m s/rad].
    frf : FRF
        The compressed response the fit used.

    Raises
    ------
    ParameterError
        As :func:`frf_from_recording`.
    """
    frf = frf_from_recording(rec)
    lag = float(rec.meta.get("actuator_lag_s", 0.0))
    delay = int(rec.meta.get("delay_samples", 0))
    J, c, _ = fit_arm_frf(frf, lag=lag, delay=delay, true=true)
    return J, c, frf


def fit_pendulum_viscous(
    rec: Recording, rig: Any, *, true: tuple[float, float] | None = None
) -> tuple[Estimate, Estimate]:
    """``J_pen`` and ``b_p`` from a free-oscillation recording of furutalab's format (arm locked).

    By output error through the simulated rig (:func:`furutalab.ident.realfits.fit_pendulum`, viscous bearing;
    the simulated rig's m, l, g are exact).

    Parameters
    ----------
    rec : Recording
        The free oscillation (:func:`run_free_oscillation`); its pendulum angle is taken from the nearest
        multiple of pi to its median.
    rig : Rig
        The simulated rig (:class:`furutalab.plant.rig.Rig`): its parameters and hardware effects.
    true : tuple of float, optional
        True ``(J_pen, b_p)`` to carry into the estimates.

    Returns
    -------
    J_pen : Estimate
        Pendulum inertia about its pivot [kg m^2].
    b_p : Estimate
        Viscous bearing friction [N m s/rad].
    """
    import dataclasses

    from furutalab.ident.realfits import fit_pendulum, free_oscillation_recording
    from furutalab.ident.splits import EXACT

    delta = rec.phi - np.pi * np.round(np.median(rec.phi) / np.pi)
    f = fit_pendulum(free_oscillation_recording(rec.t, delta), rig, friction="viscous", tolerance=EXACT, validate=False)
    est = f.estimates()
    tv = (None, None) if true is None else true
    return (dataclasses.replace(est["J_pen"], true=tv[0]), dataclasses.replace(est["b_p"], true=tv[1]))


def identify_rig(rig: Any, *, seed: int = 0, kind: Literal["lin", "log"] = "log", v0: float = 3.0) -> Identification:
    """Identify a simulated rig: staircase -> T_c, c; TSP with bias -> J_arm, c; free oscillation -> J_pen, b_p.

    The paper's signal compression identification (Table 1, Fig. 3) as docs/identification.md describes it.
    Estimates carry the true values of the simulated rig for comparison.

    Parameters
    ----------
    rig : Rig
        The simulated rig (:class:`furutalab.plant.rig.Rig`): its parameters and hardware effects.
    seed : int
        Seed of the staircase's noise; the TSP and free oscillation use ``seed + 1`` and ``seed + 2``.
    kind : {"lin", "log"}
        The TSP's group delay (:func:`~furutalab.ident.compression.tsp`; peak 0.5 N m for ``"lin"``, 1 N m
        for ``"log"``).
    v0 : float
        Arm speed the bias torque ``T_c + c v0`` holds during the TSP [rad/s].

    Returns
    -------
    Identification
        The six estimates, the identified parameters, the FRF, the staircase and the three recordings.
    """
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
