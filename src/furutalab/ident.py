"""Parameter estimation by the signal compression method (design note E), friction staircase and free
oscillation: identify a rig's Table 1 from recorded data.

* **Signal compression (Aoshima 1981).** A band-limited *time-stretched pulse* (TSP): flat magnitude on the
  band, quadratic (linear TSP) or logarithmic phase, so its energy is spread over a long period with a low
  crest factor. The periodic response is "compressed" back by dividing spectra, H(k) = Y(k)/X(k), on the
  excited bins, after synchronous averaging over periods. A constant bias torque keeps the arm turning one
  way, so Coulomb friction is a constant and drops out of the frequency response.
* **Fits.** J_arm and c: output-error least squares in frequency against the exact ZOH-sampled model
  ``1/(J s^2 + c s)`` times the known actuator lag (and computation delay), weighted by the FRF's standard
  errors. T_c and c: ``tau = T_c sgn(v) + c v`` from a velocity staircase. J_pen and b_p: a damped cosine fitted
  to the free oscillation of the hanging pendulum with the arm locked. Every fit reports its estimate, a 95 %
  confidence interval from the Jacobian at the solution, and its residuals.
"""

from __future__ import annotations

import contextlib
import io
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.signal import cont2discrete

from ._io import atomic_write_text
from ._validate import integer, real_scalar
from .errors import ParameterError
from .params import PendulumParams

__all__ = [
    "TSP",
    "tsp",
    "FRF",
    "compress",
    "Estimate",
    "fit_arm_frf",
    "fit_staircase",
    "fit_free_oscillation",
    "Recording",
    "read_recording",
    "write_recording",
    "identify_params",
]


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
    dt, band, kind, periods : as designed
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
        return self.u.size

    def signal(self, bias: float = 0.0) -> NDArray[np.float64]:
        """The whole excitation: ``periods`` repetitions plus a constant ``bias`` [N m]."""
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
    """Design a band-limited TSP (design note E.2).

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
    periods are dropped (transient). The arm's steady drift (the bias speed) is removed as a linear trend.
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


# ------------------------------------------------------------------------------------ fits
@dataclass(frozen=True)
class Estimate:
    """A fitted parameter: ``value``, its 95 % confidence interval, and the fit it came from."""

    name: str
    value: float
    ci95: tuple[float, float]
    method: str
    residual_rms: float
    true: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "estimate": self.value,
            "ci95": list(self.ci95),
            "method": self.method,
            "residual_rms": self.residual_rms,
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
    """Frequency response of the ZOH-sampled ``1/(J s^2 + c s)`` times ``1/(lag s + 1)`` and ``z^-delay``."""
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
    """Output-error fit of ``J_arm`` and ``c`` to an arm FRF (pendulum removed); returns both estimates and the
    normalised residuals ``(G_model - G) / se``."""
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
    """Least squares ``tau = T_c sgn(v) + c v`` over the staircase levels (Fig. 3)."""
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


def fit_free_oscillation(
    t: NDArray[np.float64],
    delta: NDArray[np.float64],
    *,
    m: float,
    l: float,
    g: float = 9.81,
    true: tuple[float, float] | None = None,
) -> tuple[Estimate, Estimate, NDArray[np.float64]]:
    """Fit ``delta = A exp(-sigma t) cos(w_d t + psi) + delta0`` to the hanging pendulum (arm locked).

    Then ``w_n^2 = w_d^2 + sigma^2``, ``G = m g l / w_n^2``, ``J_pen = G - m l^2``, ``b_p = 2 sigma G`` (m, l from scale
    and ruler). Confidence intervals by the delta method.
    """
    tt, d = np.asarray(t, float), np.asarray(delta, float)
    # start: frequency from zero crossings, amplitude from the first peak
    dd = d - np.mean(d)
    zc = np.nonzero(np.diff(np.signbit(dd)))[0]
    wd0 = np.pi / np.mean(np.diff(tt[zc])) if zc.size > 2 else 5.0
    p0 = np.array([np.max(np.abs(dd[: max(10, tt.size // 20)])), 0.05, wd0, 0.0, np.mean(d)])

    def model(p: NDArray[np.float64]) -> NDArray[np.float64]:
        return p[0] * np.exp(-p[1] * tt) * np.cos(p[2] * tt + p[3]) + p[4]

    res = least_squares(lambda p: model(p) - d, p0, x_scale="jac")
    sd = _ci(res, tt.size - 5)
    A_, sig, wd = res.x[0], res.x[1], res.x[2]
    J = res.jac
    cov = np.linalg.pinv(J.T @ J) * (2 * res.cost / max(tt.size - 5, 1))

    def derived(sg: float, w: float) -> NDArray[np.float64]:
        wn2 = w * w + sg * sg
        G = m * g * l / wn2
        return np.array([G - m * l * l, 2 * sg * G])

    base = derived(sig, wd)
    eps = 1e-7
    Jd = np.column_stack([(derived(sig + eps, wd) - base) / eps, (derived(sig, wd + eps) - base) / eps])
    cd = Jd @ cov[np.ix_([1, 2], [1, 2])] @ Jd.T
    sdd = np.sqrt(np.maximum(np.diag(cd), 0.0))
    rms = float(np.sqrt(np.mean(res.fun**2)))
    _ = (A_, sd)
    out = []
    for i, name in enumerate(("J_pen", "b_p")):
        out.append(
            Estimate(
                name,
                float(base[i]),
                (float(base[i] - 1.96 * sdd[i]), float(base[i] + 1.96 * sdd[i])),
                "free oscillation",
                rms,
                None if true is None else true[i],
            )
        )
    return out[0], out[1], res.fun


def identify_params(estimates: dict[str, Estimate], known: PendulumParams) -> PendulumParams:
    """Assemble a :class:`PendulumParams` from the fitted J_arm, c, J_pen, b_p and the measured m, R, l, g."""
    need = ("J_arm", "c", "J_pen", "b_p")
    missing = [k for k in need if k not in estimates]
    if missing:
        raise ParameterError(f"estimates lack {missing}")
    return known.replace(**{k: estimates[k].value for k in need})


# ------------------------------------------------------------------------------------ data files
@dataclass(frozen=True)
class Recording:
    """A recorded experiment: time [s], torque command [N m], arm and pendulum angles [rad], and metadata
    (the excitation's period, periods, actuator lag, computation delay)."""

    t: NDArray[np.float64]
    u: NDArray[np.float64]
    theta: NDArray[np.float64]
    phi: NDArray[np.float64]
    meta: dict[str, float] = field(default_factory=dict)


COLUMNS = ("t", "u", "theta", "phi")


def write_recording(path: str | Path, rec: Recording) -> Path:
    """CSV: ``# key = value`` metadata lines, then the header ``t,u,theta,phi`` (SI units: s, N m, rad, rad)."""
    buf = io.StringIO()
    for k, v in rec.meta.items():
        buf.write(f"# {k} = {v!r}\n")
    buf.write(",".join(COLUMNS) + "\n")
    np.savetxt(buf, np.column_stack([rec.t, rec.u, rec.theta, rec.phi]), delimiter=",", fmt="%.12g")
    return atomic_write_text(path, buf.getvalue())


def read_recording(path: str | Path) -> Recording:
    """Read a recording (see :func:`write_recording`); bad files raise :class:`ParameterError` naming the row and
    column, and suspicious magnitudes warn (a time column in ms, angles in degrees, torque in mN m)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ParameterError(f"data file {str(p)!r} does not exist") from None
    meta: dict[str, float] = {}
    lines = text.splitlines()
    body_start = 0
    for i, line in enumerate(lines):
        if line.startswith("#"):
            if "=" in line:
                k, v = line[1:].split("=", 1)
                with contextlib.suppress(ValueError):
                    meta[k.strip()] = float(v.strip().strip("'\""))
            body_start = i + 1
        else:
            break
    if body_start >= len(lines):
        raise ParameterError(f"{str(p)!r}: no header line (expected columns {', '.join(COLUMNS)})")
    header = [h.strip() for h in lines[body_start].split(",")]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise ParameterError(
            f"{str(p)!r}: missing column(s) {missing}; the header is {header}, expected "
            f"{list(COLUMNS)} in SI units (s, N m, rad, rad)"
        )
    idx = [header.index(c) for c in COLUMNS]
    rows = []
    for j, line in enumerate(lines[body_start + 1 :], start=body_start + 2):
        if not line.strip():
            continue
        cells = line.split(",")
        try:
            vals = [float(cells[i]) for i in idx]
        except (ValueError, IndexError):
            raise ParameterError(f"{str(p)!r} line {j}: cannot read numbers from {line!r}") from None
        for col, val in zip(COLUMNS, vals, strict=True):
            if not np.isfinite(val):
                raise ParameterError(f"{str(p)!r} line {j}, column {col!r}: value is {val} (NaN or infinite)")
        rows.append(vals)
    if len(rows) < 16:
        raise ParameterError(f"{str(p)!r}: only {len(rows)} data rows")
    a = np.array(rows)
    t = a[:, 0]
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if bad.size:
        r = bad[0]
        raise ParameterError(
            f"{str(p)!r} line {body_start + 3 + r}, column 't': time is not increasing ({t[r]} then {t[r + 1]})"
        )
    dt = np.median(np.diff(t))
    if dt >= 0.5:
        warnings.warn(
            f"{p.name}: median time step {dt:g} - is column 't' in milliseconds? (expected seconds)", stacklevel=2
        )
    if np.max(np.abs(a[:, 1])) > 200:
        warnings.warn(
            f"{p.name}: |u| reaches {np.max(np.abs(a[:, 1])):g} - is column 'u' in mN m? (expected N m)", stacklevel=2
        )
    if np.max(np.abs(np.diff(a[:, 3]))) > 1.0:
        warnings.warn(f"{p.name}: column 'phi' jumps by more than 1 per sample - degrees? (expected rad)", stacklevel=2)
    return Recording(t=t, u=a[:, 1], theta=a[:, 2], phi=a[:, 3], meta=meta)


def estimates_summary(estimates: Sequence[Estimate]) -> str:
    """A text table of estimates (with the true values and errors where known)."""
    lines = [f"{'parameter':10s} {'estimate':>12s} {'95% CI':>27s} {'true':>12s} {'error':>8s}  method"]
    for e in estimates:
        err = f"{(e.value / e.true - 1) * 100:+.2f} %" if e.true else ""
        tv = f"{e.true:.6g}" if e.true is not None else ""
        lines.append(
            f"{e.name:10s} {e.value:12.6g} [{e.ci95[0]:12.6g}, {e.ci95[1]:12.6g}] {tv:>12s} {err:>8s}  {e.method}"
        )
    return "\n".join(lines)


# ------------------------------------------------------------------------------------ experiments
def arm_only(params: PendulumParams) -> PendulumParams:
    """The rig with the pendulum removed (a negligible pendulum, so ``E = J_arm``)."""
    return params.replace(m=1e-9, J_pen=1e-12, b_p=0.0)


def arm_locked(params: PendulumParams) -> PendulumParams:
    """The rig with the arm locked (an immovable arm inertia)."""
    return params.replace(J_arm=1e9)


def run_staircase(
    rig: Any,
    *,
    levels: Sequence[float] = (0.5, 1, 2, 3, 4, 5, -0.5, -1, -2, -3, -4, -5),
    hold: float = 2.0,
    kp: float = 1.0,
    ti: float = 0.2,
    seed: int = 0,
) -> tuple[NDArray[np.float64], NDArray[np.float64], Recording]:
    """Friction staircase (design note E.1), pendulum removed: a PI velocity loop (K_p [N m s/rad], T_i [s])
    holds each level for ``hold`` s; returns the mean filtered speed and mean torque over the last half of
    each level, and the recording."""
    from .controllers import velocity_staircase
    from .rig import Rig
    from .simulate import Scenario, simulate

    dt = 1e-3
    plant = Rig(arm_only(rig.params), rig.rig)
    ctrl = velocity_staircase(levels, hold=hold, kp=kp, ti=ti, dt=dt)
    n_sub = max(5, _substeps(rig))
    r = simulate(
        plant,
        ctrl,
        Scenario(x0=(0, 0, 0, 0), t_final=hold * len(levels), dt=dt, substeps=n_sub, fall_angle=None, seed=seed),
    )
    v_hat = r.signals["v_hat"]
    cmd = _commands(r, rig)
    vs, taus = [], []
    for k in range(len(levels)):
        w = (r.t >= k * hold + hold / 2) & (r.t < (k + 1) * hold)
        vs.append(float(np.mean(v_hat[w])))
        taus.append(float(np.mean(cmd[w])))
    rec = Recording(
        t=r.t, u=cmd, theta=r.y[:, 0], phi=r.y[:, 1], meta={"dt": dt, "hold_s": hold, "levels": float(len(levels))}
    )
    return np.array(vs), np.array(taus), rec


def staircase_from_recording(rec: Recording) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per-level mean speed (slope of theta over the second half of each level) and mean torque from a
    staircase recording (metadata ``hold_s`` and ``levels``)."""
    try:
        hold, n = float(rec.meta["hold_s"]), int(rec.meta["levels"])
    except KeyError as exc:
        raise ParameterError(
            f"the staircase recording lacks {exc.args[0]!r} (a '# {exc.args[0]} = value' line)"
        ) from None
    vs, taus = [], []
    for k in range(n):
        w = (rec.t >= rec.t[0] + k * hold + hold / 2) & (rec.t < rec.t[0] + (k + 1) * hold)
        if np.count_nonzero(w) < 3:
            raise ParameterError(f"the staircase recording is too short for {n} levels of {hold} s")
        vs.append(float(np.polyfit(rec.t[w], rec.theta[w], 1)[0]))
        taus.append(float(np.mean(rec.u[w])))
    return np.array(vs), np.array(taus)


def _substeps(rig: Any) -> int:
    from .rig import min_substeps

    return min_substeps(rig.rig, 1e-3)


def _commands(result: Any, rig: Any) -> NDArray[np.float64]:
    """The torque commands as a logger on the controller side records them (before the computation delay)."""
    u = result.u
    d = int(rig.rig.delay_samples)
    return np.concatenate([u[d:], np.repeat(u[-1:], d)]) if d else u.copy()


def run_tsp(rig: Any, excitation: TSP, *, bias: float, seed: int = 0) -> Recording:
    """Apply a TSP (plus a constant bias torque) to the rig with the pendulum removed; returns the recording
    (the commands, and the encoder angles) with the excitation's settings as metadata."""
    from .rig import Rig
    from .simulate import Scenario, simulate

    u = excitation.signal(bias)
    n = u.size
    plant = Rig(arm_only(rig.params), rig.rig)
    from .controllers import playback

    r = simulate(
        plant,
        playback(u, dt=excitation.dt),
        Scenario(
            x0=(0, 0, 0, 0),
            t_final=n * excitation.dt,
            dt=excitation.dt,
            substeps=max(5, _substeps(rig)),
            fall_angle=None,
            seed=seed,
        ),
    )
    cmd = _commands(r, rig)[:n]
    meta = {
        "dt": excitation.dt,
        "period_samples": float(excitation.n),
        "periods": float(excitation.periods),
        "band_lo_hz": excitation.band[0],
        "band_hi_hz": excitation.band[1],
        "bias_nm": bias,
        "actuator_lag_s": rig.rig.tau_current if rig.rig.actuator == "current" else 0.0,
        "delay_samples": float(rig.rig.delay_samples),
    }
    return Recording(t=r.t[:n], u=cmd, theta=r.y[:n, 0], phi=r.y[:n, 1], meta=meta)


def run_free_oscillation(rig: Any, *, delta0: float = 0.1, t_final: float = 20.0, seed: int = 0) -> Recording:
    """Release the hanging pendulum from ``delta0`` rad with the arm locked; record the encoders."""
    from .rig import Rig
    from .simulate import Scenario, simulate

    plant = Rig(arm_locked(rig.params), rig.rig)
    from .controllers import playback

    r = simulate(
        plant,
        playback(np.zeros(1)),
        Scenario(
            x0=(0, np.pi + delta0, 0, 0), t_final=t_final, substeps=max(5, _substeps(rig)), fall_angle=None, seed=seed
        ),
    )
    return Recording(t=r.t, u=np.zeros_like(r.t), theta=r.y[:, 0], phi=r.y[:, 1], meta={"dt": 1e-3})


def frf_from_recording(rec: Recording, *, excitation: TSP | None = None) -> FRF:
    """Compress a TSP recording (settings from its metadata)."""
    try:
        n, periods, dt = int(rec.meta["period_samples"]), int(rec.meta["periods"]), float(rec.meta["dt"])
    except KeyError as exc:
        raise ParameterError(
            f"the recording lacks the excitation setting {exc.args[0]!r} (a '# {exc.args[0]} = value' line in the CSV)"
        ) from None
    excited = None if excitation is None else excitation.excited
    return compress(rec.u, rec.theta, n, periods, dt, excited=excited)


@dataclass(frozen=True)
class Identification:
    """Results of :func:`identify_rig`: estimates by name, the recordings, the FRF and the staircase."""

    estimates: dict[str, Estimate]
    frf: FRF
    staircase: tuple[NDArray[np.float64], NDArray[np.float64]]
    recordings: dict[str, Recording]
    params: PendulumParams
    lag: float
    delay: int

    def table(self) -> str:
        return estimates_summary(list(self.estimates.values()))


def identify_frf(rec: Recording, *, true: tuple[float, float] | None = None) -> tuple[Estimate, Estimate, FRF]:
    """J_arm and c from a TSP recording (its metadata gives the actuator lag and delay)."""
    frf = frf_from_recording(rec)
    lag = float(rec.meta.get("actuator_lag_s", 0.0))
    delay = int(rec.meta.get("delay_samples", 0))
    J, c, _ = fit_arm_frf(frf, lag=lag, delay=delay, true=true)
    return J, c, frf


def identify_rig(rig: Any, *, seed: int = 0, kind: Literal["lin", "log"] = "log", v0: float = 3.0) -> Identification:
    """The whole procedure on a (simulated) rig: staircase -> T_c, c; TSP with bias -> J_arm, c; free
    oscillation -> J_pen, b_p. Estimates carry the true values of the simulated rig for comparison."""
    p = rig.params
    fr = rig.rig.friction
    T_true = None if fr is None else fr.T_c
    vs, taus, rec_s = run_staircase(rig, seed=seed)
    Tc, c_s, _ = fit_staircase(vs, taus, true=None if T_true is None else (T_true, p.c))
    exc = tsp(kind=kind, peak=0.5 if kind == "lin" else 1.0)
    rec_t = run_tsp(rig, exc, bias=Tc.value + c_s.value * v0, seed=seed + 1)
    J, c_f, frf = identify_frf(rec_t, true=(p.J_arm, p.c))
    rec_f = run_free_oscillation(rig, seed=seed + 2)
    Jp, bp, _ = fit_free_oscillation(rec_f.t, rec_f.phi - np.pi, m=p.m, l=p.l, g=p.g, true=(p.J_pen, p.b_p))
    c_s = Estimate("c_staircase", c_s.value, c_s.ci95, c_s.method, c_s.residual_rms, c_s.true)
    est = {"J_arm": J, "c": c_f, "T_c": Tc, "c_staircase": c_s, "J_pen": Jp, "b_p": bp}
    return Identification(
        estimates=est,
        frf=frf,
        staircase=(vs, taus),
        recordings={"staircase": rec_s, "tsp": rec_t, "free_oscillation": rec_f},
        params=identify_params(est, p),
        lag=float(rec_t.meta["actuator_lag_s"]),
        delay=int(rec_t.meta["delay_samples"]),
    )
