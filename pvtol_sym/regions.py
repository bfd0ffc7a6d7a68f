"""Certified regions of attraction of the altitude subsystem: quadratic SDPs, SOS, and the comparison.

Quadratic sets ``{e : e^T P e <= level}`` (item 2 of issue 5):

* ``paper``: ``P`` from the Lyapunov equation (39), ``A^T P + P A = -Q`` (default ``Q = I``), with the
  largest level inside the thrust half-space, ``level = b^2 / (c^T P^-1 c)``;
* SDPs in ``X = level P^-1`` (the ellipsoid ``{e^T X^-1 e <= 1}``), all subject to invariance
  ``A X + X A^T + 2 beta X <= -eta X`` and containment ``c^T X c <= b^2``:
  ``ball`` maximises ``t`` with ``X >= t I`` (radius ``sqrt(t)``), ``volume`` maximises ``log det X``,
  ``direction`` maximises ``s`` with ``s d`` in the ellipsoid (``[[1, s d^T], [s d, X]] >= 0``).

The SDPs run in the normalised error ``e / b`` (numbers of order one) with Clarabel, SCS as the fallback;
``eta`` (1e-6) and ``Q >= eps I`` leave room for the rounding that :mod:`pvtol_sym.certificates` then checks
exactly. Non-quadratic sets come from :mod:`pvtol_sym.sos`. :func:`analyse` runs everything and reports each
certified set's ball radius and volume as ratios to the exact limit of :mod:`pvtol_sym.altitude`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cvxpy as cp
import numpy as np
import numpy.typing as npt
import scipy.linalg as sla

from pvtol_sym import altitude, certificates
from pvtol_sym.errors import InputError
from pvtol_sym.params import Params

__all__ = [
    "OBJECTIVES",
    "SOS_MARGINS",
    "Certified",
    "RegionReport",
    "analyse",
    "batch_reaches",
    "lyapunov_p",
    "members",
    "physical_table",
    "sampled_check",
    "sdp_quadratic",
    "values",
    "volume_box",
    "volume_ratios",
    "write_stage",
]

Array = npt.NDArray[np.float64]
OBJECTIVES = ("ball", "volume", "direction")
#: Gram-matrix margins tried in turn for the SOS programmes until the exact check passes.
SOS_MARGINS = (1e-7, 1e-6, 1e-5, 1e-4)
#: Invariance margin of the SDPs (relative, normalised coordinates): room for the exact check after rounding.
ETA = 1e-6


def lyapunov_p(p: Params, q: npt.ArrayLike | None = None) -> Array:
    """``P`` with ``A_cl^T P + P A_cl = -Q`` (eq 39; default ``Q = I``)."""
    a = altitude.closed_loop(p)
    qm = np.eye(4) if q is None else np.asarray(q, dtype=float)
    if qm.shape != (4, 4) or not np.allclose(qm, qm.T) or np.min(np.linalg.eigvalsh(qm)) <= 0:
        raise InputError("Q must be a symmetric positive definite 4x4 matrix")
    pm = sla.solve_continuous_lyapunov(a.T, -qm)
    return 0.5 * (pm + pm.T)


def _check_decay(p: Params, decay: float) -> float:
    d = float(decay)
    slowest = -float(np.max(np.linalg.eigvals(altitude.closed_loop(p)).real))
    if not math.isfinite(d) or d < 0:
        raise InputError(f"decay rate must be >= 0, got {decay!r}")
    if d >= slowest:
        raise InputError(
            f"decay rate {d:g} is infeasible: the slowest closed-loop pole has real part {-slowest:.6g} 1/s"
        )
    return d


def sdp_quadratic(
    p: Params,
    objective: str = "ball",
    u_min: float = 0.0,
    direction: Sequence[float] | None = None,
    decay: float = 0.0,
    solver: str | None = None,
) -> tuple[Array, str]:
    """Solve one quadratic SDP; returns ``(P, solver)`` with ``P = X^-1`` in ``e`` coordinates (level 1).

    Raises
    ------
    InputError
        Unknown objective, bad direction, infeasible decay rate, or a solver that does not reach optimality.
    """
    if objective not in OBJECTIVES:
        raise InputError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    beta = _check_decay(p, decay)
    a = altitude.closed_loop(p)
    c, b = altitude.thrust_constraint(p, u_min)
    x = cp.Variable((4, 4), symmetric=True)
    cons = [
        a @ x + x @ a.T + (2 * beta + ETA) * x << 0,
        c @ x @ c <= 1.0 - 1e-7,
        x >> 1e-9 * np.eye(4),
    ]
    if objective == "ball":
        t = cp.Variable()
        cons.append(x >> t * np.eye(4))
        goal: Any = cp.Maximize(t)
    elif objective == "volume":
        goal = cp.Maximize(cp.log_det(x))
    else:
        if direction is None:
            raise InputError("objective 'direction' needs --direction a,b,c,d")
        dvec = np.asarray(direction, dtype=float)
        if dvec.shape != (4,) or not np.all(np.isfinite(dvec)) or not np.any(dvec):
            raise InputError("direction must be 4 finite numbers, not all zero")
        dvec = dvec / np.linalg.norm(dvec)
        s = cp.Variable()
        cons.append(cp.bmat([[np.ones((1, 1)), s * dvec[None, :]], [s * dvec[:, None], x]]) >> 0)
        goal = cp.Maximize(s)
    prob = cp.Problem(goal, cons)
    from pvtol_sym.sos import _solve

    used, _ = _solve(prob, solver)
    if x.value is None:
        raise InputError(f"quadratic SDP ({objective}) returned no solution")
    xv = 0.5 * (np.asarray(x.value) + np.asarray(x.value).T) * b * b
    if np.min(np.linalg.eigvalsh(xv)) <= 0:
        raise InputError(f"quadratic SDP ({objective}) returned a singular ellipsoid; no certificate")
    return np.linalg.inv(xv), used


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
    limit: altitude.ExactLimit
    results: list[Certified] = field(default_factory=list)
    verdicts: dict[str, dict[str, object]] = field(default_factory=dict)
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
        radii = altitude.paper_claim_radii(self.params)
        quad = self.best_quadratic()
        best = self.best()
        return {
            "quadratic": self._entry(quad) if quad else None,
            "best": self._entry(best) if best else None,
            "results": [self._entry(r) for r in self.results],
            "exact_limit_radius": self.limit.radius,
            "exact_limit": self.limit.as_dict(),
            "paper_claim_radius": radii["eq76"],
            "paper_claim_radius_eq82": radii["eq82"],
            "paper_verdicts": self.verdicts,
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
            word = {True: "holds", False: "FAILS", None: "undecided (radius within the bracket of r*)"}[v["inside"]]  # type: ignore[index]
            extra = ""
            if v["inside"] is False:
                ce = v["counterexample"]
                assert isinstance(ce, dict)
                extra = f"; counterexample |e0| = {ce['norm']:.4f} reaches u = u_min at t = {ce['t_violation']:.4f} s"
            lines.append(f"paper {name}: ball radius {v['radius']:.4g} = {v['ratio']:.4f} r*: {word}{extra}")
        lines.append("physical meaning (hover set-point, theta(0) = 0, other errors zero): exact limit | certified")
        for row in physical_table(self):
            lim, cer = row["exact_limit"], row["certified"]
            lim_s = "unbounded" if lim is None else f"{lim:.4g}"
            cer_s = "unbounded" if cer is None else f"{cer:.4g}"
            lines.append(f"  {row['quantity']:<48} {lim_s:>10} | {cer_s:>10} {row['unit']}")
        lines.extend(f"error: {e}" for e in self.errors)
        return lines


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
    verdicts: bool = True,
    lyapunov_q: npt.ArrayLike | None = None,
) -> RegionReport:
    """Compute the exact limit, the certificates (each exactly checked), volume ratios and paper verdicts.

    ``objective=None`` runs the paper's construction and the ``ball`` and ``volume`` SDPs (plus
    ``direction`` if a direction is given); otherwise the paper's construction, the ``ball`` SDP (needed for
    the ``quadratic`` entry) and the requested objective. ``lyapunov_q`` is the ``Q`` of eq (39) for the
    paper's construction (default the identity).
    """
    try:
        u_min = altitude._check_u_min(p, u_min)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    _check_decay(p, decay)
    rep = RegionReport(p, u_min, altitude.exact_limit(p, u_min))
    if volume_samples < 0:
        raise InputError(f"samples must be >= 0, got {volume_samples}")
    rep.results.append(_quadratic(p, "paper", lyapunov_p(p, lyapunov_q), u_min, 0.0, "lyapunov"))
    objs = ["ball", "volume"] if objective is None else ["ball", objective]
    if objective is None and direction is not None:
        objs.append("direction")
    for obj in dict.fromkeys(objs):
        pm, used = sdp_quadratic(p, obj, u_min, direction, decay)
        label = obj if decay == 0 else f"{obj}-decay"
        rep.results.append(_quadratic(p, label, pm, u_min, decay, used))
    from pvtol_sym import sos

    a = altitude.closed_loop(p)
    c, _ = altitude.thrust_constraint(p, u_min)
    box = volume_box(p, u_min, rep.limit.radius) if sos_volume_degrees or volume_samples > 0 else None
    jobs = [(f"sos-{d}", f"sos-degree-{d}", d, False) for d in sos_degrees]
    jobs += [(f"sos-{d}-vol", f"sos-volume-degree-{d}", d, True) for d in sos_volume_degrees]
    _, b = altitude.thrust_constraint(p, u_min)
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
            except InputError as exc:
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
    if verdicts:
        for key, radius in altitude.paper_claim_radii(p).items():
            rep.verdicts[key] = altitude.paper_region_verdict(p, radius, u_min, replay=True)
    return rep


# --- physical meaning ----------------------------------------------------------------------------------

#: (quantity, error direction, unit, conversion from the error coordinate s to the physical value) at a hover
#: set-point with theta(0) = 0 and the x channel at rest; the other errors are zero (u(0) = m g, u'(0) = 0).
_PHYSICAL: tuple[tuple[str, int, float, str], ...] = (
    ("altitude error z(0) - z_d, start above the target", 0, 1.0, "m"),
    ("altitude error z(0) - z_d, start below the target", 0, -1.0, "m"),
    ("climb rate z'(0), upwards", 1, 1.0, "m/s"),
    ("climb rate z'(0), downwards", 1, -1.0, "m/s"),
    ("initial thrust u(0), above m g", 2, 1.0, "N"),
    ("initial thrust u(0), below m g", 2, -1.0, "N"),
    ("initial thrust rate u'(0), increasing", 3, 1.0, "N/s"),
    ("initial thrust rate u'(0), decreasing", 3, -1.0, "N/s"),
)


def _extent(cert: dict[str, Any], d: Array) -> float:
    """``sup {s : s d in S}`` for a certified set S (star-shaped about 0: ellipsoid or sublevel set of a form)."""
    val = float(values(cert, d[None, :])[0])
    if val <= 0:
        return math.inf
    return val ** (-1.0 / (2 if cert["kind"] == "quadratic" else int(cert["degree"])))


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
        lim = altitude.directional_limit(p, d, rep.u_min)
        cert = max((_extent(r.cert, d) for r in rep.results if r.verified), default=0.0)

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


# --- sampled nonlinear runs ----------------------------------------------------------------------------


def batch_reaches(p: Params, e0: npt.ArrayLike, u_min: float = 0.0, t_final: float = 25.0) -> dict[str, Array]:
    """Fly altitude errors ``(N, 4)`` (x channel at rest, the paper's set-point) with the RK4 batch simulator.

    ``reached`` means the run hit the singularity or its sampled ``z'' + g = u cos(theta)/m`` went to
    ``u_min/m`` or below (the constraint of :func:`pvtol_sym.altitude.derive_thrust_constraint`); ``margin``
    is the sampled minimum of ``z'' + g - u_min/m`` and ``sampling_error`` the batch's bound on how far the
    continuous minimum can lie below the samples.
    """
    from pvtol_sym.batch import simulate_batch
    from pvtol_sym.numeric import hover_reference

    e0 = np.atleast_2d(np.asarray(e0, dtype=float))
    x_d, z_d = altitude.PAPER_SET_POINT
    s0 = altitude.hover_initial_state(p, e0, x_d=x_d, z_d=z_d)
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
        ext = np.array([_extent(r.cert, di) for di in d])
        ok = np.isfinite(ext)
        runs = batch_reaches(rep.params, 0.999 * ext[ok, None] * d[ok], rep.u_min)
        out[r.name] = {
            "runs": int(np.count_nonzero(ok)),
            "reached": int(np.count_nonzero(runs["reached"])),
            "min_margin": float(np.min(runs["margin"])),
            "max_sampling_error": float(np.max(runs["sampling_error"])),
        }
    return out


# --- membership tests and volume ratios ----------------------------------------------------------------


def members(cert: dict[str, Any], e: npt.ArrayLike) -> npt.NDArray[np.bool_]:
    """Floating-point membership of points ``(N, 4)`` in a certificate's set (for sampling and plots)."""
    e = np.atleast_2d(np.asarray(e, dtype=float))
    return np.asarray(values(cert, e) <= 1.0, dtype=bool)


def values(cert: dict[str, Any], e: npt.ArrayLike) -> Array:
    """The certificate's function scaled so that the set is ``{value <= 1}``."""
    e = np.atleast_2d(np.asarray(e, dtype=float))
    if cert["kind"] == "quadratic":
        pm = np.array([[float(certificates._frac(x, "P")) for x in row] for row in cert["P"]])
        level = float(certificates._frac(cert["level"], "level"))
        return np.asarray(np.einsum("ni,ij,nj->n", e, pm, e) / level)
    b = float(certificates._frac(cert["constraint"]["b"], "b"))
    y = e / b
    terms = np.array(cert["V"]["terms"], dtype=int)
    coeffs = np.array([float(certificates._frac(x, "V")) for x in cert["V"]["coeffs"]])
    pows = np.stack([y**k for k in range(int(terms.max()) + 1)])  # (degree + 1, N, 4)
    mon = np.ones((terms.shape[0], y.shape[0]))
    for i in range(y.shape[1]):
        mon *= pows[terms[:, i], :, i]
    return np.asarray(coeffs @ mon)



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

    Uniform samples in the box; ``O_inf`` membership by :func:`pvtol_sym.altitude.admissible`; the ratio is
    (samples in the set and in ``O_inf``) / (samples in ``O_inf``) with its binomial standard error.
    """
    widths = volume_box(rep.params, rep.u_min, rep.limit.radius)
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-1.0, 1.0, size=(n, 4)) * widths
    inside, _ = altitude.admissible(rep.params, pts, rep.u_min)
    n_lim = int(np.count_nonzero(inside))
    rep.volume_box = [float(w) for w in widths]
    rep.volume_samples = n
    rep.volume_limit_fraction = n_lim / n
    union = np.zeros(n, dtype=bool)
    for r in rep.results:
        if not r.verified or n_lim == 0:
            continue
        mem = members(r.cert, pts)
        union |= mem
        k = int(np.count_nonzero(mem & inside))
        ratio = k / n_lim
        r.volume_ratio = ratio
        r.volume_ratio_se = math.sqrt(max(ratio * (1 - ratio), 1.0 / n_lim) / n_lim)
    # A union of invariant sets, each inside the half-space, is again a certified safe set.
    if n_lim:
        rep.union_volume_ratio = int(np.count_nonzero(union & inside)) / n_lim


# --- the pvtol-sym all stage ---------------------------------------------------------------------------


def write_stage(p: Params, out: Path) -> str:
    """``Stage("certificates")``: write ``certificates/*.json``, ``certificates/summary.json``, the figures."""
    rep = analyse(p)
    folder = out / "certificates"
    folder.mkdir(parents=True, exist_ok=True)
    for r in rep.results:
        if r.verified:
            # What was checked, for the reader; check-certificate ignores it and re-derives everything.
            certificates.write(folder / f"{r.name}.json", {**r.cert, "checked": r.check.as_dict()})
    from pvtol_sym.outputs import write_json

    summary = rep.as_json()
    summary["sampled_runs"] = {
        "method": "RK4 batch simulator (pvtol_sym.batch), 25 s, dt 0.01 s, starts at 0.999 x the boundary of each "
        "certified set in uniformly random directions, x channel at rest, set-point (-1, 1.5) m",
        "per_set": (checks := sampled_check(rep)),
    }
    write_json(folder / "summary.json", _round_floats(summary))
    from pvtol_sym import region_plots

    figs = region_plots.write_figures(rep, out / "figures")
    best = rep.best()
    quad = rep.best_quadratic()
    n_ok = sum(r.verified for r in rep.results)
    n_runs = sum(int(v["runs"]) for v in checks.values())  # type: ignore[call-overload]
    n_bad = sum(int(v["reached"]) for v in checks.values())  # type: ignore[call-overload]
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
