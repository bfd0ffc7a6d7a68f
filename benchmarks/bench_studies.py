"""Monte Carlo study throughput: per core against today's batch simulator, 1 vs 2 local dask workers, the
scheduling overhead per chunk, and a large study's wall time and resident memory.

Usage: ``PYTHONPATH=. python benchmarks/bench_studies.py [--runs 20000] [--chunk-size 2000] [--big 100000]``
(prints numbers; docs/robustness.md and docs/performance.md record them).
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import threading
import time
from pathlib import Path

import numpy as np


def _children_cpu() -> float:
    """User + system CPU seconds of this process's live children (the local dask workers and nannies)."""
    import psutil

    total = 0.0
    for c in psutil.Process(os.getpid()).children(recursive=True):
        try:
            t = c.cpu_times()
            total += t.user + t.system
        except psutil.Error:
            pass
    return total


def _rss_tree_mb(pid: int) -> float:
    import psutil

    try:
        proc = psutil.Process(pid)
        procs = [proc, *proc.children(recursive=True)]
        return sum(p.memory_info().rss for p in procs if p.is_running()) / 2**20
    except psutil.Error:
        return float("nan")


class _PeakMemory:
    """Samples the resident memory of this process and its children (the local workers) every 0.5 s."""

    def __init__(self) -> None:
        self.peak = 0.0
        self.peak_client = 0.0
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        import psutil

        me = psutil.Process(os.getpid())
        while not self._stop.is_set():
            self.peak = max(self.peak, _rss_tree_mb(os.getpid()))
            self.peak_client = max(self.peak_client, me.memory_info().rss / 2**20)
            self._stop.wait(0.5)

    def __enter__(self) -> _PeakMemory:
        self._t.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._t.join()


def main() -> None:
    from pvtol_sym.core.params import Params
    from pvtol_sym.dynamics import numeric
    from pvtol_sym.sim.batch import simulate_batch
    from pvtol_sym.studies.montecarlo import InitialStates, StudySpec, run_chunk
    from pvtol_sym.studies.runner import run_study

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20_000, help="runs of the 1-vs-2-worker comparison")
    ap.add_argument("--chunk-size", type=int, default=2000)
    ap.add_argument("--big", type=int, default=0, help="also run a study of this many runs on 2 workers")
    ap.add_argument("--skip-scaling", action="store_true")
    args = ap.parse_args()
    p = Params()
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} (CPU-seconds are the load-"
          "independent measure on a shared machine; wall times include waiting for the cores)")
    box = InitialStates.box((0.5, 0.2, 0.5, 0.2, 0.1, 0.1))
    study = dict(params=p, chunk_size=args.chunk_size, seed=1, mass_error=0.1, inertia_error=0.1, initial=box)

    # 1. Per core: today's batch (no plant) vs one study chunk (mass/inertia error; continuous and 100 Hz ZOH).
    n = args.chunk_size
    s0 = np.tile(numeric.hover_state(p), (n, 1))
    rng = np.random.default_rng(0)
    s0[:, :6] += rng.uniform(-1, 1, (n, 6)) * np.array([0.5, 0.2, 0.5, 0.2, 0.1, 0.1])
    ref = numeric.hover_reference(-1.0, 1.5)
    rates = {}
    for label, fn in [
        ("batch simulator (no plant)", lambda: simulate_batch(p, s0, ref, 25.0, 0.01, progress=False)),
        ("study chunk, continuous", lambda: run_chunk(StudySpec(runs=n, **study), 0)),  # type: ignore[arg-type]
        ("study chunk, ZOH 100 Hz",
         lambda: run_chunk(StudySpec(runs=n, control_rates=(100.0,), **study), 0)),  # type: ignore[arg-type]
        ("study chunk, ZOH 20 Hz + limits", lambda: run_chunk(StudySpec(  # type: ignore[arg-type]
            runs=n, control_rates=(20.0,), **study,
            limits=__import__("pvtol_sym.core.limits", fromlist=["x"]).ActuatorLimits(thrust_max=30.0, torque_max=1.0)), 0)),
    ]:
        best = cpu = float("inf")
        for _ in range(2):
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            best = min(best, time.perf_counter() - t0)
            cpu = min(cpu, time.process_time() - c0)
        rates[label] = n / cpu
        print(f"{label:<34} {n} runs of 25 s: wall {best:6.2f} s, CPU {cpu:6.2f} s -> {n / cpu:7.1f} runs per "
              f"CPU-second ({n / best:7.1f} runs/s wall; best of 2)")
    ratio = rates["study chunk, continuous"] / rates["batch simulator (no plant)"]
    print(f"study (continuous) / batch throughput per CPU-second: {ratio:.2f}")

    tmp = Path(tempfile.mkdtemp(prefix="bench-studies-"))
    try:
        # 2. Scheduling overhead: 200 chunks of one 0.01 s run on 2 workers (compute ~1 ms each).
        rest = {k: v for k, v in study.items() if k != "chunk_size"}
        spec = StudySpec(runs=200, chunk_size=1, t_final=0.01, **rest)  # type: ignore[arg-type]
        t0 = time.perf_counter()
        run_study(spec, tmp / "tiny-warm", workers=2, progress=False)
        t_total = time.perf_counter() - t0
        t0 = time.perf_counter()
        for c in range(20):
            run_chunk(spec, c)
        t_compute = (time.perf_counter() - t0) / 20
        from distributed import Client, LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None, silence_logs=50) as cl:
            t_start = time.perf_counter()
            run_study(spec, tmp / "tiny", scheduler=cl.scheduler_address, progress=False)
            t_tiny = time.perf_counter() - t_start
            with Client(cl.scheduler_address):
                pass
        print(f"scheduling: 200 one-run chunks on a running 2-worker cluster {t_tiny:.2f} s -> "
              f"{1000 * t_tiny / 200:.2f} ms per chunk wall ({1000 * t_compute:.2f} ms of it compute, incl. Parquet); "
              f"with cluster start/stop {t_total:.2f} s")

        if not args.skip_scaling:
            # 3. 1 vs 2 workers on the same study.
            spec = StudySpec(runs=args.runs, **study)  # type: ignore[arg-type]
            walls = {}
            for k in (1, 2):
                out = tmp / f"w{k}"
                with LocalCluster(n_workers=k, threads_per_worker=1, dashboard_address=None, silence_logs=50) as cl:
                    cpu0 = _children_cpu()
                    t0 = time.perf_counter()
                    run = run_study(spec, out, scheduler=cl.scheduler_address, progress=False)
                    walls[k] = time.perf_counter() - t0
                    cpu = _children_cpu() - cpu0
                print(f"{k} worker(s): {args.runs} runs in {walls[k]:.1f} s wall ({args.runs / walls[k]:.0f} runs/s), "
                      f"{run.computed} chunks; worker CPU {cpu:.1f} s = {cpu / walls[k]:.2f} cores busy on average; "
                      f"{args.runs / cpu:.0f} runs per worker CPU-second; load average {os.getloadavg()[0]:.2f}")
            print(f"speed-up 2 vs 1 workers: {walls[1] / walls[2]:.2f}x")

        if args.big:
            spec = StudySpec(runs=args.big, **study)  # type: ignore[arg-type]
            out = tmp / "big"
            with _PeakMemory() as mem:
                t0 = time.perf_counter()
                run_study(spec, out, workers=2, progress=True)
                wall = time.perf_counter() - t0
            size = sum(f.stat().st_size for f in (out / "chunks").iterdir()) / 2**20
            print(f"big study: {args.big} runs on 2 workers in {wall:.0f} s ({args.big / wall:.0f} runs/s); peak RSS "
                  f"memory {mem.peak:.0f} MB (client + workers), client alone {mem.peak_client:.0f} MB; "
                  f"{size:.1f} MB of Parquet; 10^6 runs would take ~{1e6 / (args.big / wall) / 60:.1f} min")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
