"""The paper's setup beside ours: lq_siso, lq_naive, taps on both links, the model-error plant."""

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are
from scipy.signal import cont2discrete

import furutalab as fl
from furutalab import Scenario, Tap, simulate
from furutalab.control.analysis import sampled_loop_matrix, spectral_radius
from furutalab.control.controllers import SISO_ARM_WEIGHT, build, siso_weights
from furutalab.paper.claims import CLAIMS, evaluate_both
from furutalab.paper.experiments import EXPERIMENTS
from furutalab.paper.setups import MODEL_ERROR, paper_experiment

PAPER = fl.PendulumParams.preset("paper")
RIG = fl.Rig.preset("paper-rig")


def test_lq_siso_poles_are_its_riccati_solutions():
    lin = fl.linearize(PAPER)
    Q, R = siso_weights(4.0)
    assert Q[0, 0] == pytest.approx(SISO_ARM_WEIGHT * Q[1, 1]) and Q[2, 2] == Q[3, 3] == 0.0
    P = solve_continuous_are(lin.A, lin.B, Q, np.array([[R]]))
    K = (lin.B.T @ P) / R
    poles = np.sort_complex(np.linalg.eigvals(lin.A - lin.B @ K))
    built = build("lq_siso", PAPER)
    got = np.sort_complex(np.array([complex(*z) for z in built.description["poles"]]))
    np.testing.assert_allclose(got, poles, rtol=1e-8)
    np.testing.assert_allclose(built.par[1:5], K.ravel(), rtol=1e-8)
    assert np.all(poles.real < 0)  # a stabilising solution...
    arm = poles[np.argmin(np.abs(poles))]
    assert -0.1 < arm.real < 0 and arm.imag == 0  # ...whose arm mode is slow: the arm drifts
    r = simulate(PAPER, built, Scenario(x0=(0, 0.37, 0, 0), t_final=8.0))
    assert r.status == "ok" and np.max(np.abs(r.x[:, 0])) > 2.0  # the pendulum is caught, the arm wanders


def _naive_loop(p, ctrl, dt):
    """The sampled loop built by hand: ZOH plant, one-sample delay, the Tustin sensor filter, the continuous K."""
    lin = fl.linearize(p)
    Ad, Bd, *_ = cont2discrete((lin.A, lin.B, np.eye(4), np.zeros((4, 1))), dt, method="zoh")
    wn, z = 100.0, 0.7
    Af, Bf, Cf, Df, _ = cont2discrete(
        (np.array([[0, 1], [-(wn**2), -2 * z * wn]]), np.array([[0], [wn**2]]), np.eye(2), np.zeros((2, 1))),
        dt,
        method="bilinear",
    )
    K = ctrl.par[ctrl.poff[1] + 1 : ctrl.poff[1] + 5]  # the state-feedback block after the filter
    M = np.zeros((9, 9))  # [x (4), z_theta (2), z_phi (2), d]
    M[:4, :4], M[:4, 8] = Ad, Bd[:, 0]
    for ax, s in ((0, 4), (1, 6)):
        M[s : s + 2, s : s + 2] = Af
        M[s : s + 2, ax] = Bf[:, 0]
    # u = -K [theta_f, phi_f, theta_dot_f, phi_dot_f]; row 0 of C, D: the filtered angle, row 1: the rate
    for j, (ax, row) in enumerate(((0, 0), (1, 0), (0, 1), (1, 1))):
        s = 4 + 2 * ax
        M[8, s : s + 2] -= K[j] * Cf[row]
        M[8, ax] -= K[j] * Df[row, 0]
    return M


def test_lq_naive_discrete_loop_has_the_spectral_radius_computed_by_hand():
    ctrl = build("lq_naive", RIG.params, rig=RIG.hardware)
    K_cont = fl.lq.design(fl.linearize(RIG.params), *fl.lq.default_weights(RIG.hardware.torque_limit)).K.ravel()
    np.testing.assert_allclose(ctrl.par[ctrl.poff[1] + 1 : ctrl.poff[1] + 5], K_cont)  # the continuous gain
    rho_hand = spectral_radius(_naive_loop(RIG.params, ctrl, 1e-3))
    rho_runtime = spectral_radius(sampled_loop_matrix(RIG.params, ctrl, extra_delay=1))
    assert rho_hand == pytest.approx(rho_runtime, abs=1e-6)
    assert rho_hand < 1.0
    ours = spectral_radius(sampled_loop_matrix(RIG.params, build("lq", RIG.params, rig=RIG.hardware), extra_delay=0))
    assert ours < 1.0


def test_paper_setup_taps_strike_both_links_with_the_same_impulses():
    exp, variants = paper_experiment("fig08_taps")
    assert variants == {"lq": "lq_siso"}
    sc = exp.scenario_for(PAPER)
    taps = [d for d in sc.disturbances if isinstance(d, Tap)]
    pend = [(t.t_start, t.impulse) for t in taps if t.axis == "pendulum"]
    arm = [(t.t_start, t.impulse) for t in taps if t.axis == "arm"]
    assert pend and pend == arm
    # the arm strike is delivered exactly: the arm's momentum (no gravity about the vertical axis, c = 0)
    # changes by the arm impulse alone, the pendulum strike beside it notwithstanding
    p = PAPER.replace(c=0.0)
    t1, P1 = arm[0]
    one = sc.replace(t_final=t1 + 0.05, fall_angle=None, disturbances=tuple(d for d in taps if d.t_start == t1))
    r = simulate(p, fl.BuiltinController("zero", [], dt=1e-3, sensor="encoders"), one.replace(x0=(0, 0, 0, 0)))
    x = r.x[-1]
    momentum = (p.J_arm + p.m * (p.R**2 + p.l**2 * np.sin(x[1]) ** 2)) * x[2] + p.F * np.cos(x[1]) * x[3]
    assert momentum == pytest.approx(P1, rel=1e-9)


def test_fig07_paper_setup_runs_on_a_plant_off_the_model():
    exp, _ = paper_experiment("fig07_initial")
    plant = exp.plant_for(PAPER)
    for k, e in MODEL_ERROR.items():
        assert getattr(plant, k) == pytest.approx(getattr(PAPER, k) * (1 + e))
    assert EXPERIMENTS["fig07_initial"].plant_for(PAPER) == PAPER


def test_claims_under_both_setups_cite_both_numbers():
    from types import SimpleNamespace as R

    class Metrics(dict):  # every other metric equal across controllers
        def __missing__(self, key):
            return 1.0

    class Zero(dict):
        def __missing__(self, key):
            return 0.0

    def res(lq_theta_settle):
        m = {"lq": Metrics(theta_settling_s=lq_theta_settle), "ofsmc": Metrics(theta_settling_s=3.0),
             "ofsmc_do": Metrics(theta_settling_s=3.0)}  # fmt: skip
        return {"fig07_initial": R(metrics=m, spread={c: Zero() for c in m}, runs=1)}

    claim = next(c for c in CLAIMS if c.id == "fig07_lq_arm")
    rows = {r["id"]: r for r in evaluate_both(res(2.0), res(9.0)) if r["id"] == claim.id}
    row = rows[claim.id]
    assert row["verdict"] != "holds" and row["verdict_paper"] == "holds"
    assert row["measured"] in row["reason"] and row["measured_paper"] in row["reason"]
