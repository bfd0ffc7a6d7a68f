"""Exact rational linear algebra and polynomials (``fractions.Fraction``) for the certificate checks.

Nothing here touches floating point once the inputs are rationals: a matrix is declared positive definite
only if every pivot of its symmetric Gaussian elimination (the ``D`` of ``M = L D L^T``) is a positive
rational, which is exact (Sylvester's criterion without the determinants).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from fractions import Fraction

__all__ = [
    "Matrix",
    "Poly",
    "format_fraction",
    "frac_from_float",
    "gram_polynomial",
    "is_positive_definite",
    "ldl_pivots",
    "linear_poly",
    "mat_add",
    "mat_mul",
    "mat_scale",
    "mat_transpose",
    "parse_fraction",
    "poly_add",
    "poly_lie_derivative",
    "poly_mul",
    "poly_pow",
    "poly_scale",
    "round_fraction",
    "solve",
]

Matrix = list[list[Fraction]]
#: A polynomial as ``{exponent tuple: coefficient}``; zero coefficients are never stored.
Poly = dict[tuple[int, ...], Fraction]

_FRACTION_RE = re.compile(r"^-?[0-9]+(/[0-9]+)?$")


def frac_from_float(x: float) -> Fraction:
    """The exact binary value of a finite float (no decimal rounding)."""
    if not math.isfinite(x):
        raise ValueError(f"cannot convert {x!r} to a rational")
    return Fraction(x)


def round_fraction(x: float, digits: int = 12) -> Fraction:
    """``x`` rounded to ``digits`` significant decimal digits, as an exact decimal rational."""
    if not math.isfinite(x):
        raise ValueError(f"cannot round {x!r} to a rational")
    return Fraction(f"{x:.{digits - 1}e}")


def format_fraction(q: Fraction) -> str:
    """``"p/q"`` (or ``"p"`` for an integer): the string form used in certificate files."""
    return str(q.numerator) if q.denominator == 1 else f"{q.numerator}/{q.denominator}"


def parse_fraction(text: object, what: str) -> Fraction:
    """Parse a certificate's ``"p/q"`` string strictly; raises ``ValueError`` naming ``what``."""
    if not isinstance(text, str) or not _FRACTION_RE.match(text):
        raise ValueError(f"{what}: expected a rational string like \"-3/7\", got {text!r}")
    if "/" in text and int(text.split("/")[1]) == 0:
        raise ValueError(f"{what}: zero denominator in {text!r}")
    return Fraction(text)


def mat_transpose(a: Sequence[Sequence[Fraction]]) -> Matrix:
    """Transpose."""
    return [list(col) for col in zip(*a, strict=True)]


def mat_mul(a: Sequence[Sequence[Fraction]], b: Sequence[Sequence[Fraction]]) -> Matrix:
    """Exact matrix product ``a b``."""
    bt = mat_transpose(b)
    return [[sum((x * y for x, y in zip(row, col, strict=True)), Fraction(0)) for col in bt] for row in a]


def mat_add(a: Sequence[Sequence[Fraction]], b: Sequence[Sequence[Fraction]]) -> Matrix:
    """Exact sum ``a + b``."""
    return [[x + y for x, y in zip(ra, rb, strict=True)] for ra, rb in zip(a, b, strict=True)]


def mat_scale(s: Fraction, a: Sequence[Sequence[Fraction]]) -> Matrix:
    """Exact ``s a``."""
    return [[s * x for x in row] for row in a]


def ldl_pivots(m: Sequence[Sequence[Fraction]]) -> list[Fraction]:
    """Pivots ``d_k`` of symmetric elimination without row exchanges, stopping at the first ``d_k <= 0``.

    ``M`` (symmetric) is positive definite iff the returned list has ``n`` entries, all positive.
    """
    n = len(m)
    a = [list(row) for row in m]
    pivots: list[Fraction] = []
    for k in range(n):
        d = a[k][k]
        pivots.append(d)
        if d <= 0:
            return pivots
        for i in range(k + 1, n):
            if a[i][k] == 0:
                continue
            f = a[i][k] / d
            row_k = a[k]
            row_i = a[i]
            for j in range(k + 1, n):
                row_i[j] -= f * row_k[j]
    return pivots


def is_positive_definite(m: Sequence[Sequence[Fraction]]) -> bool:
    """Exact test: symmetric and every LDL^T pivot positive."""
    n = len(m)
    if any(len(row) != n for row in m):
        return False
    if any(m[i][j] != m[j][i] for i in range(n) for j in range(i + 1, n)):
        return False
    piv = ldl_pivots(m)
    return len(piv) == n and all(d > 0 for d in piv)


def solve(a: Sequence[Sequence[Fraction]], rhs: Sequence[Fraction]) -> list[Fraction]:
    """Solve ``a x = rhs`` exactly (Gaussian elimination with non-zero pivot search)."""
    n = len(a)
    aug = [[*list(row), r] for row, r in zip(a, rhs, strict=True)]
    for k in range(n):
        piv = next((i for i in range(k, n) if aug[i][k] != 0), None)
        if piv is None:
            raise ZeroDivisionError("singular matrix")
        aug[k], aug[piv] = aug[piv], aug[k]
        for i in range(n):
            if i != k and aug[i][k] != 0:
                f = aug[i][k] / aug[k][k]
                aug[i] = [x - f * y for x, y in zip(aug[i], aug[k], strict=True)]
    return [aug[i][n] / aug[i][i] for i in range(n)]


# --- polynomials ------------------------------------------------------------------------------------------


def _clean(p: Mapping[tuple[int, ...], Fraction]) -> Poly:
    return {k: v for k, v in p.items() if v != 0}


def poly_add(*ps: Mapping[tuple[int, ...], Fraction]) -> Poly:
    """Sum of polynomials."""
    out: dict[tuple[int, ...], Fraction] = {}
    for p in ps:
        for k, v in p.items():
            out[k] = out.get(k, Fraction(0)) + v
    return _clean(out)


def poly_scale(s: Fraction, p: Mapping[tuple[int, ...], Fraction]) -> Poly:
    """``s p``."""
    return _clean({k: s * v for k, v in p.items()})


def poly_mul(p: Mapping[tuple[int, ...], Fraction], q: Mapping[tuple[int, ...], Fraction]) -> Poly:
    """Product of two polynomials."""
    out: dict[tuple[int, ...], Fraction] = {}
    for kp, vp in p.items():
        for kq, vq in q.items():
            k = tuple(a + b for a, b in zip(kp, kq, strict=True))
            out[k] = out.get(k, Fraction(0)) + vp * vq
    return _clean(out)


def poly_pow(p: Mapping[tuple[int, ...], Fraction], k: int, nvars: int) -> Poly:
    """``p**k`` (``nvars`` fixes the exponent length of the constant 1 for ``k = 0``)."""
    out: Poly = {(0,) * nvars: Fraction(1)}
    for _ in range(k):
        out = poly_mul(out, p)
    return out


def poly_lie_derivative(v: Mapping[tuple[int, ...], Fraction], a: Sequence[Sequence[Fraction]]) -> Poly:
    """``grad V(e) . (A e)`` for the linear field ``e' = A e``."""
    n = len(a)
    out: dict[tuple[int, ...], Fraction] = {}
    for alpha, coef in v.items():
        for i in range(n):
            if alpha[i] == 0:
                continue
            base = list(alpha)
            base[i] -= 1
            for j in range(n):
                if a[i][j] == 0:
                    continue
                k = list(base)
                k[j] += 1
                kt = tuple(k)
                out[kt] = out.get(kt, Fraction(0)) + coef * alpha[i] * a[i][j]
    return _clean(out)


def gram_polynomial(basis: Sequence[tuple[int, ...]], q: Sequence[Sequence[Fraction]]) -> Poly:
    """``m(e)^T Q m(e)`` for the monomial vector ``m`` with exponents ``basis``."""
    out: dict[tuple[int, ...], Fraction] = {}
    for i, bi in enumerate(basis):
        for j, bj in enumerate(basis):
            if q[i][j] == 0:
                continue
            k = tuple(x + y for x, y in zip(bi, bj, strict=True))
            out[k] = out.get(k, Fraction(0)) + q[i][j]
    return _clean(out)


def linear_poly(coeffs: Iterable[Fraction]) -> Poly:
    """``sum_i c_i e_i`` as a :data:`Poly`."""
    cs = list(coeffs)
    n = len(cs)
    return _clean({tuple(1 if j == i else 0 for j in range(n)): c for i, c in enumerate(cs)})

