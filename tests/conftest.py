"""Shared fixtures."""

from __future__ import annotations

import matplotlib
import pytest

matplotlib.use("Agg")

from furutalab import BuiltinController, PendulumParams  # noqa: E402


@pytest.fixture(scope="session")
def paper() -> PendulumParams:
    """Table 1 of Choi & Kim (2003)."""
    return PendulumParams.preset("paper")


@pytest.fixture
def zero_controller() -> BuiltinController:
    """A built-in controller with no blocks: u = 0."""
    return BuiltinController("zero", [], dt=1e-3, sensor="encoders")
