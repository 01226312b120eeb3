"""A recording of a designed excitation, fitted end to end (issue 29, item 6; docs/identification.md,
"Excitation design")."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from furutalab.cli import main
from furutalab.errors import ParameterError
from furutalab.ident.design import TARGETS, design_excitation
from furutalab.ident.excitefit import (
    check_excitation_recording,
    compare_experiments,
    read_excitation,
    simulate_excitation,
    write_excitation,
)
from furutalab.plant.rig import Rig


@pytest.fixture(scope="module")
def rig():
    return Rig.preset("qube-servo-3-identified")


def _write_quarc(path, rec):
    """A recording as QUARC exports it: one header line, then t,Vm,Im,theta_dot,theta rows."""
    cols = [rec.t, rec.data["Vm"], rec.data["Im"], rec.data["theta_dot"], rec.data["theta"]]
    rows = ['"Time","data"'] + [",".join(f"{v:.6g}" for v in r) for r in zip(*cols, strict=True)]
    path.write_text("\n".join(rows) + "\n")


def test_excitation_file_round_trips(tmp_path, rig):
    exc = design_excitation(rig, "motor", duration=1.0)
    p = write_excitation(tmp_path / "m.csv", exc, "qube-servo-3-identified")
    target, dt, volts = read_excitation(p)
    assert target == "motor" and dt == pytest.approx(exc.dt)
    assert np.max(np.abs(volts - exc.volts)) < 1e-5


@pytest.mark.parametrize(
    "text, msg",
    [
        ("t,Vm\n0,1\n", "is not an excitation file"),
        ("# furutalab excite --for arm\nt,Vm\n" + "".join(f"{i * 0.002},x\n" for i in range(20)), "t,Vm"),
        ("# furutalab excite --for arm\nt,Vm\n" + "".join(f"{i * i * 0.002},1\n" for i in range(20)), "column 't'"),
    ],
)
def test_bad_excitation_files_are_refused(tmp_path, text, msg):
    p = tmp_path / "x.csv"
    p.write_text(text)
    with pytest.raises(ParameterError, match=msg) as e:
        read_excitation(p)
    assert "\n" not in str(e.value)


def test_a_recording_of_another_signal_is_refused(rig):
    exc = design_excitation(rig, "arm", duration=1.0)
    rec = simulate_excitation(rig, exc.volts, exc.dt, seed=0)
    assert check_excitation_recording(rec, exc.volts, exc.dt).t.size == rec.t.size  # its own: accepted
    # logged from 0.3 s before the excitation started (the arm at rest): cut at the excitation's first sample
    k = 150
    pad = {c: np.concatenate([np.full(k, col[0] if c == "theta" else 0.0), col]) for c, col in rec.data.items()}
    early = dataclasses.replace(rec, t=np.arange(k + rec.t.size) * exc.dt, data=pad)
    cut = check_excitation_recording(early, exc.volts, exc.dt)
    assert cut.t.size == rec.t.size and np.array_equal(cut.data["theta"], rec.data["theta"]) and cut.t[0] == 0.0
    with pytest.raises(ParameterError, match="differs from the excitation"):
        check_excitation_recording(rec, -exc.volts, exc.dt)
    with pytest.raises(ParameterError, match="designed for dt"):
        check_excitation_recording(rec, exc.volts, 2 * exc.dt)


@pytest.mark.slow
def test_designed_excitations_give_intervals_three_times_narrower_that_cover_the_truth():
    # end to end on the simulated QUBE-Servo 3 with the real-rig effects: each design (made on the identified
    # preset, not on the truth) recorded and fitted, against the shipped kind of experiment (free oscillation,
    # cable return, pulse into the stop) identified by the shipped pipeline, same rig, same seeds
    base = Rig.preset("qube-servo-3-identified")
    designs = [design_excitation(base, "arm"), design_excitation(base, "motor")]
    seeds = [0, 1, 2]
    res = compare_experiments(designs, seeds, workers=2)
    misses = 0
    for target, tab in res.items():
        for name in TARGETS[target][0]:  # the quantities the design is for (the pendulum rows are not)
            row = tab[name]
            assert row["ratio"] >= 3.0, (target, name, row["ratio"])
            misses += len(seeds) - sum(row["designed"]["covers"])
    # 5 quantities x 3 seeds of honest 95 % intervals miss more than 2 times with probability 3.6 %
    assert misses <= 2, res


@pytest.mark.slow
def test_identify_from_a_recorded_excitation(tmp_path, capsys, rig):
    exc_file = tmp_path / "arm.csv"
    assert main(["excite", "--rig", "qube-servo-3-identified", "--for", "arm", "--dt", "0.002",
                 "--duration", "2.0", "--out", str(exc_file)]) == 0  # fmt: skip
    assert "furutalab identify --excitation" in capsys.readouterr().out
    _, dt, volts = read_excitation(exc_file)
    rec_file = tmp_path / "rec.csv"
    _write_quarc(rec_file, simulate_excitation(rig, volts, dt, seed=3))
    out = tmp_path / "out"
    argv = ["identify", "--excitation", str(exc_file), "--recorded", str(rec_file), "--rig", "qube-servo-3"]
    assert main([*argv, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "designed excitation" in text and "R_m" in text and (out / "identification.json").is_file()
    import json

    est = json.loads((out / "identification.json").read_text())["parts"]["designed excitation"]["estimates"]
    lo, hi = est["k/E"]["ci95"]
    k_true = rig.hardware.cable.stiffness / rig.params.E
    assert lo < k_true < hi  # started from the datasheet preset, which has no cable


@pytest.mark.parametrize(
    "extra, msg",
    [
        (["--recorded", "REC"], "--recorded needs --excitation"),
        (["--excitation", "EXC"], "--excitation needs --recorded"),
        (["--excitation", "EXC", "--recorded", "nope.csv"], "--recorded: no such file"),
        (["--excitation", "EXC", "--recorded", "OTHER"], "differs from the excitation"),
        (["--excitation", "REC", "--recorded", "REC"], "is not an excitation file"),
    ],
)
def test_identify_excitation_refuses_bad_input(tmp_path, capsys, rig, extra, msg):
    exc = design_excitation(rig, "arm", duration=1.0)
    exc_file = write_excitation(tmp_path / "arm.csv", exc, "qube-servo-3-identified")
    rec_file, other = tmp_path / "rec.csv", tmp_path / "other.csv"
    _write_quarc(rec_file, simulate_excitation(rig, exc.volts, exc.dt, seed=0))
    _write_quarc(other, simulate_excitation(rig, 0.5 * exc.volts, exc.dt, seed=0))
    names = {"EXC": str(exc_file), "REC": str(rec_file), "OTHER": str(other)}
    argv = ["identify", *[names.get(a, a) for a in extra], "--out", str(tmp_path / "o")]
    assert main(argv) != 0
    err = capsys.readouterr().err
    assert msg in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_a_coulomb_arm_friction_is_chosen_and_fitted(rig):
    # a rig whose arm has dry friction besides the viscous (a smoothed sign, T_arm = 2 E): the held-out choice
    # takes the Coulomb + viscous law and its interval covers the truth; viscous alone cannot reach the noise
    from furutalab.ident.excitefit import fit_excitation
    from furutalab.plant.rig import apply_values

    truth = apply_values(rig, {"T_arm": 2.0 * rig.params.E, "v_arm": 0.05})
    exc = design_excitation(rig, "arm", duration=2.0)
    rec = simulate_excitation(truth, exc.volts, exc.dt, seed=1)
    fit = fit_excitation(rec, rig, "arm", friction="auto")
    assert "coulomb+viscous arm friction" in fit.model
    assert fit.scores["coulomb+viscous"] > fit.scores["viscous"]
    est = fit.parts["designed excitation"].estimates()
    for name, true in (("T_arm/E", 2.0), ("c/E", rig.params.c / rig.params.E)):
        lo, hi = est[name].ci95
        assert lo < true < hi, (name, lo, true, hi)
