"""Certified regions of attraction of the altitude subsystem: quadratic SDPs, SOS, and the comparison.

Quadratic sets ``{e : e^T P e <= level}`` (item 2 of issue 5):

* ``paper``: ``P`` from the Lyapunov equation (39), ``A^T P + P A = -Q`` (default ``Q = I``), with the
  largest level inside the thrust half-space, ``level = b^2 / (c^T P^-1 c)``;
* SDPs in ``X = level P^-1`` (the ellipsoid ``{e^T X^-1 e <= 1}``), all subject to invariance
  ``A X + X A^T + 2 beta X <= -eta X`` and containment ``c^T X c <= b^2``:
  ``ball`` maximises ``t`` with ``X >= t I`` (radius ``sqrt(t)``), ``volume`` maximises ``log det X``,
  ``direction`` maximises ``s`` with ``s d`` in the ellipsoid (``[[1, s d^T], [s d, X]] >= 0``).

The SDPs run in the normalised error ``e / b`` (numbers of order one) with Clarabel, SCS as the fallback;
``eta`` (1e-6) and ``Q >= eps I`` leave room for the rounding that :mod:`pvtol_sym.regions.certificates` then checks
exactly. Non-quadratic sets come from :mod:`pvtol_sym.regions.sos`. :func:`analyse` runs everything and reports each
certified set's ball radius and volume as ratios to the exact limit of :mod:`pvtol_sym.regions.linear`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from pvtol_sym.core.errors import InputError, SolverError
from pvtol_sym.core.params import Params
from pvtol_sym.regions import certificates, linear
from pvtol_sym.regions.ball import BallVerdict
from pvtol_sym.regions.certificates import extent, members
from pvtol_sym.regions.sdp import check_decay, lyapunov_p, sdp_quadratic

__all__ = [
    "MAX_SAMPLES",
    "SOS_MARGINS",
    "Certified",
    "RegionReport",
    "analyse",
    "physical_table",
    "volume_box",
    "volume_ratios",
]

Array = npt.NDArray[np.float64]
#: Most Monte Carlo samples for the volume ratios: the samples and their flags take ~50 bytes each
#: (the per-block work is constant), so this cap keeps a run under ~250 MB and a few minutes.
MAX_SAMPLES = 5_000_000
#: Bytes held per sample for the whole run (the points, 4 floats, plus flags and maxima).
BYTES_PER_SAMPLE = 50
_BLOCK = 65536
_PROGRESS_FROM = 200_000
#: Gram-matrix margins tried in turn for the SOS programmes until the exact check passes.
SOS_MARGINS = (1e-7, 1e-6, 1e-5, 1e-4)


@dataclass
class Certified:
    """A certificate and its exact check, with the sizes relative to the exact limit."""

    name: str
    cert: dict[str, Any]
    check: certificates.CheckResult
    ball_radius: float
    volume: float | None = None
    volume_ratio: float | None = None
    volume_ratio_se: float | None = None
    solver: str = ""

    @property
    def verified(self) -> bool:
        return self.check.verified


@dataclass
class RegionReport:
    """Everything ``pvtol-sym region`` prints and the ``certificates`` stage writes."""

    params: Params
    u_min: float
    limit: linear.ExactLimit
    results: list[Certified] = field(default_factory=list)
    #: Verdicts on the paper's regions, filled by :func:`pvtol_sym.verify.paper_regions.attach_verdicts`.
    verdicts: dict[str, BallVerdict] = field(default_factory=dict)
    #: The radii the paper claims (76), (82), filled with the verdicts.
    claim_radii: dict[str, float] = field(default_factory=dict)
    volume_box: list[float] = field(default_factory=list)
    volume_samples: int = 0
    volume_limit_fraction: float | None = None
    union_volume_ratio: float | None = None
    errors: list[str] = field(default_factory=list)

    def by_name(self, name: str) -> Certified:
        return next(r for r in self.results if r.name == name)

    def best(self) -> Certified | None:
        ok = [r for r in self.results if r.verified]
        return max(ok, key=lambda r: r.ball_radius) if ok else None

    def best_quadratic(self) -> Certified | None:
        ok = [r for r in self.results if r.verified and r.cert["kind"] == "quadratic" and r.name.startswith("ball")]
        return max(ok, key=lambda r: r.ball_radius) if ok else None

    def _entry(self, r: Certified) -> dict[str, object]:
        out: dict[str, object] = {
            "name": r.name,
            "kind": r.cert["kind"],
            "method": r.cert["method"],
            "ball_radius": r.ball_radius,
            "ball_ratio": r.ball_radius / self.limit.radius,
            "verified": r.verified,
            "failed_checks": r.check.failed,
            "solver": r.solver,
        }
        if r.cert["kind"] == "quadratic":
            out["P"] = r.cert["P"]
            out["level"] = r.cert["level"]
            out["volume"] = r.volume
        else:
            out["degree"] = r.cert["degree"]
        if r.volume_ratio is not None:
            out["volume_ratio_in_box"] = r.volume_ratio
            out["volume_ratio_in_box_se"] = r.volume_ratio_se
        return out

    def as_json(self) -> dict[str, object]:
        quad = self.best_quadratic()
        best = self.best()
        return {
            "quadratic": self._entry(quad) if quad else None,
            "best": self._entry(best) if best else None,
            "results": [self._entry(r) for r in self.results],
            "exact_limit_radius": self.limit.radius,
            "exact_limit": self.limit.as_dict(),
            "paper_claim_radius": self.claim_radii.get("eq76"),
            "paper_claim_radius_eq82": self.claim_radii.get("eq82"),
            "paper_verdicts": {k: v.as_json() for k, v in self.verdicts.items()},
            "volume_estimate": {
                "method": "Monte Carlo, uniform samples in the box |e_i| <= half_widths[i]; ratio = "
                "(samples in the certified set) / (samples in O_inf); O_inf membership on a time grid",
                "half_widths": self.volume_box,
                "samples": self.volume_samples,
                "o_inf_fraction_of_box": self.volume_limit_fraction,
                "union_of_certified_sets_ratio": self.union_volume_ratio,
            },
            "physical": physical_table(self),
            "u_min": self.u_min,
            "errors": self.errors,
        }

    def summary_lines(self) -> list[str]:
        lines = [
            f"exact limit (largest ball in O_inf): r* = {self.limit.radius:.6f} "
            f"(bracket width {self.limit.radius_upper - self.limit.radius_lower:.1e}), peak gain "
            f"{self.limit.peak.gain:.6f} at t = {self.limit.peak.t:.4f} s",
        ]
        for r in self.results:
            status = "certified" if r.verified else "NOT verified (" + "; ".join(r.check.failed) + ")"
            vol = f", volume ratio {r.volume_ratio:.3f}" if r.volume_ratio is not None else ""
            ratio = r.ball_radius / self.limit.radius
            lines.append(f"{r.name:<14} ball radius {r.ball_radius:.6f} = {ratio:.6f} r*{vol}: {status}")
        if self.union_volume_ratio is not None:
            lines.append(f"union of the certified sets: volume ratio {self.union_volume_ratio:.3f} (in the box)")
        for name, v in self.verdicts.items():
            word = {True: "holds", False: "FAILS", None: "undecided (radius within the bracket of r*)"}[v.inside]
            extra = ""
            if v.counterexample is not None:
                ce = v.counterexample
                extra = (f"; counterexample |e0| = {ce.norm:.4f} reaches u = u_min at t = {ce.t_violation:.4f} s"
                         if ce.t_violation is not None else
                         f"; but the best start found with u(0) > 0 (|e0| = {ce.norm:.4f}) peaks at "
                         f"{ce.peak_output / ce.b:.4f} of the limit: it never reaches u = u_min")
            lines.append(f"paper {name}: ball radius {v.radius:.4g} = {v.ratio:.4f} r*: {word}{extra}")
        lines.append("one initial condition at a time (hover set-point, theta(0) = 0, the other errors zero), as the "
                     "physical value at the edge of the safe range: exact limit | certified")
        for row in physical_table(self):
            lim, cer = row["exact_limit"], row["certified"]
            lim_s = "unbounded" if lim is None else f"{lim:.4g}"
            cer_s = "unbounded" if cer is None else f"{cer:.4g}"
            lines.append(f"  {row['quantity']:<48} {lim_s:>10} | {cer_s:>10} {row['unit']}")
        lines.extend(f"error: {e}" for e in self.errors)
        return lines


def _limit(p: Params, u_min: float) -> linear.ExactLimit:
    try:
        return linear.exact_limit(p, u_min)
    except ValueError as exc:  # pragma: no cover - Params admits only Hurwitz gains
        raise InputError(str(exc)) from None


def _quadratic(p: Params, name: str, pm: Array, u_min: float, decay: float, solver: str) -> Certified:
    method = "lyapunov-eq39" if name == "paper" else f"sdp-{name}"
    cert = certificates.build_quadratic(p, pm, u_min, method=method, decay=decay)
    check = certificates.verify(cert)
    radius = certificates.quadratic_ball_radius(cert)
    return Certified(name, cert, check, radius, cert["summary"]["volume"], solver=solver)


def analyse(
    p: Params,
    u_min: float = 0.0,
    objective: str | None = None,
    direction: Sequence[float] | None = None,
    decay: float = 0.0,
    sos_degrees: Sequence[int] = (4, 6),
    sos_volume_degrees: Sequence[int] = (4, 6),
    volume_samples: int = 20000,
    seed: int = 5,
    lyapunov_q: npt.ArrayLike | None = None,
) -> RegionReport:
    """Compute the exact limit, the certificates (each exactly checked) and the volume ratios.

    The paper's regions are decided separately, by :func:`pvtol_sym.verify.paper_regions.attach_verdicts`.

    ``objective=None`` runs the paper's construction and the ``ball`` and ``volume`` SDPs (plus
    ``direction`` if a direction is given); otherwise the paper's construction, the ``ball`` SDP (needed for
    the ``quadratic`` entry) and the requested objective. ``lyapunov_q`` is the ``Q`` of eq (39) for the
    paper's construction (default the identity).

    Parameters
    ----------
    p : Params
        Vehicle and gains (only ``g`` and the altitude gains ``k_alt`` matter).
    u_min : float
        Thrust floor [N]: the sets keep ``u > u_min`` (0: away from the singularity); below ``m g``.
    objective : {None, "ball", "volume", "direction"}
        Quadratic SDP objective; None runs ``ball`` and ``volume``.
    direction : 4 floats, optional
        Error direction for the ``direction`` objective.
    decay : float
        Required exponential decay rate of the quadratic certificates [1/s] (0: invariance only).
    sos_degrees, sos_volume_degrees : sequences of int
        Degrees of the SOS certificates that maximise the ball, and the volume in the sampling box; empty
        to skip (they take most of the time, degree 6 the most).
    volume_samples : int
        Monte Carlo samples for the volume ratios (0 skips them).
    seed : int
        Seed of the Monte Carlo samples.
    lyapunov_q : (4, 4) array, optional
        ``Q`` of eq (39) for the paper's construction; default the identity.

    Returns
    -------
    RegionReport
        ``limit`` (the :class:`~pvtol_sym.regions.linear.ExactLimit`), ``results`` (one
        :class:`Certified` per set: its certificate, the exact check, its ball radius), ``best()``, and
        ``as_json()`` / ``summary_lines()`` as printed by ``pvtol-sym region``. A solver failure on one set
        is recorded in ``errors`` rather than raised.

    Raises
    ------
    InputError
        If ``u_min``, ``decay``, ``volume_samples`` or ``objective`` is out of range.

    Examples
    --------
    >>> rep = analyse(Params(), sos_degrees=(), sos_volume_degrees=(), volume_samples=0)
    >>> [(r.name, r.verified) for r in rep.results]
    [('paper', True), ('ball', True), ('volume', True)]
    >>> best = rep.best()
    >>> best.name, round(best.ball_radius, 4), round(best.ball_radius / rep.limit.radius, 3)
    ('ball', 7.8045, 0.904)
    """
    try:
        u_min = linear._check_u_min(p, u_min)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    check_decay(p, decay)
    if volume_samples < 0:
        raise InputError(f"samples must be >= 0, got {volume_samples}")
    if volume_samples > MAX_SAMPLES:
        raise InputError(
            f"samples: {volume_samples} would hold about {volume_samples * BYTES_PER_SAMPLE / 1e9:.2g} GB "
            f"({BYTES_PER_SAMPLE} bytes a sample) and run for a long time; at most {MAX_SAMPLES} "
            f"(standard error of a ratio ~ 1/sqrt(samples))"
        )
    rep = RegionReport(p, u_min, _limit(p, u_min))
    linear.check_grids(p, u_min)  # refuse gains the physical table cannot handle before the solves
    rep.results.append(_quadratic(p, "paper", lyapunov_p(p, lyapunov_q), u_min, 0.0, "lyapunov"))
    objs = ["ball", "volume"] if objective is None else ["ball", objective]
    if objective is None and direction is not None:
        objs.append("direction")
    for obj in dict.fromkeys(objs):
        pm, used = sdp_quadratic(p, obj, u_min, direction, decay)
        label = obj if decay == 0 else f"{obj}-decay"
        rep.results.append(_quadratic(p, label, pm, u_min, decay, used))
    from pvtol_sym.regions import sos

    a = linear.closed_loop(p)
    c, _ = linear.thrust_constraint(p, u_min)
    box = volume_box(p, u_min, rep.limit.radius) if sos_volume_degrees or volume_samples > 0 else None
    jobs = [(f"sos-{d}", f"sos-degree-{d}", d, False) for d in sos_degrees]
    jobs += [(f"sos-{d}-vol", f"sos-volume-degree-{d}", d, True) for d in sos_volume_degrees]
    _, b = linear.thrust_constraint(p, u_min)
    for name, method, deg, vol in jobs:
        found = None
        # The Gram margins must survive the solver's tolerance and the rounding: if the exact check fails,
        # re-solve with a larger margin (a slightly smaller set) rather than give up.
        for eps in SOS_MARGINS:
            try:
                if vol:
                    assert box is not None
                    sol = sos.solve_sos_volume(a, c, box / b, deg, eps=eps)
                else:
                    sol = sos.solve_sos_ball(a, c, deg, eps=eps)
            except SolverError as exc:
                rep.errors.append(f"{name} (margin {eps:g}): {exc}")
                break
            cert = certificates.build_sos(p, sol, u_min, method)
            check = certificates.verify(cert)
            found = Certified(name, cert, check, certificates.certified_radius(cert), solver=sol.solver)
            if found.verified:
                break
        if found is not None:
            rep.results.append(found)
    if volume_samples > 0:
        volume_ratios(rep, volume_samples, seed)
    return rep


# --- physical meaning ----------------------------------------------------------------------------------

#: (quantity, error direction, unit, conversion from the error coordinate s to the physical value) at a hover
#: set-point with theta(0) = 0 and the x channel at rest; the other errors are zero (u(0) = m g, u'(0) = 0).
_PHYSICAL: tuple[tuple[str, int, float, str], ...] = (
    ("z(0) - z_d above the target: largest safe value", 0, 1.0, "m"),
    ("z(0) - z_d below the target: most negative safe value", 0, -1.0, "m"),
    ("climb rate z'(0) upwards: largest safe value", 1, 1.0, "m/s"),
    ("climb rate z'(0) downwards: most negative safe value", 1, -1.0, "m/s"),
    ("thrust u(0) above m g: highest safe thrust", 2, 1.0, "N"),
    ("thrust u(0) below m g: lowest safe thrust", 2, -1.0, "N"),
    ("thrust rate u'(0) increasing: highest safe rate", 3, 1.0, "N/s"),
    ("thrust rate u'(0) decreasing: most negative safe rate", 3, -1.0, "N/s"),
)


def physical_table(rep: RegionReport) -> list[dict[str, object]]:
    """Safe ranges of single initial conditions (the others at hover values): exact limit vs certified.

    ``certified`` is the extent of the union of the verified sets (a union of certified invariant sets is
    itself certified). Errors convert to physical values through ``T^-1``: ``u(0) = m (g + e_3)``,
    ``u'(0) = m e_4`` (``theta = 0``), so thrusts are reported as the absolute ``u(0)``, ``u'(0)`` limits.
    """
    p = rep.params
    rows: list[dict[str, object]] = []
    for label, axis, sign, unit in _PHYSICAL:
        d = np.zeros(4)
        d[axis] = sign
        lim = linear.directional_limit(p, d, rep.u_min)
        cert = max((extent(r.cert, d) for r in rep.results if r.verified), default=0.0)

        def phys(s: float, axis: int = axis, sign: float = sign) -> float:
            if axis == 2:
                return p.m * (p.g + sign * s)
            return (p.m if axis == 3 else 1.0) * sign * s

        rows.append(
            {
                "quantity": label,
                "unit": unit,
                "exact_limit": phys(lim) if math.isfinite(lim) else None,
                "certified": phys(cert) if math.isfinite(cert) else None,
                "certified_fraction": (cert / lim) if math.isfinite(lim) else None,
            }
        )
    return rows



def volume_box(p: Params, u_min: float, limit_radius: float) -> Array:
    """Half-widths of the box in which volumes are compared (``O_inf`` itself is unbounded).

    Fixed by the vehicle and ``u_min`` alone (not by which objectives were run): the per-axis extents
    ``sqrt(X_ii)`` of the largest-volume invariant ellipsoid ``{e^T X^-1 e <= 1}`` of the ``volume`` SDP
    (without decay), but at least ``1.5 r*``. The quadratic certificates without a decay constraint lie in
    this box; SOS sets and ``O_inf`` are clipped to it.
    """
    pv, _ = sdp_quadratic(p, "volume", u_min)
    return np.maximum(np.full(4, 1.5 * limit_radius), np.sqrt(np.diag(np.linalg.inv(pv))))


def volume_ratios(rep: RegionReport, n: int = 20000, seed: int = 5) -> None:
    """Monte Carlo volume of each certified set relative to ``O_inf`` inside :func:`volume_box`.

    Uniform samples in the box; ``O_inf`` membership by :func:`pvtol_sym.regions.linear.admissible`; the ratio is
    (samples in the set and in ``O_inf``) / (samples in ``O_inf``) with its binomial standard error.
    """
    widths = volume_box(rep.params, rep.u_min, rep.limit.radius)
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-1.0, 1.0, size=(n, 4)) * widths
    certs = [r for r in rep.results if r.verified]
    inside = np.zeros(n, dtype=bool)
    union = np.zeros(n, dtype=bool)
    counts = [0] * len(certs)
    # Blocks of samples: the SOS membership test holds ~1.7 kB per sample, so memory stays flat in n.
    from pvtol_sym.core.progress import Progress

    with Progress(math.ceil(n / _BLOCK), "volume samples", enabled=None if n > _PROGRESS_FROM else False) as bar:
        for s0 in range(0, n, _BLOCK):
            blk = pts[s0 : s0 + _BLOCK]
            ins, _ = linear.admissible(rep.params, blk, rep.u_min)
            inside[s0 : s0 + _BLOCK] = ins
            for i, r in enumerate(certs):
                mem = members(r.cert, blk)
                union[s0 : s0 + _BLOCK] |= mem
                counts[i] += int(np.count_nonzero(mem & ins))
            bar.update(note=f"{min(s0 + _BLOCK, n)} of {n}")
    n_lim = int(np.count_nonzero(inside))
    rep.volume_box = [float(w) for w in widths]
    rep.volume_samples = n
    rep.volume_limit_fraction = n_lim / n
    for r, k in zip(certs, counts, strict=True):
        if n_lim == 0:
            continue
        ratio = k / n_lim
        r.volume_ratio = ratio
        r.volume_ratio_se = math.sqrt(max(ratio * (1 - ratio), 1.0 / n_lim) / n_lim)
    # A union of invariant sets, each inside the half-space, is again a certified safe set.
    if n_lim:
        rep.union_volume_ratio = int(np.count_nonzero(union & inside)) / n_lim
