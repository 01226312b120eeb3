"""Fits of the identification: arm FRF, friction staircase, free oscillation; estimates with intervals."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.signal import cont2discrete

from furutalab.errors import ParameterError
from furutalab.ident.compression import FRF
from furutalab.plant.params import PendulumParams


# ------------------------------------------------------------------------------------ fits
@dataclass(frozen=True)
class Estimate:
    """A fitted parameter: ``value``, its 95 % confidence interval, and the fit it came from.

    Attributes
    ----------
    name : str
        The :class:`~furutalab.plant.params.PendulumParams` field it estimates (e.g. ``"J_arm"``, ``"c"``,
        ``"T_c"``, ``"J_pen"``, ``"b_p"``).
    value : float
        The estimate, in the field's SI unit.
    ci95 : tuple of float
        ``(low, high)``, the 95 % confidence interval (``value -/+ 1.96`` standard deviations), same unit.
    method : str
        The fit it came from (e.g. ``"FRF output-error"``, ``"friction staircase"``).
    residual_rms : float
        RMS of the fit's residuals (normalised by the standard errors for the FRF fit, [N m] for the
        staircase).
    true : float or None
        The true value when known (a simulated rig), else None.
    """

    name: str
    value: float
    ci95: tuple[float, float]
    method: str
    residual_rms: float
    true: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """The estimate as a JSON-ready dict.

        Returns
        -------
        dict
            Keys ``estimate``, ``ci95`` (a two-element list), ``method``, ``residual_rms`` (None for a derived
            quantity, which has no residuals of its own: JSON has no NaN), ``true``.
        """
        return {
            "estimate": self.value,
            "ci95": list(self.ci95),
            "method": self.method,
            "residual_rms": self.residual_rms if np.isfinite(self.residual_rms) else None,
            "true": self.true,
        }


def _ci(res: Any, dof: int) -> NDArray[np.float64]:
    """Standard deviations of a least_squares solution from ``(J^T J)^-1 s^2``."""
    J = res.jac
    s2 = 2 * res.cost / max(dof, 1)
    cov = np.linalg.pinv(J.T @ J) * s2
    return np.sqrt(np.maximum(np.diag(cov), 0.0))


def arm_model(
    J: float, c: float, f: NDArray[np.float64], dt: float, *, lag: float = 0.0, delay: int = 0
) -> NDArray[np.complex128]:
    """Frequency response of the ZOH-sampled ``1/(J s^2 + c s)`` times ``1/(lag s + 1)`` and ``z^-delay``.

    The model of the arm with the pendulum removed, torque to angle (docs/identification.md section 3).

    Parameters
    ----------
    J : float
        Arm inertia about the motor axis [kg m^2].
    c : float
        Viscous friction of the arm [N m s/rad].
    f : ndarray, shape (K,)
        Frequencies [Hz].
    dt : float
        Sample time of the zero-order hold [s].
    lag : float
        Time constant of the first-order actuator lag [s] (0: none).
    delay : int
        Computation delay [samples].

    Returns
    -------
    ndarray of complex, shape (K,)
        ``G(exp(2 pi j f dt))`` [rad/(N m)].

    Examples
    --------
    >>> import numpy as np
    >>> G = arm_model(1e-3, 1e-3, np.array([0.1]), 1e-3)
    >>> bool(np.isclose(G[0], 1 / (1e-3 * (0.2j * np.pi) ** 2 + 1e-3 * 0.2j * np.pi), rtol=1e-3))
    True
    """
    num = np.array([1.0])
    den = np.polymul([J, c, 0.0], [lag, 1.0]) if lag > 0 else np.array([J, c, 0.0])
    nz, dz, _ = cont2discrete((num, den), dt, method="zoh")
    nz = np.atleast_1d(np.squeeze(nz))
    z = np.exp(2j * np.pi * f * dt)
    return np.polyval(nz, z) / np.polyval(dz, z) * z ** (-delay)


def fit_arm_frf(
    frf: FRF,
    *,
    lag: float = 0.0,
    delay: int = 0,
    start: tuple[float, float] | None = None,
    true: tuple[float, float] | None = None,
) -> tuple[Estimate, Estimate, NDArray[np.float64]]:
    """Output-error fit of ``J_arm`` and ``c`` to an arm FRF (pendulum removed).

    Weighted nonlinear least squares in frequency (scipy ``least_squares``) of :func:`arm_model` against
    ``frf.G``, each bin weighted by its standard error (docs/identification.md section 3).

    Parameters
    ----------
    frf : FRF
        The measured arm response (:func:`~furutalab.ident.compression.compress`).
    lag : float
        Known actuator lag time constant [s].
    delay : int
        Known computation delay [samples].
    start : tuple of float, optional
        Initial ``(J_arm [kg m^2], c [N m s/rad])``. By default a Levy-type linear fit of ``1/G``.
    true : tuple of float, optional
        True ``(J_arm, c)`` to carry into the estimates (a simulated rig).

    Returns
    -------
    J_arm : Estimate
        Arm inertia [kg m^2] with its 95 % interval from the Jacobian.
    c : Estimate
        Viscous friction [N m s/rad].
    residuals : ndarray, shape (2 K,)
        Normalised residuals ``(G_model - G) / se``, real parts then imaginary parts.
    """
    G, se = frf.G, np.maximum(frf.se, 1e-12 * np.abs(frf.G))
    if start is None:  # Levy-type linear start: 1/G = J s^2 + c s (biased by noise, only a start)
        s = 2j * np.pi * frf.f
        A = np.column_stack([s**2, s])
        sol = np.linalg.lstsq(np.vstack([A.real, A.imag]), np.concatenate([(1 / G).real, (1 / G).imag]), rcond=None)[0]
        start = (abs(sol[0]), abs(sol[1]) + 1e-3)

    def resid(th: NDArray[np.float64]) -> NDArray[np.float64]:
        r = (arm_model(th[0], th[1], frf.f, frf.dt, lag=lag, delay=delay) - G) / se
        return np.concatenate([r.real, r.imag])

    res = least_squares(resid, np.array(start, dtype=float), x_scale="jac", bounds=([1e-9, 0.0], [np.inf, np.inf]))
    sd = _ci(res, 2 * G.size - 2)
    rms = float(np.sqrt(np.mean(res.fun**2)))
    est = []
    for i, name in enumerate(("J_arm", "c")):
        v = float(res.x[i])
        est.append(
            Estimate(
                name,
                v,
                (v - 1.96 * sd[i], v + 1.96 * sd[i]),
                "FRF output-error",
                rms,
                None if true is None else true[i],
            )
        )
    return est[0], est[1], res.fun


def fit_staircase(
    v: NDArray[np.float64], tau: NDArray[np.float64], *, true: tuple[float, float] | None = None
) -> tuple[Estimate, Estimate, NDArray[np.float64]]:
    """Least squares ``tau = T_c sgn(v) + c v`` over the staircase levels (Fig. 3).

    Parameters
    ----------
    v : array_like, shape (L,)
        Steady arm speed of each level [rad/s].
    tau : array_like, shape (L,)
        Mean torque holding that speed [N m].
    true : tuple of float, optional
        True ``(T_c, c)`` to carry into the estimates (a simulated rig).

    Returns
    -------
    T_c : Estimate
        Coulomb friction [N m] with its 95 % interval.
    c : Estimate
        Viscous friction [N m s/rad].
    residuals : ndarray, shape (L,)
        ``tau - T_c sgn(v) - c v`` [N m].

    Examples
    --------
    >>> import numpy as np
    >>> v = np.array([-2.0, -1.0, 1.0, 2.0])
    >>> T_c, c, r = fit_staircase(v, 0.01 * np.sign(v) + 0.002 * v)
    >>> round(T_c.value, 6), round(c.value, 6)
    (0.01, 0.002)
    """
    vv, tt = np.asarray(v, float), np.asarray(tau, float)
    A = np.column_stack([np.sign(vv), vv])
    x, *_ = np.linalg.lstsq(A, tt, rcond=None)
    r = tt - A @ x
    dof = max(vv.size - 2, 1)
    s2 = float(r @ r) / dof
    sd = np.sqrt(np.diag(np.linalg.inv(A.T @ A)) * s2)
    rms = float(np.sqrt(np.mean(r**2)))
    out = []
    for i, name in enumerate(("T_c", "c")):
        out.append(
            Estimate(
                name,
                float(x[i]),
                (float(x[i] - 1.96 * sd[i]), float(x[i] + 1.96 * sd[i])),
                "friction staircase",
                rms,
                None if true is None else true[i],
            )
        )
    return out[0], out[1], r


def identify_params(estimates: dict[str, Estimate], known: PendulumParams) -> PendulumParams:
    """Assemble a :class:`PendulumParams` from the fitted J_arm, c, J_pen, b_p and the measured m, R, l, g.

    Parameters
    ----------
    estimates : dict of str to Estimate
        Must hold ``J_arm``, ``c``, ``J_pen`` and ``b_p``; other entries are ignored.
    known : PendulumParams
        The parameters measured directly (masses, lengths, gravity); the four fitted fields are replaced.

    Returns
    -------
    PendulumParams
        ``known`` with the fitted values.

    Raises
    ------
    ParameterError
        When one of the four estimates is missing.
    """
    need = ("J_arm", "c", "J_pen", "b_p")
    missing = [k for k in need if k not in estimates]
    if missing:
        raise ParameterError(f"estimates lack {missing}")
    return known.replace(**{k: estimates[k].value for k in need})
