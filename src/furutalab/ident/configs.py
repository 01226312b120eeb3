"""The rig configurations of the identification experiments: the arm locked (free oscillation of the
pendulum) and the pendulum removed (the arm alone: staircase, TSP); docs/identification.md."""

from __future__ import annotations

from furutalab.plant.params import PendulumParams

__all__ = ["arm_locked", "arm_only"]


def arm_only(params: PendulumParams) -> PendulumParams:
    """The rig with the pendulum removed (a negligible pendulum, so ``E = J_arm``).

    Parameters
    ----------
    params : PendulumParams
        The rig's mechanics.

    Returns
    -------
    PendulumParams
        ``params`` with m = 1e-9 kg, J_pen = 1e-12 kg m^2 and no pendulum damping.

    Examples
    --------
    >>> round(arm_only(PendulumParams.preset("paper")).E, 6)  # E = J_arm + m R^2: the arm alone
    0.083
    """
    return params.replace(m=1e-9, J_pen=1e-12, b_p=0.0)


def arm_locked(params: PendulumParams) -> PendulumParams:
    """The rig with the arm locked (an immovable arm inertia).

    Parameters
    ----------
    params : PendulumParams
        The rig's mechanics.

    Returns
    -------
    PendulumParams
        ``params`` with J_arm = 1e9 kg m^2.
    """
    return params.replace(J_arm=1e9)
