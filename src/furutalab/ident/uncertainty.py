"""Intervals that respect the data and the physics (docs/identification.md, "Honest intervals").

The residuals of a replay are correlated (model error is smooth; encoder rounding repeats over many samples),
so ``s^2 (J^T J)^-1`` is too narrow. Instead of widening it by one global factor, the residuals are resampled in
*moving blocks* (Kunsch 1989) within each recording, each block as long as the residuals stay correlated, and
each resample is mapped to a parameter perturbation through the fit's linearisation ``dx = -J^+ r*`` (a
fixed-design residual block bootstrap; its covariance is a heteroscedasticity- and autocorrelation-consistent
sandwich). The perturbations are drawn in coordinates in which each parameter's physical bounds are at
infinity (``log`` for a positive quantity, ``logit`` for one in ``[lo, hi]``), so every percentile interval
lies inside its bounds.

An encoder's rounding is not such a residual. Its error is a fixed function of the angle and of where the
count boundaries sit, ``q_u(x) - x``: correlated over the many samples a slow motion spends in one count,
nearly white where the angle sweeps counts quickly. A moving-block bootstrap treats it as stationary and moves
the long blocks of the turning points to where the motion is fast, overstating the scatter (on the simulated
rig the free oscillation's intervals were half again too wide). For a channel recorded on a grid
(:class:`Rounded`) the residual is split into the rounding of the fitted trace on the recording's own grid and
the rest, the misfit in whole counts; the rounding is redrawn with the boundaries at a uniformly random offset
(:func:`rounding_draws`; the boundaries' place on the true angle is what the recording leaves unknown) and only
the misfit is resampled in blocks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Rounded",
    "grid_offset",
    "rounding_draws",
    "block_length",
    "block_resample",
    "bootstrap_draws",
    "shift_draws",
    "to_free",
    "from_free",
    "interval",
]

#: a parameter's physical bounds ``(lower, upper)``; either may be infinite
_Bounds = tuple[float, float]

#: default number of bootstrap resamples
N_BOOT = 2000


@dataclass(frozen=True)
class Rounded:
    """A residual segment whose recorded samples lie on a grid (an encoder's reading), in residual units.

    The segment's residual is ``fitted - recorded`` in the same units, so ``recorded + residual`` is the fitted,
    unrounded trace.

    Attributes
    ----------
    recorded : ndarray
        The recorded samples (divided by the residual's weight).
    step : float
        The grid's step in the same units (one encoder count over the weight).
    """

    recorded: NDArray[np.float64]
    step: float


def grid_offset(y: NDArray[np.float64], step: float) -> float | None:
    """Where a rounded recording's grid sits: ``u`` in ``[0, 1)`` with ``y / step + u - 1/2`` whole.

    The readings of :func:`furutalab.ident.synthetic.quantise` with offset ``u``; None when ``y`` is not on any
    grid of that step (off by more than a thousandth of a step), so its error is not an encoder's rounding.

    Parameters
    ----------
    y : ndarray
        The recorded samples.
    step : float
        The grid's step, same unit.

    Returns
    -------
    float or None
        The offset [steps].

    Examples
    --------
    >>> import numpy as np
    >>> round(grid_offset(np.array([0.2, 1.2, -2.8]), 1.0), 6)
    0.3
    >>> grid_offset(np.array([0.2, 0.7]), 1.0) is None
    True
    """
    f = np.mod(0.5 - np.asarray(y, float) / step, 1.0)
    u = float(np.mod(np.angle(np.mean(np.exp(2j * np.pi * f))) / (2 * np.pi), 1.0))  # circular mean
    dev = np.abs(np.mod(f - u + 0.5, 1.0) - 0.5)
    return u if y.size and float(np.max(dev)) < 1e-3 else None


def _round(x: NDArray[np.float64], u: NDArray[np.float64] | float, step: float) -> NDArray[np.float64]:
    """``x`` read on a grid of ``step`` whose boundaries sit ``u`` steps from zero (the middle of each step)."""
    return np.asarray((np.floor(x / step + u) + 0.5 - u) * step, float)


def rounding_draws(x: NDArray[np.float64], step: float, n_boot: int, rng: np.random.Generator) -> NDArray[np.float64]:
    """``n_boot`` draws of the rounding error ``x - q_u(x)`` of a trace ``x``, the grid at a uniform offset ``u``.

    Over a uniform offset the error is unbiased, of variance ``step^2 / 12`` at every sample, and correlated
    between two samples as the sawtooth's autocovariance of their distance, so the draws carry exactly the
    correlation that the trace's motion gives its rounding.

    Parameters
    ----------
    x : ndarray, shape (n,)
        The unrounded trace.
    step : float
        The grid's step.
    n_boot : int
        Draws.
    rng : numpy.random.Generator
        The random generator.

    Returns
    -------
    ndarray, shape (n_boot, n)
        The errors, each within half a step.

    Examples
    --------
    >>> import numpy as np
    >>> d = rounding_draws(np.linspace(0.0, 50.0, 400), 1.0, 4000, np.random.default_rng(0))
    >>> round(float(d.var()) * 12, 1), bool(np.abs(d).max() <= 0.5)
    (1.0, True)
    """
    u = rng.random((n_boot, 1))
    return np.asarray(x, float)[None, :] - _round(np.asarray(x, float)[None, :], u, step)


def block_length(r: NDArray[np.float64]) -> int:
    """The block length for a residual sequence.

    The first lag at which its autocorrelation is no longer significant (``|rho_k| < 2 / sqrt(n)``), at most a
    fifth of the sequence.

    Parameters
    ----------
    r : ndarray
        The residuals.

    Returns
    -------
    int
        The block length [samples].

    Examples
    --------
    >>> import numpy as np
    >>> block_length(np.random.default_rng(0).standard_normal(5000)) <= 3
    True
    >>> x = np.convolve(np.random.default_rng(0).standard_normal(5000), np.ones(50), "same")
    >>> 30 < block_length(x) < 80
    True
    """
    x = np.asarray(r, float) - np.mean(r)
    n = x.size
    if n < 10 or not np.any(x):
        return 1
    f = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[:n]
    rho = acf / acf[0]
    small = np.nonzero(np.abs(rho[1:]) < 2.0 / np.sqrt(n))[0]
    b = int(small[0]) + 1 if small.size else n
    return int(max(1, min(b, n // 5)))


def block_resample(
    r: NDArray[np.float64],
    segments: Sequence[int],
    n_boot: int,
    rng: np.random.Generator,
    rounded: Sequence[Rounded | None] | None = None,
) -> NDArray[np.float64]:
    """``n_boot`` moving-block resamples of ``r`` (centred), each segment from its own blocks.

    A segment with a :class:`Rounded` record whose samples lie on its grid (:func:`grid_offset`) is split into
    the rounding of the fitted trace on that grid, redrawn by :func:`rounding_draws`, and the misfit, the fitted
    trace read on that grid minus the recording (whole steps), resampled in blocks.

    Parameters
    ----------
    r : ndarray
        The residuals.
    segments : sequence of int
        Lengths that add up to ``r.size``, one per recording or channel.
    n_boot : int
        Resamples.
    rng : numpy.random.Generator
        The random generator.
    rounded : sequence of (Rounded or None), optional
        Per segment, its recorded samples when they are rounded readings.

    Returns
    -------
    ndarray
        Shape ``(n_boot, r.size)``.

    Examples
    --------
    >>> import numpy as np
    >>> block_resample(np.arange(10.0), [5, 5], 3, np.random.default_rng(0)).shape
    (3, 10)
    """
    out = np.empty((n_boot, r.size))
    start = 0
    for i, n in enumerate(segments):
        seg = np.asarray(r[start : start + n], float)
        grid = None if rounded is None else rounded[i]
        u = None if grid is None else grid_offset(grid.recorded, grid.step)
        if grid is not None and u is not None:
            x = grid.recorded + seg  # the fitted trace
            misfit = _round(x, u, grid.step) - grid.recorded  # the fitted trace read on the recording's grid, off
            out[:, start : start + n] = rounding_draws(x, grid.step, n_boot, rng) + _blocks(misfit, n_boot, rng)
        else:
            out[:, start : start + n] = _blocks(seg, n_boot, rng)
        start += n
    return out


def _blocks(seg: NDArray[np.float64], n_boot: int, rng: np.random.Generator) -> NDArray[np.float64]:
    """``n_boot`` moving-block resamples of one centred sequence."""
    n = seg.size
    seg = seg - np.mean(seg)
    if not np.any(seg):
        return np.zeros((n_boot, n))
    b = block_length(seg)
    k = -(-n // b)
    first = rng.integers(0, n - b + 1, size=(n_boot, k))
    idx = (first[:, :, None] + np.arange(b)).reshape(n_boot, -1)[:, :n]
    return seg[idx]


def to_free(x: NDArray[np.float64], bounds: Sequence[_Bounds]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Parameters (along the last axis) in coordinates without bounds, and ``dx/du`` there (0 at a bound).

    Parameters
    ----------
    x : ndarray
        Parameters along the last axis.
    bounds : sequence of (float, float)
        Each parameter's ``(lower, upper)``; either may be infinite.

    Returns
    -------
    u : ndarray
        ``logit`` for a doubly bounded parameter, ``log`` for a one-sided one, the value otherwise.
    dxdu : ndarray
        The derivative of ``x`` with respect to ``u``.

    Examples
    --------
    >>> import numpy as np
    >>> u, d = to_free(np.array([1.0, 0.5]), [(0.0, np.inf), (0.0, 1.0)])
    >>> u.tolist(), d.tolist()
    ([0.0, 0.0], [1.0, 0.25])
    """
    x = np.asarray(x, float)
    u, d = np.empty_like(x), np.empty_like(x)
    for i, (lo, hi) in enumerate(bounds):
        v = x[..., i]
        if np.isfinite(lo) and np.isfinite(hi):
            s = np.clip((v - lo) / (hi - lo), 1e-300, 1 - 1e-16)
            u[..., i], d[..., i] = np.log(s / (1 - s)), (v - lo) * (hi - v) / (hi - lo)
        elif np.isfinite(lo):
            u[..., i], d[..., i] = np.log(np.maximum(v - lo, 1e-300)), v - lo
        elif np.isfinite(hi):
            u[..., i], d[..., i] = -np.log(np.maximum(hi - v, 1e-300)), hi - v
        else:
            u[..., i], d[..., i] = v, 1.0
    return u, d


def from_free(u: NDArray[np.float64], bounds: Sequence[_Bounds]) -> NDArray[np.float64]:
    """The inverse of :func:`to_free` along the last axis.

    Parameters
    ----------
    u : ndarray
        Free coordinates.
    bounds : sequence of (float, float)
        Each parameter's bounds.

    Returns
    -------
    ndarray
        The parameters.

    Examples
    --------
    >>> import numpy as np
    >>> from_free(np.array([0.0, 0.0]), [(0.0, np.inf), (0.0, 1.0)]).tolist()
    [1.0, 0.5]
    """
    out = np.empty_like(u)
    for i, (lo, hi) in enumerate(bounds):
        ui = u[..., i]
        if np.isfinite(lo) and np.isfinite(hi):
            out[..., i] = lo + (hi - lo) / (1 + np.exp(-ui))
        elif np.isfinite(lo):
            out[..., i] = lo + np.exp(ui)
        elif np.isfinite(hi):
            out[..., i] = hi - np.exp(-ui)
        else:
            out[..., i] = ui
    return out


def bootstrap_draws(
    J: NDArray[np.float64],
    r: NDArray[np.float64],
    x: NDArray[np.float64],
    bounds: Sequence[_Bounds],
    segments: Sequence[int] | None = None,
    *,
    n_boot: int = N_BOOT,
    seed: int = 0,
    rounded: Sequence[Rounded | None] | None = None,
) -> NDArray[np.float64]:
    """Parameter draws from a residual block bootstrap of a least-squares fit.

    A parameter at a bound is perturbed linearly and clipped to it (a one-sided interval); the others in the
    coordinates of :func:`to_free`.

    Parameters
    ----------
    J : ndarray
        The residual's Jacobian at ``x``, ``(n, p)``.
    r : ndarray
        The residuals, ``(n,)``.
    x : ndarray
        The solution, ``(p,)``.
    bounds : sequence of (float, float)
        The parameters' physical bounds.
    segments : sequence of int, optional
        The recordings' lengths in ``r`` (default: one).
    n_boot : int
        Draws.
    seed : int
        Random seed.
    rounded : sequence of (Rounded or None), optional
        Per segment, its recorded samples when they are rounded readings (:func:`block_resample`).

    Returns
    -------
    ndarray
        ``(n_boot, p)`` draws inside ``bounds``.
    """
    u, d = to_free(np.asarray(x, float), bounds)
    # at a bound, or so near one that the residual barely moves with its free coordinate (a 100 % change of it
    # moves the residual under a millionth of what the most sensitive one's does; the step there is unbounded
    # and exp overflows): perturbed linearly [the 1e-6 is chosen]
    sens = np.linalg.norm(J * d, axis=0)
    at_bound = (np.abs(d) < 1e-9 * np.maximum(np.abs(x), 1e-300)) | (sens <= 1e-6 * sens.max())
    scale = np.where(at_bound, 1.0, d)
    Ju = J * scale
    rs = block_resample(r, segments or [r.size], n_boot, np.random.default_rng(seed), rounded)
    du = -(rs @ np.linalg.pinv(Ju).T)
    with np.errstate(over="ignore", invalid="ignore"):
        draws = from_free(u + np.where(at_bound, 0.0, du), bounds)
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    lin = np.clip(x + du, lo, hi)
    # a parameter so close to its bound that the free coordinate overflows is perturbed linearly too; one the
    # residuals do not move keeps its value exactly (not the log/exp round trip's)
    out = np.where(at_bound | ~np.isfinite(draws), lin, draws)
    return np.where(du == 0, np.asarray(x, float), out)


def shift_draws(
    draws: NDArray[np.float64], x: NDArray[np.float64], dx: NDArray[np.float64], bounds: Sequence[_Bounds]
) -> NDArray[np.float64]:
    """``draws`` moved by first-order perturbations, inside ``bounds``.

    Parameters
    ----------
    draws : ndarray
        ``(n, p)`` draws.
    x : ndarray
        The point they scatter about.
    dx : ndarray
        ``(n, p)`` perturbations, added in the coordinates of :func:`to_free` (at ``x``).
    bounds : sequence of (float, float)
        The physical bounds.

    Returns
    -------
    ndarray
        The moved draws.
    """
    u, _ = to_free(draws, bounds)
    _, d = to_free(np.asarray(x, float), bounds)
    safe = np.where(np.abs(d) > 0, d, 1.0)
    with np.errstate(over="ignore", invalid="ignore"):
        moved = from_free(u + dx / safe, bounds)
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    lin = np.clip(draws + dx, lo, hi)
    # at a bound, or so close to one that the free coordinate overflows: moved linearly and clipped
    return np.where((np.abs(d) > 0) & np.isfinite(moved), moved, lin)


def interval(draws: NDArray[np.float64], level: float = 0.95) -> tuple[float, float]:
    """The central ``level`` percentile interval of one parameter's draws.

    Parameters
    ----------
    draws : ndarray
        The draws.
    level : float
        The interval's probability.

    Returns
    -------
    tuple of float
        Its lower and upper ends.

    Examples
    --------
    >>> import numpy as np
    >>> lo, hi = interval(np.random.default_rng(0).standard_normal(100000))
    >>> round(lo, 1), round(hi, 1)
    (-2.0, 2.0)
    """
    a = (1 - level) / 2
    q = np.quantile(draws, [a, 1 - a])
    return float(q[0]), float(q[1])
