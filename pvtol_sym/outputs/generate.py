"""``pvtol-sym all``: regenerate every committed output under ``generated/`` in one atomic step.

Each stage writes its files into a fresh folder; only when all stages succeed does that folder replace the
target, so an error leaves the previous tree untouched. ``MANIFEST.json`` records the versions of the tools
that shape the generated text and a SHA-256 per file.
"""

from __future__ import annotations

import importlib.metadata
import json
import platform
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from pvtol_sym.core.errors import InputError
from pvtol_sym.core.io import atomic_dir, sha256_file, write_json
from pvtol_sym.core.params import Params
from pvtol_sym.core.workers import default_jobs, stopping_on_error, worker_init

__all__ = ["PINNED_TOOLS", "Stage", "manifest", "regenerate", "stages"]

#: Packages whose version changes the bytes of some generated file (pinned in constraints.txt; Pillow writes
#: matplotlib's PNG files).
PINNED_TOOLS = ("sympy", "casadi", "numpy", "scipy", "matplotlib", "pillow", "cvxpy", "clarabel", "scs")


@dataclass(frozen=True)
class Stage:
    """One generator: ``run(params, out_dir)`` writes its files below ``out_dir`` and returns a summary line."""

    name: str
    run: Callable[[Params, Path], str]


def _claims_stage(p: Params, out: Path) -> str:
    """claims.md, claims.json and the counterexample figures (drawn here, where the claims are)."""
    from pvtol_sym.outputs import figures, report
    from pvtol_sym.verify.claims import verify_all

    line = report.write_claims(p, out)
    paths = figures.write_counterexample_figures(p, out, verify_all(p))  # the claims just written (memoised)
    return f"{line}; {len(paths)} counterexample figures"


def stages() -> list[Stage]:
    """The generators of ``pvtol-sym all``, in order."""
    from pvtol_sym.codegen import library as codegen
    from pvtol_sym.outputs import figures, report
    from pvtol_sym.outputs import stages as outputs_stages

    return [
        Stage("equations", report.write_equations),
        Stage("claims", _claims_stage),
        Stage("figures", figures.write_paper_figures),
        Stage("tracking", figures.write_tracking),
        Stage("c", codegen.run_stage),
        Stage("certificates", outputs_stages.write_stage),
    ]


def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def manifest(root: Path, params: Params) -> dict[str, object]:
    """Tool versions, the parameters used, and the SHA-256 of every file below ``root``."""
    files = sorted(p for p in root.rglob("*") if p.is_file() and p.name != "MANIFEST.json")
    return {
        "generator": f"pvtol-sym {_version('pvtol-sym')}",
        # What shapes the bytes: the Python minor version (float repr, dict order are stable across patch
        # releases) and the pinned tools; not the patch release, which differs between machines.
        "python": ".".join(platform.python_version_tuple()[:2]),
        "tools": {name: _version(name) for name in PINNED_TOOLS},
        "params": params.as_dict(),
        "files": {p.relative_to(root).as_posix(): sha256_file(p) for p in files},
    }


def _check_replaceable(out: Path) -> None:
    """Refuse to replace ``out`` unless it is absent, empty, or exactly a tree this command wrote.

    The tree is replaced whole, so "exactly" means: a readable ``MANIFEST.json`` whose file list names every
    file below ``out`` (besides itself). Anything else there (a user's notes, a stray file) is named in the
    refusal, like ``codegen`` does; nothing of the user's is ever deleted.
    """
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise InputError(f"--out {out}: exists and is not a folder")
    if not out.is_dir() or not any(out.iterdir()):
        return
    mf = out / "MANIFEST.json"
    if not mf.is_file():
        raise InputError(f"--out {out}: folder is not empty and holds no MANIFEST.json (not a pvtol-sym output "
                         f"folder); refusing to replace it")
    try:
        listed = json.loads(mf.read_text(encoding="utf-8")).get("files")
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError):
        listed = None
    if not isinstance(listed, dict):
        raise InputError(f"--out {out}: MANIFEST.json is unreadable or has no file list; refusing to replace "
                         f"the folder (move it away or delete it yourself)")
    present = sorted(
        p.relative_to(out).as_posix() for p in out.rglob("*") if (p.is_file() or p.is_symlink()) and p != mf
    )
    extra = [f for f in present if f not in listed]
    if extra:
        more = f" and {len(extra) - 3} more" if len(extra) > 3 else ""
        raise InputError(f"--out {out}: holds files that pvtol-sym did not write ({', '.join(extra[:3])}{more}); "
                         f"refusing to replace the folder: move them elsewhere or choose another --out")


def _run_stage(stage: Stage, params: Params, tmp: Path) -> tuple[str, float]:
    t0 = time.perf_counter()
    summary = stage.run(params, tmp)
    return summary, time.perf_counter() - t0


def regenerate(out: Path, params: Params, log: Callable[[str], None] = print, jobs: int | None = None) -> list[str]:
    """Run every stage into a temporary tree and swap it in for ``out``. Returns the summary lines.

    The stages are independent (each writes its own files), so they run in a pool of ``jobs`` processes
    (default: up to 2, the cores CI has); the summary lines are logged in stage order whatever finishes first,
    and each file's bytes do not depend on which process wrote it.

    Raises
    ------
    InputError
        If ``out`` exists but is not an earlier output folder (it would be replaced whole).
    """
    from pvtol_sym.core.progress import Progress

    out = Path(out)
    _check_replaceable(out)
    todo = stages()
    n_jobs = max(1, min(len(todo), default_jobs(jobs)))
    lines: list[str] = []
    with atomic_dir(out) as tmp, Progress(len(todo), "all", unit="stage") as bar:
        if n_jobs == 1:
            results = []
            for stage in todo:
                results.append(_run_stage(stage, params, tmp))
                bar.update(note=stage.name)
        else:
            # own process groups: an interrupted run kills each stage with what it forked
            with stopping_on_error(ProcessPoolExecutor(n_jobs, initializer=worker_init)) as pool:
                # the slowest stages first, so that the two processes finish together
                futures = {st.name: pool.submit(_run_stage, st, params, tmp) for st in
                           sorted(todo, key=lambda st: _EXPECTED_ORDER.index(st.name)
                                  if st.name in _EXPECTED_ORDER else len(_EXPECTED_ORDER))}
                results = []
                for stage in todo:
                    results.append(futures[stage.name].result())
                    bar.update(note=stage.name)
        for stage, (summary, seconds) in zip(todo, results, strict=True):
            line = f"{stage.name:<12} {seconds:6.2f} s  {summary}"
            log(line)
            lines.append(line)
        write_json(tmp / "MANIFEST.json", manifest(tmp, params))
    return lines


#: Submission order for the pool: longest first (measured), the rest after.
_EXPECTED_ORDER = ("certificates", "claims", "tracking", "figures", "equations", "c")
