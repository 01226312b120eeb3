"""furutalab bringup: the emulated unknown rig, the resumable steps, the argument checks, and one bring-up end to
end checked against the rig's hidden truth (drawn here again from the seed, independently of the bring-up)."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from furutalab.bringup.steps import Step, StepCheckError, run_steps
from furutalab.cli import main

ROOT = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------------------------ the unknown rig
def test_drawn_rig_is_within_the_spread_and_reproducible():
    from furutalab.hw.unknown_rig import draw_rig, truth_values
    from furutalab.plant.rig import Rig

    base = truth_values(draw_rig(0, spread=0.0))
    for seed in range(5):
        t = truth_values(draw_rig(seed))
        for k in ("J_arm", "J_pen", "c", "b_p", "k_cable", "R_m", "k_m"):
            assert 0.8 - 1e-12 <= t[k] / base[k] <= 1.2 + 1e-12, k
        assert t == truth_values(draw_rig(seed))
    assert truth_values(draw_rig(1)) != truth_values(draw_rig(2))
    p = draw_rig(3).params
    q = Rig.preset("qube-servo-3").params
    assert (p.m, p.R, p.l, p.g) == (q.m, q.R, q.l, q.g)  # measured with a scale and a ruler: not drawn


def _hand_run(emu, action, x0, u, hold_s=0.0):
    from furutalab.control.controllers import playback
    from furutalab.hw.loop import run_loop
    from furutalab.hw.safety import SafetyConfig
    from furutalab.hw.serial_rig import SerialDevice

    emu.hand(action, x0, hold_s)
    dev = SerialDevice(emu.port, k_t=emu.k_t, torque_limit=0.07, counts=emu.counts, timeout=0.5)
    res = run_loop(dev, playback(u), duration=u.size * 1e-3, safety=SafetyConfig(0.07, start="rest"), excitation=u,
                   lockstep=True, startup_samples=5)  # fmt: skip
    return res


def test_emulated_hand_holds_the_arm_and_disconnects_the_motor():
    """Lock-step: with the arm held the pendulum swings and the arm stays put although a torque is commanded;
    with the motor disconnected a torque does nothing and the cable brings the released arm back."""
    from furutalab.hw.unknown_rig import UnknownRigEmulator, draw_rig

    u = np.full(1500, 0.05)
    with UnknownRigEmulator(draw_rig(4), lockstep=True, watchdog_s=2.0) as emu:  # lock-step: not on the clock
        free = _hand_run(emu, "free-oscillation", (0.0, np.pi + 0.1, 0.0, 0.0), u)
        th, ph = np.array([s.theta for s in free.samples]), np.array([s.phi for s in free.samples])
        assert free.trip is None and np.ptp(th) == 0.0 and np.ptp(ph) > 0.15  # the swing: +-0.1 rad
        cable = _hand_run(emu, "cable-return", (1.2, np.pi, 0.0, 0.0), u)
        th = np.array([s.theta for s in cable.samples])
        assert cable.trip is None and abs(th[0] - 1.2) < 2e-3 and th[-1] < 0.6  # pulled back, not pushed on
        driven = _hand_run(emu, "hang", (0.0, np.pi, 0.0, 0.0), np.full(100, 0.01))
        assert driven.trip is None and driven.samples[-1].theta > 0.01  # connected again: the torque turns it


# ------------------------------------------------------------------------------------ resumable steps
def _count(name, calls, ok=True):
    def run(folder, done):
        calls.append(name)
        (folder / f"{name}.txt").write_text(name)
        return {"ok": ok, "check": f"{name} is broken"}

    return run


def test_resume_skips_done_steps_and_reruns_changed_ones(tmp_path):
    calls = []
    steps = [Step("a", _count("a", calls), {"x": 1}), Step("b", _count("b", calls))]
    run_steps(tmp_path, steps, say=lambda s: None)
    run_steps(tmp_path, steps, say=lambda s: None)
    assert calls == ["a", "b"]
    steps[0] = Step("a", _count("a", calls), {"x": 2})  # a changed option reruns it and every step after it
    run_steps(tmp_path, steps, say=lambda s: None)
    assert calls == ["a", "b", "a", "b"]
    assert json.loads((tmp_path / "01-a" / "step.json").read_text())["options"] == {"x": 2}


def test_a_failed_check_stops_with_one_line_and_is_rerun(tmp_path):
    calls = []
    steps = [Step("a", _count("a", calls)), Step("b", _count("b", calls, ok=False)), Step("c", _count("c", calls))]
    with pytest.raises(StepCheckError, match="step 'b' failed: b is broken") as e:
        run_steps(tmp_path, steps, say=lambda s: None)
    assert "\n" not in str(e.value) and calls == ["a", "b"]
    assert json.loads((tmp_path / "02-b" / "step.json").read_text())["ok"] is False
    with pytest.raises(StepCheckError):
        run_steps(tmp_path, steps, say=lambda s: None)
    assert calls == ["a", "b", "b"]


def test_a_foreign_directory_is_refused(tmp_path):
    (tmp_path / "mine.txt").write_text("keep")
    from furutalab.errors import ParameterError

    with pytest.raises(ParameterError, match="did not write"):
        run_steps(tmp_path, [Step("a", _count("a", []))], say=lambda s: None)


SLOW_STEPS = """
import signal, sys, time
from furutalab.bringup.steps import Step, run_steps
def term(signum, frame):  # as the command line takes SIGTERM (furutalab.cli.main)
    raise KeyboardInterrupt
signal.signal(signal.SIGTERM, term)
def quick(folder, done):
    (folder / "a.txt").write_text("a")
    return {"ok": True, "check": "a is broken"}
def slow(folder, done):
    (folder / "half.txt").write_text("half")
    print("in b", flush=True)
    time.sleep(60)
    return {}
run_steps(sys.argv[1], [Step("a", quick), Step("b", slow)], say=lambda s: None)
"""


def test_sigterm_mid_step_keeps_done_steps_and_leaves_no_half_step(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    p = subprocess.Popen([sys.executable, "-c", SLOW_STEPS, str(tmp_path)], stdout=subprocess.PIPE, text=True,
                         env=env)  # fmt: skip
    assert p.stdout is not None and p.stdout.readline().strip() == "in b"
    p.send_signal(signal.SIGTERM)
    p.wait(timeout=30)
    names = sorted(x.name for x in tmp_path.iterdir())
    assert "01-a" in names and (tmp_path / "01-a" / "step.json").is_file()
    assert not any(n.startswith("02-b") or n.startswith(".02-b") for n in names), names
    run_steps(tmp_path, [Step("a", _count("a", calls := [])), Step("b", _count("b", calls))], say=lambda s: None)
    assert calls == ["b"]  # the rerun resumes at the interrupted step


# ------------------------------------------------------------------------------------ arguments
@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--device", "emulated:x"], "integer seed"),
        (["--device", "emulated:1:nope"], "preset"),
        (["--device", "tcp:1"], "--device must be"),
        (["--device", "emulated:1", "--seconds", "5"], "--seconds"),
        (["--device", "serial:/dev/null", "--yes"], "--yes runs unattended only"),
        (["--device", "serial:/dev/null"], "stdin is not a terminal"),
        (["--device", "emulated:1"], "give --yes"),
        (["--device", "emulated:1", "--controller", "pid"], "invalid choice"),
        (["--device", "serial:/dev/null", "--signs", "1,2"], "--signs must be two integers A,P, each +1 or -1"),
        (["--device", "emulated:1", "--yes", "--counts", "2048,2048"], "are for a serial rig"),
    ],
)
def test_bad_arguments_give_one_line_before_any_work(argv, match, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sys, "stdin", open(os.devnull))  # noqa: SIM115 - not a terminal
    out = tmp_path / "b"
    code = main(["bringup", *argv, "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and match in err and len(err.splitlines()) <= 2, err
    assert not out.exists()


# ------------------------------------------------------------------------------------ end to end
@pytest.mark.slow
@pytest.mark.realtime
def test_bringup_of_an_emulated_unknown_qube_end_to_end(tmp_path):
    """bringup --yes completes on seed 1 around qube-servo-3 (small budget); the identified intervals are then
    checked against the hidden truth, drawn again here from the seed; the swing-up caught and held 10 s in real
    time; the export passed its vectors. A run that a busy machine trips on timing (a watchdog: the emulator or
    the loop starved) is resumed once, as an operator would: the steps done are skipped, the run is redone."""
    from furutalab.hw.unknown_rig import draw_rig, truth_values

    out = tmp_path / "bringup"
    argv = ["bringup", "--device", "emulated:1", "--out", str(out), "--yes", "--budget", "small", "--seconds", "15"]
    if main(argv) != 0:
        failed = json.loads((out / "05-run" / "step.json").read_text())
        assert not failed["ok"] and "watchdog" in failed["result"]["check"], failed["result"]
        assert main(argv) == 0
        resumed = json.loads((out / "summary.json").read_text())
        assert all(resumed[k]["skipped"] for k in ("connect", "record", "identify", "tune"))
    summary = json.loads((out / "summary.json").read_text())
    truth = truth_values(draw_rig(1, "qube-servo-3"))
    iv = summary["identify"]["result"]["intervals"]
    pairs = {"J_pen": "J_pen", "b_p": "b_p", "G": "G", "b_p/G": "b_p/G", "k/E": "k/E", "theta_rest": "theta_rest",
             "c_arm/E": "c/E", "c/E": "c/E"}  # fmt: skip
    # (mgl/G is left out: its interval, +-1e-4, is narrower than the encoder's rounding of a noise-free rig; the
    # benchmark reports it)
    checked = {k: iv[k]["lo"] <= truth[t] <= iv[k]["hi"] for k, t in pairs.items() if k in iv}
    assert {"J_pen", "b_p", "G", "b_p/G", "k/E", "theta_rest"} <= set(checked)
    # one run of honest 95 % intervals: all 7 or 8 cover the truth only 66-70 % of the time; 3 or more of them
    # miss with probability 0.6 % (binomial, 8 intervals; 0.4 % with 7), so at most 2 misses are accepted
    misses = [k for k, ok in checked.items() if not ok]
    assert len(misses) <= 2, (misses, iv, truth)
    run = summary["run"]["result"]["swingup"]
    assert run["trip"] is None and run["held_s"] >= 10.0 - 1e-9 and np.isfinite(run["catch_time_s"])
    assert summary["export"]["result"]["pass"] and summary["export"]["result"]["host_mismatches"] == 0
    page = (out / "07-report" / "report.html").read_text()
    assert "data:image/png;base64," in page and "<script" not in page
    assert main(argv) == 0  # resumed: every step is done already
    assert all(v["skipped"] for v in json.loads((out / "summary.json").read_text()).values())


# ------------------------------------------------------------------------------------ identification's bootstrap
def test_a_parameter_driven_next_to_its_bound_is_drawn_without_overflow():
    """The identify step's numpy 'overflow encountered in exp': a Coulomb candidate fitted to a rig without
    Coulomb friction ends a hair above 0, where the residual barely moves with its log coordinate; the bootstrap's
    step there was unbounded. It is now perturbed linearly (clipped at 0), and the others are unchanged."""
    from furutalab.ident.uncertainty import bootstrap_draws

    rng = np.random.default_rng(0)
    J = rng.normal(size=(400, 2))
    r = rng.normal(scale=0.01, size=400)
    x = np.array([2.0, 4e-7])  # the second parameter, >= 0, at 4e-7: its log coordinate moves r by ~1e-6
    bounds = [(0.0, np.inf), (0.0, np.inf)]
    with np.errstate(over="raise", invalid="raise"):
        draws = bootstrap_draws(J, r, x, bounds)
    assert np.all(np.isfinite(draws)) and np.all(draws[:, 1] >= 0.0)
    lin = -(r[None, :] @ np.linalg.pinv(J).T)  # the linear step's size: the draws of x[1] stay that close to it
    assert np.max(draws[:, 1]) < 4e-7 + 50 * np.max(np.abs(lin)) + 0.01
    far = bootstrap_draws(J, r, np.array([2.0, 3.0]), bounds)  # away from the bound: log coordinates as before
    assert np.all(far > 0) and np.std(far[:, 1]) > 0


@pytest.mark.slow
@pytest.mark.realtime
def test_bringup_of_an_emulated_unknown_paper_rig_with_ofsmc_do(tmp_path):
    """paper-rig seed 1: lq stops at the tune step, saying that it fails on the identified rig itself (the cable
    it does not model); ofsmc_do, resumed in the same folder (connect, record and identify skipped), completes:
    the pendulum's intervals contain the hidden truth, the swing-up holds 10 s in real time, the export passes.
    The arm's intervals (k/E, theta_rest, c/E) are biased by the rig's stiction and are reported by the
    benchmark, not asserted here. A run a busy machine trips on a watchdog is resumed once."""
    from furutalab.hw.unknown_rig import draw_rig, truth_values
    from furutalab.plant.rig_file import load_rig

    out = tmp_path / "paper"
    argv = ["bringup", "--device", "emulated:1:paper-rig", "--out", str(out), "--yes", "--budget", "small",
            "--seconds", "15"]  # fmt: skip
    assert main([*argv, "--controller", "lq"]) == 1
    tune = json.loads((out / "04-tune" / "step.json").read_text())
    assert not tune["ok"] and tune["result"]["radius"] == 0.0
    assert "fails on the identified rig itself" in tune["result"]["check"] and "ofsmc_do" in tune["result"]["check"]
    argv += ["--controller", "ofsmc_do"]
    if main(argv) != 0:
        failed = json.loads((out / "05-run" / "step.json").read_text())
        assert not failed["ok"] and "watchdog" in failed["result"]["check"], failed["result"]
        assert main(argv) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert all(summary[k]["skipped"] for k in ("connect", "record", "identify"))
    truth = truth_values(draw_rig(1, "paper-rig"))
    iv = summary["identify"]["result"]["intervals"]
    for k in ("J_pen", "b_p", "G", "b_p/G"):
        assert iv[k]["lo"] <= truth[k] <= iv[k]["hi"], (k, iv[k], truth[k])
    rig = load_rig(out / "03-identify" / "rig.json")
    assert rig.hardware.cable is not None and rig.params.J_pen == summary["identify"]["result"]["values"]["J_pen"]
    assert summary["tune"]["result"]["certified"]
    run = summary["run"]["result"]["swingup"]
    assert run["trip"] is None and run["held_s"] >= 10.0 - 1e-9 and np.isfinite(run["catch_time_s"])
    assert summary["export"]["result"]["pass"]
