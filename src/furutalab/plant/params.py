"""Physical parameters of the rotary inverted pendulum (Table 1 of Choi & Kim 2003) and presets."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np

from furutalab._validate import real_scalar, replace_fields
from furutalab.errors import ParameterError

__all__ = ["PendulumParams", "PRESETS", "as_generator"]


def as_generator(seed: int | np.random.Generator | None, name: str = "seed") -> np.random.Generator:
    """Return a :class:`numpy.random.Generator` from an int seed or a generator.

    ``None`` is refused: every random result in furutalab is reproducible from an explicit seed.

    Parameters
    ----------
    seed : int or numpy.random.Generator
        A non-negative int seed, or a generator, which is returned as it is.
    name : str
        The argument's name in the error message.

    Returns
    -------
    numpy.random.Generator
        ``seed`` itself, or ``numpy.random.default_rng(seed)``.

    Raises
    ------
    ParameterError
        If ``seed`` is not an int or a generator (``None`` and ``bool`` included), or is negative.

    Examples
    --------
    >>> from furutalab.plant.params import as_generator
    >>> float(as_generator(7).uniform()) == float(as_generator(7).uniform())
    True
    >>> as_generator(None)
    Traceback (most recent call last):
    ...
    furutalab.errors.ParameterError: seed must be an int or a numpy Generator, got NoneType None
    """
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ParameterError(f"{name} must be an int or a numpy Generator, got {type(seed).__name__} {seed!r}")
    if seed < 0:
        raise ParameterError(f"{name} must be >= 0, got {seed}")
    return np.random.default_rng(int(seed))


@dataclass(frozen=True)
class PendulumParams:
    """Parameters of the nonlinear model, Eq. (1).

    Parameters
    ----------
    J_arm : float
        Inertia of the arm about the motor axis [kg m^2].
    J_pen : float
        Inertia of the pendulum about its centre of mass [kg m^2].
    m : float
        Mass of the pendulum [kg].
    R : float
        Arm length, motor axis to pendulum pivot [m].
    l : float
        Pivot to the pendulum's centre of mass (half the rod length 2l) [m].
    c : float
        Viscous friction of the arm joint [N m s/rad].
    g : float
        Gravitational acceleration [m/s^2].
    b_p : float
        Viscous friction of the pendulum bearing [N m s/rad]; 0 in the paper.

    Notes
    -----
    The preset ``"paper"`` is Table 1 of the paper; g = 9.81 is not printed there (chosen).
    ``J_pen`` is taken about the centre of mass, so that the pendulum's inertia about the pivot is
    ``G = J_pen + m l^2`` as in Eq. (2). Theory: docs/model.md.

    Examples
    --------
    >>> from furutalab import PendulumParams
    >>> PendulumParams.preset("paper").replace(m=-1.0)
    Traceback (most recent call last):
    ...
    furutalab.errors.ParameterError: PendulumParams.m must be > 0, got -1.0
    """

    J_arm: float
    J_pen: float
    m: float
    R: float
    l: float
    c: float
    g: float = 9.81
    b_p: float = 0.0

    _POSITIVE: ClassVar[tuple[str, ...]] = ("J_arm", "J_pen", "m", "R", "l", "g")
    _NONNEGATIVE: ClassVar[tuple[str, ...]] = ("c", "b_p")

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in self._POSITIVE:
                v = real_scalar(f"PendulumParams.{f.name}", v, positive=True)
            else:
                v = real_scalar(f"PendulumParams.{f.name}", v, nonnegative=True)
            object.__setattr__(self, f.name, v)

    # -- presets and variants ------------------------------------------------------------------
    @classmethod
    def preset(cls, name: str = "paper") -> PendulumParams:
        """Return a named parameter set (see :data:`PRESETS`).

        Parameters
        ----------
        name : str
            A key of :data:`PRESETS`; ``"paper"`` is Table 1 of the paper.

        Returns
        -------
        PendulumParams
            The preset.

        Raises
        ------
        ParameterError
            If ``name`` is not a preset.

        Examples
        --------
        >>> from furutalab import PendulumParams
        >>> p = PendulumParams.preset("paper")
        >>> p.m, p.R, round(p.E, 6)
        (0.12, 0.29, 0.093092)
        """
        try:
            return PRESETS[name]
        except KeyError:
            raise ParameterError(f"preset must be one of {sorted(PRESETS)}, got {name!r}") from None

    def replace(self, **changes: float) -> PendulumParams:
        """Return a copy with some fields changed (validated again).

        Parameters
        ----------
        **changes : float
            New values of fields, by name (units as in the class's Parameters).

        Returns
        -------
        PendulumParams
            The changed copy.

        Raises
        ------
        ParameterError
            If a name is not a field or a value breaks the field's rule.

        Examples
        --------
        >>> from furutalab import PendulumParams
        >>> PendulumParams.preset("paper").replace(m=0.2).m
        0.2
        """
        return replace_fields(self, changes)

    def perturb(self, seed: int | np.random.Generator, spread: float = 0.2) -> PendulumParams:
        """Return a randomised variant: every parameter but ``g`` scaled by ``1 + U(-spread, spread)``.

        Parameters
        ----------
        seed : int or numpy.random.Generator
            Source of randomness; the same seed gives the same variant.
        spread : float
            Relative half-width of the uniform perturbation, in [0, 1).

        Returns
        -------
        PendulumParams
            The perturbed parameter set (``g`` unchanged).

        Raises
        ------
        ParameterError
            If ``spread`` is negative or >= 1, or ``seed`` is not an int or a generator.

        Examples
        --------
        >>> from furutalab import PendulumParams
        >>> p = PendulumParams.preset("paper")
        >>> p.perturb(seed=1) == p.perturb(seed=1), p.perturb(seed=1).g == p.g
        (True, True)
        """
        s = real_scalar("spread", spread, nonnegative=True)
        if s >= 1.0:
            raise ParameterError(f"spread must be < 1 (a factor 1 - spread must stay positive), got {s}")
        rng = as_generator(seed)
        names = [f.name for f in fields(self) if f.name != "g"]
        factors = 1.0 + rng.uniform(-s, s, size=len(names))
        return dataclasses.replace(
            self, **{n: getattr(self, n) * float(k) for n, k in zip(names, factors, strict=True)}
        )

    # -- derived constants of Eq. (2) ------------------------------------------------------------
    @property
    def E(self) -> float:
        """``J_arm + m R^2`` [kg m^2], the arm's inertia with the pendulum mass at the pivot."""
        return self.J_arm + self.m * self.R**2

    @property
    def F(self) -> float:
        """``m l R`` [kg m^2], the coupling inertia."""
        return self.m * self.l * self.R

    @property
    def G(self) -> float:
        """``J_pen + m l^2`` [kg m^2], the pendulum's inertia about its pivot."""
        return self.J_pen + self.m * self.l**2

    @property
    def H(self) -> float:
        """``-m g l`` [N m], the gravity stiffness (negative: upright is unstable)."""
        return -self.m * self.g * self.l

    @property
    def Delta(self) -> float:
        """``E G - F^2`` [kg^2 m^4], the determinant of the mass matrix at upright (> 0)."""
        return self.E * self.G - self.F**2

    def to_dict(self) -> dict[str, float]:
        """Return the fields as a plain dict (JSON-ready).

        Returns
        -------
        dict of str to float
            Field name to value, in SI units.
        """
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PendulumParams:
        """Build parameters from a dict, the inverse of :meth:`to_dict`; unknown keys are refused.

        Parameters
        ----------
        data : dict of str to float
            Field name to value; ``g`` and ``b_p`` may be left out (defaults).

        Returns
        -------
        PendulumParams
            The validated parameters.

        Raises
        ------
        ParameterError
            If a key is not a field or a value breaks the field's rule.

        Examples
        --------
        >>> from furutalab import PendulumParams
        >>> p = PendulumParams.preset("paper")
        >>> PendulumParams.from_dict(p.to_dict()) == p
        True
        """
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ParameterError(f"PendulumParams has no field(s) {unknown}; fields are {sorted(names)}")
        return cls(**data)

    def to_array(self) -> np.ndarray:
        """Return the fields in declaration order as float64 (the compiled engine's layout).

        Returns
        -------
        ndarray, shape (8,)
            ``[J_arm, J_pen, m, R, l, c, g, b_p]``.
        """
        return np.array([getattr(self, f.name) for f in fields(self)], dtype=np.float64)


#: Named parameter sets. ``"paper"``: Table 1 of Choi & Kim (2003), g = 9.81 m/s^2 [chosen].
PRESETS: dict[str, PendulumParams] = {
    "paper": PendulumParams(J_arm=0.083, J_pen=0.0015, m=0.12, R=0.29, l=0.16, c=0.126, g=9.81, b_p=0.0),
}
