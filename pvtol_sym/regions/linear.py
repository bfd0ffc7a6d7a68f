"""The altitude error subsystem, the thrust constraint that keeps it off the singularity, and its exact limit.

With a constant reference (``z_d'' = z_d''' = z_d'''' = 0``) the altitude error
``e = [z - z_d, z' - z_d', z'', z''']`` obeys ``e' = A_cl e`` exactly under the linearising feedback, as long
as ``u != 0``. :func:`derive_thrust_constraint` derives, with SymPy from the flat map (eq 24, corrected), a
half-space ``c^T e <= b`` that keeps ``u >= u_min`` (``c = -e_3``, ``b = g - u_min/m``). It is sufficient, not
necessary: with ``cos(theta)`` small the thrust can be large while ``z'' + g`` is small; it is exact for the
purely vertical motion ``x'' = 0`` (then ``u = m (z'' + g)``).

The *exact limit* is the maximal output admissible set ``O_inf = {e0 : c^T exp(A t) e0 <= b for all t >= 0}``.
Its largest centred ball has radius ``b / sup_t ||c^T exp(A t)||``; :func:`peak_output_gain` brackets that
supremum rigorously (an exactly checked Lyapunov tail bound fixes the horizon, a second-derivative bound covers
the gaps between grid points). ``O_inf`` is convex and closed but unbounded whenever ``A_cl`` has a real
eigenvalue ``l`` whose eigenvector ``v`` has ``c^T v != 0``: along ``-sign(c^T v) v`` the output is
``-|c^T v| exp(l t) |s| <= 0`` for ever, so the whole ray is admissible (the paper's gains have two real poles).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import numpy.typing as npt
import scipy.linalg as sla
import sympy as sp
from scipy.optimize import brentq, minimize_scalar

from pvtol_sym.core import exact
from pvtol_sym.core.errors import InputError, SolverError
from pvtol_sym.core.params import Params, channel_matrix

__all__ = [
    "FLOAT_ALLOWANCE",
    "TAIL_FRACTIONS",
    "ExactLimit",
    "Peak",
    "TailBound",
    "ThrustConstraint",
    "admissible",
    "check_grids",
    "closed_loop",
    "closed_loop_exact",
    "derive_thrust_constraint",
    "directional_limit",
    "exact_limit",
    "first_violation_time",
    "peak_output_gain",
    "tail_bound",
    "thrust_constraint",
    "worst_initial_error",
]

Array = npt.NDArray[np.float64]

#: Relative allowance for floating-point error in the matrix exponentials of the peak search (each value is
#: a product of at most a few dozen 4x4 floating-point matrix exponentials (see ``_orbit``), each accurate to
#: ~1e-15 relative to its norm).
FLOAT_ALLOWANCE = 1e-12


def closed_loop(p: Params) -> Array:
    """``A_alt - B_alt K_2`` for the altitude gains."""
    return channel_matrix(p.k_alt)


def closed_loop_exact(p: Params) -> exact.Matrix:
    """``A_cl`` with every gain converted exactly (``Fraction(float)``, the binary value, no decimal rounding)."""
    a: exact.Matrix = [[Fraction(1 if j == i + 1 else 0) for j in range(4)] for i in range(4)]
    a[3] = [-exact.frac_from_float(k) for k in p.k_alt]
    return a



@dataclass(frozen=True)
class ThrustConstraint:
    """``c^T e <= b`` keeps the thrust ``u >= u_min`` along every trajectory that starts with ``u > 0``.

    Attributes
    ----------
    c, b : the half-space in floating point.
    c_exact, b_exact : the same, exact (``b`` from the exact binary values of ``g``, ``m``, ``u_min``).
    u_min, u_min_exact : the thrust floor.
    steps : the derivation, one line per step (what SymPy checked).
    """

    c: Array
    b: float
    c_exact: tuple[Fraction, ...]
    b_exact: Fraction
    u_min: float
    u_min_exact: Fraction
    steps: tuple[str, ...]


def _check_u_min(p: Params, u_min: float) -> float:
    try:
        v = float(u_min)
    except (TypeError, ValueError):
        raise ValueError(f"u_min must be a number, got {u_min!r}") from None
    if not math.isfinite(v) or v < 0 or v >= p.hover_thrust:
        raise ValueError(f"u_min must lie in [0, m g) = [0, {p.hover_thrust:g}) N, got {u_min!r}")
    return v


@functools.lru_cache(maxsize=32)
def derive_thrust_constraint(p: Params, u_min: float = 0.0) -> ThrustConstraint:
    """Derive the thrust half-space from the flat map with SymPy, exactly in the vehicle's parameters.

    Steps (each one checked symbolically):

    1. eq (24), corrected: ``x'' = -u sin(th)/m``, ``z'' = u cos(th)/m - g``;
    2. hence ``u^2 = m^2 (x''^2 + (z'' + g)^2)``, so ``u >= m |z'' + g|`` on the branch ``u > 0``, and
       ``u - m (z'' + g) = u (1 - cos th) >= 0``;
    3. u is continuous and ``u cos th = m (z'' + g)``: while ``z'' + g > 0`` the thrust cannot reach zero, so a
       trajectory that starts with ``u > 0`` keeps ``u >= m (z'' + g)``;
    4. therefore ``m (z'' + g) >= u_min`` at all times gives ``u >= u_min``; with ``z_d'' = 0`` this is
       ``-e_3 <= g - u_min/m``, read off as the linear form ``c^T e - b``.

    For ``u_min = 0`` the guarantee ``u > 0`` needs the strict inequality, which every certificate here gives
    (the certified sets lie strictly inside the half-space).
    """
    um = _check_u_min(p, u_min)
    u, m, g = sp.symbols("u m g", positive=True)
    th = sp.Symbol("theta", real=True)
    umin_s = sp.Symbol("u_min", nonnegative=True)
    e = sp.symbols("e1:5", real=True)
    steps: list[str] = []
    xdd = -u * sp.sin(th) / m
    zdd = u * sp.cos(th) / m - g
    steps.append("flat map (eq 24 corrected): x'' = -u sin(th)/m, z'' = u cos(th)/m - g")
    if sp.simplify(u**2 - m**2 * (xdd**2 + (zdd + g) ** 2)) != 0:  # pragma: no cover - a SymPy regression
        raise RuntimeError("identity u^2 = m^2 (x''^2 + (z''+g)^2) failed")
    steps.append("checked: u^2 - m^2 (x''^2 + (z''+g)^2) simplifies to 0")
    gap = sp.factor(sp.simplify(u - m * (zdd + g)))
    if sp.simplify(gap - u * (1 - sp.cos(th))) != 0:  # pragma: no cover
        raise RuntimeError("u - m (z''+g) is not u (1 - cos th)")
    steps.append("checked: u - m (z''+g) = u (1 - cos th) >= 0 for u > 0")
    steps.append("u continuous and u cos th = m (z''+g): u cannot reach 0 while z''+g > 0")
    # Constant reference: z'' = e_3. The condition m (e_3 + g) - u_min >= 0, divided by m > 0, as c^T e - b <= 0.
    form = sp.expand(-(m * (e[2] + g) - umin_s) / m)
    coeffs, rhs = sp.linear_eq_to_matrix([form], list(e))
    steps.append(f"m (z''+g) >= u_min  <=>  {sp.simplify(form)} <= 0, i.e. c^T e <= b with z'' = e_3")
    subs = {
        m: sp.Rational(exact.frac_from_float(p.m)),
        g: sp.Rational(exact.frac_from_float(p.g)),
        umin_s: sp.Rational(exact.frac_from_float(um)),
    }
    c_exact = tuple(Fraction(str(sp.nsimplify(coeffs[0, i].subs(subs)))) for i in range(4))
    b_sym = sp.Rational(rhs[0, 0].subs(subs))  # linear_eq_to_matrix moves the constant to the right
    b_exact = Fraction(int(b_sym.p), int(b_sym.q))
    return ThrustConstraint(
        c=np.array([float(x) for x in c_exact]),
        b=float(b_exact),
        c_exact=c_exact,
        b_exact=b_exact,
        u_min=um,
        u_min_exact=exact.frac_from_float(um),
        steps=tuple(steps),
    )


def thrust_constraint(p: Params, u_min: float = 0.0) -> tuple[Array, float]:
    """``(c, b)`` such that ``c^T e <= b`` at every instant implies ``u >= u_min`` (floating point, closed form).

    Same result as :func:`derive_thrust_constraint` (a test compares them) without the SymPy cost.
    """
    um = _check_u_min(p, u_min)
    return np.array([0.0, 0.0, -1.0, 0.0]), p.g - um / p.m


# --- the supremum of the output gain --------------------------------------------------------------------


@dataclass(frozen=True)
class TailBound:
    """``||exp(A^T t) c|| <= k exp(-alpha t)`` for all ``t >= 0``, proved with an exactly checked Lyapunov P.

    ``P`` (rational, rounded) satisfies ``-(A P + P A^T + 2 alpha P) > 0`` and ``P - mu I > 0`` in exact
    arithmetic on the exact binary value of ``A``; then ``V = w^T P w`` decays like ``exp(-2 alpha t)`` along
    ``w' = A^T w`` and ``||w||^2 <= V / mu``, so ``k^2 = c^T P c / mu`` (rounded up).
    """

    alpha: float
    k: float
    exact_checked: bool


#: Fractions of the slowest decay rate tried in turn for the tail bound's rate ``alpha``: near a repeated
#: pole (a Jordan block) ``P`` grows like ``(decay - alpha)^-(2n-1)``, so a smaller ``alpha`` is better conditioned.
TAIL_FRACTIONS = (0.9, 0.7, 0.5, 0.3, 0.1)


def _tail_candidate(a: Array, alpha: float) -> tuple[list[list[Fraction]], Fraction] | None:
    """An exactly checked ``(P, mu)`` for the rate ``alpha``, or None if the floating-point P fails the check.

    ``P`` is solved on the balanced matrix ``T^-1 A T`` (``T`` a diagonal of powers of two from
    :func:`scipy.linalg.matrix_balance`, so that poles far from 1 in size do not wreck the solve) and mapped
    back exactly; its entries are the exact binary values of the floats (no decimal rounding to lose).
    """
    n = a.shape[0]
    _, t_bal = sla.matrix_balance(a, permute=False, separate=True)
    scale = np.asarray(t_bal[0], dtype=float)  # a = diag(scale) @ balanced @ diag(1/scale)
    bal = a / scale[:, None] * scale[None, :]
    # (B + alpha I) Pb + Pb (B + alpha I)^T = -I  =>  A P + P A^T + 2 alpha P = -(T I T) < 0 for P = T Pb T.
    pb = sla.solve_continuous_lyapunov(bal + alpha * np.eye(n), -np.eye(n))
    pb = pb / np.max(np.abs(pb))  # homogeneous in P: an O(1) scale keeps the exact numbers tame
    p_f = pb * scale[:, None] * scale[None, :]
    p_f = 0.5 * (p_f + p_f.T)
    if not np.all(np.isfinite(p_f)):
        return None
    ev = np.linalg.eigvalsh(p_f)
    if not ev[0] > 0:
        return None
    pq = [[exact.frac_from_float(float(p_f[min(i, j), max(i, j)])) for j in range(n)] for i in range(n)]
    aq = [[exact.frac_from_float(float(a[i, j])) for j in range(n)] for i in range(n)]
    alpha_q = exact.frac_from_float(alpha)
    lyap = exact.mat_add(exact.mat_mul(aq, pq), exact.mat_mul(pq, exact.mat_transpose(aq)))
    lyap = exact.mat_add(lyap, exact.mat_scale(2 * alpha_q, pq))
    if not exact.is_positive_definite(exact.mat_scale(Fraction(-1), lyap)):
        return None
    mu_q = exact.frac_from_float(0.999 * float(ev[0]))
    shifted_p = [[pq[i][j] - (mu_q if i == j else 0) for j in range(n)] for i in range(n)]
    if not (mu_q > 0 and exact.is_positive_definite(shifted_p)):
        return None
    return pq, mu_q


def tail_bound(a: Array, c: Array, fraction_of_decay: float | None = None) -> TailBound:
    """Build and exactly check the :class:`TailBound` for ``exp(A^T t) c``.

    ``alpha`` is ``fraction_of_decay`` times the slowest decay rate (default: the first of
    :data:`TAIL_FRACTIONS` whose ``P`` passes the exact check).

    Raises
    ------
    ValueError
        If ``A`` is not Hurwitz.
    SolverError
        If no tried rate gives an exactly checked ``P`` (the closed loop is too ill-conditioned: the message
        names the condition number of ``A``'s eigenvectors).
    """
    a = np.asarray(a, dtype=float)
    eig = np.linalg.eigvals(a)
    decay = -float(np.max(eig.real))
    if not decay > 0:
        raise ValueError("the closed loop is not Hurwitz")
    fractions = TAIL_FRACTIONS if fraction_of_decay is None else (float(fraction_of_decay),)
    n = a.shape[0]
    for frac in fractions:
        alpha = frac * decay
        found = _tail_candidate(a, alpha)
        if found is None:
            continue
        pq, mu_q = found
        cq = [exact.frac_from_float(float(x)) for x in c]
        cpc = sum((cq[i] * pq[i][j] * cq[j] for i in range(n) for j in range(n)), Fraction(0))
        k = math.sqrt(float(cpc / mu_q)) * (1 + 1e-12)
        return TailBound(alpha=float(exact.frac_from_float(alpha)), k=k, exact_checked=True)
    raise SolverError(
        "could not certify an exponential tail bound ||exp(A^T t) c|| <= k exp(-alpha t) for these gains "
        f"(tried alpha = {', '.join(f'{f:g}' for f in fractions)} x the slowest decay rate {decay:.3g} 1/s; "
        f"poles {', '.join(f'{complex(z).real:.4g}' for z in eig)}): spread the poles less"
    )


@dataclass(frozen=True)
class Peak:
    """``sup_t ||c^T exp(A t)||_2``: a rigorous bracket and where it is reached.

    Attributes
    ----------
    gain : best value found (a lower bound up to rounding).
    upper : certified upper bound.
    t : time of ``gain``.
    direction : unit initial error that reaches the peak: ``exp(A t)^T c / ||.||``.
    horizon : past this time the tail bound is below ``||c||`` (hence below the supremum).
    spacing : finest grid spacing used.
    """

    gain: float
    t: float
    direction: Array
    upper: float = math.nan
    horizon: float = math.nan
    spacing: float = math.nan

    @property
    def width(self) -> float:
        return self.upper - self.gain


#: Most grid points of one pass of :func:`peak_output_gain` (memory: about 48 bytes a point; the first pass needs
#: ``horizon * sqrt(kappa / 0.08)`` points, which grows with the ratio of the fastest to the slowest pole).
MAX_GRID = 2_000_000
_BASE = 128


def _powers(a_t: Array, h: float) -> Array:
    """``exp(A^T j h)`` for ``j = 0..127``, each the product of at most seven exponentials ``exp(A^T 2^k h)``.

    Seven direct ``expm`` calls instead of 128 (one costs milliseconds for a large ``||A h||``), and the
    error of each entry stays that of a few products.
    """
    n = a_t.shape[0]
    bits = [sla.expm(a_t * (2**k * h)) for k in range(7)]
    out = np.empty((_BASE, n, n))
    out[0] = np.eye(n)
    for j in range(1, _BASE):
        k = j.bit_length() - 1
        out[j] = bits[k] @ out[j - 2**k]
    return out


def _orbit(a_t: Array, w0: Array, d: float, n: int) -> Array:
    """``exp(A^T i d) w0`` for ``i = 0..n`` (rows), each a product of a few dozen exponentials at most.

    ``i`` is written in base 128 and ``exp(A^T i d)`` is the product of one :func:`_powers` entry per digit
    (at most four digits below :data:`MAX_GRID`), so the floating-point error does not grow with ``n`` (a
    plain recurrence would multiply ``n`` rounded steps).
    """
    low = _powers(a_t, d) @ w0  # (128, 4)
    n_hi = n // _BASE + 1
    hi = np.broadcast_to(np.eye(a_t.shape[0]), (n_hi, *a_t.shape)).copy()
    q = np.arange(n_hi)
    span = _BASE
    while span < n_hi * _BASE:
        mats = _powers(a_t, span * d)
        hi = np.einsum("kab,kbc->kac", mats[(q * _BASE // span) % _BASE], hi)
        span *= _BASE
    return np.einsum("qab,jb->qja", hi, low).reshape(-1, w0.size)[: n + 1]


def peak_output_gain(a: Array, c: Array, t_max: float | None = None, n_grid: int = 4000, rtol: float = 1e-10) -> Peak:
    """Bracket ``sup_{t >= 0} ||c^T exp(A t)||`` with a certified error bound.

    1. :func:`tail_bound` gives ``h(t) <= k exp(-alpha t)``; past ``T = ln(k / ||c||) / alpha`` this is below
       ``h(0) = ||c||``, so the supremum is attained on ``[0, T]`` (``t_max`` overrides T only if larger).
    2. ``f = h^2`` has ``|f''| <= kappa f`` with ``kappa = 2 (||A||^2 + ||A^2||)``; on a grid of spacing ``d``,
       ``f <= max(f_i, f_i+1) + kappa F d^2 / 8`` between neighbours, where ``F <= max f_i / (1 - kappa d^2/8)``
       bounds f on ``[0, T]``. Intervals whose bound reaches the best value are refined until the bracket is
       narrower than ``rtol`` (relative); the upper end also carries :data:`FLOAT_ALLOWANCE`.
    """
    a = np.asarray(a, dtype=float)
    c = np.asarray(c, dtype=float)
    tb = tail_bound(a, c)
    c_norm = float(np.linalg.norm(c))
    horizon = max(math.log(max(tb.k / c_norm, 1.0)) / tb.alpha, 1e-3)
    if t_max is not None:
        horizon = max(horizon, float(t_max))
    a_t = a.T
    kappa = 2.0 * float(np.linalg.norm(a, 2) ** 2 + np.linalg.norm(a @ a, 2)) * (1 + 1e-12)
    # Spacing from the curvature bound (kappa d^2 / 8 <= 0.01), so fast poles get a fine enough grid.
    n = max(n_grid, math.ceil(horizon / math.sqrt(0.08 / kappa)))
    if n > MAX_GRID:
        poles = np.linalg.eigvals(a)
        raise InputError(
            f"the peak search needs {n:.3g} grid points (limit {MAX_GRID:.0e}, about {48 * n / 1e9:.2g} GB): "
            f"horizon {horizon:.4g} s from the slowest pole ({float(np.max(poles.real)):.3g}) and spacing "
            f"{math.sqrt(0.08 / kappa):.2g} s from ||A|| = {np.linalg.norm(a, 2):.3g} (fastest pole "
            f"{float(np.min(poles.real)):.3g}); choose gains whose poles lie closer together or nearer -1"
        )
    d = horizon / n
    starts = c[None, :].astype(float)
    los = np.zeros(1)
    best_f, best_t = c_norm**2, 0.0
    f_cap = math.inf
    upper_f = math.inf
    spacing = d
    first = True
    for _ in range(12):
        if first:
            ws = _orbit(a_t, c, d, n)[None, :, :]  # (1, n+1, 4)
        else:  # refine each kept interval from its (accurately known) left end
            steps = np.stack([sla.expm(a_t * (j * d)) for j in range(n + 1)])
            ws = np.einsum("jab,kb->kja", steps, starts)  # (K, n+1, 4)
        first = False
        fs = np.einsum("kja,kja->kj", ws, ws)
        spacing = min(spacing, d)
        k_i, j_i = np.unravel_index(int(np.argmax(fs)), fs.shape)
        if fs[k_i, j_i] > best_f:
            best_f, best_t = float(fs[k_i, j_i]), float(los[k_i] + j_i * d)
        if not math.isfinite(f_cap):
            shrink = 1.0 - kappa * d * d / 8.0
            f_cap = float(np.max(fs)) / shrink
        pair = np.maximum(fs[:, :-1], fs[:, 1:]) + kappa * f_cap * d * d / 8.0  # (K, n)
        upper_f = float(np.max(pair))
        keep = pair >= best_f
        if (upper_f - best_f) <= rtol * best_f or not np.any(keep):
            break
        kk, jj = np.nonzero(keep)
        starts = ws[kk, jj]
        los = los[kk] + jj * d
        n = 20
        d = d / n
    # Polish the lower end with a bounded scalar search around the best grid point.
    span = max(spacing, 1e-9)
    lo, hi = max(best_t - span, 0.0), best_t + span

    def neg(t: float) -> float:
        w = sla.expm(a_t * t) @ c
        return -float(w @ w)

    res = minimize_scalar(neg, bounds=(lo, hi), method="bounded", options={"xatol": 1e-13})
    if -res.fun > best_f:
        best_f, best_t = -float(res.fun), float(res.x)
    upper_f = max(upper_f, best_f)
    w = sla.expm(a_t * best_t) @ c
    gain = math.sqrt(best_f)
    upper = math.sqrt(upper_f) * (1 + FLOAT_ALLOWANCE)
    return Peak(gain, float(best_t), w / np.linalg.norm(w), upper, horizon, spacing)


@dataclass(frozen=True)
class ExactLimit:
    """Largest centred ball inside ``O_inf``: ``radius = b / sup_t ||c^T exp(A t)||`` with a bracket."""

    radius: float
    radius_lower: float
    radius_upper: float
    peak: Peak
    b: float
    u_min: float

    def as_dict(self) -> dict[str, object]:
        return {
            "radius": self.radius,
            "radius_bracket": [self.radius_lower, self.radius_upper],
            "peak_gain": self.peak.gain,
            "peak_gain_upper": self.peak.upper,
            "peak_time": self.peak.t,
            "horizon": self.peak.horizon,
            "grid_spacing": self.peak.spacing,
            "b": self.b,
            "u_min": self.u_min,
        }


@functools.lru_cache(maxsize=32)
def exact_limit(p: Params, u_min: float = 0.0) -> ExactLimit:
    """The exact limit: the largest ball of altitude errors from which the thrust stays above ``u_min``.

    Along the altitude channel's closed loop ``e' = A_cl e`` the thrust stays above ``u_min`` iff
    ``c^T exp(A_cl t) e0 < b`` for all ``t >= 0``; the largest centred ball with that property has radius
    ``b / sup_t ||c^T exp(A_cl t)||``. The supremum is bracketed (a grid, refined, plus a bound on the
    derivative between grid points and on the tail), so the radius comes with a certified bracket.

    Parameters
    ----------
    p : Params
        Vehicle and gains (only ``g``, ``m`` through ``u_min / m``, and ``k_alt`` matter).
    u_min : float
        Thrust floor [N], in ``[0, m g)``.

    Returns
    -------
    ExactLimit
        ``radius`` and its bracket ``[radius_lower, radius_upper]``, the ``peak`` (gain, time, worst
        direction), ``b`` and ``u_min``. Cached per arguments.

    Examples
    --------
    >>> lim = exact_limit(Params())
    >>> round(lim.radius, 4), lim.b  # Theorem 3 claims g = 9.81
    (8.6367, 9.81)
    >>> lim.radius_lower <= lim.radius <= lim.radius_upper
    True
    """
    c, b = thrust_constraint(p, u_min)
    peak = peak_output_gain(closed_loop(p), c)
    return ExactLimit(b / peak.gain, b / peak.upper, b / peak.gain, peak, b, float(u_min))


def worst_initial_error(p: Params, radius: float, u_min: float = 0.0) -> tuple[Array, Peak]:
    """The initial altitude error of norm ``radius`` that pushes ``c^T e(t)`` highest (towards ``u = u_min``).

    Maximising ``c^T exp(A t) e0`` over the ball gives ``e0 = radius * exp(A t)^T c / ||.||`` at the peak time.
    """
    c, _ = thrust_constraint(p, u_min)
    peak = peak_output_gain(closed_loop(p), c)
    return radius * peak.direction, peak


# --- membership in O_inf, by sampling --------------------------------------------------------------------


def output_rows(a: Array, c: Array, ts: Array) -> Array:
    step = sla.expm(a.T * (ts[1] - ts[0]))
    rows = np.empty((ts.size, c.size))
    w = np.asarray(c, dtype=float).copy()
    for i in range(ts.size):
        rows[i] = w
        w = step @ w
    return rows


def admissible(
    p: Params, e0: npt.ArrayLike, u_min: float = 0.0, dt: float = 0.005
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
    """Classify initial errors ``(N, 4)`` as inside ``O_inf`` (True) or not, with an uncertainty flag.

    ``max_t c^T exp(A t) e0`` is evaluated on a grid of spacing ``dt`` up to the horizon where the tail bound
    of ``||exp(A^T t) c|| ||e0||`` drops below ``b``. Between grid points the output cannot exceed the grid
    values by more than ``||A^T A^T c||_max ||e0|| dt^2 / 8`` (bounded with the tail bound); samples within
    that slack of ``b`` are flagged ``uncertain`` (their True/False is the grid verdict).

    Returns
    -------
    inside : (N,) bool
    uncertain : (N,) bool
    """
    e0 = np.atleast_2d(np.asarray(e0, dtype=float))
    c, b = thrust_constraint(p, u_min)
    a = closed_loop(p)
    tb = tail_bound(a, c)
    norms = np.linalg.norm(e0, axis=1)
    rmax = float(np.max(norms)) if norms.size else 0.0
    horizon = max(math.log(max(tb.k * rmax / b, 1.0)) / tb.alpha, dt) + dt
    dt = _time_step(a, dt, horizon)
    n_t = math.ceil(horizon / dt) + 1
    _check_grid(n_t, horizon, dt, "the O_inf membership test")
    rows = _orbit(a.T, np.asarray(c, dtype=float), dt, n_t)
    ymax = np.full(e0.shape[0], -np.inf)
    # Chunks over samples and time: an (N, T) array would not fit for large N.
    for s0 in range(0, e0.shape[0], 4096):
        blk = e0[s0 : s0 + 4096]
        for k in range(0, rows.shape[0], 256):
            ymax[s0 : s0 + 4096] = np.maximum(ymax[s0 : s0 + 4096], np.max(blk @ rows[k : k + 256].T, axis=1))
    # ||c^T A^2 exp(A t)|| <= ||A^2|| k exp(-alpha t) <= ||A^2|| k: a bound on y'' per unit ||e0||.
    slack = np.linalg.norm(a @ a, 2) * tb.k * norms * dt * dt / 8.0
    inside = ymax <= b
    uncertain = np.abs(ymax - b) <= slack
    return inside, uncertain


def _time_step(a: Array, dt: float, horizon: float | None = None) -> float:
    """``dt``, adapted to the closed loop: at most a twentieth of the fastest time constant, and, when the
    horizon (slow poles) would need more than :data:`MAX_GRID` steps, as coarse as that allows without
    exceeding the same twentieth."""
    fastest = float(np.max(np.abs(np.linalg.eigvals(a))))
    finest = 0.05 / fastest if fastest > 0 else math.inf
    step = min(float(dt), finest)
    if horizon is not None and horizon / step > MAX_GRID:
        step = min(max(step, horizon / MAX_GRID), max(finest, step))
    return step


def _check_grid(n: int, horizon: float, dt: float, what: str) -> None:
    if n > MAX_GRID:
        raise InputError(
            f"{what}: {n:.3g} time steps needed (limit {MAX_GRID:.0e}): horizon {horizon:.4g} s at spacing "
            f"{dt:.2g} s; the closed-loop poles are too far apart (or too slow): choose gains whose poles lie "
            "closer together"
        )


def first_violation_time(
    p: Params, e0: npt.ArrayLike, u_min: float = 0.0, t_max: float | None = None
) -> float | None:
    """First time ``c^T exp(A t) e0`` reaches ``b`` (None if it never does).

    Without ``t_max`` the search runs to the tail-bound horizon past which the output cannot reach ``b`` any
    more, so None means "never"; the grid spacing (0.01 s, finer for fast poles) is refined by ``brentq``.
    """
    c, b = thrust_constraint(p, u_min)
    a = closed_loop(p)
    e0 = np.asarray(e0, dtype=float)
    if t_max is None:
        tb = tail_bound(a, c)
        t_max = max(math.log(max(tb.k * float(np.linalg.norm(e0)) / b, 1.0)) / tb.alpha, 1.0)
    dt = _time_step(a, 0.01, t_max)
    n_t = math.ceil(t_max / dt)
    _check_grid(n_t, t_max, dt, "the first-violation search")
    ts = np.arange(n_t + 1) * dt
    y = _orbit(a.T, np.asarray(c, dtype=float), dt, n_t) @ e0 - b
    if y[0] >= 0:
        return 0.0
    hit = np.nonzero(y >= 0)[0]
    if hit.size == 0:
        return None
    i = int(hit[0])

    def g(t: float) -> float:
        return float(c @ sla.expm(a * t) @ e0 - b)

    return float(brentq(g, ts[i - 1], ts[i], xtol=1e-13))


def check_grids(p: Params, u_min: float = 0.0) -> None:
    """Raise :class:`InputError` now if the directional limits of these gains would need more than
    :data:`MAX_GRID` time points (slowest pole too slow for the fastest), instead of after minutes of work."""
    c, b = thrust_constraint(p, u_min)
    a = closed_loop(p)
    tb = tail_bound(a, c)
    horizon = max(math.log(max(tb.k / max(b * 1e-6, 1e-300), 1.0)) / tb.alpha, 1.0)
    dt = _time_step(a, 1e-3, horizon)
    _check_grid(math.ceil(horizon / dt), horizon, dt, "the directional limits of the safe ranges")


def directional_limit(p: Params, d: npt.ArrayLike, u_min: float = 0.0, dt: float = 1e-3) -> float:
    """``sup {s >= 0 : s d in O_inf}``: ``b / max_t c^T exp(A t) d`` (``inf`` if that maximum is <= 0).

    The maximum is taken on a grid of spacing ``dt`` up to the tail-bound horizon and refined by a bounded
    scalar search around the best grid point (not bracketed like :func:`peak_output_gain`).
    """
    d = np.asarray(d, dtype=float)
    c, b = thrust_constraint(p, u_min)
    a = closed_loop(p)
    tb = tail_bound(a, c)
    nd = float(np.linalg.norm(d))
    horizon = max(math.log(max(tb.k * nd / max(b * 1e-6, 1e-300), 1.0)) / tb.alpha, 1.0)
    dt = _time_step(a, dt, horizon)
    n_t = math.ceil(horizon / dt)
    _check_grid(n_t, horizon, dt, "the directional limit")
    ts = np.arange(n_t + 1) * dt
    y = _orbit(a.T, np.asarray(c, dtype=float), dt, n_t) @ d
    i = int(np.argmax(y))
    res = minimize_scalar(
        lambda t: -float(c @ sla.expm(a * t) @ d),
        bounds=(ts[max(i - 1, 0)], ts[min(i + 1, ts.size - 1)]),
        method="bounded",
        options={"xatol": 1e-12},
    )
    peak = max(float(y[i]), -float(res.fun))
    return math.inf if peak <= 0 else b / peak
