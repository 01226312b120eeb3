"""Energy swing-up, supervisor and catch (docs/swingup.md)."""

import numpy as np
import pytest

from furutalab import ParameterError, Scenario, Tap, simulate
from furutalab.control.swingup import SwingUpDesign, build_swingup, design, pendulum_energy
from furutalab.paper.experiments import run_experiment, swingup_metrics
from furutalab.plant.rig import Rig


def test_default_gains_are_design_note_d1(paper):
    sw = design(paper)
    assert sw.k_E == pytest.approx(200.0)  # (rad/s^2)/J
    assert sw.a_max == pytest.approx(0.44 * 9.81 / 0.29)  # n = R a_max / g = 0.44 -> 14.9 rad/s^2


def test_energy_law_raises_energy_monotonically(paper):
    """Swing-up law only (no arm PD, start bias, barrier or catch), nominal plant:
    dE/dt = -m l R cos(phi) phi' theta'' + m l^2 sin cos theta'^2 phi'. The controlled part is >= 0 by
    construction; check it sample by sample."""
    p = paper.replace(b_p=0.0)
    sw = design(p, k_theta=0.0, k_theta_dot=0.0, catch_angle=1e-12, fall_angle=1.0, kick=0.0, theta_max=1e3)
    ctrl = build_swingup("lq", p, swing=sw)
    r = simulate(p, ctrl, Scenario(x0=(0, np.pi - 0.05, 0, 0), t_final=2.0, fall_angle=None))
    assert np.max(np.abs(r.u)) < 4.0  # no saturation in this window
    x = r.x
    E = pendulum_energy(p, x[:, 1], x[:, 3])
    neglected = p.m * p.l**2 * np.sin(x[:, 1]) * np.cos(x[:, 1]) * x[:, 2] ** 2 * x[:, 3]
    controlled = E - np.concatenate([[0.0], np.cumsum(0.5 * (neglected[1:] + neglected[:-1]) * 1e-3)])
    # Within a sample where phi' cos(phi) changes sign the held torque briefly pumps the wrong way (ZOH of a
    # sign law), so single samples may lose ~dt |dE/dt|; the controlled energy never falls more than 0.5 % of
    # 2 m g l below its running maximum
    loss = np.maximum.accumulate(controlled) - controlled
    assert np.max(loss) < 0.005 * 2 * p.m * p.g * p.l
    assert E[-1] > E[0] + 0.5 * 2 * p.m * p.g * p.l  # more than half-way up in 2 s


def test_nominal_swingup_catches_and_balances(paper):
    r = simulate(
        paper, build_swingup("ofsmc_do", paper), Scenario(x0=(0, np.pi + 0.02, 0, 0), t_final=8.0, fall_angle=None)
    )
    m = swingup_metrics(r)
    assert m["success_rate"] == 1.0 and m["mode_switches"] == 1.0
    assert m["catch_time_s"] < 6.0 and np.max(np.abs(r.u)) <= 4.0


def test_rig_20_seeds_catch_and_balance_within_6s():
    res = run_experiment("fig13_rig_swingup", controllers=["ofsmc_do"], seeds=20)
    m = res.metrics["ofsmc_do"]
    assert m["success_rate"] == 1.0  # 20 of 20
    assert m["catch_time_s"] + 3 * res.spread["ofsmc_do"]["catch_time_s"] < 6.0
    assert m["swingup_settle_s"] + 3 * res.spread["ofsmc_do"]["swingup_settle_s"] < 6.0
    assert m["u_peak_nm"] <= 4.0


def test_failed_catch_returns_to_swingup_and_catches_again():
    rig = Rig.preset("paper-rig")
    ctrl = build_swingup("ofsmc_do", rig.params, rig=rig.hardware)
    knock = Tap("pendulum", 5.0, 0.03, 0.02)  # ~7 rad/s kick: the pendulum falls over
    r = simulate(
        rig,
        ctrl,
        Scenario(x0=(0, np.pi - 0.03, 0, 0), t_final=14.0, substeps=5, fall_angle=None, disturbances=(knock,)),
    )
    m = swingup_metrics(r)
    mode = r.signals["mode"]
    assert mode[r.t == 4.9][0] == 1.0  # balancing before the knock
    assert np.any(mode[(r.t > 5.0) & (r.t < 7.0)] == 0.0)  # back to swing-up
    assert m["mode_switches"] >= 3 and m["success_rate"] == 1.0  # and caught again


def test_swingup_validation():
    with pytest.raises(ParameterError, match="fall_angle must exceed catch_angle"):
        SwingUpDesign(k_E=1.0, a_max=1.0, catch_angle=0.5, fall_angle=0.4)
    with pytest.raises(ParameterError, match="k_E must be"):
        SwingUpDesign(k_E=-1.0, a_max=1.0)


def test_animation_gif(tmp_path, paper):
    from PIL import Image

    from furutalab.viz.animate import animate

    r = simulate(paper, build_swingup("lq", paper), Scenario(x0=(0, np.pi - 0.05, 0, 0), t_final=1.0, fall_angle=None))
    out = animate(r, tmp_path / "a.gif", fps=10)
    with Image.open(out) as im:
        assert im.n_frames == 11 and im.size[0] > 100  # 1 s at 10 frames/s, both ends included
    with pytest.raises(ParameterError, match="must end in .gif"):
        animate(r, tmp_path / "a.mp4")
