"""Non-quadratic invariant sets: homogeneous polynomial Lyapunov functions found by an SOS programme.

In the normalised error ``y = e / b`` (so the thrust constraint reads ``c^T y <= 1``) we look for a form ``V``
of degree ``2d`` and three Gram matrices, all positive definite:

1. ``V(y) - (c^T y)^(2d) = z(y)^T Q1 z(y)``          -> on ``{V <= 1}``, ``|c^T y| < 1`` (containment);
2. ``-grad V(y) . A y   = z(y)^T Q2 z(y)``           -> ``V`` strictly decreases (``{V <= 1}`` is invariant);
3. ``gamma |y|^(2d) - V(y) = z(y)^T Q3 z(y)``         -> the ball ``|y| <= gamma^(-1/(2d))`` lies in ``{V <= 1}``;

with ``z`` all monomials of degree ``d``, minimising ``gamma``. The certified set is symmetric; this costs
nothing for the ball objective because ``O_inf ∩ -O_inf`` is invariant and contains every centred ball of
``O_inf``. ``Q_i >= eps I`` leaves room for rounding: :mod:`pvtol_sym.regions.certificates` rounds ``V`` and the
Grams to rationals, projects each Gram exactly onto its affine identity (Peyrl and Parrilo, 2008) and checks
positive definiteness in exact arithmetic.
"""

from __future__ import annotations

import itertools
import math
import warnings
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import numpy.typing as npt
import scipy.sparse as sps

from pvtol_sym.core.errors import InputError, SolverError

__all__ = ["SosSolution", "monomials", "solve_sos_ball", "solve_sos_volume"]

Array = npt.NDArray[np.float64]
Exponent = tuple[int, ...]


def monomials(nvars: int, degree: int) -> list[Exponent]:
    """All exponent tuples of total ``degree`` in ``nvars`` variables, in a fixed (graded lexicographic) order."""
    out = [
        tuple(np.bincount(np.array(combo, dtype=int), minlength=nvars).tolist())
        for combo in itertools.combinations_with_replacement(range(nvars), degree)
    ]
    return sorted(set(out), reverse=True)


def _gram_map(half: list[Exponent], full: list[Exponent]) -> sps.csr_matrix:
    """Sparse M with ``(M vec_F(Q))_alpha = sum_{z_i z_j = y^alpha} Q_ij``."""
    index = {a: k for k, a in enumerate(full)}
    n = len(half)
    rows, cols = [], []
    for j in range(n):
        for i in range(n):
            alpha = tuple(x + y for x, y in zip(half[i], half[j], strict=True))
            rows.append(index[alpha])
            cols.append(i + j * n)  # column-major, like cvxpy's vec(order="F")
    return sps.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(full), n * n))


def _lie_map(a: Array, full: list[Exponent]) -> Array:
    """Matrix L with ``coeffs(grad V . A y) = L coeffs(V)`` for forms of one degree."""
    index = {m: k for k, m in enumerate(full)}
    n = a.shape[0]
    out = np.zeros((len(full), len(full)))
    for col, alpha in enumerate(full):
        for i in range(n):
            if alpha[i] == 0:
                continue
            for j in range(n):
                if a[i, j] == 0:
                    continue
                k = list(alpha)
                k[i] -= 1
                k[j] += 1
                out[index[tuple(k)], col] += alpha[i] * a[i, j]
    return out


def _power_coeffs(lin: Array, power: int, full: list[Exponent]) -> Array:
    """Coefficients of ``(lin . y)^power`` (multinomial expansion)."""
    out = np.zeros(len(full))
    for k, alpha in enumerate(full):
        coef = math.factorial(power)
        val = 1.0
        for ai, li in zip(alpha, lin, strict=True):
            coef //= math.factorial(ai)
            val *= li**ai
        out[k] = coef * val
    return out


def _norm_power_coeffs(nvars: int, d: int, full: list[Exponent]) -> Array:
    """Coefficients of ``(y^T y)^d``."""
    out = np.zeros(len(full))
    for k, alpha in enumerate(full):
        if any(x % 2 for x in alpha):
            continue
        half = [x // 2 for x in alpha]
        coef = math.factorial(d)
        for h in half:
            coef //= math.factorial(h)
        out[k] = coef
    return out


@dataclass(frozen=True)
class SosSolution:
    """Floating-point solution of the SOS programme (normalised coordinates ``y = e / b``)."""

    degree: int  # 2d
    basis: list[Exponent]  # degree-d monomials (Gram basis)
    terms: list[Exponent]  # degree-2d monomials (coefficients of V)
    v: Array
    grams: tuple[Array, Array, Array]
    gamma: float
    eps: float
    solver: str
    status: str

    @property
    def radius(self) -> float:
        """Ball radius in the normalised coordinates (multiply by ``b``)."""
        return float(self.gamma ** (-1.0 / self.degree))


def solve_sos_ball(a: Array, c: Array, degree: int = 6, eps: float = 1e-7, solver: str | None = None) -> SosSolution:
    """Largest ball certified by a degree-``degree`` homogeneous Lyapunov form (see the module docstring).

    Raises
    ------
    InputError
        If ``degree`` is not an even number in 2..8.
    SolverError
        If the solver does not reach an optimal solution.
    """
    half, full, m, lie, cpow = _sos_maps(a, c, degree)
    npow = _norm_power_coeffs(a.shape[0], degree // 2, full)
    n = len(half)
    v = cp.Variable(len(full))
    gamma = cp.Variable()
    qs = [cp.Variable((n, n), symmetric=True) for _ in range(3)]
    eye = np.eye(n)
    cons = [
        m @ cp.vec(qs[0], order="F") == v - cpow,
        m @ cp.vec(qs[1], order="F") == -(lie @ v),
        m @ cp.vec(qs[2], order="F") == gamma * npow - v,
    ] + [q >> eps * eye for q in qs]
    prob = cp.Problem(cp.Minimize(gamma), cons)
    used, status = _solve(prob, solver)
    if gamma.value is None or v.value is None or any(q.value is None for q in qs):
        raise SolverError(f"the degree-{degree} SOS programme has no solution (solver {used}: {status})")
    grams = tuple(0.5 * (np.asarray(q.value) + np.asarray(q.value).T) for q in qs)
    return SosSolution(degree, half, full, np.asarray(v.value), grams, float(gamma.value), eps, used, status)


def _sos_maps(a: Array, c: Array, degree: int) -> tuple[list[Exponent], list[Exponent], Array, Array, Array]:
    """The monomial bases and the linear maps shared by both SOS programmes (Gram, Lie derivative, (c.y)^d)."""
    if degree not in (2, 4, 6, 8):
        raise InputError(f"SOS degree must be 2, 4, 6 or 8, got {degree!r}")
    nv = a.shape[0]
    half = monomials(nv, degree // 2)
    full = monomials(nv, degree)
    m = _gram_map(half, full)
    lie = _lie_map(np.asarray(a, dtype=float), full)
    cpow = _power_coeffs(np.asarray(c, dtype=float), degree, full)
    return half, full, m, lie, cpow


def _moments(full: list[Exponent], half_widths: Array) -> Array:
    """``mean over the box |y_i| <= w_i of y^alpha`` for each monomial (zero for any odd exponent)."""
    out = np.ones(len(full))
    for k, alpha in enumerate(full):
        for ai, wi in zip(alpha, half_widths, strict=True):
            out[k] *= 0.0 if ai % 2 else wi**ai / (ai + 1)
    return out


def solve_sos_volume(
    a: Array, c: Array, half_widths: Array, degree: int = 4, eps: float = 1e-7, solver: str | None = None
) -> SosSolution:
    """A larger-volume invariant set: minimise the mean of ``V`` over a box (a standard volume heuristic).

    Lowering the average of ``V`` over the box ``|y_i| <= half_widths[i]`` (normalised coordinates) enlarges
    ``{V <= 1}`` there; conditions 1 and 2 of the module docstring are kept. A second, small SDP then finds
    the smallest ``gamma`` (largest certified ball) for that ``V``.
    """
    half, full, m, lie, cpow = _sos_maps(a, c, degree)
    mom = _moments(full, np.asarray(half_widths, dtype=float))
    mom = mom / np.max(np.abs(mom))  # scaling only: keeps the objective O(1) for the interior-point solver
    n = len(half)
    eye = np.eye(n)
    v = cp.Variable(len(full))
    q1, q2 = (cp.Variable((n, n), symmetric=True) for _ in range(2))
    cons = [
        m @ cp.vec(q1, order="F") == v - cpow,
        m @ cp.vec(q2, order="F") == -(lie @ v),
        q1 >> eps * eye,
        q2 >> eps * eye,
    ]
    used, status = _solve(cp.Problem(cp.Minimize(mom @ v), cons), solver)
    if v.value is None or q1.value is None or q2.value is None:
        raise SolverError(f"the degree-{degree} SOS volume programme has no solution ({used}: {status})")
    vv = np.asarray(v.value)
    gamma = cp.Variable()
    q3 = cp.Variable((n, n), symmetric=True)
    npow = _norm_power_coeffs(a.shape[0], degree // 2, full)
    _solve(cp.Problem(cp.Minimize(gamma), [m @ cp.vec(q3, order="F") == gamma * npow - vv, q3 >> eps * eye]), solver)
    if gamma.value is None or q3.value is None:
        raise SolverError(f"no ball fits the degree-{degree} SOS volume set")
    grams = tuple(0.5 * (np.asarray(q.value) + np.asarray(q.value).T) for q in (q1, q2, q3))
    return SosSolution(degree, half, full, vv, grams, float(gamma.value), eps, used, status)


#: Iteration cap of the SCS fallback. The programmes SCS solves here converge in ~5000-12000 iterations; one that
#: does not is infeasible or badly scaled, and SCS's own default (100000) then costs ~13 s to say so.
SCS_MAX_ITERS = 25_000


def _solve(prob: cp.Problem, solver: str | None) -> tuple[str, str]:
    """Clarabel, then SCS if Clarabel fails or stops short; ``(solver, status)`` of the accepted run."""
    order = [solver] if solver else ["CLARABEL", "SCS"]
    last = ("none", "not run")
    for name in order:
        opts = {"max_iters": SCS_MAX_ITERS} if name == "SCS" else {}
        try:
            with warnings.catch_warnings():
                # cvxpy warns "Solution may be inaccurate" for an inaccurate status; that status is not
                # accepted here (only OPTIMAL is, and every certificate is then checked exactly), so the
                # warning would only be noise on the user's terminal.
                warnings.filterwarnings("ignore", message="Solution may be inaccurate", category=UserWarning)
                prob.solve(solver=name, **opts)
        except cp.error.SolverError as exc:
            last = (name, f"solver error: {exc}")
            continue
        last = (name, str(prob.status))
        if prob.status == cp.OPTIMAL:
            return last
    cap = f" within its cap of SCS_MAX_ITERS = {SCS_MAX_ITERS} iterations" if last[0] == "SCS" else ""
    raise SolverError(f"SDP not solved to optimality ({last[0]}: {last[1]}{cap}); no certificate")
