"""Validation of a fitted model as system identification does it (docs/identification.md, "Validation").

* the fit ``100 (1 - ||y - y_hat|| / ||y - mean(y)||)`` [%] (normalised RMSE) in sample and on held-out data;
* residual whiteness: the Ljung-Box statistic ``Q = n (n + 2) sum_k rho_k^2 / (n - k)`` over ``lags`` lags,
  chi-square with ``lags`` degrees of freedom for white residuals;
* residual-input cross-correlation: the largest ``|rho_ru(tau)|`` over ``tau = 0 .. lags`` against the 95 % band
  ``1.96 / sqrt(n)`` of an input independent of the residuals;
* consistency of two fits that share parameters: the Mahalanobis distance of their difference under the sum of
  their covariances, chi-square with as many degrees of freedom as shared parameters, stated as the equivalent
  normal deviation ("sigmas") and passed at the 5 % level.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.stats import chi2, norm

__all__ = ["ljung_box", "cross_correlation", "consistency", "LAGS"]

#: lags of the whiteness and cross-correlation tests
LAGS = 20


def _acf(x: NDArray[np.float64], y: NDArray[np.float64], lags: int) -> NDArray[np.float64]:
    a, b = np.asarray(x, float) - np.mean(x), np.asarray(y, float) - np.mean(y)
    den = float(np.sqrt((a @ a) * (b @ b)))
    n = a.size
    if den == 0.0:
        return np.zeros(lags + 1)
    return np.array([float(a[k:] @ b[: n - k]) / den for k in range(lags + 1)])


def ljung_box(r: NDArray[np.float64], lags: int = LAGS) -> dict[str, float]:
    """The Ljung-Box test of residuals ``r``; ``p`` below 0.05 rejects whiteness.

    Parameters
    ----------
    r : ndarray
        The residuals, in time order.
    lags : int
        Lags summed.

    Returns
    -------
    dict
        ``Q`` (the statistic), ``p`` (its chi-square tail probability) and ``lags``.

    Examples
    --------
    >>> import numpy as np
    >>> ljung_box(np.random.default_rng(0).standard_normal(2000))["p"] > 0.05
    True
    >>> ljung_box(np.cumsum(np.random.default_rng(0).standard_normal(2000)))["p"] < 1e-6
    True
    """
    n = len(r)
    rho = _acf(r, r, lags)[1:]
    q = float(n * (n + 2) * np.sum(rho**2 / (n - np.arange(1, lags + 1))))
    return {"Q": q, "p": float(chi2.sf(q, lags)), "lags": float(lags)}


def cross_correlation(r: NDArray[np.float64], u: NDArray[np.float64], lags: int = LAGS) -> dict[str, float]:
    """The largest residual-input cross-correlation ``|rho_ru(tau)|``, its lag, and its 95 % band.

    ``tau = 0 .. lags``: the residual at ``k + tau`` against the input at ``k``; the band ``1.96 / sqrt(n)`` is
    that of an input independent of the residuals.

    Parameters
    ----------
    r : ndarray
        The residuals.
    u : ndarray
        The input, as long as ``r``.
    lags : int
        The largest lag tried.

    Returns
    -------
    dict
        ``max``, ``lag`` and ``band``.

    Examples
    --------
    >>> import numpy as np
    >>> g = np.random.default_rng(0)
    >>> u = g.standard_normal(4000)
    >>> c = cross_correlation(np.roll(u, 3), u)
    >>> int(c["lag"]), c["max"] > c["band"]
    (3, True)
    """
    rho = np.abs(_acf(r, u, lags))
    k = int(np.argmax(rho))
    return {"max": float(rho[k]), "lag": float(k), "band": float(1.96 / np.sqrt(len(r)))}


def consistency(
    a: dict[str, NDArray[np.float64]], b: dict[str, NDArray[np.float64]], names: Sequence[str]
) -> dict[str, Any]:
    """Whether two independent fits agree on the ``names`` they share, from their draws.

    Parameters
    ----------
    a, b : dict of str to ndarray
        Each fit's draws, ``{name: draws}``, centred on its estimate.
    names : sequence of str
        The shared names.

    Returns
    -------
    dict
        ``pass`` (p > 0.05), ``sigmas`` (the equivalent normal deviation), ``p``, ``chi2``, ``dof`` and
        ``per_name`` (each name's difference over its standard deviation).

    Examples
    --------
    >>> import numpy as np
    >>> g = np.random.default_rng(0)
    >>> c = consistency({"k": 1.0 + 0.1 * g.standard_normal(4000)}, {"k": 1.05 + 0.1 * g.standard_normal(4000)}, ["k"])
    >>> c["pass"], round(c["sigmas"], 1)
    (True, 0.4)
    """
    names = list(names)
    da = np.column_stack([a[n] for n in names])
    db = np.column_stack([b[n] for n in names])
    diff = np.median(da, axis=0) - np.median(db, axis=0)
    cov = np.atleast_2d(np.cov(da.T)) + np.atleast_2d(np.cov(db.T))
    d2 = float(diff @ np.linalg.pinv(cov) @ diff)
    p = float(chi2.sf(d2, len(names)))
    sig = float(norm.isf(max(p, 1e-300) / 2))
    sd = np.sqrt(np.diag(cov))
    per = {n: float(diff[i] / sd[i]) if sd[i] > 0 else float("inf") for i, n in enumerate(names)}
    return {"pass": p > 0.05, "sigmas": sig, "p": p, "chi2": d2, "dof": len(names), "per_name": per}
