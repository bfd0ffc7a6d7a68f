"""The exact no-overshoot proof of Theorem 3's radius g (pvtol_sym/verify/no_overshoot.py) and its positivity test."""

from __future__ import annotations

import random
from fractions import Fraction

import pytest
import sympy as sp

from pvtol_sym.core.params import Params
from pvtol_sym.regions.linear import closed_loop, peak_output_gain, thrust_constraint
from pvtol_sym.verify.no_overshoot import _taylor_shift, positive_on, prove_no_overshoot

T = sp.Symbol("t")


def _fractions(poly: sp.Poly) -> list[Fraction]:
    return [Fraction(int(v.p), int(v.q)) for v in reversed(poly.all_coeffs())]


def test_taylor_shift_matches_sympy() -> None:
    c = [Fraction(v) for v in (3, -1, 4, 1, -5)]
    s = Fraction(7, 3)
    poly = sp.Poly(sum(int(v) * (T + sp.Rational(7, 3)) ** k for k, v in enumerate(c)), T)
    assert _taylor_shift(c, s) == _fractions(poly)


def test_positivity_agrees_with_sympy_root_counting() -> None:
    """Random polynomials with rational roots in and around the interval, shifted up or down: the Descartes
    bisection says "positive" exactly when SymPy's exact root count and end values say so."""
    rng = random.Random(3)
    decided_positive = 0
    for _ in range(300):
        roots = [sp.Rational(rng.randint(-40, 40), 10) for _ in range(rng.randint(1, 7))]
        poly = sp.Poly(rng.choice([1, -1]) * sp.prod([T - r for r in roots]) + sp.Rational(rng.randint(-5, 5), 7), T)
        a, b = Fraction(rng.randint(-20, 0), 8), Fraction(rng.randint(1, 20), 8)
        got, _ = positive_on(_fractions(poly), a, b)
        sa, sb = sp.Rational(a.numerator, a.denominator), sp.Rational(b.numerator, b.denominator)
        truth = bool(poly.eval(sa) > 0 and poly.eval(sb) > 0 and poly.count_roots(sa, sb) == 0)
        assert got is truth, (poly, a, b)
        decided_positive += truth
    assert 20 < decided_positive < 280  # both answers were exercised


def test_a_double_root_is_never_called_positive() -> None:
    """(t - 1/2)^2 >= 0 touches 0 inside [0, 1]: not positive; the search either finds the zero or gives up."""
    got, pieces = positive_on(_fractions(sp.Poly((T - sp.Rational(1, 2)) ** 2, T)), Fraction(0), Fraction(1))
    assert got is False and pieces == 1  # the zero is the first midpoint
    got, _ = positive_on(_fractions(sp.Poly((T - sp.Rational(1, 3)) ** 2, T)), Fraction(0), Fraction(1))
    assert got is not True


@pytest.mark.parametrize("k_alt", [(2.0, 8.0, 12.0, 6.0), (0.5, 2.5, 3.0, 2.5), (1.0, 4.0, 6.0, 4.0)])
def test_gains_without_overshoot_are_proved(k_alt: tuple[float, ...]) -> None:
    p = Params(k_alt=k_alt)
    c_vec, _ = thrust_constraint(p)
    assert peak_output_gain(closed_loop(p), c_vec).gain == pytest.approx(1.0, abs=1e-9)  # the float estimate
    proof = prove_no_overshoot(p)
    assert proof.verified, proof.detail
    assert "Descartes" in proof.detail and proof.degree <= 60


def test_gains_that_overshoot_are_never_proved() -> None:
    """The paper's gains overshoot (peak gain > 1): no proof may be produced for them."""
    p = Params()
    c_vec, _ = thrust_constraint(p)
    assert peak_output_gain(closed_loop(p), c_vec).gain > 1.0 + 1e-6
    proof = prove_no_overshoot(p)
    assert not proof.verified and proof.detail.startswith("no exact proof")
