"""Replaying one run of a study with the adaptive integrator (``pvtol-sym simulate --from-run FILE ROW``).

A chunk file carries the study manifest and its chunk seed in its Parquet metadata, and one row per run with
the drawn parameters and initial state. :func:`load_run` reads a row, re-draws the chunk's parameters from
the seed and checks that they match the row (a file edited by hand, or written by another version, is
refused), and returns what :func:`pvtol_sym.sim.simulate.simulate` needs. :meth:`StudyRun.agrees` compares the
replay with the recorded outcome within the tolerances of the batch-vs-simulate agreement (tests/test_plant.py).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pvtol_sym.core.errors import InputError
from pvtol_sym.core.limits import ActuatorLimits
from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import numeric
from pvtol_sym.sim.plant import Plant
from pvtol_sym.studies.montecarlo import FORMAT, OUTCOME_COLUMNS, STATE_COLUMNS, draw_parameters

__all__ = ["AGREEMENT", "RecordedRun", "load_run"]

#: Replay vs record: thrust and tilt extremes on the same 0.01 s grid, final position error (RK4 vs DOP853
#: with saturation kinks: measured <= 3e-7, see tests/test_plant.py), and the singular time within one step.
AGREEMENT = {"min_thrust": 1e-5, "peak_tilt": 1e-5, "final_error": 1e-5}


@dataclass(frozen=True)
class RecordedRun:
    """One run of a study, ready to replay."""

    run: int
    chunk: int
    row: int
    params: Params
    plant: Plant
    s0: np.ndarray
    reference: np.ndarray
    t_final: float
    dt: float
    recorded: dict[str, Any]

    def agrees(self, res: Any) -> bool:
        """Whether a replay (:class:`pvtol_sym.sim.simulate.SimResult`) matches the recorded outcome."""
        rec = self.recorded
        if bool(res.singular) != rec["singular"] or (res.t_limit is not None) != rec["limit_hit"]:
            return False
        if res.singular:
            return abs(float(res.t_singular) - rec["t_singular"]) <= self.dt
        fe = float(math.hypot(res.states[-1, 0] - self.reference[0], res.states[-1, 2] - self.reference[1]))
        got = {"min_thrust": float(np.min(res.states[:, 6])), "peak_tilt": float(np.max(np.abs(res.states[:, 4]))),
               "final_error": fe}
        return all(abs(got[k] - rec[k]) <= tol for k, tol in AGREEMENT.items())


def _chunk_file(path: Path, row: int) -> tuple[Path, int]:
    """A chunk file and the row inside it: ``path`` is a chunk file, or the study folder and ``row`` a run."""
    if path.is_dir():
        man = path / "manifest.json"
        try:
            m = json.loads(man.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            raise InputError(f"{path} is not a study folder (no readable manifest.json)") from None
        size, runs = int(m["chunk_size"]), int(m["runs"])
        if not 0 <= row < runs:
            raise InputError(f"run {row} is outside the study's 0..{runs - 1}")
        return path / "chunks" / f"chunk-{row // size:06d}.parquet", row % size
    return path, row


def load_run(path: Path, row: int) -> RecordedRun:
    """Read run ``row`` (see :func:`_chunk_file`) and check it against its chunk seed."""
    import pyarrow.parquet as pq

    f, r = _chunk_file(Path(path), row)
    try:
        t = pq.read_table(f)
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read study chunk {f}: {exc}") from None
    meta = t.schema.metadata or {}
    try:
        man = json.loads(meta[b"pvtol-sym-study"])
        seed = json.loads(meta[b"chunk_seed"])
        chunk = int(meta[b"chunk"])
    except (KeyError, ValueError):
        raise InputError(f"{f} is not a pvtol-sym study chunk (no study metadata)") from None
    if man.get("format") != FORMAT:
        raise InputError(f"{f} is not a pvtol-sym study chunk")
    if not 0 <= r < t.num_rows:
        raise InputError(f"row {r} is outside the chunk's 0..{t.num_rows - 1}")
    rec = {k: v[0] for k, v in t.slice(r, 1).to_pydict().items()}
    pd = man["params"]
    p = Params(m=pd["m"], J=pd["J"], g=pd["g"], k_tra=tuple(pd["k_tra"]), k_alt=tuple(pd["k_alt"]))
    # The row's parameters must be what the chunk seed draws.
    rng = np.random.default_rng(np.random.SeedSequence(seed["entropy"], spawn_key=tuple(seed["spawn_key"])))
    n = t.num_rows
    mr, ir, rate, seeds = draw_parameters(rng, n, man["mass_error"], man["inertia_error"],
                                          tuple(man["control_rates"]))
    rate_r = float(rate[r])
    same_rate = (math.isnan(rate_r) and rec["control_rate"] is None) or rate_r == rec["control_rate"] \
        or (math.isnan(rate_r) and isinstance(rec["control_rate"], float) and math.isnan(rec["control_rate"]))
    drawn = (mr[r], ir[r], int(seeds[r]))
    if drawn != (rec["mass_ratio"], rec["inertia_ratio"], rec["noise_seed"]) or not same_rate:
        raise InputError(f"{f} row {r}: recorded parameters differ from what the chunk seed draws (edited file?)")
    lim = ActuatorLimits(**man["limits"])
    plant = Plant(mass=p.m * mr[r], inertia=p.J * ir[r], limits=lim,
                  control_rate=None if math.isnan(rate_r) else rate_r,
                  noise=tuple(man["noise"][k] for k in ("x", "x'", "z", "z'", "theta", "theta'")),
                  noise_seed=int(seeds[r]), wind=tuple(man["wind"]))
    s0 = np.array([rec[k] for k in STATE_COLUMNS], dtype=float)
    recorded = {k: rec[k] for k in OUTCOME_COLUMNS}
    for k, v in recorded.items():  # Parquet keeps NaN; JSON output wants null
        if isinstance(v, float) and math.isnan(v):
            recorded[k] = None
    return RecordedRun(int(rec["run"]), chunk, r, p, plant, s0, numeric.hover_reference(*man["target"]),
                       float(man["t_final"]), float(man["dt"]), recorded)
