"""The compilation settings: a strict kernel stays strict whichever caller compiles it first."""

import inspect

import pytest
from numba import njit

from furutalab import _jit
from furutalab.control import blocks


def _strict_pair():
    @njit(**_jit.EXACT)
    def strict(a, b, c):  # pragma: no cover - compiled
        return a * b + c

    @njit(**{**_jit.FAST, "_nrt": False})
    def fast_caller(a, b, c):  # pragma: no cover - compiled
        return strict(a, b, c)

    return strict, fast_caller


def test_a_strict_kernel_first_compiled_from_a_fast_math_caller_has_no_fast_math_flags():
    strict, fast_caller = _strict_pair()
    assert fast_caller(1.5, 2.0, 3.0) == 6.0  # compiles `strict` as a callee first
    (ir,) = strict.inspect_llvm().values()
    arith = [ln for ln in ir.splitlines() if " fmul " in ln or " fadd " in ln]
    assert arith and not any(flag in ln for ln in arith for flag in (" contract ", " fast ", " nsz ", " arcp "))


def test_without_explicit_options_numba_would_inherit_fast_math():
    """The reason for the explicit options: the same pair without them inherits the caller's flags."""

    @njit(error_model="numpy")
    def loose(a, b, c):  # pragma: no cover - compiled
        return a * b + c

    @njit(fastmath=_jit.FASTMATH)
    def fast_caller(a, b, c):  # pragma: no cover - compiled
        return loose(a, b, c)

    fast_caller(1.5, 2.0, 3.0)
    (ir,) = loose.inspect_llvm().values()
    assert " contract " in ir


@pytest.mark.parametrize("name", [n for n, _ in inspect.getmembers(blocks) if n.startswith("_blk_")])
def test_every_controller_block_is_compiled_strict(name):
    opts = getattr(blocks, name).targetoptions
    assert opts["fastmath"] is False and opts["_nrt"] is False, opts
