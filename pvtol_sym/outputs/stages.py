"""The ``certificates`` stage of ``pvtol-sym all``: certificate files, their summary and the region figures."""

from __future__ import annotations

import math
from dataclasses import asdict
from pathlib import Path
from typing import Any

from pvtol_sym.core.io import write_json
from pvtol_sym.core.params import Params
from pvtol_sym.outputs import region_figures
from pvtol_sym.regions import certificates
from pvtol_sym.regions.analysis import analyse
from pvtol_sym.regions.sampling import plane_slices, sampled_check
from pvtol_sym.verify.paper_regions import attach_verdicts

__all__ = [
    "check_region_folder",
    "write_region_certificates",
    "write_stage",
]

# --- the pvtol-sym all stage ---------------------------------------------------------------------------


def write_stage(p: Params, out: Path) -> str:
    """``Stage("certificates")``: write ``certificates/*.json``, ``certificates/summary.json``, the figures."""
    rep = attach_verdicts(analyse(p))
    folder = out / "certificates"
    folder.mkdir(parents=True, exist_ok=True)
    for r in rep.results:
        if r.verified:
            # What was checked, for the reader; check-certificate ignores it and re-derives everything.
            certificates.write(folder / f"{r.name}.json", {**r.cert, "checked": r.check.as_dict()})
    summary = rep.as_json()
    checks = sampled_check(rep)
    summary["sampled_runs"] = {
        "method": "RK4 batch simulator (pvtol_sym.sim.batch), 25 s, dt 0.01 s, starts at 0.999 x the boundary of each "
        "certified set in uniformly random directions, x channel at rest, set-point (-1, 1.5) m",
        "per_set": {name: asdict(c) for name, c in checks.items()},
    }
    write_json(folder / "summary.json", _round_floats(summary))
    slices = plane_slices(rep, region_figures.plane_specs(rep))
    figs = region_figures.write_figures(rep, slices, out / "figures")
    best = rep.best()
    quad = rep.best_quadratic()
    n_ok = sum(r.verified for r in rep.results)
    n_runs = sum(c.runs for c in checks.values())
    n_bad = sum(c.reached for c in checks.values())
    return (
        f"{n_runs} boundary runs, {n_bad} reached u_min; "
        f"{n_ok}/{len(rep.results)} certificates verified; best {best.name if best else '-'} "
        f"{(best.ball_radius / rep.limit.radius) if best else 0:.4f} r*, quadratic "
        f"{(quad.ball_radius / rep.limit.radius) if quad else 0:.4f} r* (r* = {rep.limit.radius:.4f}); "
        f"{len(figs)} figures"
    )


def _round_floats(obj: Any, digits: int = 10) -> Any:
    """Round floats for the summary file: the last bits of a solver's output are not reproducible."""
    if isinstance(obj, float):
        return float(f"{obj:.{digits}g}") if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _round_floats(v, digits) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_round_floats(v, digits) for v in obj]
    return obj


# --- pvtol-sym region --out ----------------------------------------------------------------------------


def write_region_certificates(rep: Any, folder: Path) -> list[Path]:
    """Write the verified certificates of ``rep`` and its ``summary.json`` into ``folder`` (replaced whole).

    The same files as the ``certificates`` stage of ``pvtol-sym all`` (without its sampled boundary runs and
    figures), for the vehicle of ``rep``; ``pvtol-sym check-certificate folder/*.json`` re-checks them.

    Raises
    ------
    InputError
        If ``folder`` exists and holds anything but earlier certificates and a summary (nothing of the user's
        is replaced), or is not a folder.
    """
    from pvtol_sym.core.io import atomic_dir, write_json

    folder = Path(folder)
    check_region_folder(folder)
    written: list[Path] = []
    with atomic_dir(folder) as tmp:
        for r in rep.results:
            if r.verified:
                certificates.write(tmp / f"{r.name}.json", {**r.cert, "checked": r.check.as_dict()})
                written.append(folder / f"{r.name}.json")
        write_json(tmp / "summary.json", _round_floats(rep.as_json()))
        written.append(folder / "summary.json")
    return written


def check_region_folder(folder: Path) -> None:
    """Raise :class:`InputError` unless ``folder`` is absent or holds only earlier certificates and a summary.

    Called before the work starts, so a refusal costs nothing.
    """
    from pvtol_sym.core.errors import InputError

    folder = Path(folder)
    if folder.is_symlink() or (folder.exists() and not folder.is_dir()):
        raise InputError(f"--out {folder}: exists and is not a folder")
    if not folder.is_dir():
        return
    for f in sorted(folder.rglob("*")):
        if f.name == "summary.json" and f.parent == folder:
            continue
        try:
            ok = f.is_file() and f.parent == folder and f.suffix == ".json" and (
                certificates.load(f).get("format") == certificates.FORMAT)
        except InputError:
            ok = False
        if not ok:
            raise InputError(f"--out {folder}: holds {f.relative_to(folder).as_posix()}, which is not a "
                             "certificate pvtol-sym wrote; refusing to replace the folder (choose another --out)")
