"""Recordings that are not what they are said to be are refused with one line naming the column and the fix
(ident/checks.py), before any fit; never a traceback, never a silently wrong estimate."""

import numpy as np
import pytest

from furutalab.cli import main
from furutalab.data import qube_servo_3
from furutalab.ident.quarc import read_quarc
from furutalab.ident.replay import release


@pytest.fixture(scope="module")
def recs():
    return {k: read_quarc(qube_servo_3(k), k) for k in ("free-oscillation", "cable-return", "voltage-pulse")}


def _write(path, cols):
    np.savetxt(path, np.column_stack(cols), delimiter=",", fmt="%.6g", header='"Time","data"', comments="")
    return path


def _pulse(path, recs, **change):
    p = recs["voltage-pulse"]
    cols = {k: p.data[k] for k in ("Vm", "Im", "theta_dot", "theta")}
    cols.update(change)
    return _write(path, [p.t, *cols.values()])


def _refused(argv, capsys, *words):
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc != 0 and err.count("\n") == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err, (w, err)
    return err


def _cases(tmp_path, recs):
    f, c, p = recs["free-oscillation"], recs["cable-return"], recs["voltage-pulse"]
    n = p.t.size
    return {
        "time in ms": (
            "free-oscillation",
            _write(tmp_path / "ms.csv", [f.t * 1000, np.rad2deg(f.data["alpha"])]),
            ("'t'", "milliseconds", "1000"),
        ),
        "free oscillation as cable return": (
            "cable-return",
            _write(tmp_path / "fc.csv", [f.t, np.rad2deg(f.data["alpha"])]),
            ("'theta'", "free oscillation", "free-oscillation"),
        ),
        "pulse angle as cable return": (
            "cable-return",
            _write(tmp_path / "pc.csv", [p.t, p.data["theta"]]),
            ("'theta'", "in motion", "voltage-pulse"),
        ),
        "constant current": (
            "voltage-pulse",
            _pulse(tmp_path / "ci.csv", recs, Im=np.full(n, 0.5)),
            ("'Im'", "constant"),
        ),
        "constant rate": (
            "voltage-pulse",
            _pulse(tmp_path / "cw.csv", recs, theta_dot=np.ones(n)),
            ("'theta_dot'", "constant"),
        ),
        "sign-flipped voltage": (
            "voltage-pulse",
            _pulse(tmp_path / "fv.csv", recs, Vm=-p.data["Vm"]),
            ("'Vm'", "flip the sign"),
        ),
        "voltage in mV": (
            "voltage-pulse",
            _pulse(tmp_path / "mv.csv", recs, Vm=1000 * p.data["Vm"]),
            ("'Vm'", "millivolts"),
        ),
        "current in mA": (
            "voltage-pulse",
            _pulse(tmp_path / "ma.csv", recs, Im=1000 * p.data["Im"]),
            ("'Im'", "milliamps"),
        ),
        "cable return cut before the release": (
            "cable-return",
            _write(tmp_path / "cut.csv", [c.t[:3000], c.data["theta"][:3000]]),
            ("no release found",),
        ),
    }


CASES = [
    "time in ms",
    "free oscillation as cable return",
    "pulse angle as cable return",
    "constant current",
    "constant rate",
    "sign-flipped voltage",
    "voltage in mV",
    "current in mA",
    "cable return cut before the release",
]


@pytest.mark.parametrize("case", CASES)
def test_malformed_recording_is_refused_with_one_line(case, tmp_path, recs, capsys):
    kind, path, words = _cases(tmp_path, recs)[case]
    _refused(["identify", "--quarc", f"{kind}={path}", "--out", str(tmp_path / "out")], capsys, str(path), *words)
    assert not (tmp_path / "out").exists()  # refused before any work
    _refused(["validate", "--data", str(path), "--kind", kind], capsys, *words)


def test_truncated_free_oscillation_is_refused_or_fitted(tmp_path, recs, capsys):
    f = recs["free-oscillation"]
    w = release(f)
    for seconds in (0.8, 2.5):  # about one and four periods after the release
        n = w.i0 + int(seconds / f.dt)
        path = _write(tmp_path / f"t{seconds}.csv", [f.t[:n], np.rad2deg(f.data["alpha"][:n])])
        rc = main(["identify", "--quarc", f"free-oscillation={path}", "--out", str(tmp_path / f"o{seconds}")])
        out = capsys.readouterr()
        assert "Traceback" not in out.err
        if rc != 0:
            assert out.err.count("\n") == 1 and "free oscillation" in out.err, out.err
        else:
            assert "J_pen" in out.out
    # one period is too short to fit
    assert "at least two periods" in out.err or rc == 0
