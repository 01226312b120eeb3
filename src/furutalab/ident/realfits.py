"""Fits to real recordings of the three QUBE-Servo experiments (docs/identification.md, "Real recordings").

Every mechanical fit is output error through the simulated rig itself (:func:`furutalab.ident.replay.simulate_kind`,
the same model a replay and a controller design use), so the large-angle nonlinearity, the pendulum's coupling
and the effects of :mod:`furutalab.plant.rig_effects` are in the model rather than in the residuals.

* free oscillation (arm held): the pendulum's inertia ``J_pen`` about its centre of mass (with the datasheet's
  ``m`` and ``l``), and its bearing friction: viscous ``b_p``, dry ``T_c``, or both, chosen by the Bayesian
  information criterion on the effective sample size;
* cable return (motor unpowered): the cable's stiffness and rest angle, the arm's viscous and dry friction,
  with the arm inertia given (or estimated, when the data can tell it apart);
* voltage pulse: the motor's resistance and back-EMF constant from ``V_m = R_m I_m + k_m theta'`` (linear least
  squares), then the arm inertia and the end-stop contact (stiffness, restitution) from the recorded voltage,
  angle and current.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from furutalab.errors import ParameterError
from furutalab.ident.fits import Estimate
from furutalab.ident.oe import OEFit, Param, fit_output_error
from furutalab.ident.quarc import QuarcRecording
from furutalab.ident.replay import COUNT, input_volts, motor_lag, motor_regression, release, simulate_kind, start_state
from furutalab.ident.uncertainty import bootstrap_draws, interval
from furutalab.plant.identified import apply_values as apply
from furutalab.plant.rig import Rig, RigParams
from furutalab.plant.rig_effects import EndStops

__all__ = [
    "KindFit",
    "free_oscillation_recording",
    "fit_pendulum",
    "fit_cable",
    "fit_motor",
    "motor_lag",
    "fit_pulse",
    "fit_arm",
    "apply",
]

FRICTION_MODELS = ("viscous", "coulomb", "both")


@dataclass(frozen=True)
class KindFit:
    """The fit of one recording: the output-error result (or the regression), the model chosen, and how the
    candidate models scored."""

    kind: str
    path: str
    fit: OEFit
    model: str = ""
    scores: dict[str, float] = field(default_factory=dict)
    extra: dict[str, Estimate] = field(default_factory=dict)
    contact: OEFit | None = None

    def values(self) -> dict[str, float]:
        out = {n: self.fit.value(n) for n in (*self.fit.names, *self.fit.fixed)}
        out.update({k: e.value for k, e in self.extra.items()})
        if self.contact is not None:
            out.update({n: self.contact.value(n) for n in (*self.contact.names, *self.contact.fixed)})
        if "c_arm" in out:
            out["T_arm"] = out["c_arm"] * out["v_arm"]
        return out

    def unidentified(self) -> tuple[str, ...]:
        """Names fixed at their datasheet values because the recording could not separate them."""
        return self.fit.unidentified + (() if self.contact is None else self.contact.unidentified)

    def estimates(self) -> dict[str, Estimate]:
        return {**self.fit.estimates(), **self.extra, **({} if self.contact is None else self.contact.estimates())}

    def to_dict(self) -> dict[str, Any]:
        d = self.fit.to_dict()
        d["estimates"].update({k: e.to_dict() for k, e in self.extra.items()})
        if self.contact is not None:
            d["contact"] = self.contact.to_dict()
        return {"kind": self.kind, "file": self.path, "model": self.model, "bic": self.scores, **d}


def _residual(
    rec: QuarcRecording,
    base: Rig,
    channels: dict[str, float],
    x0: Callable[[dict[str, float]], tuple[float, ...]],
    window: Any = None,
) -> Callable[[dict[str, float]], NDArray[np.float64]]:
    """Weighted ``simulated - recorded`` over the window (default: the release window), each channel divided
    by its weight."""
    from furutalab.ident.replay import _plant
    from furutalab.ident.replay import channels as sim_channels

    w = window or release(rec)
    t = w.t(rec)
    y = {k: w.take(rec, k) for k in channels}
    volts = input_volts(rec, w)

    def resid(p: dict[str, float]) -> NDArray[np.float64]:
        rig = apply(base, p)
        r = simulate_kind(rec.kind, rig, float(t[-1]), rec.dt, x0(p), volts)
        sim = sim_channels(rec.kind, r, _plant(rec.kind, rig).hardware)
        off = p.get("alpha_offset", 0.0)
        return np.concatenate(
            [(sim[k][: t.size] + (off if k == "alpha" else 0.0) - y[k]) / s for k, s in channels.items()]
        )

    return resid


# ------------------------------------------------------------------------------------ free oscillation
def _swing_start(rec: QuarcRecording, base: Rig) -> tuple[float, float, float, float]:
    """Starting values from the swings: ``J_pen`` from the mean period, the rest offset, and the bearing
    friction read as viscous (``b_p`` from the logarithmic decrement) or as dry (``T_c`` from the linear one)."""
    from furutalab.ident.replay import _peaks, rest_angle

    w = release(rec)
    a = w.take(rec, "alpha")
    rest = rest_angle(rec.data["alpha"])
    pk = _peaks(a - rest)
    half = float(np.mean(np.diff(w.t(rec)[pk])))
    p = base.params
    G = p.m * p.g * p.l / (np.pi / half) ** 2
    amp = np.abs(a[pk] - rest)
    n = max(amp.size - 1, 1)
    sigma = max(float(np.log(amp[0] / max(amp[-1], 1e-12))) / (n * half), 1e-6)  # decay rate [1/s]
    T_c = max(float(amp[0] - amp[-1]) / n, 1e-9) * p.m * p.g * p.l / 2  # each swing loses 2 T_c / (m g l)
    return G - p.m * p.l**2, rest, 2 * sigma * G, T_c


def free_oscillation_recording(t: NDArray[np.float64], alpha: NDArray[np.float64], path: str = "") -> QuarcRecording:
    """A free oscillation from arrays: time [s] and the pendulum angle from the hanging rest [rad]."""
    return QuarcRecording(
        "free-oscillation", path or "free oscillation", np.asarray(t, float), {"alpha": np.asarray(alpha, float)}
    )


def fit_pendulum(rec: QuarcRecording, base: Rig, *, friction: str = "auto") -> KindFit:
    """Fit a free oscillation (arm held): ``J_pen`` [kg m^2] and the bearing friction (``b_p`` [N m s/rad],
    ``T_pen`` [N m]); ``friction`` is one of :data:`FRICTION_MODELS` or ``"auto"`` (the lowest BIC)."""
    if rec.kind != "free-oscillation":
        raise ParameterError(f"fit_pendulum needs a free-oscillation recording, got {rec.kind!r}")
    if friction not in (*FRICTION_MODELS, "auto"):
        raise ParameterError(f"friction must be 'auto' or one of {FRICTION_MODELS}, got {friction!r}")
    J0, rest, bp0, Tc0 = _swing_start(rec, base)
    p = base.params
    a0 = float(release(rec).take(rec, "alpha")[0])
    common = [
        Param("J_pen", J0, 0.05 * J0, 20 * J0, p.J_pen, "kg m^2"),
        Param("alpha_offset", rest, rest - 3 * COUNT, rest + 3 * COUNT, unit="rad"),
        Param("alpha_start", a0, a0 - 2 * COUNT, a0 + 2 * COUNT, unit="rad"),
        Param("rate_start", 0.0, -2 * COUNT / rec.dt, 2 * COUNT / rec.dt, unit="rad/s"),
    ]
    extra = {
        "viscous": [Param("b_p", bp0, 0.0, 100 * bp0, unit="N m s/rad")],
        "coulomb": [Param("T_pen", Tc0, 0.0, 100 * Tc0, unit="N m")],
        "both": [
            Param("b_p", bp0 / 2, 0.0, 100 * bp0, unit="N m s/rad"),
            Param("T_pen", Tc0 / 2, 0.0, 100 * Tc0, unit="N m"),
        ],
    }

    def x0(v: dict[str, float]) -> tuple[float, ...]:
        return (0.0, np.pi + v["alpha_start"] - v["alpha_offset"], 0.0, v["rate_start"])

    fits = {}
    for name in FRICTION_MODELS if friction == "auto" else (friction,):
        fixed = {"b_p": 0.0} if name == "coulomb" else {}
        fixed.update({"T_pen": 0.0} if name == "viscous" else {})
        fits[name] = fit_output_error(
            _residual(rec, base, {"alpha": COUNT}, x0),
            [*common, *extra[name]],
            fixed=fixed,
            method=f"free oscillation, output error ({name} bearing friction)",
        )
    scores = {k: f.bic() for k, f in fits.items()}
    best = min(scores, key=scores.__getitem__)
    return KindFit(rec.kind, rec.path, fits[best], best, scores)


# ------------------------------------------------------------------------------------ cable return
def _release_params(rec: QuarcRecording, w: Any, start: dict[str, float] | None = None) -> list[Param]:
    """The arm's angle and speed at the window's first sample: the encoder hides the first count of motion,
    so the release happened up to a few samples earlier and the arm may already move."""
    th0 = float(rec.data["theta"][w.i0])
    s = start or {}
    return [
        Param("theta_start", s.get("theta_start", th0), th0 - COUNT, th0 + COUNT, unit="rad"),
        Param("rate_start", s.get("rate_start", 0.0), -0.5, 0.5, unit="rad/s"),
    ]


def _release_state(v: dict[str, float]) -> tuple[float, ...]:
    return (v["theta_start"], np.pi, v["rate_start"], 0.0)


def fit_cable(rec: QuarcRecording, base: Rig, *, estimate_inertia: bool = False) -> KindFit:
    """Fit a cable return (motor unpowered): the cable's ``k_cable`` [N m/rad] and ``theta_rest`` [rad], and the
    arm's friction ``T_arm tanh(theta' / v_arm)`` [N m; rad/s], fitted as its low-speed slope
    ``c_arm = T_arm / v_arm`` [N m s/rad] and ``v_arm`` (viscous-like below ``v_arm``, dry above it; the
    viscous ``c`` is then 0); ``J_arm`` [kg m^2] too when ``estimate_inertia`` (it
    is fixed at ``base``'s value when the recording cannot separate it)."""
    if rec.kind != "cable-return":
        raise ParameterError(f"fit_cable needs a cable-return recording, got {rec.kind!r}")
    w = release(rec)
    th = w.take(rec, "theta")
    p = base.params
    E = p.E
    # start: a quarter period from the release to the first zero crossing of theta - rest
    rest = float(th[-1])
    cross = np.nonzero(np.diff(np.signbit(th - rest)))[0]
    tq = float(w.t(rec)[cross[0]]) if cross.size else 0.3
    k0 = E * (np.pi / (2 * tq)) ** 2
    params = [
        Param("k_cable", k0, 0.01 * k0, 100 * k0, unit="N m/rad"),
        Param("theta_rest", rest, rest - 0.3, rest + 0.3, unit="rad"),
        Param("c_arm", 2 * 0.5 * np.sqrt(k0 * E), 0.0, 50 * np.sqrt(k0 * E), unit="N m s/rad"),  # zeta 0.5
        Param("v_arm", 0.5, 0.005, 20.0, unit="rad/s"),
        *_release_params(rec, w),
    ]
    if estimate_inertia:
        params.insert(0, Param("J_arm", p.J_arm, 0.05 * p.J_arm, 20 * p.J_arm, p.J_arm, "kg m^2"))

    resid = _residual(rec, base, {"theta": COUNT}, _release_state)
    fits = []
    for v0 in (0.5, 5.0):  # two starts: the friction's knee is either side of the return's speeds
        ps = [dataclasses.replace(q, start=v0) if q.name == "v_arm" else q for q in params]
        fits.append(fit_output_error(resid, ps, fixed={"c": 0.0}, method="cable return, output error"))
    fit = min(fits, key=lambda f: f.rss)
    return KindFit(rec.kind, rec.path, fit, "linear cable spring, saturating friction T tanh(v / v_arm)")


# ------------------------------------------------------------------------------------ voltage pulse
def fit_motor(rec: QuarcRecording, *, lag: int | None = None) -> dict[str, Estimate]:
    """``R_m`` [Ohm] and ``k_m`` [V s/rad = N m/A] from ``V_m(k - lag) = R_m I_m(k) + k_m theta'(k)`` over the
    whole pulse recording (linear least squares on the aligned pair; ``lag`` from :func:`motor_lag` when None),
    with 95 % intervals from a residual block bootstrap (:mod:`furutalab.ident.uncertainty`), both positive.
    The inductive drop ``L_m dI/dt`` is left out: ``L_m / R_m`` is about 0.15 ms, far below the 2 ms sample
    time.

    Examples
    --------
    >>> from furutalab.data import qube_servo_3
    >>> from furutalab.ident.quarc import read_quarc
    >>> est = fit_motor(read_quarc(qube_servo_3("voltage-pulse"), "voltage-pulse"))
    >>> est["R_m"].ci95[0] < est["R_m"].value < est["R_m"].ci95[1]
    True
    """
    if rec.kind != "voltage-pulse":
        raise ParameterError(f"fit_motor needs a voltage-pulse recording, got {rec.kind!r}")
    if lag is None:
        lag = motor_lag(rec)[0]
    A, V = motor_regression(rec, lag)
    x, *_ = np.linalg.lstsq(A, V, rcond=None)
    r = A @ x - V
    draws = bootstrap_draws(A, r, x, [(0.0, np.inf)] * 2)
    rms = float(np.sqrt(np.mean(r**2)))
    how = f"V(k-{lag}) = R I(k) + k w(k), block bootstrap"
    return {n: Estimate(n, float(x[i]), interval(draws[:, i]), how, rms) for i, n in enumerate(("R_m", "k_m"))}


def _contact_fit(rec: QuarcRecording, rig: Rig, i_on: int, i_end: int) -> OEFit:
    """The end-stop contact alone: the arm (its effective inertia ``E - F^2/G``, the pendulum's share of an
    impulsive torque) from the recorded angle and speed just before the stop into the stop and back out."""
    from furutalab.ident.experiments import arm_only
    from furutalab.ident.replay import Window, _plant
    from furutalab.ident.replay import channels as sim_channels

    p = rig.params
    J_eff = p.E - p.F**2 / p.G
    th = rec.data["theta"]
    t = rec.t[i_on:i_end] - rec.t[i_on]
    v0 = float((th[i_on] - th[i_on - 3]) / (rec.t[i_on] - rec.t[i_on - 3]))
    arm = Rig(arm_only(p.replace(J_arm=J_eff, c=0.0)), RigParams.ideal())
    w = Window(i_on, i_end)
    y = w.take(rec, "theta")
    peak = float(np.max(y))

    def resid(v: dict[str, float]) -> NDArray[np.float64]:
        hw = arm.hardware.replace(stops=EndStops(v["stop_angle"], v["k_stop"], v["restitution"]))
        r = simulate_kind(
            "cable-return", Rig(arm.params, hw), float(t[-1]), rec.dt, (v["theta_on"], 0.0, v["v_on"], 0.0)
        )
        return (sim_channels("cable-return", r, _plant("cable-return", rig).hardware)["theta"][: t.size] - y) / COUNT

    k0 = J_eff * (v0 / max(peak - (peak - 4 * COUNT), COUNT)) ** 2
    params = [
        Param("stop_angle", peak - 4 * COUNT, peak - 20 * COUNT, peak, 0.75 * np.pi, "rad"),
        Param("k_stop", k0, 0.01 * k0, 100 * k0, unit="N m/rad"),
        Param("restitution", 0.5, 0.15, 1.0),
        Param("theta_on", float(y[0]), float(y[0]) - COUNT, float(y[0]) + COUNT, unit="rad"),
        Param("v_on", v0, 0.5 * v0, 1.5 * v0, unit="rad/s"),
    ]
    return fit_output_error(resid, params, method="end-stop contact, output error (arm's effective inertia)")


def _flight(rec: QuarcRecording, rig: Rig) -> tuple[Callable[[dict[str, float]], NDArray[np.float64]], int, int]:
    """The residual of the pulse's flight from rest to just before the stop (theta and I_m, each over its
    spread), and the indices of the contact's start and of the peak."""
    from furutalab.ident.replay import Window

    th = rec.data["theta"]
    i_pk = int(np.argmax(np.abs(th)))
    if abs(th[i_pk]) < 0.5 * np.pi or i_pk + 20 > th.size:
        raise ParameterError(
            f"{rec.path!r}: the arm reaches {th[i_pk]:.3g} rad at most, or stops there at the end of the recording; "
            "the pulse must drive it into an end stop and back"
        )
    i_on = int(np.nonzero(np.abs(th[: i_pk + 1]) >= abs(th[i_pk]) - 6 * COUNT)[0][0])
    flight = Window(0, i_on)
    w = {"theta": float(np.std(flight.take(rec, "theta"))), "Im": float(np.std(flight.take(rec, "Im")))}
    return _residual(rec, rig, w, lambda v: start_state(rec, flight), window=flight), i_on, i_pk


def _pulse_parts(rec: QuarcRecording, base: Rig) -> tuple[dict[str, Estimate], Rig]:
    if rec.kind != "voltage-pulse":
        raise ParameterError(f"the arm's inertia needs a voltage-pulse recording, got {rec.kind!r}")
    motor = fit_motor(rec)
    rig = apply(base, {k: e.value for k, e in motor.items()})
    return motor, Rig(rig.params, rig.hardware.replace(stops=None), rig.payload)


def fit_pulse(rec: QuarcRecording, base: Rig) -> KindFit:
    """Fit a voltage pulse into the end stop.

    1. ``R_m``, ``k_m`` from the electrical equation (:func:`fit_motor`);
    2. ``J_arm`` [kg m^2] by output error on theta and the current over the flight from rest to just before
       the stop, with the cable and the arm friction of ``base`` (from :func:`fit_cable`);
    3. the stop's angle [rad], stiffness ``k_stop`` [N m/rad] and ``restitution`` from the contact alone
       (:func:`_contact_fit`), since the pendulum, which is not logged, whips round after the impact.
    """
    motor, rig = _pulse_parts(rec, base)
    resid, i_on, i_pk = _flight(rec, rig)
    p = rig.params
    fit = fit_output_error(
        resid,
        [Param("J_arm", p.J_arm, 0.05 * p.J_arm, 20 * p.J_arm, p.J_arm, "kg m^2")],
        method="voltage pulse, output error on theta and I_m (flight to the stop)",
    )
    contact = _contact_fit(rec, apply(rig, {"J_arm": fit.value("J_arm")}), max(i_on - 2, 3), min(i_pk + 25, rec.t.size))
    return KindFit(
        rec.kind, rec.path, fit, "voltage amplifier, R-L motor; push-only stop", extra=motor, contact=contact
    )


def fit_arm(cable: QuarcRecording, pulse: QuarcRecording, base: Rig) -> KindFit:
    """The arm from a cable return and a voltage pulse together: ``J_arm``, the cable (``k_cable``,
    ``theta_rest``) and the friction (``c_arm``, ``v_arm``) by output error on both recordings at once (the
    cable return alone fixes only their ratios to the inertia; the pulse's known motor torque fixes the
    scale), then the motor constants and the stop as :func:`fit_pulse` does."""
    if cable.kind != "cable-return":
        raise ParameterError(f"fit_arm needs a cable-return recording first, got {cable.kind!r}")
    motor, rig = _pulse_parts(pulse, base)
    w = release(cable)
    r_cable = _residual(cable, rig, {"theta": COUNT}, _release_state)
    r_pulse, i_on, i_pk = _flight(pulse, rig)

    def resid(v: dict[str, float]) -> NDArray[np.float64]:
        a, b = r_cable(v), r_pulse(v)
        return np.concatenate([a / np.sqrt(a.size), b / np.sqrt(b.size)])  # each recording weighs the same

    p = rig.params
    start = fit_cable(cable, rig).values()
    params = [
        Param("J_arm", p.J_arm, 0.05 * p.J_arm, 20 * p.J_arm, p.J_arm, "kg m^2"),
        Param("k_cable", start["k_cable"], 0.01 * start["k_cable"], 100 * start["k_cable"], unit="N m/rad"),
        Param("theta_rest", start["theta_rest"], start["theta_rest"] - 0.3, start["theta_rest"] + 0.3, unit="rad"),
        Param("c_arm", start["c_arm"], 0.0, 100 * start["c_arm"] + 1e-6, unit="N m s/rad"),
        Param("v_arm", start["v_arm"], 0.005, 20.0, unit="rad/s"),
        *_release_params(cable, w, start),
    ]
    fits = []
    for J0 in (p.J_arm, 0.4 * p.J_arm):  # two starts: the pulse's inertia and the cable's friction trade off
        ps = [dataclasses.replace(q, start=J0) if q.name == "J_arm" else q for q in params]
        fits.append(fit_output_error(resid, ps, fixed={"c": 0.0}, method="cable return + pulse flight, output error"))
    fit = min(fits, key=lambda f: f.rss)
    found = {n: fit.value(n) for n in (*fit.names, *fit.fixed)}
    contact = _contact_fit(pulse, apply(rig, found), max(i_on - 2, 3), min(i_pk + 25, pulse.t.size))
    return KindFit(
        "arm",
        f"{cable.path} + {pulse.path}",
        fit,
        "linear cable spring, saturating friction; voltage amplifier, R-L motor; push-only stop",
        extra=motor,
        contact=contact,
    )
