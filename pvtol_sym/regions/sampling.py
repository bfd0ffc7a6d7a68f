"""Nonlinear batch runs from the boundaries of certified sets (the sampled check of a certificate)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from pvtol_sym.core import params
from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import numeric
from pvtol_sym.regions.analysis import RegionReport
from pvtol_sym.regions.certificates import extent

Array = npt.NDArray[np.float64]

__all__ = [
    "batch_reaches",
    "sampled_check",
]

# --- sampled nonlinear runs ----------------------------------------------------------------------------


def batch_reaches(p: Params, e0: npt.ArrayLike, u_min: float = 0.0, t_final: float = 25.0) -> dict[str, Array]:
    """Fly altitude errors ``(N, 4)`` (x channel at rest, the paper's set-point) with the RK4 batch simulator.

    ``reached`` means the run hit the singularity or its sampled ``z'' + g = u cos(theta)/m`` went to
    ``u_min/m`` or below (the constraint of :func:`pvtol_sym.regions.linear.derive_thrust_constraint`); ``margin``
    is the sampled minimum of ``z'' + g - u_min/m`` and ``sampling_error`` the batch's bound on how far the
    continuous minimum can lie below the samples.
    """
    from pvtol_sym.dynamics.numeric import hover_reference
    from pvtol_sym.sim.batch import simulate_batch

    e0 = np.atleast_2d(np.asarray(e0, dtype=float))
    x_d, z_d = params.PAPER_SET_POINT
    s0 = numeric.hover_initial_state(p, e0, x_d=x_d, z_d=z_d)
    res = simulate_batch(p, s0, hover_reference(x_d, z_d), t_final, progress=False)
    margin = res.min_vertical_accel - u_min / p.m
    return {
        "reached": np.asarray(res.singular | (margin <= 0), dtype=bool),
        "margin": margin,
        "sampling_error": res.min_vertical_accel_sampling_error,
    }


def sampled_check(rep: RegionReport, n_per_set: int = 200, seed: int = 7) -> dict[str, dict[str, object]]:
    """Nonlinear batch runs from the boundaries of the certified sets (scaled by 0.999): none may reach u_min.

    Directions are uniform on the unit sphere; each start is 0.999 x the set's extent in that direction, the
    hardest starts a set contains. Returns per set ``{"runs", "reached", "min_margin", "max_sampling_error"}``.
    """
    rng = np.random.default_rng(seed)
    out: dict[str, dict[str, object]] = {}
    for r in rep.results:
        if not r.verified:
            continue
        d = rng.normal(size=(n_per_set, 4))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        ext = np.array([extent(r.cert, di) for di in d])
        ok = np.isfinite(ext)
        runs = batch_reaches(rep.params, 0.999 * ext[ok, None] * d[ok], rep.u_min)
        out[r.name] = {
            "runs": int(np.count_nonzero(ok)),
            "reached": int(np.count_nonzero(runs["reached"])),
            "min_margin": float(np.min(runs["margin"])),
            "max_sampling_error": float(np.max(runs["sampling_error"])),
        }
    return out
