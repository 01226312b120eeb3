"""Band-limited time-stretched pulses and signal compression: the excitation and the FRF."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from furutalab._validate import integer, real_scalar
from furutalab.errors import ParameterError


# ------------------------------------------------------------------------------------ excitation
@dataclass(frozen=True)
class TSP:
    """One period of a band-limited time-stretched pulse and its design.

    Attributes
    ----------
    u : ndarray, shape (N,)
        Torque samples of one period [N m] (zero mean), to be repeated ``periods`` times (plus a bias).
    spectrum : ndarray
        ``X(k)`` of one period (FFT of ``u``).
    excited : ndarray of bool
        The bins used for the FRF (inside the band, taper gain >= 0.1).
    dt : float
        Sample time [s].
    band : tuple of float
        ``(f_lo, f_hi)``, the excited band [Hz].
    kind : {"lin", "log"}
        How the group delay sweeps the band (see :func:`tsp`).
    periods : int
        Number of repetitions of ``u`` in the whole excitation.
    """

    u: NDArray[np.float64]
    spectrum: NDArray[np.complex128]
    excited: NDArray[np.bool_]
    dt: float
    band: tuple[float, float]
    kind: str
    periods: int

    @property
    def n(self) -> int:
        """Samples per period, ``u.size``."""
        return self.u.size

    def signal(self, bias: float = 0.0) -> NDArray[np.float64]:
        """The whole excitation: ``periods`` repetitions plus a constant ``bias`` [N m].

        Parameters
        ----------
        bias : float
            Constant torque added to every sample [N m] (keeps the arm turning one way, so Coulomb
            friction stays at DC; docs/identification.md section 2).

        Returns
        -------
        ndarray, shape (periods * n,)
            Torque samples [N m], one every ``dt``.
        """
        return np.tile(self.u, self.periods) + bias


def tsp(
    n: int = 8192,
    dt: float = 1e-3,
    *,
    band: tuple[float, float] = (0.2, 10.0),
    peak: float = 1.0,
    kind: Literal["lin", "log"] = "log",
    periods: int = 5,
    edge: float = 0.1,
    stretch: float = 0.9,
) -> TSP:
    """Design a band-limited TSP (docs/identification.md).

    Parameters
    ----------
    n : int
        Samples per period (a power of 2 is fastest).
    dt : float
        Sample time [s].
    band : (f_lo, f_hi)
        Excited band [Hz].
    peak : float
        Peak torque of the periodic part [N m].
    kind : {"lin", "log"}
        Group delay rising linearly (linear TSP: equal time per hertz) or logarithmically (log TSP: equal time
        per octave, so the low frequencies, where the arm moves most, get more of the period) across the band.
        The magnitude is flat on the band in both cases.
    periods : int
        Repetitions (the first is discarded as transient).
    edge : float
        Relative width of the raised-cosine band edges.
    stretch : float
        Fraction of the period over which the group delay sweeps.

    Returns
    -------
    TSP
        One period ``u`` scaled to ``peak``, its spectrum and the excited bins (inside the band, taper gain
        >= 0.1).

    Raises
    ------
    ParameterError
        When ``n < 64``, ``dt`` or ``peak`` is not positive, ``periods < 2``, the band is not
        ``0 < f_lo < f_hi < 1 / (2 dt)``, or ``kind`` is neither ``"lin"`` nor ``"log"``.

    Examples
    --------
    >>> from furutalab import ident
    >>> exc = ident.tsp(1024, 1e-3, band=(1.0, 50.0), periods=3, peak=0.5)
    >>> exc.n, exc.periods, exc.signal().size, round(float(abs(exc.u).max()), 3)
    (1024, 3, 3072, 0.5)
    """
    N = integer("n", n, minimum=64)
    T = real_scalar("dt", dt, positive=True)
    f_lo, f_hi = (real_scalar("band[0]", band[0], positive=True), real_scalar("band[1]", band[1], positive=True))
    if not f_lo < f_hi < 0.5 / T:
        raise ParameterError(f"band must satisfy 0 < f_lo < f_hi < Nyquist = {0.5 / T} Hz, got {band}")
    if kind not in ("lin", "log"):
        raise ParameterError(f"kind must be 'lin' or 'log', got {kind!r}")
    P = integer("periods", periods, minimum=2)
    f = np.fft.rfftfreq(N, T)
    mag = np.zeros_like(f)
    inside = (f >= f_lo) & (f <= f_hi)
    mag[inside] = 1.0
    w_lo, w_hi = edge * f_lo, edge * f_hi
    lo_edge = (f >= f_lo) & (f < f_lo + w_lo)
    hi_edge = (f > f_hi - w_hi) & (f <= f_hi)
    mag[lo_edge] = 0.5 * (1 - np.cos(np.pi * (f[lo_edge] - f_lo) / w_lo))
    mag[hi_edge] = 0.5 * (1 - np.cos(np.pi * (f_hi - f[hi_edge]) / w_hi))
    tmax = stretch * N * T
    if kind == "lin":
        tau_g = np.clip((f - f_lo) / (f_hi - f_lo), 0, 1) * tmax
    else:
        tau_g = np.clip(np.log(np.maximum(f, f_lo) / f_lo) / np.log(f_hi / f_lo), 0, 1) * tmax
    phase = -2 * np.pi * np.cumsum(tau_g) * (f[1] - f[0])
    X = mag * np.exp(1j * phase)
    X[0] = 0.0
    u = np.fft.irfft(X, N)
    u *= real_scalar("peak", peak, positive=True) / np.max(np.abs(u))
    spec = np.fft.rfft(u)
    excited = inside & (mag >= 0.1)
    return TSP(u=u, spectrum=spec, excited=excited, dt=T, band=(f_lo, f_hi), kind=kind, periods=P)


# ------------------------------------------------------------------------------------ compression
@dataclass(frozen=True)
class FRF:
    """A frequency response from synchronous averaging.

    Attributes
    ----------
    f : ndarray
        Frequencies of the excited bins [Hz].
    G : ndarray (complex)
        ``Theta(k) / U(k)`` [rad/(N m)].
    se : ndarray
        Standard error of G from the scatter between periods.
    impulse : ndarray
        The compressed impulse response (IFFT of G on the excited bins) [rad/(N m s)].
    dt : float
        Sample time [s].
    """

    f: NDArray[Any]
    G: NDArray[np.complex128]
    se: NDArray[np.float64]
    impulse: NDArray[np.float64]
    dt: float


def compress(
    u: NDArray[np.float64],
    y: NDArray[np.float64],
    n: int,
    periods: int,
    dt: float,
    *,
    excited: NDArray[np.bool_] | None = None,
    discard: int = 1,
) -> FRF:
    """Synchronous averaging over periods with linear-trend removal, then ``G = Y/U`` on the excited bins.

    ``u`` and ``y`` hold ``periods * n`` samples (the applied torque and the arm angle); the first ``discard``
    periods are dropped (transient). The arm's steady drift (the bias speed) is removed as a linear trend
    estimated from the period-to-period difference (exact for a periodic signal plus a line), the periods are
    averaged synchronously, and ``H(k) = Theta(k) / U(k)`` is formed on the excited bins
    (docs/identification.md section 2).

    Parameters
    ----------
    u : ndarray, shape (>= periods * n,)
        Applied torque [N m]; samples past ``periods * n`` are ignored.
    y : ndarray, shape (>= periods * n,)
        Arm angle [rad], sampled with ``u``.
    n : int
        Samples per period (>= 8).
    periods : int
        Periods recorded (>= ``discard + 2``, so that at least two are averaged).
    dt : float
        Sample time [s].
    excited : ndarray of bool, shape (n // 2 + 1,), optional
        The rfft bins to use (e.g. :attr:`TSP.excited`). By default the bins where the averaged torque
        spectrum exceeds 10 % of its maximum, DC excluded.
    discard : int
        Leading periods dropped as transient.

    Returns
    -------
    FRF
        ``G`` [rad/(N m)] and its standard error on the excited bins, their frequencies [Hz], and the
        compressed impulse response (length ``n``) [rad/(N m s)].

    Raises
    ------
    ParameterError
        When ``n`` or ``periods`` is out of range, or ``u`` or ``y`` holds fewer than ``periods * n`` samples.

    Examples
    --------
    >>> import numpy as np
    >>> from furutalab import ident
    >>> exc = ident.tsp(256, 1e-2, band=(0.5, 20.0), periods=4)
    >>> frf = ident.compress(exc.signal(), 2.0 * exc.signal(), exc.n, exc.periods, exc.dt, excited=exc.excited)
    >>> bool(np.allclose(frf.G, 2.0)), frf.impulse.shape
    (True, (256,))
    """
    N = integer("n", n, minimum=8)
    P = integer("periods", periods, minimum=discard + 2)
    if u.size < P * N or y.size < P * N:
        raise ParameterError(f"u and y must hold periods * n = {P * N} samples, got {u.size} and {y.size}")
    keep = slice(discard * N, P * N)
    uu, yy = u[keep], y[keep]
    k = np.arange(uu.size)
    # drift per sample from the period-to-period difference: exact for "periodic + linear" (a least-squares
    # line through a periodic signal would have a spurious slope and smear every bin)
    slope = float(np.mean(yy[N:] - yy[:-N])) / N
    yy = yy - slope * k
    uu = uu - np.mean(uu)
    U = np.fft.rfft(uu.reshape(-1, N), axis=1)
    Y = np.fft.rfft(yy.reshape(-1, N), axis=1)
    f = np.fft.rfftfreq(N, dt)
    if excited is None:
        mag = np.abs(U.mean(axis=0))
        excited = mag > 0.1 * mag.max()
        excited[0] = False
    G_p = Y[:, excited] / U[:, excited]
    G = Y.mean(axis=0)[excited] / U.mean(axis=0)[excited]
    se = np.std(G_p, axis=0, ddof=1) / np.sqrt(G_p.shape[0])
    full = np.zeros(f.size, dtype=complex)
    full[excited] = G
    impulse = np.fft.irfft(full, N) / dt
    return FRF(f=f[excited], G=G, se=se, impulse=impulse, dt=dt)
