"""The declared parameter layouts of the compiled blocks (issue 17: one schema for builders and kernels)."""

import numpy as np
import pytest

from furutalab import DimensionError, PendulumParams, build
from furutalab.control import blocks as bk


def test_each_layout_declares_as_many_sizes_as_names():
    assert len(bk.ofsmc_sizes.py_func(1, 2, 2, 3)) == len(bk.OFSMC_MATRICES)
    assert len(bk.dob_sizes.py_func(3, 3)) == len(bk.DOB_ARRAYS)
    assert len(bk.LPF_SIZES) == len(bk.LPF_FIELDS)
    assert len(bk.OFSMC_HEADER) == bk.OF_HEADER and len(bk.OFSMC_HEADER) - 1 == bk.OF_VEL


def test_built_parameter_vectors_have_the_declared_lengths():
    """The builders' vectors are exactly as long as the layouts say (header + the sizes)."""
    ctrl = build("ofsmc_do", PendulumParams.preset("paper"))
    of, dob = (b for b in ctrl.blocks if b.code in (bk.BLK_OFSMC, bk.BLK_DOB))
    m, p, nw = (int(of.par[i]) for i in (bk.OF_M, bk.OF_P, bk.OF_NW))
    assert of.par.size == bk.OF_HEADER + sum(bk.ofsmc_sizes.py_func(m, p, nw, p + m))
    ny, nu = int(dob.par[0]), int(dob.par[1])
    assert dob.par.size == len(bk.DOB_HEADER) + sum(bk.dob_sizes.py_func(ny, nu))


def test_pack_refuses_a_wrong_size_or_a_missing_field():
    with pytest.raises(DimensionError, match="'A' must have 4 entries"):
        bk.pack(bk.LPF_FIELDS, {n: np.zeros(s) for n, s in zip(bk.LPF_FIELDS, bk.LPF_SIZES, strict=True)} | {"A": [0]},
                bk.LPF_SIZES)  # fmt: skip
    with pytest.raises(DimensionError, match="missing"):
        bk.pack(bk.LPF_FIELDS, {"A": np.zeros(4)}, bk.LPF_SIZES)


# ------------------------------------------------------------------ the blocks' sizes as compile-time constants
@pytest.mark.parametrize("rig", ["paper-rig", "qube-servo-2", "qube-servo-3"])
@pytest.mark.parametrize("name", ["ofsmc", "ofsmc_do", "ofsmc_do_fc", "lq_do"])
def test_every_built_in_design_has_the_sizes_the_blocks_specialise_for(rig, name):
    """The OFSMC and DOB blocks run the built-in sizes with constant loop bounds: a design that changed them would
    still be right, only slower, so the sizes are checked here."""
    from furutalab import Rig

    r = Rig.preset(rig)
    ctrl = build(name, r.params, rig=r)
    for b in ctrl.blocks:
        if b.code == bk.BLK_OFSMC:
            assert tuple(int(b.par[i]) for i in (bk.OF_M, bk.OF_P, bk.OF_NW)) == bk.OF_PENDULUM and b.par[bk.OF_EXT]
        if b.code == bk.BLK_DOB:
            assert (int(b.par[0]), int(b.par[1])) == bk.DOB_PENDULUM


def _generic_steps():
    """The two blocks' bodies with the sizes as run-time values (the path of any other design), strict as the
    blocks are."""
    from numba import njit

    from furutalab._jit import EXACT

    @njit(**EXACT)
    def of_generic(par, p0, st, s0, sig, g0, y, reg, m, p, nw, ext):
        bk._of_sample(par, p0, st, s0, sig, g0, y, reg, m, p, nw, ext)

    @njit(**EXACT)
    def dob_generic(par, p0, st, s0, sig, g0, y, reg, ny, nu):
        bk._dob_sample(par, p0, st, s0, sig, g0, y, reg, ny, nu)

    return of_generic, dob_generic


def test_the_constant_size_blocks_equal_the_run_time_size_bodies_bit_for_bit():
    """2000 samples of random angles and torques through the OFSMC and DOB blocks, once as compiled for the built-in
    sizes and once with the sizes as run-time values: every state, signal and register bit for bit."""
    from furutalab import Rig

    r = Rig.preset("paper-rig")
    ctrl = build("ofsmc_do", r.params, rig=r)
    of_generic, dob_generic = _generic_steps()
    rng = np.random.default_rng(5)
    runs = [(ctrl.state0.copy(), ctrl._sig.copy(), ctrl._reg.copy()) for _ in range(2)]
    codes = list(ctrl.codes)
    i_of, i_dob = codes.index(bk.BLK_OFSMC), codes.index(bk.BLK_DOB)
    for _ in range(2000):
        y = rng.normal(0.0, 0.3, 4)
        u_app = rng.normal(0.0, 1.0)
        for j, (st, sig, reg) in enumerate(runs):
            reg[bk.REG_Y0 : bk.REG_Y0 + 4] = y
            reg[bk.REG_UAPP] = u_app
            reg[bk.REG_U] = 0.0
            args = (ctrl.par, ctrl.poff[i_of], st, ctrl.soff[i_of], sig, ctrl.goff[i_of], reg, reg)
            bk._blk_ofsmc(*args) if j == 0 else of_generic(*args, *bk.OF_PENDULUM, True)
            args = (ctrl.par, ctrl.poff[i_dob], st, ctrl.soff[i_dob], sig, ctrl.goff[i_dob], reg, reg)
            bk._blk_dob(*args) if j == 0 else dob_generic(*args, *bk.DOB_PENDULUM)
        for a, b in zip(runs[0], runs[1], strict=True):
            np.testing.assert_array_equal(a, b)
    assert np.any(runs[0][1] != 0.0)  # the signals were written
