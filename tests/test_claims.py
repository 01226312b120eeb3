"""Verdicts from synthetic metrics: every branch of the one comparison rule (issue 17)."""

import math
from types import SimpleNamespace

import pytest

from furutalab.paper import claims as cl

NAN = float("nan")


def _res(values, spread=None, runs=20):
    """An ExperimentResult-like object: {controller: {metric: mean}} with a spread per entry."""
    spread = spread or {c: dict.fromkeys(m, 0.0) for c, m in values.items()}
    return SimpleNamespace(runs=runs, metrics=values, spread=spread)


def _three(key, lq, ofsmc, do, std=0.0, runs=20):
    vals = {"lq": {key: lq}, "ofsmc": {key: ofsmc}, "ofsmc_do": {key: do}}
    return _res(vals, {c: {key: std} for c in vals}, runs)


@pytest.mark.parametrize(
    ("lq", "ofsmc", "do", "std", "verdict"),
    [
        (10.0, 20.0, 30.0, 0.1, "holds"),  # LQ's overshoot is smallest, far beyond the spread
        (10.0, 20.0, 10.2, 0.1, "partly"),  # beats OFSMC, ties OFSMC/DO (0.2 within 2 x 1.96 x 0.1/sqrt(20) + 1)
        (10.0, 10.3, 10.5, 0.1, "tie"),  # everything within a percentage point: a tie, not a win
        (30.0, 20.0, 10.0, 0.1, "does not hold"),
        (10.0, 20.0, NAN, 0.1, "does not hold (no data)"),
        (10.0, 14.0, 14.0, 6.0, "tie"),  # 4 points apart, but the intervals over 20 seeds overlap
    ],
    ids=["holds", "partly", "tie-resolution", "does-not-hold", "nan", "tie-spread"],
)
def test_order_verdicts(lq, ofsmc, do, std, verdict):
    r = _three("phi_overshoot_pct", lq, ofsmc, do, std)
    assert cl._c_fig07_lq_overshoot(r)[0] == verdict


def test_the_spread_decides_between_a_win_and_a_tie():
    """The same means: a win with a small spread, a tie with a large one (95 % intervals of the means)."""
    small = _res({"a": {"x": 1.0}, "b": {"x": 1.1}}, {"a": {"x": 0.01}, "b": {"x": 0.01}})
    large = _res({"a": {"x": 1.0}, "b": {"x": 1.1}}, {"a": {"x": 0.2}, "b": {"x": 0.2}})
    assert cl.compare(small, "a", "b", "x") == "win"
    assert cl.compare(large, "a", "b", "x") == "tie"
    mean, half = cl.interval(large, "a", "x")
    assert half == pytest.approx(1.96 * 0.2 / math.sqrt(20))


def test_a_deterministic_run_ties_below_the_resolution():
    """One run has no spread: differences below the physical resolution (one encoder count) are ties."""
    count = 2 * math.pi / 4096
    r = _res({"a": {"x_rad": 0.010}, "b": {"x_rad": 0.010 + 1.5 * count}}, runs=1)
    assert cl.compare(r, "a", "b", "x_rad") == "tie"
    r = _res({"a": {"x_rad": 0.010}, "b": {"x_rad": 0.010 + 3 * count}}, runs=1)
    assert cl.compare(r, "a", "b", "x_rad") == "win"


def test_never_settled_is_worse_than_settled():
    r = _res({"a": {"x_s": 1.0}, "b": {"x_s": math.inf}})
    assert cl.compare(r, "a", "b", "x_s") == "win" and cl.compare(r, "b", "a", "x_s") == "loss"


def test_combine_and_threshold_branches():
    assert cl.combine(["win", "win"]) == "holds"
    assert cl.combine(["win", "tie"]) == "partly"
    assert cl.combine(["tie", "tie"]) == "tie"
    assert cl.combine(["tie", "loss"]) == "does not hold"
    assert cl.combine(["win", "nan"]) == "does not hold (no data)"
    assert cl.threshold([3.0, 4.0], lambda x: x > 2) == "holds"
    assert cl.threshold([1.0, 4.0], lambda x: x > 2) == "partly"
    assert cl.threshold([1.0, 1.0], lambda x: x > 2) == "does not hold"
    assert cl.threshold([NAN, 4.0], lambda x: x > 2) == "does not hold (no data)"


@pytest.mark.parametrize(
    ("p2p", "verdict"),
    [(0.05, "holds"), (1e-3, "does not hold"), (NAN, "does not hold (no data)")],
    ids=["shaken", "below-three-counts", "nan"],
)
def test_shaken_is_measured_in_encoder_counts(p2p, verdict):
    """fig11: 1 mrad is below one encoder count (1.5 mrad): not "visibly shaken"."""
    vals = {c: {"psi_p2p_rad": p2p, "phi_p2p_rad": p2p} for c in ("lq", "ofsmc", "ofsmc_do")}
    assert cl._c_fig11_all_shaken(_res(vals))[0] == verdict


def test_swingup_claim_branches():
    def r(s):
        m = {"success_rate": s, "catch_time_s": 2.0, "swingup_settle_s": 3.0}
        return _res({"ofsmc_do": m}, {"ofsmc_do": dict.fromkeys(m, 0.0)})

    assert [cl._c_swingup(r(s))[0] for s in (1.0, 0.5, 0.0, NAN)] == [
        "holds",
        "partly",
        "does not hold",
        "does not hold (no data)",
    ]


def test_every_claim_is_evaluated_with_a_known_verdict():
    """Every claim's check runs on synthetic results and returns one of the declared verdicts."""
    keys = {k for c in cl.CLAIMS for k in ("phi_overshoot_pct",)}
    metrics = [
        "phi_overshoot_pct", "theta_settling_s", "theta_max_abs_rad", "phi_settling_s", "tap1_phi_peak_rad",
        "tap2_phi_peak_rad", "tap2_phi_settling_s", "success_rate", "catch_time_s", "swingup_settle_s",
        "phi_p2p_rad", "theta_p2p_rad", "fell_rate", "psi_p2p_rad",
    ]  # fmt: skip
    keys |= set(metrics)
    vals = {c: {k: 1.0 + i for k in keys} for i, c in enumerate(("lq", "ofsmc", "ofsmc_do"))}
    res = _res(vals)
    results = {c.scenario: res for c in cl.CLAIMS}
    rows = cl.evaluate(results)
    assert len(rows) == len(cl.CLAIMS)
    assert {r["verdict"] for r in rows} <= set(cl.VERDICTS)
