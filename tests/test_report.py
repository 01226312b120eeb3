"""The reproduction report: results.json shape, claims, a self-contained page, and a real browser."""

import csv
import json
import re
import shutil
import subprocess

import pytest

from furutalab.paper.claims import CLAIMS, VERDICTS
from furutalab.paper.report import SCENARIO_ORDER, reproduce


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    res = reproduce(out, seeds=2, quick=True, progress=False)
    return out, res


def test_results_json_shape(report):
    out, res = report
    data = json.loads((out / "results.json").read_text())
    assert data == json.loads(json.dumps(res))
    assert {"version", "git", "seeds", "scenarios", "identification", "claims"} <= set(data)
    assert set(data["scenarios"]) == set(SCENARIO_ORDER)
    for sid, sc in data["scenarios"].items():
        assert set(sc["controllers"]) >= {"lq", "ofsmc", "ofsmc_do"}, sid
        for metrics in sc["controllers"].values():
            for name, v in metrics.items():
                assert re.fullmatch(r"[a-z0-9_]+", name) and set(v) == {"mean", "std"}
    assert data["scenarios"]["fig10_rig_initial"]["runs"] == 2
    for p in ("J_arm", "J_pen", "c", "b_p", "T_c"):
        e = data["identification"][p]
        assert e["ci95"][0] < e["estimate"] < e["ci95"][1] and abs(e["estimate"] / e["true"] - 1) < 0.02
    verdicts = {c["verdict"] for c in data["claims"]} | {c["verdict_paper"] for c in data["claims"]}
    assert verdicts <= set(VERDICTS)
    assert "lq_siso" in data["setups"]["paper"] and "lq_naive" in data["setups"]["paper"]
    for c in data["claims"]:  # a disagreement between the setups is explained with the numbers of both
        if (c["verdict"] == "holds") != (c["verdict_paper"] == "holds"):
            assert c["measured"] in c["reason"] and c["measured_paper"] in c["reason"]
    real = data["real_data"]
    assert set(real["replays"]) == {"free-oscillation", "cable-return", "voltage-pulse"}
    for kind, by_rig in real["replays"].items():
        fits = [r["fit_percent"] for r in by_rig.values()]
        ch = "alpha" if kind == "free-oscillation" else "theta"
        assert fits[1][ch] > fits[0][ch], kind  # the identified twin beats the datasheet on every recording
    # the validation table, computed at report time: every recording in and out of sample, whiteness
    assert set(real["validation"]) == set(real["replays"])
    for v in real["validation"].values():
        assert {"fit_in_sample", "fit_held_out", "ljung_box"} <= set(v)
    assert "cable return vs pulse" in real["checks"] and "cross-recording fit %" in real["checks"]


def test_claims_cover_every_figure_and_csv(report):
    out, res = report
    figures = {c["figure"] for c in res["claims"]}
    assert figures >= {"Fig. 7", "Fig. 8", "Fig. 9", "Fig. 10", "Fig. 11", "Fig. 12", "Fig. 13"}
    assert len(res["claims"]) == len(CLAIMS)
    with open(out / "claims.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(CLAIMS)
    assert set(rows[0]) == {"id", "figure", "claim", "measured", "verdict", "measured_paper", "verdict_paper", "reason"}
    for r in rows:  # every verdict comes with the numbers it was decided on (issue 17: no pre-written reasons pinned)
        assert r["measured"] and r["verdict"] in VERDICTS and r["verdict_paper"] in VERDICTS


def test_page_is_self_contained(report):
    out, _ = report
    page = (out / "index.html").read_text(encoding="utf-8")
    assert not re.search(r"""(src|href)=["']https?://""", page)
    imgs = re.findall(r'<img src="([^"]{0,30})', page)
    assert len(imgs) >= 10 and all(s.startswith("data:image/") for s in imgs)
    assert "image/gif" in page  # the swing-up animation
    for needle in ('id="claims"', 'id="errata"', 'id="certificates"', 'id="real"', "<footer>"):
        assert needle in page


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


@pytest.mark.skipif(
    CHROMIUM is None, reason="Chromium is not installed (Debian package 'chromium'); .ci/run installs it when apt can"
)
def test_report_renders_in_a_real_browser(report, tmp_path):
    out, _ = report
    url = (out / "index.html").resolve().as_uri()
    dom = subprocess.run(
        [
            CHROMIUM,
            *FLAGS,
            f"--user-data-dir={tmp_path / 'u1'}",
            "--virtual-time-budget=10000",
            "--enable-logging=stderr",
            "--v=0",
            "--dump-dom",
            url,
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    m = re.search(r'data-images="(\d+)/(\d+)"', dom.stdout)
    assert m, dom.stderr[-2000:]
    ok, total = int(m.group(1)), int(m.group(2))
    assert total >= 13 and ok == total  # every figure decoded with a non-zero size, the 3 real-data overlays too
    console_errors = [ln for ln in dom.stderr.splitlines() if "CONSOLE" in ln and ("Uncaught" in ln or "Error" in ln)]
    assert not console_errors, console_errors
    shot = tmp_path / "report.png"
    subprocess.run(
        [
            CHROMIUM,
            *FLAGS,
            f"--user-data-dir={tmp_path / 'u2'}",
            "--window-size=1280,2400",
            f"--screenshot={shot}",
            url,
        ],
        capture_output=True,
        timeout=120,
    )
    assert shot.stat().st_size > 50_000


def _snapshot(d):
    return {p.relative_to(d): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_a_refused_or_interrupted_run_leaves_the_old_report_whole(report, monkeypatch):
    """Issue 17: arguments are checked before any work; an interrupted run changes nothing; nothing is left aside."""
    from furutalab import ParameterError
    from furutalab.paper import report as rp

    out, _ = report
    before = _snapshot(out)
    with pytest.raises(ParameterError, match="seeds must be >= 1"):
        reproduce(out, seeds=0, progress=False)

    def interrupted(*args, **kwargs):
        (args[0]).mkdir(parents=True)
        (args[0] / "fig07_initial.png").write_bytes(b"half")
        raise KeyboardInterrupt

    monkeypatch.setattr(rp, "compute", interrupted)
    with pytest.raises(KeyboardInterrupt):
        reproduce(out, seeds=2, progress=False)
    assert _snapshot(out) == before
    assert not [p for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.tmp")]


def test_a_second_run_into_the_same_directory_is_refused(tmp_path):
    from furutalab import ParameterError
    from furutalab.paper.report import _locked

    out = tmp_path / "rep"
    with _locked(out), pytest.raises(ParameterError, match="another furutalab run is writing"):
        reproduce(out, seeds=1, quick=True, progress=False)


def test_reproduce_is_deterministic(report, tmp_path):
    """Issue 17, what must keep holding: the same run twice gives the same files, apart from the run time."""
    out, res = report
    again = reproduce(tmp_path / "again", seeds=2, quick=True, progress=False)
    a, b = ({k: v for k, v in doc.items() if k != "run_time_s"} for doc in (res, again))
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    assert (tmp_path / "again" / "claims.csv").read_bytes() == (out / "claims.csv").read_bytes()
    for fig in sorted((out / "figures").glob("*.png")):
        assert (tmp_path / "again" / "figures" / fig.name).read_bytes() == fig.read_bytes(), fig.name


def test_every_rig_section_is_computed_at_report_time(report):
    """The "Every rig" matrix: every rig x controller x task, computed (success rates are fractions of the runs,
    the arm's excursion a measured number), and rendered on the page."""
    from furutalab.paper.report import EVERY_RIG_RUNS
    from furutalab.tune.matrix import CONTROLLERS, RIGS, TASKS

    out, res = report
    rows = res["every_rig"]
    assert [(r["rig"], r["controller"], r["task"]) for r in rows] == [
        (g, c, t) for g in RIGS for c in CONTROLLERS for t in TASKS
    ]
    n = EVERY_RIG_RUNS[True]
    for r in rows:
        assert round(r["success"] * n) == pytest.approx(r["success"] * n) and r["theta_max"] > 0
        if r["task"] == "balance 0.2":
            assert r["catch_median_s"] is None
        elif r["success"] > 0:  # a successful swing-up was caught
            assert 0 < r["catch_median_s"] < 8.0
    page = (out / "index.html").read_text(encoding="utf-8")
    assert 'id="every-rig"' in page and "shipped design qube-servo-3-identified--ofsmc_do.toml" in page
