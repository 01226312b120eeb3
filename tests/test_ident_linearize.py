"""The identified rig's linearisation with its cable spring and small-signal damping (plant/rig_linear.py),
checked against finite differences of the simulated rig's flow."""

import numpy as np
import pytest
from scipy.linalg import expm

from furutalab import ParameterError, Rig
from furutalab.ident.replay import simulate_kind
from furutalab.plant.friction import ArmFriction
from furutalab.plant.model import linearize
from furutalab.plant.rig import apply_values
from furutalab.plant.rig_linear import linearize_rig, small_signal_damping


def _flow_jacobian(rig, x_eq, T=0.05, dt=0.002, eps=1e-5):
    """d x(T) / d x(0) of the simulated rig, unpowered amplifier (zero volts), by central differences."""
    cols = []
    for i in range(4):
        xs = []
        for s in (1, -1):
            x0 = np.array(x_eq, float)
            x0[i] += s * eps
            r = simulate_kind("voltage-pulse", rig, T, dt, tuple(x0), np.zeros(int(round(T / dt)) + 1))
            xs.append(r.x[-1])
        cols.append((xs[0] - xs[1]) / (2 * eps))
    return np.column_stack(cols)


@pytest.fixture(scope="module")
def rig():
    # the identified QUBE-Servo 3 with a smooth arm friction and a dry pendulum bearing added, so that every
    # effect of the linearisation is exercised
    r = Rig.preset("qube-servo-3-identified")
    return apply_values(r, {"T_arm": 0.002, "v_arm": 0.5, "T_pen": 2e-6})


def test_linearisation_matches_the_simulated_rig(rig):
    lin = linearize_rig(rig, "hanging")
    T = 0.05
    Phi = _flow_jacobian(rig, lin.x_eq, T)
    err = np.abs(Phi - expm(lin.A * T)).max()
    plain = np.abs(Phi - expm(linearize(rig.params, "hanging").A * T)).max()
    assert err < 2e-3 * np.abs(Phi).max(), err
    assert plain > 20 * err  # without the cable and the damping the model is visibly wrong


def test_small_signal_damping_terms(rig):
    hw = rig.hardware
    arm, pen = small_signal_damping(rig)
    assert arm == pytest.approx(hw.friction.T_c / hw.friction.v_eps + hw.K_t * hw.K_b / hw.R_a)
    assert pen == pytest.approx(hw.pendulum_friction.T_c / hw.pendulum_friction.v_eps)
    assert small_signal_damping(rig, actuator=False)[0] == pytest.approx(hw.friction.T_c / hw.friction.v_eps)
    # a rig without effects linearises as its params do
    bare = Rig(rig.params, Rig.preset("paper-rig").hardware.replace(friction=None, actuator="current"))
    np.testing.assert_array_equal(linearize_rig(bare).A, linearize(rig.params).A)


def test_karnopp_friction_has_no_small_signal_slope():
    r = Rig.preset("paper-rig")
    assert r.hardware.friction.kind == "karnopp"
    with pytest.raises(ParameterError, match="Karnopp"):
        linearize_rig(r)
    ok = Rig(r.params, r.hardware.replace(friction=ArmFriction("none")))
    assert linearize_rig(ok).A.shape == (4, 4)


def test_lq_design_on_the_identified_rig_sees_its_cable_and_damping():
    # the vendor-style voltage model of the identified rig now carries the cable spring and the arm damping;
    # the LQ gain on the arm rate changes by more than 5 % against the model without them
    from furutalab.plant.quanser import lqr_gain, voltage_model

    rig = Rig.preset("qube-servo-3-identified")
    bare = Rig(rig.params.replace(c=0.0), rig.hardware.replace(cable=None, friction=None, pendulum_friction=None))
    K, K0 = lqr_gain(*voltage_model(rig)), lqr_gain(*voltage_model(bare))
    assert abs(K[2] / K0[2] - 1) > 0.05, (K, K0)
    A, _ = voltage_model(rig)
    A0, _ = voltage_model(bare)
    assert A[2, 0] != A0[2, 0] and A[2, 2] < A0[2, 2]  # spring on theta, more damping on theta'
