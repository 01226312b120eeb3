import numpy as np
import pytest

from furutalab import DimensionError
from furutalab.sim.metrics import (
    fell,
    iae,
    overshoot_pct,
    peak_abs,
    peak_to_peak,
    settling_time,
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
