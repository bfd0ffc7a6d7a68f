"""Return codes and untouched outputs of the C library at the edges: the singularity, NaN, infinity, extremes.

Runs against both the double and the float build. Precedence of the codes (docs/c-api.md): NULL pointer or
m, J, g not positive normal numbers or u_eps < 0 -> PVTOL_ERR_PARAM; else a NaN/inf anywhere in the inputs ->
PVTOL_ERR_NONFINITE; else |u| <= u_eps (controller only) -> PVTOL_ERR_SINGULAR;
else a non-finite result -> PVTOL_ERR_NONFINITE.
"""

from __future__ import annotations

import threading
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pvtol_sym.codegen import library as codegen
from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import numeric

from . import _c_support as cs

OK, SINGULAR, NONFINITE, PARAM = 0, 1, 2, 3
FUNCS = ("ctrl", "flat", "dyn")
P0 = Params()
BASE_PARAMS = np.array([P0.m, P0.J, P0.g, *P0.k_tra, *P0.k_alt, 1e-6 * P0.hover_thrust])
BASE_STATE = np.array([0.3, -0.2, 1.1, 0.4, 0.25, -0.3, 1.2 * P0.hover_thrust, 0.7])
BASE_REF = np.array([-1.0, 1.5, 0.1, -0.1, 0.2, 0.05, 0.0, 0.01, 0.3, -0.2])
BASE_INP = np.array([0.5, -0.05])

try:
    codegen.find_compiler("gcc")
except Exception:  # pragma: no cover - CI has gcc
    pytest.skip("gcc is not installed", allow_module_level=True)


@pytest.fixture(scope="module")
def libs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, cs.CLib]:
    src = tmp_path_factory.mktemp("gen") / "c"
    codegen.write_library(P0, src)
    out = tmp_path_factory.mktemp("build")
    return {"double": cs.build_and_load(src, out), "float": cs.build_and_load(src, out, float_build=True)}


@pytest.fixture(scope="module", params=["double", "float"])
def lib(request: pytest.FixtureRequest, libs: dict[str, cs.CLib]) -> cs.CLib:
    return libs[request.param]


def call1(c: cs.CLib, params: np.ndarray, state: np.ndarray, ref: np.ndarray, inp: np.ndarray
          ) -> dict[str, tuple[int, np.ndarray]]:
    """One call of each function; outputs pre-filled with the sentinel. Returns code and output per function."""
    res = cs.call_batch(c, params[None, :], state[None, :], ref[None, :], inp[None, :])
    return {k: (int(res["codes"][0, i]), res[k][0]) for i, k in enumerate(FUNCS)}


def sentinel(c: cs.CLib) -> float:
    return float(np.asarray(cs.SENTINEL, dtype=c.real))


def assert_untouched(c: cs.CLib, out: np.ndarray) -> None:
    assert np.all(out == sentinel(c)), out


def test_base_case_succeeds(lib: cs.CLib) -> None:
    for k, (code, out) in call1(lib, BASE_PARAMS, BASE_STATE, BASE_REF, BASE_INP).items():
        assert code == OK, k
        assert np.all(np.isfinite(out)) and not np.any(out == sentinel(lib)), k


def _expected_param_code(index: int, value: float) -> int:
    if index <= 2:
        return PARAM  # m, J, g: NaN and inf are not positive normal numbers
    if index == 11 and value < 0:
        return PARAM  # u_eps = -inf
    return NONFINITE


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf], ids=["nan", "inf", "-inf"])
def test_nonfinite_in_every_input(lib: cs.CLib, value: float) -> None:
    cases = []
    for i in range(12):
        cases.append(("params", i, {k: _expected_param_code(i, value) for k in FUNCS}))
    for i in range(8):
        cases.append(("state", i, dict.fromkeys(FUNCS, NONFINITE)))
    for i in range(10):
        cases.append(("ref", i, {"ctrl": NONFINITE, "flat": OK, "dyn": OK}))
    for i in range(2):
        cases.append(("inp", i, {"ctrl": OK, "flat": OK, "dyn": NONFINITE}))
    for where, i, expected in cases:
        arrays = {"params": BASE_PARAMS.copy(), "state": BASE_STATE.copy(), "ref": BASE_REF.copy(),
                  "inp": BASE_INP.copy()}
        arrays[where][i] = value
        got = call1(lib, arrays["params"], arrays["state"], arrays["ref"], arrays["inp"])
        for k in FUNCS:
            code, out = got[k]
            label = f"{k}: {where}[{i}] = {value}"
            assert code == expected[k], label
            if code != OK:
                assert_untouched(lib, out)


@pytest.mark.parametrize("index", [0, 1, 2], ids=["m", "J", "g"])
@pytest.mark.parametrize("value", [0.0, -0.0, -1.0, -5e-324, -1e308])
def test_non_positive_parameters(lib: cs.CLib, index: int, value: float) -> None:
    params = BASE_PARAMS.copy()
    params[index] = value
    for k, (code, out) in call1(lib, params, BASE_STATE, BASE_REF, BASE_INP).items():
        assert code == PARAM, k
        assert_untouched(lib, out)


@pytest.mark.parametrize("index", [0, 1, 2], ids=["m", "J", "g"])
def test_subnormal_parameters(lib: cs.CLib, index: int) -> None:
    # The kernels multiply by 1/m and 1/J, which would overflow for a subnormal m or J: rejected, like zero.
    tiny = float(np.finfo(lib.real).tiny)
    for value in (tiny / 2, tiny / 2**20, float(np.nextafter(lib.real(tiny), lib.real(0)))):
        params = BASE_PARAMS.copy()
        params[index] = value
        for k, (code, out) in call1(lib, params, BASE_STATE, BASE_REF, BASE_INP).items():
            assert code == PARAM, (k, value)
            assert_untouched(lib, out)
    params = BASE_PARAMS.copy()
    params[index] = tiny  # the smallest normal number is accepted (the results may overflow: NONFINITE)
    assert all(code in (OK, NONFINITE) for code, _ in call1(lib, params, BASE_STATE, BASE_REF, BASE_INP).values())


def test_u_eps_bounds(lib: cs.CLib) -> None:
    params = BASE_PARAMS.copy()
    params[11] = -1e-30
    for k, (code, out) in call1(lib, params, BASE_STATE, BASE_REF, BASE_INP).items():
        assert code == PARAM, k
        assert_untouched(lib, out)
    params[11] = 0.0  # allowed: only u = 0 exactly is singular then
    assert all(code == OK for code, _ in call1(lib, params, BASE_STATE, BASE_REF, BASE_INP).values())


def test_null_pointers(lib: cs.CLib) -> None:
    ffi, L, t = lib.ffi, lib.lib, lib.ctype
    p = ffi.new("pvtol_params *")
    vals = BASE_PARAMS.astype(lib.real)
    p.m, p.J, p.g, p.u_eps = (float(vals[i]) for i in (0, 1, 2, 11))
    for i in range(4):
        p.k_tra[i], p.k_alt[i] = float(vals[3 + i]), float(vals[7 + i])
    s = ffi.new(f"{t}[8]", [float(v) for v in BASE_STATE])
    r = ffi.new(f"{t}[10]", [float(v) for v in BASE_REF])
    w = ffi.new(f"{t}[2]", [float(v) for v in BASE_INP])
    out = ffi.new(f"{t}[8]", [cs.SENTINEL] * 8)
    null = ffi.NULL
    assert L.pvtol_controller(p, s, r, out) == OK
    out[0:8] = [cs.SENTINEL] * 8
    for args in ((null, s, r, out), (p, null, r, out), (p, s, null, out), (p, s, r, null)):
        assert L.pvtol_controller(*args) == PARAM
    for args in ((null, s, out), (p, null, out), (p, s, null)):
        assert L.pvtol_flat_state(*args) == PARAM
    for args in ((null, s, w, out), (p, null, w, out), (p, s, null, out), (p, s, w, null)):
        assert L.pvtol_dynamics(*args) == PARAM
    assert list(out) == [sentinel(lib)] * 8


def test_outputs_may_alias_inputs(libs: dict[str, cs.CLib]) -> None:
    c = libs["double"]
    ffi, L = c.ffi, c.lib
    ref = call1(c, BASE_PARAMS, BASE_STATE, BASE_REF, BASE_INP)
    pp = ffi.cast("pvtol_params *", ffi.from_buffer(BASE_PARAMS.copy()))
    for k, fn in (("ctrl", L.pvtol_controller), ("flat", L.pvtol_flat_state), ("dyn", L.pvtol_dynamics)):
        s = BASE_STATE.copy()
        ps = ffi.cast("double *", ffi.from_buffer(s, require_writable=True))
        r = ffi.cast("double *", ffi.from_buffer(BASE_REF.copy()))
        w = ffi.cast("double *", ffi.from_buffer(BASE_INP.copy()))
        args = {"ctrl": (pp, ps, r, ps), "flat": (pp, ps, ps), "dyn": (pp, ps, w, ps)}[k]
        assert fn(*args) == OK
        n = ref[k][1].size
        np.testing.assert_array_equal(s[:n], ref[k][1], err_msg=k)


def test_reentrant_from_threads(libs: dict[str, cs.CLib]) -> None:
    # cffi releases the GIL during the call, so these really run concurrently.
    c = libs["double"]
    smp = cs.random_samples(8, 2000, seed=7)
    serial = cs.call_batch(c, smp.params, smp.state, smp.ref, smp.inp)
    chunks = np.array_split(np.arange(len(smp)), 4)
    results: dict[int, dict[str, np.ndarray]] = {}

    def work(j: int) -> None:
        idx = chunks[j]
        results[j] = cs.call_batch(c, smp.params[idx], smp.state[idx], smp.ref[idx], smp.inp[idx])

    threads = [threading.Thread(target=work, args=(j,)) for j in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for key in ("codes", *FUNCS):
        np.testing.assert_array_equal(np.concatenate([results[j][key] for j in range(4)]), serial[key])


# -------------------------------------------------------------------------------------- hypothesis


def _numpy_ctrl(params: np.ndarray, state: np.ndarray, ref: np.ndarray) -> np.ndarray:
    with np.errstate(all="ignore"):
        p = Params(m=params[0], J=params[1], g=params[2], k_tra=tuple(params[3:7]), k_alt=tuple(params[7:11]))
        return np.asarray(numeric.control(p, state, ref))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    u_eps=st.one_of(st.just(0.0), st.floats(1e-300, 1e3), st.just(1e-6 * P0.hover_thrust)),
    steps=st.integers(-3, 3),
    sign=st.sampled_from([-1.0, 1.0]),
)
def test_thrust_at_and_near_u_eps(libs: dict[str, cs.CLib], u_eps: float, steps: int, sign: float) -> None:
    c = libs["double"]
    u = u_eps
    for _ in range(abs(steps)):
        u = float(np.nextafter(u, np.inf if steps > 0 else -np.inf))
    u = abs(u) * sign
    params = BASE_PARAMS.copy()
    params[11] = u_eps
    state = BASE_STATE.copy()
    state[6] = u
    got = call1(c, params, state, BASE_REF, BASE_INP)
    code, out = got["ctrl"]
    if abs(u) <= u_eps:
        assert code == SINGULAR
        assert_untouched(c, out)
    else:
        ref = _numpy_ctrl(params, state, BASE_REF)
        if np.all(np.isfinite(ref)):
            assert code == OK
            scale = cs.controller_scale(params[None], state[None], BASE_REF[None])[0]
            assert np.all(cs.scaled_error(out, ref, scale) <= 1e-12)
        else:  # |u| is a denormal above u_eps = 0: tau overflows, and that is reported, not passed on
            assert code == NONFINITE
            assert_untouched(c, out)
    # T and f have no 1/u: they are fine at the singularity.
    assert got["flat"][0] == OK and got["dyn"][0] == OK


finite = st.floats(allow_nan=False, allow_infinity=False)
# m, J, g must be normal numbers (a subnormal one is PVTOL_ERR_PARAM: test_subnormal_parameters).
positive = st.floats(min_value=float(np.finfo(np.float64).tiny), max_value=1.7e308, allow_nan=False,
                     allow_infinity=False)


@settings(max_examples=400, deadline=None)
@given(
    mjg=st.tuples(positive, positive, positive),
    gains=st.lists(finite, min_size=8, max_size=8),
    u_eps=st.floats(min_value=0.0, max_value=1.7e308),
    state=st.lists(finite, min_size=8, max_size=8),
    ref=st.lists(finite, min_size=10, max_size=10),
    inp=st.lists(finite, min_size=2, max_size=2),
)
def test_extreme_finite_values(libs: dict[str, cs.CLib], mjg: tuple[float, float, float], gains: list[float],
                               u_eps: float, state: list[float], ref: list[float], inp: list[float]) -> None:
    c = libs["double"]
    params = np.array([*mjg, *gains, u_eps])
    s, r, w = np.array(state), np.array(ref), np.array(inp)
    got = call1(c, params, s, r, w)
    # numeric.py as the reference; a plain namespace because Params would reject these arbitrary gains.
    p = SimpleNamespace(m=mjg[0], J=mjg[1], g=mjg[2], k_tra=tuple(gains[:4]), k_alt=tuple(gains[4:]))
    with np.errstate(all="ignore"):
        refs = {
            "flat": numeric.flat_state(p, s),  # type: ignore[arg-type]
            "dyn": numeric.dynamics(p, s, w),  # type: ignore[arg-type]
            "ctrl": numeric.control(p, s, r),  # type: ignore[arg-type]
        }
    for k in FUNCS:
        code, out = got[k]
        if k == "ctrl" and abs(s[6]) <= u_eps:
            assert code == SINGULAR
        elif np.all(np.isfinite(refs[k])):
            assert code == OK, (k, refs[k])
        else:
            assert code == NONFINITE, (k, refs[k])
        if code == OK:
            assert np.all(np.isfinite(out))
            with np.errstate(all="ignore"):
                scale = {"flat": cs.flat_scale(params[None], s[None]),
                         "dyn": cs.dynamics_scale(params[None], s[None], w[None]),
                         "ctrl": cs.controller_scale(params[None], s[None], r[None])}[k][0]
                err = cs.scaled_error(out, refs[k], scale)
            # Where the term scale itself overflows there is no meaningful error measure, only finiteness.
            assert np.all((err <= 1e-12) | ~np.isfinite(scale)), (k, out, refs[k], err)
        else:
            assert_untouched(c, out)
