"""The paper's setup beside ours (docs/claims.md, "The paper's setup").

Our setup is the one the reproduction was built on: a full-state LQ fed the true state on the nominal plant and
a delay-aware discrete LQ on the rig, taps on the pendulum, the exact plant. The paper's setup follows its
text where it says what it did, and states what it assumes where it does not:

* "The LQ control system is designed as a SISO system": ``lq_siso`` weights the pendulum angle, the arm angle
  only just enough for a stabilising Riccati solution (:data:`~furutalab.control.controllers.SISO_ARM_WEIGHT`);
* on the rig, ``lq_naive``: the continuous LQ gain applied at 1 ms to the sensor filter's angles and rates,
  with no delay compensation, as a 2003 lab would have run it [assumed];
* the taps: "a small impact" the paper does not place; a hand can strike either link, so the tap scenarios
  strike the arm as well, with the same impulses at the same times [assumed];
* Fig. 7's disturbance-observer claims: the plant differs from the design model by what an identification like
  the paper's could leave, :data:`MODEL_ERROR` [assumed], so that the observer has something to reject.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from furutalab.paper.experiments import EXPERIMENTS, Experiment
from furutalab.plant.disturbances import Tap
from furutalab.plant.params import PendulumParams

__all__ = ["MODEL_ERROR", "PAPER_SETUP", "paper_experiment", "DIFFERENCE"]

#: relative errors of the plant against the design model in the paper's setup of Fig. 7 [assumed: several
#: times the errors of furutalab's own identification on the simulated rig, 0.2-2 %]
MODEL_ERROR = {"J_arm": -0.08, "c": 0.15, "J_pen": 0.05}

#: one line for the report: what differs between the two setups
DIFFERENCE = (
    "Paper's setup: LQ designed as a SISO system (lq_siso, the arm angle weighted 1e-4 of the pendulum's) on the "
    "nominal plant and applied naively on the rig (lq_naive: the continuous gain on the filtered signals, no delay "
    "compensation); taps strike the arm as well as the pendulum; Fig. 7 runs on a plant off the design model "
    "(J_arm -8 %, c +15 %, J_pen +5 %)."
)


def _with_arm_taps(make: Any) -> Any:
    def scenario(p: PendulumParams) -> Any:
        sc = make(p)
        arm = tuple(Tap("arm", d.t_start, d.impulse, d.width) for d in sc.disturbances if isinstance(d, Tap))
        return sc.replace(disturbances=(*sc.disturbances, *arm))

    return scenario


def paper_experiment(sid: str) -> tuple[Experiment, dict[str, str]]:
    """Return the paper's setup of experiment ``sid``: the modified experiment and the controller variants.

    Parameters
    ----------
    sid : str
        An experiment id of :data:`furutalab.paper.experiments.EXPERIMENTS`.

    Returns
    -------
    experiment : Experiment
        The experiment with arm taps added to tap scenarios and, for Fig. 7, :data:`MODEL_ERROR` on the plant.
    variants : dict of str to str
        Controller name to the variant that replaces it (``"lq"`` to ``"lq_siso"``, or ``"lq_naive"`` on a rig).

    Raises
    ------
    KeyError
        If ``sid`` is not an experiment id.

    Examples
    --------
    >>> exp, variants = paper_experiment("fig07_initial")
    >>> variants, exp.plant_error == MODEL_ERROR
    ({'lq': 'lq_siso'}, True)
    """
    exp = EXPERIMENTS[sid]
    variants = {"lq": "lq_naive" if exp.rig is not None else "lq_siso"}
    changes: dict[str, Any] = {}
    if exp.make_scenario is not None and "taps" in sid:
        changes["make_scenario"] = _with_arm_taps(exp.make_scenario)
    if sid == "fig07_initial":
        changes["plant_error"] = dict(MODEL_ERROR)
    return dataclasses.replace(exp, **changes), variants


#: the experiments of the paper's setup, by id
PAPER_SETUP = tuple(EXPERIMENTS)
