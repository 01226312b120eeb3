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
