"""``furutalab identify --out DIR`` replaces its files together: an interruption before the last one is written
leaves the previous run's files as they were, and no temporary file behind (issue 25, item 7)."""

from __future__ import annotations

import pytest

from furutalab.cli import main


@pytest.mark.slow
def test_identify_interrupted_leaves_the_old_files(tmp_path, monkeypatch):
    out = tmp_path / "id"
    out.mkdir()
    (out / "identification.json").write_text("old\n")
    (out / "notes.txt").write_text("the user's\n")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("furutalab.viz.plots.plot_identification", interrupted)
    assert main(["identify", "--out", str(out)]) == 130
    assert sorted(p.name for p in out.iterdir()) == ["identification.json", "notes.txt"]  # no ident_*.csv, no temp
    assert (out / "identification.json").read_text() == "old\n"
    monkeypatch.undo()
    assert main(["identify", "--out", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    csv = ["ident_free_oscillation.csv", "ident_staircase.csv", "ident_tsp.csv"]
    assert names == [*csv, "identification.json", "identification.png", "notes.txt"], names
    assert (out / "identification.json").read_text().startswith("{")
