"""Physical parameters split from the combinations a recording identifies (docs/identification.md, "What the
recordings identify").

A free oscillation with the arm held sees ``omega_p^2 = m g l / G`` and the bearing friction over ``G``
(``G = J_pen + m l^2``, the pendulum's inertia about its pivot); a cable return sees the cable stiffness and the
arm friction over the total arm inertia ``E = J_arm + m R^2``; a voltage pulse, whose torque ``k_m I_m`` is
known, sees ``E`` itself. The physical values follow only with the datasheet's ``m``, ``l``, ``R`` and ``g``:

* ``G = m g l / omega_p^2`` and ``J_pen = G - m l^2``; ``b_p = (b_p/G) G``, ``T_pen = (T_pen/G) G``;
* ``J_arm = E - m R^2`` (a small difference of larger numbers); ``k_cable = (k/E) E`` and so on.

The datasheet values are uncertain (:data:`QUBE_TOLERANCE`, 95 % half-widths, assumed normal and independent);
each split is computed draw by draw from the fit's bootstrap draws and draws of the datasheet values, and its
interval is the draws' percentile interval, conditioned on the physical bound (a split below zero is not a
possible rig).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from furutalab.ident.fits import Estimate
from furutalab.ident.uncertainty import interval
from furutalab.plant.params import PendulumParams

__all__ = ["Tolerance", "QUBE_TOLERANCE", "EXACT", "datasheet_draws", "split", "derive"]


@dataclass(frozen=True)
class Tolerance:
    """95 % half-widths of the datasheet values.

    Parameters
    ----------
    m : float
        Pendulum mass [kg].
    l : float
        Its centre-of-mass distance [m].
    R : float
        The arm length [m].
    g : float
        The local gravity [m/s^2].
    """

    m: float
    l: float  # noqa: E741 - the paper's symbol
    R: float
    g: float


#: assumed for a QUBE-Servo 3: the 24 g pendulum to +-0.5 g, lengths to +-0.5 mm (l, half the 129 mm link) and
#: +-1 mm (R, the 85 mm arm, to the pendulum's pivot), g = 9.81 +-0.03 m/s^2 (latitude and altitude unknown)
QUBE_TOLERANCE = Tolerance(m=0.0005, l=0.0005, R=0.001, g=0.03)
#: a simulated rig, whose datasheet is the truth
EXACT = Tolerance(0.0, 0.0, 0.0, 0.0)


def datasheet_draws(p: PendulumParams, tol: Tolerance, n: int, seed: int = 1) -> dict[str, NDArray[np.float64]]:
    """``n`` draws of ``m``, ``l``, ``R``, ``g`` about ``p``'s values, normal with ``tol`` as 95 % half-widths.

    Parameters
    ----------
    p : PendulumParams
        The datasheet values.
    tol : Tolerance
        Their 95 % half-widths.
    n : int
        Draws.
    seed : int
        Random seed.

    Returns
    -------
    dict of str to ndarray
        ``m``, ``l``, ``R``, ``g``: ``n`` draws each.

    Examples
    --------
    >>> d = datasheet_draws(PendulumParams.preset("paper"), EXACT, 3)
    >>> sorted(d), d["m"].shape
    (['R', 'g', 'l', 'm'], (3,))
    """
    rng = np.random.default_rng(seed)
    return {k: getattr(p, k) + getattr(tol, k) / 1.96 * rng.standard_normal(n) for k in ("m", "l", "R", "g")}


def split(
    name: str,
    draws: NDArray[np.float64],
    value: float,
    method: str,
    *,
    lower: float = 0.0,
) -> Estimate:
    """An :class:`Estimate` of a split from its draws.

    Parameters
    ----------
    name : str
        The quantity.
    draws : ndarray
        Its draws.
    value : float
        Its point estimate.
    method : str
        How it was derived.
    lower : float
        The physical lower bound.

    Returns
    -------
    Estimate
        The point ``value`` and the percentile interval of the draws above ``lower`` (how many fell below is
        stated in the method when any did).
    """
    ok = draws[draws > lower]
    cut = 1.0 - ok.size / max(draws.size, 1)
    if cut > 0:
        method += f"; {100 * cut:.1f} % of the draws fell below {lower:g} and were dropped"
    ci = interval(ok) if ok.size else (lower, lower)
    return Estimate(name, float(value), ci, method, float("nan"))


def derive(
    formulas: dict[str, tuple[Callable[..., NDArray[np.float64]], str]],
    point: dict[str, float],
    draws: dict[str, NDArray[np.float64]],
) -> dict[str, Estimate]:
    """Apply each ``{name: (f, how)}`` to the point values and to the draws.

    Parameters
    ----------
    formulas : dict
        ``{name: (f, how)}``: ``f`` takes keyword arrays (the keys of ``point``), ``how`` says what it assumes.
    point : dict of str to float
        The point values.
    draws : dict of str to ndarray
        The draws of the same names.

    Returns
    -------
    dict of str to Estimate
        One :func:`split` per formula.

    Examples
    --------
    >>> import numpy as np
    >>> e = derive({"y": (lambda x, **_: 2 * x, "y = 2 x")}, {"x": 1.0}, {"x": 1 + 0.01 * np.arange(-50, 51)})
    >>> e["y"].value, tuple(round(v, 2) for v in e["y"].ci95)
    (2.0, (1.05, 2.95))
    """
    out = {}
    for name, (f, how) in formulas.items():
        out[name] = split(name, np.asarray(f(**draws), float), float(f(**point)), how)
    return out
