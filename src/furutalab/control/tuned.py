"""Tuned balance laws and the shipped tuned designs (docs/tuning.md).

A :class:`BalanceDesign` holds the balance law's tuned parameters in units that carry over between rigs: factors on
the default LQ weights (:func:`furutalab.control.lq.default_weights`, which also give the OFSMC's sliding poles),
factors on the OFSMC's default ``rho`` and ``delta`` (:func:`furutalab.control.ofsmc.design_pendulum`), and the
DOB's Q filter of Eq. (32), ``(alpha, beta)``. :meth:`BalanceDesign.options` turns it into the keyword arguments
of :func:`furutalab.control.controllers.build`.

The shipped designs (made by ``furutalab tune``, each with its provenance) are the files
``furutalab/data/designs/RIG--CONTROLLER.toml`` (tuned at 1 kHz) and ``RIG--CONTROLLER--RATEhz.toml`` (tuned for
another sample time, ``furutalab tune --dt``); :func:`shipped_design` finds the one for a rig preset and a sample
time, which :func:`furutalab.control.swingup.build_swingup` uses when it is given no swing-up design.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from furutalab._io import read_toml
from furutalab._validate import real_scalar
from furutalab.errors import ParameterError

__all__ = ["BalanceDesign", "DESIGNS_DIR", "preset_name", "shipped_design", "design_file_name", "parse_balance",
           "parse_table"]

T = TypeVar("T")

#: where the shipped tuned designs live: ``RIG--CONTROLLER.toml``
DESIGNS_DIR = Path(__file__).resolve().parent.parent / "data" / "designs"


@dataclass(frozen=True)
class BalanceDesign:
    """A balance law's tuned parameters, relative to the design rules (docs/tuning.md).

    Attributes
    ----------
    q_theta : float
        Factor on the default LQ weight of the arm angle [-].
    q_phi : float
        Factor on the default LQ weight of the pendulum angle [-].
    q_theta_dot : float
        Factor on the default LQ weight of the arm rate [-].
    q_phi_dot : float
        Factor on the default LQ weight of the pendulum rate [-].
    r : float
        Factor on the default LQ input weight ``R`` [-].
    rho : float
        Factor on the OFSMC's default unit-vector gain (scaled with the torque limit) [-].
    delta : float
        Factor on the OFSMC's default smoothing of the unit vector (Eq. 29) [-].
    q_alpha : float
        Shape ``alpha`` of the DOB's Q filter, Eq. (32) [-] (the paper: 0.3; 1 is the binomial filter).
    q_beta : float
        Bandwidth ``beta`` of the DOB's Q filter, Eq. (32) [rad/s] (the paper: 46).

    Examples
    --------
    >>> from furutalab.control.tuned import BalanceDesign
    >>> opts = BalanceDesign(q_beta=25.0, q_alpha=1.0).options(0.08)
    >>> sorted(opts), float(opts["weights"][1])  # R: the default for 0.08 N m
    (['dob_options', 'ofsmc_options', 'weights'], 12500.0)
    """

    q_theta: float = 1.0
    q_phi: float = 1.0
    q_theta_dot: float = 1.0
    q_phi_dot: float = 1.0
    r: float = 1.0
    rho: float = 1.0
    delta: float = 1.0
    q_alpha: float = 0.3
    q_beta: float = 46.0

    def __post_init__(self) -> None:
        for k, v in asdict(self).items():
            real_scalar(f"BalanceDesign.{k}", v, positive=True)

    def options(self, torque_limit: float) -> dict[str, Any]:
        """The keyword arguments of :func:`furutalab.control.controllers.build` for this design.

        Parameters
        ----------
        torque_limit : float
            The torque limit [N m] the default weights, ``rho`` and ``delta`` are scaled for.

        Returns
        -------
        dict
            ``weights`` ``(Q, R)``, ``ofsmc_options`` (``rho`` [N m/s], ``delta`` [N m]) and ``dob_options``
            (``q``, the Q filter of Eq. 32).
        """
        from furutalab.control.dob import q_filter_modified
        from furutalab.control.lq import default_weights
        from furutalab.control.ofsmc import PENDULUM_DELTA_PER_NM, PENDULUM_RHO_PER_NM

        lim = real_scalar("torque_limit", torque_limit, positive=True)
        Q, R = default_weights(lim)
        q = np.diag(Q) * np.array([self.q_theta, self.q_phi, self.q_theta_dot, self.q_phi_dot])
        return {
            "weights": (np.diag(q), float(R * self.r)),
            "ofsmc_options": {"rho": PENDULUM_RHO_PER_NM * lim * self.rho,
                              "delta": PENDULUM_DELTA_PER_NM * lim * self.delta},  # fmt: skip
            "dob_options": {"q": q_filter_modified(self.q_alpha, self.q_beta)},
        }


def parse_balance(table: Any, where: str) -> BalanceDesign:
    """A ``[balance]`` table of a design file as a :class:`BalanceDesign`.

    Parameters
    ----------
    table : dict
        The table (field names to numbers).
    where : str
        What to name in an error (the file).

    Returns
    -------
    BalanceDesign
        The design.

    Raises
    ------
    ParameterError
        One line naming ``where`` for a table that is not one, or an unknown field.
    """
    return parse_table(BalanceDesign, table, where, "balance")


def parse_table(kind: type[T], table: Any, where: str, section: str) -> T:
    """A table of a design file as the dataclass ``kind`` of numeric fields (``[balance]``, ``[swingup]``).

    Parameters
    ----------
    kind : type
        A dataclass whose fields are all floats.
    table : dict
        The table (field names to numbers).
    where : str
        What to name in an error (the file).
    section : str
        The table's name, for the error.

    Returns
    -------
    kind
        The design.

    Raises
    ------
    ParameterError
        One line naming ``where`` for a table that is not one, or an unknown field.

    Examples
    --------
    >>> from furutalab.control.tuned import BalanceDesign, parse_table
    >>> parse_table(BalanceDesign, {}, "x.toml", "balance") == BalanceDesign()
    True
    """
    names = {f.name for f in fields(kind)}  # type: ignore[arg-type]
    if not isinstance(table, dict) or set(table) - names:
        raise ParameterError(
            f"{where}: [{section}] must hold fields of {kind.__name__} {sorted(names)}, "
            f"got {sorted(table) if isinstance(table, dict) else table!r}"
        )
    return kind(**{k: float(v) for k, v in table.items()})


def preset_name(params: Any, hardware: Any) -> str | None:
    """The name of the rig preset whose parameters and hardware are exactly ``params`` and ``hardware``.

    Parameters
    ----------
    params : PendulumParams
        The mechanical parameters.
    hardware : RigParams or None
        The rig's hardware.

    Returns
    -------
    str or None
        The preset's name; None for any other rig (a perturbed, loaded or edited one) or no hardware.

    Examples
    --------
    >>> from furutalab import Rig
    >>> from furutalab.control.tuned import preset_name
    >>> rig = Rig.preset("qube-servo-2")
    >>> preset_name(rig.params, rig.hardware), preset_name(rig.params.perturb(0, 0.1), rig.hardware)
    ('qube-servo-2', None)
    """
    from furutalab.plant.rig import Rig, rig_names

    if hardware is None:
        return None
    for name in rig_names():
        r = Rig.preset(name)
        if r.params == params and r.hardware == hardware:
            return name
    return None


def design_file_name(rig: str, controller: str, dt: float = 1e-3) -> str:
    """The name of a shipped design file.

    Parameters
    ----------
    rig : str
        The rig preset's name.
    controller : str
        The balance law.
    dt : float
        The sample time it was tuned for [s].

    Returns
    -------
    str
        ``RIG--CONTROLLER.toml`` for 1 ms (the default rate), else ``RIG--CONTROLLER--RATEhz.toml``.

    Examples
    --------
    >>> from furutalab.control.tuned import design_file_name
    >>> design_file_name("qube-servo-3", "lq"), design_file_name("qube-servo-3", "lq", 0.01)
    ('qube-servo-3--lq.toml', 'qube-servo-3--lq--100hz.toml')
    """
    if abs(dt - 1e-3) < 1e-12:
        return f"{rig}--{controller}.toml"
    return f"{rig}--{controller}--{round(1.0 / dt, 3):g}hz.toml"


def shipped_design(rig: str, controller: str, dt: float = 1e-3) -> tuple[Path, dict[str, Any]] | None:
    """The shipped tuned design for the rig preset ``rig`` behind ``controller`` at the sample time ``dt``.

    Parameters
    ----------
    rig : str
        The rig preset's name.
    controller : str
        The balance law.
    dt : float
        The controller's sample time [s]: a design tuned for that rate (:func:`design_file_name`) is preferred.

    Returns
    -------
    (Path, dict) or None
        The first file found of: the design for ``controller`` tuned at ``dt``, the rig's swing-up tuned behind LQ
        at ``dt``, then the same two tuned at 1 ms (``RIG--CONTROLLER.toml``, ``RIG--lq.toml``), with its parsed
        TOML; None if the rig has none.

    Examples
    --------
    >>> from furutalab.control.tuned import shipped_design
    >>> path, data = shipped_design("qube-servo-3", "ofsmc")
    >>> path.name, data["design"]["controller"]
    ('qube-servo-3--lq.toml', 'lq')
    >>> shipped_design("paper-rig", "lq", dt=0.01)[0].name  # no 100 Hz design for the paper rig: its 1 kHz one
    'paper-rig--lq.toml'
    """
    rates = dict.fromkeys((dt, 1e-3))
    for step in rates:
        for k in dict.fromkeys((controller, "lq")):
            path = DESIGNS_DIR / design_file_name(rig, k, step)
            if path.is_file():
                return path, read_toml(path, "design file")
    return None
