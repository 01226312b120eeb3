"""Every rig (issue 27): swing-up from exact rest, the arm's range, friction compensation from the rig, the tuner
and its design files (docs/swingup.md, docs/tuning.md)."""

import numpy as np
import pytest

from furutalab import ParameterError, Rig, Scenario, build, simulate, simulate_batch
from furutalab.cli import main
from furutalab.control.swingup import (
    DEFAULT_ARM_RANGE,
    actuator_limit,
    arm_range,
    build_swingup,
    catch_region,
    design,
    pendulum_energy,
)
from furutalab.plant.rig import min_substeps, rig_names
from furutalab.tune.design_file import Design, load_design, save_design
from furutalab.tune.objective import Task, evaluate
from furutalab.tune.search import tune

QUBES = ("qube-servo-2", "qube-servo-3", "qube-servo-3-identified")


def _scenario(rig, phi0, t_final):
    sub = max(min_substeps(rig.hardware, 1e-3), 5)
    return Scenario(x0=(0.0, phi0, 0.0, 0.0), t_final=t_final, substeps=sub, fall_angle=None)


@pytest.mark.parametrize("name", rig_names())
def test_swingup_starts_from_exact_rest(name):
    """From phi = pi, phi' = 0 the energy law alone is zero; the start bias must inject energy."""
    rig = Rig.preset(name)
    r = simulate(rig, build_swingup("lq", rig.params, rig=rig.hardware), _scenario(rig, np.pi, 2.0))
    E = pendulum_energy(rig.params, r.x[:, 1], r.x[:, 3]) / (2 * rig.params.m * rig.params.g * rig.params.l)
    assert E[0] == pytest.approx(-1.0)
    assert np.max(E) > -0.5  # at least half-way up within 2 s
    assert np.max(np.abs(r.u)) > 0.0


@pytest.mark.parametrize("name", QUBES)
def test_arm_never_passes_its_range_on_a_qube(name):
    """Swing-up from rest and from pi - 0.05 under +-10 % parameter error: |theta| stays inside the range."""
    rig = Rig.preset(name)
    rng = arm_range(rig, DEFAULT_ARM_RANGE)
    ctrl = build_swingup("ofsmc_do", rig.params, rig=rig.hardware)
    plants = [Rig(rig.params.perturb(i, 0.1), rig.hardware) for i in range(8)]
    x0 = np.array([[0.0, np.pi, 0.0, 0.0], [0.0, np.pi - 0.05, 0.0, 0.0]] * 4)
    b = simulate_batch(plants, ctrl, _scenario(rig, np.pi, 8.0), x0=x0, record_every=5)
    assert np.max(np.abs(b.x[:, :, 0])) < rng


@pytest.mark.parametrize(
    ("name", "balance", "source"),
    [
        ("qube-servo-2", "ofsmc_do", "qube-servo-2--lq.toml"),
        ("qube-servo-3", "ofsmc_do", "qube-servo-3--lq.toml"),
        ("qube-servo-3-identified", "lq", "qube-servo-3-identified--lq.toml"),
        ("qube-servo-3-identified", "ofsmc_do", "qube-servo-3-identified--ofsmc_do.toml"),
    ],
)
def test_tuned_swingup_does_the_whole_task_inside_the_range(name, balance, source):
    """The shipped tuned design (build_swingup's default on a preset), 8 runs with +-10 % parameter error (other
    draws than the tuner's), from exact rest and from pi - 0.05 behind a balance law: every run ends balanced and
    the arm never passes its range. The identified QUBE-Servo 3 behind OFSMC/DO needs its tuned balance law: with
    the paper's Q filter one of these plants (seed 1001) limit-cycles at +-0.2 rad (the next test)."""
    from furutalab.sim.metrics import wrap_angle

    rig = Rig.preset(name)
    ctrl = build_swingup(balance, rig.params, rig=rig.hardware)
    assert ctrl.description["swingup"]["source"] == f"shipped design {source}"
    plants = [Rig(rig.params.perturb(1000 + i, 0.1), rig.hardware) for i in range(8)]
    x0 = np.array([[0.0, np.pi, 0.0, 0.0], [0.0, np.pi - 0.05, 0.0, 0.0]] * 4)
    b = simulate_batch(plants, ctrl, _scenario(rig, np.pi, 8.0), x0=x0, record_every=5)
    assert np.max(np.abs(b.x[:, :, 0])) < arm_range(rig, DEFAULT_ARM_RANGE)
    assert np.max(np.abs(wrap_angle(b.x[:, -200:, 1]))) < 0.1


def test_the_limit_cycle_is_an_unstable_sampled_loop_and_the_tuned_balance_law_certifies_the_box():
    """OFSMC/DO with the paper's Q filter (alpha 0.3, beta 46) on the identified QUBE-Servo 3 and the perturbed
    plant of seed 1001: the sampled loop (linearised with the rig's cable, back-EMF and delay) has an eigenvalue
    outside the unit circle, and its frequency is the simulated limit cycle's; the shipped tuned balance law is
    stable on that plant and on every corner of the +-10 % box (the tuner's certificate)."""
    from furutalab.control.analysis import sampled_loop_matrix
    from furutalab.sim.metrics import wrap_angle
    from furutalab.tune.balance import box_vertices, stability_degree

    rig = Rig.preset("qube-servo-3-identified")
    bad = rig.params.perturb(1001, 0.1)
    rule = build("ofsmc_do", rig.params, rig=rig.hardware)
    z = np.linalg.eigvals(sampled_loop_matrix(bad, rule, hardware=rig.hardware))
    k = np.argmax(np.abs(z))
    f_eig = abs(np.angle(z[k])) / (2 * np.pi * rule.dt)
    assert abs(z[k]) > 1.0 and 3.0 < f_eig < 9.0
    r = simulate(Rig(bad, rig.hardware), rule, _scenario(rig, 0.2, 8.0))
    phi = wrap_angle(r.x[-4000:, 1])
    assert np.max(np.abs(phi)) > 0.1  # the limit cycle
    spec = np.abs(np.fft.rfft(phi - phi.mean()))
    f_sim = np.fft.rfftfreq(phi.size, r.t[1] - r.t[0])[np.argmax(spec)]
    assert f_sim == pytest.approx(f_eig, rel=0.15)
    d = load_design(_shipped("qube-servo-3-identified", "ofsmc_do"))
    assert d.balance is not None and d.objective["balance_sigma_worst"] < 0
    tuned = build("ofsmc_do", rig.params, rig=rig.hardware, **d.balance.options(rig.hardware.torque_limit))
    assert stability_degree(bad, tuned, rig.hardware) < 0
    assert max(stability_degree(v.params, tuned, rig.hardware) for v in box_vertices(rig, 0.1)) < 0
    r = simulate(Rig(bad, rig.hardware), tuned, _scenario(rig, 0.2, 8.0))
    assert np.max(np.abs(wrap_angle(r.x[-2000:, 1]))) < 0.02


def test_actuator_limit_is_the_voltage_drive_with_back_emf():
    hw = Rig.preset("qube-servo-3").hardware
    lim, b = actuator_limit(hw, hw.torque_limit)
    assert lim == pytest.approx(hw.K_t * hw.V_s / hw.R_a) and lim < hw.torque_limit
    assert b == pytest.approx(hw.K_t * hw.K_b / hw.R_a)
    assert actuator_limit(Rig.preset("paper-rig").hardware, 4.0) == (4.0, 0.0)


def test_catch_region_is_inside_the_torque_limit_and_the_linear_range():
    """Independent check of the level set by sampling its boundary: |K x| <= u_max and |phi| <= 0.551 on the
    full ellipsoid x^T P x = c (P the Riccati solution)."""
    from furutalab.control.lq import default_weights
    from furutalab.control.lq import design as lq_design
    from furutalab.plant.model import linearize

    p = Rig.preset("qube-servo-3").params
    d = lq_design(linearize(p), *default_weights(0.0563))
    shadow, c = catch_region(p, 0.0563)
    L = np.linalg.cholesky(np.linalg.inv(d.P))
    z = np.random.default_rng(0).normal(size=(4, 20000))
    x = L @ (z / np.linalg.norm(z, axis=0)) * np.sqrt(c)  # points on x^T P x = c
    assert np.allclose(np.einsum("ik,ij,jk->k", x, d.P, x), c)
    assert np.max(np.abs(d.K @ x)) <= 0.0563 * (1 + 1e-9)
    assert np.max(np.abs(x[1])) <= 0.551 * (1 + 1e-9)
    # the shadow is the minimum of x^T P x over the arm's states for a given pendulum state
    for k in range(5):
        xp = x[:, k]
        assert xp @ shadow @ xp <= xp @ d.P @ xp + 1e-12


def test_friction_compensation_takes_the_rigs_coulomb_torque():
    for name in rig_names():
        rig = Rig.preset(name)
        fc = build("ofsmc_fc", rig.params, rig=rig).description["friction_comp"]["T_c_hat"]
        want = 0.0 if rig.hardware.friction is None else rig.hardware.friction.T_c
        assert fc == pytest.approx(want)
    rig = Rig.preset("qube-servo-3")
    with pytest.raises(ParameterError, match=r"^T_c_hat must be below the torque limit 0.0\d+ N m .*got 0.1 N m$"):
        build("lq_fc", rig.params, rig=rig, T_c_hat=0.1)


@pytest.mark.parametrize("name", QUBES)
@pytest.mark.parametrize("kind", ["lq_fc", "ofsmc_fc"])
def test_qube_fc_balances_from_phi0_0_1(name, kind):
    """With the paper rig's 0.10 N m estimate these fell on every QUBE (its limit is 0.076 N m)."""
    rig = Rig.preset(name)
    sc = _scenario(rig, 0.1, 4.0).replace(fall_angle=np.pi / 2)
    r = simulate(rig, build(kind, rig.params, rig=rig), sc)
    assert r.status == "ok" and np.max(np.abs(r.x[-1000:, 1])) < 0.02


SMALL = {"generations": 1, "popsize": 2, "task": Task(runs=4, t_final=4.0), "progress": False}


@pytest.mark.slow
def test_tune_balance_is_reproducible_and_certified():
    a = tune("qube-servo-3-identified", "ofsmc_do", what="balance", seed=2, **SMALL)
    b = tune("qube-servo-3-identified", "ofsmc_do", what="balance", seed=2, **SMALL)
    assert a.balance == b.balance and a.objective == b.objective and a.swing is None
    o = a.objective
    assert o["balance_total"] <= o["balance_untuned_total"] and o["balance_sigma_nominal"] < 0
    assert a.provenance["tuned"] == "balance" and "balance_search_space" in a.provenance


@pytest.mark.slow
def test_tune_is_reproducible_and_improves_on_the_untuned_design():
    a = tune("qube-servo-3", "lq", seed=3, **SMALL)
    b = tune("qube-servo-3", "lq", seed=3, **SMALL)
    assert a.swing == b.swing and a.objective == b.objective
    assert a.objective["total"] < a.objective["untuned_total"]
    assert a.provenance["seed"] == 3 and a.provenance["rig"] == "qube-servo-3"


def test_design_file_round_trips_into_simulate(tmp_path):
    rig = Rig.preset("qube-servo-3")
    sw = design(rig.params, rig=rig, a_max=200.0, catch_level=5.0, fall_level=20.0)
    d = Design("qube-servo-3", "lq", sw, {"total": 1.5}, {"seed": 7, "version": "x"})
    path = save_design(d, tmp_path / "d.toml")
    back = load_design(path)
    assert back == d
    sc = back.scenario(Scenario(x0=(0.0, np.pi, 0.0, 0.0), t_final=3.0))
    r1 = simulate(back.rig_model(), back.build(), sc)
    r2 = simulate(rig, build_swingup("lq", rig.params, rig=rig.hardware, swing=sw), sc)
    assert np.array_equal(r1.x, r2.x)
    out = tmp_path / "r.npz"
    assert main(["simulate", "--design", str(path), "--phi0", str(np.pi), "--t-final", "3", "--out", str(out)]) == 0
    from furutalab.sim.simulate import SimResult

    assert np.array_equal(SimResult.load(out).x, r1.x)


def test_balance_design_round_trips_and_builds_the_tuned_law(tmp_path):
    from furutalab.control.tuned import BalanceDesign

    bal = BalanceDesign(q_phi=3.0, rho=0.5, delta=2.0, q_alpha=1.0, q_beta=25.0)
    d = Design("qube-servo-3-identified", "ofsmc_do", None, {"balance_total": 0.1}, {"seed": 1}, bal)
    back = load_design(save_design(d, tmp_path / "b.toml"))
    assert back == d
    c = back.build()
    assert c.description["dob"]["q_params"] == {"alpha": 1.0, "beta": 25.0}
    rig = Rig.preset("qube-servo-3-identified")
    lim = rig.hardware.torque_limit
    assert c.description["rho0"] == pytest.approx(0.5 * 5.0 / 4.0 * lim)
    with pytest.raises(ParameterError, match=r"\[balance\] must hold fields of BalanceDesign"):
        (tmp_path / "x.toml").write_text(
            (tmp_path / "b.toml").read_text(encoding="utf-8").replace("q_beta", "beta"), encoding="utf-8"
        )
        load_design(tmp_path / "x.toml")


def test_build_swingup_says_where_its_design_came_from():
    rig = Rig.preset("qube-servo-3-identified")
    c = build_swingup("ofsmc_do", rig.params, rig=rig.hardware)
    assert c.description["balance_source"] == "shipped design qube-servo-3-identified--ofsmc_do.toml"
    bal = load_design(_shipped("qube-servo-3-identified", "ofsmc_do")).balance
    assert c.description["dob"]["q_params"] == {"alpha": bal.q_alpha, "beta": bal.q_beta}
    rule = build_swingup("ofsmc_do", rig.params, rig=rig.hardware, shipped=False)
    assert rule.description["swingup"]["source"] == rule.description["balance_source"] == "design rule"
    assert rule.description["dob"]["q_params"] == {"alpha": 0.3, "beta": 46.0}
    other = Rig(rig.params.perturb(0, 0.1), rig.hardware)  # no preset: the rule
    assert build_swingup("lq", other.params, rig=other.hardware).description["swingup"]["source"] == "design rule"
    paper = Rig.preset("paper-rig")  # a design tuned behind lq gives ofsmc its swing-up only
    c = build_swingup("ofsmc", paper.params, rig=paper.hardware)
    assert c.description["swingup"]["source"] == "shipped design paper-rig--lq.toml"
    assert c.description["balance_source"] == "design rule"


def test_run_lockstep_and_campaign_take_a_design(tmp_path):
    import json

    from furutalab.campaign.batch import controller_of
    from furutalab.campaign.spec import load_spec

    path = _shipped("qube-servo-3-identified", "ofsmc_do")
    log = tmp_path / "run.csv"
    argv = ["run", "--device", "sim:qube-servo-3-identified", "--controller", "ofsmc_do", "--swingup", "--lockstep",
            "--duration", "3", "--design", str(path), "--log", str(log)]  # fmt: skip
    assert main(argv) == 0
    meta = json.loads(log.with_name(log.name + ".json").read_text(encoding="utf-8"))
    assert meta["controller"] == "swingup_ofsmc_do" and meta["ended"] == "completed"
    cols = log.read_text(encoding="utf-8").splitlines()[1].split(",")
    last = np.loadtxt(log, delimiter=",", skiprows=2)[-1]
    phi = last[cols.index("phi")]
    assert last[cols.index("mode")] == 1 and abs(np.angle(np.exp(1j * phi))) < 0.1  # swung up and caught
    assert main([*argv[:5], "lq", *argv[6:]]) == 2  # the design is ofsmc_do's
    bal_file = tmp_path / "bal.toml"
    d = load_design(path)
    save_design(Design(d.rig, d.controller, None, {}, d.provenance, d.balance), bal_file)
    spec = tmp_path / "s.toml"
    spec.write_text('plant = "qube-servo-3-identified"\nt_final = 1.0\ncontrollers = ["ofsmc_do", '
                    '{name = "ofsmc_do", label = "tuned", design = "bal.toml"}]\n', encoding="utf-8")  # fmt: skip
    s = load_spec(spec)
    assert controller_of(s, 0).description["dob"]["q_params"] == {"alpha": 0.3, "beta": 46.0}
    assert controller_of(s, 1).description["dob"]["q_params"] == {"alpha": d.balance.q_alpha, "beta": d.balance.q_beta}
    s2 = load_spec(spec, design=bal_file)  # --design: every ofsmc_do entry
    assert controller_of(s2, 0).description["dob"]["q_params"]["beta"] == d.balance.q_beta
    with pytest.raises(ParameterError, match="does not run"):
        load_spec(spec, design=_shipped("qube-servo-3-identified", "lq"))
    spec.write_text('plant = "qube-servo-3"\ncontrollers = [{name = "ofsmc_do", design = "bal.toml"}]\n',
                    encoding="utf-8")  # fmt: skip
    with pytest.raises(ParameterError, match=r"controllers\[0\]\.design .* on plant 'qube-servo-3'"):
        load_spec(spec)


def test_design_file_errors_are_one_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[design]\nrig = "nowhere"\ncontroller = "lq"\nswingup = false\n', encoding="utf-8")
    with pytest.raises(ParameterError, match="rig must be one of"):
        load_design(bad)
    assert main(["tune", "--rig", "qube-servo-3", "--out", str(tmp_path / "x.toml")]) == 2
    out = ["--out", str(tmp_path / "x.toml")]
    assert main(["tune", "--rig", "qube-servo-3", "--tune", "balance", "--swingup", *out]) == 2  # no --base
    base = ["--base", str(_shipped("qube-servo-3"))]
    assert main(["tune", "--rig", "qube-servo-3", "--controller", "ofsmc", "--tune", "balance", *base, *out]) == 2
    assert main(["tune", "--rig", "qube-servo-3", "--swingup", "--also-from", "9", *out]) == 2
    assert not (tmp_path / "x.toml").exists()


def test_shipped_tuned_designs_carry_their_provenance():
    from pathlib import Path

    import furutalab

    files = sorted((Path(furutalab.__file__).parent / "data" / "designs").glob("*.toml"))
    assert files
    for f in files:
        d = load_design(f)
        assert d.provenance["tool"] == "furutalab tune" and d.provenance["rig"] == d.rig
        assert d.objective["total"] <= d.objective["untuned_total"]


def test_evaluate_scores_a_failed_design_as_failed():
    rig = Rig.preset("qube-servo-3")
    sw = design(rig.params, rig=rig, kick=0.0)  # no start bias: it never leaves exact rest
    o = evaluate(rig, "lq", sw, Task(runs=2, t_final=2.0))
    assert o["success"] == 0.0 and o["catch_time_s"] == 2.0 and o["total"] >= 10.0


def _shipped(name, controller="lq"):
    from pathlib import Path

    import furutalab

    return Path(furutalab.__file__).parent / "data" / "designs" / f"{name}--{controller}.toml"


class _LockStep:
    """The exported C step in the loop, the Python step beside it on the same measurement."""

    def __init__(self, c, ref):
        self.c, self.ref, self.dt, self.sensor, self.err = c, ref, ref.dt, ref.sensor, 0.0

    def reset(self):
        self.c.reset()
        self.ref.reset()
        self.err = 0.0

    def step(self, t, y):
        a, b = self.c.step(t, y), self.ref.step(t, y)
        self.err = max(self.err, abs(a - b))
        return a


@pytest.mark.skipif(__import__("shutil").which("cc") is None, reason="no C compiler (cc) on this machine")
@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_exported_tuned_design_swings_up_from_rest_like_python(tmp_path, precision):
    """A tuned design through `export --design`: float64 equals the Python step bit for bit in the loop; both
    precisions start from exact rest and catch on the QUBE-Servo 3."""
    from furutalab.codegen import CompiledController, compile_shared

    path = _shipped("qube-servo-3")
    d = load_design(path)
    out = tmp_path / "c"
    argv = ["export", "--controller", "lq", "--swingup", "--design", str(path), "--precision", precision]
    assert main([*argv, "--out", str(out)]) == 0
    assert "design_provenance" in (out / "furuta_ctrl.h").read_text(encoding="utf-8")
    ref = d.build()
    lock = _LockStep(CompiledController(compile_shared(out), ref, precision), ref)
    sc = d.scenario(Scenario(x0=(0.0, np.pi, 0.0, 0.0), t_final=4.0))
    r = simulate(d.rig_model(), lock, sc)
    assert lock.err <= (1e-12 if precision == "float64" else 1e-3)
    assert np.max(np.abs(r.x[-500:, 1] - np.round(r.x[-500:, 1] / (2 * np.pi)) * 2 * np.pi)) < 0.1
    assert main(["export", "--controller", "ofsmc", "--design", str(path), "--out", str(out)]) == 2


def _safety_trips(rig, b):
    """Each run's trajectory replayed sample by sample through the hardware safety layer (its own speed estimate),
    with the rig's torque limit: the trip cause, or None."""
    from furutalab.hw.devices import Sample
    from furutalab.hw.safety import Safety, SafetyConfig, arm_decel

    lim = rig.hardware.torque_limit
    out = []
    for x in b.x:
        g = Safety(SafetyConfig(lim, on_fall="swingup", arm_decel=arm_decel(rig.params, lim)), float(b.t[1] - b.t[0]))
        for k in range(len(b.t)):
            g.check(Sample(float(b.t[k]), float(x[k, 0]), float(x[k, 1])), float(b.t[k]), 0)
            if g.trip:
                break
        out.append(g.trip)
    return out


def test_evaluate_fails_a_run_the_safety_layers_envelope_would_trip():
    """A barrier braking twice as hard as it can, from 0.86 of the range: the arm turns inside its range (the
    angle criterion passes every run), but so fast near the limit that the safety layer trips."""
    from dataclasses import replace

    import furutalab.tune.objective as ob

    rig = Rig.preset("qube-servo-3-identified")
    d = load_design(_shipped("qube-servo-3-identified"))
    sw = replace(d.swing, theta_max=0.86 * arm_range(rig, DEFAULT_ARM_RANGE), a_brake=2.0 * d.swing.a_brake)
    task = Task(runs=4, t_final=3.0)
    ctrl = build_swingup("lq", rig.params, rig=rig.hardware, swing=sw, shipped=False)
    b = simulate_batch(task.plants(rig), ctrl, task.scenario(rig), x0=task.starts(), record_every=1)
    trips = _safety_trips(rig, b)
    tripped = np.array([t is not None for t in trips])
    assert tripped.any() and all(t.startswith("arm envelope") for t in trips if t)
    assert np.max(np.abs(b.x[:, :, 0])) < arm_range(rig, DEFAULT_ARM_RANGE)  # the angle alone passes
    assert np.array_equal(ob.envelope_tripped(rig, b.x), tripped)
    o = evaluate(rig, "lq", sw, task)
    assert o["envelope_trips"] == np.mean(tripped) and o["success"] <= 1.0 - np.mean(tripped)
    assert o["total"] >= ob.W_FAIL * np.mean(tripped)
