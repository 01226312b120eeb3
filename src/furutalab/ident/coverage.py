"""How often the identification's 95 % intervals cover the truth of a simulated QUBE-Servo 3
(docs/identification.md, "Coverage on the simulated rig").

For each seed, :func:`furutalab.ident.synthetic.synthetic_recordings` records the three shipped experiments on
the truth rig (cable, end stops, motor with back-EMF, friction, encoders, current noise, tachometer filter),
:func:`furutalab.ident.qube.identify_recordings` identifies them with the shipped pipeline (the truth's
friction laws given, the datasheet exact), and every quantity with a known truth is scored: its interval
covers the truth or not. An honest 95 % interval covers in 95 % of the seeds; with ``n`` seeds the count is
binomial, so :func:`binomial_band` gives the counts a correct interval produces with 99 % probability.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
from scipy.stats import binom

from furutalab.plant.rig import Rig

__all__ = ["truth_values", "score_seed", "coverage", "summarise", "binomial_band", "coverage_table"]


def truth_values(truth: Rig) -> dict[str, float]:
    """The quantities the identification estimates, on the simulated rig ``truth``.

    Parameters
    ----------
    truth : Rig
        The simulated rig.

    Returns
    -------
    dict of str to float
        Name -> true value in the units of the report (:mod:`furutalab.ident.report`).

    Examples
    --------
    >>> from furutalab.ident.synthetic import coverage_truth
    >>> round(truth_values(coverage_truth())["c/E"], 3)
    2.5
    """
    p, hw = truth.params, truth.hardware
    G, E = p.G, p.E
    out = {"mgl/G": p.m * p.g * p.l / G, "b_p/G": p.b_p / G, "G": G, "J_pen": p.J_pen, "b_p": p.b_p}
    out.update({"E": E, "J_arm": p.J_arm, "c/E": p.c / E, "c": p.c, "R_m": hw.R_a, "k_m": hw.K_t})
    if hw.cable is not None:
        out.update({"k/E": hw.cable.stiffness / E, "k_cable": hw.cable.stiffness, "theta_rest": hw.cable.rest})
    if hw.stops is not None:
        out.update({"k_stop": hw.stops.stiffness, "restitution": hw.stops.restitution})
    return out


def score_seed(seed: int, truth: Rig | None = None) -> dict[str, tuple[float, float, float]]:
    """Identify the synthetic recordings of one seed and return every known quantity's interval.

    Parameters
    ----------
    seed : int
        The recordings' noise seed.
    truth : Rig, optional
        The simulated rig (default :func:`~furutalab.ident.synthetic.coverage_truth`).

    Returns
    -------
    dict of str to tuple of float
        The 95 % interval's ends and the estimate of each quantity.
    """
    from furutalab.ident.qube import identify_recordings
    from furutalab.ident.splits import EXACT
    from furutalab.ident.synthetic import coverage_truth, synthetic_recordings

    truth = truth or coverage_truth()
    recs = synthetic_recordings(truth, seed)
    found = identify_recordings(
        recs, truth, friction="viscous", arm_friction="viscous", tolerance=EXACT, validate=False
    )
    known = truth_values(truth)
    out = {}
    for f in found.fits.values():
        est = {**{k: e for p in f.parts.values() for k, e in p.estimates().items()}, **f.extra, **f.derived}
        out.update({k: (e.ci95[0], e.value, e.ci95[1]) for k, e in est.items() if k in known})
    return out


def _score(args: tuple[int, Rig | None]) -> dict[str, tuple[float, float, float]]:
    return score_seed(*args)


def coverage(seeds: Sequence[int], truth: Rig | None = None, *, workers: int = 1) -> dict[str, dict[str, Any]]:
    """The coverage of every quantity over ``seeds``.

    Parameters
    ----------
    seeds : sequence of int
        The seeds to run.
    truth : Rig, optional
        The simulated rig (default :func:`~furutalab.ident.synthetic.coverage_truth`).
    workers : int
        Processes to run seeds in (1: in this process).

    Returns
    -------
    dict
        ``{name: {"n", "hits", "rate", "median_width", "median_error", "truth"}}``: the seeds scored, how
        many intervals covered the truth, the rate, the median interval width and signed error as fractions
        of the true value, and the true value.
    """
    jobs = [(int(s), truth) for s in seeds]
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            runs = list(pool.map(_score, jobs))
    else:
        runs = [_score(j) for j in jobs]
    return summarise(runs, truth)


def summarise(runs: Sequence[Mapping[str, Sequence[float]]], truth: Rig | None = None) -> dict[str, dict[str, Any]]:
    """The coverage of every quantity over the seeds' results ``runs`` (each a :func:`score_seed` result).

    Parameters
    ----------
    runs : sequence of dict
        One :func:`score_seed` result per seed.
    truth : Rig, optional
        The simulated rig (default :func:`~furutalab.ident.synthetic.coverage_truth`).

    Returns
    -------
    dict
        As :func:`coverage`.

    Examples
    --------
    >>> from furutalab.ident.synthetic import coverage_truth
    >>> E = coverage_truth().params.E
    >>> r = summarise([{"E": (0.9 * E, E, 1.1 * E)}, {"E": (1.2 * E, 1.3 * E, 1.4 * E)}])
    >>> r["E"]["hits"], r["E"]["rate"]
    (1, 0.5)
    """
    from furutalab.ident.synthetic import coverage_truth

    known = truth_values(truth or coverage_truth())
    out: dict[str, dict[str, Any]] = {}
    for name, tv in known.items():
        got = [r[name] for r in runs if name in r]
        if not got:
            continue
        a = np.array(got, float)
        hits = int(np.sum((a[:, 0] <= tv) & (tv <= a[:, 2])))
        scale = abs(tv) if tv != 0 else 1.0
        out[name] = {
            "n": len(got),
            "hits": hits,
            "rate": hits / len(got),
            "median_width": float(np.median(a[:, 2] - a[:, 0]) / scale),
            "median_error": float(np.median(a[:, 1] - tv) / scale),
            "truth": tv,
        }
    return out


def binomial_band(n: int, level: float = 0.95, prob: float = 0.99) -> tuple[int, int]:
    """The counts of ``n`` seeds that an exact ``level`` interval covers with probability ``prob``.

    The central ``prob`` range of Binomial(``n``, ``level``).

    Parameters
    ----------
    n : int
        Seeds.
    level : float
        The intervals' nominal coverage.
    prob : float
        How sure the band is.

    Returns
    -------
    tuple of int
        The smallest and largest acceptable count of covering intervals.

    Examples
    --------
    >>> binomial_band(200)
    (181, 197)
    """
    a = (1 - prob) / 2
    return int(binom.ppf(a, n, level)), int(binom.isf(a, n, level))


def coverage_table(result: dict[str, dict[str, Any]]) -> str:
    """A text table of :func:`coverage`'s result, with each rate's binomial band.

    Parameters
    ----------
    result : dict
        :func:`coverage`'s result.

    Returns
    -------
    str
        One row per quantity: seeds, hits, rate, the band, whether the rate is in 90-98 %, median width and
        error relative to the truth.
    """
    rows = [
        f"  {'quantity':12s} {'seeds':>5s} {'hits':>5s} {'rate':>7s} {'99 % band':>10s} {'90-98 %':>8s}"
        f" {'width/truth':>11s} {'bias/truth':>11s}"
    ]
    for name, r in result.items():
        lo, hi = binomial_band(r["n"])
        ok = "yes" if 0.90 <= r["rate"] <= 0.98 else "NO"
        rows.append(
            f"  {name:12s} {r['n']:5d} {r['hits']:5d} {100 * r['rate']:6.1f}% {lo:4d}-{hi:<5d} {ok:>8s}"
            f" {r['median_width']:11.3g} {r['median_error']:+11.3g}"
        )
    return "\n".join(rows)
