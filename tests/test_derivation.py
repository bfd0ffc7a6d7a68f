"""Each derived equation against an independent numeric evaluation.

The independent side is plain numpy: the vector field of eqs (4)-(6) and the map of ``pvtol_sym.dynamics.numeric``,
differentiated along the flow by central differences (Lie derivative, O(h^2) truncation with h = 1e-6:
relative tolerance 1e-6). Closed forms are compared at 1e-12 relative with an absolute floor of 1e-12 times the
largest magnitude in the batch (the entries mix quantities of very different size).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import numeric
from pvtol_sym.symbolic.derivation import derive
from pvtol_sym.symbolic.model import GAIN_SYMBOLS, INPUTS, LINEAR_INPUTS, REF_SYMBOLS, STATE, J, g, m

from .conftest import random_states

N = 400
H = 1e-6


def close(a: np.ndarray, b: np.ndarray, rel: float = 1e-12) -> None:
    a, b = np.asarray(a, float), np.asarray(b, float)
    floor = rel * max(1.0, float(np.max(np.abs(b))))
    assert np.all(np.abs(a - b) <= rel * np.abs(b) + floor), float(np.max(np.abs(a - b)))


def lam(expr: sp.Expr | sp.MatrixBase, p: Params, extra: tuple[sp.Symbol, ...] = ()):
    """Lambdify over (state, inputs, u_l, extra) with the parameters substituted; returns (N, k) arrays."""
    e = sp.Matrix([expr]) if not isinstance(expr, sp.MatrixBase) else sp.Matrix(expr)
    e = e.subs({m: p.m, J: p.J, g: p.g})
    f = sp.lambdify([*STATE, *INPUTS, *LINEAR_INPUTS, *extra], list(e), "numpy")

    def call(s: np.ndarray, w: np.ndarray | None = None, ul: np.ndarray | None = None, *more: np.ndarray):
        n = s.shape[0]
        w = np.zeros((n, 2)) if w is None else w
        ul = np.zeros((n, 2)) if ul is None else ul
        out = f(*s.T, *w.T, *ul.T, *more)
        cols = [np.broadcast_to(np.asarray(c, float), (n,)) for c in out]
        res = np.column_stack(cols)
        return res[:, 0] if res.shape[1] == 1 else res

    return call


def lie(p: Params, phi, s: np.ndarray, w: np.ndarray) -> np.ndarray:
    """d/dt phi(s) along ds/dt = f(s, w), by central differences."""
    f = numeric.dynamics(p, s, w)
    return (phi(s + H * f) - phi(s - H * f)) / (2 * H)


@pytest.fixture(scope="module")
def data(paper_params: Params):
    rng = np.random.default_rng(1)
    s = random_states(rng, N, paper_params)
    s[:, 5] = rng.uniform(-3, 3, N)  # moderate rates keep the finite differences well conditioned
    s[:, 7] = rng.uniform(-20, 20, N)
    w = np.column_stack([rng.uniform(-50, 50, N), rng.uniform(-5, 5, N)])
    return s, w


def test_flat_map_matches_numeric(paper_params: Params, data) -> None:
    s, _ = data
    t = lam(derive().T, paper_params)
    close(t(s), numeric.flat_state(paper_params, s))


def test_third_derivatives_eqs_9_10(paper_params: Params, data) -> None:
    s, w = data
    d = derive()
    p = paper_params
    num = lie(p, lambda q: numeric.flat_state(p, q)[:, 4:6], s, w)
    sym = lam(sp.Matrix([d.mx3, d.mz3]) / m, p)(s)
    close(sym, num, rel=1e-6)


def test_fourth_derivatives_eqs_13_14_and_affine_form(paper_params: Params, data) -> None:
    s, w = data
    d = derive()
    p = paper_params
    num = lie(p, lambda q: numeric.flat_state(p, q)[:, 6:8], s, w)
    sym = lam(sp.Matrix([d.mx4, d.mz4]) / m, p)(s, w)
    close(sym, num, rel=1e-6)
    affine = lam((d.E * sp.Matrix(INPUTS) + d.F) / m, p)(s, w)
    close(affine, num, rel=1e-6)


def test_det_and_inverse_eqs_19_21(paper_params: Params, data) -> None:
    s, _ = data
    d = derive()
    p = paper_params
    e = lam(d.E, p)(s).reshape(N, 2, 2)
    einv = lam(d.Einv, p)(s).reshape(N, 2, 2)
    close(np.linalg.det(e), s[:, 6] / p.J)
    close(einv @ e, np.broadcast_to(np.eye(2), (N, 2, 2)))


def test_feedback_linearises_eq_22(paper_params: Params, data) -> None:
    s, _ = data
    d = derive()
    p = paper_params
    rng = np.random.default_rng(2)
    ul = rng.uniform(-5, 5, (N, 2))
    w = lam(d.feedback, p)(s, None, ul)
    num = lie(p, lambda q: numeric.flat_state(p, q)[:, 6:8], s, w)
    close(num, ul, rel=1e-6)


def test_inverse_map_round_trips(paper_params: Params, data) -> None:
    s, _ = data
    d = derive()
    p = paper_params
    xi = numeric.flat_state(p, s)
    f = sp.lambdify(list(d.flat_symbols), list(d.Tinv.subs({m: p.m, g: p.g})), "numpy")
    back = np.column_stack([np.broadcast_to(np.asarray(c, float), (N,)) for c in f(*xi.T)])
    close(back, s, rel=1e-9)  # atan2/hypot of values up to 1e3: a few ulps times the condition of T
    close(numeric.flat_state_inverse(p, xi), s, rel=1e-9)


@pytest.mark.parametrize("reading", ["flat", "shifted"])
def test_linear_system_eqs_25_28(paper_params: Params, data, reading: str) -> None:
    s, _ = data
    d = derive()
    r = d.readings[reading]
    p = paper_params
    rng = np.random.default_rng(3)
    ul = rng.uniform(-5, 5, (N, 2))
    w = lam(d.feedback, p)(s, None, ul)
    offset = np.array(r.offset.subs(g, p.g), dtype=float).ravel()
    xi = numeric.flat_state(p, s) + offset
    num = lie(p, lambda q: numeric.flat_state(p, q) + offset, s, w)
    a = np.array(r.A, dtype=float)
    b = np.array(r.B, dtype=float)
    gam = np.array(r.gamma.subs(g, p.g), dtype=float).ravel()
    close(xi @ a.T + ul @ b.T + gam, num, rel=1e-6)
    expected_gamma = np.zeros(8)
    if reading == "shifted":
        expected_gamma[3] = -p.g
    assert np.array_equal(gam, expected_gamma)


def test_equilibria_and_poles(paper_params: Params) -> None:
    d = derive()
    p = paper_params
    for name, e6 in (("flat", 0.0), ("shifted", p.g)):
        r = d.readings[name]
        expected = np.zeros(8)
        expected[5] = e6
        assert np.array_equal(np.array(r.xi_star.subs(g, p.g), float).ravel(), expected)
        # The equilibrium is the image of the hover state under the map of that reading.
        assert np.array_equal(np.array(r.gamma_u.subs({g: p.g, m: p.m}), float).ravel(), expected)
    kvals = {GAIN_SYMBOLS[f"K{i + 1}{j}"]: k for j, ks in ((1, p.k_tra), (2, p.k_alt)) for i, k in enumerate(ks)}
    r = d.readings["flat"]
    acl = np.array((r.A - r.B * d.K).subs(kvals), dtype=float)
    poles = np.sort_complex(np.linalg.eigvals(acl))
    expected = np.sort_complex(np.concatenate([p.poles()["tra"], p.poles()["alt"]]))
    close(poles.real, expected.real)
    close(np.abs(poles.imag), np.abs(expected.imag))


def test_control_law_eq_87_matches_numeric(paper_params: Params, data) -> None:
    s, _ = data
    d = derive()
    p = paper_params
    kvals = {GAIN_SYMBOLS[f"K{i + 1}{j}"]: k for j, ks in ((1, p.k_tra), (2, p.k_alt)) for i, k in enumerate(ks)}
    ref_syms = tuple(d.ref)
    rng = np.random.default_rng(4)
    ref = rng.uniform(-5, 5, (N, 10))
    ref[:, 8:] = 0.0  # (87) has no feed-forward
    for reading in ("flat", "shifted"):
        law = d.readings[reading].control_87.subs(kvals)
        out = lam(law, p, ref_syms)(s, None, None, *ref[:, :8].T)
        close(out, numeric.control(p, s, ref, feedforward=False), rel=1e-10)
    assert set(REF_SYMBOLS.values()) >= set(ref_syms)
