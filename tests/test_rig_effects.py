"""The effects of real rigs (cable spring, end stops, pendulum dry friction, dead band) against theory."""

import numpy as np
import pytest

from furutalab import ParameterError, Scenario, simulate
from furutalab.control.controllers import playback
from furutalab.ident.experiments import arm_locked, arm_only
from furutalab.plant.model import energy
from furutalab.plant.params import PendulumParams
from furutalab.plant.rig import Rig, RigParams, dac, rig_vector
from furutalab.plant.rig_effects import Cable, DeadBand, EndStops, PendulumFriction, effects_energy, joint_torques

QUBE = PendulumParams(J_arm=2.3e-4, J_pen=3.3e-5, m=0.024, R=0.085, l=0.0645, c=0.0, b_p=0.0, g=9.81)


def _free(params, hw, x0, t_final, dt=1e-3, substeps=8):
    sc = Scenario(x0=x0, t_final=t_final, dt=dt, substeps=substeps, fall_angle=None)
    return simulate(Rig(params, hw), playback(np.zeros(1), dt=dt), sc)


def test_cable_and_elastic_stops_conserve_energy():
    # no damping anywhere: kinetic + gravity + cable + contact potential is a constant of the motion
    hw = RigParams.ideal().replace(cable=Cable(0.01, rest=0.1), stops=EndStops(1.7, stiffness=2.0, restitution=1.0))
    r = _free(QUBE, hw, (1.5, np.pi - 0.4, 6.0, 0.0), 5.0, substeps=20)
    assert np.max(np.abs(r.x[:, 0])) > 1.75  # it went into the stop
    E = energy(QUBE, r.x) + effects_energy(hw, r.x[:, 0])
    ke0 = 0.5 * QUBE.E * 6.0**2
    assert np.ptp(E) < 1e-5 * ke0


def test_cable_small_oscillation_period():
    J, k = 2.3e-4, 0.01
    hw = RigParams.ideal().replace(cable=Cable(k, rest=0.2))
    r = _free(arm_only(QUBE.replace(J_arm=J)), hw, (0.3, 0.0, 0.0, 0.0), 3.0)
    th = r.x[:, 0] - 0.2
    up = np.nonzero((th[:-1] < 0) & (th[1:] >= 0))[0]
    tc = r.t[up] - th[up] * 1e-3 / (th[up + 1] - th[up])
    assert np.mean(np.diff(tc)) == pytest.approx(2 * np.pi * np.sqrt(J / k), rel=1e-4)


@pytest.mark.parametrize("e", [0.3, 0.6, 0.9])
def test_stop_rebound_has_its_restitution(e):
    # the arm alone into a stiff stop: rebound speed / impact speed = e (linear spring-damper contact)
    hw = RigParams.ideal().replace(stops=EndStops(1.0, stiffness=50.0, restitution=e))
    p = arm_only(QUBE)
    r = _free(p, hw, (0.5, 0.0, 3.0, 0.0), 0.6, substeps=20)
    assert np.max(r.x[:, 0]) > 1.0
    after = r.x[r.x[:, 0] < 0.9, 2]
    assert -after[-1] / 3.0 == pytest.approx(e, rel=0.02)


def test_stops_push_only():
    # past a stop the contact torque points back inside or is zero, at any speed; inside the range it is zero
    hw = RigParams.ideal().replace(stops=EndStops(1.0, stiffness=50.0, restitution=0.15))
    v = rig_vector(hw, 0, params=QUBE)
    for th in (1.0001, 1.01, 1.1):
        for thd in (-50.0, -1.0, 0.0, 1.0):
            assert joint_torques(th, thd, 0.0, v)[0] <= 0.0
            assert joint_torques(-th, -thd, 0.0, v)[0] >= 0.0
    assert joint_torques(0.99, 5.0, 0.0, v) == (0.0, 0.0)
    assert joint_torques(1.1, -50.0, 0.0, v)[0] == 0.0  # leaving fast: the damper would pull, so no torque


def test_pendulum_dry_friction_decays_linearly():
    # Coulomb friction alone: each half swing loses 2 T_c / (m g l) of amplitude (small angles)
    Tc = 2e-5
    hw = RigParams.ideal().replace(pendulum_friction=PendulumFriction(Tc, v_eps=1e-3))
    p = arm_locked(QUBE)
    r = _free(p, hw, (0.0, np.pi + 0.08, 0.0, 0.0), 6.0, substeps=10)
    d = r.x[:, 1] - np.pi
    pk = np.array([abs(d[i]) for i in range(1, d.size - 1) if abs(d[i]) >= abs(d[i - 1]) and abs(d[i]) > abs(d[i + 1])])
    drops = -np.diff(pk)[:12]
    assert np.mean(drops) == pytest.approx(2 * Tc / (p.m * p.g * p.l), rel=0.03)
    assert np.std(drops) < 0.05 * np.mean(drops)  # linear, not exponential


def test_pendulum_dry_friction_only_dissipates():
    hw = RigParams.ideal().replace(pendulum_friction=PendulumFriction(1e-4))
    r = _free(QUBE, hw, (0.0, np.pi - 1.0, 3.0, 0.0), 3.0)
    E = energy(QUBE, r.x)
    assert np.all(np.diff(E) <= 1e-12)


def test_deadband_and_its_compensation():
    hw = RigParams.ideal().replace(deadband=DeadBand(0.01))
    v = rig_vector(hw, 0, params=QUBE)
    assert dac(0.005, v) == 0.0 and dac(-0.009, v) == 0.0
    assert dac(0.03, v) == pytest.approx(0.02) and dac(-0.03, v) == pytest.approx(-0.02)
    vc = rig_vector(hw.replace(deadband=DeadBand(0.01, compensation=0.01)), 0, params=QUBE)
    for u in (1e-4, 0.005, -0.02, 0.3):
        assert dac(u, vc) == pytest.approx(u, abs=1e-15)
    assert dac(0.0, vc) == 0.0


def test_effects_are_off_by_default_and_validated():
    assert RigParams().cable is None and RigParams().stops is None
    assert RigParams().pendulum_friction is None and RigParams().deadband is None
    for e in (1.5, 0.05):
        with pytest.raises(ParameterError, match="restitution"):
            EndStops(restitution=e)
    with pytest.raises(ParameterError, match="Cable.stiffness"):
        Cable(-1.0)
    with pytest.raises(ParameterError, match="RigParams.cable"):
        RigParams(cable=0.01)
