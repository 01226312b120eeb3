"""The paper's comparative claims (Section 4) as checks against measured results.

Each claim quotes the paper, names the figure and states how it is tested; :func:`evaluate` turns the
measured metrics (mean and spread over seeds) into a verdict (:data:`VERDICTS`), with the numbers and, where
the reproduction disagrees, the likely reason.

One rule decides every comparison (:func:`compare`): a difference counts only when it exceeds its uncertainty,
the 95 % interval of each mean over seeds, and never less than the metric's physical resolution (one encoder
count, five control periods, ...); otherwise it is a tie. A metric that no run has (NaN) gives "does not hold
(no data)". See ``docs/claims.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = [
    "Claim",
    "CLAIMS",
    "VERDICTS",
    "compare",
    "combine",
    "evaluate",
    "evaluate_both",
    "interval",
    "resolution",
    "threshold",
]

Results = dict[str, Any]  # scenario id -> ExperimentResult


@dataclass(frozen=True)
class Claim:
    """One comparative sentence of Section 4 and its test (docs/claims.md).

    Parameters
    ----------
    id : str
        The claim's identifier.
    figure : str
        The paper's figure it is about (``"Fig. 7"``).
    scenario : str
        The experiment id whose results it is checked on (:data:`furutalab.paper.experiments.EXPERIMENTS`).
    claim : str
        The paper's sentence.
    test : str
        How it is tested, in words.
    check : callable
        ``check(result, *also_results) -> (verdict, measured)``, one of :data:`VERDICTS` and the numbers.
    reason : str
        The likely reason when the reproduction disagrees.
    also : tuple of str
        Further scenarios the check compares with.
    """

    id: str
    figure: str
    scenario: str
    claim: str
    test: str
    check: Callable[..., tuple[str, str]]
    reason: str = ""
    also: tuple[str, ...] = ()  # further scenarios the check compares with


#: The verdicts. "tie": the compared numbers differ by less than their uncertainty.
VERDICTS = ("holds", "partly", "tie", "does not hold", "does not hold (no data)")

#: One encoder count of the simulated rig (4096 counts per revolution) [rad]: no angle difference below it is
#: physical.
ENCODER_COUNT_RAD = 2.0 * math.pi / 4096

#: The resolution of a metric, by the unit its name ends in: the smallest difference that means something
#: even for a deterministic run. Angles: one encoder count. Times: 0.1 s, because a 2 % settling time moves by
#: 0.1-1 s when its (arbitrary) band moves by half a percentage point (Fig. 7's runs: LQ's phi settles at 2.85,
#: 2.73, 2.63 s for bands of 1.5, 2 and 2.5 %). Overshoots: one percentage point. Torques: 1 mN m.
RESOLUTION = {"_rad": ENCODER_COUNT_RAD, "_s": 0.1, "_pct": 1.0, "_nm": 1e-3, "_rate": 0.0}


def resolution(key: str) -> float:
    """Return the resolution of metric ``key`` (:data:`RESOLUTION`, by the suffix of its name).

    Parameters
    ----------
    key : str
        A metric name, ending in its unit (``"phi_settling_s"``).

    Returns
    -------
    float
        The smallest difference that means something, in the metric's unit; 0 for an unknown unit.

    Examples
    --------
    >>> resolution("phi_settling_s"), resolution("u_peak_nm"), resolution("count")
    (0.1, 0.001, 0.0)
    """
    for suffix, r in RESOLUTION.items():
        if key.endswith(suffix):
            return r
    return 0.0


def _m(res: Any, ctrl: str, key: str) -> float:
    return float(res.metrics[ctrl][key])


def interval(res: Any, ctrl: str, key: str) -> tuple[float, float]:
    """Return the mean of ``key`` over seeds and its uncertainty.

    The uncertainty is the 95 % half-width of the mean (1.96 s / sqrt(n)), at least the metric's
    :func:`resolution`.

    Parameters
    ----------
    res : ExperimentResult
        The results of one scenario (its ``metrics`` and ``spread`` by controller, and the number of ``runs``).
    ctrl : str
        The controller's name.
    key : str
        The metric's name.

    Returns
    -------
    mean : float
        The mean over seeds, in the metric's unit.
    half_width : float
        Its uncertainty, in the same unit.

    Examples
    --------
    >>> from types import SimpleNamespace as R
    >>> r = R(runs=4, metrics={"lq": {"x_s": 1.0}}, spread={"lq": {"x_s": 0.5}})
    >>> interval(r, "lq", "x_s")
    (1.0, 0.49)
    """
    mean, std, n = _m(res, ctrl, key), float(res.spread[ctrl][key]), max(int(res.runs), 1)
    half = 1.96 * std / math.sqrt(n) if n > 1 else 0.0
    return mean, max(half, resolution(key))


def compare(res: Any, a: str, b: str, key: str, *, smaller: bool = True) -> str:
    """Compare controllers ``a`` and ``b`` on metric ``key``, beyond both uncertainties.

    ``"win"`` if ``a`` is better than ``b`` (smaller, or larger with ``smaller=False``) by more than the two
    uncertainties of :func:`interval` together (the 95 % intervals do not overlap), ``"loss"`` if worse by as much,
    ``"tie"`` otherwise, and ``"nan"`` when either has no data.

    Parameters
    ----------
    res : ExperimentResult
        The results of one scenario (its ``metrics`` and ``spread`` by controller, and the number of ``runs``).
    a, b : str
        The two controllers' names.
    key : str
        The metric's name.
    smaller : bool
        True if smaller is better.

    Returns
    -------
    str
        ``"win"``, ``"loss"``, ``"tie"`` or ``"nan"``, for ``a`` against ``b``.

    Examples
    --------
    >>> from types import SimpleNamespace as R
    >>> r = R(runs=20, metrics={"a": {"x_s": 1.0}, "b": {"x_s": 2.0}}, spread={"a": {"x_s": 0.1}, "b": {"x_s": 0.1}})
    >>> compare(r, "a", "b", "x_s"), compare(r, "b", "a", "x_s"), compare(r, "a", "b", "x_s", smaller=False)
    ('win', 'loss', 'loss')
    """
    (va, ha), (vb, hb) = interval(res, a, key), interval(res, b, key)
    if math.isnan(va) or math.isnan(vb):
        return "nan"
    if math.isinf(va) or math.isinf(vb):
        if va == vb:
            return "tie"
        d = vb - va if smaller else va - vb
        return "win" if d > 0 else "loss"
    d = (vb - va) if smaller else (va - vb)
    return "win" if d > ha + hb else ("loss" if d < -(ha + hb) else "tie")


def combine(outcomes: list[str]) -> str:
    """Return a claim's verdict from its comparisons.

    All won: holds; some won: partly; all tied: tie; else does not hold. Any comparison without data makes it
    "does not hold (no data)".

    Parameters
    ----------
    outcomes : list of str
        Results of :func:`compare`.

    Returns
    -------
    str
        One of :data:`VERDICTS`.

    Examples
    --------
    >>> combine(["win", "win"]), combine(["win", "tie"]), combine(["tie"]), combine(["win", "nan"])
    ('holds', 'partly', 'tie', 'does not hold (no data)')
    """
    if "nan" in outcomes:
        return "does not hold (no data)"
    if outcomes and all(o == "win" for o in outcomes):
        return "holds"
    if any(o == "win" for o in outcomes):
        return "partly"
    if outcomes and all(o == "tie" for o in outcomes):
        return "tie"
    return "does not hold"


def threshold(values: list[float], ok: Callable[[float], bool]) -> str:
    """Return the verdict of a threshold test over several numbers: all pass, some pass, none (NaN: no data).

    Parameters
    ----------
    values : list of float
        The numbers tested.
    ok : callable
        ``ok(value) -> bool``, the test.

    Returns
    -------
    str
        One of :data:`VERDICTS` other than ``"tie"``.

    Examples
    --------
    >>> threshold([3.0, 4.0], lambda v: v > 2), threshold([1.0, 4.0], lambda v: v > 2)
    ('holds', 'partly')
    """
    if any(math.isnan(v) for v in values):
        return "does not hold (no data)"
    passed = [ok(v) for v in values]
    return "holds" if all(passed) else ("partly" if any(passed) else "does not hold")


def _fmt(res: Any, ctrl: str, key: str) -> str:
    v, s = res.metrics[ctrl][key], res.spread[ctrl][key]
    return f"{v:.4g}" if res.runs == 1 else f"{v:.4g} ± {s:.2g}"


def _list(res: Any, key: str, ctrls: tuple[str, ...] = ("lq", "ofsmc", "ofsmc_do")) -> str:
    return ", ".join(f"{c} {_fmt(res, c, key)}" for c in ctrls if c in res.metrics)


def _order(res: Any, key: str, best: str, others: tuple[str, ...], *, smaller: bool = True) -> tuple[str, str]:
    """Whether ``best`` beats each of ``others`` on ``key`` beyond the uncertainties (:func:`compare`)."""
    verdict = combine([compare(res, best, o, key, smaller=smaller) for o in others])
    return verdict, f"{key}: " + _list(res, key, (best, *others))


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
    ctrls = ("lq", "ofsmc", "ofsmc_do")
    ratios = [_m(rig, c, "phi_p2p_rad") / max(_m(nominal, c, "phi_p2p_rad"), ENCODER_COUNT_RAD) for c in ctrls]
    return threshold(ratios, lambda x: x > 2), (
        "steady phi_p2p_rad on the rig / in the nominal simulation (at least one encoder count): "
        + ", ".join(f"{c} {x:.3g}x" for c, x in zip(ctrls, ratios, strict=True))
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
    key = "tap2_phi_settling_s"
    lq, h = interval(r, "lq", key)
    vals = [_m(r, c, key) - interval(r, c, key)[1] for c in ("ofsmc", "ofsmc_do")]
    if math.isnan(lq):
        v = "does not hold (no data)"
    else:
        v = threshold(vals, lambda x: x <= 1.2 * lq + h)
    return v, f"{key} (within 20 % of LQ counts as good): " + _list(r, key)


def _c_fig08_do_arm(r: Any) -> tuple[str, str]:
    return _order(r, "theta_max_abs_rad", "ofsmc_do", ("ofsmc",))


def _c_swingup(r: Any) -> tuple[str, str]:
    s = _m(r, "ofsmc_do", "success_rate")
    v = threshold([s], lambda x: x == 1.0)
    if v == "does not hold" and s > 0:
        v = "partly"
    catch, settle = _fmt(r, "ofsmc_do", "catch_time_s"), _fmt(r, "ofsmc_do", "swingup_settle_s")
    return v, f"OFSMC/DO success_rate {s:.2f} over {r.runs} run(s); catch_time_s {catch}; swingup_settle_s {settle}"


def _c_fig10_lq_worst(r: Any) -> tuple[str, str]:
    worst = combine([compare(r, "lq", c, "phi_p2p_rad", smaller=False) for c in ("ofsmc", "ofsmc_do")])
    fell = threshold([_m(r, "lq", "fell_rate")], lambda x: x > 0)
    both = (worst, fell)
    if "does not hold (no data)" in both:
        v = "does not hold (no data)"
    elif both == ("holds", "holds"):
        v = "holds"
    elif "holds" in both or "partly" in both:
        v = "partly"
    else:
        v = "tie" if worst == "tie" else "does not hold"
    return v, "phi_p2p_rad: " + _list(r, "phi_p2p_rad") + "; fell_rate: " + _list(r, "fell_rate")


def _c_fig10_arm_shaken(r: Any) -> tuple[str, str]:
    p2p = _m(r, "lq", "theta_p2p_rad")
    v = threshold([p2p], lambda x: x > 0.1)
    if v == "does not hold" and p2p > 0.02:
        v = "partly"
    return v, "LQ theta_p2p_rad (steady, > 0.1 rad counts as shaken) " + _fmt(r, "lq", "theta_p2p_rad")


def _c_fig10_smc_better(r: Any) -> tuple[str, str]:
    outcomes = [compare(r, c, "lq", k) for c in ("ofsmc", "ofsmc_do") for k in ("phi_p2p_rad", "theta_p2p_rad")]
    return combine(outcomes), "phi_p2p_rad: " + _list(r, "phi_p2p_rad") + "; theta_p2p_rad: " + _list(
        r, "theta_p2p_rad"
    )


def _c_fig11_do_best(r: Any) -> tuple[str, str]:
    outcomes = [compare(r, "ofsmc_do", o, k) for k in ("theta_p2p_rad", "phi_p2p_rad") for o in ("lq", "ofsmc")]
    return combine(outcomes), "theta_p2p_rad: " + _list(r, "theta_p2p_rad") + "; phi_p2p_rad: " + _list(
        r, "phi_p2p_rad"
    )


#: "visibly shaken": a steady peak-to-peak of at least this many encoder counts
SHAKEN_COUNTS = 3


def _c_fig11_all_shaken(r: Any) -> tuple[str, str]:
    lim = SHAKEN_COUNTS * ENCODER_COUNT_RAD
    vals = [min(_m(r, c, "psi_p2p_rad"), _m(r, c, "phi_p2p_rad")) for c in ("lq", "ofsmc", "ofsmc_do")]
    return threshold(vals, lambda x: x > lim), "psi_p2p_rad: " + _list(r, "psi_p2p_rad") + "; phi_p2p_rad: " + _list(
        r, "phi_p2p_rad"
    ) + f" (shaken: > {SHAKEN_COUNTS} encoder counts, {lim:.2g} rad)"


def _c_fig12_do_better(r: Any) -> tuple[str, str]:
    keys = ("tap1_phi_peak_rad", "tap2_phi_peak_rad", "theta_p2p_rad", "theta_max_abs_rad")
    return combine([compare(r, "ofsmc_do", "ofsmc", k) for k in keys]), "; ".join(
        f"{k}: " + _list(r, k, ("ofsmc_do", "ofsmc")) for k in keys
    )


def _c_fig12_lq_bad(r: Any) -> tuple[str, str]:
    keys = ("tap2_phi_peak_rad", "theta_p2p_rad")
    return combine([compare(r, "ofsmc_do", "lq", k) for k in keys]), "; ".join(
        f"{k}: " + _list(r, k, ("lq", "ofsmc_do")) for k in keys
    )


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
        "OFSMC/DO's arm excursion is smaller than OFSMC's, beyond the uncertainty",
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
        "every controller keeps a visible pendulum and slosh oscillation (> 3 encoder counts)",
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
    """Evaluate every claim whose scenario was run, as rows for the report, claims.csv and results.json.

    Parameters
    ----------
    results : dict of str to ExperimentResult
        Results by experiment id (:func:`furutalab.paper.experiments.run_experiment`).

    Returns
    -------
    list of dict of str to str
        Per claim: ``id``, ``figure``, ``claim``, ``test``, ``measured``, ``verdict`` and ``reason`` (empty when
        it holds). Claims whose scenarios were not run are left out.

    Examples
    --------
    >>> evaluate({})
    []
    """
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


def _why(c: Claim, ours: dict[str, str], paper: dict[str, str]) -> str:
    """The reason of a claim judged in both setups, from the numbers of both."""
    vo, vp = ours["verdict"], paper["verdict"]
    if vo == "holds" and vp == "holds":
        return ""
    if vo == "holds":
        return f"Holds in our setup ({ours['measured']}) but {vp} in the paper's ({paper['measured']})."
    if vp == "holds":
        return f"Holds in the paper's setup ({paper['measured']}) but {vo} in ours ({ours['measured']})."
    return f"Fails in both setups: ours {vo} ({ours['measured']}); the paper's {vp} ({paper['measured']})." + (
        f" {c.reason}" if c.reason else ""
    )


def evaluate_both(ours: Results, paper: Results) -> list[dict[str, str]]:
    """Judge every claim in our setup and in the paper's (:mod:`furutalab.paper.setups`).

    Parameters
    ----------
    ours : dict of str to ExperimentResult
        Results of our setup, by experiment id.
    paper : dict of str to ExperimentResult
        Results of the paper's setup, by experiment id.

    Returns
    -------
    list of dict of str to str
        The rows of :func:`evaluate` on ``ours`` with ``verdict_paper`` and ``measured_paper``, and a reason
        that cites both (``"not run"`` where the paper's setup lacks the scenario).
    """
    by_id = {r["id"]: r for r in evaluate(paper)}
    rows = []
    for r in evaluate(ours):
        c = next(c for c in CLAIMS if c.id == r["id"])
        pr = by_id.get(r["id"], {"verdict": "does not hold (no data)", "measured": "not run"})
        rows.append({**r, "verdict_paper": pr["verdict"], "measured_paper": pr["measured"], "reason": _why(c, r, pr)})
    return rows
