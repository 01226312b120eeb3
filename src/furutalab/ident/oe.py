"""Output-error least squares with honest uncertainty and an identifiability check (docs/identification.md,
"Uncertainty and identifiability").

The fit minimises the weighted difference between a recorded and a simulated trace with
:func:`scipy.optimize.least_squares`. Its covariance ``s^2 (J^T J)^-1`` assumes independent residuals; the
residuals of a replay are not (model error is smooth, encoder rounding is correlated over many samples), so the
intervals come from a residual block bootstrap within each recording (:mod:`furutalab.ident.uncertainty`),
drawn in coordinates that keep every parameter inside its physical bounds (:attr:`Param.physical`). The
residuals' integrated autocorrelation ``kappa = 1 + 2 sum_k rho_k`` is kept as a diagnostic and for the
information criterion's effective sample size ``n / kappa``.

A pair of parameters whose estimates correlate beyond ``|r| > 0.99``, or a group that moves along a direction
the data cannot see (the column-scaled Jacobian's condition number past 1e5; the group is read from its last
singular vector), cannot be separated by the recording: the one with a datasheet value is fixed there and the
fit repeated, and the result says so.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from furutalab.ident.fits import Estimate
from furutalab.ident.uncertainty import Rounded, bootstrap_draws, interval, shift_draws

__all__ = ["Param", "OEFit", "fit_output_error", "autocorrelation_factor", "propagate"]

#: correlation beyond which two estimates are called inseparable
MAX_CORRELATION = 0.99
#: condition number of the column-scaled Jacobian beyond which some combination is not identified
MAX_CONDITION = 1e5


@dataclass(frozen=True)
class Param:
    """A parameter of an output-error fit: start value, bounds, and the datasheet value it falls back to.

    Attributes
    ----------
    name : str
        The name ``resid`` looks it up by (e.g. a :class:`~furutalab.plant.params.PendulumParams` field).
    start : float
        Initial value (clipped into ``[lower, upper]``), in the parameter's unit.
    lower : float
        Lower bound of the search.
    upper : float
        Upper bound of the search.
    datasheet : float or None
        The value it is fixed at when the recording cannot separate it from others; None: never fixed.
    unit : str
        Its unit, for reports (e.g. ``"kg m^2"``).
    physical : tuple of float
        The physical bounds of the quantity ``(low, high)``; the bootstrap draws stay inside them.
    """

    name: str
    start: float
    lower: float
    upper: float
    datasheet: float | None = None
    unit: str = ""
    #: the physical bounds of the quantity (the interval stays inside them)
    physical: tuple[float, float] = (-np.inf, np.inf)


@dataclass(frozen=True)
class OEFit:
    """The result of :func:`fit_output_error`.

    Attributes
    ----------
    names : tuple of str
        The free parameters (those not fixed), in the order of ``x``.
    x : ndarray, shape (p,)
        Their estimates.
    cov : ndarray, shape (p, p)
        Their covariance, from the bootstrap draws.
    residuals : ndarray, shape (n,)
        ``resid`` at the solution (weighted simulated minus recorded).
    kappa : float
        The residuals' integrated autocorrelation ``1 + 2 sum rho_k`` (:func:`autocorrelation_factor`).
    condition : float
        Condition number of the column-scaled Jacobian at the solution.
    fixed : dict of str to float
        Parameters held fixed: those passed as fixed and those fixed at their datasheet value.
    notes : tuple of str
        What the identifiability checks found and did, one sentence each.
    method : str
        Name of the fit, carried into the estimates.
    unidentified : tuple of str
        The parameters fixed at their datasheet value because the data could not separate them.
    draws : ndarray, shape (n_boot, p)
        Block-bootstrap draws of the free parameters.
    physical : tuple of tuple of float
        The physical bounds of the free parameters.
    """

    names: tuple[str, ...]
    x: NDArray[np.float64]
    cov: NDArray[np.float64]
    residuals: NDArray[np.float64]
    kappa: float
    condition: float
    fixed: dict[str, float] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    method: str = "output error"
    unidentified: tuple[str, ...] = ()
    #: block-bootstrap draws of the free parameters, ``(n_boot, len(names))``
    draws: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))
    #: the physical bounds of the free parameters
    physical: tuple[tuple[float, float], ...] = ()

    @property
    def correlation(self) -> NDArray[np.float64]:
        """The correlation matrix of the free parameters, shape (p, p)."""
        sd = np.sqrt(np.maximum(np.diag(self.cov), 1e-300))
        return self.cov / np.outer(sd, sd)

    @property
    def rss(self) -> float:
        """The residual sum of squares at the solution."""
        return float(self.residuals @ self.residuals)

    def value(self, name: str) -> float:
        """The value of a parameter, free or fixed.

        Parameters
        ----------
        name : str
            The parameter.

        Returns
        -------
        float
            Its estimate, or the value it was fixed at.
        """
        return float(self.fixed[name]) if name in self.fixed else float(self.x[self.names.index(name)])

    def estimates(self, true: dict[str, float] | None = None) -> dict[str, Estimate]:
        """The free parameters as estimates with their 95 % bootstrap percentile intervals.

        Parameters
        ----------
        true : dict of str to float, optional
            True values to carry into the estimates, by name.

        Returns
        -------
        dict of str to Estimate
            One per free parameter, keyed by name; ``residual_rms`` is that of ``residuals``.
        """
        rms = float(np.sqrt(np.mean(self.residuals**2)))
        out = {}
        for i, n in enumerate(self.names):
            tv = None if true is None else true.get(n)
            out[n] = Estimate(n, float(self.x[i]), interval(self.draws[:, i]), self.method, rms, tv)
        return out

    def draw(self, name: str) -> NDArray[np.float64]:
        """The bootstrap draws of one parameter (a fixed one repeated).

        Parameters
        ----------
        name : str
            The parameter, free or fixed.

        Returns
        -------
        ndarray, shape (n_boot,)
            Its draws.
        """
        if name in self.fixed:
            return np.full(self.draws.shape[0], float(self.fixed[name]))
        return self.draws[:, self.names.index(name)]

    def bic(self) -> float:
        """Bayesian information criterion on the effective sample size ``n / kappa``.

        Returns
        -------
        float
            ``m log(rss / n) + p log(m)`` with ``m = n / kappa``, ``p`` the number of free parameters
            (lower is better).
        """
        n = self.residuals.size / self.kappa
        return float(n * np.log(self.rss / self.residuals.size) + len(self.names) * np.log(n))

    def to_dict(self) -> dict[str, Any]:
        """The fit as a JSON-ready dict.

        Returns
        -------
        dict
            Keys ``estimates`` (name to :meth:`Estimate.to_dict`), ``fixed_from_datasheet``, ``correlation``
            (``names`` and ``matrix``), ``condition_number``, ``autocorrelation_factor``, ``residual_rms``,
            ``notes``.
        """
        est = {k: v.to_dict() for k, v in self.estimates().items()}
        return {
            "estimates": est,
            "fixed_from_datasheet": self.fixed,
            "correlation": {"names": list(self.names), "matrix": np.round(self.correlation, 4).tolist()},
            "condition_number": self.condition,
            "autocorrelation_factor": self.kappa,
            "residual_rms": float(np.sqrt(np.mean(self.residuals**2))),
            "notes": list(self.notes),
        }


def autocorrelation_factor(r: NDArray[np.float64], max_lag: int = 2000) -> float:
    """The integrated autocorrelation ``kappa = 1 + 2 sum rho_k`` of a residual sequence (>= 1).

    The sum runs over the initial positive run of the autocorrelation ``rho_k``; ``n / kappa`` is the effective
    number of independent samples.

    Parameters
    ----------
    r : array_like, shape (n,)
        The residuals.
    max_lag : int
        Largest lag summed.

    Returns
    -------
    float
        ``kappa``: 1 for white residuals; 1 also when ``r`` is constant.

    Examples
    --------
    >>> import numpy as np
    >>> kappa = autocorrelation_factor(np.random.default_rng(0).standard_normal(20000))
    >>> 0.9 < kappa < 1.1
    True
    """
    x = np.asarray(r, float) - np.mean(r)
    n = x.size
    f = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[: min(n, max_lag)]
    if acf[0] <= 0:
        return 1.0
    rho = acf / acf[0]
    below = np.nonzero(rho[1:] <= 0.0)[0]
    k = int(below[0]) + 1 if below.size else rho.size
    return max(1.0, float(1.0 + 2.0 * np.sum(rho[1:k])))


def _solve(
    resid: Callable[[dict[str, float]], NDArray[np.float64]], free: Sequence[Param], fixed: dict[str, float]
) -> tuple[Any, NDArray[np.float64], float, float, NDArray[np.float64]]:
    """The least-squares solution, the covariance ``s^2 (J^T J)^-1`` (for the identifiability checks only),
    the residuals' autocorrelation factor, the scaled Jacobian's condition number and each parameter's share of
    its weakest directions."""
    names = [p.name for p in free]

    def fun(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return resid({**fixed, **dict(zip(names, x, strict=True))})

    x0 = np.array([min(max(p.start, p.lower), p.upper) for p in free])  # a start outside its bounds: clipped
    scale = np.array([max(abs(p.start), 1e-3 * (p.upper - p.lower), 1e-12) for p in free])
    res = least_squares(
        fun, x0, bounds=([p.lower for p in free], [p.upper for p in free]), x_scale=scale, diff_step=1e-6
    )
    kappa = autocorrelation_factor(res.fun)
    J = res.jac
    dof = max(res.fun.size - len(free), 1)
    cov = np.linalg.pinv(J.T @ J) * (2 * res.cost / dof)
    Js = J * np.maximum(np.abs(res.x), scale)
    _, sv, vt = np.linalg.svd(Js, full_matrices=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")
    weak = vt[sv < sv[0] / MAX_CONDITION]
    null = np.max(np.abs(weak), axis=0) if weak.size else np.zeros(len(free))
    return res, cov, kappa, cond, null


def fit_output_error(
    resid: Callable[[dict[str, float]], NDArray[np.float64]],
    params: Sequence[Param],
    *,
    fixed: dict[str, float] | None = None,
    method: str = "output error",
    segments: Sequence[int] | None = None,
    rounded: Sequence[Rounded | None] | None = None,
) -> OEFit:
    """Output-error least squares of ``params``, fixing at the datasheet what the data cannot separate.

    ``resid(values)`` (weighted simulated minus recorded) is minimised by :func:`scipy.optimize.least_squares`.
    While two estimates correlate beyond ``|r| > 0.99`` or the column-scaled Jacobian's condition number
    exceeds 1e5, one parameter of the group that has a datasheet value is fixed there and the fit repeated.
    Intervals come from a residual block bootstrap within each recording (:mod:`furutalab.ident.uncertainty`).

    Parameters
    ----------
    resid : callable
        ``resid(values) -> ndarray``: the weighted residuals for a dict of parameter values (free and fixed).
    params : sequence of Param
        The free parameters.
    fixed : dict of str to float, optional
        Values passed to ``resid`` but not fitted.
    method : str
        Name of the fit, carried into the estimates.
    segments : sequence of int, optional
        Lengths of the recordings (or channels) whose residuals ``resid`` concatenates, so each is
        bootstrapped on its own; default one recording.
    rounded : sequence of (Rounded or None), optional
        Per segment, its recorded samples when they are an encoder's rounded readings, whose rounding is
        redrawn rather than resampled (:func:`furutalab.ident.uncertainty.block_resample`).

    Returns
    -------
    OEFit
        The estimates, draws, diagnostics and notes on what was fixed.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 1, 200)
    >>> y = 2.0 * np.exp(-3.0 * t) + 0.01 * np.random.default_rng(1).standard_normal(t.size)
    >>> f = fit_output_error(lambda p: p["a"] * np.exp(-p["b"] * t) - y,
    ...                      [Param("a", 1.0, 0.0, 10.0), Param("b", 1.0, 0.0, 10.0)])
    >>> round(f.value("a"), 1), round(f.value("b"), 1)
    (2.0, 3.0)
    """
    fixed = dict(fixed or {})
    free = list(params)
    notes: list[str] = []
    dropped: list[str] = []
    while True:
        res, cov, kappa, cond, null = _solve(resid, free, fixed)
        sd = np.sqrt(np.maximum(np.diag(cov), 1e-300))
        corr = cov / np.outer(sd, sd)
        np.fill_diagonal(corr, 0.0)
        i, j = np.unravel_index(int(np.argmax(np.abs(corr))), corr.shape)
        r = float(corr[i, j]) if corr.size else 0.0
        if len(free) < 2 or (abs(r) <= MAX_CORRELATION and cond <= MAX_CONDITION):
            break
        groups = []
        if abs(r) > MAX_CORRELATION:
            groups.append(([int(j), int(i)], f"estimates correlate at {r:+.4f}"))
        if cond > MAX_CONDITION:  # a direction the data cannot see: the parameters that move along it
            q_all = [int(q) for q in np.argsort(-null) if null[q] > 0.2]
            groups.append((q_all, f"the fit's condition number is {cond:.3g}"))
        choice = [(g, w) for g, w in groups if any(free[q].datasheet is not None for q in g)]
        if not choice:
            g, why = groups[0]
            notes.append(
                f"{', '.join(free[q].name for q in g)}: {why} and none has a datasheet value; their intervals are "
                "wide and honest, but only their combination is identified"
            )
            break
        group, why = choice[0]
        pick = [q for q in group if free[q].datasheet is not None]
        k = pick[0]
        others = ", ".join(free[q].name for q in group if q != k)
        notes.append(
            f"this recording cannot separate {free[k].name} from {others} ({why}): "
            f"{free[k].name} fixed at its datasheet value {free[k].datasheet:.6g}"
        )
        fixed[free[k].name] = float(free[k].datasheet)  # type: ignore[arg-type]
        dropped.append(free[k].name)
        free.pop(k)
    draws = bootstrap_draws(res.jac, res.fun, res.x, [p.physical for p in free], segments, rounded=rounded)
    return OEFit(
        tuple(p.name for p in free),
        res.x.copy(),
        np.atleast_2d(np.cov(draws.T)),
        res.fun.copy(),
        kappa,
        cond,
        fixed,
        tuple(notes),
        method,
        tuple(dropped),
        draws,
        tuple(p.physical for p in free),
    )


def propagate(
    fit: OEFit,
    resid: Callable[[dict[str, float]], NDArray[np.float64]],
    nuisance: dict[str, NDArray[np.float64]],
    *,
    step: float = 1e-4,
) -> OEFit:
    """Carry the uncertainty of quantities a fit held fixed into its draws.

    The fit's parameters move with the nuisance draws by the linearisation ``dx = -J_x^+ J_n dn`` of
    ``resid`` (finite differences), kept inside their physical bounds.

    Parameters
    ----------
    fit : OEFit
        The fit, whose ``fixed`` holds every name of ``nuisance``.
    resid : callable
        The residual function the fit minimised (``resid(values) -> ndarray``).
    nuisance : dict of str to ndarray
        Draws of each fixed quantity, each shape ``(n_boot,)`` (as many as ``fit.draws`` has rows, paired row
        by row).
    step : float
        Relative finite-difference step.

    Returns
    -------
    OEFit
        ``fit`` with the shifted draws and their covariance; the point estimates are unchanged.
    """
    point = {**fit.fixed, **dict(zip(fit.names, fit.x.tolist(), strict=True))}
    r0 = resid(point)

    def column(name: str) -> NDArray[np.float64]:
        h = step * max(abs(point[name]), 1e-12)
        return (resid({**point, name: point[name] + h}) - r0) / h

    names = list(nuisance)
    Jx = np.column_stack([column(n) for n in fit.names])
    Jn = np.column_stack([column(n) for n in names])
    S = -np.linalg.pinv(Jx) @ Jn
    dn = np.column_stack([nuisance[n] - point[n] for n in names])
    draws = shift_draws(fit.draws, fit.x, dn @ S.T, fit.physical)
    with np.errstate(over="ignore", invalid="ignore"):  # draws over hundreds of decades: a variance past float
        cov = np.atleast_2d(np.cov(draws.T))
    # an entry past float range keeps the fit's linearised value (the interval comes from the draws either way)
    cov = np.where(np.isfinite(cov), cov, np.atleast_2d(fit.cov))
    return dataclasses.replace(fit, draws=draws, cov=cov)
