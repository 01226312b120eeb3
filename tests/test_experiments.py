"""The experiment registry."""

import re

import pytest

from furutalab import ParameterError
from furutalab.paper import experiments as scenarios


def test_tap_calibration_matches_its_documentation(paper):
    k = scenarios.tap_deflection_per_impulse(paper)
    doc = scenarios.tap_deflection_per_impulse.__doc__
    documented = float(re.search(r"(\d+\.\d+) rad/\(N m s\)", doc).group(1))
    assert k == pytest.approx(documented, rel=2e-3)  # the docstring states the calibrated value
    sc = scenarios.tap_scenario(paper)
    assert [d.t_start for d in sc.disturbances] == [2.0, 3.5]
    assert sc.disturbances[1].impulse == pytest.approx(2 * sc.disturbances[0].impulse)
    assert sc.disturbances[0].width == 0.02


def test_unknown_experiment():
    with pytest.raises(ParameterError, match="experiment must be one of"):
        scenarios.run_experiment("fig99")


def test_run_experiment_returns_every_metric(paper):
    res = scenarios.run_experiment("fig07_initial", paper, controllers=["lq"])
    assert set(res.metrics["lq"]) == {*scenarios.EXPERIMENTS["fig07_initial"].metrics, "fell_rate", "diverged_runs"}
    assert res.runs == 1 and all(v == 0.0 for v in res.spread["lq"].values())  # deterministic: one run
    assert res.files == {}
