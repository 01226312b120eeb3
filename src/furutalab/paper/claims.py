"""The paper's comparative claims (Section 4) as checks against measured results.

Each claim quotes the paper, names the figure and states how it is tested; :func:`evaluate` turns the
measured metrics (mean and spread over seeds) into a verdict: "holds", "partly" or "does not hold", with the
numbers and, where the reproduction disagrees, the likely reason.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["Claim", "CLAIMS", "evaluate"]

Results = dict[str, Any]  # scenario id -> ExperimentResult


@dataclass(frozen=True)
class Claim:
    """One comparative sentence of Section 4 and its test."""

    id: str
    figure: str
    scenario: str
    claim: str
    test: str
    check: Callable[..., tuple[str, str]]
    reason: str = ""
    also: tuple[str, ...] = ()  # further scenarios the check compares with


def _m(res: Any, ctrl: str, key: str) -> float:
    return float(res.metrics[ctrl][key])


def _fmt(res: Any, ctrl: str, key: str) -> str:
    v, s = res.metrics[ctrl][key], res.spread[ctrl][key]
    return f"{v:.4g}" if res.runs == 1 else f"{v:.4g} ± {s:.2g}"


def _list(res: Any, key: str, ctrls: tuple[str, ...] = ("lq", "ofsmc", "ofsmc_do")) -> str:
    return ", ".join(f"{c} {_fmt(res, c, key)}" for c in ctrls if c in res.metrics)


#: Relative difference below which two controllers count as equal (a tie is not a win).
TIE = 0.05


def _order(res: Any, key: str, best: str, others: tuple[str, ...], *, smaller: bool = True) -> tuple[str, str]:
    """'holds' if ``best`` beats every other controller on ``key`` by more than :data:`TIE`, 'partly' if it beats
    some of them, 'does not hold' if it beats none (ties and losses only)."""
    b = _m(res, best, key)
    outcomes = []
    for o in others:
        v = _m(res, o, key)
        scale = max(abs(b), abs(v), 1e-300)
        d = (v - b) / scale if smaller else (b - v) / scale
        outcomes.append("win" if d > TIE else ("loss" if d < -TIE else "tie"))
    if all(x == "win" for x in outcomes):
        verdict = "holds"
    elif any(x == "win" for x in outcomes):
        verdict = "partly"
    else:
        verdict = "does not hold"
    return verdict, f"{key}: " + _list(res, key, (best, *others)) + f" (differences under {TIE:.0%} count as ties)"


def _c_fig07_lq_overshoot(r: Any) -> tuple[str, str]:
    return _order(r, "phi_overshoot_pct", "lq", ("ofsmc", "ofsmc_do"))


def _c_fig07_lq_arm(r: Any) -> tuple[str, str]:
    v, _ = _order(r, "theta_settling_s", "lq", ("ofsmc", "ofsmc_do"), smaller=False)
    return v, "theta_settling_s: " + _list(r, "theta_settling_s") + "; theta_max_abs_rad: " + _list(
        r, "theta_max_abs_rad"
    )


def _c_fig07_ofsmc_overshoot(r: Any) -> tuple[str, str]:
    return _order(r, "phi_overshoot_pct", "ofsmc", ("lq",), smaller=False)


def _c_fig07_ofsmc_poor(r: Any) -> tuple[str, str]:
    v, m = _order(r, "theta_max_abs_rad", "ofsmc", ("lq",), smaller=False)
    return v, m + "; theta_settling_s: " + _list(r, "theta_settling_s", ("ofsmc", "lq"))


def _c_fig10_vs_simulation(rig: Any, nominal: Any) -> tuple[str, str]:
    ratios = [
        _m(rig, c, "phi_p2p_rad") / max(_m(nominal, c, "phi_p2p_rad"), 1e-12) for c in ("lq", "ofsmc", "ofsmc_do")
    ]
    v = "holds" if min(ratios) > 2 else ("partly" if max(ratios) > 2 else "does not hold")
    return v, (
        "steady phi_p2p_rad on the rig / in the nominal simulation: "
        + ", ".join(f"{c} {x:.3g}x" for c, x in zip(("lq", "ofsmc", "ofsmc_do"), ratios, strict=True))
    )


def _c_fig07_do_overshoot(r: Any) -> tuple[str, str]:
    return _order(r, "phi_overshoot_pct", "ofsmc_do", ("lq", "ofsmc"), smaller=False)


def _c_fig07_do_settling(r: Any) -> tuple[str, str]:
    return _order(r, "phi_settling_s", "ofsmc_do", ("lq", "ofsmc"))


def _c_fig07_do_arm(r: Any) -> tuple[str, str]:
    return _order(r, "theta_settling_s", "ofsmc_do", ("lq", "ofsmc"))


def _c_fig08_lq_pendulum(r: Any) -> tuple[str, str]:
    return _order(r, "tap2_phi_peak_rad", "lq", ("ofsmc", "ofsmc_do"))


def _c_fig08_lq_arm(r: Any) -> tuple[str, str]:
    return _order(r, "theta_max_abs_rad", "lq", ("ofsmc", "ofsmc_do"), smaller=False)


def _c_fig08_ofsmc_transient(r: Any) -> tuple[str, str]:
    lq = _m(r, "lq", "tap2_phi_settling_s")
    ok = [(_m(r, c, "tap2_phi_settling_s") <= 1.2 * lq) for c in ("ofsmc", "ofsmc_do")]
    v = "holds" if all(ok) else ("partly" if any(ok) else "does not hold")
    return v, "tap2_phi_settling_s (within 20 % of LQ counts as good): " + _list(r, "tap2_phi_settling_s")


def _c_fig08_do_arm(r: Any) -> tuple[str, str]:
    return _order(r, "theta_max_abs_rad", "ofsmc_do", ("ofsmc",))


def _c_swingup(r: Any) -> tuple[str, str]:
    s = _m(r, "ofsmc_do", "success_rate")
    v = "holds" if s == 1.0 else ("partly" if s > 0 else "does not hold")
    catch, settle = _fmt(r, "ofsmc_do", "catch_time_s"), _fmt(r, "ofsmc_do", "swingup_settle_s")
    return v, f"OFSMC/DO success_rate {s:.2f} over {r.runs} run(s); catch_time_s {catch}; swingup_settle_s {settle}"


def _c_fig10_lq_worst(r: Any) -> tuple[str, str]:
    worst = _m(r, "lq", "phi_p2p_rad") > max(_m(r, "ofsmc", "phi_p2p_rad"), _m(r, "ofsmc_do", "phi_p2p_rad"))
    fell = _m(r, "lq", "fell_rate") > 0
    v = "holds" if worst and fell else ("partly" if worst or fell else "does not hold")
    return v, "phi_p2p_rad: " + _list(r, "phi_p2p_rad") + "; fell_rate: " + _list(r, "fell_rate")


def _c_fig10_arm_shaken(r: Any) -> tuple[str, str]:
    p2p = _m(r, "lq", "theta_p2p_rad")
    v = "holds" if p2p > 0.1 else ("partly" if p2p > 0.02 else "does not hold")
    return v, "LQ theta_p2p_rad (steady, > 0.1 rad counts as shaken) " + _fmt(r, "lq", "theta_p2p_rad")


def _c_fig10_smc_better(r: Any) -> tuple[str, str]:
    ok = [_m(r, c, k) < _m(r, "lq", k) for c in ("ofsmc", "ofsmc_do") for k in ("phi_p2p_rad", "theta_p2p_rad")]
    ok = [ok[0] and ok[1], ok[2] and ok[3]]
    v = "holds" if all(ok) else ("partly" if any(ok) else "does not hold")
    return v, "phi_p2p_rad: " + _list(r, "phi_p2p_rad") + "; theta_p2p_rad: " + _list(r, "theta_p2p_rad")


def _c_fig11_do_best(r: Any) -> tuple[str, str]:
    a = _order(r, "theta_p2p_rad", "ofsmc_do", ("lq", "ofsmc"))[0]
    b = _order(r, "phi_p2p_rad", "ofsmc_do", ("lq", "ofsmc"))[0]
    v = "holds" if a == b == "holds" else ("does not hold" if a == b == "does not hold" else "partly")
    return v, "theta_p2p_rad: " + _list(r, "theta_p2p_rad") + "; phi_p2p_rad: " + _list(r, "phi_p2p_rad")


def _c_fig11_all_shaken(r: Any) -> tuple[str, str]:
    ok = [_m(r, c, "psi_p2p_rad") > 1e-3 and _m(r, c, "phi_p2p_rad") > 1e-3 for c in ("lq", "ofsmc", "ofsmc_do")]
    v = "holds" if all(ok) else ("partly" if any(ok) else "does not hold")
    return v, "psi_p2p_rad: " + _list(r, "psi_p2p_rad") + "; phi_p2p_rad: " + _list(r, "phi_p2p_rad")


def _c_fig12_do_better(r: Any) -> tuple[str, str]:
    keys = ("tap1_phi_peak_rad", "tap2_phi_peak_rad", "theta_p2p_rad", "theta_max_abs_rad")
    wins = [_m(r, "ofsmc_do", k) < _m(r, "ofsmc", k) for k in keys]
    v = "holds" if all(wins) else ("partly" if any(wins) else "does not hold")
    return v, "; ".join(f"{k}: " + _list(r, k, ("ofsmc_do", "ofsmc")) for k in keys)


def _c_fig12_lq_bad(r: Any) -> tuple[str, str]:
    keys = ("tap2_phi_peak_rad", "theta_p2p_rad")
    worse = [_m(r, "lq", k) > _m(r, "ofsmc_do", k) for k in keys]
    v = "holds" if all(worse) else ("partly" if any(worse) else "does not hold")
    return v, "; ".join(f"{k}: " + _list(r, k, ("lq", "ofsmc_do")) for k in keys)


_DOB_TAPS = (
    "The taps act on the pendulum axis. The default 'simo' observer inverts the first row of Eq. (1), "
    "which a pendulum-axis torque does not enter: it is unmatched and invisible to the DOB, so OFSMC/DO "
    "and OFSMC respond alike. The paper's rig (friction, model error) gives the DOB arm-channel work "
    "that the nominal simulation does not."
)

CLAIMS: tuple[Claim, ...] = (
    Claim(
        "fig07_lq_overshoot",
        "Fig. 7",
        "fig07_initial",
        "The LQ control system has the smallest overshoot in the pendulum position",
        "LQ has the smallest phi overshoot of the three",
        _c_fig07_lq_overshoot,
    ),
    Claim(
        "fig07_lq_arm",
        "Fig. 7",
        "fig07_initial",
        "[LQ has] poor regulation performance of the horizontal arm position",
        "LQ's arm settles last",
        _c_fig07_lq_arm,
        "Our LQ is the full-state design whose closed-loop poles the OFSMC's sliding surface copies, so on the "
        "nominal plant the arm responses nearly coincide; the paper's LQ weights are not given.",
    ),
    Claim(
        "fig07_ofsmc_overshoot",
        "Fig. 7",
        "fig07_initial",
        "The OFSMC system has also a big overshoot",
        "OFSMC overshoots more than LQ (its torque starts at 0 and reaches the surface at the rate Phi)",
        _c_fig07_ofsmc_overshoot,
    ),
    Claim(
        "fig07_ofsmc_poor",
        "Fig. 7",
        "fig07_initial",
        "The OFSMC system has also ... poor regulation",
        "OFSMC's arm moves more than LQ's (arm excursion)",
        _c_fig07_ofsmc_poor,
    ),
    Claim(
        "fig07_do_overshoot",
        "Fig. 7",
        "fig07_initial",
        "the OFSMC/DO system has the biggest overshoot [in the pendulum position]",
        "OFSMC/DO has the largest phi overshoot",
        _c_fig07_do_overshoot,
        "On the nominal plant the DOB has nothing to estimate (d_hat ~ 0), so OFSMC/DO is OFSMC to within "
        "its discretisation error; the ordering of two nearly equal numbers is not meaningful.",
    ),
    Claim(
        "fig07_do_settling",
        "Fig. 7",
        "fig07_initial",
        "[OFSMC/DO has the] shortest settling time in the pendulum position",
        "OFSMC/DO's phi settles first (2 % band)",
        _c_fig07_do_settling,
        "Without disturbance or model error the DOB adds nothing on the nominal plant; the paper's simulation "
        "may have included friction or model error that it does not state.",
    ),
    Claim(
        "fig07_do_arm",
        "Fig. 7",
        "fig07_initial",
        "[OFSMC/DO has] outstanding regulation performance of the horizontal arm",
        "OFSMC/DO's arm settles first",
        _c_fig07_do_arm,
        "As above: on the nominal plant the DOB has no arm-channel disturbance to remove.",
    ),
    Claim(
        "fig08_lq_pendulum",
        "Fig. 8",
        "fig08_taps",
        "The LQ control system has a good performance of pendulum position regulating",
        "LQ has the smallest pendulum peak after the 0.10 rad tap",
        _c_fig08_lq_pendulum,
    ),
    Claim(
        "fig08_lq_arm",
        "Fig. 8",
        "fig08_taps",
        "but the performance of horizontal position is bad because the LQ control system is designed as a SISO system",
        "LQ has the largest arm excursion under the taps",
        _c_fig08_lq_arm,
        "Our LQ is a full-state (4-state) design fed the true state, not a SISO loop.",
    ),
    Claim(
        "fig08_ofsmc_transient",
        "Fig. 8",
        "fig08_taps",
        "the OFSMC systems with/without DO system have good transient responses for the pendulum position control",
        "OFSMC and OFSMC/DO settle after the second tap within 20 % of LQ's time",
        _c_fig08_ofsmc_transient,
    ),
    Claim(
        "fig08_do_arm",
        "Fig. 8",
        "fig08_taps",
        "the OFSMC system with DO is more robust regulation performance than the OFSMC system without DO "
        "[horizontal position]",
        "OFSMC/DO's arm excursion is at least 5 % smaller than OFSMC's",
        _c_fig08_do_arm,
        _DOB_TAPS,
    ),
    Claim(
        "fig09_swingup",
        "Fig. 9",
        "fig09_swingup",
        "the swing-up motion is performed and the OFSMC/DO system is used for swing-up",
        "energy swing-up catches into OFSMC/DO and balances",
        _c_swingup,
    ),
    Claim(
        "fig10_vs_simulation",
        "Fig. 10",
        "fig10_rig_initial",
        "Experimental results are some difference with simulation results, because there is an uncertainty in "
        "real system that is not considered during designing control systems",
        "the rig's steady pendulum peak-to-peak is more than twice the nominal simulation's, for every controller",
        _c_fig10_vs_simulation,
        also=("fig07_initial",),
    ),
    Claim(
        "fig10_lq_worst",
        "Fig. 10",
        "fig10_rig_initial",
        "The LQ control system has the worst response ... and the pendulum is sometimes fallen down",
        "LQ has the largest steady pendulum peak-to-peak on the rig, and some seeds fall",
        _c_fig10_lq_worst,
        "Our rig LQ is a delay-aware discrete design on filtered rates; with the paper's unknown LQ weights and "
        "its real rig's unmodelled effects (actuator dynamics, nonlinearities) the margin may have been smaller.",
    ),
    Claim(
        "fig10_arm_shaken",
        "Fig. 10",
        "fig10_rig_initial",
        "In the response of the horizontal arm, the arm is shaken continuously",
        "LQ's arm keeps a steady peak-to-peak above 0.1 rad (the Coulomb-friction limit cycle)",
        _c_fig10_arm_shaken,
    ),
    Claim(
        "fig10_smc_better",
        "Fig. 10",
        "fig10_rig_initial",
        "the OFSMC with/without DO system has more good regulation performance than LQ system",
        "OFSMC and OFSMC/DO have smaller steady pendulum and arm peak-to-peak than LQ",
        _c_fig10_smc_better,
        "Without the DOB the OFSMC has no integral action against the arm's Coulomb friction: its limit cycle "
        "is larger than LQ's. With the DOB the friction is removed and OFSMC/DO is best.",
    ),
    Claim(
        "fig11_do_best",
        "Fig. 11",
        "fig11_rig_water_tip",
        "the OFSMC/DO system also has more good performance of the regulations than the performance of LQ and "
        "OFMC even when the surface of the water is sloshing",
        "OFSMC/DO has the smallest arm and pendulum peak-to-peak with the water tip",
        _c_fig11_do_best,
    ),
    Claim(
        "fig11_all_shaken",
        "Fig. 11",
        "fig11_rig_water_tip",
        "the position of the pendulum and horizontal arm are continuously shaken for all control systems",
        "every controller keeps a visible pendulum and slosh oscillation (> 1 mrad)",
        _c_fig11_all_shaken,
    ),
    Claim(
        "fig12_do_better",
        "Fig. 12",
        "fig12_rig_taps",
        "The OFSMC/DO system has better performance than the OFSMC system [under taps]",
        "OFSMC/DO has smaller tap peaks and arm motion than OFSMC",
        _c_fig12_do_better,
        "The DOB removes the arm's friction and so the arm's limit cycle, but it cannot see the pendulum-axis "
        "taps (unmatched); the resonant alpha = 0.3 Q filter adds some overshoot to the tap response.",
    ),
    Claim(
        "fig12_lq_bad",
        "Fig. 12",
        "fig12_rig_taps",
        "the response of the LQ control system is omitted because of too bad performance",
        "LQ is worse than OFSMC/DO under the rig taps (pendulum peak and arm motion)",
        _c_fig12_lq_bad,
        "Our delay-aware LQ with filtered rates is a stronger baseline than the paper's; the DOB's advantage shows "
        "on the arm (friction), not on the pendulum-axis taps.",
    ),
    Claim(
        "fig13_swingup",
        "Fig. 13",
        "fig13_rig_swingup",
        "the proposed control method has ability to implement swing-up system which starts from stable position "
        "to maintain the unstable inverted position",
        "on the rig every seed catches and balances with OFSMC/DO",
        _c_swingup,
    ),
)


def evaluate(results: Results) -> list[dict[str, str]]:
    """Evaluate every claim whose scenario was run; returns rows for the report, claims.csv and results.json."""
    rows = []
    for c in CLAIMS:
        if c.scenario not in results or any(a not in results for a in c.also):
            continue
        verdict, measured = c.check(results[c.scenario], *(results[a] for a in c.also))
        rows.append(
            {
                "id": c.id,
                "figure": c.figure,
                "claim": c.claim,
                "test": c.test,
                "measured": measured,
                "verdict": verdict,
                "reason": c.reason if verdict != "holds" else "",
            }
        )
    return rows
