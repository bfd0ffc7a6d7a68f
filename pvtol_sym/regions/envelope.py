"""Certified flight envelope of the full 8-state flat error under thrust, tilt, torque and rate limits.

Pipeline (constant reference; see ``docs/envelope.md``):

1. an SDP in the shape matrix ``X`` of an ellipsoid ``{e^T X^-1 e <= 1}`` (:func:`sdp_envelope`): invariance
   ``A X + X A^T <= -eta X``, the linear limits by ``c^T X c <= b^2``, the thrust ceiling by an inscribed
   polygon of its disc (linear), the torque and rate by the bounds of
   :mod:`pvtol_sym.regions.envelope_constraints` with budgets fixed on a small grid (each grid point is an
   SDP; the best is kept), objective volume (``log det X``) or ball (``X >= t I``);
2. :func:`build_certificate`: ``P`` rounded to 12-digit rationals, the largest level that passes every
   check, rational witnesses (S-lemma multiplier, bounds), then :func:`envelope_certificate.verify`;
3. :func:`falsify`: per direction, the smallest scale at which the nonlinear closed loop reaches a limit
   (bisection on batch runs) -- an outer estimate; ``ratio = certified extent / that scale``;
4. :func:`validate`: boundary points of each certified set flown in the nonlinear loop with limit monitoring.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import cvxpy as cp
import numpy as np
import numpy.typing as npt

from pvtol_sym.core import exact
from pvtol_sym.core.errors import InputError, SolverError
from pvtol_sym.core.limits import ActuatorLimits
from pvtol_sym.core.params import Params
from pvtol_sym.regions import envelope_certificate as ec

__all__ = [
    "DEFAULT_LIMITS",
    "SLICE_VARIABLES",
    "Envelope",
    "EnvelopeSlice",
    "LimitRun",
    "MonitorResult",
    "boundary_points",
    "build_certificate",
    "certificate_summary",
    "check_limits",
    "compute_envelope",
    "direction_ratios",
    "envelope_slice",
    "falsify",
    "limit_run",
    "monitor",
    "sdp_envelope",
    "support_points",
    "to_physical",
    "validate",
]

Array = npt.NDArray[np.float64]

#: Defaults for the paper's 1.8 kg vehicle (docs/envelope.md): thrust floor 15 % of hover (2.65 N), thrust-to-
#: weight ratio 2 (35.3 N), 30 degrees of tilt, torque 4.0 N m (two rotors on 0.25 m arms, each spanning half
#: the thrust range: 0.25 * (35.3 - 2.65) / 2 = 4.08 N m, rounded down).
DEFAULT_LIMITS: dict[str, float | None] = {
    "thrust_min": 2.65, "thrust_max": 35.3, "tilt_max_deg": 30.0, "torque_max": 4.0, "rate_max_deg": None,
}
ETA = 1e-6
POLYGON = 32
DIGITS = 12


def check_limits(p: Params, lim: ActuatorLimits) -> ActuatorLimits:
    """Reject limits that the hover itself violates (InputError, exit 2)."""
    if lim.thrust_max is not None and lim.thrust_max <= p.hover_thrust:
        raise InputError(f"thrust-max ({lim.thrust_max:g} N) must exceed the hover thrust m g = {p.hover_thrust:.6g} N")
    if lim.thrust_min is not None and lim.thrust_min >= p.hover_thrust:
        raise InputError(
            f"thrust-min ({lim.thrust_min:g} N) must be below the hover thrust m g = {p.hover_thrust:.6g} N"
        )
    return lim


# --- SDP --------------------------------------------------------------------------------------------------------


def _float_problem(p: Params, lim: ActuatorLimits) -> dict[str, Any]:
    prob = ec.exact_problem(p, lim)
    a = np.array([[float(x) for x in row] for row in prob.a])
    lin = [(np.array([float(x) for x in c]), float(b)) for _, c, b in prob.linear]
    g = p.g
    if lim.thrust_max is not None:
        r = lim.thrust_max / p.m * math.cos(math.pi / POLYGON)
        for kk in range(POLYGON):
            phi = 2 * math.pi * (kk + 0.5) / POLYGON
            c = np.zeros(8)
            c[4], c[5] = math.sin(phi), math.cos(phi)
            lin.append((c, r - math.cos(phi) * g))
    return {
        "a": a,
        "k": np.array([[float(x) for x in row] for row in prob.k]),
        "lin": lin,
        "T": None if lim.torque_max is None else lim.torque_max / p.J,
        "w": lim.rate_max,
        "floor_gap": float(prob.linear[0][2]),  # g - u_min/m
    }


def _budgets(fp: dict[str, Any], g: float) -> list[tuple[float, float, float] | None]:
    """Grid of (s5, W, Jb): |e5| <= s5, |v|^2 <= W, |j|^2 <= Jb with the torque/rate bounds met."""
    if fp["T"] is None and fp["w"] is None:
        return [None]
    out: list[tuple[float, float, float] | None] = []
    for rho in (0.3, 0.5, 0.7, 0.9):
        s5 = rho * fp["floor_gap"]
        amin = g - s5
        for sigma in (0.2, 0.35, 0.5, 0.65, 0.8):
            if fp["T"] is None:
                w_b, j_b = math.inf, (fp["w"] * amin) ** 2
            else:
                w_b = (sigma * fp["T"] * amin) ** 2
                j_b = (1 - sigma) * fp["T"] * amin**2
                if fp["w"] is not None:
                    j_b = min(j_b, (fp["w"] * amin) ** 2)
            out.append((s5, w_b, j_b))
            if fp["T"] is None:
                break
    return out


def _solve(prob: cp.Problem) -> None:
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError:
        prob.solve(solver=cp.SCS, eps=1e-9, max_iters=200000)


def sdp_envelope(
    p: Params, lim: ActuatorLimits, objective: str = "volume", min_ball: float | None = None
) -> Array:
    """Best shape matrix ``X`` (level 1) over the torque budget grid; raises SolverError if none is feasible.

    Parameters
    ----------
    p, lim : the vehicle, gains and limits.
    objective : ``"volume"`` (log det X) or ``"ball"`` (the smallest eigenvalue of X).
    min_ball : float, optional
        Require the ball of this radius inside (``X >= min_ball^2 I``).
    """
    fp = _float_problem(p, lim)
    a = fp["a"]
    best: tuple[float, Array] | None = None
    for budget in _budgets(fp, p.g):
        x = cp.Variable((8, 8), symmetric=True)
        cons = [a @ x + x @ a.T + ETA * x << 0, x >> 1e-9 * np.eye(8)]
        cons += [c @ x @ c <= (1 - 1e-7) * b * b for c, b in fp["lin"]]
        if budget is not None:
            s5, w_b, j_b = budget
            cons.append(x[5, 5] <= s5 * s5)
            cons.append(x[6:8, 6:8] << j_b * np.eye(2))
            if math.isfinite(w_b):
                cons.append(fp["k"] @ x @ fp["k"].T << w_b * np.eye(2))
        if min_ball is not None:
            cons.append(x >> min_ball**2 * np.eye(8))
        t = cp.Variable()
        if objective == "volume":
            goal = cp.Maximize(cp.log_det(x))
        else:
            cons.append(x >> t * np.eye(8))
            goal = cp.Maximize(t)
        prob = cp.Problem(goal, cons)
        _solve(prob)
        if prob.status not in ("optimal", "optimal_inaccurate") or x.value is None:
            continue
        xv = 0.5 * (x.value + x.value.T)
        score = float(np.linalg.slogdet(xv)[1]) if objective == "volume" else float(np.min(np.linalg.eigvalsh(xv)))
        if best is None or score > best[0]:
            best = (score, xv)
    if best is None:
        raise SolverError("the envelope SDP is infeasible for every torque budget on the grid")
    return best[1]


# --- certificate ------------------------------------------------------------------------------------------------


def _round_sym(m: Array) -> exact.Matrix:
    n = m.shape[0]
    q = [[exact.round_fraction(float(m[i, j]), DIGITS) for j in range(n)] for i in range(n)]
    for i in range(n):
        for j in range(i):
            q[i][j] = q[j][i]
    return q


def _round_up(x: float) -> Fraction:
    q = exact.round_fraction(x * (1 + 1e-11), DIGITS)
    while float(q) < x:
        q = exact.round_fraction(float(q) * (1 + 1e-11), DIGITS)
    return q


def _float_levels(p: Params, lim: ActuatorLimits, pf: Array) -> dict[str, float]:
    """The largest level each limit allows for the ellipsoid ``e^T P e <= level`` (floating point)."""
    from scipy.optimize import brentq, minimize_scalar

    h = np.linalg.inv(pf)
    h = 0.5 * (h + h.T)
    fp = _float_problem(p, lim)
    g = p.g
    out: dict[str, float] = {}
    prob = ec.exact_problem(p, lim)
    for name, c, b in prob.linear:
        cf = np.array([float(x) for x in c])
        out[name] = float(b) ** 2 / float(cf @ h @ cf)
    if lim.thrust_max is not None:
        r2 = (lim.thrust_max / p.m) ** 2
        dmat = np.zeros((8, 8))
        dmat[4, 4] = dmat[5, 5] = 1.0
        lam_min = float(np.max(np.linalg.eigvals(dmat @ h).real))
        d = np.zeros(8)
        d[5] = 1.0

        def lmax(log_l: float) -> float:
            lam = lam_min * (1 + math.exp(log_l))
            m = lam * pf - dmat
            return (r2 - g * g - g * g * float(d @ np.linalg.solve(m, d))) / lam

        opt = minimize_scalar(lambda s: -lmax(s), bounds=(-12.0, 8.0), method="bounded")
        out["thrust ceiling"] = max(lmax(float(opt.x)), 0.0)
    if fp["T"] is not None or fp["w"] is not None:
        h55 = h[5, 5]
        kv = float(np.max(np.linalg.eigvalsh(fp["k"] @ h @ fp["k"].T)))
        kj = float(np.max(np.linalg.eigvalsh(h[6:8, 6:8])))

        def slack(level: float) -> float:
            amin = g - math.sqrt(level * h55)
            if amin <= 0:
                return -1.0
            s = math.inf
            if fp["T"] is not None:
                s = fp["T"] - math.sqrt(level * kv) / amin - level * kj / amin**2
            if fp["w"] is not None:
                s = min(s, fp["w"] - math.sqrt(level * kj) / amin)
            return s

        hi = g * g / h55 * (1 - 1e-12)
        out["torque/rate"] = hi if slack(hi) > 0 else brentq(slack, 0.0, hi, xtol=1e-14, rtol=1e-13)
    return out


def build_certificate(p: Params, lim: ActuatorLimits, x_shape: npt.ArrayLike, method: str) -> dict[str, Any]:
    """Round ``P = X^-1``, take the largest level every limit allows, add witnesses, and verify exactly.

    Raises
    ------
    SolverError
        If no level passes the exact check after a few shrinking steps.
    """
    xs = np.asarray(x_shape, dtype=float)
    pf = np.linalg.inv(0.5 * (xs + xs.T))
    pf = pf / np.max(np.abs(np.linalg.eigvalsh(pf)))
    pq = _round_sym(pf)
    pf = np.array([[float(v) for v in row] for row in pq])
    levels = _float_levels(p, lim, pf)
    lev = min(levels.values()) * (1 - 1e-8)
    prob = ec.exact_problem(p, lim)
    h = np.linalg.inv(pf)
    fp = _float_problem(p, lim)
    for _ in range(6):
        level = ec._round_down(Fraction(lev))
        wit: dict[str, Fraction | None] = dict.fromkeys(ec.WITNESS_NAMES)
        if lim.thrust_max is not None:
            wit["s_lemma_multiplier"] = _ceiling_multiplier(p, lim, pf, float(level))
        if fp["T"] is not None or fp["w"] is not None:
            lv = float(level)
            wit["accel_lower"] = ec._round_down(Fraction(p.g - math.sqrt(lv * h[5, 5]) * (1 + 1e-9)))
            wit["jerk_bound_sq"] = _round_up(lv * float(np.max(np.linalg.eigvalsh(h[6:8, 6:8]))))
            if fp["T"] is not None:
                wit["snap_bound_sq"] = _round_up(lv * float(np.max(np.linalg.eigvalsh(fp["k"] @ h @ fp["k"].T))))
        r2 = ec._round_down(Fraction(float(level) / float(np.max(np.linalg.eigvalsh(pf))) * (1 - 1e-9)))
        res = ec.check_quadratic(prob, pq, level, wit, r2)
        if res.verified:
            cert = ec.header(p, lim, method)
            fs = exact.format_fraction
            cert["P"] = [[fs(v) for v in row] for row in pq]
            cert["level"] = fs(level)
            cert["witnesses"] = {k: (None if v is None else fs(v)) for k, v in wit.items()}
            cert["ball_radius_squared"] = fs(r2)
            cert["binding"] = {k: v for k, v in sorted(levels.items())}
            return cert
        lev *= 1 - 1e-6
    raise SolverError(f"no level of the {method} ellipsoid passed the exact check: failed {'; '.join(res.failed)}")


def _ceiling_multiplier(p: Params, lim: ActuatorLimits, pf: Array, level: float) -> Fraction:
    """A rational S-lemma multiplier: the ``lambda`` maximising the smallest eigenvalue of the 9x9 matrix."""
    from scipy.optimize import minimize_scalar

    assert lim.thrust_max is not None
    r2 = (lim.thrust_max / p.m) ** 2
    g = p.g

    def mat(lam: float) -> Array:
        m = np.zeros((9, 9))
        m[:8, :8] = lam * pf
        m[4, 4] -= 1
        m[5, 5] -= 1
        m[5, 8] = m[8, 5] = -g
        m[8, 8] = r2 - g * g - lam * level
        return m

    opt = minimize_scalar(lambda s: -float(np.min(np.linalg.eigvalsh(mat(math.exp(s))))), bounds=(-10, 10),
                          method="bounded")
    return exact.round_fraction(math.exp(float(opt.x)), DIGITS)


def _parse_cert(cert: dict[str, Any]) -> tuple[Array, float]:
    pm = np.array([[float(Fraction(x)) for x in row] for row in cert["P"]])
    return pm, float(Fraction(cert["level"]))


def certificate_summary(cert: dict[str, Any]) -> dict[str, float]:
    """Volume (8-ball volume ``pi^4/24`` times ``level^4 / sqrt(det P)``), ball radius, half-widths per state."""
    pm, level = _parse_cert(cert)
    _, logdet = np.linalg.slogdet(pm)
    log_vol = math.log(math.pi**4 / 24) + 4 * math.log(level) - 0.5 * logdet
    h = np.linalg.inv(pm) * level
    return {
        "log10_volume": log_vol / math.log(10),
        "ball_radius": math.sqrt(float(Fraction(cert["ball_radius_squared"]))),
        "half_widths": [math.sqrt(h[i, i]) for i in range(8)],
    }


# --- nonlinear runs -----------------------------------------------------------------------------------------------


def to_physical(p: Params, e: npt.ArrayLike, x_d: float = 0.0, z_d: float = 0.0) -> Array:
    """Physical states ``T^-1(xi_d + e)`` for flat errors ``e`` (N, 8) at a hover set-point."""
    from pvtol_sym.dynamics.numeric import flat_state_inverse, hover_reference

    xi = hover_reference(x_d, z_d)[:8] + np.atleast_2d(np.asarray(e, dtype=float))
    return flat_state_inverse(p, xi)


@dataclass(frozen=True)
class MonitorResult:
    """Peak use of each limit over nonlinear runs (``1`` = the limit is reached), per run."""

    use: dict[str, Array]
    peak: Array

    def reached(self) -> npt.NDArray[np.bool_]:
        return np.asarray(self.peak >= 1.0)


def _use(p: Params, lim: ActuatorLimits, s: Array, tau: Array) -> dict[str, Array]:
    th, dth, u = s[4], s[5], s[6]
    hover = p.hover_thrust
    out: dict[str, Array] = {}
    if lim.thrust_min is not None:
        out["thrust_min"] = (hover - u) / (hover - lim.thrust_min)
    else:
        out["thrust_min"] = (hover - u) / hover
    if lim.thrust_max is not None:
        out["thrust_max"] = (u - hover) / (lim.thrust_max - hover)
    if lim.tilt_max is not None:
        out["tilt_max"] = np.abs(th) / lim.tilt_max
    if lim.torque_max is not None:
        out["torque_max"] = np.abs(tau) / lim.torque_max
    if lim.rate_max is not None:
        out["rate_max"] = np.abs(dth) / lim.rate_max
    return out


def monitor(
    p: Params, lim: ActuatorLimits, s0: npt.ArrayLike, t_final: float = 30.0, dt: float = 0.01,
    reference: Any = None,
) -> MonitorResult:
    """Fly unsaturated nonlinear runs (RK4, the batch simulator's right-hand side) and record limit use.

    While no limit is reached a saturating simulator flies the same run, so this is the exact validation
    of the claim "no limit is reached" up to the RK4 error and the time grid (``dt``).
    """
    from pvtol_sym.dynamics.numeric import hover_reference
    from pvtol_sym.sim.batch import closed_loop_rhs

    s = np.ascontiguousarray(np.atleast_2d(np.asarray(s0, dtype=float)).T)
    hover = hover_reference()

    def ref(t: float) -> Array:
        return hover if reference is None else np.asarray(reference(t), dtype=float)

    n_steps = max(1, round(t_final / dt))
    use: dict[str, Array] | None = None
    with np.errstate(all="ignore"):
        for step in range(n_steps + 1):
            t = step * dt
            r, rh, r2 = ref(t), ref(t + 0.5 * dt), ref(t + dt)
            k1, _vz = closed_loop_rhs(p, s, r)
            now = _use(p, lim, s, p.J * k1[5])
            if use is None:
                use = {k: np.nan_to_num(v, nan=np.inf) for k, v in now.items()}
            else:
                for k, v in now.items():
                    np.maximum(use[k], np.nan_to_num(v, nan=np.inf), out=use[k])
            k2, _ = closed_loop_rhs(p, s + 0.5 * dt * k1, rh)
            k3, _ = closed_loop_rhs(p, s + 0.5 * dt * k2, rh)
            k4, _ = closed_loop_rhs(p, s + dt * k3, r2)
            s = s + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert use is not None
    peak = np.max(np.stack(list(use.values())), axis=0)
    return MonitorResult(use, peak)


def boundary_points(cert: dict[str, Any], n: int, rng: np.random.Generator, scale: float = 1.0) -> Array:
    """``n`` random points on the boundary of a certified ellipsoid (times ``scale``), flat errors (n, 8)."""
    pm, level = _parse_cert(cert)
    lchol = np.linalg.cholesky(np.linalg.inv(pm) * level)
    w = rng.standard_normal((n, 8))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    return np.asarray(scale * w @ lchol.T)


def support_points(p: Params, lim: ActuatorLimits, cert: dict[str, Any]) -> Array:
    """Boundary points that maximise each linear limit's ``c^T e`` (and minimise it), and the axes' ends."""
    pm, level = _parse_cert(cert)
    g = np.linalg.inv(pm) * level
    rows = []
    for _, c, _b in ec.exact_problem(p, lim).linear:
        cf = np.array([float(x) for x in c])
        e = g @ cf / math.sqrt(float(cf @ g @ cf))
        rows += [e, -e]
    for i in range(8):
        e = g[:, i] / math.sqrt(g[i, i])
        rows += [e, -e]
    return np.array(rows)


def validate(
    p: Params, lim: ActuatorLimits, cert: dict[str, Any], n: int = 10_000,
    scales: Sequence[float] = (1.0, 1.02, 1.05, 1.1),
    seed: int = 11, t_final: float = 30.0,
) -> dict[str, Any]:
    """Boundary (and scaled) points of a certified set in the nonlinear loop: how many reach a limit.

    The points are the support points of every linear limit (where the set touches it, both signs), the
    ends of the axes, and random boundary points up to ``n`` in all; each is also flown scaled by ``scales``.
    """
    rng = np.random.default_rng(seed)
    base = np.vstack([support_points(p, lim, cert), boundary_points(cert, n, rng)])[:n]
    out: dict[str, Any] = {"n": n, "t_final": t_final, "scales": {}}
    for sc in scales:
        e = base * sc
        mon = monitor(p, lim, to_physical(p, e), t_final)
        worst = int(np.argmax(mon.peak))
        out["scales"][f"{sc:g}"] = {
            "reached": int(np.count_nonzero(mon.reached())),
            "max_use": float(mon.peak[worst]),
            "worst_error": [float(v) for v in e[worst]],
            "worst_limit": max(mon.use, key=lambda k: float(mon.use[k][worst])),
        }
    return out


def falsify(
    p: Params, lim: ActuatorLimits, directions: Array, start: Array, t_final: float = 20.0, iters: int = 12
) -> Array:
    """Per direction ``d`` (rows), the smallest found scale ``s`` at which the run from ``s d`` reaches a limit.

    Bisection between ``start`` (expected admissible, e.g. the certified extent) and a bracket grown by
    doubling; ``inf`` where no limit is reached up to ``2^12`` times ``start``. An outer estimate: the
    point found reaches a limit in the nonlinear loop.
    """
    lo = np.asarray(start, dtype=float).copy()
    hi = lo * 2.0
    open_ = np.ones(len(lo), dtype=bool)
    for _ in range(12):
        if not np.any(open_):
            break
        idx = np.nonzero(open_)[0]
        mon = monitor(p, lim, to_physical(p, directions[idx] * hi[idx, None]), t_final)
        hit = mon.reached()
        open_[idx[hit]] = False
        lo[idx[~hit]] = hi[idx[~hit]]
        hi[idx[~hit]] *= 2.0
    found = ~open_
    idx = np.nonzero(found)[0]
    for _ in range(iters):
        if idx.size == 0:
            break
        mid = 0.5 * (lo[idx] + hi[idx])
        mon = monitor(p, lim, to_physical(p, directions[idx] * mid[:, None]), t_final)
        hit = mon.reached()
        hi[idx[hit]] = mid[hit]
        lo[idx[~hit]] = mid[~hit]
    return np.where(found, hi, np.inf)


# --- the command's result ---------------------------------------------------------------------------------------


@dataclass
class Envelope:
    """Certificates (volume- and ball-optimal ellipsoids), their checks, falsification ratios, validation."""

    params: Params
    limits: ActuatorLimits
    certificates: dict[str, dict[str, Any]]
    checks: dict[str, ec.EnvelopeCheck]
    ratios: dict[str, Any] = field(default_factory=dict)
    validation: dict[str, Any] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)

    def best_extent(self, directions: Array) -> Array:
        """Certified extent along each direction for the union of the certified ellipsoids (invariant too)."""
        ext = np.zeros(len(directions))
        for cert in self.certificates.values():
            pm, level = _parse_cert(cert)
            ext = np.maximum(ext, np.sqrt(level / np.einsum("ni,ij,nj->n", directions, pm, directions)))
        return ext

    def as_json(self) -> dict[str, Any]:
        p = self.params
        summ = {k: certificate_summary(c) for k, c in self.certificates.items()}
        main = self.certificates["volume"]
        best_key = max(summ, key=lambda k: summ[k]["log10_volume"])
        ball_key = max(summ, key=lambda k: summ[k]["ball_radius"])
        return {
            "vehicle": {"m": p.m, "J": p.J, "g": p.g},
            "gains": {"k_tra": list(p.k_tra), "k_alt": list(p.k_alt)},
            "limits": self.limits.as_json(),
            "certificate": {"kind": "quadratic", "P": main["P"], "level": main["level"],
                            "verified": self.checks["volume"].verified, "method": main["method"],
                            "binding_levels": main["binding"], **summ["volume"]},
            "certificates": {k: {"verified": self.checks[k].verified, "method": c["method"], **summ[k]}
                             for k, c in self.certificates.items()},
            "best": {"set": "union of the certified ellipsoids (a union of invariant admissible sets is one)",
                     "members": sorted(self.certificates), "largest_volume": best_key,
                     "log10_volume": summ[best_key]["log10_volume"], "largest_ball": ball_key,
                     "ball_radius": summ[ball_key]["ball_radius"]},
            "ratios": self.ratios,
            "validation": self.validation,
            "timings_s": self.timings,
        }


def compute_envelope(
    p: Params, lim: ActuatorLimits, *, n_directions: int = 64, n_validate: int = 0, seed: int = 11,
    progress: Any = None,
) -> Envelope:
    """Certificates (volume and ball SDPs), exact checks, falsification ratios and (optional) validation."""
    import time

    check_limits(p, lim)
    certs: dict[str, dict[str, Any]] = {}
    checks: dict[str, ec.EnvelopeCheck] = {}
    timings: dict[str, float] = {}
    for obj in ("volume", "ball"):
        t0 = time.perf_counter()
        xs = sdp_envelope(p, lim, obj)
        cert = build_certificate(p, lim, xs, f"sdp-{obj}")
        timings[f"solve_{obj}"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        checks[obj] = ec.verify(cert)
        timings[f"check_{obj}"] = time.perf_counter() - t0
        certs[obj] = cert
        if progress is not None:
            progress(f"{obj} certificate: {'verified' if checks[obj].verified else 'NOT verified'}")
    env = Envelope(p, lim, certs, checks, timings=timings)
    if n_directions > 0:
        t0 = time.perf_counter()
        env.ratios = direction_ratios(env, n_directions, seed)
        timings["falsify"] = time.perf_counter() - t0
    if n_validate > 0:
        t0 = time.perf_counter()
        env.validation = {k: validate(p, lim, c, n_validate, seed=seed) for k, c in certs.items()}
        timings["validate"] = time.perf_counter() - t0
    return env


def direction_ratios(env: Envelope, n: int, seed: int = 11) -> dict[str, Any]:
    """Certified extent / falsified limit along the 8 axes (both signs) and random directions."""
    rng = np.random.default_rng(seed)
    axes = np.vstack([np.eye(8), -np.eye(8)])
    rand = rng.standard_normal((max(n - 16, 0), 8))
    # random directions scaled like the certified set, so that every state contributes
    hw = np.array(certificate_summary(env.certificates["volume"])["half_widths"])
    rand = rand * hw
    d = np.vstack([axes, rand])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    cert_ext = env.best_extent(d)
    lim_ext = falsify(env.params, env.limits, d, cert_ext)
    ratio = cert_ext / lim_ext
    fin = np.isfinite(lim_ext)
    names = [f"+e{i}" for i in range(8)] + [f"-e{i}" for i in range(8)]
    return {
        "n_directions": len(d),
        "axes": {
            names[i]: {"certified": float(cert_ext[i]), "limit": _jnum(lim_ext[i]),
                       "ratio": float(ratio[i]) if fin[i] else None}
            for i in range(16)
        },
        "ratio_min": float(np.min(ratio[fin])) if np.any(fin) else None,
        "ratio_median": float(np.median(ratio[fin])) if np.any(fin) else None,
        "ratio_max": float(np.max(ratio[fin])) if np.any(fin) else None,
        "unbounded_directions": int(np.count_nonzero(~fin)),
        "meaning": "certified extent (union of certificates) / smallest scale found reaching a limit in the "
                   "nonlinear loop (<= 1 if the certificate is right; the limit is an outer estimate)",
    }


def _jnum(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


# --- slices in physical units (for the figures) ------------------------------------------------------------------

#: Physical state entries a slice can vary: name -> (index in [x, x', z, z', theta, theta', u, u'], unit, scale
#: from the displayed unit to SI).
SLICE_VARIABLES: dict[str, tuple[int, str, float]] = {
    "x": (0, "m", 1.0), "x'": (1, "m/s", 1.0), "z": (2, "m", 1.0), "z'": (3, "m/s", 1.0),
    "theta": (4, "deg", math.pi / 180), "theta'": (5, "deg/s", math.pi / 180),
}


@dataclass(frozen=True)
class EnvelopeSlice:
    """A 2-D slice through the physical initial states (the others at hover at the set-point).

    Attributes
    ----------
    names, units : the two varied entries and their displayed units.
    xs, ys : grid axes in displayed units.
    certified : (len(ys), len(xs)) the smallest ``e^T P e / level`` over the certificates (``<= 1``: certified).
    peak_use : same shape, the nonlinear runs' peak limit use (``>= 1``: a limit is reached).
    """

    names: tuple[str, str]
    units: tuple[str, str]
    xs: Array
    ys: Array
    certified: Array
    peak_use: Array


def envelope_slice(
    env: Envelope, names: tuple[str, str], xs: npt.ArrayLike, ys: npt.ArrayLike, t_final: float = 20.0
) -> EnvelopeSlice:
    """Certified membership and nonlinear limit use on a grid of physical initial states."""
    from pvtol_sym.dynamics.numeric import flat_state, hover_reference, hover_state

    for nm in names:
        if nm not in SLICE_VARIABLES:
            raise InputError(f"slice variable must be one of {', '.join(SLICE_VARIABLES)}, got {nm!r}")
    p = env.params
    xa, ya = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
    gx, gy = np.meshgrid(xa, ya)
    s0 = np.tile(hover_state(p), (gx.size, 1))
    for nm, grid in zip(names, (gx, gy), strict=True):
        idx, _, scale = SLICE_VARIABLES[nm]
        s0[:, idx] += grid.ravel() * scale
    e = flat_state(p, s0) - hover_reference()[:8]
    vals = np.full(gx.size, np.inf)
    for cert in env.certificates.values():
        pm, level = _parse_cert(cert)
        vals = np.minimum(vals, np.einsum("ni,ij,nj->n", e, pm, e) / level)
    mon = monitor(p, env.limits, s0, t_final)
    units = (SLICE_VARIABLES[names[0]][1], SLICE_VARIABLES[names[1]][1])
    return EnvelopeSlice(names, units, xa, ya, vals.reshape(gx.shape), mon.peak.reshape(gx.shape))


@dataclass(frozen=True)
class LimitRun:
    """A run replayed with ``solve_ivp`` (DOP853): time series of each limited quantity and its bound."""

    label: str
    t: Array
    series: dict[str, tuple[Array, float | None, float | None]]  # name -> (values, lower bound, upper bound)
    peak_use: float


def limit_run(p: Params, lim: ActuatorLimits, e0: npt.ArrayLike, label: str, t_final: float = 20.0) -> LimitRun:
    """LimitRun the run from flat error ``e0`` accurately and return thrust, tilt, torque and rate over time."""
    from pvtol_sym.dynamics.numeric import control, hover_reference
    from pvtol_sym.sim.simulate import simulate

    s0 = to_physical(p, e0)[0]
    res = simulate(p, s0, hover_reference(), t_final, dt=0.005)
    tau = control(p, res.states, hover_reference())[:, 1]
    deg = 180 / math.pi
    tilt = None if lim.tilt_max is None else lim.tilt_max * deg
    rate = None if lim.rate_max is None else lim.rate_max * deg
    series = {
        "thrust u [N]": (res.states[:, 6], lim.thrust_min, lim.thrust_max),
        "tilt theta [deg]": (res.states[:, 4] * deg, None if tilt is None else -tilt, tilt),
        "torque tau [N m]": (tau, None if lim.torque_max is None else -lim.torque_max, lim.torque_max),
        "rate theta' [deg/s]": (res.states[:, 5] * deg, None if rate is None else -rate, rate),
    }
    use = _use(p, lim, res.states.T, tau)
    return LimitRun(label, res.t, series, float(max(np.max(v) for v in use.values())))
