"""Sine, cosine and the logarithm as plain arithmetic, so that the compiled loops vectorise them across runs.

numba vectorises a loop only if every call in it can be vectorised; with llvmlite's stock LLVM (no SVML),
``np.sin``, ``np.cos`` and ``np.log`` cannot. :func:`sincos` is the classical fdlibm construction: a Cody-Waite
reduction by pi/2 in three parts, then the minimax polynomials of fdlibm's ``__kernel_sin`` and ``__kernel_cos``
on ``[-pi/4, pi/4]``, and the quadrant chosen by selects (no branches). Its error is within 2 ulp of numpy's for
``|x| < 1e5`` rad, far beyond any angle the engine meets (the tests check it on the engine's range).
:func:`log_normal` is fdlibm's ``__ieee754_log`` for positive normal numbers (the sensor noise's Box-Muller
transform takes the logarithm of a uniform sample in (0, 1)), with the exponent and mantissa taken apart by bit
casts instead of branches; it is within 1 ulp of numpy's (tested). docs/simulation.md, "The compiled engine".
"""

from __future__ import annotations

from typing import Any

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from furutalab._jit import exact_inline_kernel, scalar_kernel

__all__ = ["sincos", "sincos_inline", "tanh_inline", "log_normal", "SINCOS_CONSTANTS", "TANH_CONSTANTS"]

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


@exact_inline_kernel
def sincos_inline(x):  # pragma: no cover - compiled
    """Return ``(sin x, cos x)`` computed with the caller's arithmetic flags.

    A compiled kernel inlined at numba-IR level: strict IEEE in the controller blocks, so that the C the code
    generator writes from :data:`SINCOS_CONSTANTS` (furutalab.codegen) computes the same bits; the loops' fast
    math elsewhere.

    Parameters
    ----------
    x : float
        Angle [rad]; within 2 ulp of numpy's for ``|x| < 1e5``.

    Returns
    -------
    s, c : float
        ``sin x`` and ``cos x``.

    Examples
    --------
    >>> import numpy as np
    >>> s, c = sincos_inline(2.0)
    >>> bool(abs(s - np.sin(2.0)) <= 2 * np.spacing(np.sin(2.0)))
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


@scalar_kernel
def sincos(x):  # pragma: no cover - compiled
    """Return ``(sin x, cos x)``, branch-free, so that loops over runs vectorise.

    A compiled scalar kernel with its own fast-math flags: :func:`sincos_inline` compiled once, wherever it is
    called from.

    Parameters
    ----------
    x : float
        Angle [rad]; within 2 ulp of numpy's for ``|x| < 1e5``.

    Returns
    -------
    s, c : float
        ``sin x`` and ``cos x``.

    Examples
    --------
    >>> import numpy as np
    >>> s, c = sincos.py_func(1.0)
    >>> bool(abs(s - np.sin(1.0)) <= 2 * np.spacing(np.sin(1.0)))
    True
    >>> bool(abs(c - np.cos(1.0)) <= 2 * np.spacing(np.cos(1.0)))
    True
    """
    return sincos_inline(x)


# ----------------------------------------------------------------------------------------------- logarithm
@intrinsic
def _f64_bits(typingctx, x):  # pragma: no cover - compiled
    """The IEEE-754 bits of a float64 as a uint64 (an LLVM bit cast, which vectorises)."""

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.uint64(types.float64), codegen


@intrinsic
def _bits_f64(typingctx, u):  # pragma: no cover - compiled
    """The float64 whose IEEE-754 bits are the uint64 ``u``."""

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.uint64), codegen


# ln 2 in two parts (the high part has 32 bits: k * _LN2_HI is exact), and fdlibm's __ieee754_log polynomial
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_LG1 = 6.666666666666735130e-01
_LG2 = 3.999999999940941908e-01
_LG3 = 2.857142874366239149e-01
_LG4 = 2.222219843214978396e-01
_LG5 = 1.818357216161805012e-01
_LG6 = 1.531383769920937332e-01
_LG7 = 1.479819860511658591e-01
#: mantissa bits of sqrt(2): a mantissa at or above it is taken with the next exponent, so that 1 + f is in
#: [sqrt(2)/2, sqrt(2))
_SQRT2_MANT = 0x6A09E667F3BCD
_EXP_ONE = 0x3FF0000000000000
_EXP_HALF = 0x3FE0000000000000
_MANT = 0x000FFFFFFFFFFFFF


@scalar_kernel
def log_normal(x):  # pragma: no cover - compiled
    """``log x`` for a positive normal float64 ``x`` (no zero, denormal, infinity or NaN), branch-free.

    ``x = 2^k (1 + f)`` with ``1 + f`` in [sqrt(2)/2, sqrt(2)); then fdlibm's ``__ieee754_log``:
    ``s = f / (2 + f)``, ``log(1 + f) = f - s (f - R(s^2))`` with its minimax polynomial ``R``, and
    ``k ln 2`` added in two parts.

    Parameters
    ----------
    x : float
        A positive normal float64 (the result is meaningless for 0, denormals, infinities and NaN).

    Returns
    -------
    float
        ``log x``, within 1 ulp of numpy's.

    Examples
    --------
    >>> import numpy as np
    >>> bool(abs(log_normal(0.3) - np.log(0.3)) <= np.spacing(abs(np.log(0.3))))
    True
    """
    u = _f64_bits(x)  # type: ignore[call-arg,var-annotated]  # an intrinsic: numba passes the typing context
    mant = u & np.uint64(_MANT)
    big = mant >= np.uint64(_SQRT2_MANT)
    m1 = _bits_f64(mant | np.uint64(_EXP_HALF if big else _EXP_ONE))
    k = float(np.int64(u >> np.uint64(52)) - np.int64(1023)) + (1.0 if big else 0.0)
    f = m1 - 1.0
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (_LG2 + w * (_LG4 + w * _LG6))
    t2 = z * (_LG1 + w * (_LG3 + w * (_LG5 + w * _LG7)))
    r = t2 + t1
    hfsq = 0.5 * f * f
    return k * _LN2_HI - ((hfsq - (s * (hfsq + r) + k * _LN2_LO)) - f)


# ----------------------------------------------------------------------------------------------- tanh
_INV_LN2 = 1.44269504088896338700e00
# fdlibm __ieee754_exp's polynomial on [-ln2/2, ln2/2]
_P1 = 1.66666666666666019037e-01
_P2 = -2.77777777770155933842e-03
_P3 = 6.61375632143793436117e-05
_P4 = -1.65339022054652515390e-06
_P5 = 4.13813679705723846039e-08
#: tanh is taken as +-1 beyond this |x| (1 - tanh(20) = 8.5e-18 is below half an ulp of 1)
_TANH_CLIP = 20.0


@exact_inline_kernel
def tanh_inline(x):  # pragma: no cover - compiled
    """Return ``tanh x`` as plain arithmetic, with the caller's arithmetic flags.

    Inlined at numba-IR level, so that the C of :mod:`furutalab.codegen` computes the same bits on every C
    library.

    ``tanh |x| = 1 - 2 / (e^(2|x|) + 1)`` with ``|x|`` clipped at 20; ``e^t = 2^k e^r``, ``k = round(t / ln 2)``,
    ``r = t - k ln 2`` (ln 2 in two parts) and ``e^r`` from fdlibm's ``__ieee754_exp`` polynomial, ``2^k`` built
    from its exponent bits (exact). NaN goes through.

    Parameters
    ----------
    x : float
        Argument.

    Returns
    -------
    float
        ``tanh x``, within 2e-16 of numpy's (absolute).

    Examples
    --------
    >>> import numpy as np
    >>> bool(abs(tanh_inline(0.7) - np.tanh(0.7)) <= 2e-16)
    True
    """
    a = -x if x < 0.0 else x
    a = a if a < _TANH_CLIP else _TANH_CLIP  # NaN and infinities: 20 here, NaN restored at the end
    t2 = a + a
    k = (t2 * _INV_LN2 + _ROUND) - _ROUND
    hi = t2 - k * _LN2_HI
    lo = k * _LN2_LO
    r = hi - lo
    z = r * r
    c = r - z * (_P1 + z * (_P2 + z * (_P3 + z * (_P4 + z * _P5))))
    er = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)
    e = er * _bits_f64(np.uint64(np.int64(k) + 1023) << np.uint64(52))  # type: ignore[call-arg]
    t = 1.0 - 2.0 / (e + 1.0)
    t = -t if x < 0.0 else t
    return t if x == x else x


#: the constants of :func:`sincos_inline`: the rounding constant, 2/pi, pi/2 in three parts, and fdlibm's sine
#: and cosine polynomials (the C export writes its sine and cosine from these)
SINCOS_CONSTANTS: dict[str, Any] = {
    "round": _ROUND,
    "two_over_pi": _TWO_OVER_PI,
    "pio2": (_PIO2_1, _PIO2_2, _PIO2_3),
    "sin": (_S1, _S2, _S3, _S4, _S5, _S6),
    "cos": (_C1, _C2, _C3, _C4, _C5, _C6),
}
#: the constants of :func:`tanh_inline`: the clip, 1/ln 2, ln 2 in two parts and fdlibm's exp polynomial
TANH_CONSTANTS: dict[str, Any] = {
    "clip": _TANH_CLIP,
    "round": _ROUND,
    "inv_ln2": _INV_LN2,
    "ln2": (_LN2_HI, _LN2_LO),
    "exp": (_P1, _P2, _P3, _P4, _P5),
}
