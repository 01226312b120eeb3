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
from furutalab.campaign.analysis import roa_map, wilson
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
    from furutalab.campaign.analysis import lq_level_set
    from furutalab.campaign.report import campaign_report

    P2, level = lq_level_set(s, 0, ("phi", "phi_dot"))  # the page's overlay is this set's slice
    assert level == pytest.approx(c) and np.allclose(P2, P[np.ix_([1, 3], [1, 3])])
    assert lq_level_set(_spec(), 0, ("phi", "phi_dot")) is None  # not on the nonlinear plant
    page, _ = campaign_report(tmp_path)
    assert "LQ certificate" in page.read_text()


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
        ({"uncertainty": {"J_arm": {"relative": -0.1}}, "samples": 3}, r"relative must be a spread in \[0, 1\)"),
        ({"uncertainty": {"J_arm": {"relative": 1.5}}, "samples": 3}, r"relative must be a spread in \[0, 1\)"),
        ({"t_final": "5"}, "t_final must be a finite number"),
        ({"initial": 3}, "initial must be a table"),
        ({"initial": {"phi_bnd": 0.1}}, r"initial: unknown key\(s\) \['phi_bnd'\]"),
        ({"success": {"phi_band": -1}}, "success.phi_band must be > 0"),
        ({"success": {"phi_bnd": 0.1}}, "success: unknown key"),
        ({"initial": {"phi": {"grid": [0, 1, 1]}}}, "ambiguous"),
        ({"initial": {"phi": {"grid": [0, 1, True]}}}, r"grid\[2\] \(n\) must be a whole number"),
        ({"initial": {"phi": {"grid": [0, "1", 3]}}}, r"initial.phi.grid\[1\] must be a finite number"),
        ({"t_final": True}, "t_final must be a finite number"),
        ({"seed": 1.7}, "seed must be a whole number"),
        ({"seed": "abc"}, "seed must be a whole number"),
        ({"chunk": 2.0}, "chunk must be a whole number"),
        ({"name": "../../x"}, "name must be"),
        ({"controllers": [{"name": "lq", "torque_limit": "big"}]}, r"controllers\[0\].torque_limit must be"),
        ({"controllers": [{"name": "lq", "tq": 1}]}, r"controllers\[0\]: unknown key"),
        ({"disturbances": [{"type": "tap", "impulse": {"values": ["a"]}}]}, r"impulse.values\[0\] must be"),
        ({"disturbances": [{"type": "tap", "t_start": 9.0}]}, r"disturbances\[0\].t_start must be < t_final = 2 s"),
        ({"disturbances": [{"type": "tap", "amplitude": 1.0}]}, "a tap takes no"),
        ({"friction": {"T_c": {"values": [0.1]}, "T_s": 1}}, "friction: unknown key"),
        ({"uncertainty": {"J_arm": 0.1}}, "uncertainty.J_arm must be"),
        ({"uncertainty": {"mass": {"relative": 0.1}}}, "uncertainty: unknown key"),
        ({"t_final": 2.0005}, "whole number of samples"),
        ({"controllers": ["pid"]}, "does not exist"),
        ({"uncertainty": {"J_arm": {"relative": 0.1}}}, "samples = 0"),
        ({"plant": "moon"}, "plant must be"),
    ],
)
def test_bad_specs_are_refused_with_the_key_and_the_rule(change, msg):
    with pytest.raises(ParameterError, match=msg) as e:
        _spec(**change)
    assert "\n" not in str(e.value)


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
    assert "data:image/png;base64" in page and "no interval is given" in page  # a grid: exact rates
    for f in sorted((ROOT / "examples" / "campaigns").glob("*.toml")):  # every shipped spec is valid
        from furutalab.campaign.spec import load_spec

        assert load_spec(f).controllers


def _wc_data(**kw):
    d = {"name": "w", "plant": "nominal", "t_final": 2.0, "substeps": 4, "samples": 10, "controllers": ["lq"],
         "initial": {"phi": {"uniform": [0.1, 0.3]}},
         "uncertainty": {"J_arm": {"relative": 0.5}, "l": {"relative": 0.5}}}  # fmt: skip
    d.update(kw)
    return d


def test_worst_case_is_seeded_key_order_free_and_continuous():
    from furutalab.campaign.analysis import worst_case

    a = worst_case(_wc_data(), 0, maxiter=3, popsize=4)
    swapped = _wc_data(uncertainty={"l": {"relative": 0.5}, "J_arm": {"relative": 0.5}})
    assert worst_case(swapped, "lq", maxiter=3, popsize=4) == a  # reproducible, and the key order does not matter
    assert [d["name"] for d in a["dimensions"]] == ["d_J_arm", "d_l", "phi0"]  # parameters and the start range
    assert a["cost"] > a["nominal_cost"] and a["cost"] not in (1.0, 2.0)  # continuous, not a fall flag
    assert 0.1 <= a["start"]["phi"] <= 0.3 and set(a["errors"]) <= {"J_arm", "l"}


def test_worst_case_searches_the_campaigns_own_problem():
    from furutalab.campaign.analysis import worst_case

    taps = [{"type": "tap", "t_start": 0.5, "impulse": {"values": [0.0, 0.01]}}]
    nominal = worst_case(_wc_data(disturbances=taps), 0, maxiter=2, popsize=4)
    assert nominal["group"] == [0.01]  # every disturbance group is tried, and the harder tap is the worse
    rig = worst_case(_wc_data(plant="paper-rig", substeps=5, disturbances=taps), 0, maxiter=2, popsize=4)
    assert rig["cost"] != nominal["cost"] and rig["nominal_cost"] != nominal["nominal_cost"]  # the rig's problem


def test_clopper_pearson_bound_is_the_exact_binomial_tail():
    from scipy.stats import binom

    from furutalab.campaign.analysis import clopper_pearson_lower

    for k, n in ((300, 300), (297, 300), (40, 50), (1, 10)):
        lo = clopper_pearson_lower(k, n)
        assert binom.sf(k - 1, n, lo) == pytest.approx(0.05, rel=1e-6)  # P(>= k successes | p = lo) = 5 %
    assert clopper_pearson_lower(300, 300) >= 0.99 > clopper_pearson_lower(299, 300)


def test_radius_tells_controller_entries_apart_and_works_on_the_linear_plant():
    from furutalab.campaign.analysis import uncertainty_radius

    d = _wc_data(controllers=["lq", {"name": "lq", "torque_limit": 1.0}], t_final=3.0)
    free = uncertainty_radius(d, 0, samples=40, tol=0.1, target=0.9)
    tight = uncertainty_radius(d, "lq@1", samples=40, tol=0.1, target=0.9)
    assert free["entry"] != tight["entry"] and free["parameters"] == ["J_arm", "l"]
    assert free["radius"] > tight["radius"]  # the torque limit costs robustness; the two entries are not mixed
    assert free["at"]["k"] == 40 and "Clopper-Pearson" in free["statement"]
    if not free["capped"]:  # just above the radius the bound fails
        assert free["above"]["lower"] < 0.9 and free["above"]["r"] - free["radius"] <= 0.1
    lin = uncertainty_radius({"name": "l", "plant": "linear", "t_final": 3.0, "controllers": ["lq"],
                              "initial": {"phi": 0.2}}, 0, samples=30, tol=0.2, target=0.9)  # fmt: skip
    assert 0.0 <= lin["radius"] <= 0.9 and "b_p" not in lin["parameters"]
    with pytest.raises(ParameterError, match="samples must be >= 299 to show success >= 0.99"):
        uncertainty_radius(d, 0, samples=200)


def test_coulomb_friction_family_costs_the_lq_catches(tmp_path):
    s = _spec(controllers=["lq"], friction={"T_c": {"values": [0.0, 0.5]}}, t_final=3.0)
    run_campaign(s, tmp_path, progress=False)
    res = load_results(tmp_path)
    assert set(np.unique(res["T_c"])) == {0.0, 0.5}
    free, dry = res["caught"][res["T_c"] == 0.0], res["caught"][res["T_c"] == 0.5]
    assert free.size == dry.size == 81 and dry.sum() < free.sum()  # dry friction the LQ does not know costs catches
    _, _, rate, runs = roa_map(res, "lq")  # a cell holds both friction values: its rate, not the last run
    assert runs.min() == runs.max() == 2 and set(np.unique(rate)) <= {0.0, 0.5, 1.0}
    assert np.sum(rate * runs) / runs.sum() == pytest.approx(res["caught"].mean())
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


def _full(tmp, name, data):
    run_campaign(parse_spec(data), tmp / name, progress=False)
    return tmp / name


def test_specs_differing_in_key_order_are_one_campaign_and_resume_into_each_other(tmp_path):
    from furutalab.campaign.store import fingerprint

    a = {"name": "a", "t_final": 1.0, "chunk": 5, "samples": 4, "controllers": ["lq", "ofsmc"],
         "initial": {"phi": {"grid": [-0.3, 0.3, 5]}, "phi_dot": {"uniform": [-1.0, 1.0]}},
         "uncertainty": {"J_arm": {"relative": 0.2}, "l": {"relative": 0.2}},
         "disturbances": [{"type": "tap", "t_start": 0.5, "impulse": 0.003}]}  # fmt: skip
    b = {"disturbances": [{"impulse": 0.003, "t_start": 0.5, "type": "tap"}],
         "controllers": ["lq", "ofsmc"], "uncertainty": {"l": {"relative": 0.2}, "J_arm": {"relative": 0.2}},
         "initial": {"phi_dot": {"uniform": [-1.0, 1.0]}, "phi": {"grid": [-0.3, 0.3, 5]}}, "samples": 4,
         "chunk": 5, "t_final": 1, "name": "b"}  # fmt: skip
    sa, sb = parse_spec(a), parse_spec(b)
    ea, eb = expand(sa), expand(sb)
    np.testing.assert_array_equal(ea.errors, eb.errors)
    np.testing.assert_array_equal(ea.x0, eb.x0)
    assert fingerprint(sa, ea) == fingerprint(sb, eb)
    whole = _full(tmp_path, "whole", a)
    part = _full(tmp_path, "part", b)
    for f in sorted((part / CHUNK_DIR).glob("chunk-0000[2-4].*")):
        f.unlink()
    assert run_campaign(sa, part, resume=True, progress=False)["ran"] == 3  # b's directory finished by a
    assert _bytes(part) == _bytes(whole)


def test_foreign_other_version_and_truncated_chunks_never_mix(tmp_path):
    base = {"name": "f", "t_final": 1.0, "chunk": 9, "controllers": ["lq"],
            "initial": {"phi": {"grid": [-0.3, 0.3, 6]}, "phi_dot": {"grid": [-1.0, 1.0, 6]}}}  # fmt: skip
    d = _full(tmp_path, "d", base)
    ref = _bytes(d)
    other = parse_spec({**base, "t_final": 1.5})
    with pytest.raises(ParameterError, match="holds another campaign"):
        run_campaign(other, d, resume=True, progress=False)
    (d / "campaign.json").rename(tmp_path / "kept.json")  # chunks without campaign.json: not taken as done
    with pytest.raises(ParameterError, match="no campaign.json"):
        run_campaign(parse_spec(base), d, resume=True, progress=False)
    (tmp_path / "kept.json").rename(d / "campaign.json")
    man = d / CHUNK_DIR / "chunk-00001.json"
    m = json.loads(man.read_text())
    man.write_text(json.dumps({**m, "version": "0.0.1"}))
    with pytest.raises(ParameterError, match="written by furutalab '0.0.1'"):
        run_campaign(parse_spec(base), d, resume=True, progress=False)
    man.write_text(json.dumps({**m, "fingerprint": "0" * 24}))  # a chunk of another campaign slipped in
    with pytest.raises(ParameterError, match="belongs to another campaign"):
        run_campaign(parse_spec(base), d, resume=True, progress=False)
    man.write_text(json.dumps(m))
    p = d / CHUNK_DIR / "chunk-00002.parquet"
    p.write_bytes(p.read_bytes()[:100])  # truncated: recomputed, not counted as done
    (d / CHUNK_DIR / "chunk-00003.json").unlink()  # killed between the chunk and its manifest: recomputed
    assert run_campaign(parse_spec(base), d, resume=True, progress=False)["ran"] == 2
    assert _bytes(d) == ref


def test_campaign_json_comes_after_validation_and_a_failed_spec_does_not_block(tmp_path, capsys):
    good = {"name": "g", "t_final": 1.0, "chunk": 50, "controllers": ["lq"], "initial": {"phi": 0.1}}
    with pytest.raises(ParameterError, match="--dask must be"):
        run_campaign(parse_spec(good), tmp_path / "x", dask="tcp://", progress=False)
    assert not (tmp_path / "x").exists()  # nothing written before the executor is up
    out = tmp_path / "y"
    out.mkdir()
    (out / "campaign.json").write_text("{not json")  # a corrupt leftover, without chunks: replaced
    run_campaign(parse_spec(good), out, progress=False)
    assert json.loads((out / "campaign.json").read_text())["runs"] == 1
    f = tmp_path / "bad.toml"
    f.write_text('name = "g"\nseed = "abc"\ncontrollers = ["lq"]\n')
    assert main(["campaign", str(f), "--out", str(tmp_path / "z")]) == 1
    err = capsys.readouterr().err
    assert "seed must be a whole number" in err and err.count("\n") == 1
    (out / "campaign.json").write_text("{not json")  # corrupt, with chunks: refused in one line
    assert main(["campaign-report", str(out)]) == 1
    err = capsys.readouterr().err
    assert "not valid JSON" in err and err.count("\n") == 1


def test_report_on_an_incomplete_campaign_says_so(tmp_path, capsys):
    grid = {"phi": {"grid": [-0.3, 0.3, 10]}, "phi_dot": {"grid": [-1, 1, 2]}}
    d = _full(tmp_path, "i", {"name": "i", "t_final": 1.0, "chunk": 5, "controllers": ["lq"], "initial": grid})
    for f in sorted((d / CHUNK_DIR).glob("chunk-0000[01].parquet")):
        f.unlink()
    assert main(["campaign-report", str(d)]) == 0
    cap = capsys.readouterr()
    assert "warning: incomplete campaign: 2 of 4 chunks (10 of 20 runs) done" in cap.err
    assert "caught" in cap.out and "(exact over the grid)" in cap.out
    data = json.loads((d / "analysis.json").read_text())
    assert data["complete"] is False and data["rates"]["lq"]["runs"] == 10
    assert 'id="incomplete"' in (d / "report.html").read_text()
    assert main(["campaign-report", str(_full(tmp_path, "whole", json.loads((d / "spec.json").read_text())))]) == 0
    assert "incomplete" not in capsys.readouterr().err


def test_a_trillion_run_spec_is_refused_with_the_figure_before_expanding():
    with pytest.raises(ParameterError, match=r"1e\+12 runs \(1 controllers x 1 groups x 1,000,000,000,000 starts"):
        _spec(controllers=["lq"], initial={"phi": {"grid": [-1, 1, 10**6]}, "phi_dot": {"grid": [-1, 1, 10**6]}})
    with pytest.raises(ParameterError, match=r"GB to expand"):
        _spec(samples=10**12, uncertainty={"J_arm": {"relative": 0.1}})


@pytest.mark.slow
def test_dask_run_with_a_worker_killed_equals_the_local_run(tmp_path, capsys):
    distributed = pytest.importorskip("dask.distributed")
    import os
    import threading

    s = _spec(plant="paper-rig", substeps=5, t_final=3.0, chunk=16, controllers=["lq"],
              initial={"phi": {"grid": [-0.3, 0.3, 16]}, "phi_dot": {"grid": [-1.0, 1.0, 16]}})  # fmt: skip
    run_campaign(s, tmp_path / "local", progress=False)
    kw = {"n_workers": 2, "threads_per_worker": 1, "processes": True, "host": "127.0.0.1", "dashboard_address": None}
    with distributed.LocalCluster(**kw) as cluster, distributed.Client(cluster) as client:
        errors: list[BaseException] = []

        def go():
            try:
                run_campaign(s, tmp_path / "dask", dask=cluster.scheduler_address, progress=False)
            except BaseException as exc:  # noqa: BLE001 - handed to the test thread
                errors.append(exc)

        t = threading.Thread(target=go)
        t.start()
        cdir = tmp_path / "dask" / CHUNK_DIR
        deadline = time.time() + 300
        while time.time() < deadline and len(list(cdir.glob("*.json"))) < 2 and t.is_alive():
            time.sleep(0.02)
        pids = client.run(os.getpid)
        at_kill = len(list(cdir.glob("*.json")))
        os.kill(next(iter(pids.values())), signal.SIGKILL)  # a worker dies mid-run; its nanny restarts it
        t.join(600)
        assert not errors and not t.is_alive()
    assert 2 <= at_kill < 16 == len(list(cdir.glob("*.json")))  # killed halfway, finished all the same
    a, b = _bytes(tmp_path / "local"), _bytes(tmp_path / "dask")
    assert a and a == b
    assert "dashboard" in capsys.readouterr().err


def test_maps_are_drawn_over_the_states_the_grid_spans():
    from furutalab.campaign.report import map_axes

    g = {"grid": [-0.2, 0.2, 3]}
    assert map_axes(_spec(initial={"theta": g, "phi": g, "phi_dot": g})) == ("phi", "phi_dot")
    assert map_axes(_spec(initial={"theta": g, "theta_dot": g, "phi": 0.1})) == ("theta", "theta_dot")
    assert map_axes(_spec(initial={"phi": g, "phi_dot": {"values": [1.0, 1.0]}})) is None  # one value: no axis


def test_dask_without_workers_times_out_with_one_line_and_writes_nothing(tmp_path, monkeypatch):
    distributed = pytest.importorskip("dask.distributed")
    from furutalab import SimulationError
    from furutalab.campaign import run as run_mod

    monkeypatch.setattr(run_mod, "WORKER_TIMEOUT_S", 2.0)
    cl = distributed.LocalCluster(n_workers=0, processes=True, host="127.0.0.1", dashboard_address=None)
    with cl, pytest.raises(SimulationError, match="no worker joined the scheduler within 2 s") as e:
        run_campaign(_spec(), tmp_path / "o", dask=cl.scheduler_address, progress=False)
    assert "\n" not in str(e.value) and not (tmp_path / "o").exists()
