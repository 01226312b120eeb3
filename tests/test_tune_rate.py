"""The tuner at a controller sample time other than 1 ms (``furutalab tune --dt``, docs/tuning.md) and the shipped
designs per rate that the environments' reference swing-up takes (docs/envs.md, "Reference policies")."""

from __future__ import annotations

import re

import numpy as np
import pytest

from furutalab.cli import main
from furutalab.control.tuned import DESIGNS_DIR, design_file_name, shipped_design
from furutalab.errors import ParameterError
from furutalab.plant.rig import Rig
from furutalab.tune.design_file import load_design
from furutalab.tune.objective import Task, evaluate
from furutalab.tune.search import tune


@pytest.mark.parametrize("dt", [0.0015, 0.0, -0.01, 0.021, float("nan")])
def test_task_refuses_a_sample_time_that_is_not_whole_milliseconds(dt):
    with pytest.raises(ParameterError, match="Task.dt"):
        Task(dt=dt)


def test_task_refuses_a_length_that_is_not_whole_samples():
    with pytest.raises(ParameterError, match="t_final must be a whole number of samples"):
        Task(dt=0.01, t_final=6.005)


def test_task_at_a_sample_time_rounds_the_delay_and_keeps_the_plant_step():
    rig = Rig.preset("qube-servo-3")
    assert Task().hardware(rig) is rig.hardware  # 1 ms: the tuner as before
    assert Task(dt=0.01).hardware(rig).delay_samples == 0  # the 1 ms delay is 0.1 sample of 10 ms
    assert Task(dt=0.01).hardware(rig).replace(delay_samples=1) == rig.hardware  # nothing else changes
    h1 = 1e-3 / Task().scenario(rig).substeps
    sc = Task(dt=0.01).scenario(rig)
    assert sc.dt == 0.01 and sc.n_steps == 600
    assert sc.dt / sc.substeps == pytest.approx(h1)  # the plant steps as at 1 ms


def test_evaluate_runs_the_controller_at_the_tasks_sample_time():
    """The swing-up objective at 10 ms: the catch time is a whole number of samples (the supervisor switches
    only at a sample), and differs from the same design's at 1 ms."""
    rig = Rig.preset("qube-servo-3")
    sw = load_design(DESIGNS_DIR / "qube-servo-3--lq--100hz.toml").swing
    o10 = evaluate(rig, "lq", sw, Task(runs=1, dt=0.01))
    o1 = evaluate(rig, "lq", sw, Task(runs=1))
    assert o10["catch_time_s"] < 6.0
    assert abs(o10["catch_time_s"] / 0.01 - round(o10["catch_time_s"] / 0.01)) < 1e-6
    assert o10["catch_time_s"] != o1["catch_time_s"]


def test_tune_at_a_sample_time_records_it():
    d = tune("qube-servo-3", "lq", generations=1, popsize=2, task=Task(runs=2, t_final=3.0, dt=0.005),
             progress=False)  # fmt: skip
    assert d.provenance["dt_s"] == 0.005
    assert d.objective["total"] <= d.objective["untuned_total"]


def test_cli_tune_dt_errors_are_one_line(tmp_path, capsys):
    out = ["--out", str(tmp_path / "x.toml")]
    assert main(["tune", "--rig", "qube-servo-3", "--swingup", "--dt", "0.0105", *out]) == 2
    assert "--dt must be a whole number of milliseconds" in capsys.readouterr().err
    assert main(["tune", "--rig", "qube-servo-3", "--swingup", "--dt", "0.004", "--t-final", "1.001", *out]) == 2
    assert "--t-final must be a whole number of --dt samples" in capsys.readouterr().err
    assert not (tmp_path / "x.toml").exists()


def test_every_shipped_design_is_named_for_the_rate_it_was_tuned_at():
    files = sorted(DESIGNS_DIR.glob("*.toml"))
    rated = [f for f in files if re.search(r"--\d+hz\.toml$", f.name)]
    assert rated  # the 100 Hz designs for the agents
    for f in files:
        d = load_design(f)
        dt = float(d.provenance.get("dt_s", 1e-3))
        assert f.name == design_file_name(d.rig, d.controller, dt)


def test_shipped_design_prefers_the_rate_then_falls_back_to_1_khz():
    assert shipped_design("qube-servo-3", "lq", 0.01)[0].name == "qube-servo-3--lq--100hz.toml"
    assert shipped_design("qube-servo-3", "lq", 0.005)[0].name == "qube-servo-3--lq.toml"  # none for 200 Hz
    assert shipped_design("qube-servo-3", "lq")[0].name == "qube-servo-3--lq.toml"
    assert shipped_design("nowhere", "lq", 0.01) is None
    assert np.isclose(load_design(shipped_design("qube-servo-3", "lq", 0.01)[0]).provenance["dt_s"], 0.01)
