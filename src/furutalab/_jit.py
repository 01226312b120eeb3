"""Compilation settings shared by every compiled kernel (numba, cached on disk)."""

from __future__ import annotations

from numba import njit

#: Fast-math flags without the no-NaN / no-Inf assumptions (divergence checks stay valid) and without
#: re-association (the DOB's nearly cancelling coefficients keep their float64 accuracy, and a kernel gives
#: the same result wherever it is inlined).
FASTMATH = {"nsz", "arcp", "contract", "afn"}

#: Decorator for the hot kernels: cached, numpy error model (no zero-division branches), fast math.
kernel = njit(cache=True, error_model="numpy", fastmath=FASTMATH)

#: Decorator for the parallel batch driver.
parallel_kernel = njit(cache=True, error_model="numpy", fastmath=FASTMATH, parallel=True)

#: Decorator for small kernels on the integration path, inlined into their callers at numba-IR level
#: (array arguments make an out-of-line call cost as much as the arithmetic).
inline_kernel = njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
