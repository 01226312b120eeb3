"""The arm from a voltage pulse, alone or with a cable return (docs/identification.md, "Real recordings").

The cable return identifies the cable and the arm friction as ratios to the total arm inertia
``E = J_arm + m R^2``; a voltage pulse, whose torque ``k_m I_m`` is known once the motor is fitted
(:func:`~furutalab.ident.realfits.fit_motor`), identifies ``E`` itself from the flight to the end stop. So:

1. ``R_m``, ``k_m`` from the aligned electrical equation;
2. ``E`` by output error on theta and ``I_m`` over the flight, with the cable return's ratios; the uncertainty
   of the ratios and of the motor constants is carried into ``E``'s draws (:func:`~furutalab.ident.oe.propagate`);
3. the consistency check: ``E`` and the ratios fitted to the pulse alone, compared with the cable return's
   ratios (:func:`~furutalab.ident.validation.consistency`);
4. cross-recording prediction: the pulse flight predicted with the cable return's ratios (and the pulse-alone
   ``E``), the cable return predicted with the pulse-alone ratios;
5. the end-stop contact (stiffness, restitution) from the contact alone, since the pendulum, which is not
   logged, whips round after the impact, with the uncertainty of ``E``, the ratios and the motor carried into
   its draws (the rebound depends on them: on the simulated rig the restitution's error follows ``E``'s);
6. the splits ``J_arm = E - m R^2``, ``k_cable = (k/E) E`` ... with the datasheet's ``m``, ``R``.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from furutalab.errors import ParameterError
from furutalab.ident.fits import Estimate
from furutalab.ident.oe import OEFit, Param, fit_output_error, propagate
from furutalab.ident.quarc import QuarcRecording
from furutalab.ident.realfits import (
    START_NAMES,
    KindFit,
    apply,
    arm_to_rig,
    fit_cable,
    fit_motor,
    noise_segments,
    point,
    predictor,
    release,
    release_predictor,
    select,
    validate_fit,
    weighted,
)
from furutalab.ident.replay import COUNT, Window, fit_percent, simulate_kind, start_state
from furutalab.ident.replay import channels as sim_channels
from furutalab.ident.splits import QUBE_TOLERANCE, Tolerance, datasheet_draws, derive
from furutalab.ident.uncertainty import Rounded
from furutalab.ident.validation import consistency
from furutalab.plant.params import PendulumParams
from furutalab.plant.rig import Rig
from furutalab.plant.rig_effects import EndStops

__all__ = ["fit_pulse", "fit_arm", "flight_window"]


def flight_window(rec: QuarcRecording) -> tuple[Window, int, int]:
    """The pulse's flight from rest to just before the stop.

    Parameters
    ----------
    rec : QuarcRecording
        A voltage pulse.

    Returns
    -------
    tuple
        The flight's :class:`~furutalab.ident.replay.Window`, the index of the contact's start and of the peak.

    Raises
    ------
    ParameterError
        The arm never reaches the stop (it stays below 90 degrees) or the recording ends at the peak.
    """
    th = rec.data["theta"]
    i_pk = int(np.argmax(np.abs(th)))
    if abs(th[i_pk]) < 0.5 * np.pi or i_pk + 20 > th.size:
        raise ParameterError(
            f"{rec.path!r}: the arm reaches {th[i_pk]:.3g} rad at most, or stops there at the end of the recording; "
            "the pulse must drive it into an end stop and back"
        )
    i_on = int(np.nonzero(np.abs(th[: i_pk + 1]) >= abs(th[i_pk]) - 6 * COUNT)[0][0])
    return Window(0, i_on), i_on, i_pk


def _contact_fit(
    rec: QuarcRecording, base: Rig, arm: dict[str, float], i_on: int, i_end: int
) -> tuple[OEFit, Callable[[dict[str, float]], NDArray[np.float64]]]:
    """The end-stop contact alone, on the whole rig (arm, pendulum, motor at the recorded voltage, cable,
    friction), from the recorded angle and speed just before the stop into the stop and back out; and its
    residual, which also takes the arm's values ``arm`` (``E``, the ratios, the motor), so that their
    uncertainty can be carried into the contact's (:func:`~furutalab.ident.oe.propagate`).

    The pendulum, which is not logged, is started where the rig's own flight from rest puts it at the contact
    (an impulsive contact would see only the arm's effective inertia ``E - F^2/G``; the QUBE's lasts several
    samples, over which the pendulum's coupling and the back-EMF braking matter: without them the stiffness
    came out 3.5 times low on the simulated rig)."""
    th = rec.data["theta"]
    t = rec.t[i_on:i_end] - rec.t[i_on]
    v0 = float((th[i_on] - th[i_on - 3]) / (rec.t[i_on] - rec.t[i_on - 3]))
    volts = rec.data["Vm"][i_on:i_end]
    y = Window(i_on, i_end).take(rec, "theta")
    peak = float(np.max(y))
    to_rig = arm_to_rig(base.params)

    @functools.lru_cache(maxsize=16)
    def flight(key: tuple[tuple[str, float], ...]) -> tuple[Rig, float, float]:
        rig = apply(base, to_rig(dict(key)))
        free = Rig(rig.params, rig.hardware.replace(stops=None), rig.payload)
        x0 = start_state(rec, Window(0, 1))
        fl = simulate_kind("voltage-pulse", free, float(rec.t[i_on] - rec.t[0]), rec.dt, x0, rec.data["Vm"][: i_on + 1])
        return free, float(fl.x[i_on, 1]), float(fl.x[i_on, 3])

    def resid(v: dict[str, float]) -> NDArray[np.float64]:
        free, phi_on, phid_on = flight(tuple((k, float(v.get(k, x))) for k, x in sorted(arm.items())))
        hw = free.hardware.replace(stops=EndStops(v["stop_angle"], v["k_stop"], v["restitution"]))
        x0 = (v["theta_on"], phi_on, v["v_on"], phid_on)
        r = simulate_kind("voltage-pulse", Rig(free.params, hw), float(t[-1]), rec.dt, x0, volts)
        return (sim_channels("voltage-pulse", r, hw)["theta"][: t.size] - y) / COUNT

    p = flight(tuple(sorted(arm.items())))[0].params
    k0 = (p.E - p.F**2 / p.G) * (v0 / COUNT) ** 2 / 16
    pos = (0.0, np.inf)
    params = [
        Param("stop_angle", peak - 4 * COUNT, peak - 20 * COUNT, peak, 0.75 * np.pi, "rad", (0.0, np.pi)),
        Param("k_stop", k0, 0.01 * k0, 100 * k0, unit="N m/rad", physical=pos),
        Param("restitution", 0.5, 0.15, 1.0, physical=(0.0, 1.0)),
        Param("theta_on", float(y[0]), float(y[0]) - COUNT, float(y[0]) + COUNT, unit="rad"),
        Param("v_on", v0, 0.5 * v0, 1.5 * v0, unit="rad/s", physical=pos),
    ]
    fit = fit_output_error(
        resid,
        params,
        fixed=dict(arm),
        method="end-stop contact, output error (whole rig)",
        segments=[y.size],
        rounded=[Rounded(y / COUNT, 1.0)],
    )
    return fit, resid


def _base_ratios(rig: Rig) -> dict[str, float]:
    """The ratios of a rig's own cable and arm friction to its total arm inertia (a pulse without a cable
    return takes them from the preset)."""
    p, hw = rig.params, rig.hardware
    out = {"c/E": p.c / p.E, "k/E": 0.0, "theta_rest": 0.0}
    if hw.cable is not None:
        out.update({"k/E": hw.cable.stiffness / p.E, "theta_rest": hw.cable.rest})
    if hw.friction is not None and hw.friction.kind == "tanh":
        out.update({"c_arm/E": hw.friction.T_c / hw.friction.v_eps / p.E, "v_arm": hw.friction.v_eps})
    return out


def _motor_draws(motor: dict[str, Estimate], n: int, seed: int = 2) -> dict[str, NDArray[np.float64]]:
    """Normal draws of the motor constants with their intervals as 95 % half-widths."""
    rng = np.random.default_rng(seed)
    return {k: e.value + (e.ci95[1] - e.ci95[0]) / 3.92 * rng.standard_normal(n) for k, e in motor.items()}


def _arm_split(
    E: OEFit, ratios: dict[str, tuple[float, NDArray[np.float64]]], p: PendulumParams, tol: Tolerance
) -> dict[str, Estimate]:
    """``J_arm``, ``k_cable``, ``c``, ``T_arm`` from ``E`` and the ratios (point, draws), draw by draw."""
    n = E.draws.shape[0]
    ds = datasheet_draws(p, tol, n, seed=3)
    draws: dict[str, Any] = {**ds, "E": E.draw("E")}
    pt: dict[str, Any] = {"m": p.m, "l": p.l, "R": p.R, "g": p.g, "E": E.value("E")}
    for k, (v, d) in ratios.items():
        key = k.replace("/E", "").replace("_", "")
        pt[key], draws[key] = v, d
    how = f"with the datasheet's m, R (95 % tolerances: m {tol.m:g} kg, R {tol.R:g} m)"
    f: dict[str, tuple[Callable[..., Any], str]] = {
        "J_arm": (lambda E, m, R, **_: E - m * R**2, "J_arm = E - m R^2 " + how),
        "k_cable": (lambda E, k, **_: k * E, "k_cable = (k/E) E"),
    }
    if "c" in pt:
        f["c"] = (lambda E, c, **_: c * E, "c = (c/E) E")
    if "carm" in pt:
        f["T_arm"] = (lambda E, carm, varm, **_: carm * varm * E, "T_arm = (c_arm/E) v_arm E")
    if "Tarm" in pt:
        f["T_arm"] = (lambda E, Tarm, **_: Tarm * E, "T_arm = (T_arm/E) E")
    return derive(f, pt, draws)


def _pulse_fits(
    rec: QuarcRecording, base: Rig, cable: OEFit | None
) -> tuple[dict[str, Estimate], OEFit, OEFit, OEFit, Any, dict[str, Any]]:
    """The motor, the flight's ``E`` (first part and whole, with the propagated uncertainty), ``E`` and the
    shared ratios fitted to the pulse alone, the predictor and the ratios used."""
    motor = fit_motor(rec)
    m = {k: e.value for k, e in motor.items()}
    rig = apply(base, m)
    rig = Rig(rig.params, rig.hardware.replace(stops=None), rig.payload)
    ratios = _base_ratios(base) if cable is None else {k: v for k, v in point(cable).items() if k not in START_NAMES}
    flight, _, _ = flight_window(rec)
    th, im = flight.take(rec, "theta"), flight.take(rec, "Im")
    channels = {"theta": float(np.std(th)), "Im": float(np.std(im))}
    predict = predictor(rec, rig, lambda v: start_state(rec, flight), arm_to_rig(rig.params))
    p = rig.params
    par = Param("E", p.E, 1.01 * p.m * p.R**2, 10 * p.E, unit="kg m^2", physical=(0.0, np.inf))
    fixed = {**ratios, **m}
    _, full, first, _ = select(rec, predict, channels, {"given the cable": ([[par]], fixed)}, flight, "pulse flight")
    nuis = _motor_draws(motor, full.draws.shape[0])
    if cable is not None:
        nuis.update({k: cable.draw(k) for k in cable.names if k not in START_NAMES})
    resid = weighted(rec, predict, channels, flight)
    full = propagate(full, resid, nuis)
    # the ratios both recordings fit, except one the cable return pinned to a bound (no spread to compare)
    names = ("k/E", "c/E", "c_arm/E", "T_arm/E")
    shared = [k for k in names if cable is not None and k in cable.names and np.ptp(cable.draw(k)) > 0]
    alone_params = [dataclasses.replace(par, start=full.value("E"))]
    for k in shared:
        alone_params.append(Param(k, ratios[k], 0.0, 100 * ratios[k] + 1e-9, physical=(0.0, np.inf)))
    seg, rnd = noise_segments(rec, channels, flight)
    alone = fit_output_error(
        resid,
        alone_params,
        fixed={k: v for k, v in fixed.items() if k not in shared},
        method="pulse flight alone",
        segments=seg,
        rounded=rnd,
    )
    info = {"ratios": ratios, "shared": shared, "flight": flight, "nuisance": nuis}
    return motor, first, full, alone, predict, info


def fit_pulse(
    rec: QuarcRecording, base: Rig, cable: KindFit | None = None, *, tolerance: Tolerance = QUBE_TOLERANCE
) -> KindFit:
    """Fit a voltage pulse into the end stop (the module's steps 1, 2, 5, 6).

    Parameters
    ----------
    rec : QuarcRecording
        The voltage pulse.
    base : Rig
        The datasheet rig (with the pendulum already identified).
    cable : KindFit, optional
        A :func:`~furutalab.ident.realfits.fit_cable` result whose cable and arm friction ratios to use (and
        check); without one, ``base``'s.
    tolerance : Tolerance
        The datasheet values' uncertainty, carried into the splits.

    Returns
    -------
    KindFit
        The motor, the flight's ``E``, the contact, the splits, the consistency check (with ``cable``) and the
        validation.

    Raises
    ------
    ParameterError
        ``rec`` is not a voltage pulse.
    """
    if rec.kind != "voltage-pulse":
        raise ParameterError(f"the arm's inertia needs a voltage-pulse recording, got {rec.kind!r}")
    part = None if cable is None else cable.parts["cable return"]
    motor, first, full, alone, predict, info = _pulse_fits(rec, base, part)
    flight = info["flight"]
    _, i_on, i_pk = flight_window(rec)
    arm = {**info["ratios"], **{k: e.value for k, e in motor.items()}, "E": full.value("E")}
    values = arm_to_rig(base.params)(arm)
    contact, contact_resid = _contact_fit(rec, base, arm, max(i_on - 2, 3), min(i_pk + 25, rec.t.size))
    nuisance = {k: d for k, d in {**info["nuisance"], "E": full.draw("E")}.items() if k in arm}
    contact = propagate(contact, contact_resid, nuisance)  # the arm's uncertainty carried into the contact's
    values.update({n: contact.value(n) for n in ("stop_angle", "k_stop", "restitution")})
    ratios = {k: (v, np.full(full.draws.shape[0], v)) for k, v in info["ratios"].items() if k not in START_NAMES}
    if part is not None:
        ratios.update({k: (part.value(k), part.draw(k)) for k in ratios if k in part.names})
    derived = _arm_split(full, {k: r for k, r in ratios.items() if k != "theta_rest"}, base.params, tolerance)
    src = rec.path.rsplit("/", 1)[-1]
    val = validate_fit(rec, predict, full, first, flight, "theta", flight.take(rec, "Vm"))
    parts = {"pulse flight": full, "end-stop contact": contact}
    checks: dict[str, Any] = {}
    if part is not None and info["shared"]:
        names = info["shared"]
        checks["cable return vs pulse"] = {
            "names": names,
            **consistency({k: alone.draw(k) for k in names}, {k: part.draw(k) for k in names}, names),
        }
    prov = {k: f"{derived[k].method}, E from {src}" for k in ("J_arm",)}
    prov.update({k: f"identified from {src} (aligned electrical equation)" for k in ("R_m", "k_m")})
    prov.update({k: f"identified from {src} (end-stop contact)" for k in ("k_stop", "restitution")})
    prov["stop_angle"] = (
        f"datasheet: {src} cannot separate it" if "stop_angle" in contact.unidentified else f"identified from {src}"
    )
    return KindFit(
        rec.kind,
        rec.path,
        parts,
        "voltage amplifier, R-L motor; push-only stop",
        extra=motor,
        derived=derived,
        preset=values,
        provenance=prov,
        checks=checks,
        validation={rec.kind: val},
        auxiliary={"pulse flight alone": alone},
    )


def _cross(cable_rec: QuarcRecording, base: Rig, cable: KindFit, pulse_rec: QuarcRecording, pulse: KindFit) -> dict:
    """Each recording predicted by the other's fit: the pulse flight with the cable return's ratios (and the
    pulse-alone ``E``); the cable return with the pulse-alone ratios (and the cable return's other values)."""
    alone, cab = pulse.auxiliary["pulse flight alone"], cable.parts["cable return"]
    flight = flight_window(pulse_rec)[0]
    motor = {k: e.value for k, e in pulse.extra.items()}
    rig = apply(base, motor)
    rig = Rig(rig.params, rig.hardware.replace(stops=None), rig.payload)
    pred = predictor(pulse_rec, rig, lambda v: start_state(pulse_rec, flight), arm_to_rig(rig.params))
    v = {**point(cab), **motor, "E": alone.value("E")}
    th = pred(v, flight)["theta"]
    out = {"cable return -> pulse flight": fit_percent(flight.take(pulse_rec, "theta"), th)}
    w = release(cable_rec)
    pc = release_predictor(cable_rec, base, arm_to_rig(base.params))
    v = {**point(cab), **{k: alone.value(k) for k in alone.names if k != "E"}}
    out["pulse flight -> cable return"] = fit_percent(w.take(cable_rec, "theta"), pc(v, w)["theta"])
    return out


def fit_arm(
    cable: QuarcRecording,
    pulse: QuarcRecording,
    base: Rig,
    *,
    friction: str = "auto",
    tolerance: Tolerance = QUBE_TOLERANCE,
    validate: bool = True,
) -> KindFit:
    """The arm from a cable return and a voltage pulse, each fitted for what it identifies.

    The module's steps; the consistency check between them and each one's prediction of the other.

    Parameters
    ----------
    cable : QuarcRecording
        The cable return.
    pulse : QuarcRecording
        The voltage pulse.
    base : Rig
        The datasheet rig (with the pendulum already identified).
    friction : str
        The arm friction law (:data:`~furutalab.ident.realfits.ARM_FRICTION_MODELS`) or ``"auto"``.
    tolerance : Tolerance
        The datasheet values' uncertainty.
    validate : bool
        ``False`` (a given ``friction`` only) skips the cable return's held-out fit.

    Returns
    -------
    KindFit
        Both recordings' parts, the splits, the checks and the validation.

    Raises
    ------
    ParameterError
        ``cable`` is not a cable return, or ``pulse`` not a voltage pulse.
    """
    if cable.kind != "cable-return":
        raise ParameterError(f"fit_arm needs a cable-return recording first, got {cable.kind!r}")
    c = fit_cable(cable, base, friction=friction, validate=validate)
    p = fit_pulse(pulse, base, c, tolerance=tolerance)
    values = {**c.preset, **p.preset}
    prov = {**c.provenance, **p.provenance}
    for k in ("k_cable", "c", "T_arm"):
        if k in p.derived:
            prov[k] = f"{p.derived[k].method}: ratio from {cable.path.rsplit('/', 1)[-1]}, E from the pulse"
    return KindFit(
        "arm",
        f"{cable.path} + {pulse.path}",
        {**c.parts, **p.parts},
        f"{c.model}; {p.model}",
        c.scores,
        extra=p.extra,
        derived=p.derived,
        preset=values,
        provenance=prov,
        checks={**p.checks, "cross-recording fit %": _cross(cable, base, c, pulse, p)},
        validation={**c.validation, **p.validation},
        auxiliary=p.auxiliary,
    )
