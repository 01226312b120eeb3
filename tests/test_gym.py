"""The optional Gymnasium environment."""

import sys

import numpy as np
import pytest

from furutalab import MissingDependencyError
from furutalab.gym_env import make_env


def test_env_passes_gymnasium_checker_and_is_seeded():
    pytest.importorskip("gymnasium")
    import warnings

    from gymnasium.utils.env_checker import check_env

    env = make_env(task="balance")
    with warnings.catch_warnings():  # the checker recommends a [-1, 1] action space; ours is the torque [N m]
        warnings.simplefilter("ignore", UserWarning)
        check_env(env, skip_render_check=True)
    o1, _ = env.reset(seed=3)
    o2, _ = env.reset(seed=3)
    np.testing.assert_array_equal(o1, o2)
    obs, r, term, trunc, info = env.step(np.array([0.5], dtype=np.float32))
    assert obs.shape == (6,) and r <= 0 and not trunc and info["state"][2] > 0  # positive torque: theta'' > 0


def test_env_steps_the_same_plant_as_simulate(paper):
    pytest.importorskip("gymnasium")
    from furutalab import BuiltinController, Scenario, simulate

    env = make_env(paper, task="swingup")
    env.reset(seed=0, options={"x0": [0.0, 3.0, 0.0, 0.0]})
    for _ in range(200):
        *_, info = env.step(np.zeros(1, dtype=np.float32))
    zero = BuiltinController("zero", [], dt=1e-3, sensor="encoders")
    r = simulate(paper, zero, Scenario(x0=(0, 3.0, 0, 0), t_final=0.2, fall_angle=None))
    np.testing.assert_allclose(info["state"], r.x[-1], atol=1e-12)


def test_missing_gymnasium_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "gymnasium", None)
    with pytest.raises(MissingDependencyError, match=r"pip install 'furutalab\[gym\]'"):
        make_env()
