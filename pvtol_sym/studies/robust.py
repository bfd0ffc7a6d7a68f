"""What can be certified under mass mismatch: one quadratic Lyapunov function for a whole interval of plant mass.

The model (derived and checked with SymPy in :func:`derive_mismatched_altitude`). The controller uses mass
``m`` (``p.m``), the plant has ``m_p``; inertia exact, continuous control, no saturation, noise or wind.
The law makes the *controller's* estimate of the fourth derivative equal ``v_z``; the true one is
``z'''' = sigma v_z`` with ``sigma = m / m_p``, and the controller's estimates of ``z''`` and ``z'''`` are
``(z'' + g)/sigma - g`` and ``z'''/sigma``. With a constant reference and the true altitude error
``e = [z - z_d, z', z'', z''']``::

    e' = A(sigma) e + b(sigma),   A(sigma) = companion([-sigma k1, -sigma k2, -k3, -k4]),
    b(sigma) = [0, 0, 0, -k3 g (1 - sigma)]

Both are **affine in sigma** (not in ``m_p``): the family over ``sigma in [sigma_lo, sigma_hi]`` is a
polytope with two vertices. Its equilibrium is ``e* = [delta, 0, 0, 0]``,
``delta(sigma) = k3 g (sigma - 1) / (k1 sigma)`` (the altitude offset that a wrong mass leaves: no integral
action). In ``e~ = e - e*``, ``e~' = A(sigma) e~`` and the thrust condition ``c^T e < g`` (``c = -e_3``,
:func:`pvtol_sym.regions.linear.derive_thrust_constraint`, valid for any ``m_p`` since
``u cos(theta) = m_p (z'' + g)``) is unchanged because ``c^T e* = 0``.

Certificate (all checks exact, in rationals, in the normalised error ``y = e / g``): a rational ``P`` with

1. ``P > 0`` and ``A(sigma_v)^T P + P A(sigma_v) < 0`` at both vertices, hence for every sigma in between
   (the Lyapunov inequality is affine in sigma): ``{y~^T P y~ <= 1}`` is invariant for every such plant;
2. ``c^T P^-1 c < 1``: that ellipsoid lies strictly inside the thrust half-space, so ``u`` never reaches 0;
3. *ball*: for both end values of ``delta`` (``|delta|`` is monotone on each side of sigma = 1, and the set of
   centres whose ball fits in an ellipsoid is convex), an S-procedure matrix
   ``[[1 - q^T P q - lam, -r q^T P], [-r P q, lam I - r^2 P]] > 0`` with ``q = -y*``: the ball of radius
   ``r`` (normalised; ``g r`` in ``e``) around zero error is inside the shifted ellipsoid for every sigma;
4. *paper start*: the paper's initial state (hover at the origin with the controller's thrust ``m g``, target
   ``(x_d, z_d)``) has ``y0(sigma) = [-z_d/g, 0, sigma - 1, 0]``; ``y0 - y*`` has two entries, each monotone
   in sigma, so it lies in a box whose four corners must satisfy ``w^T P w < 1`` (the quadratic form is
   convex, its maximum over the box is at a corner).

Everything else in a study (inertia error, sampling, saturation, noise, wind) is statistical: counts with
Clopper-Pearson bounds (:mod:`pvtol_sym.studies.summary`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np
import numpy.typing as npt

from pvtol_sym.core import exact
from pvtol_sym.core.errors import InputError, SolverError
from pvtol_sym.core.params import PAPER_SET_POINT, Params

__all__ = [
    "RobustCertificate",
    "derive_mismatched_altitude",
    "mismatched_matrices",
    "reach",
    "robust_certificate",
]

Array = npt.NDArray[np.float64]
#: Significant digits kept when rounding the SDP's P and multipliers to rationals.
DIGITS = 12
#: Margin of the SDP's strict inequalities (normalised coordinates), room for the rounding.
ETA = 1e-7


@functools.lru_cache(maxsize=1)
def derive_mismatched_altitude() -> tuple[str, ...]:
    """Derive ``z'''' = sigma v_z`` in error coordinates with SymPy; return the checked steps.

    Raises ``RuntimeError`` if an identity fails (a regression, not user input).
    """
    import sympy as sp

    e1, e2, e3, e4, sig, g, k1, k2, k3, k4 = sp.symbols("e1 e2 e3 e4 sigma g k1 k2 k3 k4", real=True)
    m, mp = sp.symbols("m m_p", positive=True)
    steps = []
    # Controller's estimates: z''_hat = u cos(th)/m - g = (m_p/m)(z'' + g) - g, z'''_hat = (m_p/m) z'''.
    zdd_hat = (mp / m) * (e3 + g) - g
    zddd_hat = (mp / m) * e4
    vz = -(k1 * e1 + k2 * e2 + k3 * zdd_hat + k4 * zddd_hat)
    # The law sets (1/m) d^2(u cos th)/dt^2 = v_z; the plant's z'''' is (1/m_p) of the same second derivative.
    z4 = sp.expand((m / mp) * vz)
    steps.append("z'''' = (m/m_p) v_z with v_z = -(k1 e1 + k2 e2 + k3 z''_hat + k4 z'''_hat)")
    z4s = sp.expand(z4.subs(mp, m / sig))
    target = -(sig * k1 * e1 + sig * k2 * e2 + k3 * e3 + k4 * e4) - k3 * g * (1 - sig)
    if sp.expand(z4s - target) != 0:  # pragma: no cover - a derivation regression
        raise RuntimeError("mismatched altitude dynamics do not reduce to the affine form")
    steps.append("checked: with sigma = m/m_p, z'''' = -(sigma k1 e1 + sigma k2 e2 + k3 e3 + k4 e4) - k3 g (1 - sigma)")
    poly = sp.Poly(z4s, sig)
    if poly.degree() != 1:  # pragma: no cover
        raise RuntimeError("mismatched altitude dynamics are not affine in sigma")
    steps.append("checked: affine in sigma (degree 1), so the family over an interval of sigma is a polytope")
    delta = sp.solve(sp.Eq(target.subs({e2: 0, e3: 0, e4: 0}), 0), e1)[0]
    if sp.simplify(delta - k3 * g * (sig - 1) / (k1 * sig)) != 0:  # pragma: no cover
        raise RuntimeError("equilibrium offset mismatch")
    steps.append("equilibrium e* = [k3 g (sigma - 1)/(k1 sigma), 0, 0, 0]; c^T e* = 0 for c = -e_3")
    return tuple(steps)


def mismatched_matrices(p: Params, sigma: float) -> tuple[Array, Array]:
    """``(A(sigma), b(sigma))`` of the altitude error with mass ratio ``sigma = m / m_p`` (floating point)."""
    k1, k2, k3, k4 = p.k_alt
    a = np.diag(np.ones(3), 1)
    a[3] = [-sigma * k1, -sigma * k2, -k3, -k4]
    return a, np.array([0.0, 0.0, 0.0, -k3 * p.g * (1 - sigma)])


def _a_exact(p: Params, sigma: Fraction) -> exact.Matrix:
    k = [exact.frac_from_float(v) for v in p.k_alt]
    a: exact.Matrix = [[Fraction(1 if j == i + 1 else 0) for j in range(4)] for i in range(4)]
    a[3] = [-sigma * k[0], -sigma * k[1], -k[2], -k[3]]
    return a


@dataclass(frozen=True)
class RobustCertificate:
    """An exactly checked statement for every plant mass in ``[mass_lo, mass_hi]``.

    Attributes
    ----------
    mass_lo, mass_hi : float
        Plant mass interval [kg] (exact binary values used).
    ball_radius : float
        Radius in ``e`` [m, m/s, m/s^2, m/s^3] of the ball of initial altitude errors certified (0 if none).
    paper_start : bool
        Whether the paper's start is certified for the whole interval.
    checks : list of (name, passed)
    P : exact matrix (normalised coordinates ``y = e / g``)
    """

    mass_lo: float
    mass_hi: float
    ball_radius: float
    paper_start: bool
    checks: list[tuple[str, bool]] = field(default_factory=list)
    P: exact.Matrix | None = field(default=None, repr=False)

    @property
    def verified(self) -> bool:
        """All exact checks of the stability part passed (the ball/paper parts are in their own flags)."""
        return bool(self.checks) and all(ok for _, ok in self.checks)

    def as_json(self) -> dict[str, Any]:
        return {
            "mass_interval": [self.mass_lo, self.mass_hi],
            "verified": self.verified,
            "ball_radius": self.ball_radius,
            "paper_start": self.paper_start,
            "checks": [{"name": n, "passed": ok} for n, ok in self.checks],
            "kind": "certified (exact rational checks)",
            "P": None if self.P is None else [[exact.format_fraction(x) for x in row] for row in self.P],
        }


def _sigmas(p: Params, mass_lo: float, mass_hi: float) -> tuple[Fraction, Fraction]:
    if not (math.isfinite(mass_lo) and math.isfinite(mass_hi)) or not 0 < mass_lo <= mass_hi:
        raise InputError(f"plant mass interval must satisfy 0 < lo <= hi, got [{mass_lo!r}, {mass_hi!r}]")
    m = exact.frac_from_float(p.m)
    return m / exact.frac_from_float(mass_hi), m / exact.frac_from_float(mass_lo)


def _delta(p: Params, sigma: Fraction) -> Fraction:
    """``delta / g = k3 (sigma - 1) / (k1 sigma)`` (normalised equilibrium offset)."""
    k1, k3 = exact.frac_from_float(p.k_alt[0]), exact.frac_from_float(p.k_alt[2])
    return k3 * (sigma - 1) / (k1 * sigma)


def _start_corners(p: Params, s_lo: Fraction, s_hi: Fraction, z_d: float) -> list[list[Fraction]]:
    g = exact.frac_from_float(p.g)
    e1 = [-exact.frac_from_float(z_d) / g - _delta(p, s) for s in (s_lo, s_hi)]
    e3 = [s_lo - 1, s_hi - 1]
    return [[a, Fraction(0), b, Fraction(0)] for a in (min(e1), max(e1)) for b in (min(e3), max(e3))]


def _solve(p: Params, s_lo: Fraction, s_hi: Fraction, r: float, corners: list[list[Fraction]] | None) -> Any:
    """Float SDP: find P (normalised) meeting the conditions for ball radius ``r``; None if infeasible."""
    import cvxpy as cp

    from pvtol_sym.regions.sos import _solve as solve_prob

    pv = cp.Variable((4, 4), symmetric=True)
    c = np.array([0.0, 0.0, -1.0, 0.0])
    cons = [pv >> ETA * np.eye(4)]
    for s in (s_lo, s_hi):
        a, _ = mismatched_matrices(p, float(s))
        cons.append(a.T @ pv + pv @ a << -ETA * np.eye(4))
    cons.append(cp.bmat([[pv, c[:, None]], [c[None, :], np.array([[1.0 - 1e-6]])]]) >> 0)
    lams = []
    if r > 0:
        for s in (s_lo, s_hi):
            q = np.array([-float(_delta(p, s)), 0.0, 0.0, 0.0])
            lam = cp.Variable(nonneg=True)
            lams.append(lam)
            pq = pv @ q
            cons.append(cp.bmat([
                [cp.reshape(1 - q @ pv @ q - lam, (1, 1), order="C"), cp.reshape(-r * pq, (1, 4), order="C")],
                [cp.reshape(-r * pq, (4, 1), order="C"), lam * np.eye(4) - r * r * pv],
            ]) - ETA * np.eye(5) >> 0)
    for w in corners or []:
        wf = np.array([float(x) for x in w])
        cons.append(wf @ pv @ wf <= 1 - 1e-6)
    prob = cp.Problem(cp.Minimize(cp.trace(pv)), cons)
    try:
        solve_prob(prob, None)
    except SolverError:
        return None
    if pv.value is None or prob.status not in ("optimal", "optimal_inaccurate"):
        return None
    return np.asarray(pv.value), [float(np.asarray(lam.value)) for lam in lams]


def _rat(x: float) -> Fraction:
    return exact.round_fraction(float(x), DIGITS)


def _check(
    p: Params, s_lo: Fraction, s_hi: Fraction, pm: Array, lams: list[float], r: float,
    corners: list[list[Fraction]] | None,
) -> tuple[list[tuple[str, bool]], exact.Matrix, bool, bool]:
    """Round and check exactly; returns (stability checks, P, ball ok, start ok)."""
    pq = [[_rat(0.5 * (pm[i, j] + pm[j, i])) for j in range(4)] for i in range(4)]
    checks = [("P positive definite", exact.is_positive_definite(pq))]
    for name, s in (("sigma_lo", s_lo), ("sigma_hi", s_hi)):
        a = _a_exact(p, s)
        lyap = exact.mat_add(exact.mat_mul(exact.mat_transpose(a), pq), exact.mat_mul(pq, a))
        checks.append((f"A({name})^T P + P A({name}) negative definite",
                       exact.is_positive_definite(exact.mat_scale(Fraction(-1), lyap))))
    c = [Fraction(0), Fraction(0), Fraction(-1), Fraction(0)]
    if checks[0][1]:
        y = exact.solve(pq, c)
        checks.append(("c^T P^-1 c < 1 (ellipsoid strictly inside the thrust half-space)",
                       sum((ci * yi for ci, yi in zip(c, y, strict=True)), Fraction(0)) < 1))
    else:
        checks.append(("c^T P^-1 c < 1 (ellipsoid strictly inside the thrust half-space)", False))
    ball = False
    if r > 0 and len(lams) == 2:
        rq = _rat(r)
        ball = rq > 0
        for s, lam in zip((s_lo, s_hi), lams, strict=True):
            q = [-_delta(p, s), Fraction(0), Fraction(0), Fraction(0)]
            lq = _rat(lam)
            pqv = [sum((pq[i][j] * q[j] for j in range(4)), Fraction(0)) for i in range(4)]
            qpq = sum((q[i] * pqv[i] for i in range(4)), Fraction(0))
            m5: exact.Matrix = [[1 - qpq - lq] + [-rq * x for x in pqv]]
            for i in range(4):
                m5.append([-rq * pqv[i]] + [lq * (i == j) - rq * rq * pq[i][j] for j in range(4)])
            ball = ball and lq >= 0 and exact.is_positive_definite(m5)
    start = False
    if corners is not None:
        start = all(
            sum((w[i] * pq[i][j] * w[j] for i in range(4) for j in range(4)), Fraction(0)) < 1 for w in corners
        )
    return checks, pq, ball, start


def robust_certificate(
    p: Params, mass_lo: float, mass_hi: float, *, z_d: float = PAPER_SET_POINT[1], bisections: int = 10
) -> RobustCertificate:
    """The largest certified ball (bisection on its radius) for plant masses in ``[mass_lo, mass_hi]``, and
    whether the paper's start is certified, each with a P checked exactly.

    Returns a certificate with ``verified`` False when no common quadratic Lyapunov function was found.
    """
    derive_mismatched_altitude()
    s_lo, s_hi = _sigmas(p, mass_lo, mass_hi)
    g = p.g
    base = _solve(p, s_lo, s_hi, 0.0, None)
    if base is None:
        return RobustCertificate(mass_lo, mass_hi, 0.0, False, [("common quadratic Lyapunov function found", False)])
    checks, pq, _, _ = _check(p, s_lo, s_hi, base[0], [], 0.0, None)
    if not all(ok for _, ok in checks):
        return RobustCertificate(mass_lo, mass_hi, 0.0, False, checks, pq)
    # Largest ball: bisection on the normalised radius (the exact limit of the nominal loop is < 1 in y).
    lo, hi, best = 0.0, 1.0, 0.0
    for _ in range(bisections):
        mid = 0.5 * (lo + hi)
        sol = _solve(p, s_lo, s_hi, mid, None)
        ok = False
        if sol is not None:
            ch, _, ball, _ = _check(p, s_lo, s_hi, sol[0], sol[1], mid, None)
            ok = ball and all(o for _, o in ch)
        if ok:
            lo, best = mid, mid
        else:
            hi = mid
    corners = _start_corners(p, s_lo, s_hi, z_d)
    sol = _solve(p, s_lo, s_hi, 0.0, corners)
    start = False
    if sol is not None:
        ch, _, _, start = _check(p, s_lo, s_hi, sol[0], [], 0.0, corners)
        start = start and all(o for _, o in ch)
    return RobustCertificate(mass_lo, mass_hi, g * float(_rat(best)) if best > 0 else 0.0, start, checks, pq)


def reach(p: Params, *, z_d: float = PAPER_SET_POINT[1], bisections: int = 9) -> dict[str, float]:
    """Largest symmetric relative mass error ``R`` (plant mass in ``m [1 - R, 1 + R]``) for which (a) a common
    Lyapunov function exists, (b) the paper's start is certified; found by bisection on R, each endpoint
    checked exactly."""

    def ok(r: float, what: str) -> bool:
        if what == "stable":
            return robust_certificate(p, p.m * (1 - r), p.m * (1 + r), z_d=z_d, bisections=0).verified
        return _start_only(p, r, z_d)

    out = {}
    for what in ("stable", "paper_start"):
        lo, hi = 0.0, 0.99
        for _ in range(bisections):
            mid = 0.5 * (lo + hi)
            if ok(mid, what):
                lo = mid
            else:
                hi = mid
        out[what] = lo
    return out


def _start_only(p: Params, r: float, z_d: float) -> bool:
    s_lo, s_hi = _sigmas(p, p.m * (1 - r), p.m * (1 + r))
    corners = _start_corners(p, s_lo, s_hi, z_d)
    sol = _solve(p, s_lo, s_hi, 0.0, corners)
    if sol is None:
        return False
    ch, _, _, start = _check(p, s_lo, s_hi, sol[0], [], 0.0, corners)
    return start and all(o for _, o in ch)
