"""Sine and cosine as plain arithmetic, so that the compiled loops vectorise them across runs.

numba vectorises a loop only if every call in it can be vectorised; with llvmlite's stock LLVM (no SVML),
``np.sin`` and ``np.cos`` cannot. :func:`sincos` is the classical fdlibm construction: a Cody-Waite reduction
by pi/2 in three parts, then the minimax polynomials of fdlibm's ``__kernel_sin`` and ``__kernel_cos`` on
``[-pi/4, pi/4]``, and the quadrant chosen by selects (no branches). Its error is within 2 ulp of numpy's for
``|x| < 1e5`` rad, far beyond any angle the engine meets (the tests check it on the engine's range).
"""

from __future__ import annotations

from furutalab._jit import scalar_kernel

__all__ = ["sincos"]

_TWO_OVER_PI = 6.36619772367581382433e-01
#: 1.5 * 2^52: adding and subtracting it rounds to the nearest integer (needs no re-association, which
#: furutalab's fast-math flags exclude)
_ROUND = 6755399441055744.0
# pi/2 in three parts of 33 bits each: n * part is exact for |n| < 2^20
_PIO2_1 = 1.57079632673412561417e00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21
# fdlibm __kernel_sin
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
# fdlibm __kernel_cos
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11


@scalar_kernel
def sincos(x):  # pragma: no cover - compiled
    """``(sin x, cos x)`` [x in rad], branch-free.

    Examples
    --------
    >>> import numpy as np
    >>> s, c = sincos.py_func(1.0)
    >>> bool(abs(s - np.sin(1.0)) <= 2 * np.spacing(np.sin(1.0)))
    True
    >>> bool(abs(c - np.cos(1.0)) <= 2 * np.spacing(np.cos(1.0)))
    True
    """
    n = (x * _TWO_OVER_PI + _ROUND) - _ROUND  # nearest integer (exact for |x| < 2^51), branch-free
    r = ((x - n * _PIO2_1) - n * _PIO2_2) - n * _PIO2_3
    z = r * r
    sr = r + (z * r) * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    cr = w + (((1.0 - w) - hz) + z * (z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))))
    q = n - 4.0 * ((n * 0.25 - 0.375 + _ROUND) - _ROUND)  # n mod 4: floor(n / 4) = round(n / 4 - 3/8)
    swap = (q == 1.0) | (q == 3.0)
    s = cr if swap else sr
    c = sr if swap else cr
    s = -s if q >= 2.0 else s
    c = -c if (q == 1.0) | (q == 2.0) else c
    return s, c
