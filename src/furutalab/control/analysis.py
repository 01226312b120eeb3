"""Linear analysis of the *sampled* closed loop: the runtime controller itself, linearised.

The loop is the exact ZOH discretisation of the linearised plant (Eq. 2) with the very controller object
that runs in simulation and on hardware, linearised about the upright equilibrium by central
differences of one sample (every block is smooth near the origin: the unit vector is smoothed by
delta > 0, friction compensation ramps linearly, saturation is inactive). From it come the spectral
radius, the stable range of a gain error at the plant input, and the extra delay the loop tolerates.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from furutalab._validate import integer, real_scalar
from furutalab.control.controllers import BuiltinController
from furutalab.errors import ParameterError
from furutalab.plant.model import linearize
from furutalab.plant.params import PendulumParams

__all__ = ["sampled_loop_matrix", "spectral_radius", "Margins", "margins"]


def _discrete_plant(params: PendulumParams, dt: float, hardware: Any = None) -> tuple[np.ndarray, np.ndarray]:
    if hardware is None:
        lin = linearize(params)
    else:
        from furutalab.plant.rig import Rig
        from furutalab.plant.rig_linear import linearize_rig

        lin = linearize_rig(Rig(params, hardware))
    M = np.zeros((5, 5))
    M[:4, :4] = lin.A
    M[:4, 4:] = lin.B
    E = expm(M * dt)
    return E[:4, :4], E[:4, 4]


def sampled_loop_matrix(
    params: PendulumParams,
    controller: BuiltinController,
    *,
    gain: float = 1.0,
    extra_delay: int = 0,
    eps: float = 1e-9,
    hardware: Any = None,
) -> NDArray[np.float64]:
    """Jacobian of one sample of the closed loop ``[x, controller state, registers, delay line]``.

    Inert coordinates (constants that map to themselves and touch nothing) are removed.

    Parameters
    ----------
    params : PendulumParams
        The plant (linearised upright, discretised exactly with ZOH at the controller's dt).
    controller : BuiltinController
        The runtime controller (its ``dt`` is the sample time); it is reset before and after.
    gain : float
        Multiplies the torque at the plant input (an actuator gain error).
    extra_delay : int
        Samples of extra delay between the controller and the plant.
    eps : float
        Perturbation size; small enough that the smoothed unit vector stays linear.
    hardware : RigParams, optional
        A rig's hardware: the plant is then linearised with its cable, small-signal damping and back-EMF
        (:func:`furutalab.plant.rig_linear.linearize_rig`) and its computation delay is added to ``extra_delay``.

    Returns
    -------
    ndarray, shape (m, m)
        The one-sample Jacobian over the non-inert coordinates; the loop is stable when its spectral radius
        is below 1 (docs/dob.md, "Loop margins").

    Raises
    ------
    ParameterError
        If ``controller`` is not a :class:`BuiltinController`, ``gain`` is not a number or ``extra_delay`` is
        negative.

    Examples
    --------
    >>> import furutalab as fl
    >>> p = fl.PendulumParams.preset("paper")
    >>> M = sampled_loop_matrix(p, fl.build("lq", p))
    >>> spectral_radius(M) < 1.0
    True
    """
    if not isinstance(controller, BuiltinController):
        raise ParameterError(f"controller must be a BuiltinController, got {type(controller).__name__}")
    k = real_scalar("gain", gain)
    d = integer("extra_delay", extra_delay, minimum=0) + (0 if hardware is None else int(hardware.delay_samples))
    Ad, Bd = _discrete_plant(params, controller.dt, hardware)
    ns, nr = controller.state.size, controller._reg.size
    full = controller.sensor == "full-state"
    controller.reset()
    controller.step(0.0, np.zeros(4 if full else 2))  # start-up: warm starts, flags
    st_ref, reg_ref = controller.state.copy(), controller._reg.copy()
    dim = 4 + ns + nr + d

    def step(z: np.ndarray) -> np.ndarray:
        x = z[:4]
        controller.state[:] = st_ref + z[4 : 4 + ns]
        controller._reg[:] = reg_ref + z[4 + ns : 4 + ns + nr]
        dl = z[4 + ns + nr :]
        u = controller.step(0.0, x if full else x[:2])
        u_plant = dl[0] if d else u
        out = np.empty(dim)
        out[:4] = Ad @ x + Bd * (k * u_plant)
        out[4 : 4 + ns] = controller.state - st_ref
        out[4 + ns : 4 + ns + nr] = controller._reg - reg_ref
        if d:
            out[4 + ns + nr : -1] = dl[1:]
            out[-1] = u
        return out

    J = np.zeros((dim, dim))
    for j in range(dim):
        e = np.zeros(dim)
        e[j] = eps
        J[:, j] = (step(e) - step(-e)) / (2 * eps)
    controller.reset()
    # drop inert coordinates (constants such as a DOB gain, unused registers, padding): they map to
    # themselves and neither influence nor depend on anything else, i.e. a decoupled eigenvalue 1
    inert = []
    for j in range(dim):
        col, row = J[:, j].copy(), J[j, :].copy()
        col[j] -= 1.0
        row[j] -= 1.0
        inert.append(np.max(np.abs(col)) < 1e-6 and np.max(np.abs(row)) < 1e-6)  # FD round-off ~1e-7
    keep = ~np.array(inert)
    return J[np.ix_(keep, keep)]


def spectral_radius(M: NDArray[np.float64]) -> float:
    """Return the spectral radius ``max |eig(M)|`` of a square matrix.

    Parameters
    ----------
    M : ndarray, shape (m, m)
        A square matrix (for example a :func:`sampled_loop_matrix`).

    Returns
    -------
    float
        The largest eigenvalue modulus; a sampled loop is stable when it is below 1.

    Examples
    --------
    >>> import numpy as np
    >>> spectral_radius(np.array([[0.5, 1.0], [0.0, -0.9]]))
    0.9
    """
    return float(np.max(np.abs(np.linalg.eigvals(M))))


@dataclass(frozen=True)
class Margins:
    """Stability margins of the sampled loop, as :func:`margins` finds them (docs/dob.md, "Loop margins").

    Parameters
    ----------
    spectral_radius : float
        Of the nominal loop (< 1: stable).
    gain_low, gain_high : float
        The stable range of a gain at the plant input (nominal 1).
    delay_samples : int
        Largest extra delay [samples] with which the loop stays stable (``max_delay`` if never lost).
    """

    spectral_radius: float
    gain_low: float
    gain_high: float
    delay_samples: int

    @property
    def gain_margin_db(self) -> tuple[float, float]:
        """Lower and upper gain margins [dB].

        Returns
        -------
        tuple of float
            ``20 log10(gain_low)`` (negative) and ``20 log10(gain_high)`` [dB].
        """
        return 20 * float(np.log10(self.gain_low)), 20 * float(np.log10(self.gain_high))

    def to_dict(self) -> dict[str, Any]:
        """Return the margins as a JSON-ready dict, the gain margins in dB included.

        Returns
        -------
        dict of str to float
            ``spectral_radius``, ``gain_low``, ``gain_high``, ``gain_margin_low_db``, ``gain_margin_high_db``
            and ``delay_samples``.
        """
        lo, hi = self.gain_margin_db
        return {
            "spectral_radius": self.spectral_radius,
            "gain_low": self.gain_low,
            "gain_high": self.gain_high,
            "gain_margin_low_db": lo,
            "gain_margin_high_db": hi,
            "delay_samples": self.delay_samples,
        }


def margins(
    params: PendulumParams, controller: BuiltinController, *, max_gain: float = 100.0, max_delay: int = 60
) -> Margins:
    """Find the gain range and the delay margin of the sampled loop (bisection on the spectral radius).

    Parameters
    ----------
    params : PendulumParams
        The plant, linearised upright and discretised with ZOH at the controller's ``dt`` (Eq. 2).
    controller : BuiltinController
        The runtime controller.
    max_gain : float
        The gain range is searched within ``[1 / max_gain, max_gain]``.
    max_delay : int
        Largest extra delay [samples] tried.

    Returns
    -------
    Margins
        The nominal spectral radius, the gain range and the delay margin; NaN gains and delay -1 when the
        nominal loop is unstable.

    Raises
    ------
    ParameterError
        If ``controller`` is not a :class:`BuiltinController`.

    Examples
    --------
    >>> import furutalab as fl
    >>> p = fl.PendulumParams.preset("paper")
    >>> m = margins(p, fl.build("lq", p), max_delay=2)
    >>> m.spectral_radius < 1.0, m.gain_low < 1.0 < m.gain_high
    (True, True)
    """

    def stable(g: float = 1.0, dly: int = 0) -> bool:
        return spectral_radius(sampled_loop_matrix(params, controller, gain=g, extra_delay=dly)) < 1.0

    rho = spectral_radius(sampled_loop_matrix(params, controller))
    if rho >= 1.0:
        return Margins(rho, float("nan"), float("nan"), -1)

    def edge(lo: float, hi: float, inside_lo: bool) -> float:
        for _ in range(40):
            mid = np.sqrt(lo * hi)
            if stable(mid) == inside_lo:
                lo = mid
            else:
                hi = mid
        return float(lo if inside_lo else hi)

    g_hi = max_gain if stable(max_gain) else edge(1.0, max_gain, True)
    g_lo = 1.0 / max_gain if stable(1.0 / max_gain) else edge(1.0 / max_gain, 1.0, False)
    d = 0
    while d < max_delay and stable(1.0, d + 1):
        d += 1
    return Margins(rho, g_lo, g_hi, d)
