"""Batch simulator speed and accuracy: N closed-loop runs of 25 s with vectorised RK4 against a plain loop
of ``solve_ivp`` runs (a few measured, then extrapolated).

Usage: ``PYTHONPATH=. python benchmarks/bench_batch.py [--n 10000] [--loop-runs 8] [--dt 0.01]``
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import numeric
from pvtol_sym.sim.batch import simulate_batch
from pvtol_sym.sim.simulate import simulate


def _starts(p: Params, n: int, seed: int = 0) -> np.ndarray:
    """Hovering starts spread over +-3 m around the origin with random velocities, attitude and thrust."""
    rng = np.random.default_rng(seed)
    s = np.tile(numeric.hover_state(p), (n, 1))
    s[:, [0, 2]] += rng.uniform(-3, 3, (n, 2))
    s[:, [1, 3]] += rng.uniform(-1, 1, (n, 2))
    s[:, 4] += rng.uniform(-0.3, 0.3, n)
    s[:, 6] *= rng.uniform(0.7, 1.3, n)
    return s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000, help="runs in the batch (default 10000)")
    ap.add_argument("--loop-runs", type=int, default=8, help="solve_ivp runs to time (default 8)")
    ap.add_argument("--dt", type=float, default=0.01, help="RK4 step [s] (default 0.01)")
    ap.add_argument("--t-final", type=float, default=25.0)
    args = ap.parse_args()
    p = Params()
    ref = numeric.hover_reference(-1.0, 1.5)
    s0 = _starts(p, args.n)
    print(f"machine: {os.cpu_count()} cores; N = {args.n} runs of {args.t_final:g} s, RK4 dt = {args.dt:g} s")

    t0 = time.perf_counter()
    b = simulate_batch(p, s0, ref, args.t_final, args.dt, progress=True)
    t_batch = time.perf_counter() - t0
    rate_batch = args.n / t_batch
    print(f"batch:     {t_batch:8.2f} s  {rate_batch:10.1f} runs/s  ({b.summary()})")

    k = min(args.loop_runs, args.n)
    t0 = time.perf_counter()
    singles = [simulate(p, s0[i], ref, args.t_final, dt=args.dt) for i in range(k)]
    t_loop = time.perf_counter() - t0
    rate_loop = k / t_loop
    print(
        f"solve_ivp: {t_loop:8.2f} s  {rate_loop:10.1f} runs/s  ({k} runs timed; {args.n} would take "
        f"~{args.n / rate_loop:.0f} s)"
    )
    print(f"speed-up:  {rate_batch / rate_loop:.0f}x")
    diff = max(float(np.max(np.abs(b.final_state[i] - r.states[-1]))) for i, r in enumerate(singles))
    dmin = max(abs(float(b.min_thrust[i] - np.min(r.states[:, 6]))) for i, r in enumerate(singles))
    print(f"accuracy:  max |final state batch - solve_ivp| = {diff:.2e}, max |min thrust difference| = {dmin:.2e} N")
    for dt in (0.02, 0.01, 0.005):
        bb = simulate_batch(p, s0[:k], ref, args.t_final, dt, progress=False)
        d = max(float(np.max(np.abs(bb.final_state[i] - r.states[-1]))) for i, r in enumerate(singles))
        print(f"  RK4 dt = {dt:<6g} max |final state - solve_ivp (1e-10)| = {d:.2e}")


if __name__ == "__main__":
    main()
