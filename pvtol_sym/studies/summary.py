"""The summary of a finished study, read back chunk by chunk (memory flat in the number of runs).

Failure probabilities are *statistical*: each is a count over independent runs with its exact
Clopper-Pearson 95 % interval (:mod:`pvtol_sym.studies.stats`). Two failures are counted: the controller's
thrust reaching the singular band (``singular``) and an actuator or attitude limit being exceeded
(``limit_hit``); ``any`` is their union.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pvtol_sym.core.errors import InputError
from pvtol_sym.studies.montecarlo import StudySpec
from pvtol_sym.studies.runner import chunk_path
from pvtol_sym.studies.stats import Proportion

__all__ = ["FAILURES", "Bin", "StudySummary", "summarize_study"]

FAILURES = ("singularity", "limit", "any")
#: Bins of the relative mass error for the failure-vs-mass plot.
MASS_BINS = 10


@dataclass(frozen=True)
class Bin:
    """Failures among the runs whose parameter falls in ``[lo, hi)`` (a single rate: ``lo == hi``; continuous
    control: ``None``)."""

    lo: float | None
    hi: float | None
    failures: dict[str, Proportion]

    def as_json(self) -> dict[str, Any]:
        return {"lo": self.lo, "hi": self.hi, **{k: v.as_json() for k, v in self.failures.items()}}


@dataclass(frozen=True)
class StudySummary:
    """Counts, bounds and the binned failure probabilities of a study.

    Attributes
    ----------
    runs : int
    failures : dict
        ``singularity``, ``limit``, ``any`` -> :class:`pvtol_sym.studies.stats.Proportion`.
    by_mass_error, by_control_rate : list of Bin
    min_thrust, peak_tilt, final_error_max : float
        Over all runs (min thrust over the step grid, largest |theta|, largest final position error of the
        runs that did not fail).
    first_event_min : float or None
        Earliest time of a failure event.
    """

    runs: int
    failures: dict[str, Proportion]
    by_mass_error: list[Bin]
    by_control_rate: list[Bin]
    min_thrust: float
    peak_tilt: float
    final_error_max: float | None
    first_event_min: float | None
    manifest: dict[str, Any] = field(repr=False)

    def as_json(self) -> dict[str, Any]:
        return {
            "runs": self.runs,
            "failures": {k: v.k for k, v in self.failures.items()},
            "probabilities": {k: v.estimate for k, v in self.failures.items()},
            "bounds": {k: list(v.bounds) for k, v in self.failures.items()},
            "confidence": 0.95,
            "kind": "statistical (Monte Carlo, exact Clopper-Pearson intervals)",
            "by_mass_error": [b.as_json() for b in self.by_mass_error],
            "by_control_rate": [b.as_json() for b in self.by_control_rate],
            "min_thrust": self.min_thrust,
            "peak_tilt": self.peak_tilt,
            "final_error_max": self.final_error_max,
            "first_event_min": self.first_event_min,
        }


def summarize_study(spec: StudySpec, out: Path) -> StudySummary:
    """Read every chunk of a finished study in ``out`` and summarise it."""
    import pyarrow.parquet as pq

    edges = np.linspace(-spec.mass_error, spec.mass_error, MASS_BINS + 1) if spec.mass_error > 0 else None
    nb = MASS_BINS if edges is not None else 1
    rates = list(spec.control_rates)
    mass_k = np.zeros((nb, 3), dtype=np.int64)
    mass_n = np.zeros(nb, dtype=np.int64)
    rate_k = np.zeros((max(len(rates), 1), 3), dtype=np.int64)
    rate_n = np.zeros(max(len(rates), 1), dtype=np.int64)
    runs = 0
    totals = np.zeros(3, dtype=np.int64)
    min_thrust, peak_tilt = math.inf, 0.0
    ferr: float | None = None
    first: float | None = None
    cols = ["mass_ratio", "control_rate", "singular", "limit_hit", "min_thrust", "peak_tilt", "final_error",
            "t_first_event"]
    for c in range(spec.n_chunks):
        f = chunk_path(out, c)
        try:
            t = pq.read_table(f, columns=cols)
        except (OSError, ValueError) as exc:
            raise InputError(f"chunk {c} of the study in {out} is missing or unreadable ({exc})") from None
        d = {k: t.column(k).to_numpy(zero_copy_only=False) for k in cols}
        fail = np.stack([d["singular"], d["limit_hit"], d["singular"] | d["limit_hit"]], axis=1)
        runs += len(fail)
        totals += fail.sum(axis=0)
        if edges is not None:
            b = np.clip(np.searchsorted(edges, d["mass_ratio"] - 1.0, side="right") - 1, 0, nb - 1)
        else:
            b = np.zeros(len(fail), dtype=np.int64)
        np.add.at(mass_k, b, fail.astype(np.int64))
        np.add.at(mass_n, b, 1)
        rb = np.searchsorted(np.asarray(rates), d["control_rate"]) if rates else np.zeros(len(fail), dtype=np.int64)
        np.add.at(rate_k, rb, fail.astype(np.int64))
        np.add.at(rate_n, rb, 1)
        min_thrust = min(min_thrust, float(np.min(d["min_thrust"])))
        peak_tilt = max(peak_tilt, float(np.max(d["peak_tilt"])))
        ok = ~fail[:, 2]
        if np.any(ok):
            ferr = max(ferr or 0.0, float(np.max(d["final_error"][ok])))
        ev = d["t_first_event"][np.isfinite(d["t_first_event"])]
        if ev.size:
            first = min(first if first is not None else math.inf, float(np.min(ev)))

    def props(k: np.ndarray, n: int) -> dict[str, Proportion]:
        return {name: Proportion(int(k[i]), int(n)) for i, name in enumerate(FAILURES)}

    if edges is not None:
        by_mass = [Bin(float(edges[i]), float(edges[i + 1]), props(mass_k[i], mass_n[i])) for i in range(nb)]
    else:
        by_mass = [Bin(0.0, 0.0, props(mass_k[0], mass_n[0]))]
    if rates:
        by_rate = [Bin(r, r, props(rate_k[i], rate_n[i])) for i, r in enumerate(rates)]
    else:
        by_rate = [Bin(None, None, props(rate_k[0], rate_n[0]))]  # continuous control
    return StudySummary(runs, props(totals, runs), by_mass, by_rate, min_thrust, peak_tilt, ferr, first,
                        spec.manifest())
