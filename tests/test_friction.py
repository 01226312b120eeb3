"""Arm-joint friction in the plant (docs/dob.md) and the compensator's validation."""

import numpy as np
import pytest

from furutalab import BuiltinController, ParameterError, Scenario, Step, energy, simulate, state_derivative
from furutalab.plant.friction import ArmFriction, FrictionCompensator

HANG = (0.0, np.pi, 0.0, 0.0)


def _zero():
    return BuiltinController("zero", [], dt=1e-3, sensor="encoders")


def test_karnopp_sticks_below_breakaway_and_slips_above(paper):
    fr = ArmFriction("karnopp", T_c=0.10, T_s=0.12)
    stick = simulate(
        paper,
        _zero(),
        Scenario(x0=HANG, t_final=1.0, fall_angle=None, disturbances=(Step("arm", 0.0, 0.11),)),
        friction=fr,
    )
    assert np.max(np.abs(stick.x[:, 0])) < 1e-6  # 0.11 N m < T_s: the arm does not move
    slip = simulate(
        paper,
        _zero(),
        Scenario(x0=HANG, t_final=1.0, fall_angle=None, disturbances=(Step("arm", 0.0, 0.13),)),
        friction=fr,
    )
    assert slip.x[-1, 0] > 0.01  # 0.13 N m > T_s: it breaks away


def test_karnopp_held_arm_acceleration_is_zero(paper):
    fr = ArmFriction("karnopp", T_c=0.10, T_s=0.12)
    d = state_derivative(paper, [0.3, np.pi + 0.1, 0.0, 0.5], 0.05, friction=fr)
    assert d[2] == 0.0  # stuck: theta'' = -theta'/tau_stick = 0 at theta' = 0


def test_sliding_arm_comes_to_rest(paper):
    """With c = 0 only Coulomb friction brakes the arm; it stops (and sticks) in finite time."""
    p = paper.replace(c=0.0)
    fr = ArmFriction("karnopp", T_c=0.10, T_s=0.12)
    r = simulate(p, _zero(), Scenario(x0=(0.0, np.pi, 1.0, 0.0), t_final=4.0, fall_angle=None), friction=fr)
    # deceleration ~T_c / E: the arm stops after about E * 1 rad/s / 0.1 N m ~ 0.93 s (the pendulum couples)
    assert np.max(np.abs(r.x[r.t > 2.5, 2])) < fr.v_stick
    E = energy(p, r.x)
    assert E[-1] < E[0] - 0.03


@pytest.mark.parametrize("kind", ["tanh", "karnopp"])
def test_friction_only_dissipates(paper, kind):
    p = paper.replace(c=0.0)
    r = simulate(
        p,
        _zero(),
        Scenario(x0=(0.0, 2.0, 2.0, -1.0), t_final=3.0, fall_angle=None),
        friction=ArmFriction(kind, T_c=0.05),
    )
    E = energy(p, r.x)
    assert np.all(np.diff(E) < 1e-9)


def test_friction_curve():
    fr = ArmFriction("tanh", T_c=0.1, v_eps=0.01)
    np.testing.assert_allclose(fr.torque([-1.0, 0.0, 1.0]), [-0.1, 0.0, 0.1], atol=1e-12)
    assert ArmFriction("karnopp", T_c=0.1).T_s == pytest.approx(0.12)  # default T_s = 1.2 T_c (docs/dob.md)


@pytest.mark.parametrize(
    ("kwargs", "msg"),
    [
        ({"kind": "lugre"}, "kind must be one of"),
        ({"T_c": -0.1}, "T_c must be >= 0"),
        ({"T_c": 0.1, "T_s": 0.05}, "T_s must be >= T_c"),
        ({"v_stick": 0.0}, "v_stick must be > 0"),
    ],
)
def test_friction_validation(kwargs, msg):
    with pytest.raises(ParameterError, match=msg):
        ArmFriction(**kwargs)
    with pytest.raises(ParameterError, match="v_c must be > 0"):
        FrictionCompensator(0.1, v_c=0.0)


def test_linear_plant_refuses_coulomb(paper):
    from furutalab import linearize

    with pytest.raises(ValueError, match="needs the nonlinear plant"):
        simulate(linearize(paper), _zero(), Scenario(t_final=0.1), friction=ArmFriction())
