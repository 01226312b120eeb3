"""The learning environments: Gymnasium's checks, the native vector env against single ones, determinism,
domain randomisation, rendering, and learnability."""

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
import furutalab.envs  # noqa: E402,F401 - registers the tasks
from furutalab.envs.core import FurutaEnv, FurutaVectorEnv  # noqa: E402
from furutalab.envs.policies import LQPolicy, episode_return  # noqa: E402

IDS = ["furutalab/Balance-v1", "furutalab/SwingUp-v1", "furutalab/SwingUpBalance-v1"]


@pytest.mark.parametrize("rig", [None, "paper-rig", "qube-servo-3"])
@pytest.mark.parametrize("env_id", IDS)
def test_registered_tasks_pass_gymnasium_checks(env_id, rig):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, rig=rig, render_mode="rgb_array")
    with warnings.catch_warnings():  # the checker recommends a [-1, 1] action space; ours is the torque [N m]
        warnings.simplefilter("ignore", UserWarning)
        check_env(env.unwrapped)
    assert env.unwrapped.physics_steps_per_step == 10


@pytest.mark.parametrize("rig", [None, "paper-rig"])
def test_native_vector_env_equals_single_envs_bit_for_bit_through_resets(rig):
    kw = {"rig": rig, "domain_randomization": {"J_pen": (-0.2, 0.2), "l": (-0.1, 0.1)}}
    n, seed = 4, 11
    vec = gym.make_vec("furutalab/Balance-v1", num_envs=n, vectorization_mode="vector_entry_point", **kw)
    sync = gym.vector.SyncVectorEnv([lambda: FurutaEnv("Balance", **kw) for _ in range(n)])
    assert isinstance(vec, FurutaVectorEnv)
    o1, _ = vec.reset(seed=seed)
    o2, _ = sync.reset(seed=seed)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(0)
    resets = 0
    for _ in range(120 if rig else 400):
        a = rng.uniform(-4, 4, size=(n, 1)).astype(np.float32)
        r1, r2 = vec.step(a), sync.step(a)
        for x, y in zip(r1[:4], r2[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        resets += int(np.sum(r1[2] | r1[3]))
    assert resets > 0  # the comparison went through autoresets


def test_seeds_give_episodes_and_randomised_plants():
    env = FurutaEnv("Balance", domain_randomization={"J_arm": (-0.3, 0.3), "obs_noise": (0.0, 1e-3)})
    a = [env.reset(seed=5)[1]["randomized"], env.reset(seed=5)[1]["randomized"], env.reset(seed=6)[1]["randomized"]]
    assert a[0] == a[1] and a[0] != a[2]
    traj = []
    for _ in range(2):
        env.reset(seed=5)
        traj.append([env.step(np.array([0.5], np.float32))[0] for _ in range(20)])
    np.testing.assert_array_equal(np.array(traj[0]), np.array(traj[1]))


def test_agent_rate_and_normalised_actions():
    env = FurutaEnv("Balance", agent_rate_hz=250, normalize_actions=True)
    assert env.physics_steps_per_step == 4 and env.action_space.high[0] == 1.0
    with pytest.raises(furutalab.ParameterError, match="agent_rate_hz"):
        FurutaEnv("Balance", agent_rate_hz=30)
    with pytest.raises(furutalab.ParameterError, match="whole 1 ms"):
        FurutaEnv("Balance", agent_rate_hz=300)


def test_rgb_frames_and_a_recording(tmp_path):
    from furutalab.envs.render import record

    env = FurutaEnv("Balance", render_mode="rgb_array")
    env.reset(seed=0)
    f = env.render()
    assert f.shape == (240, 480, 3) and f.dtype == np.uint8 and f.std() > 0
    p = record(env, lambda o: np.zeros(1, np.float32), tmp_path / "ep.gif", steps=10)
    assert p.stat().st_size > 1000


def _returns(vec, policy_w, seed):
    obs, _ = vec.reset(seed=seed)
    n = vec.num_envs
    total, alive = np.zeros(n), np.ones(n, dtype=bool)
    for _ in range(vec.envs[0].max_steps):
        a = np.einsum("ij,ij->i", policy_w, obs)[:, None].astype(np.float32)
        obs, r, term, trunc, _ = vec.step(a)
        total += r * alive
        alive &= ~(term | trunc)
        if not alive.any():
            break
    return total


def test_cross_entropy_search_learns_balance_to_90_percent_of_lq():
    env = FurutaEnv("Balance")
    lq = LQPolicy(env)
    lq_ret = [episode_return(env, lq, 100 + s)[0] for s in range(5)]
    pop = 48
    vec = FurutaVectorEnv("Balance", pop)
    rng = np.random.default_rng(0)
    mean, std = np.zeros(6), np.full(6, 8.0)
    best = -np.inf
    for _ in range(12):
        w = mean + std * rng.standard_normal((pop, 6))
        ret = _returns(vec, w, seed=100)
        elite = w[np.argsort(ret)[-8:]]
        mean, std = elite.mean(axis=0), elite.std(axis=0) + 0.05
        best = max(best, ret.max())
    final = np.mean([_returns(FurutaVectorEnv("Balance", 1), mean[None, :], seed=100 + s)[0] for s in range(5)])
    assert final >= 0.9 * np.mean(lq_ret), (final, np.mean(lq_ret))


def test_controllers_as_policies_balance_and_swing_up():
    from furutalab.envs.policies import ControllerPolicy
    from furutalab.envs.policies import episode_return as ret

    bal = FurutaEnv("Balance")
    assert ret(bal, ControllerPolicy(bal, "ofsmc_do"), 0)[0] > 0.99 * bal.max_steps
    sub = FurutaEnv("SwingUpBalance")
    total, term = ret(sub, ControllerPolicy(sub, "lq", swingup=True), 0)
    assert not term and total > 0.9 * sub.max_steps  # swung up early and balanced for the rest
    up = FurutaEnv("SwingUp")
    assert ret(up, ControllerPolicy(up, "lq", swingup=True), 0)[1]  # reaches upright: success ends the episode
