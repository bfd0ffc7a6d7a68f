"""The CasADi model against the numpy reference and the SymPy derivation, at many seeded random points.

Tolerance: 1e-12 relative with an absolute floor of 1e-12 times the batch's largest magnitude (the functions
are short closed forms; the only differences are the order of floating-point operations).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import casadi_model as cm
from pvtol_sym.dynamics import numeric
from pvtol_sym.symbolic.derivation import derive
from pvtol_sym.symbolic.model import GAIN_SYMBOLS, STATE, J, g, m

from .conftest import random_states

N = 5000


def close(a: np.ndarray, b: np.ndarray, rel: float = 1e-12) -> None:
    floor = rel * max(1.0, float(np.max(np.abs(b))))
    err = np.abs(a - b) - (rel * np.abs(b) + floor)
    assert np.all(err <= 0), float(np.max(np.abs(a - b)))


def _random_params(rng: np.random.Generator) -> Params:
    while True:
        try:
            return Params(m=rng.uniform(0.1, 20), J=rng.uniform(0.01, 5), g=rng.uniform(1, 30),
                          k_tra=tuple(np.array([1, 3.58776721, 3.29779822, 2.75601096]) * rng.uniform(0.5, 2)),  # type: ignore[arg-type]
                          k_alt=tuple(rng.uniform([0.5, 2, 2, 2], [2, 5, 5, 4])))  # type: ignore[arg-type]
        except Exception:
            continue


@pytest.fixture(scope="module")
def batch():
    rng = np.random.default_rng(11)
    out = []
    for _ in range(5):
        p = _random_params(rng)
        s = random_states(rng, N // 5, p)
        r = rng.uniform(-20, 20, (N // 5, 10))
        w = rng.uniform(-100, 100, (N // 5, 2))
        out.append((p, s, r, w))
    return out


def _call(f, *args: np.ndarray) -> np.ndarray:
    n = args[0].shape[0]
    fm = f.map(n)
    return np.array(fm(*[a.T for a in args])).T


def test_dynamics(batch) -> None:
    for p, s, _, w in batch:
        pv = np.tile(cm.param_vector(p), (s.shape[0], 1))
        close(_call(cm.dynamics_function(), s, w, pv), numeric.dynamics(p, s, w))


def test_flat_state_and_inverse(batch) -> None:
    for p, s, _, _ in batch:
        pv = np.tile(cm.param_vector(p), (s.shape[0], 1))
        xi = _call(cm.flat_state_function(), s, pv)
        close(xi, numeric.flat_state(p, s))
        close(_call(cm.flat_state_inverse_function(), xi, pv), s, rel=1e-9)


@pytest.mark.parametrize("feedforward", [True, False])
def test_controller(batch, feedforward: bool) -> None:
    for p, s, r, _ in batch:
        rr = r.copy()
        if not feedforward:
            rr[:, 8:] = 0.0
        pv = np.tile(cm.param_vector(p), (s.shape[0], 1))
        close(_call(cm.controller_function(), s, rr, pv), numeric.control(p, s, rr, feedforward=True))


def test_controller_matches_sympy(batch) -> None:
    d = derive()
    law = d.readings["flat"].control_87
    k = [GAIN_SYMBOLS[f"K{i}{j}"] for j in (1, 2) for i in range(1, 5)]
    f = sp.lambdify([*STATE, *d.ref, m, J, g, *k], list(law), "numpy")
    for p, s, r, _ in batch[:2]:
        rr = r.copy()
        rr[:, 8:] = 0.0
        pv = np.tile(cm.param_vector(p), (s.shape[0], 1))
        ca = _call(cm.controller_function(), s, rr, pv)
        sy = np.column_stack(f(*s.T, *rr[:, :8].T, p.m, p.J, p.g, *p.k_tra, *p.k_alt))
        close(ca, sy, rel=1e-10)  # the SymPy form is expanded: more operations, more rounding


def test_parameters_are_inputs_not_constants() -> None:
    f = cm.controller_function()
    assert f.n_in() == 3 and f.size1_in(2) == cm.N_PARAMS
    assert not f.has_free()
