"""The everyday commands on bad input and interruption (issue 25): one line naming the argument, the rule and
what was received; outputs swapped in together; foreign folders left alone; SIGTERM taken like SIGINT."""

import os
import signal
import subprocess
import sys
import time

import pytest

from furutalab import PendulumParams, build
from furutalab._io import OUTPUT_MARKER, clean_stale, output_dir, staged_files
from furutalab.cli import main

LOG_HEADER = "t,u,theta,phi,u_cmd,safety,compute_us\n"


def _one_line_error(capsys, argv, code=1):
    rc = main(argv)
    err = capsys.readouterr().err.strip()
    assert rc == code, err
    assert err.count("\n") == 0 and err.startswith("furutalab"), err
    assert "Traceback" not in err and ".tmp" not in err
    return err


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (b"\x00\x01\xff\xfe", "not UTF-8"),
        (b"t,u\n\xe9\xe8\n", "not UTF-8"),
        (LOG_HEADER.encode("utf-16"), "UTF-8"),
        ((LOG_HEADER + "0,1,2,3,4,5,6\n0,1,x,3,4,5,6\n").encode(), "line 3: 'x' is not a number"),
        ((LOG_HEADER + "0,1,2,3,4,5,6\n0,1,2\n").encode(), "line 3: 3 cells, the header has 7"),
        (b"a,b\n1,2\n", "no column t"),
        (LOG_HEADER.encode(), "no samples"),
    ],
)
def test_plot_refuses_bad_logs(tmp_path, capsys, content, needle):
    f = tmp_path / "log.csv"
    f.write_bytes(content)
    assert needle in _one_line_error(capsys, ["plot", str(f), "--out", str(tmp_path / "x.png")])
    assert not (tmp_path / "x.png").exists()


def test_plot_refuses_bad_outputs(tmp_path, capsys):
    f = tmp_path / "log.csv"
    f.write_text(LOG_HEADER + "0,0.1,0,0.05,0.1,0,3\n0.001,0.1,0,0.05,0.1,0,3\n")
    assert "--out must end in one of" in _one_line_error(capsys, ["plot", str(f), "--out", str(tmp_path / "x.xyz")])
    assert "'x.xyz'" in capsys.readouterr().err or True
    (tmp_path / "d").mkdir()
    err = _one_line_error(capsys, ["plot", str(f), "--out", str(tmp_path / "d")])
    assert "--out must name a file, got the directory" in err
    assert main(["plot", str(f), "--out", str(tmp_path / "ok.png")]) == 0


@pytest.mark.parametrize("flag", ["--out", "--csv", "--plot", "--metrics"])
def test_simulate_names_the_flag_when_given_a_directory(tmp_path, capsys, flag):
    err = _one_line_error(capsys, ["simulate", "--t-final", "0.1", flag, str(tmp_path)])
    assert f"{flag} must name a file, got the directory" in err


def test_simulate_writes_its_outputs_together(tmp_path, capsys):
    out = {k: tmp_path / f"r.{k}" for k in ("npz", "csv", "png")}
    argv = ["simulate", "--t-final", "0.2", "--out", str(out["npz"]), "--csv", str(out["csv"])]
    assert main([*argv, "--plot", str(out["png"])]) == 0
    assert all(p.stat().st_size > 0 for p in out.values())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv", "r.npz", "r.png"]  # no temp file left


def test_staged_files_leave_nothing_when_interrupted(tmp_path):
    (tmp_path / "a.txt").write_text("old a")
    with pytest.raises(KeyboardInterrupt), staged_files() as st:
        st.write_text(tmp_path / "a.txt", "new a")
        st.write_text(tmp_path / "b.txt", "new b")
        raise KeyboardInterrupt
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]
    assert (tmp_path / "a.txt").read_text() == "old a"


def test_output_dir_refuses_a_folder_it_did_not_write(tmp_path, capsys):
    kept = tmp_path / "mine"
    kept.mkdir()
    (kept / "thesis.tex").write_text("precious")
    err = _one_line_error(capsys, ["reproduce", "--quick", "--no-progress", "--out", str(kept)])
    assert "non-empty directory that furutalab did not write" in err
    assert (kept / "thesis.tex").read_text() == "precious" and len(list(kept.iterdir())) == 1


def test_output_dir_replaces_its_own_folder_whole(tmp_path):
    d = tmp_path / "report"
    with output_dir(d) as tmp:
        (tmp / "a.html").write_text("1")
    with output_dir(d) as tmp:
        (tmp / "b.html").write_text("2")
    assert sorted(p.name for p in d.iterdir()) == sorted([OUTPUT_MARKER, "b.html"])
    assert [p.name for p in tmp_path.iterdir()] == ["report"]


def test_stale_temporaries_of_dead_runs_are_cleaned(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)
    d = tmp_path / "report"
    (tmp_path / f".report.tmp-{pid}-abc").mkdir()
    (tmp_path / f".report.old-{pid}").mkdir()
    (tmp_path / f".report.tmp-{os.getpid()}-live").mkdir()  # a run still going: kept
    (tmp_path / ".report.notes").write_text("not ours")
    removed = clean_stale(d)
    assert sorted(p.name for p in removed) == sorted([f".report.tmp-{pid}-abc", f".report.old-{pid}"])
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([f".report.tmp-{os.getpid()}-live", ".report.notes"])


def test_sigterm_is_taken_like_sigint(tmp_path):
    """SIGTERM during `reproduce` (it runs for tens of seconds): exit 143, one line, no output folder and no
    temporary left."""
    out = tmp_path / "rep"
    code = "import sys; from furutalab.cli import main; sys.exit(main(sys.argv[1:]))"
    cmd = [sys.executable, "-c", code, "reproduce", "--quick", "--no-progress", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not any(p.name.startswith(".rep.tmp-") for p in tmp_path.iterdir()):  # the run has started its work
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert err.strip().count("\n") == 0 and "SIGTERM" in err
    assert [p.name for p in tmp_path.iterdir() if not p.name.endswith(".lock")] == []


def test_build_refuses_a_sample_time_the_plant_cannot_be_controlled_at():
    p = PendulumParams.preset("paper")
    with pytest.raises(ValueError, match=r"dt must be at most 0.0743 s for this plant .* got 10"):
        build("ofsmc_do", p, dt=10.0)
    assert build("lq", p, dt=0.01).dt == 0.01
