"""Robustness campaigns: specs, determinism, Dask, resume after SIGKILL, and checks against theory."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import furutalab as fl
from furutalab import ParameterError
from furutalab.campaign.analysis import roa_map, success_rates, wilson
from furutalab.campaign.run import CHUNK_DIR, load_results, run_campaign
from furutalab.campaign.spec import expand, parse_spec
from furutalab.cli import main

ROOT = Path(__file__).parent.parent


def _spec(**kw):
    d = {"name": "t", "plant": "nominal", "t_final": 2.0, "substeps": 4, "chunk": 60, "controllers": ["lq", "ofsmc"],
         "initial": {"phi": {"grid": [-0.6, 0.6, 9]}, "phi_dot": {"grid": [-3.0, 3.0, 9]}}}  # fmt: skip
    d.update(kw)
    return parse_spec(d)


def _bytes(d):
    return {p.name: p.read_bytes() for p in sorted((Path(d) / CHUNK_DIR).glob("*.parquet"))}


def test_expansion_is_deterministic_and_independent_of_chunking(tmp_path):
    s = _spec(samples=5, uncertainty={"J_arm": {"relative": 0.2}})
    a, b = expand(s), expand(s)
    np.testing.assert_array_equal(a.x0, b.x0)
    np.testing.assert_array_equal(a.errors, b.errors)
    assert a.n == 2 * 81 * 5
    run_campaign(s, tmp_path / "a", progress=False)
    run_campaign(parse_spec({**s.data, "chunk": 1000}), tmp_path / "b", progress=False)
    ra, rb = load_results(tmp_path / "a"), load_results(tmp_path / "b")
    for k in ("caught", "phi_peak_rad", "theta_end_rad"):
        np.testing.assert_array_equal(ra[k], rb[k])


def test_local_cluster_gives_the_same_parquet_bits(tmp_path):
    pytest.importorskip("dask.distributed")
    s = _spec()
    run_campaign(s, tmp_path / "local", progress=False)
    run_campaign(s, tmp_path / "dask", dask="local:2", progress=False)
    a, b = _bytes(tmp_path / "local"), _bytes(tmp_path / "dask")
    assert a and a == b


def test_sigkill_then_resume_gives_the_uninterrupted_results(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(
        'name = "kill"\nplant = "nominal"\nt_final = 2.0\nsubsteps = 4\nchunk = 50\ncontrollers = ["ofsmc_do"]\n'
        "[initial]\nphi = {grid = [-0.6, 0.6, 30]}\nphi_dot = {grid = [-3.0, 3.0, 30]}\n"
    )
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "furutalab.cli", "campaign", str(spec), "--out", str(out), "--no-progress"]
    proc = subprocess.Popen(cmd)
    deadline = time.time() + 120
    while time.time() < deadline and len(list((out / CHUNK_DIR).glob("*.parquet"))) < 3:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = len(list((out / CHUNK_DIR).glob("*.parquet")))
    assert 0 < done < 18  # killed halfway
    assert main(["campaign", str(spec), "--out", str(out), "--no-progress"]) == 1  # refuses without --resume
    assert main(["campaign", str(spec), "--out", str(out), "--resume", "--no-progress"]) == 0
    assert main(["campaign", str(spec), "--out", str(tmp_path / "whole"), "--no-progress"]) == 0
    assert _bytes(out) == _bytes(tmp_path / "whole") and not list((out / CHUNK_DIR).glob(".part-*"))


def test_lq_on_the_linear_plant_without_saturation_catches_every_start(tmp_path):
    s = _spec(plant="linear", controllers=[{"name": "lq", "saturation": False}],
              initial={"phi": {"grid": [-1.5, 1.5, 7]}, "phi_dot": {"grid": [-8.0, 8.0, 7]},
                       "theta": {"values": [-1.0, 1.0]}}, t_final=8.0)  # fmt: skip
    run_campaign(s, tmp_path, progress=False)
    assert load_results(tmp_path)["caught"].all()


def test_saturated_roa_contains_the_largest_lyapunov_level_set_within_the_limit(tmp_path):
    lim = 0.5
    s = _spec(plant="linear", controllers=[{"name": "lq", "torque_limit": lim}], t_final=10.0, substeps=4,
              initial={"phi": {"grid": [-0.5, 0.5, 21]}, "phi_dot": {"grid": [-2.0, 2.0, 21]}})  # fmt: skip
    run_campaign(s, tmp_path, progress=False)
    res = load_results(tmp_path)
    # the test's own certificate: V = x' P x (the Riccati solution) decreases along the unsaturated loop, and in
    # {V <= c} with c = lim^2 / (K P^-1 K') the command stays within the limit, so the set is invariant
    d = fl.lq.design(fl.linearize(fl.PendulumParams.preset("paper")), *fl.lq.default_weights(lim))
    K, P = d.K.ravel(), d.P
    c = lim**2 / float(K @ np.linalg.solve(P, K))
    x = np.column_stack([np.zeros_like(res["phi0"]), res["phi0"], np.zeros_like(res["phi0"]), res["phi_dot0"]])
    inside = np.einsum("ij,jk,ik->i", x, P, x) <= c
    assert inside.sum() >= 5  # the set is not trivially small on this grid
    assert res["caught"][inside].all()
    assert not res["caught"].all()  # and the saturation does bite somewhere


def test_roa_shrinks_as_the_torque_limit_falls(tmp_path):
    ctrls = [{"name": "lq", "torque_limit": v} for v in (4.0, 2.0, 1.0)]
    s = _spec(controllers=ctrls, t_final=3.0)
    run_campaign(s, tmp_path, progress=False)
    res = load_results(tmp_path)
    maps = [roa_map(res, c["label"])[2] for c in s.controllers]
    area = [np.nanmean(m) for m in maps]
    assert area[0] > area[1] > area[2] > 0
    assert np.all(maps[1] <= maps[0]) and np.all(maps[2] <= maps[1])  # nested: the boundary moves inwards


@pytest.mark.parametrize(
    "change, msg",
    [
        ({"bogus": 1}, "unknown key"),
        ({"initial": {"phi": {"grid": [1.0, -1.0, 5]}}}, "grid is empty"),
        ({"initial": {"phi": {"uniform": [0.5, 0.5]}}, "samples": 3}, "empty range"),
        ({"uncertainty": {"J_arm": {"relative": -0.1}}, "samples": 3}, "spread >= 0"),
        ({"controllers": ["pid"]}, "does not exist"),
        ({"uncertainty": {"J_arm": {"relative": 0.1}}}, "samples = 0"),
        ({"plant": "moon"}, "plant must be"),
    ],
)
def test_bad_specs_are_refused_with_the_key_and_the_rule(change, msg):
    with pytest.raises(ParameterError, match=msg):
        _spec(**change)


def test_cli_bad_spec_is_one_line(tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text('controllers = ["nope"]\n')
    assert main(["campaign", str(f), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "does not exist" in err and err.count("\n") == 1


def test_wilson_interval_matches_the_formula():
    lo, hi = wilson(0, 50)
    assert lo == 0.0 and hi == pytest.approx(0.0714, abs=1e-4)


def test_first_example_spec_is_the_small_nominal_roa_map(tmp_path, capsys):
    first = sorted((ROOT / "examples" / "campaigns").glob("*.toml"))[0]
    assert main(["campaign", str(first), "--out", str(tmp_path), "--no-progress"]) == 0
    assert main(["campaign-report", str(tmp_path)]) == 0
    rates = json.loads((tmp_path / "analysis.json").read_text())["rates"]
    assert set(rates) == {"lq", "ofsmc", "ofsmc_do"} and all(0 < r["rate"] < 1 for r in rates.values())
    page = (tmp_path / "report.html").read_text()
    assert "data:image/png;base64" in page and "Wilson" in page
    for f in sorted((ROOT / "examples" / "campaigns").glob("*.toml")):  # every shipped spec is valid
        from furutalab.campaign.spec import load_spec

        assert load_spec(f).controllers


def test_worst_case_search_is_seeded_and_finds_a_breaking_plant():
    from furutalab.campaign.analysis import worst_case

    data = {"name": "w", "plant": "nominal", "t_final": 3.0, "substeps": 4, "samples": 10, "controllers": ["lq"],
            "initial": {"phi": 0.3}, "uncertainty": {"J_arm": {"relative": 0.9}, "l": {"relative": 0.9}}}  # fmt: skip
    a = worst_case(data, "lq", seed=3, maxiter=3, popsize=4)
    b = worst_case(data, "lq", seed=3, maxiter=3, popsize=4)
    assert a == b and a["cost"] > 0
    base = success_rates({"controller": np.array(["lq"]), "caught": np.array([True]), "status": np.array(["ok"])})
    assert base["lq"]["rate"] == 1.0


def test_coulomb_friction_family_costs_the_lq_catches(tmp_path):
    s = _spec(controllers=["lq"], friction={"T_c": {"values": [0.0, 0.5]}}, t_final=3.0)
    run_campaign(s, tmp_path, progress=False)
    res = load_results(tmp_path)
    assert set(np.unique(res["T_c"])) == {0.0, 0.5}
    free, dry = res["caught"][res["T_c"] == 0.0], res["caught"][res["T_c"] == 0.5]
    assert free.size == dry.size == 81 and dry.sum() < free.sum()  # dry friction the LQ does not know costs catches
    with pytest.raises(ParameterError, match="friction.T_c"):
        _spec(friction={"T_c": {"values": [-0.1]}})


def _rig_table(tmp, name, **kw):
    d = {"name": "rig", "plant": "paper-rig", "t_final": 0.6, "substeps": 5, "controllers": ["lq"],
         "initial": {"phi": {"values": [0.05, 0.1, 0.15]}, "phi_dot": {"grid": [-0.5, 0.5, 5]}}}  # fmt: skip
    d.update(kw)
    run_campaign(parse_spec(d), tmp / name, progress=False)
    res = load_results(tmp / name)
    assert np.array_equal(res["run"], np.arange(15))
    return res


def test_rig_noise_is_keyed_by_the_run_not_the_chunk_and_follows_the_seed(tmp_path):
    runs = {c: _rig_table(tmp_path, f"c{c}", chunk=c) for c in (1, 7, 64)}
    for k in runs[64]:  # every column, bit for bit, whatever the chunking
        for c in (1, 7):
            np.testing.assert_array_equal(runs[c][k], runs[64][k], err_msg=f"{k}, chunk {c}")
    other = _rig_table(tmp_path, "seeded", chunk=64, seed=12345)
    assert not np.array_equal(other["phi_peak_rad"], runs[64]["phi_peak_rad"])  # the seed reaches the noise
    assert len(set(runs[1]["seed"])) == 15  # and every run has its own
    from furutalab import Rig, Scenario, build, simulate

    rig = Rig.preset("paper-rig")  # a run replays alone from its recorded seed
    r = simulate(
        rig,
        build("lq", rig.params, rig=rig.hardware),
        Scenario(
            t_final=0.6, substeps=5, seed=int(other["seed"][7]), x0=(0, other["phi0"][7], 0, other["phi_dot0"][7])
        ),
    )
    assert np.max(np.abs(r.x[::3, 1])) == pytest.approx(other["phi_peak_rad"][7], abs=1e-9)  # every 3rd recorded
