"""Bad and odd input, each kind reported in issue 17: a one-line error (exit 2 usage, 1 runtime) or the named
behaviour, never a traceback; and refused before any work starts."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import furutalab as fl
from furutalab import (
    DesignError,
    FurutalabError,
    PendulumParams,
    Rig,
    Scenario,
    SimulationError,
    Tap,
    build,
    simulate,
    simulate_batch,
)
from furutalab.cli import main


def _one_line_error(capsys, argv, code):
    rc = main(argv)
    err = capsys.readouterr().err.strip()
    assert rc == code, err
    assert err.count("\n") == 0 and err.startswith("furutalab"), err
    assert "Traceback" not in err
    return err


@pytest.fixture(scope="module")
def tsp_csv(tmp_path_factory):
    """A real TSP recording of the simulated rig, written by `identify`."""
    d = tmp_path_factory.mktemp("ident")
    assert main(["identify", "--out", str(d)]) == 0
    return d / "ident_tsp.csv"


def _edit(src, dst, fn):
    lines = src.read_text().splitlines()
    dst.write_text("\n".join(fn(lines)) + "\n")
    return dst


# ------------------------------------------------------------------------------------------------ animate
def test_animate_reads_every_result_furutalab_writes(tmp_path, capsys):
    rig = Rig.preset("paper-rig")
    b = simulate_batch([rig], build("lq", rig.params, rig=rig), Scenario(t_final=0.5, substeps=10))
    f = b.run(0).save(tmp_path / "batch.npz")
    assert main(["animate", str(f), "--out", str(tmp_path / "a.gif"), "--fps", "5"]) == 0
    assert (tmp_path / "a.gif").stat().st_size > 0


@pytest.mark.parametrize("kind", ["empty", "truncated", "linear"])
def test_animate_refuses_files_it_cannot_draw(tmp_path, capsys, kind):
    from furutalab import linearize

    good = simulate(PendulumParams.preset("paper"), build("lq", PendulumParams.preset("paper")), Scenario(t_final=0.2))
    f = tmp_path / "r.npz"
    if kind == "empty":
        f.write_bytes(b"")
    elif kind == "truncated":
        good.save(f)
        f.write_bytes(f.read_bytes()[:200])
    else:
        p = PendulumParams.preset("paper")
        simulate(linearize(p), build("lq", p), Scenario(t_final=0.2)).save(f)
    _one_line_error(capsys, ["animate", str(f), "--out", str(tmp_path / "a.gif")], 1)
    assert not (tmp_path / "a.gif").exists()


# ----------------------------------------------------------------------------------------------- identify
@pytest.mark.parametrize(
    "flags",
    [["--delay-samples", "100000000"], ["--delay-samples", "-5"], ["--actuator-lag", "nan"], ["--actuator-lag", "-1"]],
    ids=["delay-huge", "delay-negative", "lag-nan", "lag-negative"],
)
def test_identify_refuses_bad_flags(tsp_csv, tmp_path, capsys, flags):
    _one_line_error(capsys, ["identify", "--data", str(tsp_csv), "--out", str(tmp_path), *flags], 2)
    assert not (tmp_path / "identification.json").exists()


def _meta(key, value):
    return lambda lines: [f"# {key} = {value}" if ln.startswith(f"# {key} ") else ln for ln in lines]


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (_meta("dt", "-0.001"), "dt"),
        (_meta("dt", "0"), "dt"),
        (_meta("dt", "nan"), "finite"),
        (_meta("dt", "0.002"), "time column"),
        (_meta("delay_samples", "1e9"), "delay_samples"),
        (_meta("period_samples", "8192.7"), "whole number"),
        (_meta("periods", "inf"), "finite"),
        (lambda ls: [ln for ln in ls if ln.startswith("#") or ln.startswith("t,")], "data rows"),
        (lambda ls: ls[:300], "cannot hold"),
    ],
    ids=[
        "dt-negative",
        "dt-zero",
        "dt-nan",
        "dt-disagrees",
        "delay-1e9",
        "period-fraction",
        "periods-inf",
        "header-only",
        "too-short",
    ],  # fmt: skip
)
def test_identify_refuses_bad_metadata(tsp_csv, tmp_path, capsys, edit, needle):
    if "delay_samples" in needle and "# delay_samples" not in tsp_csv.read_text():
        pytest.skip("the recording has no delay line")
    f = _edit(tsp_csv, tmp_path / "bad.csv", edit)
    assert needle in _one_line_error(capsys, ["identify", "--data", str(f), "--out", str(tmp_path)], 1)


def _columns(lines, fn):
    i = next(k for k, ln in enumerate(lines) if ln.startswith("t,"))
    head = lines[i].split(",")
    out = lines[: i + 1]
    for ln in lines[i + 1 :]:
        cells = dict(zip(head, ln.split(","), strict=True))
        fn(cells)
        out.append(",".join(cells[h] for h in head))
    return out


def test_identify_warns_of_degrees_on_theta(tsp_csv, tmp_path, capsys):
    def deg(c):
        c["theta"] = repr(float(np.degrees(float(c["theta"]))))

    f = _edit(tsp_csv, tmp_path / "deg.csv", lambda ls: _columns(ls, deg))
    main(["identify", "--data", str(f), "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert "furutalab: warning:" in err and "'theta'" in err and "degrees" in err


@pytest.mark.parametrize("column", ["theta", "u"])
def test_identify_refuses_a_dead_channel(tsp_csv, tmp_path, capsys, column):
    """An unplugged encoder (constant theta) or no excitation (u = 0): a clear error, no fit, nothing printed."""

    def dead(c):
        c[column] = "0.0"

    f = _edit(tsp_csv, tmp_path / "dead.csv", lambda ls: _columns(ls, dead))
    rc = main(["identify", "--data", str(f), "--out", str(tmp_path)])
    out = capsys.readouterr()
    assert rc == 1 and out.err.count("\n") == 1 and column in out.err and out.out == ""


def test_identify_refuses_a_tsp_as_free_oscillation(tsp_csv, tmp_path, capsys):
    _one_line_error(capsys, ["identify", "--free-data", str(tsp_csv), "--out", str(tmp_path)], 1)


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        ("t,u,theta,phi\n0,0,0,0\n".encode("utf-16"), "UTF-16"),
        ("# café = 1\nt,u,theta,phi\n".encode("latin-1"), "UTF-8"),
        (bytes(range(256)) * 4, "binary"),
    ],
    ids=["utf16", "latin1", "binary"],
)
def test_identify_refuses_other_encodings(tmp_path, capsys, content, needle):
    f = tmp_path / "x.csv"
    f.write_bytes(content)
    assert needle in _one_line_error(capsys, ["identify", "--data", str(f), "--out", str(tmp_path)], 1)


def test_identify_accepts_a_utf8_bom(tsp_csv, tmp_path, capsys):
    f = tmp_path / "bom.csv"
    f.write_bytes(b"\xef\xbb\xbf" + tsp_csv.read_bytes())
    assert main(["identify", "--data", str(f), "--out", str(tmp_path)]) == 0


# ------------------------------------------------------------------------------------------------- excite
@pytest.mark.parametrize(
    "flags",
    [
        ["--bias", "inf"],
        ["--peak", "1e300"],
        ["--peak", "nan"],
        ["--peak", "3", "--bias", "2"],
        ["--samples", "1000000000"],
    ],
    ids=["bias-inf", "peak-huge", "peak-nan", "past-the-limit", "samples-huge"],
)
def test_excite_refuses_dangerous_torques(tmp_path, capsys, flags):
    out = tmp_path / "e.csv"
    _one_line_error(capsys, ["excite", "--out", str(out), *flags], 2)
    assert not out.exists()


# ----------------------------------------------------------------------------------------- scenario TOML
@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ('[disturbances]\ntype = "tap"\n', "list of tables"),
        ('disturbances = "tap"\n', "list of tables"),
        ('controller = "ofsmc"\n', "unknown scenario key"),
        ('preset = "paper"\n', "unknown scenario key"),
        ("[params]\nm = -1\n", "unknown scenario key"),
        ('disturbances = ["tap"]\n', "table"),
    ],
    ids=["table", "string", "controller", "preset", "params", "list-of-strings"],
)
def test_scenario_files_are_checked(tmp_path, capsys, text, needle):
    f = tmp_path / "s.toml"
    f.write_text(text)
    assert needle in _one_line_error(capsys, ["simulate", "--scenario", str(f)], 1)


def test_a_binary_scenario_file(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_bytes(bytes(range(256)))
    _one_line_error(capsys, ["simulate", "--scenario", str(f)], 1)


# ---------------------------------------------------------------------------------------------- sizes
@pytest.mark.parametrize("flags", [["--t-final", "1e9"], ["--substeps", "1000000000"]], ids=["t-final", "substeps"])
def test_simulate_refuses_runs_that_do_not_fit_in_memory(capsys, flags):
    assert "GiB" in _one_line_error(capsys, ["simulate", *flags], 1)


def test_simulate_batch_refuses_runs_that_do_not_fit_in_memory():
    p = PendulumParams.preset("paper")
    with pytest.raises(FurutalabError, match="GiB"):
        simulate_batch([p] * 1000, build("lq", p), Scenario(t_final=1e5))


# ------------------------------------------------------------------------------------------------ Ctrl-C
def test_sigint_stops_a_long_simulation_quickly():
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [sys.executable, "-c", "from furutalab.cli import main; import sys; sys.exit(main(sys.argv[1:]))"]
    # the same command once briefly, so that its kernels are compiled into the cache (on a fresh cache the first
    # compilation alone can outlast the wait below)
    warm = [*cmd, "simulate", "--t-final", "0.01", "--substeps", "40"]
    subprocess.run(warm, capture_output=True, env=env, check=True, timeout=600)
    proc = subprocess.Popen(
        [*cmd, "simulate", "--t-final", "3000", "--substeps", "40"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    time.sleep(4.0)  # imports and a warm compiled loop: well inside the run (3e6 periods of 40 RK4 steps each)
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    waited = time.monotonic() - sent
    assert proc.returncode == 130, err
    assert err.strip() == "furutalab: interrupted"
    assert waited < 60.0  # it stopped (communicate would have raised): no timing figure is asserted


# ---------------------------------------------------------------------------------------------- messages
def test_messages_say_what_is_wrong(tmp_path, capsys):
    p = PendulumParams.preset("paper")
    err = _one_line_error(capsys, ["simulate", "--controller", "ofsmc_do", "--torque-limit", "1e12"], 1)
    assert "ofsmc_do" in err and "torque_limit" in err
    with pytest.raises(FurutalabError, match="plants must hold at least one plant"):
        simulate_batch([], build("lq", p))
    with pytest.raises(FurutalabError, match="params must be a PendulumParams"):
        build("lq", "paper")  # type: ignore[arg-type]
    with pytest.raises(FurutalabError, match="Scenario.disturbances must be a sequence"):
        Scenario(disturbances=None)  # type: ignore[arg-type]
    with pytest.raises(FurutalabError, match="never applied"):
        Scenario(t_final=1.0, disturbances=(Tap(axis="pendulum", t_start=2.0, impulse=1e-3),))
    assert "same file" in _one_line_error(
        capsys, ["simulate", "--out", str(tmp_path / "x"), "--csv", str(tmp_path / "x")], 2
    )
    assert "--plot" in _one_line_error(capsys, ["simulate", "--plot", str(tmp_path / "run.xyz")], 2)
    with pytest.raises(DesignError):
        build("lq", p, torque_limit=1e12)


class _Returns:
    dt = 1e-3
    sensor = "encoders"

    def __init__(self, value):
        self.value = value

    def reset(self):
        pass

    def step(self, t, y):
        return self.value


@pytest.mark.parametrize("value", [None, "0.1", True, [0.1, 0.2]], ids=["none", "string", "bool", "vector"])
def test_a_controller_must_return_a_number(value):
    with pytest.raises(SimulationError, match="must return one torque as a real number"):
        simulate(PendulumParams.preset("paper"), _Returns(value), Scenario(t_final=0.01))


def test_a_controller_for_a_bigger_motor_is_refused_on_the_rig():
    rig = Rig.preset("qube-servo-2")
    with pytest.raises(FurutalabError, match="torque limit"):
        simulate(rig, build("ofsmc_do", rig.params), Scenario(t_final=0.1, substeps=10))
    with pytest.raises(FurutalabError, match="does not apply on a Rig"):
        simulate(rig, build("ofsmc_do", rig.params, rig=rig), Scenario(t_final=0.1, substeps=10, torque_limit=1.0))


def test_broken_pipe_keeps_the_csv(tmp_path):
    csv = tmp_path / "x.csv"
    cmd = f"{sys.executable} -m furutalab.cli simulate --t-final 2 --csv {csv} | head -1"
    r = subprocess.run(["bash", "-c", "set -o pipefail; " + cmd], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and "Traceback" not in r.stderr and "Broken pipe" not in r.stderr, r.stderr
    assert csv.stat().st_size > 0


@pytest.mark.parametrize(
    "call",
    [
        lambda p: fl.linearize("paper"),
        lambda p: fl.build_lq("x"),
        lambda p: fl.build_ofsmc("x"),
        lambda p: fl.build("lq", p).step(0.0, "ab"),
        lambda p: fl.ofsmc.design(np.full((2, 2), np.nan), np.ones((2, 1)), np.ones((1, 2)), sliding_poles=[-1]),
        lambda p: fl.simulate_batch([p], fl.build("lq", p), x0=[[np.nan, 0, 0, 0]]),
        lambda p: fl.simulate(p, fl.build("lq", p), "not a scenario"),
    ],
    ids=["linearize-str", "build_lq-str", "build_ofsmc-str", "step-str", "design-nan", "x0-nan", "scenario-str"],
)
def test_api_misuse_is_a_one_line_furutalab_error(call):
    with pytest.raises(FurutalabError) as info:
        call(PendulumParams.preset("paper"))
    assert "\n" not in str(info.value)
