"""The simulated rig: every effect alone, and all of them off (docs/rig.md)."""

import numpy as np
import pytest

from furutalab import BuiltinController, DimensionError, ParameterError, Scenario, Tap, simulate
from furutalab.control.controllers import build, lpf_block
from furutalab.plant.rig import Rig, RigParams, actuator_rate, actuator_tuple, normal_noise, rig_vector


@pytest.mark.parametrize("name", ["ofsmc", "ofsmc_do"])
def test_rig_with_every_effect_off_is_the_nominal_simulator(paper, name):
    sc = Scenario(t_final=4.0, disturbances=(Tap("pendulum", 1.0, 3e-3),))
    a = simulate(paper, build(name, paper), sc)
    b = simulate(Rig(paper, RigParams.ideal()), build(name, paper), sc)
    np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.u, a.u, rtol=0, atol=1e-9)


class Recorder:
    """A user controller that returns a distinct value every sample and records what it saw."""

    dt = 1e-3

    def reset(self):
        self.k = 0
        self.seen = []

    def step(self, t, y):
        self.seen.append(np.array(y))
        self.k += 1
        return 0.001 * self.k


HANG = (0.3, np.pi + 0.02, 0.0, 0.0)


def test_encoder_quantisation_step(paper):
    rig = Rig(paper, RigParams.ideal().replace(encoder_counts=(1024, 4096)))
    r = simulate(rig, Recorder(), Scenario(x0=HANG, t_final=0.05, fall_angle=None))
    for ax, counts in ((0, 1024), (1, 4096)):
        step = 2 * np.pi / counts
        np.testing.assert_allclose(r.y[:, ax] / step, np.round(r.y[:, ax] / step), atol=1e-9)
        assert np.max(np.abs(r.y[:, ax] - r.x[:, ax])) <= step / 2 + 1e-12


def test_noise_is_seeded_gaussian_and_order_free(paper):
    rig = Rig(paper, RigParams.ideal().replace(noise_std=1e-3))
    sc = Scenario(x0=HANG, t_final=2.0, fall_angle=None, seed=7)
    a = simulate(rig, Recorder(), sc)
    b = simulate(rig, Recorder(), sc)
    c = simulate(rig, Recorder(), sc.replace(seed=8))
    np.testing.assert_array_equal(a.y, b.y)
    assert not np.array_equal(a.y, c.y)
    e = (a.y - a.x[:, :2]).ravel()
    # 4002 samples: the sample std is within 5 % of sigma (about 4.5 standard errors), the mean near 0
    assert np.std(e) == pytest.approx(1e-3, rel=0.05) and abs(np.mean(e)) < 1e-4
    # a pure function of (seed, run, sample, channel): the same value whenever it is asked for
    assert normal_noise(7, 0, 100, 1) == normal_noise(7, 0, 100, 1) != normal_noise(7, 1, 100, 1)


def test_dac_quantisation(paper):
    rig = Rig(paper, RigParams.ideal().replace(dac_bits=12, I_max=8.0))
    r = simulate(rig, Recorder(), Scenario(x0=HANG, t_final=0.05, fall_angle=None))
    q = 2 * 4.0 / 4096  # 12 bit over +-K_t I_max = +-4 N m: 1.95 mN m
    np.testing.assert_allclose(r.u / q, np.round(r.u / q), atol=1e-9)
    wanted = 0.001 * np.arange(1, r.u.size + 1)
    assert np.max(np.abs(r.u - wanted)) <= q / 2 + 1e-12


def test_one_sample_delay(paper):
    r0 = simulate(Rig(paper, RigParams.ideal()), Recorder(), Scenario(x0=HANG, t_final=0.02, fall_angle=None))
    r1 = simulate(
        Rig(paper, RigParams.ideal().replace(delay_samples=1)),
        Recorder(),
        Scenario(x0=HANG, t_final=0.02, fall_angle=None),
    )
    np.testing.assert_allclose(r0.u, 0.001 * np.arange(1, 22))
    assert r1.u[0] == 0.0
    np.testing.assert_allclose(r1.u[1:], r0.u[:-1])  # the command computed at t_k acts during [t_k+1, t_k+2)


def test_current_loop_lag_and_back_emf_limit(paper):
    rp = RigParams(
        actuator="current", dac_bits=None, encoder_counts=None, noise_std=0.0, delay_samples=0, friction=None
    )
    rv = actuator_tuple(rig_vector(rp, 0))
    # the current limit shrinks with back-EMF headroom: at 80 rad/s (48 - 0.5 * 80) / 2 = 4 A -> 2 N m
    assert actuator_rate(0.0, 4.0, 0.0, rv) == pytest.approx(4.0 / 3e-4)
    assert actuator_rate(0.0, 4.0, 80.0, rv) == pytest.approx(2.0 / 3e-4)
    assert actuator_rate(0.0, 4.0, 200.0, rv) == 0.0  # no headroom left
    # first-order lag: after one 1 ms period the torque has reached 1 - exp(-1/0.3) of a held command

    class Hold:
        dt = 1e-3

        def reset(self):
            pass

        def step(self, t, y):
            return 1.0

    r = simulate(Rig(paper, rp), Hold(), Scenario(x0=HANG, t_final=0.01, substeps=20, fall_angle=None))
    assert r.signals["tau_motor"][1] == pytest.approx(1 - np.exp(-1e-3 / 3e-4), rel=1e-6)


def test_voltage_mode_steady_torque_and_damping():
    rv = actuator_tuple(rig_vector(RigParams(actuator="voltage"), 0))
    # V = R_a u / K_t: at stall the steady torque is u; moving, K_t K_b / R_a = 0.125 N m s/rad of damping
    assert actuator_rate(1.0, 1.0, 0.0, rv) == pytest.approx(0.0, abs=1e-12)
    assert actuator_rate(1.0 - 0.125 * 2.0, 1.0, 2.0, rv) == pytest.approx(0.0, abs=1e-9)


def test_sensor_filter_dc_gain_tustin_coefficients_and_phase():
    blk = lpf_block(100.0, 0.7, 1e-3)
    ctrl = BuiltinController("lpf", [blk], dt=1e-3, sensor="encoders")
    # DC: started at the steady state of the first sample, a constant passes unchanged, zero rate
    ctrl.reset()
    for _ in range(5):
        ctrl.step(0.0, np.array([0.3, -0.2]))
    s = ctrl.signals()
    assert s["theta_f"] == pytest.approx(0.3, abs=1e-12) and s["phi_f"] == pytest.approx(-0.2, abs=1e-12)
    assert abs(s["theta_dot_f"]) < 1e-10
    # response to a sinusoid at the pendulum frequency, against the Tustin F(z) of docs/rig.md
    w, T = 6.6, 1e-3
    k = np.arange(20000)
    u = np.sin(w * k * T)
    ctrl.reset()
    out = []
    for uk in u:
        ctrl.step(0.0, np.array([uk, 0.0]))
        out.append(ctrl.signals()["theta_f"])
    out = np.array(out[10000:])
    ref = k[10000:] * T
    gain = np.hypot(out @ np.sin(w * ref), out @ np.cos(w * ref)) * 2 / out.size
    phase = np.degrees(np.arctan2(out @ np.cos(w * ref), out @ np.sin(w * ref)))
    num, den = [0.002331, 0.004662, 0.002331], [1, -1.86013986, 0.86946387]
    z = np.exp(1j * w * T)
    F = np.polyval(num[::-1], 1 / z) / np.polyval(den[::-1], 1 / z)
    assert gain == pytest.approx(abs(F), rel=1e-3)
    assert phase == pytest.approx(np.degrees(np.angle(F)), abs=0.05)
    # theory: the continuous F lags atan(2 zeta wn w / (wn^2 - w^2)) = 5.30 deg at 6.6 rad/s (Tustin matches it
    # to 1e-3 deg at this frequency); docs/rig.md rounds this to "5.4 deg"
    assert phase == pytest.approx(-np.degrees(np.arctan2(2 * 0.7 * 100 * w, 100**2 - w**2)), abs=0.01)


def test_rig_refuses_full_state_controllers_and_bad_params(paper):
    with pytest.raises(ParameterError, match="cannot run on the rig"):
        simulate(Rig(paper), build("lq", paper), Scenario(t_final=0.1))
    with pytest.raises(ParameterError, match="actuator must be one of"):
        RigParams(actuator="hydraulic")
    with pytest.raises(ParameterError, match="delay_samples must be 0 or 1"):
        RigParams(delay_samples=2)
    with pytest.raises(ParameterError, match="rig preset must be one of"):
        Rig.preset("nope")


def test_rig_batch_is_reproducible_and_matches_single_run(paper):
    from furutalab import simulate_batch

    rig = Rig.preset("paper-rig")
    ctrl = build("ofsmc_do", rig.params)
    sc = Scenario(x0=(0, 0.1, 0, 0), t_final=1.0, substeps=5, seed=3)
    a = simulate_batch([rig] * 3, ctrl, sc)
    b = simulate_batch([rig] * 3, ctrl, sc)
    np.testing.assert_array_equal(a.x, b.x)
    assert not np.array_equal(a.y[0], a.y[1])  # each run draws its own noise
    single = simulate(rig, ctrl, sc)  # a single run is run 0
    np.testing.assert_allclose(a.x[0], single.x, atol=1e-12)
    np.testing.assert_allclose(a.signals["tau_motor"][0], single.signals["tau_motor"], atol=1e-12)
    with pytest.raises(ParameterError, match="share their RigParams"):
        simulate_batch([rig, Rig(rig.params, RigParams.ideal())], ctrl, sc)


@pytest.mark.parametrize("preset", ["paper-rig", "qube-servo-2"])  # the SoA loop and the run-after-run one
def test_rig_batch_seeds_key_each_runs_noise_whatever_its_lane(paper, preset):
    from furutalab import simulate_batch

    rig = Rig.preset(preset)
    rig = Rig(rig.params, rig.hardware.replace(noise_std=2e-3))  # noise on the QUBE too (its preset has none)
    ctrl = build("lq", rig.params, rig=rig.hardware)
    sc = Scenario(x0=(0, 0.1, 0, 0), t_final=0.5, substeps=8)
    seeds = np.array([11, 5, 11, 2**40])
    a = simulate_batch([rig] * 4, ctrl, sc, seeds=seeds)
    np.testing.assert_array_equal(a.y[0], a.y[2])  # the same seed in two lanes: the same noise
    assert not np.array_equal(a.y[0], a.y[1])
    b = simulate_batch([rig] * 2, ctrl, sc, seeds=seeds[[3, 1]])  # other lanes, another batch size
    np.testing.assert_array_equal(a.y[[3, 1]], b.y)
    single = simulate(rig, ctrl, sc.replace(seed=5))  # the run's noise is simulate()'s with its seed
    np.testing.assert_allclose(a.x[1], single.x, atol=1e-9)
    with pytest.raises(DimensionError, match="seeds must be 4 integers"):
        simulate_batch([rig] * 4, ctrl, sc, seeds=[1, 2])
    with pytest.raises(ParameterError, match=r"seeds must be integers in \[0, 2\*\*53\)"):
        simulate_batch([rig] * 2, ctrl, sc, seeds=[-1, 2])


def _free_run(rig, x0, t_final, substeps=8):
    """Integrate the rig plant with zero command (ideal actuator) and return the full 7-state trajectory."""
    from furutalab.sim.engine import advance_rig, payload_arg, plant_array

    pv = plant_array(rig.params, rig.hardware.friction)
    rv = rig_vector(rig.hardware, 0, rig.payload, rig.params)
    n = round(t_final / 1e-3)
    dist = np.zeros((n * substeps, 2))
    x = np.array(x0, dtype=float)
    xs = [x.copy()]
    for k in range(n):
        ok, _ = advance_rig(x, 0.0, dist, k, 1e-3, substeps, pv, rv, payload_arg(rv))
        assert ok
        xs.append(x.copy())
    return np.array(xs)


def test_water_tip_equivalent_model_numbers():
    from furutalab.plant.rig import WaterTip

    tip = WaterTip()
    # docs/rig.md: omega_s = 29.9 rad/s (4.8 Hz), L_s = g / omega_s^2 = 10.95 mm, sloshing mass 30.1 % = 18.0 g
    assert tip.omega() == pytest.approx(29.9, abs=0.05)
    assert 9.81 / tip.omega() ** 2 == pytest.approx(10.95e-3, abs=0.01e-3)
    assert tip.slosh_mass() == pytest.approx(18.0e-3, abs=0.1e-3)


def test_slosh_model_conserves_energy_without_damping(paper):
    from furutalab.plant.rig import WaterTip, payload_energy

    p = paper.replace(c=0.0, b_p=0.0)
    tip = WaterTip(zeta=0.0)
    rig = Rig(p, RigParams.ideal(), payload=tip)
    for x0 in ([0, 2.5, 1.0, 0.0, 0, 0.3, 0.0], [0, np.pi - 0.3, 0.0, 2.0, 0, -0.5, 3.0]):
        xs = _free_run(rig, x0, 3.0)
        E = payload_energy(p, tip, xs)
        # RK4 at 0.125 ms on a 30 rad/s slosh mode: energy error far below 1e-7 of m g l
        assert np.max(np.abs(E - E[0])) < 1e-7 * p.m * p.g * p.l, np.max(np.abs(E - E[0]))
    # with damping the energy only decreases
    rig_d = Rig(p, RigParams.ideal(), payload=WaterTip(zeta=0.05))
    Ed = payload_energy(p, WaterTip(zeta=0.05), _free_run(rig_d, [0, 2.5, 1.0, 0.0, 0, 0.3, 0.0], 2.0))
    assert np.all(np.diff(Ed) < 1e-10) and Ed[-1] < Ed[0]


def test_negligible_payload_reduces_to_eq1(paper):
    from furutalab.plant.rig import WaterTip

    tiny = Rig(paper, RigParams.ideal(), payload=WaterTip(mass=1e-9))
    plain = Rig(paper, RigParams.ideal())
    x0 = [0, 0.4, 0.5, -1.0, 0, 0.0, 0.0]
    np.testing.assert_allclose(_free_run(tiny, x0, 1.0)[:, :4], _free_run(plain, x0, 1.0)[:, :4], atol=1e-7)


def test_water_tip_balances_with_ofsmc_do():
    from furutalab.plant.rig import WaterTip

    r = Rig.preset("paper-rig")
    rig = Rig(r.params, r.hardware.replace(friction=None), payload=WaterTip())
    res = simulate(
        rig, build("ofsmc_do", rig.params, rig=rig.hardware), Scenario(x0=(0, 0.1, 0, 0), t_final=3.0, substeps=5)
    )
    assert res.status == "ok" and np.max(np.abs(res.x[-500:, 1])) < 0.05
    assert "psi" in res.signals and np.max(np.abs(res.signals["psi"])) > 1e-4  # the liquid moves


@pytest.mark.parametrize("preset", ["paper-rig", "qube-servo-2", "qube-servo-3"])
@pytest.mark.parametrize("name", ["lq", "ofsmc_do"])
def test_every_preset_balances_with_controllers_designed_from_it(preset, name):
    rig = Rig.preset(preset)
    ctrl = build(name, rig.params, rig=rig.hardware)  # designs itself from the preset (torque limit, delay, filter)
    r = simulate(rig, ctrl, Scenario(x0=(0, 0.1, 0, 0), t_final=5.0, substeps=10, seed=1))
    assert r.status == "ok"
    late = r.t >= 3.0
    assert np.max(np.abs(r.x[late, 1])) < 0.03  # balanced: a few encoder counts of limit cycle at most
    assert np.max(np.abs(r.u)) <= rig.hardware.torque_limit + 1e-12


def test_stiff_actuator_needs_enough_substeps():
    rig = Rig.preset("qube-servo-2")  # L/R = 0.14 ms
    with pytest.raises(ParameterError, match="substeps must be >= 8"):
        simulate(rig, build("lq", rig.params, rig=rig.hardware), Scenario(t_final=0.1, substeps=5))
