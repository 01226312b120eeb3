"""The compiled loops give the same bits as before their arguments became bundles (issue 25).

The digests below were recorded by running this file's cases (``python tests/test_engine_bits.py``) on the
engine with positional arguments (commit 103ffe3), on this machine's numba and CPU. The two swing-up cases were
recorded again on the positional engine after the swing-up block itself changed (its trig became the engine's
own kernels, and the catch waits for the arm's rate to be inside the braking curve), and the two cases of the
identified QUBE-Servo 3 after its preset was identified again (its end-stop contact), each before the bundles
were merged. Those two were recorded once more after the preset's third identification (issue 29's motor and
cable-return fits) and once more after its fourth (a friction law whose Coulomb term fits to zero counts as the
viscous law), both times on the bundled engine, whose other cases still give the positional engine's bits.
The loops' arithmetic was not to change with the way their arguments are passed, so every case must give
exactly those bits: states, measurements, torques, every logged signal and the status. A different numba or CPU
may round differently (fast math lets LLVM contract into FMA where it sees fit), so there the comparison is
skipped with the reason.
"""

from __future__ import annotations

import hashlib
import json
import math
import platform
import sys
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
import pytest

import furutalab as fl
from furutalab.plant.disturbances import Step, Tap
from furutalab.plant.friction import ArmFriction
from furutalab.plant.rig import Rig, WaterTip

RECORDED_ON = {"numba": "0.68.1", "machine": "x86_64"}


def _digest(res: Any) -> str:
    h = hashlib.sha256()
    for a in (res.x, res.y, res.u, *(res.signals[k] for k in sorted(res.signals))):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    h.update(repr(res.status).encode())
    return h.hexdigest()[:24]


def _paper() -> fl.PendulumParams:
    return fl.PendulumParams.preset("paper")


def _sc(**kw: Any) -> fl.Scenario:
    base = {"x0": (0.0, 0.3, 0.0, 0.0), "t_final": 1.5}
    return fl.Scenario(**{**base, **kw})


def _taps() -> tuple[Any, ...]:
    return (Tap("pendulum", 0.5, 0.004), Step("arm", 0.8, 0.05, 1.1))


def _rig(name: str, ctrl: str, payload: bool = False) -> Any:
    rig = Rig.preset(name)
    if payload:
        rig = Rig(rig.params, rig.hardware, payload=WaterTip())
    return fl.simulate(rig, fl.build(ctrl, rig.params, rig=rig), _sc(substeps=10, disturbances=_taps()))


def _swing(rig_name: str | None) -> Any:
    from furutalab.control.swingup import build_swingup

    sc = _sc(x0=(0.0, math.pi - 0.05, 0.0, 0.0), t_final=3.0, substeps=10, fall_angle=None)
    if rig_name is None:
        return fl.simulate(_paper(), build_swingup("lq", _paper()), sc)
    rig = Rig.preset(rig_name)
    return fl.simulate(rig, build_swingup("lq", rig.params, rig=rig.hardware), sc)


def _python_ctrl() -> Any:
    class Pd:
        def reset(self) -> None:
            pass

        def step(self, t: float, y: Any) -> float:
            return float(2.0 * y[0] + 30.0 * y[1])

    return fl.simulate(_paper(), Pd(), _sc(t_final=0.3))


def _batch(plants: Any, ctrl: Any, **kw: Any) -> Any:
    x0 = np.array([[0.0, 0.3, 0.0, 0.0], [0.1, -0.2, 0.0, 0.5], [0.0, 1.4, 0.0, 0.0]])
    return fl.simulate_batch(plants, ctrl, _sc(disturbances=_taps()), x0=x0, record_every=3, **kw)


def _batch_rig(name: str, ctrl: str, payload: bool = False) -> Any:
    rig = Rig.preset(name)
    if payload:
        rig = Rig(rig.params, rig.hardware, payload=WaterTip())
    rigs = [Rig(rig.params.perturb(s, 0.1), rig.hardware, rig.payload) for s in range(3)]
    c = fl.build(ctrl, rig.params, rig=rig)
    x0 = np.array([[0.0, 0.3, 0.0, 0.0], [0.1, -0.2, 0.0, 0.5], [0.0, 1.4, 0.0, 0.0]])
    return fl.simulate_batch(rigs, c, _sc(substeps=10, disturbances=_taps()), x0=x0, seeds=[3, 5, 7])


CASES: dict[str, Callable[[], Any]] = {
    "simulate nominal lq (run_one_lq)": lambda: fl.simulate(_paper(), fl.build("lq", _paper()), _sc()),
    "simulate nominal ofsmc_do (run_one_fast)": lambda: fl.simulate(
        _paper(), fl.build("ofsmc_do", _paper()), _sc(disturbances=_taps())
    ),
    "simulate karnopp ofsmc_do_fc (run_one)": lambda: fl.simulate(
        _paper(), fl.build("ofsmc_do_fc", _paper()), _sc(disturbances=_taps()), friction=ArmFriction()
    ),
    "simulate linear lq (run_one)": lambda: fl.simulate(fl.linearize(_paper()), fl.build("lq", _paper()), _sc()),
    "simulate python controller (advance)": _python_ctrl,
    "simulate nominal swing-up": lambda: _swing(None),
    "simulate paper rig lq": lambda: _rig("paper-rig", "lq"),
    "simulate paper rig ofsmc_do": lambda: _rig("paper-rig", "ofsmc_do"),
    "simulate paper rig water tip": lambda: _rig("paper-rig", "ofsmc_do", payload=True),
    "simulate qube-3 identified": lambda: _rig("qube-servo-3-identified", "ofsmc_do"),
    "simulate qube-2 swing-up": lambda: _swing("qube-servo-2"),
    "batch nominal karnopp (run_batch)": lambda: _batch(
        [_paper().perturb(s, 0.2) for s in range(3)], fl.build("ofsmc_do", _paper()), friction=ArmFriction()
    ),
    "batch linear lq (run_batch)": lambda: _batch(fl.linearize(_paper()), fl.build("lq", _paper())),
    "batch qube-3 identified (run_rig_batch)": lambda: _batch_rig("qube-servo-3-identified", "ofsmc_do"),
    "batch paper rig water tip (run_rig_batch)": lambda: _batch_rig("paper-rig", "lq", payload=True),
}

EXPECTED: dict[str, str] = {
    "simulate nominal lq (run_one_lq)": "b56482bcda494e8f0f47bdff",
    "simulate nominal ofsmc_do (run_one_fast)": "7d46b1663a3be69f08dd1724",
    "simulate karnopp ofsmc_do_fc (run_one)": "f3827119a7cb1aa203592cad",
    "simulate linear lq (run_one)": "1cbfc9726868c8df7500cbdc",
    "simulate python controller (advance)": "35cdd2d3bd3d600ee176c853",
    "simulate nominal swing-up": "38a855ce2187f33f28638e91",
    "simulate paper rig lq": "ed0dbecbee170f708db00662",
    "simulate paper rig ofsmc_do": "d2d66ef4ae0201054d930a2c",
    "simulate paper rig water tip": "1e758875268297f49c3c2946",
    "simulate qube-3 identified": "9ce1f53988dc6635cb578faf",
    "simulate qube-2 swing-up": "e0cca86ab1ca013229591b64",
    "batch nominal karnopp (run_batch)": "b71bdb2174eea3bbc6696435",
    "batch linear lq (run_batch)": "a670311bf0ea2115464ba682",
    "batch qube-3 identified (run_rig_batch)": "4c4690b80b47f8c27c32ecee",
    "batch paper rig water tip (run_rig_batch)": "87c8b587e8b076bf74320adc",
}


def _same_platform() -> bool:
    return numba.__version__ == RECORDED_ON["numba"] and platform.machine() == RECORDED_ON["machine"]


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CASES))
def test_loops_give_the_recorded_bits(case: str) -> None:
    if not _same_platform():
        pytest.skip(f"digests recorded with numba {RECORDED_ON['numba']} on {RECORDED_ON['machine']}")
    assert _digest(CASES[case]()) == EXPECTED[case]


if __name__ == "__main__":  # record: python tests/test_engine_bits.py > digests.json
    json.dump({name: _digest(run()) for name, run in CASES.items()}, sys.stdout, indent=1)
