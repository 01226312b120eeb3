"""D-optimal excitation for identifying a rig (docs/identification.md, "Excitation design").

The excitation is a voltage multisine ``V(t) = sum_k a_k sin(2 pi f_k t + phi_k)`` on the harmonics of the
record length in a band, with Schroeder phases (a low crest factor). Its amplitudes maximise ``log det`` of the
Fisher information of the combinations the recording identifies (:data:`TARGETS`), computed on the rig's
linearisation about the hanging rest (:func:`furutalab.plant.rig_linear.linearize_rig`: the cable spring, the
small-signal friction, the back-EMF): for a steady multisine the information is a sum over its lines,

    ``F(a) = sum_k a_k^2 (N / 2) Re(S_k^H W S_k)``,

with ``S_k`` the sensitivities of the measured channels' frequency responses to the logarithms of the
parameters at ``f_k`` (finite differences), ``W`` the channels' inverse noise variances (an encoder count's
rounding ``COUNT^2 / 12``; the current sensor's :data:`~furutalab.ident.synthetic.CURRENT_NOISE`) and ``N``
the samples. The fit of such a recording (:mod:`furutalab.ident.excitefit`) estimates the other experiment's
parameters too (:data:`NUISANCE`: the motor's for an arm design, the arm's for a motor design), so the design
is Ds-optimal: it maximises ``log det`` of the targets' information once those are estimated, the Schur
complement ``F_tt - F_tn F_nn^-1 F_nt``. Designs whose recording does not log the pendulum leave out the lines
near its natural frequency (:data:`PENDULUM_GAP`): a swinging pendulum the fit cannot see makes its cost rough.
``log det`` of the Schur complement is concave in the lines' powers ``a_k^2 / 2``, and so are the mean-square
limits on
the voltage, ``sum a_k^2 / 2 <= (V_max / CREST)^2``, and on the arm's excursion from the cable's rest,
``sum a_k^2 |H_theta(f_k)|^2 / 2 <= (arm_range / CREST)^2``: a convex problem, solved by
:func:`scipy.optimize.minimize` (SLSQP). The signal, with Schroeder phases, is then scaled so that its voltage
peak and its linear arm excursion meet ``V_max`` and ``arm_range``.

:func:`expected_widths` then simulates the designed signal on the (nonlinear) rig and computes the 95 %
interval half-widths ``1.96 sqrt(diag F^-1)`` from the simulated sensitivities, the same way for any signal
(the shipped pulse included), so designs are compared on the rig, not on the model they were designed on.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from furutalab.errors import ParameterError
from furutalab.ident.replay import COUNT
from furutalab.ident.synthetic import CURRENT_NOISE
from furutalab.plant.rig import Rig, apply_values

__all__ = [
    "TARGETS",
    "NUISANCE",
    "PENDULUM_NUISANCE",
    "DURATION",
    "Excitation",
    "combinations",
    "rig_with",
    "physical_values",
    "frequency_responses",
    "line_information",
    "design_excitation",
    "expected_widths",
]

#: what each experiment identifies (the log-parameters of its Fisher information) and the channels it logs
TARGETS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "arm": (("E", "k/E", "c/E"), ("theta", "Im")),
    "motor": (("R_m", "k_m"), ("theta", "Im")),
    "pendulum": (("mgl/G", "b_p/G"), ("theta", "alpha")),
}
#: what the same recording's fit estimates alongside the targets (a Ds-optimal design: the targets' information
#: is the Schur complement ``F_tt - F_tn F_nn^-1 F_nt`` left once these are estimated too)
NUISANCE: dict[str, tuple[str, ...]] = {"arm": ("R_m", "k_m"), "motor": ("E", "k/E", "c/E"), "pendulum": ()}
#: what the fit of a recording without the pendulum's angle estimates besides (:mod:`furutalab.ident.excitefit`):
#: the design takes the pendulum as known (the free oscillation measures it better), :func:`expected_widths`
#: does not (a Ds design with it as nuisance too gave 203x on E but only 3.7x on c/E and 3.3x on R_m, against
#: 112x, 3.9x and 3.5x without, end to end over 10 seeds)
PENDULUM_NUISANCE = ("mgl/G", "b_p/G")
#: the default record length per target [s]: the shipped pulse's 4.464 s for the motor, ten times it for the arm.
#: The arm's friction needs it: once the cable return is fitted from its release, its free decay measures c/E
#: to about 0.07 %, and a multisine inside the arm range beats that 3x only from about 36 s on (0.046 % at
#: 8.9 s, 0.026 % at 26.8 s, 0.019 % at 44.6 s from sensitivities; the shipped arm experiments record 20.5 s)
DURATION = {"arm": 44.64, "motor": 4.464, "pendulum": 4.464}
#: the designs for an unlogged pendulum leave out lines within this share of its natural frequency (a swinging
#: pendulum the fit cannot see makes the output-error fit's cost rough)
PENDULUM_GAP = 0.3
#: the crest factor (peak / rms) the power budget assumes for a Schroeder-phased multisine
CREST = 1.8
#: channel noise standard deviations: encoder rounding, the current sensor
NOISE = {"theta": COUNT / np.sqrt(12), "alpha": COUNT / np.sqrt(12), "Im": CURRENT_NOISE}


@dataclass(frozen=True)
class Excitation:
    """A designed excitation.

    Parameters
    ----------
    target : str
        A key of :data:`TARGETS`.
    dt : float
        Sample time [s].
    volts : ndarray
        The voltage to play, one value per sample [V].
    freqs : ndarray
        The multisine's lines [Hz].
    amplitudes : ndarray
        Their amplitudes [V].
    logdet : float
        ``log det`` of the designed Fisher information (on the linear model).
    info : dict
        The limits used and what the design reached.
    """

    target: str
    dt: float
    volts: NDArray[np.float64]
    freqs: NDArray[np.float64]
    amplitudes: NDArray[np.float64]
    logdet: float
    info: dict[str, Any] = field(default_factory=dict)


def combinations(rig: Rig) -> dict[str, float]:
    """The combinations of :data:`TARGETS` on ``rig``.

    Parameters
    ----------
    rig : Rig
        The rig.

    Returns
    -------
    dict of str to float
        ``E``, ``k/E``, ``c/E``, ``R_m``, ``k_m``, ``mgl/G``, ``b_p/G``.

    Examples
    --------
    >>> v = combinations(Rig.preset("qube-servo-3-identified"))
    >>> round(v["k/E"], 2)
    9.84
    """
    p, hw = rig.params, rig.hardware
    k = hw.cable.stiffness if hw.cable is not None else 0.0
    return {
        "E": p.E,
        "k/E": k / p.E,
        "c/E": p.c / p.E,
        "R_m": hw.R_a,
        "k_m": hw.K_t,
        "mgl/G": p.m * p.g * p.l / p.G,
        "b_p/G": p.b_p / p.G,
    }


def rig_with(rig: Rig, values: dict[str, float]) -> Rig:
    """``rig`` with some combinations of :func:`combinations` set (the others kept).

    Parameters
    ----------
    rig : Rig
        The rig.
    values : dict of str to float
        Combinations to set.

    Returns
    -------
    Rig
        The rig with the physical values that give them (its ``m``, ``l``, ``R``, ``g`` kept).
    """
    return apply_values(rig, physical_values(rig, values))


def physical_values(rig: Rig, values: dict[str, float]) -> dict[str, float]:
    """The rig values (by :class:`~furutalab.plant.rig.Rig` field) that give some combinations on ``rig``.

    The combinations of :func:`combinations` not in ``values`` are kept.

    Parameters
    ----------
    rig : Rig
        The rig (its ``m``, ``l``, ``R``, ``g`` split the combinations).
    values : dict of str to float
        Combinations to set.

    Returns
    -------
    dict of str to float
        ``J_arm``, ``c``, ``J_pen``, ``b_p``, ``R_m``, ``k_m`` and, with a cable (or ``k/E`` given), ``k_cable``
        and ``theta_rest`` (the rig's, or ``values["theta_rest"]``).

    Examples
    --------
    >>> rig = Rig.preset("qube-servo-3-identified")
    >>> v = physical_values(rig, {"E": 2 * rig.params.E})
    >>> round(v["k_cable"] / rig.hardware.cable.stiffness, 6)
    2.0
    """
    p, hw = rig.params, rig.hardware
    v = {**combinations(rig), **values}
    G = p.m * p.g * p.l / v["mgl/G"]
    E = v["E"]
    out = {"J_arm": E - p.m * p.R**2, "c": v["c/E"] * E, "J_pen": G - p.m * p.l**2, "b_p": v["b_p/G"] * G}
    out.update({"R_m": v["R_m"], "k_m": v["k_m"]})
    if hw.cable is not None or "k/E" in values:
        rest = values.get("theta_rest", hw.cable.rest if hw.cable is not None else 0.0)
        out.update({"k_cable": v["k/E"] * E, "theta_rest": rest})
    return out


def frequency_responses(rig: Rig, f: NDArray[np.float64]) -> dict[str, NDArray[np.complex128]]:
    """The channels' frequency responses to the voltage on the rig's linearisation about the hanging rest.

    Parameters
    ----------
    rig : Rig
        A voltage-driven rig.
    f : ndarray
        Frequencies [Hz].

    Returns
    -------
    dict of str to ndarray
        ``theta``, ``alpha`` [rad/V] and ``Im`` [A/V], complex, one value per frequency.
    """
    from furutalab.plant.rig_linear import linearize_rig

    hw = rig.hardware
    lin = linearize_rig(rig, "hanging")
    s = 2j * np.pi * f
    gain = hw.K_t / hw.R_a  # the command is the standstill torque K_t V / R_a
    X = np.array([np.linalg.solve(sk * np.eye(4) - lin.A, lin.B[:, 0]) * gain for sk in s])  # (nf, 4)
    return {"theta": X[:, 0], "alpha": X[:, 1], "Im": (1.0 - hw.K_b * X[:, 2]) / hw.R_a}


def line_information(
    rig: Rig, target: str, f: NDArray[np.float64], n: int, *, nuisance: bool = False
) -> NDArray[np.float64]:
    """Per line, the Fisher information of a unit-amplitude sine on the target's log-parameters.

    Parameters
    ----------
    rig : Rig
        A voltage-driven rig.
    target : str
        A key of :data:`TARGETS`.
    f : ndarray
        The lines [Hz].
    n : int
        Samples in the record.
    nuisance : bool
        Also over the :data:`NUISANCE` parameters, after the targets' (``p`` counts both).

    Returns
    -------
    ndarray
        ``(len(f), p, p)``.
    """
    names, chans = TARGETS[target]
    names = names + NUISANCE[target] if nuisance else names
    v0 = combinations(rig)
    H0 = frequency_responses(rig, f)
    out = np.zeros((f.size, len(names), len(names)))
    for c in chans:
        S = np.empty((f.size, len(names)), complex)
        for j, name in enumerate(names):
            h = 1e-4
            S[:, j] = (frequency_responses(rig_with(rig, {name: v0[name] * np.exp(h)}), f)[c] - H0[c]) / h
        out += (n / 2) * np.real(np.einsum("ki,kj->kij", S.conj(), S)) / NOISE[c] ** 2
    return out


def design_excitation(
    rig: Rig,
    target: str,
    *,
    duration: float | None = None,
    dt: float = 0.002,
    band: tuple[float, float] = (0.1, 10.0),
    lines: int = 24,
    v_max: float | None = None,
    arm_range: float = 1.2,
) -> Excitation:
    """The D-optimal multisine for ``target`` on ``rig`` within the voltage and arm-range limits.

    Parameters
    ----------
    rig : Rig
        The rig (a voltage-driven one: its linearisation and amplifier).
    target : str
        A key of :data:`TARGETS`.
    duration : float, optional
        The record length [s] (one period of the multisine; default :data:`DURATION` of the target).
    dt : float
        Sample time [s].
    band : tuple of float
        The lines' band [Hz].
    lines : int
        How many harmonics of ``1/duration`` to use (log-spaced in the band).
    v_max : float, optional
        The voltage peak [V] (default 0.7 of the amplifier's supply).
    arm_range : float
        The largest excursion of the arm from the cable's rest [rad] (inside the end stops).

    Returns
    -------
    Excitation
        The signal, its lines and amplitudes, and the design's ``log det``.

    Raises
    ------
    ParameterError
        An unknown target, a rig that is not voltage-driven, or limits that are not positive.

    Examples
    --------
    >>> exc = design_excitation(Rig.preset("qube-servo-3-identified"), "arm", lines=12)
    >>> bool(np.max(np.abs(exc.volts)) <= 7.0 + 1e-9), exc.volts.size
    (True, 22320)
    """
    if target not in TARGETS:
        raise ParameterError(f"target must be one of {sorted(TARGETS)}, got {target!r}")
    if rig.hardware.actuator != "voltage":
        raise ParameterError(
            f"the excitation design needs a voltage-driven rig, got actuator {rig.hardware.actuator!r}"
        )
    v_max = 0.7 * rig.hardware.V_s if v_max is None else v_max
    duration = DURATION[target] if duration is None else duration
    if not (v_max > 0 and arm_range > 0 and duration > 0 and 0 < dt < duration and 0 < band[0] < band[1]):
        raise ParameterError(
            f"v_max, arm_range, duration, dt and the band must be positive (band rising, dt < duration), got "
            f"v_max={v_max}, arm_range={arm_range}, duration={duration}, dt={dt}, band={band}"
        )
    n = int(round(duration / dt))
    f0 = 1.0 / (n * dt)
    k = np.unique(np.round(np.geomspace(max(band[0] / f0, 1), band[1] / f0, lines)).astype(int))
    f = k * f0
    if "alpha" not in TARGETS[target][1]:  # the pendulum is not logged: keep its resonance quiet
        f_pen = float(np.sqrt(combinations(rig)["mgl/G"])) / (2 * np.pi)
        f = f[(f < (1 - PENDULUM_GAP) * f_pen) | (f > f_pen / (1 - PENDULUM_GAP))]
    Fk = line_information(rig, target, f, n, nuisance=True)
    gain = np.abs(frequency_responses(rig, f)["theta"])
    p = len(TARGETS[target][0])
    d = np.sqrt(np.maximum(np.diag(Fk.sum(axis=0)), 1e-300))
    Fn = Fk / np.outer(d, d)  # each parameter scaled to unit information at unit power on every line

    def neg_logdet(q: NDArray[np.float64]) -> float:  # q: each line's power a_k^2 / 2; the targets' Schur part
        F = np.einsum("k,kij->ij", 2 * q, Fn) + 1e-9 * np.eye(d.size)
        S = F[:p, :p] - F[:p, p:] @ np.linalg.solve(F[p:, p:], F[p:, :p]) if d.size > p else F
        sign, ld = np.linalg.slogdet(S)
        return float(-ld) if sign > 0 else 1e12

    # mean-square limits (convex in the powers), the peaks then met by scaling: Schroeder phases keep the crest
    # factor near CREST, so a power budget of (limit / CREST)^2 leaves the peaks about at their limits
    cons = [
        {"type": "ineq", "fun": lambda q: (v_max / CREST) ** 2 - np.sum(q)},
        {"type": "ineq", "fun": lambda q: (arm_range / CREST) ** 2 - gain**2 @ q},
    ]
    q0 = np.full(f.size, min((v_max / CREST) ** 2, (arm_range / CREST) ** 2 / float(np.sum(gain**2))) / f.size)
    res = minimize(neg_logdet, q0, method="SLSQP", bounds=[(0.0, None)] * f.size, constraints=cons)
    a = np.sqrt(2 * np.clip(res.x, 0.0, None))
    t = np.arange(n) * dt
    phase = -np.pi * np.arange(1, f.size + 1) * np.arange(f.size) / f.size  # Schroeder
    volts = np.sum(a[:, None] * np.sin(2 * np.pi * f[:, None] * t + phase[:, None]), axis=0)
    H = frequency_responses(rig, f)["theta"]
    arm = np.sum((a * np.abs(H))[:, None] * np.sin(2 * np.pi * f[:, None] * t + (phase + np.angle(H))[:, None]), axis=0)
    k_scale = min(
        1.0, v_max / max(float(np.max(np.abs(volts))), 1e-300), arm_range / max(float(np.max(np.abs(arm))), 1e-300)
    )
    volts, a = volts * k_scale, a * k_scale
    info = {"v_max": v_max, "arm_range": arm_range, "band_hz": list(band), "optimiser": str(res.message)}
    ld = -neg_logdet(a**2 / 2) + 2 * float(np.sum(np.log(d[:p])))
    return Excitation(target, dt, volts, f, a, float(ld), info)


def expected_widths(
    rig: Rig, volts: NDArray[np.float64], dt: float, target: str, *, window: tuple[int, int] | None = None
) -> dict[str, float]:
    """The 95 % interval half-widths, relative to the values, that a recording of ``volts`` on ``rig`` gives.

    The Fisher information from the simulated rig's sensitivities (finite differences of the log-parameters,
    with its stops, cable and friction), the channels' noise of :data:`NOISE`, independent samples; the
    :data:`NUISANCE` parameters estimated alongside, and :data:`PENDULUM_NUISANCE` for a recording without
    the pendulum's angle.

    Parameters
    ----------
    rig : Rig
        The simulated rig.
    volts : ndarray
        The voltage played [V].
    dt : float
        Sample time [s].
    target : str
        A key of :data:`TARGETS`.
    window : tuple of int, optional
        Only samples ``i0 .. i1 - 1`` are fitted (default all).

    Returns
    -------
    dict of str to float
        Per parameter of the target, ``1.96 sqrt((F^-1)_ii)`` (a relative half-width).
    """
    from furutalab.ident.replay import channels, simulate_kind

    names, chans = TARGETS[target]
    everything = names + NUISANCE[target] + (PENDULUM_NUISANCE if "alpha" not in chans else ())
    i0, i1 = window or (0, volts.size)
    x0 = (rig.hardware.cable.rest if rig.hardware.cable is not None else 0.0, np.pi, 0.0, 0.0)

    def run(r: Rig) -> dict[str, NDArray[np.float64]]:
        out = simulate_kind("voltage-pulse", r, (volts.size - 1) * dt, dt, x0, volts)
        ch = channels("voltage-pulse", out, r.hardware)
        ch["alpha"] = out.x[:, 1] - np.pi
        return {c: ch[c][i0:i1] for c in chans}

    v0 = combinations(rig)
    y0 = run(rig)
    h = 1e-4
    S = np.column_stack(
        [
            np.concatenate([(run(rig_with(rig, {nm: v0[nm] * np.exp(h)}))[c] - y0[c]) / h / NOISE[c] for c in chans])
            for nm in everything
        ]
    )
    cov = np.linalg.pinv(S.T @ S)
    return {nm: float(1.96 * np.sqrt(max(cov[i, i], 0.0))) for i, nm in enumerate(names)}
