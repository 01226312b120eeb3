import json

import numpy as np
import pytest

from furutalab import SimResult
from furutalab.cli import main


def test_info_json(capsys):
    assert main(["info", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["controllable"] is True
    assert data["B"][2] > 0  # corrected sign of B(3)
    assert max(z[0] for z in data["open_loop_poles"]) > 6.6


def test_info_text(capsys):
    assert main(["info"]) == 0
    assert "open-loop poles" in capsys.readouterr().out


def test_simulate_writes_outputs(tmp_path, capsys):
    out, png, met = tmp_path / "r.npz", tmp_path / "r.png", tmp_path / "m.csv"
    rc = main(
        [
            "simulate",
            "--controller",
            "lq",
            "--phi0",
            "0.37",
            "--t-final",
            "3",
            "--out",
            str(out),
            "--plot",
            str(png),
            "--metrics",
            str(met),
        ]
    )
    assert rc == 0
    r = SimResult.load(out)
    assert r.x[0, 1] == 0.37 and r.t[-1] == 3.0
    assert png.stat().st_size > 10_000
    header, row = met.read_text().splitlines()
    assert header.startswith("controller,") and row.startswith("lq,")


def test_scenario_file_and_override(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("phi0 = 0.2\nt_final = 2.0\n")
    out = tmp_path / "r.npz"
    assert main(["simulate", "--scenario", str(f), "--t-final", "1", "--out", str(out)]) == 0
    r = SimResult.load(out)
    assert r.t[-1] == 1.0 and np.isclose(r.x[0, 1], 0.2)


def test_usage_error_exit_2(capsys):
    assert main(["simulate", "--controller", "nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "invalid choice" in err[0]
    assert main([]) == 2


def test_runtime_error_exit_1_and_debug(capsys, tmp_path):
    assert main(["simulate", "--dt", "0.0015", "--t-final", "1"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["furutalab: error: Scenario.t_final must be an integer multiple of dt = 0.0015, got 1.0"]
    assert main(["--debug", "simulate", "--dt", "0.0015", "--t-final", "1"]) == 1
    assert "Traceback" in capsys.readouterr().err
    assert main(["simulate", "--scenario", str(tmp_path / "none.toml")]) == 1


def test_experiment_fig07(tmp_path, capsys):
    assert main(["experiment", "fig07_initial", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "Fig. 7" in out and "ofsmc" in out
    assert (tmp_path / "fig07_initial.png").stat().st_size > 10_000
    rows = (tmp_path / "fig07_initial_metrics.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in rows] == ["controller", "lq", "ofsmc", "ofsmc_do"]
    assert SimResult.load(tmp_path / "fig07_initial_ofsmc.npz").sensor == "encoders"
    assert main(["experiment", "fig07_initial", "--controllers", "lq,bogus", "--out", str(tmp_path)]) == 1


def test_simulate_ofsmc(capsys):
    assert main(["simulate", "--controller", "ofsmc", "--t-final", "2"]) == 0
    assert "ofsmc: status ok" in capsys.readouterr().out


def test_experiment_fig08_and_friction(tmp_path, capsys):
    assert main(["experiment", "fig08_taps", "--out", str(tmp_path)]) == 0
    rows = (tmp_path / "fig08_taps_metrics.csv").read_text().splitlines()
    header = rows[0].split(",")
    lq = dict(zip(header, rows[1].split(","), strict=True))
    assert lq["controller"] == "lq"
    assert float(lq["tap1_phi_peak_rad_mean"]) == pytest.approx(0.05, rel=0.01)  # the calibration's definition
    assert main(["experiment", "friction", "--out", str(tmp_path), "--controllers", "ofsmc,ofsmc_do"]) == 0


def test_dob_analysis_command(tmp_path, capsys):
    assert main(["dob-analysis", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "peak |Q| = 2.265" in out
    data = json.loads((tmp_path / "dob_margins.json").read_text())
    assert set(data) == {"lq", "lq_do", "ofsmc", "ofsmc_do"}
    assert all(v["spectral_radius"] < 1 for v in data.values())
    assert (tmp_path / "dob_analysis.png").stat().st_size > 20_000


def test_rig_experiment_with_seeds(tmp_path, capsys):
    assert main(["experiment", "fig10_rig_initial", "--seeds", "2", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "[2 seeds: mean ± std]" in out
    header = (tmp_path / "fig10_rig_initial_metrics.csv").read_text().splitlines()[0]
    assert "theta_p2p_rad_mean,theta_p2p_rad_std" in header and "fell_rate_mean" in header


def test_swingup_experiment_and_animation(tmp_path, capsys):
    assert main(["experiment", "fig09_swingup", "--controllers", "ofsmc_do", "--out", str(tmp_path)]) == 0
    assert "catch_time_s" in capsys.readouterr().out
    npz = tmp_path / "fig09_swingup_ofsmc_do.npz"
    assert main(["animate", str(npz), "--out", str(tmp_path / "s.gif"), "--fps", "5"]) == 0
    assert (tmp_path / "s.gif").stat().st_size > 10_000


def test_info_of_a_rig_preset(capsys):
    assert main(["info", "--preset", "qube-servo-2", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["params"]["m"] == 0.024 and data["controllable"] is True
