"""Disturbance observer: Q filters (Eq. 31/32), discretisation, observer, analysis (docs/dob.md)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import dlsim, lsim

from furutalab import DesignError, ParameterError, Scenario, Step, linearize, simulate
from furutalab import dob as db
from furutalab.control.analysis import margins
from furutalab.control.controllers import build


@settings(max_examples=30, deadline=None)
@given(alpha=st.floats(0.05, 3.0), beta=st.floats(5.0, 300.0))
def test_modified_q_is_unity_at_dc_with_relative_degree_2(alpha, beta):
    q = db.q_filter_modified(alpha, beta)
    assert q(0.0) == pytest.approx(1.0, rel=1e-12)
    assert q.relative_degree == 2
    # Eq. (32) is Eq. (31) with N = 3, tau = 1/beta, a = (3/alpha, 3, 1/alpha) (docs/dob.md)
    u = db.q_filter(3, 1 / beta, [3 / alpha, 3.0, 1 / alpha])
    for w in (0.5, 10.0, beta, 5 * beta):
        assert q(1j * w) == pytest.approx(u(1j * w), rel=1e-10)


def test_paper_filter_reference_values():
    q = db.q_filter_modified()  # alpha = 0.3, beta = 46 (paper)
    poles = np.sort_complex(q.poles)
    np.testing.assert_allclose(poles, [-18.335 - 76.409j, -18.335 + 76.409j, -4.729], atol=1e-3)  # docs/dob.md
    np.testing.assert_allclose(q.zeros, [-4.6], atol=1e-12)
    peak, wpk = q.peak()
    assert peak == pytest.approx(2.265, abs=2e-3) and wpk == pytest.approx(74.3, abs=0.5)
    w = np.linspace(100, 140, 40001)
    w3 = w[np.argmin(np.abs(np.abs(q(1j * w)) - 1 / np.sqrt(2)))]
    assert w3 == pytest.approx(118.7, abs=0.5)  # docs/dob.md quotes 118.7 rad/s; the exact crossing is 118.45
    assert abs(q(6.62j)) == pytest.approx(1.025, abs=1e-3)
    assert abs(1 - q(6.62j)) == pytest.approx(0.037, abs=1e-3)


def test_binomial_family():
    tau = 1 / 46
    q = db.q_filter_binomial(3, tau)
    for w in (1.0, 26.5, 100.0):
        s = 1j * w
        assert q(s) == pytest.approx((3 * tau * s + 1) / (tau * s + 1) ** 3, rel=1e-12)
    assert q.peak()[0] == pytest.approx(1.30, abs=5e-3)  # docs/dob.md: alpha = 1 peaks at 1.30 near 26.5 rad/s
    assert db.q_filter(4, 0.01, [4, 6, 4, 1]).relative_degree == 2


def test_discretisation_coefficients_of_design_note(paper):
    d = db.design(paper)
    np.testing.assert_allclose(d.u_num, [0, 3.13381e-3, -2.38315e-5, -3.08139e-3], atol=5e-9)
    np.testing.assert_allclose(d.u_den, [1, -2.95321578, 2.91268964, -0.95944528], atol=5e-9)
    np.testing.assert_allclose(d.y_num_theta, [579.78427192, -1735.907721, 1732.4662253, -576.34277623], rtol=1e-9)
    np.testing.assert_allclose(d.y_num_phi, [34.65448796, -103.80441904, 103.6453742, -34.49544312], rtol=1e-9)
    np.testing.assert_allclose(d.y_den, [1, -2.9532717, 2.91279584, -0.95949557], atol=5e-9)


def test_zoh_torque_path_is_step_invariant(paper):
    """The defining property of ZOH: the discrete step response equals the continuous one at the samples."""
    d = db.design(paper)
    n = 200
    _, yd = dlsim((np.trim_zeros(d.u_num, "f"), d.u_den, d.dt), np.ones(n))  # z-polynomials: same filter
    _, yc, _ = lsim((np.trim_zeros(d.q.num, "f"), d.q.den), np.ones(n), np.arange(n) * d.dt)
    np.testing.assert_allclose(yd[:, 0], yc, atol=1e-10)


def test_tustin_angle_path_matches_at_prewarped_frequency(paper):
    d = db.design(paper)
    T = d.dt
    for w in (1.0, 10.0, 100.0):
        z = np.exp(1j * w * T)
        Hd = np.polyval(d.y_num_theta[::-1], 1 / z) / np.polyval(d.y_den[::-1], 1 / z)
        wa = 2 / T * np.tan(w * T / 2)
        Hc = d.q(1j * wa) * d.nominal_inverse(1j * wa)[0]
        # the nearly cancelling coefficients (~580, ~1736) cost about 8 digits in the evaluation
        assert Hd == pytest.approx(Hc, rel=1e-7)


@pytest.mark.parametrize("angles", ["raw", "lpf-matched"])
def test_false_estimate_small_up_to_100_rad_s(paper, angles):
    d = db.design(paper, angles=angles)
    w = np.logspace(-1, 2, 300)
    # issue 4: below 1e-2 per N m of input; an independent reference implementation measured 5.0e-3 (raw) for ZOH/Tustin
    assert np.max(db.false_estimate(d, paper, w)) < 1e-2


def test_zoh_angle_path_would_fail(paper):
    """Why Tustin: the same observer with a ZOH angle path gives a false estimate of order 1 (docs/dob.md)."""
    d = db.design(paper)
    yth, yd = db._c2d(np.polymul(d.q.num, d.pn_inv_theta), d.q.den, d.dt, "zoh")
    yph, _ = db._c2d(np.polymul(d.q.num, d.pn_inv_phi), d.q.den, d.dt, "zoh")
    bad = db.DOBDesign(**{**d.__dict__, "y_num_theta": yth, "y_num_phi": yph, "y_den": yd})
    assert db.false_estimate(bad, paper, [1.0])[0] > 0.5


def test_runtime_observer_estimates_a_constant_arm_torque(paper):
    """Q(0) = 1: on the linear nominal plant a constant arm torque is estimated exactly."""
    lin = linearize(paper)
    sc = Scenario(x0=(0, 0, 0, 0), t_final=6.0, disturbances=(Step("arm", 1.0, 0.2),))
    r = simulate(lin, build("lq_do", paper), sc)
    assert r.signals["d_hat"][-1] == pytest.approx(0.2, abs=1e-6)
    assert np.max(np.abs(r.signals["d_hat"][r.t < 1.0])) < 1e-9  # no false estimate at rest
    # pendulum-axis torques are invisible to the first-row (simo) inverse: only the Tustin path's
    # discretisation error shows in the transient (< 1 % of the torque), nothing in steady state
    sc2 = Scenario(x0=(0, 0, 0, 0), t_final=6.0, disturbances=(Step("pendulum", 1.0, 0.01),))
    r2 = simulate(lin, build("lq_do", paper), sc2)
    assert np.max(np.abs(r2.signals["d_hat"])) < 1e-2 * 0.01
    assert abs(r2.signals["d_hat"][-1]) < 1e-8


def test_constant_arm_disturbance_offset_removed(paper):
    sc = Scenario(x0=(0, 0.05, 0, 0), t_final=12.0, disturbances=(Step("arm", 1.0, 0.2),))
    final = {}
    for n in ("lq", "ofsmc", "ofsmc_do"):
        r = simulate(paper, build(n, paper), sc)
        assert r.status == "ok"
        final[n] = abs(np.mean(r.x[r.t >= 10.0, 0]))
    assert final["lq"] > 0.05 and final["ofsmc"] > 0.05  # a constant torque leaves an arm offset
    assert final["ofsmc_do"] < 0.01 * min(final["lq"], final["ofsmc"])


def test_coulomb_friction_limit_cycle_removed(paper):
    from furutalab.plant.friction import ArmFriction

    fr = ArmFriction("karnopp", T_c=0.1, T_s=0.12)
    sc = Scenario(x0=(0, 0.05, 0, 0), t_final=12.0)
    p2p = {}
    for n in ("ofsmc", "ofsmc_do", "ofsmc_do_fc"):
        r = simulate(paper, build(n, paper), sc, friction=fr)
        p2p[n] = np.ptp(r.x[r.t >= 6.0, 0])
    assert p2p["ofsmc_do"] * 10 <= p2p["ofsmc"]
    # docs/dob.md: stacking the friction compensator on the DOB makes it worse (hence not the default)
    assert p2p["ofsmc_do_fc"] > p2p["ofsmc_do"]


def test_sensitivities_reduce_to_eq30(paper):
    w = np.array([0.5, 5.0, 50.0])
    d = db.design(paper)
    # nominal plant: Pi = 1, so G_uy = P and G_dy = P (1 - Q)
    s = db.sensitivities(d, paper, w)
    np.testing.assert_allclose(s["Pi"], 1.0, atol=1e-9)
    np.testing.assert_allclose(s["G_dy"], s["G_uy"] * (1 - s["Q"])[:, None], rtol=1e-12)
    # SISO 'rigid' inverse on an actual plant with +20 % mass: Eq. (30) with P_n = 1/(J_n s^2 + c_n s)
    dr = db.design(paper, inverse="rigid")
    act = paper.replace(m=paper.m * 1.2)
    sr = db.sensitivities(dr, act, w)
    lin = linearize(act)
    for i, wi in enumerate(w):
        sj = 1j * wi
        P = (lin.C @ np.linalg.solve(sj * np.eye(4) - lin.A, lin.B))[0, 0]
        Pn = 1 / (paper.E * sj**2 + paper.c * sj)
        Q = dr.q(sj)
        assert sr["G_dy"][i, 0] == pytest.approx(P * Pn * (1 - Q) / (Q * (P - Pn) + Pn), rel=1e-10)
        assert sr["G_uy"][i, 0] == pytest.approx(P * Pn / (Q * (P - Pn) + Pn), rel=1e-10)


def test_margins(paper):
    m_lq = margins(paper, build("lq", paper))
    # a continuous LQ has gain margin [1/2, inf) (Safonov-Athans); sampled at 1 ms it stays close to that
    assert 0.4 < m_lq.gain_low < 0.55 and m_lq.gain_high >= 100.0
    m_do = margins(paper, build("lq_do", paper))
    assert m_do.spectral_radius < 1.0
    # the resonant alpha = 0.3 filter is delay-sensitive (docs/dob.md measured 4 extra samples)
    assert m_do.delay_samples < 10 < m_lq.delay_samples
    m_bin = margins(paper, build("lq_do", paper, dob_options={"q": db.q_filter_modified(1.0, 46.0)}))
    assert m_bin.delay_samples > m_do.delay_samples  # alpha = 1 is the safer filter


def test_refusals(paper):
    from furutalab.control.controllers import build_lq
    from furutalab.control.lq import design

    with pytest.raises(DesignError, match="non-minimum-phase"):
        db.design(paper, inverse="theta")
    with pytest.raises(ParameterError, match="inverse must be one of"):
        db.design(paper, inverse="full")
    with pytest.raises(ParameterError, match="angles must be"):
        db.design(paper, angles="filtered")
    with pytest.raises(ParameterError, match="delay must be 0 or 1"):
        db.design(paper, delay=2)
    with pytest.raises(DesignError, match="relative degree >= 2"):
        db.design(paper, q=db.QFilter(np.array([1.0, 1.0]), np.array([1.0, 2.0])))
    with pytest.raises(ParameterError, match="coefficients must hold order = 3"):
        db.q_filter(3, 0.01, [1.0, 2.0])
    with pytest.raises(ParameterError, match="order must be >= 2"):
        db.q_filter(1, 0.01, [1.0])
    with pytest.raises(ParameterError, match="tau must be > 0"):
        db.q_filter(3, 0.0, [3, 3, 1])
    with pytest.raises(ParameterError, match="unstable"):
        db.q_filter(3, 0.01, [3, -3, 1])
    with pytest.raises(ParameterError, match="alpha must be > 0"):
        db.q_filter_modified(0.0)
    with pytest.raises(ParameterError, match="discretised for dt"):
        build_lq(design(linearize(paper)), dob=db.design(paper, dt=2e-3))
