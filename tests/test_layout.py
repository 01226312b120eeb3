"""The declared layouts of the packed vectors (furutalab.numerics.layout): every layout tiles its vector, the builders
fill exactly the declared fields, and the compiled kernels read each field where it is declared."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import furutalab as fl
from furutalab.control import blocks
from furutalab.control.controllers import program_layout
from furutalab.control.swingup import build_swingup
from furutalab.errors import DimensionError, ParameterError
from furutalab.numerics.layout import Layout
from furutalab.plant import model
from furutalab.plant.friction import ArmFriction
from furutalab.plant.layouts import EFFECTS, PAYLOAD, PLANT, RIG
from furutalab.plant.model import coriolis_matrix, gravity_vector, mass_matrix, plant_vector, rhs
from furutalab.plant.params import PendulumParams
from furutalab.plant.rig import Rig, RigParams, WaterTip, actuator_tuple, dac, rig_vector, sense
from furutalab.plant.rig_effects import Cable, DeadBand, EndStops, PendulumFriction, joint_torques
from furutalab.sim.engine import PLANT_ARRAY, plant_array

DECLARED = {
    "plant": PLANT,
    "payload": PAYLOAD,
    "effects": EFFECTS,
    "rig": RIG,
    "engine plant": PLANT_ARRAY,
    "registers": blocks.REGISTERS,
    "registers (6 outputs)": blocks.registers(6),
    "swing-up": blocks.SWING,
    "sensor filter": blocks.LPF,
    "torque limit": blocks.SAT,
    "friction compensation": blocks.FC,
    "selector": blocks.SELECT,
    "OFSMC header": blocks.OFSMC_HEAD,
    "OFSMC pendulum": blocks.ofsmc_layout(1, 2, 2, True),
    "OFSMC general": blocks.ofsmc_layout(2, 3, 4, False),
    "DOB": blocks.dob_layout(3, 5),
    "state feedback": blocks.state_fb_layout(4),
    "table": blocks.table_layout(3),
    "velocity PI": blocks.vel_pi_layout(2),
    "program": program_layout("controller parameters", [10, 0, 3]),
}


@pytest.fixture(scope="module")
def paper() -> PendulumParams:
    return PendulumParams.preset("paper")


@pytest.mark.parametrize("name", sorted(DECLARED))
def test_every_layout_tiles_its_vector(name):
    lay = DECLARED[name]
    spans = lay.spans()
    assert spans[0][1] == 0 and spans[-1][2] == lay.size
    for (_, _, stop), (_, start, _) in zip(spans[:-1], spans[1:], strict=True):
        assert stop == start  # contiguous: no gap, no overlap
    names = [n for n, _, _ in spans]
    assert len(set(names)) == len(names)
    for n, a, b in spans:
        assert lay.slice(n) == slice(a, b)


def test_layout_refuses_overlapping_or_bad_fields():
    with pytest.raises(ParameterError, match="unique"):
        Layout("v", (("a", 1), ("a", 2)))
    with pytest.raises(ParameterError, match="integer size >= 0"):
        Layout("v", (("a", -1),))
    with pytest.raises(ParameterError, match="no field 'b'"):
        Layout("v", (("a", 1),)).offset("b")
    lay = Layout("v", (("a", 1), ("b", 2)))
    with pytest.raises(DimensionError, match="missing fields \\['b'\\]"):
        lay.pack({"a": 1.0})
    with pytest.raises(DimensionError, match="'b' must have 2 entries, got 3"):
        lay.pack({"a": 1.0, "b": [1, 2, 3]})
    with pytest.raises(DimensionError, match="unexpected \\['c'\\]"):
        lay.pack({"a": 1.0, "b": [1, 2], "c": 0.0})


def test_the_module_constants_are_the_declared_offsets():
    assert PLANT.offsets(
        "J_arm", "b_p", "fric_kind", "tau_stick"
    ) == (model.P_JARM, model.P_BP, model.P_FRIC_KIND, model.P_TAUSTICK)
    from furutalab.plant import rig, rig_effects

    assert (
        RIG.offset("seed"), RIG.offset("payload.on"), RIG.offset("payload.b_slosh"), RIG.size
    ) == (rig.R_SEED, rig.R_PAY, rig.R_BS, rig.RIG_SIZE)  # fmt: skip
    assert (RIG.offset("effects.on"), RIG.offset("effects.db_comp")) == (rig_effects.R_EXTRA, rig_effects.R_DBC)
    assert blocks.SW_KE == blocks.SWING.offset("k_E") == PLANT.size
    assert blocks.SWING.offset("P") == blocks.SW_P and blocks.SWING.field_size("P") == 16


def test_the_c_export_uses_the_declared_registers():
    """The C template's register numbers are those of :data:`furutalab.control.blocks.REGISTERS`."""
    import furutalab.codegen

    text = (Path(furutalab.codegen.__file__).parent / "templates" / "furuta_ctrl.c.j2").read_text()
    defines = dict(re.findall(r"#define (REG_\w+) (\d+)", text))
    assert defines and {k: int(v) for k, v in defines.items()} == {k: getattr(blocks, k) for k in defines}



def test_the_c_template_reads_block_parameters_through_the_layouts():
    """No fixed parameter offset is a literal in the C template: the swing-up, plant, OFSMC header, friction
    compensator, torque limit, sensor filter and velocity PI fields are rendered from their layouts (only the
    design-sized state feedback and table compute theirs from the block's sizes)."""
    import furutalab.codegen

    text = (Path(furutalab.codegen.__file__).parent / "templates" / "furuta_ctrl.c.j2").read_text()
    literal = re.findall(r"P\((?:q|p0) \+ \d+\)", text)
    assert not literal, literal
    assert "{{ sw.a_brake }}" in text and "{{ of.rho0 }}" in text and "{{ pl.J_arm }}" in text


def test_the_rendered_swing_up_reads_its_fields_where_declared(tmp_path, paper):
    """In the C of a swing-up controller, the braking curve reads theta_max and a_brake at the offsets
    blocks.SWING declares (relative to the end of its plant vector)."""
    from furutalab.codegen.c import export_c
    from furutalab.control.swingup import build_swingup

    export_c(build_swingup("lq", paper, shipped=False), tmp_path)
    c = (tmp_path / "furuta_ctrl.c").read_text()
    q = blocks.SWING.offset("a_brake") - PLANT.size, blocks.SWING.offset("theta_max") - PLANT.size
    assert f"P(q + {q[0]}) * fmax_(P(q + {q[1]}) - th" in c

def test_plant_vector_fills_the_declared_fields(paper):
    fr = ArmFriction("karnopp", T_c=0.1, T_s=0.15, v_stick=2e-3)
    f = PLANT.unpack(plant_vector(paper, fr))
    assert {k: f[k] for k in ("J_arm", "J_pen", "m", "R", "l", "c", "g", "b_p")} == {
        k: getattr(paper, k) for k in ("J_arm", "J_pen", "m", "R", "l", "c", "g", "b_p")
    }
    assert f == {**f, **fr.plant_fields()}
    assert PLANT.pack(f).tolist() == plant_vector(paper, fr).tolist()  # round trip
    lin = fl.linearize(paper)
    e = PLANT_ARRAY.unpack(plant_array(lin))
    assert e["kind"] == 1.0 and np.array_equal(e["A"], lin.A.ravel()) and np.array_equal(e["Bd"], lin.Bd.ravel())
    assert not e["plant"].any()


def test_rig_vector_fills_the_declared_fields(paper):
    hw = RigParams(
        actuator="voltage", dac_bits=10, encoder_counts=(2048, 1024), noise_std=1e-4, cable=Cable(0.01, 0.2),
        stops=EndStops(2.0, 4.0, 0.6), pendulum_friction=PendulumFriction(1e-4), deadband=DeadBand(0.01, 0.005),
    )  # fmt: skip
    rv = rig_vector(hw, 9, WaterTip(), paper)
    f = RIG.unpack(rv)
    assert (f["mode"], f["K_t"], f["K_b"], f["R_a"], f["L_a"]) == (2.0, hw.K_t, hw.K_b, hw.R_a, hw.L_a)
    assert (f["I_max"], f["V_s"], f["tau_current"], f["noise"], f["delay"], f["seed"]) == (
        hw.I_max, hw.V_s, hw.tau_current, hw.noise_std, 1.0, 9.0
    )  # fmt: skip
    assert f["dac_step"] == 2 * hw.torque_limit / 2**10
    assert (f["enc_theta"], f["enc_phi"]) == (2 * np.pi / 2048, 2 * np.pi / 1024)
    assert PAYLOAD.unpack(f["payload"]) == WaterTip().fields(paper)
    e = EFFECTS.unpack(f["effects"])
    assert (e["on"], e["k_cable"], e["theta_rest"], e["stop"], e["k_stop"]) == (1.0, 0.01, 0.2, 2.0, 4.0)
    assert (e["T_pen"], e["v_eps_pen"], e["db_width"], e["db_comp"]) == (1e-4, 0.01, 0.01, 0.005)
    assert e["d_stop"] == EndStops(2.0, 4.0, 0.6).damping(paper.E - paper.F**2 / paper.G)
    assert RIG.pack(f).tolist() == rv.tolist()
    assert not RIG.unpack(rig_vector(RigParams.ideal(), 0))["payload"].any()


def _block_layout(code: int, par: np.ndarray) -> Layout:
    if code == blocks.BLK_OFSMC:
        h = blocks.OFSMC_HEAD.unpack(par[: blocks.OF_HEADER])
        return blocks.ofsmc_layout(int(h["m"]), int(h["p"]), int(h["nw"]), h["ext"] > 0.5)
    if code == blocks.BLK_DOB:
        return blocks.dob_layout(int(par[0]), int(par[1]))
    if code == blocks.BLK_STATE_FB:
        return blocks.state_fb_layout(int(par[0]))
    fixed = {blocks.BLK_LPF: blocks.LPF, blocks.BLK_SWING: blocks.SWING, blocks.BLK_SAT: blocks.SAT}
    return {**fixed, blocks.BLK_FC: blocks.FC, blocks.BLK_SELECT: blocks.SELECT}[code]


@pytest.mark.parametrize("name", ["lq", "ofsmc_do_fc", "lq_do", "swing-up"])
@pytest.mark.parametrize("on_rig", [False, True])
def test_every_block_parameter_vector_is_its_layout(paper, name, on_rig):
    """Each block's parameters have exactly its layout's size and survive unpack/pack; the program's offsets are
    those of its layout."""
    rig = Rig.preset("paper-rig") if on_rig else None
    if name == "swing-up":
        c = build_swingup("ofsmc_do", paper, rig=None if rig is None else rig.hardware)
    else:
        c = fl.build(name, paper, rig=rig)
    for i, b in enumerate(c.blocks):
        lay = _block_layout(b.code, b.par)
        assert b.par.size == lay.size
        assert np.array_equal(lay.pack(lay.unpack(b.par)), b.par)
        assert np.array_equal(c.par[c.par_layout.slice(str(i))], b.par)
    assert c.poff.tolist() == [c.par_layout.offset(str(i)) for i in range(len(c.blocks))]


# ------------------------------------------------------------------------ the kernels read the declared fields
MECH = ("J_arm", "J_pen", "m", "R", "l", "c", "g", "b_p")


def _accel_numpy(p: PendulumParams, x: np.ndarray, u: float) -> np.ndarray:
    """Eq. (1) solved with the numpy matrices (mass_matrix, coriolis_matrix, gravity_vector), not the kernels."""
    rhs_ = np.array([u, 0.0]) - coriolis_matrix(p, x) @ x[2:] - gravity_vector(p, x[1])
    return np.linalg.solve(mass_matrix(p, x[1]), rhs_)


@pytest.mark.parametrize("field", MECH)
def test_the_plant_kernel_reads_each_parameter_at_its_declared_offset(paper, field):
    """Perturbing one declared field of the plant vector moves the compiled model's accelerations exactly as the
    named parameter moves the numpy model's (central differences)."""
    paper = paper.replace(b_p=5e-4)  # every parameter non-zero
    x = np.array([0.2, 0.4, -0.7, 1.1])
    u, h = 0.3, 1e-6
    pv = plant_vector(paper)
    o = PLANT.offset(field)
    fd_kernel = np.zeros(4)
    for sign in (1.0, -1.0):
        v = pv.copy()
        v[o] += sign * h * max(abs(pv[o]), 1e-3)
        out = np.empty(4)
        rhs(x, u, 0.0, v, out)
        fd_kernel += sign * out
    step = h * max(abs(getattr(paper, field)), 1e-3)
    up = _accel_numpy(paper.replace(**{field: getattr(paper, field) + step}), x, u)
    down = _accel_numpy(paper.replace(**{field: getattr(paper, field) - step}), x, u)
    np.testing.assert_allclose(fd_kernel[2:], up - down, rtol=1e-5, atol=1e-9)
    assert np.all(fd_kernel[:2] == 0.0)


def test_the_rig_kernels_read_the_declared_fields(paper):
    """Each rig kernel reacts to its own declared fields only."""
    base = RIG.unpack(rig_vector(RigParams.ideal(), 0))
    vals = {"mode": 1.0, "K_t": 0.2, "K_b": 0.3, "R_a": 4.0, "L_a": 1e-3, "I_max": 5.0, "V_s": 12.0}
    vals["tau_current"] = 2e-4
    a = actuator_tuple(RIG.pack({**base, **vals}))
    assert a == tuple(vals[n] for n in ("mode", "K_t", "K_b", "R_a", "L_a", "I_max", "V_s", "tau_current"))
    y = np.empty(2)
    sense(np.array([0.1234, 0.5678, 0, 0, 0, 0, 0]), RIG.pack({**base, "enc_theta": 0.01}), 0, 0, y)
    assert y.tolist() == [np.floor(12.34 + 0.5) * 0.01, 0.5678]  # the arm's encoder only
    sense(np.array([0.1234, 0.5678, 0, 0, 0, 0, 0]), RIG.pack({**base, "enc_phi": 0.01}), 0, 0, y)
    assert y.tolist() == [0.1234, np.floor(56.78 + 0.5) * 0.01]
    lim = {"K_t": 1.0, "I_max": 1.0}
    assert dac(0.1234, RIG.pack({**base, **lim, "dac_step": 0.01})) == np.floor(12.34 + 0.5) * 0.01
    assert dac(2.0, RIG.pack({**base, "K_t": 0.5, "I_max": 2.0})) == 1.0  # the limit K_t I_max
    eff = EFFECTS.unpack(base["effects"])
    rv = RIG.pack({**base, "effects": EFFECTS.pack({**eff, "k_cable": 0.5, "theta_rest": 0.1})})
    assert joint_torques(0.3, 0.0, 0.0, rv) == (-0.5 * (0.3 - 0.1), 0.0)
    rv = RIG.pack({**base, "effects": EFFECTS.pack({**eff, "T_pen": 0.2, "v_eps_pen": 0.01})})
    assert joint_torques(0.3, 0.0, 1.0, rv) == (0.0, -0.2 * np.tanh(100.0))
    rv = RIG.pack({**base, **lim, "effects": EFFECTS.pack({**eff, "db_width": 0.1})})
    assert dac(0.05, rv) == 0.0 and dac(0.3, rv) == pytest.approx(0.2)


def test_the_friction_kernel_reads_the_declared_fields(paper):
    fr = ArmFriction("karnopp", T_c=0.1, T_s=0.15, v_eps=0.02, v_stick=2e-3, tau_stick=3e-3)
    got = model.friction_tuple(plant_vector(paper, fr))
    assert got == tuple(fr.plant_fields()[n] for n in ("fric_kind", "T_c", "T_s", "v_eps", "v_stick", "tau_stick"))


def test_the_swing_up_block_reads_its_torque_limit_where_declared(paper):
    """Shrinking the declared ``torque_limit`` field of the swing-up block's parameters bounds its torque."""
    c = build_swingup("lq", paper)
    i = [b.code for b in c.blocks].index(blocks.BLK_SWING)
    o = int(c.poff[i]) + blocks.SWING.offset("torque_limit")
    c.par[o] = 1e-3
    c.reset()
    us = [c.step(k * c.dt, np.array([0.0, np.pi - 0.3, 0.0, 0.0])) for k in range(20)]
    assert abs(c.signals()["u_swing"]) <= 1e-3 and max(abs(u) for u in us) <= 1e-3 + 1e-12
