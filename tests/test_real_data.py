"""Real QUBE-Servo 3 recordings: loading, the fits, the identified preset, twin validation, bad files."""

import json
from pathlib import Path

import numpy as np
import pytest

from furutalab import ParameterError, Rig
from furutalab.cli import main
from furutalab.data import QUBE_SERVO_3_FILES, qube_servo_3
from furutalab.ident.quarc import read_quarc
from furutalab.ident.qube import KINDS, identify_qube
from furutalab.ident.realfits import fit_cable, fit_motor, fit_pendulum, free_oscillation_recording, motor_lag
from furutalab.ident.replay import COUNT, release, replay, simulate_kind
from furutalab.ident.splits import EXACT
from furutalab.plant.friction import ArmFriction
from furutalab.plant.identified import provenance
from furutalab.plant.quanser import lqr_gain, quanser_model, voltage_model
from furutalab.plant.rig import apply_values
from furutalab.plant.rig_effects import Cable


# ------------------------------------------------------------------------------------ loading
def test_shipped_recordings_load_in_si_units():
    f = read_quarc(qube_servo_3("free-oscillation"), "free-oscillation")
    assert round(1 / f.dt) == 250 and np.max(np.abs(f.data["alpha"])) < 0.11  # +-6 deg, read as rad
    c = read_quarc(qube_servo_3("cable-return"), "cable-return")
    assert round(1 / c.dt) == 500 and c.data["theta"].max() == pytest.approx(1.57693)
    p = read_quarc(qube_servo_3("voltage-pulse"), "voltage-pulse")
    assert set(p.data) == {"Vm", "Im", "theta_dot", "theta"} and p.data["Vm"].max() == 7.0


def test_licence_and_attribution_ship_with_the_data():
    d = qube_servo_3("cable-return").parent
    assert "MIT License" in (d / "LICENSE").read_text()
    assert "157ae278a615efa94c0902f9ffc356b8eba3b996" in (d / "README.md").read_text()
    assert set(QUBE_SERVO_3_FILES) == set(KINDS)


def _write(tmp_path, name, rows, header='"Time","data"'):
    p = tmp_path / name
    p.write_text(header + "\n" + "\n".join(",".join(f"{v:.6g}" for v in r) for r in rows) + "\n")
    return p


def test_header_only_is_refused(tmp_path):
    p = tmp_path / "h.csv"
    p.write_text('"Time","data"\n')
    with pytest.raises(ParameterError, match="header only"):
        read_quarc(p, "cable-return")


def test_mixed_rates_are_refused(tmp_path):
    t = np.concatenate([np.arange(0, 1, 0.004), 1 + np.arange(0, 1, 0.002)])
    p = _write(tmp_path, "m.csv", np.column_stack([t, np.zeros_like(t)]))
    with pytest.raises(ParameterError, match="mixed rates"):
        read_quarc(p, "free-oscillation")


def test_degrees_where_radians_are_stated(tmp_path):
    rec = read_quarc(qube_servo_3("cable-return"), "cable-return")
    p = _write(tmp_path, "deg.csv", np.column_stack([rec.t, np.rad2deg(rec.data["theta"])]))
    with pytest.raises(ParameterError, match="steps of one encoder count in deg"):
        read_quarc(p, "cable-return", unit="rad")
    back = read_quarc(p, "cable-return")  # unit from the steps
    np.testing.assert_allclose(back.data["theta"], rec.data["theta"], atol=1e-5)


def test_too_short_for_one_period(tmp_path):
    rec = read_quarc(qube_servo_3("free-oscillation"), "free-oscillation")
    w = release(rec)
    n = w.i0 + 60  # 0.24 s after the release: less than one period (0.57 s)
    p = _write(tmp_path, "s.csv", np.column_stack([rec.t[:n], np.rad2deg(rec.data["alpha"][:n])]))
    with pytest.raises(ParameterError, match="at least two periods|no free oscillation"):
        fit_pendulum(read_quarc(p, "free-oscillation"), Rig.preset("qube-servo-3"))


def test_release_never_found(tmp_path):
    rec = read_quarc(qube_servo_3("cable-return"), "cable-return")
    n = int(np.searchsorted(rec.t, 6.0))  # held until 6.26 s: cut before the release
    p = _write(tmp_path, "r.csv", np.column_stack([rec.t[:n], rec.data["theta"][:n]]))
    with pytest.raises(ParameterError, match="no release found"):
        release(read_quarc(p, "cable-return"))


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["identify", "--quarc", "bogus=x.csv"], "--quarc must be KIND=PATH"),
        (["identify", "--quarc", "cable-return=/nonexistent.csv"], "no such file"),
        (["validate", "--data", "/nonexistent.csv", "--kind", "cable-return"], "no such file"),
    ],
)
def test_cli_refuses_bad_real_data_arguments(argv, msg, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert msg in err and err.count("\n") == 1


# ------------------------------------------------------------------------------------ fits on real data
def test_motor_lag_is_one_sample_on_the_shipped_pulse():
    rec = read_quarc(qube_servo_3("voltage-pulse"), "voltage-pulse")
    lag, rms = motor_lag(rec)
    assert lag == 1 and rms[1] < rms[0] / 5  # aligned, the electrical residual drops about tenfold
    est, unaligned = fit_motor(rec), fit_motor(rec, lag=0)
    # the current's residual, which fit_motor regresses on the voltage and the rate, drops tenfold there too
    assert est["R_m"].residual_rms < unaligned["R_m"].residual_rms / 5
    # the misaligned fit's R_m lies outside the aligned fit's interval: the lag biased it
    assert not est["R_m"].ci95[0] <= unaligned["R_m"].value <= est["R_m"].ci95[1]


def test_motor_fit_recovers_a_known_lagged_motor():
    # synthetic pulse: I(k) answers V(k-2), R = 7.2 Ohm, k_m = 0.05, correlated measurement noise
    from furutalab.ident.quarc import QuarcRecording

    rng = np.random.default_rng(3)
    n, dt = 1500, 0.002
    V = np.where((np.arange(n) // 200) % 2 == 0, 6.0, -3.0) + 0.3 * rng.standard_normal(n)
    theta = np.cumsum(np.convolve(rng.standard_normal(n), np.ones(20) / 4, "same") * 10) * dt  # the arm angle
    w = np.gradient(theta, dt)  # its rate, which the back-EMF answers
    Vd = np.concatenate([[0.0, 0.0], V[:-2]])
    noise = np.convolve(rng.standard_normal(n), np.ones(5) / 5, "same") * 0.004
    I = (Vd - 0.05 * w) / 7.2 + noise
    rec = QuarcRecording("voltage-pulse", "sim", np.arange(n) * dt, {"Vm": V, "Im": I, "theta_dot": w, "theta": theta})
    assert motor_lag(rec)[0] == 2
    est = fit_motor(rec)
    for name, true in (("R_m", 7.2), ("k_m", 0.05)):
        lo, hi = est[name].ci95
        assert 0 < lo <= true <= hi, (name, est[name])


def test_free_oscillation_model_is_chosen_by_held_out_fit():
    f = fit_pendulum(read_quarc(qube_servo_3("free-oscillation"), "free-oscillation"), Rig.preset("qube-servo-3"))
    # fitted to the first half, scored on the second: the viscous bearing predicts best (the BIC preferred
    # viscous + dry, which fits the first half better and predicts worse)
    assert set(f.scores) == {"viscous", "coulomb", "both"}
    assert f.model.startswith(max(f.scores, key=f.scores.__getitem__))
    v = f.validation["free-oscillation"]
    assert v["fit_held_out"] == pytest.approx(max(f.scores.values()))
    assert v["fit_in_sample"] > 90 and v["fit_held_out"] > 70
    assert v["ljung_box"]["p"] < 0.05  # the residuals are not white: model error, reported, not hidden
    # the pendulum's inertia about its pivot, G = J_pen + m l^2, within 10 % of a uniform 24 g, 129 mm rod
    p = Rig.preset("qube-servo-3").params
    assert f.derived["G"].value == pytest.approx(p.m * 0.129**2 / 3, rel=0.1)


def test_recordings_are_fitted_for_what_they_identify():
    # the cable return sees ratios to the total arm inertia E: the same recording fitted on rigs of different
    # E gives the same ratios, and the stiffness scales with E
    base = Rig.preset("qube-servo-3")
    heavy = Rig(base.params.replace(J_arm=3 * base.params.J_arm), base.hardware)
    rec = read_quarc(qube_servo_3("cable-return"), "cable-return")
    a, b = fit_cable(rec, base, friction="viscous"), fit_cable(rec, heavy, friction="viscous")
    assert set(a.identified()) == {"k/E", "theta_rest", "c/E"}
    assert a.identified()["k/E"].value == pytest.approx(b.identified()["k/E"].value, rel=0.05)
    assert a.values()["k_cable"] / b.values()["k_cable"] == pytest.approx(base.params.E / heavy.params.E, rel=0.05)


def test_pendulum_interval_coverage_on_the_simulated_rig():
    # 200 seeds of the paper rig (encoders, noise): each 95 % interval covers the truth in 90-99.5 % of them
    from furutalab.ident.experiments import run_free_oscillation

    rig = Rig.preset("paper-rig")
    p = rig.params
    hits = {"J_pen": 0, "b_p": 0}
    n = 200
    for s in range(n):
        d0 = 0.05 + 0.1 * np.random.default_rng(s).random()
        rec = run_free_oscillation(rig, delta0=d0, t_final=6.0, seed=1000 + s)
        rf = free_oscillation_recording(rec.t, rec.phi - np.pi)
        est = fit_pendulum(rf, rig, friction="viscous", tolerance=EXACT, validate=False).estimates()
        for k, tv in (("J_pen", p.J_pen), ("b_p", p.b_p)):
            hits[k] += est[k].ci95[0] <= tv <= est[k].ci95[1]
    for k, h in hits.items():
        assert 0.90 <= h / n <= 0.995, (k, h / n)


@pytest.fixture(scope="module")
def shipped():
    return identify_qube({k: qube_servo_3(k) for k in KINDS}, Rig.preset("qube-servo-3"))


def test_every_interval_lies_inside_its_physical_bounds(shipped):
    n = 0
    for f in shipped.fits.values():
        for part in f.parts.values():
            est = part.estimates()
            for name, (lo, hi) in zip(part.names, part.physical, strict=True):
                a, b = est[name].ci95
                assert lo <= a <= est[name].value <= b <= hi, (name, est[name], (lo, hi))
                n += 1
        for e in (*f.extra.values(), *f.derived.values()):  # motor constants and splits: positive quantities
            assert 0 < e.ci95[0] <= e.value <= e.ci95[1], e
            n += 1
    assert n >= 15
    restitution = shipped.fits["arm"].parts["end-stop contact"].estimates()["restitution"].ci95
    assert restitution[0] >= 0 and restitution[1] <= 1


def test_cable_return_and_pulse_are_checked_against_each_other(shipped):
    arm = shipped.fits["arm"]
    c = arm.checks["cable return vs pulse"]
    assert c["names"] == ["k/E", *[n for n in ("c/E", "c_arm/E", "T_arm/E") if n in c["names"]]]
    from scipy.stats import chi2, norm

    assert c["p"] == pytest.approx(chi2.sf(c["chi2"], c["dof"]))
    assert c["sigmas"] == pytest.approx(norm.isf(c["p"] / 2), rel=1e-6)
    assert c["pass"] == (c["p"] > 0.05)
    # on the shipped recordings the two disagree: model-structure error, reported as a failed check
    assert not c["pass"] and c["sigmas"] > 3
    assert set(arm.checks["cross-recording fit %"]) == {"cable return -> pulse flight", "pulse flight -> cable return"}
    for kind in KINDS:  # every recording validated in and out of sample
        v = arm.validation.get(kind) or shipped.fits["free-oscillation"].validation[kind]
        assert {"fit_in_sample", "fit_held_out", "ljung_box"} <= set(v)
    assert "input_xcorr" in arm.validation["voltage-pulse"]


def test_identified_preset_is_what_the_recordings_give_and_replays_better(shipped):
    base = Rig.preset("qube-servo-3")
    ident = shipped
    shipped = json.loads((qube_servo_3("cable-return").parent / "identified.json").read_text())
    for k, v in shipped["values"].items():
        assert ident.values[k] == pytest.approx(v, rel=1e-6, abs=1e-12), k
    assert provenance("qube-servo-3-identified") == ident.provenance
    rig = Rig.preset("qube-servo-3-identified")
    for kind in KINDS:
        rec = read_quarc(qube_servo_3(kind), kind)
        a, b = replay(rec, base), replay(rec, rig)
        ch = "alpha" if kind == "free-oscillation" else "theta"
        assert b.fit[ch] > a.fit[ch] + 20 and b.rmse[ch] < a.rmse[ch]
    assert replay(read_quarc(qube_servo_3("free-oscillation"), "free-oscillation"), rig).fit["alpha"] > 80
    assert replay(read_quarc(qube_servo_3("cable-return"), "cable-return"), rig).fit["theta"] > 85


def test_validate_command(tmp_path, capsys):
    out = tmp_path / "v.png"
    argv = ["validate", "--data", str(qube_servo_3("cable-return")), "--kind", "cable-return", "--plot", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "qube-servo-3-identified" in text and "fit" in text and out.stat().st_size > 1000


# ------------------------------------------------------------------------------------ known truth
def _quantise(a):
    return np.round(a / COUNT) * COUNT


def test_simulated_rig_with_real_effects_is_identified_back():
    truth = Rig.preset("qube-servo-3-identified")
    # free oscillation with viscous and dry bearing friction
    p = truth.params.replace(b_p=8e-6)
    rig = apply_values(truth, {"b_p": 8e-6, "T_pen": 4e-6})
    r = simulate_kind("free-oscillation", rig, 25.0, 0.004, (0.0, np.pi + 0.09, 0.0, 0.0))
    rec = free_oscillation_recording(r.t, _quantise(r.x[:, 1] - np.pi))
    f = fit_pendulum(rec, Rig.preset("qube-servo-3"), friction="both", tolerance=EXACT, validate=False)
    est = f.estimates()
    for name, true in (("J_pen", p.J_pen), ("b_p", 8e-6), ("T_pen", 4e-6)):
        assert est[name].ci95[0] <= true <= est[name].ci95[1], (name, est[name], true)
    # cable return with the cable and the saturating arm friction
    hw = truth.hardware.replace(cable=Cable(0.003, 0.05), friction=ArmFriction("tanh", T_c=0.002, v_eps=0.3))
    rig = Rig(truth.params.replace(c=0.0), hw)
    r = simulate_kind("cable-return", rig, 6.0, 0.002, (1.5, np.pi, 0.0, 0.0))
    t = np.concatenate([np.arange(0, 1, 0.002), 1.0 + r.t])
    th = _quantise(np.concatenate([np.full(500, 1.5), r.x[:, 0]]))
    from furutalab.ident.quarc import QuarcRecording

    f = fit_cable(QuarcRecording("cable-return", "sim", t, {"theta": th}), rig, friction="tanh", validate=False)
    est = f.estimates()
    fr, E = hw.friction, rig.params.E
    # noise-free and quantised, the residual is the encoder's rounding: the ratios come back within a few per
    # cent (the block bootstrap's interval, built for random residuals, is narrower than that here: k/E is
    # 1.3 % high, v_arm 4 %)
    for name, true, rel in (("k/E", 0.003 / E, 0.02), ("c_arm/E", fr.T_c / fr.v_eps / E, 0.05), ("v_arm", 0.3, 0.06)):
        assert est[name].value == pytest.approx(true, rel=rel), (name, est[name], true)
    # the creeping arm sits between two counts for seconds: its rest angle is known to within half a count
    lo, hi = est["theta_rest"].ci95
    assert lo - COUNT / 2 <= 0.05 <= hi + COUNT / 2


# ------------------------------------------------------------------------------------ vendor model
def test_vendor_model_gives_the_published_gain():
    A, B = quanser_model(8.4, 0.042, 0.095, 0.085, 0.024, 0.129, 1e-3, 5e-5)
    np.testing.assert_allclose(lqr_gain(A, B), [-1.0, 35.3, -1.50, 3.12], atol=0.01)


def test_furutalab_model_equals_the_vendors_with_its_parameters():
    # the same physics: with the vendor's inertia convention and damping, A and B agree to rounding
    r = Rig.preset("qube-servo-2")
    p = r.params.replace(J_arm=0.095 * 0.085**2 / 12, J_pen=0.024 * 0.129**2 / 12, c=1e-3, b_p=5e-5)
    A, B = voltage_model(Rig(p, r.hardware))
    Aq, Bq = quanser_model(8.4, 0.042, 0.095, 0.085, 0.024, 0.129, 1e-3, 5e-5)
    np.testing.assert_allclose(A, Aq, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(B, Bq, rtol=1e-12)


def test_qube2_preset_gain_differs_from_the_vendors_only_by_the_rotor_and_hub():
    K = lqr_gain(*voltage_model(Rig.preset("qube-servo-2")))
    Kq = lqr_gain(*quanser_model(8.4, 0.042, 0.095, 0.085, 0.024, 0.129, 1e-3, 5e-5))
    np.testing.assert_allclose(K, Kq, rtol=0.01)  # the rotor (4e-6) and hub (6.5e-7 kg m^2) add 0.6 % to alpha
    assert abs(K[1] / Kq[1] - 1) > 1e-3
    old = Rig.preset("qube-servo-2").params.replace(J_arm=0.095 * 0.085**2 / 3 + 4e-6 + 6.5e-7, c=0.0015, b_p=5e-4)
    K_old = lqr_gain(*voltage_model(Rig(old, Rig.preset("qube-servo-2").hardware)))
    assert K_old[1] / Kq[1] - 1 == pytest.approx(0.41, abs=0.02)  # the earlier preset's 41 % (the figure)


def test_shipped_data_is_small():
    total = sum(p.stat().st_size for p in Path(qube_servo_3("cable-return")).parent.iterdir())
    assert total < 500_000


def test_replay_starts_from_the_fitted_state_by_default():
    rec = read_quarc(qube_servo_3("free-oscillation"), "free-oscillation")
    rig = Rig.preset("qube-servo-3-identified")
    fitted, raw = replay(rec, rig), replay(rec, rig, start="recorded")
    assert fitted.fit["alpha"] > raw.fit["alpha"] + 3  # the encoder hides the first count and the rest offset
    with pytest.raises(ParameterError, match="start must be"):
        replay(rec, rig, start="zero")


def test_report_validation_rows_come_from_the_identification(shipped):
    from furutalab.paper.report import _validation_rows  # noqa: PLC2701 - the report's own table builder

    rows, checks = _validation_rows({"ident": shipped})
    assert [r[0] for r in rows] == list(KINDS)
    v = shipped.fits["free-oscillation"].validation["free-oscillation"]
    assert rows[0][2] == f"{v['fit_in_sample']:.1f} %" and "not white" in rows[0][4]
    assert any(c.startswith("cable return vs pulse") and "FAILS" in c for c in checks)
