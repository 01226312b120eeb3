"""The learning environments: Gymnasium's (and SB3's) checks, the rewards against a spinning policy, the
conventions (TimeLimit, info, bounds, refusals), the native vector env against SyncVectorEnv (info, reset masks,
both autoreset modes), AsyncVectorEnv with defaults, the real-device env on the lock-step simulated and the
emulated serial rig, randomisation and wrappers, and learnability."""

import sys
import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
import furutalab  # noqa: E402
import furutalab.envs  # noqa: E402,F401 - registers the tasks
from furutalab.envs.core import FurutaEnv, ResetNeededError  # noqa: E402
from furutalab.envs.policies import ControllerPolicy, LQPolicy, SpinningPolicy, episode_return  # noqa: E402
from furutalab.envs.vector import FurutaVectorEnv  # noqa: E402

IDS = ["furutalab/Balance-v2", "furutalab/SwingUp-v2", "furutalab/SwingUpBalance-v2"]


@pytest.mark.parametrize("rig", [None, "paper-rig", "qube-servo-3"])
@pytest.mark.parametrize("env_id", IDS)
def test_registered_tasks_pass_gymnasium_checks(env_id, rig):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, rig=rig, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)  # normalised actions, finite bounds: nothing to warn about
        check_env(env.unwrapped)
    assert env.unwrapped.physics_steps_per_step == 10 and np.all(np.isfinite(env.observation_space.high))


def test_sb3_check_env_passes():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env

    check_env(gym.make("furutalab/SwingUpBalance-v2"), warn=True)


def test_v1_tasks_are_retired_with_a_pointer_to_v2():
    with pytest.raises(gym.error.DeprecatedEnv, match="SwingUp-v2"):
        gym.make("furutalab/SwingUp-v1")


# --------------------------------------------------------------------------------------------- rewards
def _turns_and_return(env, policy, seed=0):
    obs, _ = env.reset(seed=seed)
    total, turns, prev, done = 0.0, 0.0, None, False
    while not done:
        obs, r, term, trunc, _ = env.step(policy(obs))
        ph = env.unwrapped.state[1]
        if prev is not None:
            turns += abs(ph - prev) / (2 * np.pi)
        prev, total, done = ph, total + r, term or trunc
    return total, turns, term


#: every rig the environments offer (None: the nominal plant)
PRESETS = [None, "paper-rig", "qube-servo-2", "qube-servo-3", "qube-servo-3-identified"]


def test_the_presets_listed_are_every_rig_the_environments_offer():
    from furutalab.catalog import rig_names

    assert sorted(r for r in PRESETS if r) == sorted(rig_names())


@pytest.mark.parametrize("rig", PRESETS)
@pytest.mark.parametrize("env_id", ["furutalab/SwingUp-v2", "furutalab/SwingUpBalance-v2"])
def test_a_spinning_policy_scores_below_the_reference_swing_up(env_id, rig):
    """At the env's default agent rate (100 Hz)."""
    env = gym.make(env_id, rig=rig)
    spin, turns, term = _turns_and_return(env, SpinningPolicy(env))
    assert turns > 5 and not term  # it spins for the whole episode, within the arm's range
    ref = [episode_return(env, ControllerPolicy(env, "lq", swingup=True), s)[0] for s in range(3)]
    assert spin < min(ref), (spin, ref)


def _upright_fraction(env, pol, seed):
    obs, _ = env.reset(seed=seed)
    pol.reset()
    upright, n, done, info, term = 0, 0, False, {}, False
    while not done:
        obs, _r, term, trunc, info = env.step(pol(obs))
        x = env.unwrapped.state
        upright += abs(np.angle(np.exp(1j * x[1]))) < 0.2 and abs(x[3]) < 2.0
        n += 1
        done = term or trunc
    return upright / n, term, info


#: swing-up + OFSMC/DO on the QUBE-Servo 2 at 100 Hz: the catch is lost again and again on some seeds (seed 2 is
#: upright 6 % of the time), the catch supervisor's braking limit (docs/envs.md, "Reference policies")
_Q2_OFSMC = pytest.mark.xfail(strict=True, reason="the QUBE-Servo 2's catch behind OFSMC/DO at 100 Hz (docs/envs.md)")


@pytest.mark.parametrize(
    ("rig", "balance"),
    [(r, "lq") for r in PRESETS]
    + [pytest.param(r, "ofsmc_do", marks=_Q2_OFSMC) if r == "qube-servo-2" else (r, "ofsmc_do") for r in PRESETS],
)
def test_the_reference_swing_up_policy_swings_up_and_balances_on_every_preset_at_the_default_rate(rig, balance):
    """The policy acts at the env's default 100 Hz like any agent (on the QUBEs its swing-up tuned for that rate,
    ``furutalab tune --dt 0.01``); four seeds: every one stays in the arm's range, ends upright and still, and is
    upright (``|phi| < 0.2``, ``|phi'| < 2``) over half of the 20 s (a lost catch is swung up again), and over
    75 % on average."""
    env = gym.make("furutalab/SwingUpBalance-v2", rig=rig)
    assert env.unwrapped.physics_steps_per_step == 10
    pol = ControllerPolicy(env, balance, swingup=True)
    ups = []
    for seed in range(4):
        up, term, info = _upright_fraction(env, pol, seed)
        assert not term and info["is_success"], (seed, info["termination"])  # within the arm's range throughout
        assert up > 0.5, (seed, up)
        ups.append(up)
    assert np.mean(ups) > 0.75, ups


@pytest.mark.parametrize("rig", ["qube-servo-2", "qube-servo-3", "qube-servo-3-identified"])
def test_the_qube_reference_swing_up_uses_the_design_tuned_for_the_agent_rate(rig):
    from furutalab.control.tuned import DESIGNS_DIR
    from furutalab.tune.design_file import load_design

    for rate, name in ((100, f"{rig}--lq--100hz.toml"), (1000, f"{rig}--lq.toml")):
        env = gym.make("furutalab/SwingUp-v2", rig=rig, agent_rate_hz=rate)
        pol = ControllerPolicy(env, "lq", swingup=True)
        assert pol.design == name
        assert load_design(DESIGNS_DIR / name).provenance.get("dt_s", 1e-3) == pytest.approx(1.0 / rate)


def test_every_reward_per_step_is_in_0_1_and_success_pays_the_rest_of_the_horizon():
    env = gym.make("furutalab/SwingUp-v2")
    pol = ControllerPolicy(env, "lq", swingup=True)
    obs, _ = env.reset(seed=1)
    pol.reset()
    rs = []
    while True:
        obs, r, term, trunc, info = env.step(pol(obs))
        rs.append(r)
        if term or trunc:
            break
    assert term and info["termination"] == "success" and info["is_success"]
    assert min(rs[:-1]) >= 0 and max(rs[:-1]) <= 1
    assert rs[-1] - 1 <= env.unwrapped.horizon - len(rs) <= rs[-1]  # the bonus: the steps left
    bal = gym.make("furutalab/Balance-v2")
    bal.reset(seed=0)
    rs = [bal.step(np.array([1.0], np.float32)) for _ in range(200)]
    ended = [i for i, s in enumerate(rs) if s[2]][0]
    assert all(0 <= s[1] <= 1 for s in rs[: ended + 1]) and rs[ended][4]["termination"] in ("fall", "arm_limit")


# ----------------------------------------------------------------------------------------- conventions
def test_time_limit_from_the_registry_and_time_aware_observation():
    env = gym.make("furutalab/Balance-v2")
    assert env.spec.max_episode_steps == 500
    long = gym.wrappers.TimeAwareObservation(gym.make("furutalab/Balance-v2", max_episode_steps=1000))
    lq = LQPolicy(long)
    obs, _ = long.reset(seed=0)
    n, info = 0, {}
    while True:
        obs, r, term, trunc, info = long.step(lq(obs[:6]))
        n += 1
        if term or trunc:
            break
    assert trunc and not term and n == 1000 and obs.shape == (7,) and obs[6] == 1000
    assert info["is_success"]  # balanced past the task's horizon


def test_render_fps_is_the_agent_rate_and_actions_are_normalised():
    env = gym.make("furutalab/Balance-v2", agent_rate_hz=250)
    assert env.metadata["render_fps"] == 250 and env.unwrapped.physics_steps_per_step == 4
    assert env.action_space.high[0] == 1.0
    assert FurutaEnv("Balance", normalize_actions=False).action_space.high[0] == 4.0
    with pytest.raises(furutalab.ParameterError, match="agent_rate_hz"):
        FurutaEnv("Balance", agent_rate_hz=30)
    with pytest.raises(furutalab.ParameterError, match="whole 1 ms"):
        FurutaEnv("Balance", agent_rate_hz=300)


def test_invalid_actions_and_calls_before_reset_are_refused():
    env = FurutaEnv("Balance", render_mode="rgb_array")
    with pytest.raises(ResetNeededError, match="reset"):
        env.step(np.zeros(1, np.float32))
    with pytest.raises(ResetNeededError, match="reset"):
        env.render()
    with pytest.raises(gym.error.ResetNeeded):
        gym.make("furutalab/Balance-v2").step(np.zeros(1, np.float32))
    env.reset(seed=0)
    for bad, match in ((np.array([np.nan], np.float32), "finite"), (np.zeros(2), "shape"), ("a", "shape"),
                       (np.zeros((1, 1)), "shape")):  # fmt: skip
        with pytest.raises(furutalab.FurutalabError, match=match):
            env.step(bad)
    vec = FurutaVectorEnv("Balance", 3)
    vec.reset(seed=0)
    with pytest.raises(furutalab.DimensionError, match=r"\(3, 1\)"):
        vec.step(np.zeros((2, 1)))
    with pytest.raises(furutalab.ParameterError, match="finite.*sub-environment 1"):
        vec.step(np.array([0.0, np.inf, 0.0]))


def test_observations_stay_in_their_finite_bounds_while_spinning_hard():
    env = FurutaEnv("SwingUpBalance")
    obs, _ = env.reset(seed=0)
    pol = SpinningPolicy(env, energy_ratio=20.0, pump=1.0)
    for _ in range(800):
        obs, *_ = env.step(pol(obs))
        assert env.observation_space.contains(obs)


def test_env_steps_the_same_plant_as_simulate(paper):
    from furutalab import BuiltinController, Scenario, simulate

    env = FurutaEnv("SwingUp", agent_rate_hz=1000)
    obs, info = env.reset(seed=0, options={"x0": [0.0, 3.0, 0.0, 0.0]})
    np.testing.assert_array_equal(info["state"], [0.0, 3.0, 0.0, 0.0])
    for _ in range(200):
        *_, info = env.step(np.zeros(1, dtype=np.float32))
    zero = BuiltinController("zero", [], dt=1e-3, sensor="encoders")
    r = simulate(paper, zero, Scenario(x0=(0, 3.0, 0, 0), t_final=0.2, fall_angle=None))
    np.testing.assert_allclose(info["state"], r.x[-1], atol=1e-12)


def test_rig_env_steps_the_same_rig_plant_as_simulate():
    from furutalab import Rig, Scenario, simulate
    from furutalab.control.controllers import playback

    rig = Rig.preset("paper-rig")
    env = FurutaEnv("SwingUp", rig="paper-rig", agent_rate_hz=1000)
    env.reset(seed=0, options={"x0": [0.0, 3.0, 0.0, 0.0]})
    a = 0.15  # of the torque limit: through the DAC, the computation delay and the current loop on both sides
    for _ in range(300):
        *_, info = env.step(np.full(1, a, dtype=np.float32))
    u = float(np.float32(a)) * env.unwrapped.limit
    sc = Scenario(x0=(0, 3.0, 0, 0), t_final=0.3, fall_angle=None, substeps=env.unwrapped.b.nsub)
    r = simulate(rig, playback(np.full(301, u)), sc)  # the engine's rig loop, not the environments' kernel
    assert np.ptp(r.x[:, 0]) > 0.1  # the arm moved, against its Karnopp friction
    np.testing.assert_allclose(info["state"], r.x[-1], atol=1e-10)  # equal here; 4 or 6 sub-steps: 3e-6 off


def test_missing_gymnasium_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "gymnasium", None)
    for name in ("furutalab.envs.registry", "furutalab.envs.vector", "furutalab.envs.core"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    with pytest.raises(furutalab.MissingDependencyError, match=r"pip install 'furutalab\[gym\]'"):
        furutalab.envs.register_envs()


def test_importing_the_envs_registers_the_tasks_without_loading_the_compiled_core():
    import subprocess

    code = ("import sys, gymnasium, furutalab.envs; assert 'furutalab/SwingUpBalance-v2' in gymnasium.registry; "
            "print(sorted(m for m in ('numba', 'scipy', 'furutalab.envs.kernels') if m in sys.modules))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def test_the_old_gym_env_module_is_gone():
    with pytest.raises(ImportError):
        import furutalab.gym_env  # noqa: F401


# ------------------------------------------------------------------------------------- the vector env
def _sync(kw, n, mode=None):
    extra = {} if mode is None else {"autoreset_mode": mode}
    env_id = kw.pop("env_id", "furutalab/Balance-v2")
    return gym.vector.SyncVectorEnv([lambda: gym.make(env_id, **kw) for _ in range(n)], **extra)


def _assert_info_equal(a, b):
    assert set(a) == set(b), (sorted(a), sorted(b))
    for k in a:
        if isinstance(a[k], dict):
            _assert_info_equal(a[k], b[k])
        elif a[k].dtype == object:
            for x, y in zip(a[k], b[k], strict=True):
                if isinstance(x, dict):
                    _assert_info_equal(x, y)
                else:
                    np.testing.assert_array_equal(x, y)
        else:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.mark.parametrize("mode", list(gym.vector.AutoresetMode)[:2])
@pytest.mark.parametrize("rig", [None, "paper-rig"])
def test_native_vector_env_equals_sync_vector_env_bit_for_bit_info_included(rig, mode):
    kw = {"rig": rig, "domain_randomization": {"J_pen": (-0.2, 0.2), "l": (-0.1, 0.1), "rate_noise": (0, 0.01)}}
    n, seed = 4, 11
    vec = gym.make_vec("furutalab/Balance-v2", num_envs=n, vectorization_mode="vector_entry_point",
                       autoreset_mode=mode, **kw)  # fmt: skip
    sync = _sync(dict(kw), n, mode)
    assert isinstance(vec, FurutaVectorEnv)
    (o1, i1), (o2, i2) = vec.reset(seed=seed), sync.reset(seed=seed)
    np.testing.assert_array_equal(o1, o2)
    _assert_info_equal(i1, i2)
    rng = np.random.default_rng(0)
    resets = 0
    for _ in range(120 if rig else 300):
        a = rng.uniform(-1, 1, size=(n, 1)).astype(np.float32)
        r1, r2 = vec.step(a), sync.step(a)
        for x, y in zip(r1[:4], r2[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        _assert_info_equal(r1[4], r2[4])
        resets += int(np.sum(r1[2] | r1[3]))
    assert resets > 0  # the comparison went through autoresets


def test_reset_mask_resets_only_the_masked_sub_environments():
    vec = FurutaVectorEnv("SwingUp", 4)
    sync = _sync({"env_id": "furutalab/SwingUp-v2"}, 4)
    for v in (vec, sync):
        v.reset(seed=3)
        for _ in range(30):
            v.step(np.full((4, 1), 0.5, np.float32))
    mask = np.array([True, False, True, False])
    before = vec.b.X.copy()
    (o1, i1), (o2, i2) = vec.reset(options={"reset_mask": mask}), sync.reset(options={"reset_mask": mask})
    np.testing.assert_array_equal(o1, o2)
    _assert_info_equal(i1, i2)
    np.testing.assert_array_equal(vec.b.X[~mask], before[~mask])
    assert np.all(vec.b.X[mask, 2:] == 0) and np.all(np.abs(vec.b.X[mask, 1] - np.pi) < 0.05)
    with pytest.raises(furutalab.ParameterError, match="reset_mask"):
        vec.reset(options={"reset_mask": np.ones(3, bool)})


def test_rig_start_states_from_options_are_applied():
    vec = FurutaVectorEnv("Balance", 2, rig="paper-rig")
    x0 = np.array([[0.1, 0.05, 0.0, 0.0], [np.nan] * 4])
    _, info = vec.reset(seed=0, options={"x0": x0})
    np.testing.assert_array_equal(vec.b.XR[0, :4], x0[0])
    np.testing.assert_array_equal(info["state"][0], x0[0])
    assert abs(vec.b.XR[1, 1]) <= 0.1


def test_async_vector_env_with_default_arguments_after_the_parallel_kernel_ran():
    assert not FurutaEnv("Balance").b.parallel and not FurutaVectorEnv("Balance", 64).b.parallel
    big = FurutaVectorEnv("Balance", 512, parallel=True)  # numba's threads start in this process
    big.reset(seed=0)
    big.step(np.zeros((512, 1), np.float32))
    env = gym.vector.AsyncVectorEnv([lambda: gym.make("furutalab/Balance-v2") for _ in range(2)])
    try:
        obs, _ = env.reset(seed=0)
        for _ in range(5):
            obs, r, *_ = env.step(np.zeros((2, 1), np.float32))
        assert obs.shape == (2, 6) and np.all(r > 0)
    finally:
        env.close()


def test_vector_env_renders_its_first_sub_environments():
    vec = FurutaVectorEnv("Balance", 8, render_mode="rgb_array", render_envs=2)
    vec.reset(seed=0)
    frames = vec.render()
    assert len(frames) == 2 and frames[0].shape == (240, 480, 3) and frames[0].std() > 0


def test_sb3_vec_env_adapter_steps_and_resets_like_sb3_expects():
    pytest.importorskip("stable_baselines3")
    from furutalab.envs.sb3 import FurutaSB3VecEnv

    venv = FurutaSB3VecEnv("Balance", 4)
    obs = venv.reset()
    assert obs.shape == (4, 6)
    dones = 0
    for _ in range(200):
        obs, rew, done, infos = venv.step(np.ones((4, 1), np.float32))
        for d, info in zip(done, infos, strict=True):
            if d:
                dones += 1
                assert info["terminal_observation"].shape == (6,) and "TimeLimit.truncated" in info
    assert dones >= 4 and obs.shape == (4, 6)


# ------------------------------------------------------------------------------------ sim-to-real
def _rig():
    from furutalab.plant.rig import Rig

    return Rig.preset("paper-rig")


def test_real_env_on_the_lockstep_sim_device_has_the_sim_spaces_and_ends_safely_on_a_trip():
    from furutalab.envs.real import make_real
    from furutalab.hw.devices import SimDevice

    dev = SimDevice(_rig(), lockstep=True)
    env = make_real(dev, task="SwingUpBalance")
    sim = gym.make("furutalab/SwingUpBalance-v2", rig="paper-rig")
    assert env.observation_space == sim.observation_space and env.action_space == sim.action_space
    obs, _ = env.reset(seed=0)
    assert "enable" in dev.calls and env.observation_space.contains(obs)
    k = 0
    term = trunc = False
    while not (term or trunc):  # a full push one way: the arm reaches the safety layer's hard limit
        obs, r, term, trunc, info = env.step(np.ones(1, np.float32))
        k += 1
    assert term and info["termination"] == "safety" and "arm envelope" in info["safety_trip"]
    assert dev.calls[-1] == "disable" and not dev.enabled and k < 500
    env.reset(seed=1)  # re-opened: the rig hangs at rest again
    env.close()
    with pytest.raises(furutalab.ParameterError, match="needs device="):
        gym.make("furutalab/Real-v1")


def test_real_env_on_the_lockstep_sim_device_scores_as_the_simulated_rig_task():
    from furutalab.envs.real import make_real
    from furutalab.hw.devices import SimDevice

    env = make_real(SimDevice(_rig(), lockstep=True), task="SwingUp", agent_rate_hz=200)
    sim = gym.make("furutalab/SwingUp-v2", rig="paper-rig", agent_rate_hz=200, max_episode_steps=2000)
    pol = ControllerPolicy(sim, "lq", swingup=True)
    (real, term), sims = episode_return(env, pol, 0), [episode_return(sim, pol, s) for s in range(3)]
    assert term and all(t for _, t in sims)  # swung up: the success termination
    assert abs(real - np.mean([r for r, _ in sims])) < 0.05 * real  # the same task (the noise's draws differ)


@pytest.mark.realtime  # the emulated rig runs on the wall clock: a starved machine trips the device watchdog first
def test_real_env_on_the_emulated_serial_rig_ends_on_a_trip():
    pytest.importorskip("serial")
    from furutalab.envs.real import FurutaRealEnv
    from furutalab.hw.emulator import RigEmulator
    from furutalab.hw.serial_rig import SerialDevice

    rig = _rig()
    with RigEmulator(rig) as emu:
        dev = SerialDevice(emu.port, k_t=rig.hardware.K_t, torque_limit=rig.hardware.torque_limit)
        env = FurutaRealEnv(dev, "SwingUp")
        env.reset(seed=0)
        k, term = 0, False
        while not term and k < 1000:
            *_, term, _trunc, info = env.step(np.ones(1, np.float32))
            k += 1
        env.close()
    assert term and info["termination"] == "safety" and "arm" in info["safety_trip"] and k < 500


def test_rig_randomisation_of_delay_encoders_friction_gain_limit_and_sensor():
    from furutalab.plant.rig import R_DELAY, R_ENC_PH

    dr = {
        "delay": (0, 1),
        "encoder_counts": (500, 4000),
        "friction": (-0.5, 0.5),
        "actuator_gain": (-0.2, 0.2),
        "torque_limit": (-0.3, 0.0),
        "rate_noise": (0.0, 0.1),
        "angle_bias": (-0.01, 0.01),
        "rate_bias": (-0.1, 0.1),
    }
    env = FurutaEnv("Balance", rig="paper-rig", domain_randomization=dr)
    draws = [env.reset(seed=s)[1]["randomized"] for s in range(8)]
    assert {d["delay"] for d in draws} == {0.0, 1.0} and set(draws[0]) == set(dr)
    _, info = env.reset(seed=0)
    d = info["randomized"]
    b = env.b
    assert b.RV[0, R_DELAY] == d["delay"] and abs(b.RV[0, R_ENC_PH] - 2 * np.pi / d["encoder_counts"]) < 1e-12
    assert b.ACT[0, 1] == pytest.approx(env.limit * (1 + d["torque_limit"]))
    for _ in range(50):
        obs, *_ = env.step(np.zeros(1, np.float32))
        assert env.observation_space.contains(obs)
    with pytest.raises(furutalab.ParameterError, match="needs a rig"):
        FurutaEnv("Balance", domain_randomization={"delay": (0, 1)})
    with pytest.raises(furutalab.ParameterError, match="unknown field 'mass'"):
        FurutaEnv("Balance", domain_randomization={"mass": (0, 1)})


def test_actuator_gain_and_torque_limit_draws_act_on_the_plant():
    base = FurutaEnv("SwingUp", agent_rate_hz=1000)
    weak = FurutaEnv("SwingUp", agent_rate_hz=1000, domain_randomization={"torque_limit": (-0.5, -0.5)})
    half = FurutaEnv("SwingUp", agent_rate_hz=1000, domain_randomization={"actuator_gain": (-0.5, -0.5)})
    for e in (base, weak, half):
        e.reset(seed=0, options={"x0": [0, np.pi, 0, 0]})
    a_full = base.step(np.full(1, 0.5, np.float32))[4]["state"][2]
    base.reset(seed=0, options={"x0": [0, np.pi, 0, 0]})
    a_quarter = base.step(np.full(1, 0.25, np.float32))[4]["state"][2]
    assert weak.step(np.ones(1, np.float32))[4]["state"][2] == pytest.approx(a_full, rel=1e-9)
    assert half.step(np.full(1, 0.5, np.float32))[4]["state"][2] == pytest.approx(a_quarter, rel=1e-9)


def test_arm_limit_action_limiter_keeps_a_pushing_policy_inside_the_range():
    from furutalab.envs.wrappers import ArmLimitActionLimiter

    raw = gym.make("furutalab/SwingUp-v2")
    lim = ArmLimitActionLimiter(gym.make("furutalab/SwingUp-v2"))
    for env, ends in ((raw, True), (lim, False)):
        env.reset(seed=0)
        term = False
        for _ in range(300):
            *_, term, _trunc, info = env.step(np.ones(1, np.float32))
            if term:
                break
        assert term == ends
        assert not ends or info["termination"] == "arm_limit"


def test_history_wrapper_stacks_observations_and_actions():
    from furutalab.envs.wrappers import HistoryObservation

    env = HistoryObservation(gym.make("furutalab/Balance-v2"), n_obs=3, n_actions=2)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (20,) and env.observation_space.contains(obs)
    np.testing.assert_array_equal(obs[:6], obs[6:12])
    o1, *_ = env.step(np.array([0.3], np.float32))
    o2, *_ = env.step(np.array([-0.2], np.float32))
    np.testing.assert_array_equal(o2[6:12], o1[:6])
    np.testing.assert_allclose(o2[18:], [-0.2, 0.3], rtol=1e-6)


# ---------------------------------------------------------------------------- rendering and learning
def test_rgb_frames_and_a_recording(tmp_path):
    from furutalab.envs.render import record

    env = FurutaEnv("Balance", render_mode="rgb_array")
    env.reset(seed=0)
    f = env.render()
    assert f.shape == (240, 480, 3) and f.dtype == np.uint8 and f.std() > 0
    p = record(env, lambda o: np.zeros(1, np.float32), tmp_path / "ep.gif", steps=10)
    assert p.stat().st_size > 1000


def test_mp4_recording_with_the_declared_ffmpeg(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    from furutalab.envs.render import record

    env = FurutaEnv("Balance", render_mode="rgb_array")
    p = record(env, lambda o: np.zeros(1, np.float32), tmp_path / "ep.mp4", steps=10)
    assert p.stat().st_size > 1000 and p.read_bytes()[4:8] == b"ftyp"


def _returns(vec, policy_w, seed):
    obs, _ = vec.reset(seed=seed)
    n = vec.num_envs
    total, alive = np.zeros(n), np.ones(n, dtype=bool)
    for _ in range(vec.max_episode_steps):
        a = np.clip(np.einsum("ij,ij->i", policy_w, obs), -1, 1)[:, None].astype(np.float32)
        obs, r, term, trunc, _ = vec.step(a)
        total += r * alive
        alive &= ~(term | trunc)
        if not alive.any():
            break
    return total


def test_cross_entropy_search_learns_balance_to_90_percent_of_lq():
    env = gym.make("furutalab/Balance-v2")
    lq_ret = [episode_return(env, LQPolicy(env), 100 + s)[0] for s in range(5)]
    pop = 48
    vec = FurutaVectorEnv("Balance", pop)
    rng = np.random.default_rng(0)
    mean, std = np.zeros(6), np.full(6, 2.0)
    for _ in range(12):
        w = mean + std * rng.standard_normal((pop, 6))
        ret = _returns(vec, w, seed=100)
        elite = w[np.argsort(ret)[-8:]]
        mean, std = elite.mean(axis=0), elite.std(axis=0) + 0.01
    final = np.mean([_returns(FurutaVectorEnv("Balance", 1), mean[None, :], seed=100 + s)[0] for s in range(5)])
    assert final >= 0.9 * np.mean(lq_ret), (final, np.mean(lq_ret))


def test_controllers_as_policies_balance_and_swing_up():
    bal = gym.make("furutalab/Balance-v2")
    assert episode_return(bal, ControllerPolicy(bal, "ofsmc_do"), 0)[0] > 0.95 * 500
    sub = gym.make("furutalab/SwingUpBalance-v2")
    total, term = episode_return(sub, ControllerPolicy(sub, "lq", swingup=True), 0)
    assert not term and total > 0.8 * 2000  # swung up early and balanced for the rest
