import numpy as np
import pytest

from furutalab import DesignError, DimensionError, Scenario, build_lq, linearize, lq, simulate


def test_default_lq_regulates_from_037_within_torque_limit(paper):
    d = lq.design(linearize(paper))
    assert np.all(d.poles.real < 0)
    r = simulate(paper, build_lq(d), Scenario(x0=(0, 0.37, 0, 0), t_final=10.0))
    m = r.metrics()
    assert r.status == "ok"
    assert m["u_peak_nm"] < 4.0  # no saturation with the default weights (lq.DEFAULT_Q docs)
    assert m["phi_settling_s"] < 4.0 and m["theta_settling_s"] < 4.0
    after = r.t >= 5.0
    assert np.max(np.abs(r.x[after, 1])) < 0.0074 and np.max(np.abs(r.x[after, 0])) < 0.02


def test_design_note_reference_gain(paper):
    # docs/ofsmc.md: Q = diag(1, 10, 0.01, 0.01), R = 1 gives K_LQ = [-1, -13.4534, -0.9229, -2.0027]
    d = lq.design(linearize(paper), np.diag([1, 10, 0.01, 0.01]), 1.0)
    np.testing.assert_allclose(d.K[0], [-1, -13.4534, -0.9229, -2.0027], atol=5e-4)
    np.testing.assert_allclose(
        np.sort_complex(d.poles),
        np.sort_complex([-7.3978 + 3.0029j, -7.3978 - 3.0029j, -2.1146 + 1.7367j, -2.1146 - 1.7367j]),
        atol=5e-4,
    )


def _cost(r, Q, R):
    x, u, t = r.x, r.u, r.t
    integrand = np.einsum("ni,ij,nj->n", x, Q, x) + R * u**2
    return np.trapezoid(integrand, t)


@pytest.mark.parametrize("plant_kind", ["linear", "nonlinear-small"])
def test_measured_cost_matches_riccati(paper, plant_kind):
    """dm_control's LQR test: the measured quadratic cost equals x0' P x0 (continuous design)."""
    lin = linearize(paper)
    d = lq.design(lin)
    x0 = np.array([0, 0.37, 0, 0]) if plant_kind == "linear" else np.array([0, 0.01, 0, 0])
    plant = lin if plant_kind == "linear" else paper
    r = simulate(plant, build_lq(d, torque_limit=100.0), Scenario(x0=x0, t_final=15.0, torque_limit=100.0))
    J = _cost(r, d.Q, d.R[0, 0])
    J_ref = x0 @ d.P @ x0
    # 1 ms ZOH sampling perturbs the continuous optimum by O(dt * |pole|) ~ 1e-2 relative at most;
    # the nonlinear plant at 0.01 rad adds O(phi0^2) ~ 1e-4
    assert pytest.approx(J_ref, rel=1e-2) == J
    # and the continuous-time cost is the minimum: a perturbed gain costs more on the linear plant
    if plant_kind == "linear":
        worse = build_lq(lq.design(lin, lq.DEFAULT_Q * 3, lq.DEFAULT_R), torque_limit=100.0)
        J_worse = _cost(simulate(lin, worse, Scenario(x0=x0, t_final=15.0, torque_limit=100.0)), d.Q, d.R[0, 0])
        assert J_worse > J


def test_discrete_and_delay_designs(paper):
    lin = linearize(paper)
    dd = lq.design(lin, dt=1e-3)
    assert dd.kind == "discrete" and np.max(np.abs(dd.poles)) < 1
    # the discrete gain converges to the continuous one as dt -> 0
    np.testing.assert_allclose(dd.K, lq.design(lin).K, rtol=2e-2)
    de = lq.design(lin, np.diag([10, 40, 1, 1]), 10.0, dt=1e-3, delay=True)
    assert de.K.shape == (1, 5) and de.kind == "discrete+delay" and np.max(np.abs(de.poles)) < 1
    # docs/rig.md: Q = diag(10, 40, 1, 1, 1e-6), R = 10 gives this delay-augmented gain
    np.testing.assert_allclose(de.K[0], [-0.99069, -13.99810, -0.99170, -2.14522, 0.01870], atol=2e-4)


def test_design_refusals(paper):
    lin = linearize(paper)
    with pytest.raises(DesignError, match="delay=True needs a sample time"):
        lq.design(lin, delay=True)
    with pytest.raises(DimensionError, match=r"Q must have shape \(4, 4\)"):
        lq.design(lin, np.eye(3))
    with pytest.raises(DesignError, match="positive semi-definite"):
        lq.design(lin, -np.eye(4))
    with pytest.raises(DesignError, match="R must be positive definite"):
        lq.design(lin, np.eye(4), 0.0)
    with pytest.raises(ValueError, match="dt must equal"):
        build_lq(lq.design(lin, dt=2e-3), dt=1e-3)
