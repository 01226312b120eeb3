"""Coverage of the identification's 95 % intervals on the simulated QUBE-Servo 3 with its real effects on
(issue 29, item 6; docs/identification.md, "Coverage on the simulated rig").

The 200-seed table is benchmarks/bench_ident_coverage.py; the slow test here runs the first 40 seeds (about two
minutes on two cores). An interval of true coverage ``q`` covers the truth in Binomial(n, q) of n seeds; the
issue asks for ``q`` in 90-98 %, so the test accepts the counts that some such ``q`` gives with 99 %
probability: from the 0.5 % quantile of Binomial(n, 0.90) to the 99.5 % quantile of Binomial(n, 0.98), both
from ``binomial_band``. For 40 seeds that is 30 to 40 of 40. 40 seeds cannot show over-coverage (an interval
of true coverage 98 % covers all 40 in 45 % of draws), so the benchmark's 200 seeds (181 to 197 for an exact
95 % interval) is where the upper end is checked.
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


def test_rounding_draws_have_the_sawtooth_covariance():
    # over a uniform grid offset, the rounding errors of two angles d steps apart covary as 1/12 - f(1-f)/2,
    # f = d mod 1 (the autocovariance of a unit sawtooth)
    from furutalab.ident.uncertainty import rounding_draws

    x = np.array([0.0, 0.25, 0.5, 3.7, 10.0])
    e = rounding_draws(x, 1.0, 200000, np.random.default_rng(0))
    f = np.mod(x - x[0], 1.0)
    expected = 1 / 12 - f * (1 - f) / 2
    np.testing.assert_allclose(np.mean(e * e[:, :1], axis=0), expected, atol=2e-3)


def test_block_bootstrap_of_an_encoder_matches_the_scatter_over_encoder_offsets():
    # a slowly decaying swing read by an encoder whose count boundaries sit at a random offset: the fit's
    # scatter over many offsets is what the bootstrap of one recording should reproduce
    from furutalab.ident.oe import Param, fit_output_error
    from furutalab.ident.uncertainty import Rounded

    t = np.arange(3000) * 0.004

    def model(v):
        return 40.0 * np.exp(-v["s"] * t) * np.cos(v["w"] * t)  # in counts

    true = {"s": 0.1, "w": 11.0}
    est, sd = [], []
    for seed in range(30):
        y = quantise(model(true) * COUNT, np.random.default_rng(seed).random()) / COUNT
        f = fit_output_error(
            lambda v, y=y: model(v) - y,
            [Param("s", 0.12, 0.0, 1.0), Param("w", 11.01, 10.0, 12.0)],
            rounded=[Rounded(y, 1.0)],
        )
        est.append(f.x)
        sd.append(np.sqrt(np.diag(f.cov)))
    ratio = np.mean(sd, axis=0) / np.std(est, axis=0)
    assert np.all((ratio > 0.7) & (ratio < 1.4)), ratio  # 30 offsets: the scatter's own error is about 13 %


def test_cable_return_fit_is_unbiased_on_a_clean_recording():
    # noise-free and unrounded: the release instant fitted, k/E and c/E come out at the truth (fitting from the
    # first sample the encoder shows moving, with the pendulum at rest, gave k/E +0.2 %)
    from dataclasses import replace

    from furutalab.ident.realfits import fit_cable
    from furutalab.ident.replay import channels, simulate_kind

    truth = coverage_truth()
    rec = synthetic_recordings(truth, 0)["cable-return"]
    hold, i0 = float(rec.data["theta"][0]), 3000
    r = simulate_kind("cable-return", truth, (rec.t.size - i0 - 1) * rec.dt, rec.dt, (hold, np.pi, 0.0, 0.0))
    th = np.concatenate([np.full(i0, hold), channels("cable-return", r, truth.hardware)["theta"]])
    clean = replace(rec, data={"theta": th})
    f = fit_cable(clean, truth, friction="viscous", validate=False).parts["cable return"]
    p, k = truth.params, truth.hardware.cable.stiffness
    assert f.value("k/E") == pytest.approx(k / p.E, rel=2e-4)
    assert f.value("c/E") == pytest.approx(p.c / p.E, rel=2e-4)


@pytest.mark.slow
def test_interval_coverage_on_the_simulated_qube_servo_3():
    res = coverage(range(SEEDS), workers=2)
    lo, hi = binomial_band(SEEDS, level=0.90)[0], binomial_band(SEEDS, level=0.98)[1]
    assert (lo, hi) == (30, 40)  # what a true coverage in 90-98 % gives 40 seeds with 99 % probability
    # every quantity the recordings identify, and the splits
    assert {"mgl/G", "b_p/G", "J_pen", "k/E", "c/E", "theta_rest", "E", "J_arm", "R_m", "k_m"} <= set(res)
    assert {"k_stop", "restitution", "k_cable", "c", "G", "b_p"} <= set(res)
    bad = {k: f"{r['hits']}/{r['n']}" for k, r in res.items() if not (r["n"] == SEEDS and lo <= r["hits"] <= hi)}
    assert not bad, f"coverage outside {lo}..{hi} of {SEEDS}: {bad}"
