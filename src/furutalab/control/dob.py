"""Disturbance observer (Section 3.2, Fig. 2, Eqs. 30-32): Q filters, nominal inverse, discretisation,
frequency analysis.

The observer estimates the torque-channel disturbance from the measured angles and the applied torque::

    d_hat = Q (E s^2 + c s) theta + Q (F s^2) phi - Q u_app        ('simo', the default)
    d_hat = Q (J_n s^2 + c_n s) theta - Q u_app                      ('rigid', Umeno-Hori)

and the controller applies ``u = u_c - d_hat``. ``[E s^2 + c s, F s^2]`` is the first row of the
linearised Eq. (1), an exact polynomial left inverse of the model (2); inverting the full ``theta/u``
is impossible because it is non-minimum-phase (zero at +sqrt(m g l / G) = +6.42 rad/s).

Discretisation (docs/dob.md): the torque path is the ZOH equivalent of Q (exact for the held
torque, strictly proper); the angle paths are the Tustin equivalents of the biproper ``Q P_n^-1``
(ZOH there would break the cancellation of its large feed-through).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from math import comb
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy.signal import cont2discrete

from furutalab._validate import integer, real_scalar
from furutalab.errors import DesignError, ParameterError
from furutalab.plant.model import LinearModel, linearize
from furutalab.plant.params import PendulumParams

__all__ = [
    "QFilter",
    "DOBDesign",
    "q_filter",
    "q_filter_modified",
    "q_filter_binomial",
    "design",
    "false_estimate",
    "sensitivities",
    "INVERSES",
]

INVERSES = ("simo", "rigid")


@dataclass(frozen=True)
class QFilter:
    """A low-pass Q filter ``num(s)/den(s)`` of the disturbance observer (Eqs. 31-32, docs/dob.md).

    Made by :func:`q_filter`, :func:`q_filter_binomial` or :func:`q_filter_modified`.

    Parameters
    ----------
    num, den : ndarray
        Numerator and denominator coefficients in descending powers of s.
    name : str
        A label for summaries and plots.
    params : dict of str to float
        The design parameters the filter was made from (order, tau, alpha, beta, ...).

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab.control.dob import QFilter
    >>> q = QFilter(num=np.array([1.0]), den=np.array([0.01, 1.0]))
    >>> q.relative_degree, complex(q(0.0))
    (1, (1+0j))
    """

    num: NDArray[np.float64]
    den: NDArray[np.float64]
    name: str = "Q"
    params: dict[str, float] = field(default_factory=dict)

    def __call__(self, s: Any) -> Any:
        """Evaluate ``Q(s)``.

        Parameters
        ----------
        s : complex or ndarray
            Laplace variable(s), e.g. ``1j * w`` with ``w`` in rad/s.

        Returns
        -------
        complex or ndarray
            ``num(s) / den(s)``.
        """
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    @property
    def tf(self) -> Any:
        """The python-control transfer function."""
        import control

        return control.tf(self.num, self.den)

    @property
    def relative_degree(self) -> int:
        """Degree of the denominator minus that of the numerator (>= 2 for the observer)."""
        return len(np.trim_zeros(self.den, "f")) - len(np.trim_zeros(self.num, "f"))

    @property
    def poles(self) -> NDArray[Any]:
        """Roots of the denominator [rad/s]."""
        return np.roots(self.den)

    @property
    def zeros(self) -> NDArray[Any]:
        """Roots of the numerator [rad/s]."""
        return np.roots(self.num)

    def discretize(self, dt: float, method: Literal["zoh", "tustin"] = "zoh") -> tuple[np.ndarray, np.ndarray]:
        """Return a discrete realisation ``(num_z, den_z)`` in powers of ``z^-1`` (scipy ``cont2discrete``).

        Parameters
        ----------
        dt : float
            Sample time [s].
        method : {"zoh", "tustin"}
            Zero-order hold or bilinear (Tustin) transform.

        Returns
        -------
        num_z, den_z : ndarray
            Coefficients normalised so that ``den_z[0] = 1``, of equal length.

        Raises
        ------
        ParameterError
            If ``method`` is neither or ``dt`` is not positive.

        Examples
        --------
        >>> from furutalab import dob
        >>> num_z, den_z = dob.q_filter_modified().discretize(1e-3)
        >>> float(den_z[0]), round(float(num_z.sum() / den_z.sum()), 9)  # unit DC gain kept
        (1.0, 1.0)
        """
        return _c2d(self.num, self.den, dt, method)

    def peak(self) -> tuple[float, float]:
        """Return the largest ``|Q(jw)|`` and its frequency (on a dense logarithmic grid, refined).

        Returns
        -------
        peak : float
            ``max |Q(jw)|`` over 0.1 to 1e4 rad/s.
        w_peak : float
            Where it is reached [rad/s].
        """
        w = np.logspace(-1, 4, 20001)
        mag = np.abs(self(1j * w))
        i = int(np.argmax(mag))
        wf = np.linspace(w[max(i - 1, 0)], w[min(i + 1, w.size - 1)], 2001)
        mf = np.abs(self(1j * wf))
        j = int(np.argmax(mf))
        return float(mf[j]), float(wf[j])


def _c2d(num: np.ndarray, den: np.ndarray, dt: float, method: str) -> tuple[np.ndarray, np.ndarray]:
    m = {"zoh": "zoh", "tustin": "bilinear"}.get(method)
    if m is None:
        raise ParameterError(f"method must be 'zoh' or 'tustin', got {method!r}")
    num_t = np.trim_zeros(np.atleast_1d(np.asarray(num, dtype=np.float64)), "f")
    if num_t.size == 0:
        k = len(den)
        return np.zeros(k), _c2d(np.array([1.0]), den, dt, method)[1]
    nz, dz, _ = cont2discrete((num_t, np.atleast_1d(den)), real_scalar("dt", dt, positive=True), method=m)
    nz = np.atleast_1d(np.squeeze(nz))
    dz = np.atleast_1d(np.squeeze(dz))
    k = dz.size
    nz = np.concatenate([np.zeros(k - nz.size), nz]) if nz.size < k else nz
    return nz / dz[0], dz / dz[0]


def q_filter(order: int, tau: float, coefficients: Sequence[float]) -> QFilter:
    """Umeno's Q filter of Eq. (31), relative degree 2.

    The filter is::

        Q(s) = (1 + sum_{k=1}^{N-2} a_k (s tau)^k) / (1 + sum_{k=1}^{N} a_k (s tau)^k)

    Parameters
    ----------
    order : int
        N >= 2, the order of the filter.
    tau : float
        Time constant [s], the inverse of the cut-off frequency.
    coefficients : sequence of N floats
        ``a_1 ... a_N``; all positive for a stable filter (checked on the poles).

    Returns
    -------
    QFilter
        The filter, relative degree 2, unit DC gain.

    Raises
    ------
    ParameterError
        If ``order < 2``, ``tau`` is not positive, the coefficients are not ``order`` finite values with
        ``a_N != 0``, or the filter is unstable.

    Examples
    --------
    >>> from furutalab import dob
    >>> q = dob.q_filter(3, 1 / 46.0, [3.0, 3.0, 1.0])  # the binomial filter, Eq. (32) with alpha = 1
    >>> q.relative_degree, bool(abs(q(0.0)) == 1.0)
    (2, True)
    """
    N = integer("order", order, minimum=2)
    t = real_scalar("tau", tau, positive=True)
    a = np.asarray(coefficients, dtype=np.float64)
    if a.shape != (N,):
        raise ParameterError(f"coefficients must hold order = {N} values a_1..a_N, got {a.size}")
    if not np.all(np.isfinite(a)) or a[-1] == 0:
        raise ParameterError(f"coefficients must be finite with a_N != 0, got {a.tolist()}")
    # ascending powers of s, then reversed to descending
    den_asc = np.concatenate([[1.0], a * t ** np.arange(1, N + 1)])
    num_asc = np.concatenate([[1.0], a[: N - 2] * t ** np.arange(1, N - 1)])
    q = QFilter(
        num=num_asc[::-1].copy(),
        den=den_asc[::-1].copy(),
        name=f"Umeno N={N}",
        params={"order": N, "tau": t, **{f"a{k + 1}": float(v) for k, v in enumerate(a)}},
    )
    if np.max(q.poles.real) >= 0:
        raise ParameterError(f"the Q filter with coefficients {a.tolist()} is unstable (poles {q.poles})")
    return q


def q_filter_binomial(order: int = 3, tau: float = 1 / 46.0) -> QFilter:
    """Eq. (31) with binomial coefficients ``a_k = C(N, k)``, denominator ``(tau s + 1)^N``.

    For N = 3 this is ``(3 tau s + 1) / (tau s + 1)^3``, the paper's Eq. (32) with alpha = 1.

    Parameters
    ----------
    order : int
        N >= 2.
    tau : float
        Time constant [s]; the default 1/46 s matches the paper's beta = 46 rad/s.

    Returns
    -------
    QFilter
        The filter, all poles at ``-1 / tau``.

    Raises
    ------
    ParameterError
        If ``order < 2`` or ``tau`` is not positive.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import dob
    >>> np.round(dob.q_filter_binomial(3, 0.1).poles.real, 3)
    array([-10., -10., -10.])
    """
    N = integer("order", order, minimum=2)
    return q_filter(N, tau, [comb(N, k) for k in range(1, N + 1)])


def q_filter_modified(alpha: float = 0.3, beta: float = 46.0) -> QFilter:
    """The paper's modified third-order filter, Eq. (32)::

        Q(s) = (3 beta^2 s + alpha beta^3) / (s^3 + 3 alpha beta s^2 + 3 beta^2 s + alpha beta^3)

    It is Eq. (31) with N = 3, tau = 1/beta, a = (3/alpha, 3, 1/alpha). The paper's alpha = 0.3 and
    beta = 46 give a resonant filter: ``|Q|`` peaks at 2.27 (+7.1 dB) near 74 rad/s (docs/dob.md);
    alpha = 1 is the binomial filter.

    Parameters
    ----------
    alpha : float
        Shape parameter, > 0 (the paper: 0.3).
    beta : float
        Bandwidth parameter [rad/s], > 0 (the paper: 46).

    Returns
    -------
    QFilter
        The filter, relative degree 2, unit DC gain.

    Raises
    ------
    ParameterError
        If ``alpha`` or ``beta`` is not positive.

    Examples
    --------
    >>> from furutalab import dob
    >>> q = dob.q_filter_modified()  # alpha = 0.3, beta = 46
    >>> q.relative_degree, round(q.peak()[0], 2), float(abs(q(0.0)))
    (2, 2.27, 1.0)
    """
    a = real_scalar("alpha", alpha, positive=True)
    b = real_scalar("beta", beta, positive=True)
    return QFilter(
        num=np.array([0.0, 0.0, 3 * b**2, a * b**3]),
        den=np.array([1.0, 3 * a * b, 3 * b**2, a * b**3]),
        name=f"modified alpha={a:g} beta={b:g}",
        params={"alpha": a, "beta": b},
    )


@dataclass(frozen=True)
class DOBDesign:
    """A discretised disturbance observer (Section 3.2, Fig. 2), made by :func:`design` (docs/dob.md).

    Parameters
    ----------
    q : QFilter
        The continuous Q filter (Eq. 31 or 32).
    inverse : {"simo", "rigid"}
        The nominal inverse (see :func:`design`).
    angles : {"raw", "lpf-matched"}
        What the angle paths are fed with: raw encoder angles, or angles already filtered by the sensor
        LPF ``F(s)`` (then the same F sits in the torque path, ``ZOH{Q F}``).
    dt : float
        Sample time [s].
    pn_inv_theta, pn_inv_phi : ndarray
        The nominal inverse polynomials in s (descending), acting on theta and phi.
    y_num_theta, y_num_phi, y_den : ndarray
        Tustin realisation of ``Q P_n^-1`` on each angle (common denominator), in powers of z^-1.
    u_num, u_den : ndarray
        ZOH realisation of ``Q`` (or ``Q F``) on the applied torque; ``u_num[0] = 0`` (strictly proper).
    delay : int
        Samples between the command and the torque on the plant (0, or 1 with a computation delay).
    lpf : (float, float) or None
        The sensor LPF's ``(omega_n [rad/s], zeta)`` with ``angles="lpf-matched"``, else None.
    """

    q: QFilter
    inverse: str
    angles: str
    dt: float
    pn_inv_theta: NDArray[np.float64]
    pn_inv_phi: NDArray[np.float64]
    y_num_theta: NDArray[np.float64]
    y_num_phi: NDArray[np.float64]
    y_den: NDArray[np.float64]
    u_num: NDArray[np.float64]
    u_den: NDArray[np.float64]
    delay: int
    lpf: tuple[float, float] | None

    def summary(self) -> dict[str, Any]:
        """Return the design choices as a JSON-ready dict (Q filter, inverse, angles, dt, delay, LPF).

        Returns
        -------
        dict
            The choices, without the discrete coefficients.
        """
        return {
            "q": self.q.name,
            "q_params": self.q.params,
            "inverse": self.inverse,
            "angles": self.angles,
            "dt": self.dt,
            "delay": self.delay,
            "lpf": self.lpf,
        }

    def nominal_inverse(self, s: Any) -> tuple[Any, Any]:
        """Evaluate the nominal inverse ``(N_theta(s), N_phi(s))``, with ``d_hat = Q (N_theta theta + N_phi phi - u)``.

        Parameters
        ----------
        s : complex or ndarray
            Laplace variable(s).

        Returns
        -------
        N_theta, N_phi : complex or ndarray
            The inverse polynomials on theta and phi [N m/rad] at ``s``.
        """
        return np.polyval(self.pn_inv_theta, s), np.polyval(self.pn_inv_phi, s)


def lpf_polynomials(omega_n: float, zeta: float) -> tuple[np.ndarray, np.ndarray]:
    """The paper's sensor filter ``F(s) = wn^2 / (s^2 + 2 zeta wn s + wn^2)`` (Section 4: 100 rad/s, 0.7)."""
    wn = real_scalar("omega_n", omega_n, positive=True)
    z = real_scalar("zeta", zeta, positive=True)
    return np.array([wn**2]), np.array([1.0, 2 * z * wn, wn**2])


def design(
    params: PendulumParams,
    *,
    q: QFilter | None = None,
    inverse: str = "simo",
    dt: float = 1e-3,
    angles: str = "raw",
    lpf: tuple[float, float] = (100.0, 0.7),
    delay: int = 0,
    J_n: float | None = None,
    c_n: float | None = None,
) -> DOBDesign:
    """Design and discretise the disturbance observer for the nominal ``params``.

    Parameters
    ----------
    params : PendulumParams
        Nominal model ``P_n``.
    q : QFilter, optional
        Default: the paper's Eq. (32) with alpha = 0.3, beta = 46.
    inverse : {"simo", "rigid"}
        ``"simo"``: ``[E s^2 + c s, F s^2]`` on ``[theta, phi]`` (exact left inverse of model (2));
        ``"rigid"``: ``J_n s^2 + c_n s`` on theta only (defaults J_n = E, c_n = c). ``"theta"``, the inverse
        of the full theta/u, is refused: theta/u is non-minimum-phase.
    dt : float
        Sample time [s].
    angles : {"raw", "lpf-matched"}
        Raw encoder angles, or angles filtered by the sensor LPF (then ``Q F`` in the torque path).
    lpf : (omega_n [rad/s], zeta)
        The sensor LPF, used with ``angles="lpf-matched"``.
    delay : int
        0, or 1 with a one-sample computation delay: the torque path is fed the torque actually on
        the plant during each period.
    J_n : float, optional
        Nominal inertia [kg m^2] of the ``"rigid"`` inverse (default ``E = J_arm + m R^2``).
    c_n : float, optional
        Nominal viscous friction [N m s/rad] of the ``"rigid"`` inverse (default ``c``).

    Returns
    -------
    DOBDesign
        The Tustin angle paths, the ZOH torque path and the choices made.

    Raises
    ------
    DesignError
        If ``inverse="theta"`` (non-minimum-phase) or the Q filter's relative degree is below 2.
    ParameterError
        If an option is not one of its choices, ``delay`` is not 0 or 1, ``q`` is not a :class:`QFilter`, or
        a number is out of range.

    Examples
    --------
    >>> from furutalab import PendulumParams, dob
    >>> d = dob.design(PendulumParams.preset("paper"))
    >>> d.inverse, d.dt
    ('simo', 0.001)
    """
    if inverse == "theta":
        z = np.sqrt(params.m * params.g * params.l / params.G)
        raise DesignError(
            "the inverse of the full theta/u is refused: theta/u is non-minimum-phase (zeros at "
            f"+-{z:.3f} rad/s, one in the right half plane), so Q P_n^-1 would be unstable; use inverse='simo' "
            "(the exact left inverse [E s^2 + c s, F s^2] on [theta, phi]) or 'rigid'"
        )
    if inverse not in INVERSES:
        raise ParameterError(f"inverse must be one of {INVERSES} (or 'theta', refused), got {inverse!r}")
    if angles not in ("raw", "lpf-matched"):
        raise ParameterError(f"angles must be 'raw' or 'lpf-matched', got {angles!r}")
    d = integer("delay", delay, minimum=0)
    if d > 1:
        raise ParameterError(f"delay must be 0 or 1 samples, got {d}")
    qf = q_filter_modified() if q is None else q
    if not isinstance(qf, QFilter):
        raise ParameterError(f"q must be a QFilter, got {type(qf).__name__}")
    if qf.relative_degree < 2:
        raise DesignError(
            f"the Q filter must have relative degree >= 2 so that Q P_n^-1 is proper, got {qf.relative_degree}"
        )
    Ts = real_scalar("dt", dt, positive=True)
    if inverse == "simo":
        n_th = np.array([params.E, params.c, 0.0])
        n_ph = np.array([params.F, 0.0, 0.0])
    else:
        Jn = params.E if J_n is None else real_scalar("J_n", J_n, positive=True)
        cn = params.c if c_n is None else real_scalar("c_n", c_n, nonnegative=True)
        n_th = np.array([Jn, cn, 0.0])
        n_ph = np.array([0.0, 0.0, 0.0])
    qn, qd = qf.num, qf.den
    yth, yd = _c2d(np.polymul(qn, n_th), qd, Ts, "tustin")
    yph, yd2 = _c2d(np.polymul(qn, n_ph), qd, Ts, "tustin")
    if not np.allclose(yd, yd2):
        raise DesignError("internal: the angle paths must share the Q denominator")
    if angles == "lpf-matched":
        fn, fd = lpf_polynomials(*lpf)
        un, ud = _c2d(np.polymul(qn, fn), np.polymul(qd, fd), Ts, "zoh")
    else:
        un, ud = _c2d(qn, qd, Ts, "zoh")
    un[0] = 0.0  # ZOH of a strictly proper filter: exactly no feed-through
    return DOBDesign(
        q=qf,
        inverse=inverse,
        angles=angles,
        dt=Ts,
        pn_inv_theta=n_th,
        pn_inv_phi=n_ph,
        y_num_theta=yth,
        y_num_phi=yph,
        y_den=yd,
        u_num=un,
        u_den=ud,
        delay=d,
        lpf=(float(lpf[0]), float(lpf[1])) if angles == "lpf-matched" else None,
    )


# ------------------------------------------------------------------------------------- analysis
def _polyval_zinv(c: np.ndarray, zinv: np.ndarray) -> np.ndarray:
    return np.polyval(c[::-1], zinv)


def false_estimate(dob: DOBDesign, params: PendulumParams, w: Any) -> NDArray[np.float64]:
    """``|d_hat / u|`` of the discrete observer on the nominal linear plant at frequencies ``w`` [rad/s].

    Ideally 0: the angle paths reproduce exactly what the torque path predicts. The plant is the exact
    ZOH discretisation of model (2) (and, with ``angles="lpf-matched"``, the Tustin LPF after it);
    docs/dob.md.

    Parameters
    ----------
    dob : DOBDesign
        The discrete observer.
    params : PendulumParams
        The nominal plant (linearised upright, Eq. 2).
    w : float or array_like
        Frequencies [rad/s].

    Returns
    -------
    ndarray
        ``|d_hat / u|`` at each frequency (dimensionless), of the size of ``w``.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import PendulumParams, dob
    >>> p = PendulumParams.preset("paper")
    >>> np.round(dob.false_estimate(dob.design(p), p, [1.0, 10.0, 100.0]), 4)  # what no disturbance reads as
    array([0.    , 0.    , 0.0024])
    """
    from scipy.linalg import expm

    lin = linearize(params)
    T = dob.dt
    n = 4
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = lin.A
    M[:n, n:] = lin.B
    E = expm(M * T)
    Ad, Bd = E[:n, :n], E[:n, n:]
    ww = np.atleast_1d(np.asarray(w, dtype=np.float64))
    out = np.empty(ww.size)
    if dob.angles == "lpf-matched":
        fn, fd = lpf_polynomials(*dob.lpf)  # type: ignore[misc]
        Fz = _c2d(fn, fd, T, "tustin")
    for i, wi in enumerate(ww):
        z = np.exp(1j * wi * T)
        G = lin.C @ np.linalg.solve(z * np.eye(n) - Ad, Bd)  # [theta/u, phi/u]
        if dob.angles == "lpf-matched":
            G = G * (_polyval_zinv(Fz[0], 1 / z) / _polyval_zinv(Fz[1], 1 / z))
        den = _polyval_zinv(dob.y_den, 1 / z)
        qy = (_polyval_zinv(dob.y_num_theta, 1 / z) * G[0, 0] + _polyval_zinv(dob.y_num_phi, 1 / z) * G[1, 0]) / den
        qu = _polyval_zinv(dob.u_num, 1 / z) / _polyval_zinv(dob.u_den, 1 / z)
        out[i] = abs(qy - qu)
    return out


def sensitivities(dob: DOBDesign, actual: LinearModel | PendulumParams, w: Any) -> dict[str, NDArray[Any]]:
    """Continuous-time closed-loop maps of Eq. (30), generalised to the SIMO inverse.

    With ``u = u_c - d_hat``, ``d_hat = Q (N y - u)``, ``y = P (u + d) + xi`` and ``Pi = N P`` (1 for the
    nominal plant)::

        G_uy = P / (1 + Q (Pi - 1)),   G_dy = P (1 - Q) / (1 + Q (Pi - 1)),
        G_xiy = I - P Q N / (1 + Q (Pi - 1))

    For a SISO plant and ``N = 1/P_n`` these are exactly Eq. (30) (docs/dob.md).

    Parameters
    ----------
    dob : DOBDesign
        The observer (its continuous Q and nominal inverse are used).
    actual : LinearModel or PendulumParams
        The actual plant, a linearisation or parameters linearised upright.
    w : float or array_like
        Frequencies [rad/s].

    Returns
    -------
    dict of str to ndarray
        ``"G_uy"`` and ``"G_dy"`` of shape (len(w), 2) [rad/(N m)], ``"G_xiy"`` of shape (len(w), 2, 2),
        ``"Q"`` and ``"Pi"`` of shape (len(w),), and ``"w"`` [rad/s].

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import PendulumParams, dob
    >>> p = PendulumParams.preset("paper")
    >>> s = dob.sensitivities(dob.design(p), p, [0.1])
    >>> bool(np.allclose(s["Pi"], 1.0))  # nominal plant: N P = 1
    True
    """
    lin = actual if isinstance(actual, LinearModel) else linearize(actual)
    ww = np.atleast_1d(np.asarray(w, dtype=np.float64))
    G_uy = np.empty((ww.size, 2), complex)
    G_dy = np.empty((ww.size, 2), complex)
    G_xi = np.empty((ww.size, 2, 2), complex)
    Qv = dob.q(1j * ww)
    Piv = np.empty(ww.size, complex)
    for i, wi in enumerate(ww):
        s = 1j * wi
        P = (lin.C @ np.linalg.solve(s * np.eye(4) - lin.A, lin.B))[:, 0]
        Nth, Nph = dob.nominal_inverse(s)
        Nrow = np.array([Nth, Nph])
        Pi = Nrow @ P
        q = Qv[i]
        den = 1.0 + q * (Pi - 1.0)
        G_uy[i] = P / den
        G_dy[i] = P * (1.0 - q) / den
        G_xi[i] = np.eye(2) - np.outer(P, Nrow) * q / den
        Piv[i] = Pi
    return {"G_uy": G_uy, "G_dy": G_dy, "G_xiy": G_xi, "Q": Qv, "Pi": Piv, "w": ww}
