"""Rig files (furutalab.plant.rig_file): a rig named by a preset or read from a file, in tune, run, design files
and campaign specs; one-line errors for a bad file."""

import json

import pytest

from furutalab import ParameterError
from furutalab.cli import main
from furutalab.hw.unknown_rig import draw_rig
from furutalab.plant.rig import Rig, rig_names
from furutalab.plant.rig_file import load_rig, rig_from_dict, save_rig


@pytest.mark.parametrize("name", rig_names())
def test_every_preset_and_a_drawn_rig_round_trip_through_a_file(name, tmp_path):
    for rig in (Rig.preset(name), draw_rig(3, name)):
        assert rig_from_dict(json.loads(json.dumps(rig.to_dict()))) == rig
        assert load_rig(save_rig(rig, tmp_path / f"{name}.json")) == rig


def test_a_base_and_values_file_is_the_preset_with_the_values(tmp_path):
    p = tmp_path / "r.json"
    p.write_text(json.dumps({"base": "qube-servo-3", "values": {"k_cable": 0.002, "theta_rest": 0.1}}))
    rig = load_rig(p)
    assert rig.hardware.cable.stiffness == 0.002 and rig.params == Rig.preset("qube-servo-3").params


def test_a_changed_file_is_read_again(tmp_path):
    p = save_rig(Rig.preset("paper-rig"), tmp_path / "r.json")
    assert load_rig(p) == Rig.preset("paper-rig")
    save_rig(Rig.preset("qube-servo-2"), p)
    assert load_rig(p) == Rig.preset("qube-servo-2")


def _bad_files(tmp_path):
    good = Rig.preset("paper-rig").to_dict()
    neg = json.loads(json.dumps(good))
    neg["params"]["m"] = -1.0
    extra = json.loads(json.dumps(good))
    extra["hardware"]["cable"] = {"stiffness": 1.0, "twist": 2.0}
    return {
        "missing.json": (None, "does not exist"),
        "notjson.json": ("{", "is not JSON"),
        "preset-only.json": ({"values": {}, "provenance": {}}, "needs a 'rig' table"),
        "negative.json": ({"rig": neg}, "PendulumParams.m must be > 0"),
        "unknown.json": ({"rig": extra}, "twist"),
        "badbase.json": ({"base": "my-rig", "values": {}}, "base must be a preset"),
    }


def test_a_bad_rig_file_is_one_line_naming_the_argument(tmp_path):
    for name, (content, match) in _bad_files(tmp_path).items():
        p = tmp_path / name
        if content is not None:
            p.write_text(content if isinstance(content, str) else json.dumps(content))
        with pytest.raises(ParameterError, match=match) as e:
            load_rig(p, "--rig")
        assert str(e.value).startswith("--rig") and "\n" not in str(e.value), name
    with pytest.raises(ParameterError, match="a rig preset of .* or a rig file"):
        load_rig("my-rig", "--rig")


@pytest.mark.parametrize("argv", [["tune", "--swingup"], ["run", "--device", "sim", "--duration", "1"]])
def test_cli_refuses_a_bad_rig_file_in_one_line_before_any_work(argv, tmp_path, capsys):
    bad = tmp_path / "preset.json"
    bad.write_text(json.dumps({"values": {}, "provenance": {}}))
    out = tmp_path / "design.toml"
    extra = ["--out", str(out)] if argv[0] == "tune" else []
    assert main([*argv, "--rig", str(bad), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert "--rig" in err and "needs a 'rig' table" in err and len(err.splitlines()) == 1, err
    assert not out.exists()


def test_a_design_file_names_its_rig_file(tmp_path):
    from furutalab.tune.design_file import Design, load_design, save_design

    rig = draw_rig(2, "paper-rig")
    path = save_rig(rig, tmp_path / "rig.json")
    d = load_design(save_design(Design(str(path), "lq"), tmp_path / "d.toml"))
    assert d.rig == str(path) and d.rig_model() == rig


def test_a_campaign_on_a_rig_file_runs_as_on_its_preset(tmp_path):
    """The spec's plant, a file relative to the spec's folder: the radius search on it is the preset's, exactly."""
    from furutalab.campaign.analysis import uncertainty_radius
    from furutalab.campaign.spec import load_spec

    save_rig(Rig.preset("paper-rig"), tmp_path / "rig.json")
    (tmp_path / "c.toml").write_text('plant = "rig.json"\ncontrollers = ["lq"]\nt_final = 0.5\nsamples = 1\n'
                                     'initial = {phi = 0.05}\nuncertainty = {J_pen = {relative = 0.1}}\n')  # fmt: skip
    spec = load_spec(tmp_path / "c.toml")
    assert spec.plant == str((tmp_path / "rig.json").resolve())
    kw = {"target": 0.9, "samples": 30, "r_max": 0.5, "tol": 0.2}
    a = uncertainty_radius(spec.data, "lq", **kw)
    b = uncertainty_radius({**spec.data, "plant": "paper-rig"}, "lq", **kw)
    assert a["steps"] == b["steps"] and a["radius"] == b["radius"]
    (tmp_path / "bad.toml").write_text('plant = "nope.json"\ncontrollers = ["lq"]\n')
    with pytest.raises(ParameterError, match="campaign spec: plant: the rig file .* does not exist"):
        load_spec(tmp_path / "bad.toml")
