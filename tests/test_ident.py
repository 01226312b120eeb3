"""Signal-compression identification, friction staircase and free oscillation (docs/identification.md)."""

import numpy as np
import pytest
from scipy.signal import cont2discrete, dlsim

from furutalab import ParameterError, Scenario, simulate
from furutalab import ident as idn
from furutalab.control.controllers import build
from furutalab.plant.rig import Rig


def test_tsp_is_flat_on_band_and_zero_outside():
    exc = idn.tsp(4096, 1e-3, band=(0.5, 20.0), peak=0.7, kind="lin", edge=0.0)
    f = np.fft.rfftfreq(exc.n, exc.dt)
    mag = np.abs(exc.spectrum)
    inside = (f >= 0.5) & (f <= 20.0)
    assert np.ptp(mag[inside]) < 1e-9 * mag[inside].max()  # |X| = const on the band (then scaled)
    assert np.max(mag[~inside]) < 1e-9 * mag[inside].max() and abs(np.mean(exc.u)) < 1e-12
    assert np.max(np.abs(exc.u)) == pytest.approx(0.7)
    crest = np.max(np.abs(exc.u)) / np.sqrt(np.mean(exc.u**2))
    assert crest < 2.5  # "time-stretched": energy spread over the period (an impulse would have crest ~64)
    with pytest.raises(ParameterError, match="band must satisfy"):
        idn.tsp(1024, 1e-3, band=(10.0, 600.0))


def test_compression_recovers_a_known_zoh_model_exactly():
    J, c, dt = 0.09, 0.13, 1e-3
    exc = idn.tsp(8192, dt, band=(0.5, 20.0), periods=3)  # 8.2 s periods: the J/c = 0.7 s transient dies
    u = exc.signal()
    nz, dz, _ = cont2discrete(([1.0], [J, c, 0.0]), dt, method="zoh")
    _, y = dlsim((np.trim_zeros(np.squeeze(nz), "f"), dz, dt), u)
    frf = idn.compress(u, y[:, 0], exc.n, exc.periods, dt, excited=exc.excited)
    G = idn.arm_model(J, c, frf.f, dt)
    # exact up to the start transient, e^(-8.2 c/J) ~ 1e-5, and round-off at the taper-edge bins
    np.testing.assert_allclose(frf.G, G, rtol=1e-4, atol=1e-7 * np.max(np.abs(G)))
    Je, ce, r = idn.fit_arm_frf(frf, start=(0.07, 0.1))
    assert Je.value == pytest.approx(J, rel=1e-4) and ce.value == pytest.approx(c, rel=1e-4)


@pytest.fixture(scope="module")
def ten_seeds():
    rig = Rig.preset("paper-rig")
    return rig, [idn.identify_rig(rig, seed=10 * s) for s in range(10)]


@pytest.mark.parametrize("name", ["J_arm", "c", "T_c", "c_staircase", "J_pen", "b_p"])
def test_estimates_within_2_percent_over_10_seeds(ten_seeds, name):
    _, runs = ten_seeds
    errs = [r.estimates[name].value / r.estimates[name].true - 1 for r in runs]
    assert np.max(np.abs(errs)) < 0.02, errs
    # and each 95 % interval is a real interval around its estimate
    for r in runs:
        lo, hi = r.estimates[name].ci95
        assert lo < r.estimates[name].value < hi


def test_identified_params_design_a_controller_that_balances_the_true_rig(ten_seeds):
    rig, runs = ten_seeds
    p_id = runs[0].params
    ctrl = build("ofsmc_do", p_id, rig=rig.hardware)
    r = simulate(rig, ctrl, Scenario(x0=(0, 0.37, 0, 0), t_final=8.0, substeps=5))
    assert r.status == "ok" and np.max(np.abs(r.x[r.t >= 5, 1])) < 0.05


def test_csv_round_trip_gives_the_same_estimates(tmp_path, ten_seeds):
    _, runs = ten_seeds
    rec = runs[0].recordings["tsp"]
    path = idn.write_recording(tmp_path / "log.csv", rec)
    back = idn.read_recording(path)
    assert back.meta["period_samples"] == 8192 and back.meta["delay_samples"] == 1
    J, c, _ = idn.identify_frf(back)
    assert J.value == pytest.approx(runs[0].estimates["J_arm"].value, rel=1e-6)
    assert c.value == pytest.approx(runs[0].estimates["c"].value, rel=1e-6)


def _write(tmp_path, text, name="bad.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _rows(n=40, dt=0.001, f=lambda t: (0.1 * np.sin(t), 0.01 * t, 0.0)):
    out = []
    for k in range(n):
        t = k * dt
        u, th, ph = f(t)
        out.append(f"{t},{u},{th},{ph}")
    return "\n".join(out) + "\n"


def test_bad_files(tmp_path):
    with pytest.raises(ParameterError, match=r"missing column\(s\) \['phi'\]"):
        idn.read_recording(_write(tmp_path, "t,u,theta\n" + "0,0,0\n" * 20))
    lines = _rows().splitlines()
    lines[10] = "0.002,0,0,0"
    with pytest.raises(ParameterError, match=r"line 12, column 't': time is not increasing"):
        idn.read_recording(_write(tmp_path, "t,u,theta,phi\n" + "\n".join(lines) + "\n"))
    lines = _rows().splitlines()
    lines[5] = "0.005,nan,0,0"
    with pytest.raises(ParameterError, match=r"line 7, column 'u': value is nan"):
        idn.read_recording(_write(tmp_path, "t,u,theta,phi\n" + "\n".join(lines) + "\n"))
    lines[5] = "0.005,abc,0,0"
    with pytest.raises(ParameterError, match="line 7: cannot read numbers"):
        idn.read_recording(_write(tmp_path, "t,u,theta,phi\n" + "\n".join(lines) + "\n"))
    with pytest.raises(ParameterError, match="does not exist"):
        idn.read_recording(tmp_path / "none.csv")
    with pytest.raises(ParameterError, match="lacks the excitation setting 'period_samples'"):
        idn.frf_from_recording(idn.read_recording(_write(tmp_path, "t,u,theta,phi\n" + _rows())))


def test_suspicious_units_warn(tmp_path):
    with pytest.warns(UserWarning, match="milliseconds"):
        idn.read_recording(_write(tmp_path, "t,u,theta,phi\n" + _rows(dt=1.0), "ms.csv"))
    with pytest.warns(UserWarning, match="mN m"):
        idn.read_recording(_write(tmp_path, "t,u,theta,phi\n" + _rows(f=lambda t: (500.0, 0.0, 0.0)), "mnm.csv"))
    with pytest.warns(UserWarning, match="degrees"):
        idn.read_recording(_write(tmp_path, "t,u,theta,phi\n" + _rows(f=lambda t: (0.0, 0.0, 3000 * t)), "d.csv"))


def test_cli_identify_and_excite(tmp_path, capsys):
    from furutalab.cli import main

    assert main(["identify", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "identification.png").stat().st_size > 20_000
    assert main(["identify", "--data", str(tmp_path / "ident_tsp.csv"), "--out", str(tmp_path / "d")]) == 0
    assert "J_arm" in capsys.readouterr().out
    assert main(["excite", "--out", str(tmp_path / "e.csv"), "--samples", "1024", "--periods", "3"]) == 0
    rec = idn.read_recording(tmp_path / "e.csv")
    assert rec.u.size == 3072 and rec.meta["periods"] == 3
    assert main(["identify", "--data", str(tmp_path / "missing.csv")]) == 1


def test_cli_identifies_from_all_three_recordings(tmp_path, ten_seeds):
    import json

    from furutalab.cli import main

    _, runs = ten_seeds
    paths = {k: idn.write_recording(tmp_path / f"{k}.csv", rec) for k, rec in runs[0].recordings.items()}
    assert (
        main(
            [
                "identify",
                "--data",
                str(paths["tsp"]),
                "--staircase-data",
                str(paths["staircase"]),
                "--free-data",
                str(paths["free_oscillation"]),
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    data = json.loads((tmp_path / "identification.json").read_text())
    for k in ("J_arm", "c", "T_c", "c_staircase", "J_pen", "b_p"):
        # the recordings carry everything: the same estimates as the in-memory run
        assert data[k]["estimate"] == pytest.approx(runs[0].estimates[k].value, rel=1e-4), k
