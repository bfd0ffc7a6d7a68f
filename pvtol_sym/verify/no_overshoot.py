"""An exact proof that the output gain never exceeds its value at t = 0 (Theorem 3's ball is then admissible).

With ``c = -e_3`` (``z'' + g > 0`` written as ``c^T e < g``), the largest admissible ball of initial altitude errors
has radius ``g / sup_t h(t)`` with ``h(t) = ||exp(A^T t) c||`` and ``h(0) = 1``. When ``h`` peaks at ``t = 0`` the
radius is exactly ``g``, which floating point cannot tell from "slightly below g". The proof here is exact:

1. **Start, t in [0, tau]**: ``w(t) = exp(A^T t) c = p_N(t) + r(t)`` with ``p_N`` the Taylor polynomial of degree
   ``N`` (exact rational coefficients) and ``||r(t)|| <= beta t^(N+1)``, ``beta = ||A||_F^(N+1) e^(||A||_F tau)/(N+1)!``
   (a rational upper bound). Then ``h(t) <= 1`` on ``[0, tau]`` follows from
   ``G(t) = ((1 - beta t^(N+1))^2 - ||p_N(t)||^2) / t^2 > 0`` there (``1 - beta t^(N+1) >= 0`` checked too):
   a rational polynomial whose positivity on ``[0, tau]`` is decided exactly: bisection until Descartes' rule of
   signs excludes a root from every piece, with the value checked at every end point (rational arithmetic).
   (A Sturm sequence decides the same, but its rational remainders grow so fast that degree 50 took minutes.)
2. **Tail, t >= tau**: a rational ``P`` with ``P - I > 0`` and ``-(A P + P A^T) > 0`` (exact LDL^T), so
   ``||w(t)||^2 <= w(t)^T P w(t) <= w(tau)^T P w(tau)``, and ``w(tau)^T P w(tau) <= 1`` is checked exactly on the
   enclosure ``p_N(tau) +- beta tau^(N+1)`` (``sqrt(p^T P p) + sqrt(trace P) rho <= 1``).

``P`` comes from a small SDP (cvxpy) and is rounded to rationals; only the exact checks decide. If any fails, the
result says so and the verdict stays undecided.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from pvtol_sym.core import exact
from pvtol_sym.core.params import Params

__all__ = ["NoOvershootProof", "prove_no_overshoot"]


@dataclass(frozen=True)
class NoOvershootProof:
    """Outcome of :func:`prove_no_overshoot` (``verified`` only when every exact check passed)."""

    verified: bool
    tau: float
    degree: int
    detail: str


def _a_exact(p: Params) -> list[list[Fraction]]:
    a = [[Fraction(1 if j == i + 1 else 0) for j in range(4)] for i in range(4)]
    a[3] = [-exact.frac_from_float(k) for k in p.k_alt]
    return a


def _sqrt_up(q: Fraction) -> Fraction:
    """A rational >= sqrt(q) (q >= 0), within 1e-12 relative."""
    s = Fraction(math.isqrt(int(q * 10**24)) + 1, 10**12)
    while s * s < q:
        s += Fraction(1, 10**12)
    return s


def _round_up(q: Fraction, digits: int = 8) -> Fraction:
    """A rational >= q (q > 0) with ``digits`` significant decimal digits."""
    e = math.floor(math.log10(q)) - digits + 1
    scale = Fraction(10) ** e
    return math.ceil(q / scale) * scale


def _exp_up(x: Fraction) -> Fraction:
    """A rational >= e^x for x >= 0 (Taylor sum times the bound 1/(1 - x/(n+1)) of its tail)."""
    n = int(2 * x) + 20
    term, total = Fraction(1), Fraction(1)
    for k in range(1, n + 1):
        term = term * x / k
        total += term
    return total + term * x / (n + 1) / (1 - x / (n + 2))


def _tail_p(a: np.ndarray, w_tau: np.ndarray) -> np.ndarray | None:
    """SDP: P >= (1 + t) I, A P + P A^T <= -t I, minimising w^T P w (float; rounded and checked later)."""
    import cvxpy as cp

    pv = cp.Variable((4, 4), symmetric=True)
    cons = [pv - 1.001 * np.eye(4) >> 0, -(a @ pv + pv @ a.T) - 1e-3 * np.eye(4) >> 0]
    prob = cp.Problem(cp.Minimize(cp.quad_form(w_tau, pv)), cons)
    try:
        prob.solve()
    except cp.error.SolverError:
        return None
    if pv.value is None or prob.status not in ("optimal", "optimal_inaccurate"):
        return None
    return np.asarray(pv.value)


def _taylor_shift(c: list[Fraction], s: Fraction) -> list[Fraction]:
    """Coefficients (lowest degree first) of ``c(x + s)``."""
    c = list(c)
    for i in range(len(c) - 1):
        for j in range(len(c) - 2, i - 1, -1):
            c[j] += s * c[j + 1]
    return c


def _sign_changes(c: list[Fraction]) -> int:
    signs = [v > 0 for v in c if v != 0]
    return sum(1 for u, w in itertools.pairwise(signs) if u != w)


def _no_root_inside(c: list[Fraction], a: Fraction, b: Fraction) -> bool:
    """True if Descartes' rule of signs shows that ``c`` has no root in the open interval ``(a, b)``.

    ``r(y) = c(a + (b - a) y)`` has a root in ``(0, 1)`` exactly when ``(1 + x)^d r(1/(1 + x))`` has one in
    ``(0, inf)``, and the number of positive roots is at most the number of sign changes of the coefficients.
    """
    shifted = _taylor_shift(c, a)
    width, scale = b - a, Fraction(1)
    for k in range(len(shifted)):
        shifted[k] *= scale
        scale *= width
    return _sign_changes(_taylor_shift(shifted[::-1], Fraction(1))) == 0


#: Most subintervals the positivity proof may visit (a polynomial that is positive on [0, tau] with any margin
#: needs few; one with a root there is refuted at a midpoint long before this).
MAX_SUBINTERVALS = 4096


def positive_on(c: list[Fraction], a: Fraction, b: Fraction) -> tuple[bool | None, int]:
    """Decide exactly whether the polynomial ``c`` (rational coefficients, lowest degree first) is > 0 on
    ``[a, b]``: bisect until Descartes' rule of signs excludes a root from each piece, checking the value at
    every end point. Returns ``(True | False | None, pieces visited)``; None when :data:`MAX_SUBINTERVALS` ran out.
    """

    def value(x: Fraction) -> Fraction:
        acc = Fraction(0)
        for v in reversed(c):
            acc = acc * x + v
        return acc

    if value(a) <= 0 or value(b) <= 0:
        return False, 0
    stack, visited = [(a, b)], 0
    while stack:
        lo, hi = stack.pop()
        visited += 1
        if visited > MAX_SUBINTERVALS:
            return None, visited
        if _no_root_inside(c, lo, hi):
            continue
        mid = (lo + hi) / 2
        if value(mid) <= 0:
            return False, visited
        stack += [(mid, hi), (lo, mid)]
    return True, visited


def _poly_mul(p: list[Fraction], q: list[Fraction]) -> list[Fraction]:
    out = [Fraction(0)] * (len(p) + len(q) - 1)
    for i, pi in enumerate(p):
        if pi:
            for j, qj in enumerate(q):
                out[i + j] += pi * qj
    return out


def _poly_sub(p: list[Fraction], q: list[Fraction]) -> list[Fraction]:
    n = max(len(p), len(q))
    return [(p[i] if i < len(p) else 0) - (q[i] if i < len(q) else 0) for i in range(n)]  # type: ignore[misc]


#: Largest Taylor degree tried (G has degree 2n): a vehicle that needs more is reported as not proved, naming this
#: bound. Degree 80 costs well under a second with the Descartes test; the bound keeps the exact rationals small.
MAX_TAYLOR_DEGREE = 60


def prove_no_overshoot(p: Params, taus: tuple[float, ...] = (0.25, 0.5, 1.0, 1.5, 2.0)) -> NoOvershootProof:
    """Try to prove ``sup_{t >= 0} ||exp(A^T t) c|| = ||c|| = 1`` exactly for the altitude gains of ``p``.

    Returns
    -------
    NoOvershootProof
        ``verified`` True only when the start (Taylor + Descartes) and the tail (Lyapunov P) checks passed exactly.
    """
    a = _a_exact(p)
    at = exact.mat_transpose(a)
    c = [Fraction(0), Fraction(0), Fraction(-1), Fraction(0)]
    norm_f = _round_up(_sqrt_up(sum((v * v for row in a for v in row), Fraction(0))), 6)
    a_num = np.array([[float(v) for v in row] for row in a])
    why = "no tau tried"
    for tau_f in taus:
        tau = Fraction(tau_f)
        x = norm_f * tau
        # degree: the remainder bound below 1e-4 of the gap
        n, fact, powx = 0, Fraction(1), Fraction(1)
        ex = _exp_up(x)
        while True:
            n += 1
            fact *= n
            powx *= x
            if n >= 4 and powx * x / (fact * (n + 1)) * ex < Fraction(1, 10**6):
                break
            if n > MAX_TAYLOR_DEGREE:
                break
        if n > MAX_TAYLOR_DEGREE:
            why = f"tau = {tau_f:g}: Taylor degree above MAX_TAYLOR_DEGREE = {MAX_TAYLOR_DEGREE}"
            continue
        beta = _round_up(norm_f ** (n + 1) * ex / math.factorial(n + 1))  # short: cheap exact arithmetic
        rho = beta * tau ** (n + 1)
        # Taylor coefficients (A^T)^k c / k!
        coeffs, v = [], list(c)
        for k in range(n + 1):
            coeffs.append([vi / math.factorial(k) for vi in v])
            v = [sum((at[i][j] * v[j] for j in range(4)), Fraction(0)) for i in range(4)]
        comp = [[coeffs[k][i] for k in range(n + 1)] for i in range(4)]  # lowest degree first
        f = _poly_mul(_poly_sub([Fraction(1)], [Fraction(0)] * (n + 1) + [beta]),
                      _poly_sub([Fraction(1)], [Fraction(0)] * (n + 1) + [beta]))
        for ci in comp:
            f = _poly_sub(f, _poly_mul(ci, ci))
        # F(0) = F'(0) = 0 (h(0) = 1 and h'(0) = 0 because c^T A^T c = 0); divide by t^2
        if f[0] != 0 or f[1] != 0:
            why = f"tau = {tau_f:g}: the output gain's derivative at t = 0 is not 0"
            continue
        positive, pieces = positive_on(f[2:], Fraction(0), tau)
        if positive is None:
            why = (f"tau = {tau_f:g}: the start [0, tau] is not decided within {MAX_SUBINTERVALS} subintervals "
                   f"(G may touch 0 there)")
            continue
        if not positive or 1 - beta * tau ** (n + 1) < 0:
            why = f"tau = {tau_f:g}: the start [0, tau] is not proved (h may exceed 1 there, or degree too low)"
            continue
        w_tau = [sum((coeffs[k][i] * tau**k for k in range(n + 1)), Fraction(0)) for i in range(4)]
        pf = _tail_p(a_num, np.array([float(v) for v in w_tau]))
        if pf is None:
            why = f"tau = {tau_f:g}: the tail SDP found no P"
            continue
        pq = [[Fraction(round(float((pf[i, j] + pf[j, i]) / 2) * 10**8), 10**8) for j in range(4)] for i in range(4)]
        p_minus_i = [[pq[i][j] - (1 if i == j else 0) for j in range(4)] for i in range(4)]
        lyap = exact.mat_add(exact.mat_mul(a, pq), exact.mat_mul(pq, at))
        neg = [[-v for v in row] for row in lyap]
        if not (exact.is_positive_definite(p_minus_i) and exact.is_positive_definite(neg)):
            why = f"tau = {tau_f:g}: the rounded P fails the exact checks"
            continue
        quad = sum((w_tau[i] * pq[i][j] * w_tau[j] for i in range(4) for j in range(4)), Fraction(0))
        trace = sum((pq[i][i] for i in range(4)), Fraction(0))
        lhs = _sqrt_up(quad) + _sqrt_up(trace) * rho
        if lhs > 1:
            why = f"tau = {tau_f:g}: w(tau)^T P w(tau) is not proved <= 1 (bound {float(lhs):.6g})"
            continue
        return NoOvershootProof(
            True, tau_f, n,
            f"exact proof that sup_t ||exp(A^T t) c|| = ||c|| (peak at t = 0): on [0, {tau_f:g}] s a degree-{n} "
            f"Taylor polynomial with remainder <= {float(beta):.3g} t^{n + 1} and Descartes' rule of signs on "
            f"{pieces} subinterval(s) (the rational polynomial G has no root in [0, tau]); for t >= {tau_f:g} s a "
            f"rational P >= I with A P + P A^T < 0 "
            f"(exact LDL^T) and w(tau)^T P w(tau) <= {float(lhs):.6g}^2 <= 1 on the enclosure of w(tau) "
            f"(pvtol_sym.verify.no_overshoot)",
        )
    return NoOvershootProof(False, 0.0, 0, f"no exact proof: {why}")
