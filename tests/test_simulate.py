import json
import math

import numpy as np
import pytest

from furutalab import (
    BuiltinController,
    DimensionError,
    ParameterError,
    Profile,
    Scenario,
    SimResult,
    SimulationError,
    Step,
    Tap,
    build_lq,
    linearize,
    lq,
    simulate,
    simulate_batch,
)
from helpers import PythonWrapper


@pytest.fixture(scope="module")
def lq_ctrl(paper):
    return build_lq(lq.design(linearize(paper)))


def test_fast_and_python_paths_agree(paper, lq_ctrl):
    sc = Scenario(t_final=3.0, disturbances=(Tap("pendulum", 1.0, 3e-3), Step("arm", 2.0, 0.1)))
    fast = simulate(paper, lq_ctrl, sc)
    slow = simulate(paper, PythonWrapper(lq_ctrl), sc)
    # same compiled kernels on both paths: identical up to round-off
    np.testing.assert_allclose(fast.x, slow.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.u, slow.u, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.signals["u_fb"], slow.signals["u_fb"], atol=1e-12)


def test_lq_result_is_labelled_full_state(paper, lq_ctrl):
    r = simulate(paper, lq_ctrl, Scenario(t_final=1.0))
    assert r.sensor == "full-state" and r.y.shape == (1001, 4)
    assert r.metadata["controller"]["law"] == "LQ state feedback"


def test_zoh_matches_exact_discretisation(paper):
    """On a linear plant the sampled loop equals the exact ZOH recursion x+ = Ad x + Bd u (scipy c2d)."""
    from scipy.signal import cont2discrete

    class Alternating:
        dt = 1e-3

        def reset(self):
            self.k = 0

        def step(self, t, y):
            self.k += 1
            return (1.0 if self.k % 2 else -0.5) + 0.1 * y[1]

    lin = linearize(paper)
    r = simulate(lin, Alternating(), Scenario(x0=(0, 0.01, 0, 0), t_final=0.05, substeps=8, fall_angle=None))
    Ad, Bd, *_ = cont2discrete((lin.A, lin.B, np.eye(4), np.zeros((4, 1))), 1e-3, method="zoh")
    x = r.x[0]
    for k in range(50):
        x = Ad @ x + Bd[:, 0] * r.u[k]
        # RK4 at h = 0.125 ms on poles of ~7 rad/s: local error ~(h |lambda|)^5 / 120, far below 1e-12
        np.testing.assert_allclose(r.x[k + 1], x, atol=1e-12)


@pytest.mark.parametrize("width", [1e-4, 2e-4, 0.02], ids=["shorter-than-substep", "one-substep", "20ms"])
def test_tap_impulse_is_never_missed(paper, zero_controller, width):
    """The arm's generalised momentum M11 th' + M12 ph' changes by exactly the applied impulse (c = 0)."""
    p = paper.replace(c=0.0)
    P = 2e-3
    sc = Scenario(
        x0=(0, 0, 0, 0),
        t_final=0.05,
        substeps=4,
        fall_angle=None,
        disturbances=(Tap("arm", 0.01013, P, width=width),),
    )
    r = simulate(p, zero_controller, sc)
    x = r.x[-1]
    momentum = (p.J_arm + p.m * (p.R**2 + p.l**2 * np.sin(x[1]) ** 2)) * x[2] + p.F * np.cos(x[1]) * x[3]
    # no gravity torque about the vertical arm axis: p_theta is conserved apart from the impulse
    assert momentum == pytest.approx(P, rel=1e-9)


def test_profile_disturbance_matches_equivalent_step(paper, lq_ctrl):
    a = simulate(paper, lq_ctrl, Scenario(t_final=2.0, disturbances=(Step("arm", 0.5, 0.2),)))
    b = simulate(
        paper,
        lq_ctrl,
        Scenario(t_final=2.0, disturbances=(Profile("arm", lambda t: np.where(np.asarray(t) >= 0.5, 0.2, 0.0)),)),
    )
    np.testing.assert_allclose(a.x, b.x, atol=1e-12)


def test_batch_same_seed_identical_and_matches_single(paper, lq_ctrl):
    plants = [paper.perturb(s, 0.2) for s in range(6)]
    sc = Scenario(t_final=2.0)
    b1 = simulate_batch(plants, lq_ctrl, sc)
    b2 = simulate_batch([paper.perturb(s, 0.2) for s in range(6)], lq_ctrl, sc)
    np.testing.assert_array_equal(b1.x, b2.x)
    assert b1.status == b2.status
    single = simulate(plants[3], lq_ctrl, sc)
    np.testing.assert_allclose(b1.x[3], single.x, atol=1e-13)
    np.testing.assert_allclose(b1.run(3).signals["u_fb"], single.signals["u_fb"], atol=1e-13)


def test_batch_record_every_and_x0(paper, lq_ctrl):
    x0 = np.array([[0, 0.1, 0, 0], [0, 0.2, 0, 0], [0, -0.3, 0, 0]])
    b = simulate_batch(paper, lq_ctrl, Scenario(t_final=1.0), x0=x0, record_every=10)
    assert b.x.shape == (3, 101, 4) and b.t[1] == pytest.approx(0.01)
    np.testing.assert_allclose(b.x[:, 0], x0)
    full = simulate(paper, lq_ctrl, Scenario(x0=x0[2], t_final=1.0))
    np.testing.assert_allclose(b.x[2], full.x[::10], atol=1e-13)


def test_batch_statuses(paper, lq_ctrl):
    # far from upright the saturated LQ cannot catch the pendulum: it falls (a status, not a crash)
    b = simulate_batch(paper, lq_ctrl, Scenario(t_final=2.0), x0=[[0, 0.1, 0, 0], [0, 1.2, 0, 0]])
    assert b.status == ("ok", "fell")
    assert b.fell_rate == 0.5


class Blowup:
    dt = 1e-3

    def reset(self):
        pass

    def step(self, t, y):
        return 1e9


def test_divergence(paper):
    lin = linearize(paper)
    # a linear plant driven by a huge torque leaves the 1e6 bound: SimulationError in simulate()
    with pytest.raises(SimulationError, match="diverged"):
        simulate(lin, Blowup(), Scenario(t_final=1.0, torque_limit=1e9))
    bad = BuiltinController("unstable", build_lq(lq.design(lin)).blocks, dt=1e-3, sensor="full-state")
    bad.par[1:5] *= -1.0  # positive feedback
    b = simulate_batch(lin, bad, Scenario(t_final=10.0, torque_limit=1e12, fall_angle=None))
    assert b.status == ("diverged",)
    assert np.isnan(b.x[0, -1]).all()


def test_linear_plant_matches_nonlinear_for_small_motion(paper, lq_ctrl):
    sc = Scenario(x0=(0, 1e-4, 0, 0), t_final=2.0)
    a = simulate(paper, lq_ctrl, sc)
    b = simulate(linearize(paper), lq_ctrl, sc)
    np.testing.assert_allclose(a.x, b.x, atol=1e-10)


def test_save_load_round_trip(tmp_path, paper, lq_ctrl):
    r = simulate(paper, lq_ctrl, Scenario(t_final=0.5, disturbances=(Tap("pendulum", 0.1, 1e-3),)))
    path = r.save(tmp_path / "run.npz")
    back = SimResult.load(path)
    np.testing.assert_array_equal(back.x, r.x)
    np.testing.assert_array_equal(back.signals["u_fb"], r.signals["u_fb"])
    assert back.status == r.status and back.sensor == "full-state"
    assert back.metadata["params"] == paper.to_dict()
    assert back.metadata["scenario"]["disturbances"][0]["type"] == "tap"
    assert [p.name for p in tmp_path.iterdir()] == ["run.npz"]  # no temporary file left behind
    csv = r.to_csv(tmp_path / "run.csv")
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data.shape == (501, 6 + len(r.signals))
    np.testing.assert_allclose(data[:, 2], r.x[:, 1], rtol=1e-9, atol=1e-12)
    with pytest.raises(ParameterError, match="does not exist"):
        SimResult.load(tmp_path / "missing.npz")


def test_interrupted_save_keeps_previous_file(tmp_path, paper, lq_ctrl, monkeypatch):
    r = simulate(paper, lq_ctrl, Scenario(t_final=0.1))
    path = r.save(tmp_path / "run.npz")
    before = path.read_bytes()

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez_compressed", boom)
    with pytest.raises(KeyboardInterrupt):
        r.save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.npz"]


@pytest.mark.parametrize(
    ("kwargs", "exc", "msg"),
    [
        ({"x0": (0, 0.1, 0)}, DimensionError, r"Scenario.x0 must have shape \(4,\), got \(3,\)"),
        ({"t_final": 1.0005}, ParameterError, "integer multiple of dt"),
        ({"dt": 0.0}, ParameterError, "Scenario.dt must be > 0"),
        ({"substeps": 2.5}, ParameterError, "Scenario.substeps must be an integer"),
        ({"substeps": 0}, ParameterError, "Scenario.substeps must be >= 1"),
        ({"torque_limit": -1}, ParameterError, "torque_limit must be > 0"),
        ({"disturbances": ("tap",)}, ParameterError, "must hold Step, Tap or Profile"),
        ({"x0": (0, math.nan, 0, 0)}, ParameterError, "finite"),
    ],
)
def test_scenario_validation(kwargs, exc, msg):
    with pytest.raises(exc, match=msg):
        Scenario(**kwargs)


@pytest.mark.parametrize(
    ("make", "msg"),
    [
        (lambda: Tap("elbow", 1.0, 1e-3), "axis must be one of"),
        (lambda: Tap("arm", 1.0, 1e-3, width=0.0), "Tap.width must be > 0"),
        (lambda: Step("arm", 1.0, 0.1, t_end=0.5), "t_end must be > t_start"),
        (lambda: Profile("arm", 3.0), "must be callable"),
    ],
)
def test_disturbance_validation(make, msg):
    with pytest.raises(ParameterError, match=msg):
        make()


def test_controller_dt_must_match(paper, lq_ctrl):
    with pytest.raises(ParameterError, match=r"controller.dt = 0.001 s must equal Scenario.dt = 0.002 s"):
        simulate(paper, lq_ctrl, Scenario(dt=2e-3, t_final=1.0))


def test_bad_controller_and_plant(paper):
    with pytest.raises(ParameterError, match="must have reset"):
        simulate(paper, object(), Scenario(t_final=0.1))
    with pytest.raises(ParameterError, match="plant must be a PendulumParams, LinearModel or Rig"):
        simulate("paper", Blowup(), Scenario(t_final=0.1))  # type: ignore[arg-type]

    class Vector:
        def reset(self):
            pass

        def step(self, t, y):
            return [1.0, 2.0]

    with pytest.raises(SimulationError, match="must return one torque"):
        simulate(paper, Vector(), Scenario(t_final=0.1))


def test_batch_shape_errors(paper, lq_ctrl):
    with pytest.raises(DimensionError, match="x0 must have 1 or 3 entries"):
        simulate_batch([paper] * 3, lq_ctrl, Scenario(t_final=0.1), x0=np.zeros((2, 4)))
    with pytest.raises(DimensionError, match=r"x0 must have shape \(4,\) or \(runs, 4\)"):
        simulate_batch(paper, lq_ctrl, Scenario(t_final=0.1), x0=np.zeros((2, 3)))
    with pytest.raises(ParameterError, match="built-in controllers"):
        simulate_batch(paper, Blowup(), Scenario(t_final=0.1))  # type: ignore[arg-type]


def test_scenario_toml(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(
        'name = "taps"\nphi0 = 0.2\nt_final = 4.0\nsubsteps = 5\n'
        '[[disturbances]]\ntype = "tap"\naxis = "pendulum"\nt_start = 2.0\nimpulse = 2.687e-3\n'
    )
    sc = Scenario.from_toml(f)
    assert sc.x0 == (0.0, 0.2, 0.0, 0.0) and sc.substeps == 5 and sc.disturbances[0].impulse == 2.687e-3
    assert json.loads(json.dumps(sc.to_dict()))["disturbances"][0]["width"] == 0.02
    f.write_text("t_final = 1\nbogus = 3\n")
    with pytest.raises(ParameterError, match=r"unknown scenario key\(s\) \['bogus'\]"):
        Scenario.from_toml(f)
    f.write_text("t_final = = 1\n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        Scenario.from_toml(f)
