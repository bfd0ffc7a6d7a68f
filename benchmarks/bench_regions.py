"""Timing of the region computations: each solve and each exact check should take under a second.

Run from the repository root: ``python benchmarks/bench_regions.py [--repeat N] [--samples N]``.
Prints one line per step (best of N repeats, wall-clock) and the target verdict; nothing is asserted, the
numbers are recorded in docs/performance.md.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

from pvtol_sym.core.params import Params
from pvtol_sym.regions import analysis, certificates, linear, sdp, sos
from pvtol_sym.regions.ball import ball_verdict


def _best(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--samples", type=int, default=100000, help="Monte Carlo samples for the volume ratios")
    args = ap.parse_args()
    p = Params()
    a = linear.closed_loop(p)
    c, _ = linear.thrust_constraint(p)
    rows: list[tuple[str, float, str]] = []

    t, _ = _best(lambda: linear.derive_thrust_constraint.__wrapped__(p, 0.0), args.repeat)
    rows.append(("constraint derivation (SymPy)", t, ""))
    t, lim = _best(lambda: linear.exact_limit.__wrapped__(p, 0.0), args.repeat)
    width = lim.radius_upper - lim.radius_lower
    rows.append(("exact limit (rigorous bracket)", t, f"r* = {lim.radius:.9f}, width {width:.1e}"))

    for obj in ("ball", "volume", "direction"):
        t, (pm, used) = _best(lambda o=obj: sdp.sdp_quadratic(p, o, direction=(0, 1, 0, 0)), args.repeat)
        rows.append((f"solve quadratic SDP '{obj}'", t, used))
        tb, cert = _best(lambda pm=pm, o=obj: certificates.build_quadratic(p, pm, 0.0, f"sdp-{o}"), args.repeat)
        rows.append((f"  round to rationals ({obj})", tb, ""))
        tv, res = _best(lambda cert=cert: certificates.verify(cert), args.repeat)
        radius = certificates.certified_radius(cert)
        rows.append((f"  exact check ({obj})", tv, f"verified={res.verified}, r = {radius:.6f}"))

    for deg in (4, 6):
        t, sol = _best(lambda d=deg: sos.solve_sos_ball(a, c, d), args.repeat)
        rows.append((f"solve SOS degree {deg}", t, f"{sol.solver}, Gram {len(sol.basis)}x{len(sol.basis)}"))
        tb, cert = _best(lambda sol=sol: certificates.build_sos(p, sol, 0.0), args.repeat)
        rows.append((f"  round + exact projection (deg {deg})", tb, ""))
        tv, res = _best(lambda cert=cert: certificates.verify(cert), args.repeat)
        ratio = certificates.certified_radius(cert) / lim.radius
        rows.append((f"  exact check (deg {deg})", tv, f"verified={res.verified}, r = {ratio:.6f} r*"))

    box = analysis.volume_box(p, 0.0, lim.radius) / linear.thrust_constraint(p)[1]
    for deg in (4, 6):
        t, sol = _best(lambda d=deg: sos.solve_sos_volume(a, c, box, d), args.repeat)
        rows.append((f"solve SOS volume degree {deg} (2 SDPs)", t, sol.solver))
        cert = certificates.build_sos(p, sol, 0.0)
        tv, res = _best(lambda cert=cert: certificates.verify(cert), args.repeat)
        ratio = certificates.certified_radius(cert) / lim.radius
        rows.append((f"  exact check (volume, deg {deg})", tv, f"verified={res.verified}, r = {ratio:.6f} r*"))

    t, rep = _best(lambda: analysis.analyse(p, volume_samples=0), 1)
    rows.append(("analyse (all certificates, no volume)", t, ""))
    t, _ = _best(lambda: analysis.volume_ratios(rep, args.samples), 1)
    rows.append((f"volume ratios, {args.samples} samples", t, ""))
    t, _ = _best(lambda: [ball_verdict(p, r, replay=True) for r in (p.g, 2 * p.g)], 1)
    rows.append(("paper verdicts (76), (82) + nonlinear replay", t, ""))

    col = max(len(r[0]) for r in rows)
    for name, secs, note in rows:
        print(f"{name:<{col}}  {secs * 1e3:9.1f} ms  {note}")
    print()
    for r in rep.results:
        vol = f"{r.volume_ratio:.4f} +- {r.volume_ratio_se:.4f}" if r.volume_ratio is not None else "-"
        ratio = r.ball_radius / rep.limit.radius
        print(f"{r.name:<10} ball {ratio:.6f} r*   volume ratio (in box) {vol}   verified={r.verified}")
    print(f"union of the certified sets: volume ratio (in box) {rep.union_volume_ratio:.4f}")
    slow = [n for n, s, _ in rows if (n.startswith("solve") or "exact check" in n) and s >= 1.0]
    print("target (each solve and each exact check < 1 s):", "met" if not slow else f"MISSED by {slow}")


if __name__ == "__main__":
    main()
