"""The text report of an identification from real recordings (what ``furutalab identify --quarc`` prints):
per parameter the estimate, its 95 % interval and physical bounds, and what identifies it; the consistency
checks; the validation of every recording (docs/identification.md, "Validation")."""

from __future__ import annotations

from typing import Any

import numpy as np

from furutalab.ident.fits import Estimate
from furutalab.ident.realfits import START_NAMES, KindFit

__all__ = ["fit_table", "validation_table", "identification_report"]

_UNITS = {
    "mgl/G": "1/s^2",
    "b_p/G": "1/s",
    "T_pen/G": "1/s^2",
    "k/E": "1/s^2",
    "c/E": "1/s",
    "c_arm/E": "1/s",
    "T_arm/E": "1/s^2",
    "v_arm": "rad/s",
    "theta_rest": "rad",
    "E": "kg m^2",
    "G": "kg m^2",
    "J_pen": "kg m^2",
    "J_arm": "kg m^2",
    "b_p": "N m s/rad",
    "c": "N m s/rad",
    "T_pen": "N m",
    "T_arm": "N m",
    "k_cable": "N m/rad",
    "R_m": "Ohm",
    "k_m": "V s/rad",
    "k_stop": "N m/rad",
    "restitution": "",
    "stop_angle": "rad",
    "v_on": "rad/s",
}


def _bounds(b: tuple[float, float]) -> str:
    def f(x: float) -> str:
        return "inf" if x == np.inf else "-inf" if x == -np.inf else f"{x:g}"

    return f"[{f(b[0])}, {f(b[1])}]"


def _row(e: Estimate, bounds: tuple[float, float], source: str) -> str:
    lo, hi = e.ci95
    inside = bounds[0] <= lo and hi <= bounds[1]
    unit = _UNITS.get(e.name, "")
    return (
        f"  {e.name:12s} {e.value:11.5g} [{lo:11.5g}, {hi:11.5g}] {unit:10s} {_bounds(bounds):11s}"
        f"{'' if inside else ' OUTSIDE'}  {source}"
    )


def fit_table(name: str, f: KindFit) -> str:
    """One fit's parameters as text.

    First what the recordings identify (by the part that fits them), then the physical splits and the
    assumptions they rest on.

    Parameters
    ----------
    name : str
        The fit's name (a recording kind, or ``"arm"``).
    f : KindFit
        The fit.

    Returns
    -------
    str
        The table: estimate, 95 % interval, unit, physical bounds and source per parameter.
    """
    head = f"{name}: {f.model}"
    if f.scores:
        head += "  (held-out fit % " + ", ".join(f"{k} {v:.1f}" for k, v in f.scores.items()) + ")"
    rows = [head, f"  {'parameter':12s} {'estimate':>11s} {'95 % interval':^25s} {'unit':10s} {'bounds':11s}  source"]
    for part, fit in f.parts.items():
        est = fit.estimates()
        for i, n in enumerate(fit.names):
            if n not in START_NAMES and n not in ("theta_on", "v_on"):
                rows.append(_row(est[n], fit.physical[i], f"identified: {part}"))
        for n in fit.unidentified:
            rows.append(f"  {n:12s} {fit.fixed[n]:11.5g} {'(datasheet: ' + part + ' cannot separate it)'}")
    for e in f.extra.values():
        rows.append(_row(e, (0.0, np.inf), f"identified: {e.method}"))
    for e in f.derived.values():
        rows.append(_row(e, (0.0, np.inf), f"derived: {e.method}"))
    for part, fit in f.parts.items():
        for n in fit.notes:
            rows.append(f"  note ({part}): {n}")
    return "\n".join(rows)


def _check(name: str, c: dict[str, Any]) -> str:
    if "pass" not in c:
        return f"  {name}: " + ", ".join(f"{k} {v:.1f}" for k, v in c.items())
    per = ", ".join(f"{k} {v:+.1f} sigma" for k, v in c["per_name"].items())
    verdict = "PASS" if c["pass"] else "FAIL"
    return (
        f"  {name} on {', '.join(c['names'])}: {verdict}, discrepancy {c['sigmas']:.1f} sigma "
        f"(chi2 {c['chi2']:.3g}, {c['dof']} dof, p = {c['p']:.2g}; pulse alone - cable return: {per})"
    )


def validation_table(fits: dict[str, KindFit]) -> str:
    """Every recording's in-sample and held-out fit %, Ljung-Box whiteness and residual-input correlation.

    Parameters
    ----------
    fits : dict of str to KindFit
        The fits (their ``validation``).

    Returns
    -------
    str
        One row per validated recording.
    """
    rows = [
        f"  {'recording':17s} {'channel':7s} {'in-sample':>9s} {'held-out':>9s} {'from':>7s} {'Ljung-Box p':>11s}"
        f"  {'max |xcorr(r, u)| (95 % band)':30s}"
    ]
    for f in fits.values():
        for kind, v in f.validation.items():
            xc = v.get("input_xcorr")
            x = "no input" if xc is None else f"{xc['max']:.2f} at lag {xc['lag']:.0f} ({xc['band']:.2f})"
            rows.append(
                f"  {kind:17s} {v['channel']:7s} {v['fit_in_sample']:8.1f}% {v['fit_held_out']:8.1f}% "
                f"{v['held_out_from_s']:6.2f}s {v['ljung_box']['p']:11.2g}  {x}"
            )
    return "\n".join(rows)


def identification_report(fits: dict[str, KindFit]) -> str:
    """The whole report: each fit's table, the checks, the validation table.

    Parameters
    ----------
    fits : dict of str to KindFit
        The fits, as :func:`furutalab.ident.qube.identify_qube` returns them.

    Returns
    -------
    str
        The report.
    """
    out = [fit_table(k, f) for k, f in fits.items()]
    checks = [_check(n, c) for f in fits.values() for n, c in f.checks.items()]
    if checks:
        out.append("checks:\n" + "\n".join(checks))
    if any("pass" in c and not c["pass"] for f in fits.values() for c in f.checks.values()):
        out.append(
            "  a failed check is model-structure error (the two recordings' arm motions are not one linear cable "
            "and one friction law); it is reported, not absorbed into the intervals (docs/identification.md)"
        )
    out.append("validation (fit % = 100 (1 - NRMSE); held out: the recording's second half, from the time shown):")
    out.append(validation_table(fits))
    out.append(
        "  Ljung-Box rejects whiteness on encoder data even for the right model (the rounding of a smooth motion "
        "is a slowly varying error); the held-out and cross-recording fits are the informative checks"
    )
    return "\n".join(out)
