import numpy as np
import pytest

from furutalab import BuiltinController, DimensionError, PendulumParams, Scenario, build, simulate, simulate_batch
from furutalab.sim.metrics import (
    aggregate,
    fell,
    iae,
    overshoot_pct,
    peak_abs,
    peak_to_peak,
    settling_time,
    summarize,
    total_variation,
    wrap_angle,
)


def test_overshoot_hand_computed():
    x = np.array([0.4, 0.1, -0.1, -0.2, 0.05, 0.0])
    assert overshoot_pct(x) == pytest.approx(50.0)  # 0.2 past zero of a 0.4 start
    assert overshoot_pct(-x) == pytest.approx(50.0)
    assert overshoot_pct(np.array([1.0, 0.5, 0.1])) == 0.0
    with pytest.raises(DimensionError, match="starts at its reference"):
        overshoot_pct(np.array([0.0, 1.0]))


def test_settling_time_hand_computed():
    t = np.arange(6.0)
    x = np.array([1.0, -0.5, 0.1, 0.03, 0.01, 0.0])
    # 2 % of the largest deviation (1.0) is 0.02: last outside at t = 3 -> settled at t = 4
    assert settling_time(t, x) == 4.0
    assert settling_time(t, x, band=0.05) == 3.0
    assert settling_time(t, x, scale=10.0) == 2.0  # band 0.2
    assert settling_time(t, np.array([1, 0, 0, 0, 0, 0.5])) == float("inf")
    assert settling_time(t, np.zeros(6)) == 0.0


def test_iae_peak_tv_p2p():
    t = np.linspace(0, 2, 201)
    assert iae(t, np.ones_like(t)) == pytest.approx(2.0)
    assert iae(t, t - 1.0) == pytest.approx(1.0, rel=1e-4)
    u = np.array([0.0, 1.0, -2.0, -2.0, 0.5])
    assert peak_abs(u) == 2.0
    assert total_variation(u) == pytest.approx(1 + 3 + 0 + 2.5)
    assert peak_to_peak(u) == 3.0


def test_wrap_and_fell():
    np.testing.assert_allclose(
        wrap_angle([0.0, np.pi, -np.pi, 3 * np.pi / 2, 2 * np.pi + 0.1]), [0.0, np.pi, np.pi, -np.pi / 2, 0.1]
    )
    assert not fell(np.array([0.1, 2 * np.pi + 0.1]))
    assert fell(np.array([0.1, 1.7]))


def test_shape_errors():
    with pytest.raises(DimensionError, match="non-empty 1-D"):
        peak_abs(np.zeros((2, 2)))
    with pytest.raises(DimensionError, match="same shape"):
        settling_time(np.arange(3.0), np.arange(4.0))


class _Zero:
    """A user controller that commands nothing (the pendulum falls)."""

    dt = 1.0
    sensor = "encoders"

    def reset(self):
        pass

    def step(self, t, y):
        return 0.0


class _Push:
    """Commands a huge torque so that the state leaves the finite range (a diverged run)."""

    dt = 1e-3
    sensor = "encoders"

    def reset(self):
        pass

    def step(self, t, y):
        return 1e300


def test_a_fall_between_samples_is_seen():
    """Issue 17: with a 1 s period the pendulum passes the fall angle between samples; the sub-step check sees it."""
    p = PendulumParams.preset("paper")
    sc = Scenario(x0=(0, 0.37, 0, 0), t_final=2.0, dt=1.0, substeps=200)
    assert simulate(p, _Zero(), sc).status == "fell"  # the Python path
    zero = BuiltinController("zero", [], dt=1.0, sensor="encoders")  # build() refuses a 1 s period for a design
    assert simulate_batch([p], zero, sc).status[0] == "fell"  # the compiled path


def test_a_diverged_run_is_a_failure_with_no_metrics():
    """Issue 17, bug 3: one rule, a run that did not succeed counts as a failure, its metrics are NaN."""
    p = PendulumParams.preset("paper")
    big = p.replace(J_arm=1e-12, J_pen=1e-12)  # a plant the LQ of the nominal one drives off to infinity
    b = simulate_batch([p, big], build("lq", p, torque_limit=1e6), Scenario(x0=(0, 0.3, 0, 0), t_final=2.0))
    assert list(b.status) == ["ok", "diverged"]
    ms = [summarize(b.run(i)) for i in range(2)]
    assert [m["fell"] for m in ms] == [0.0, 1.0] and b.fell_rate == 0.5
    assert np.mean([m["fell"] for m in ms]) == b.fell_rate
    assert ms[1]["diverged"] == 1.0 and np.isnan(ms[1]["phi_settling_s"]) and np.isnan(ms[1]["u_peak_nm"])
    mean, _, excluded = aggregate([m["phi_settling_s"] for m in ms])
    assert excluded == 1 and mean == ms[0]["phi_settling_s"]
