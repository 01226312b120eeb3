"""The D-optimal excitation (issue 29, item 6; docs/identification.md, "Excitation design")."""

from __future__ import annotations

import numpy as np
import pytest

from furutalab.cli import main
from furutalab.data import qube_servo_3
from furutalab.ident.design import DURATION, design_excitation, expected_widths
from furutalab.ident.pulsefits import flight_window
from furutalab.ident.quarc import read_quarc
from furutalab.ident.replay import simulate_kind
from furutalab.ident.synthetic import coverage_truth


@pytest.fixture(scope="module")
def arm():
    rig = coverage_truth()
    return rig, design_excitation(rig, "arm")


def test_design_stays_within_the_limits_on_the_simulated_rig(arm):
    rig, exc = arm
    assert np.max(np.abs(exc.volts)) <= exc.info["v_max"] + 1e-9
    x0 = (rig.hardware.cable.rest, np.pi, 0.0, 0.0)
    r = simulate_kind("voltage-pulse", rig, (exc.volts.size - 1) * exc.dt, exc.dt, x0, exc.volts)
    # the nonlinear rig (with its start-up transient) stays clear of the end stops
    assert np.max(np.abs(r.x[:, 0])) < rig.hardware.stops.angle


def test_design_beats_a_flat_multisine_within_the_same_limits(arm):
    # an independent baseline: every line at the same amplitude, scaled to the same arm-range limit
    from furutalab.ident.design import frequency_responses, line_information

    # on the criterion designed for: log det of the targets' information once the nuisance is estimated
    rig, exc = arm
    n = exc.volts.size
    Fk = line_information(rig, "arm", exc.freqs, n, nuisance=True)
    p = 3  # E, k/E, c/E first

    def ds(a):
        F = np.einsum("k,kij->ij", a**2, Fk)
        return np.linalg.slogdet(F[:p, :p] - F[:p, p:] @ np.linalg.solve(F[p:, p:], F[p:, :p]))[1]

    gain = np.abs(frequency_responses(rig, exc.freqs)["theta"])
    flat = np.full(exc.freqs.size, min(exc.info["arm_range"] / gain.sum(), exc.info["v_max"] / exc.freqs.size))
    assert ds(exc.amplitudes) > ds(flat) + 1.0


def test_design_narrows_the_arm_intervals_against_the_shipped_pulse_flight(arm):
    # the identification fits the shipped pulse's flight for E; the same duration of the designed signal gives
    # narrower expected intervals for every arm combination, by at least 3x (the figures are in the docs)
    rig, exc = arm
    pulse = read_quarc(qube_servo_3("voltage-pulse"), "voltage-pulse")
    fw = flight_window(pulse)[0]
    shipped = expected_widths(rig, pulse.data["Vm"], pulse.dt, "arm", window=(fw.i0, fw.i1))
    designed = expected_widths(rig, exc.volts, exc.dt, "arm")
    for k in designed:
        assert shipped[k] / designed[k] >= 3.0, (k, shipped[k], designed[k])


def test_excite_for_writes_the_signal(tmp_path, capsys):
    out = tmp_path / "arm.csv"
    assert main(["excite", "--rig", "qube-servo-3-identified", "--for", "arm", "--dt", "0.002", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "expected 95 % half-widths" in text
    rows = [r for r in out.read_text().splitlines() if not r.startswith("#")]
    assert rows[0] == "t,Vm" and len(rows) == 1 + round(DURATION["arm"] / 0.002)  # the arm default at 2 ms


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["--rig", "paper-rig", "--for", "arm"], "not voltage-driven"),
        (["--rig", "qube-servo-3", "--for", "arm", "--v-max", "30"], "--v-max must stay within"),
        (["--rig", "qube-servo-3", "--for", "arm", "--duration", "-1"], "--duration must be a positive"),
        (["--rig", "qube-servo-3", "--for", "arm", "--arm-range", "nan"], "--arm-range must be a positive"),
    ],
)
def test_excite_for_refuses_bad_arguments(tmp_path, capsys, argv, msg):
    assert main(["excite", *argv, "--out", str(tmp_path / "x.csv")]) != 0
    err = capsys.readouterr().err
    assert msg in err and len(err.strip().splitlines()) == 1
