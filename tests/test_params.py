import math

import numpy as np
import pytest

from furutalab import ParameterError, PendulumParams


def test_paper_preset_is_table_1(paper):
    # Table 1 of the paper
    assert (paper.J_arm, paper.J_pen, paper.m, paper.R, paper.l, paper.c) == (
        0.083,
        0.0015,
        0.12,
        0.29,
        0.16,
        0.126,
    )
    assert paper.b_p == 0.0
    # derived constants quoted in docs/ofsmc.md
    assert math.isclose(paper.E, 0.093092, rel_tol=1e-12)
    assert math.isclose(paper.F, 0.005568, rel_tol=1e-12)
    assert math.isclose(paper.G, 0.004572, rel_tol=1e-12)
    assert math.isclose(paper.H, -0.188352, rel_tol=1e-12)
    assert math.isclose(paper.Delta, 3.94614e-4, rel_tol=1e-5)


def test_unknown_preset_names_choices():
    with pytest.raises(ParameterError, match=r"preset must be one of \['paper'\], got 'nope'"):
        PendulumParams.preset("nope")


@pytest.mark.parametrize("field", ["J_arm", "J_pen", "m", "R", "l", "g"])
@pytest.mark.parametrize("value", [0.0, -1.0], ids=["zero", "negative"])
def test_non_positive_physical_values_rejected(paper, field, value):
    with pytest.raises(ParameterError, match=rf"PendulumParams\.{field} must be > 0, got {value}"):
        paper.replace(**{field: value})


@pytest.mark.parametrize("field", ["c", "b_p"])
def test_negative_damping_rejected(paper, field):
    with pytest.raises(ParameterError, match=rf"{field} must be >= 0, got -0.1"):
        paper.replace(**{field: -0.1})


@pytest.mark.parametrize("value", [math.nan, math.inf], ids=["nan", "inf"])
def test_non_finite_rejected(paper, value):
    with pytest.raises(ParameterError, match="J_arm must be finite"):
        paper.replace(J_arm=value)


@pytest.mark.parametrize("value", ["0.1", None, True, [0.1]], ids=["str", "none", "bool", "list"])
def test_wrong_types_rejected(paper, value):
    with pytest.raises(ParameterError, match="m must be a real number, got"):
        paper.replace(m=value)


def test_replace_unknown_field(paper):
    with pytest.raises(ParameterError, match=r"no field\(s\) \['mass'\]"):
        paper.replace(mass=1.0)


def test_frozen(paper):
    with pytest.raises(AttributeError):
        paper.m = 1.0  # type: ignore[misc]


def test_perturb_is_seeded_and_bounded(paper):
    a = paper.perturb(7, 0.2)
    b = paper.perturb(7, 0.2)
    c = paper.perturb(8, 0.2)
    assert a == b
    assert a != c
    for name in ("J_arm", "J_pen", "m", "R", "l", "c"):
        ratio = getattr(a, name) / getattr(paper, name)
        assert 0.8 <= ratio <= 1.2
    assert a.g == paper.g
    assert paper.perturb(np.random.default_rng(1), 0.0) == paper


@pytest.mark.parametrize(
    ("seed", "spread", "msg"),
    [
        (None, 0.1, "seed must be an int"),
        (-1, 0.1, "seed must be >= 0"),
        (1, 1.0, "spread must be < 1"),
        (1, -0.1, "spread must be >= 0"),
    ],
)
def test_perturb_bad_input(paper, seed, spread, msg):
    with pytest.raises(ParameterError, match=msg):
        paper.perturb(seed, spread)


def test_dict_round_trip(paper):
    assert PendulumParams.from_dict(paper.to_dict()) == paper
    with pytest.raises(ParameterError, match="no field"):
        PendulumParams.from_dict({**paper.to_dict(), "x": 1})
