"""Running a study: chunks as independent tasks on dask.distributed (or a plain loop), written as they finish.

Layout of the output folder::

    OUT/manifest.json           the study parameters (StudySpec.manifest); a rerun must match it to resume
    OUT/chunks/chunk-000012.parquet   one file per chunk, written atomically (temporary name, then rename)

A rerun with the same ``OUT`` skips every chunk whose file is present and belongs to this study, so an
interrupted study resumes where it stopped; a different study in the same folder is refused (exit 2). The
client writes the files (workers return Parquet bytes), so workers on other machines need no shared disk.

Execution: by default a ``LocalCluster`` with one single-threaded worker process per core, started and
stopped here; ``scheduler=ADDRESS`` uses a running cluster (``dask scheduler`` / ``dask worker``, see
docs/robustness.md). A worker that dies mid-chunk loses nothing: the scheduler reschedules its tasks on the
others (up to ``distributed.scheduler.allowed-failures`` deaths per task), and a chunk is computed from its
seed alone, so a recomputation returns the same bytes.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pvtol_sym.core.errors import InputError
from pvtol_sym.core.io import atomic_write_bytes, write_json
from pvtol_sym.core.progress import Progress
from pvtol_sym.studies.montecarlo import StudySpec, run_chunk

__all__ = ["CONNECT_TIMEOUT", "StudyRun", "chunk_path", "finished_chunks", "prepare_out", "run_study"]

#: Seconds to wait for an existing scheduler before giving up (exit 2).
CONNECT_TIMEOUT = 3.0


@dataclass(frozen=True)
class StudyRun:
    """What :func:`run_study` did."""

    out: Path
    chunks: int
    computed: int
    skipped: int
    workers: int
    scheduler: str | None
    seconds: float


def chunk_path(out: Path, c: int) -> Path:
    return Path(out) / "chunks" / f"chunk-{c:06d}.parquet"


def _differences(a: dict[str, Any], b: dict[str, Any]) -> list[str]:
    keys = sorted(set(a) | set(b))
    return [k for k in keys if a.get(k) != b.get(k)]


def prepare_out(spec: StudySpec, out: Path) -> None:
    """Create ``out`` with its manifest, or check that the manifest already there is this study's."""
    out = Path(out)
    man = out / "manifest.json"
    want = spec.manifest()
    if man.exists():
        try:
            have = json.loads(man.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise InputError(f"{man} is not a readable study manifest ({exc}); use another --out") from None
        if not isinstance(have, dict) or have.get("format") != want["format"]:
            raise InputError(f"{man} is not a pvtol-sym study manifest; use another --out")
        diff = _differences(have, want)
        if diff:
            raise InputError(
                f"{out} holds a different study (differs in: {', '.join(diff)}); use another --out to start anew"
            )
        return
    if out.exists() and any(out.iterdir()):
        raise InputError(f"{out} exists and is not a study folder (no manifest.json); use another --out")
    write_json(man, want)


def finished_chunks(spec: StudySpec, out: Path) -> set[int]:
    """Chunks whose file exists with this study's metadata and the right number of rows."""
    import pyarrow.parquet as pq

    done: set[int] = set()
    want = json.dumps(spec.manifest(), sort_keys=True)
    for c in range(spec.n_chunks):
        f = chunk_path(out, c)
        if not f.exists():
            continue
        try:
            md = pq.read_metadata(f)
            meta = md.metadata or {}
        except (OSError, ValueError):
            continue  # unreadable: recompute it
        if meta.get(b"pvtol-sym-study", b"").decode() == want and meta.get(b"chunk") == str(c).encode() \
                and md.num_rows == len(spec.chunk_runs(c)):
            done.add(c)
    return done


def _connect(scheduler: str | None, workers: int | None) -> tuple[Any, Any, int]:
    """``(client, cluster or None, number of workers)``."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT}s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(f"cannot reach the dask scheduler at {scheduler} within {CONNECT_TIMEOUT:g} s "
                             f"({type(exc).__name__})") from None
        n = len(client.scheduler_info(n_workers=-1).get("workers", {}))
        return client, None, n
    n = workers if workers is not None else (os.cpu_count() or 1)
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=50)
    return Client(cluster), cluster, n


def run_study(
    spec: StudySpec,
    out: Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    serial: bool = False,
    progress: bool | None = None,
    on_written: Callable[[int], None] | None = None,
) -> StudyRun:
    """Compute every chunk of ``spec`` not yet in ``out``.

    Parameters
    ----------
    spec : StudySpec
    out : Path
        Output folder (created; or resumed when it holds the same study).
    workers : int, optional
        Size of the local cluster (default: one per core). Ignored with ``scheduler``.
    scheduler : str, optional
        Address of a running dask scheduler, e.g. ``tcp://10.0.0.5:8786``.
    serial : bool
        Run the chunks in this process, one after the other, without dask (the reference the tests compare
        the cluster against).
    progress : bool, optional
        Report per chunk (default: unless quiet).
    on_written : callable, optional
        Called with each chunk index once its file is in place.

    Returns
    -------
    StudyRun
    """
    if workers is not None and (isinstance(workers, bool) or workers < 1):
        raise InputError(f"workers must be a positive whole number, got {workers!r}")
    t0 = time.perf_counter()
    out = Path(out)
    prepare_out(spec, out)
    done = finished_chunks(spec, out)
    todo = [c for c in range(spec.n_chunks) if c not in done]

    def write(c: int, data: bytes) -> None:
        atomic_write_bytes(chunk_path(out, c), data)
        if on_written is not None:
            on_written(c)

    n_workers = 1
    with Progress(len(todo), "montecarlo", unit="chunk", enabled=progress) as bar:
        if serial:
            for c in todo:
                write(*run_chunk(spec, c))
                bar.update(note=f"chunk {c}")
        elif todo:
            from distributed import as_completed

            client, cluster, n_workers = _connect(scheduler, workers)
            try:
                futures = [client.submit(run_chunk, spec, c, key=f"pvtol-chunk-{spec.seed}-{c}-{id(spec)}",
                                         pure=False) for c in todo]
                for fut in as_completed(futures):
                    c, data = fut.result()
                    write(c, data)
                    fut.release()
                    bar.update(note=f"chunk {c}")
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
    return StudyRun(out, spec.n_chunks, len(todo), len(done), n_workers, scheduler, time.perf_counter() - t0)
