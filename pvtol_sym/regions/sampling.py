"""Nonlinear batch runs from the boundaries of certified sets (the sampled check of a certificate)."""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from pvtol_sym.core import params
from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import numeric
from pvtol_sym.regions import linear
from pvtol_sym.regions.analysis import RegionReport
from pvtol_sym.regions.certificates import extent, values

Array = npt.NDArray[np.float64]

__all__ = [
    "BatchReach",
    "PlaneSlice",
    "SetCheck",
    "batch_reaches",
    "batch_reaches_groups",
    "plane_slice",
    "plane_slices",
    "sampled_check",
]

# --- sampled nonlinear runs ----------------------------------------------------------------------------


@dataclass(frozen=True)
class BatchReach:
    """Per start: whether the run reached ``u_min``, its sampled margin, and the batch's sampling-error bound."""

    reached: npt.NDArray[np.bool_]
    margin: Array
    sampling_error: Array


@dataclass(frozen=True)
class SetCheck:
    """The sampled boundary check of one certified set (none of the runs may reach ``u_min``)."""

    runs: int
    reached: int
    min_margin: float
    max_sampling_error: float


def batch_reaches(p: Params, e0: npt.ArrayLike, u_min: float = 0.0, t_final: float = 25.0) -> BatchReach:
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
    return BatchReach(np.asarray(res.singular | (margin <= 0), dtype=bool), margin,
                      res.min_vertical_accel_sampling_error)


def batch_reaches_groups(p: Params, groups: list[npt.ArrayLike], u_min: float = 0.0,
                         t_final: float = 25.0) -> list[BatchReach]:
    """:func:`batch_reaches` of several sets of starts in one batch, split back per set.

    One RK4 loop over all runs instead of one per set: the step loop's fixed cost is paid once (5x faster for
    the certificates stage), and each run's result is the same as in its own batch (elementwise arithmetic).
    """
    arrays = [np.atleast_2d(np.asarray(g, dtype=float)).reshape(-1, 4) for g in groups]
    if not arrays:
        return []
    every = batch_reaches(p, np.concatenate(arrays), u_min, t_final)
    edges = np.cumsum([0, *(len(a) for a in arrays)])
    return [BatchReach(every.reached[a:b], every.margin[a:b], every.sampling_error[a:b])
            for a, b in itertools.pairwise(edges)]


def sampled_check(rep: RegionReport, n_per_set: int = 200, seed: int = 7) -> dict[str, SetCheck]:
    """Nonlinear batch runs from the boundaries of the certified sets (scaled by 0.999): none may reach u_min.

    Directions are uniform on the unit sphere; each start is 0.999 x the set's extent in that direction, the
    hardest starts a set contains. Returns a :class:`SetCheck` per verified set.
    """
    rng = np.random.default_rng(seed)
    starts: dict[str, Array] = {}
    for r in rep.results:
        if not r.verified:
            continue
        d = rng.normal(size=(n_per_set, 4))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        ext = np.array([extent(r.cert, di) for di in d])
        ok = np.isfinite(ext)
        starts[r.name] = 0.999 * ext[ok, None] * d[ok]
    reaches = batch_reaches_groups(rep.params, list(starts.values()), rep.u_min)
    return {name: SetCheck(len(e0), int(np.count_nonzero(runs.reached)), float(np.min(runs.margin)),
                           float(np.max(runs.sampling_error)))
            for (name, e0), runs in zip(starts.items(), reaches, strict=True)}


@dataclass(frozen=True)
class PlaneSlice:
    """A plane ``e = a u1 + b u2`` through the altitude error space, evaluated for a figure.

    ``grid`` is the 1-D coordinate of both axes; ``inside`` the exact limit's membership on the grid (linear
    prediction, :func:`pvtol_sym.regions.linear.admissible`); ``values`` each verified certificate's function
    on the grid (the set is ``value <= 1``); ``samples`` random plane coordinates flown in the nonlinear loop
    and ``safe`` whether each run kept the thrust above ``u_min``.
    """

    u1: Array
    u2: Array
    grid: Array
    inside: npt.NDArray[np.bool_]
    values: dict[str, Array]
    samples: Array
    safe: npt.NDArray[np.bool_]


def plane_slice(
    rep: RegionReport, u1: Array, u2: Array, half: float, n_grid: int = 161, n_runs: int = 160, seed: int = 11
) -> PlaneSlice:
    """Evaluate the exact limit, the certificates and ``n_runs`` nonlinear runs on a plane of half-width ``half``."""
    return plane_slices(rep, {"slice": (u1, u2, half)}, n_grid, n_runs, seed)["slice"]


def plane_slices(rep: RegionReport, specs: Mapping[str, tuple[Array, Array, float]], n_grid: int = 161,
                 n_runs: int = 160, seed: int = 11) -> dict[str, PlaneSlice]:
    """:func:`plane_slice` for each ``name: (u1, u2, half)``, with the nonlinear runs of all planes in one batch."""
    parts = {}
    for name, (u1, u2, half) in specs.items():
        s = np.linspace(-half, half, n_grid)
        g1, g2 = np.meshgrid(s, s)
        pts = g1.ravel()[:, None] * u1 + g2.ravel()[:, None] * u2
        inside, _ = linear.admissible(rep.params, pts, rep.u_min, dt=0.01)
        vals = {r.name: values(r.cert, pts).reshape(g1.shape) for r in rep.results if r.verified}
        samp = np.random.default_rng(seed).uniform(-half, half, size=(n_runs, 2))
        parts[name] = (PlaneSlice(u1, u2, s, inside.reshape(g1.shape), vals, samp, np.zeros(0, dtype=bool)),
                       samp[:, :1] * u1 + samp[:, 1:] * u2)
    reaches = batch_reaches_groups(rep.params, [starts for _, starts in parts.values()], rep.u_min)
    return {name: replace(sl, safe=np.logical_not(runs.reached))
            for (name, (sl, _)), runs in zip(parts.items(), reaches, strict=True)}
