"""Coverage of the identification's 95 % intervals on the simulated QUBE-Servo 3 with its real effects on
(issue 29, item 6; docs/identification.md, "Coverage on the simulated rig").

The 200-seed table is benchmarks/bench_ident_coverage.py; here 40 seeds. With ``n`` seeds an interval of true
coverage ``q`` covers Binomial(n, q) of them; the test accepts the counts that some ``q`` in the asked 90-98 %
produces with 99 % probability: at least the 0.5 % quantile of Binomial(n, 0.90), at most the 99.5 % quantile
of Binomial(n, 0.98). For 40 seeds that is 30..40: 40 seeds cannot tell 98 % from 100 % (0.98^40 = 45 %), so
over-coverage is the benchmark's to show.
"""

from __future__ import annotations

import numpy as np
import pytest

from furutalab.ident.coverage import binomial_band, coverage, summarise, truth_values
from furutalab.ident.replay import COUNT
from furutalab.ident.synthetic import coverage_truth, quantise, synthetic_recordings

SEEDS = 40


def test_binomial_band_is_the_central_99_percent():
    from scipy.stats import binom

    lo, hi = binomial_band(SEEDS)
    assert binom.cdf(lo - 1, SEEDS, 0.95) < 0.005 <= binom.cdf(lo, SEEDS, 0.95)
    assert binom.sf(hi, SEEDS, 0.95) < 0.005 or hi == SEEDS


def test_synthetic_recordings_repeat_the_shipped_experiments():
    from furutalab.data import qube_servo_3
    from furutalab.ident.quarc import read_quarc
    from furutalab.ident.replay import release

    recs = synthetic_recordings(coverage_truth(), 5)
    for kind, rec in recs.items():
        shipped = read_quarc(qube_servo_3(kind), kind)
        assert rec.dt == pytest.approx(shipped.dt)
        for name, col in rec.data.items():
            if name in ("alpha", "theta"):  # whole encoder counts
                steps = np.diff(col) / COUNT
                np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
        release(rec)  # the release (or the pulse) is found as in a real recording
    pulse = recs["voltage-pulse"]
    np.testing.assert_array_equal(
        pulse.data["Vm"], read_quarc(qube_servo_3("voltage-pulse"), "voltage-pulse").data["Vm"]
    )
    assert np.max(pulse.data["theta"]) > 2.3  # it drives the arm into the stop, as the shipped pulse does


def test_quantiser_is_unbiased_over_its_offset():
    a = np.linspace(0, 50 * COUNT, 1001)
    err = np.mean([quantise(a, u) - a for u in np.linspace(0, 1, 64, endpoint=False)], axis=0)
    assert np.max(np.abs(err)) < 0.02 * COUNT
    assert np.max(np.abs(quantise(a, 0.3) - a)) <= 0.5 * COUNT + 1e-12


def test_summarise_counts_covering_intervals():
    tv = truth_values(coverage_truth())["k/E"]
    runs = [{"k/E": (0.99 * tv, tv, 1.01 * tv)}, {"k/E": (1.01 * tv, 1.02 * tv, 1.03 * tv)}, {}]
    r = summarise(runs)["k/E"]
    assert (r["n"], r["hits"]) == (2, 1)


@pytest.mark.slow
def test_interval_coverage_on_the_simulated_qube_servo_3():
    res = coverage(range(SEEDS), workers=2)
    lo, hi = binomial_band(SEEDS, level=0.90)[0], binomial_band(SEEDS, level=0.98)[1]
    assert (lo, hi) == (30, 40)
    # every quantity the recordings identify, and the splits
    assert {"mgl/G", "b_p/G", "J_pen", "k/E", "c/E", "theta_rest", "E", "J_arm", "R_m", "k_m"} <= set(res)
    bad = {k: f"{r['hits']}/{r['n']}" for k, r in res.items() if not (r["n"] == SEEDS and lo <= r["hits"] <= hi)}
    assert not bad, f"coverage outside {lo}..{hi} of {SEEDS}: {bad}"
