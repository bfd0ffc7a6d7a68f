"""Shared helpers of the C-library tests: build, bind with cffi, sample inputs, reference values, errors.

Error measure (used by every accuracy assertion): for an output component with reference value ``r`` and
*term scale* ``S`` (the same formula evaluated with every term replaced by its absolute value, so
``S >= |r|``; see :func:`controller_scale`), the error of a value ``c`` is

    err = |c - r| / max(|r|, FLOOR * S)

i.e. a relative error, except that when cancellation makes ``|r|`` smaller than ``FLOOR * S`` the denominator
is that absolute floor: below it the last bits of ``r`` are rounding noise of the terms, not signal.
"""

from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import sympy as sp

from pvtol_sym.codegen import library as codegen
from pvtol_sym.core.params import Params

Array = npt.NDArray[np.float64]

#: Absolute floor of the error measure, as a fraction of the term scale S.
FLOOR = 1e-3
#: Output sentinel: written into every output buffer before a call, to check "out untouched on error".
#: A power of two, so it is exact in float too.
SENTINEL = -(2.0**100)
PARAM_FIELDS = ("m", "J", "g", *(f"k_tra[{i}]" for i in range(4)), *(f"k_alt[{i}]" for i in range(4)), "u_eps")
HERE = Path(__file__).resolve().parent
HARNESS = HERE / "c" / "harness.c"


def error_codes(header: Path) -> dict[str, int]:
    """The ``#define PVTOL_* <int>`` constants of the header."""
    text = header.read_text()
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"#define (PVTOL_\w+) (\d+)", text)}


@dataclass
class CLib:
    """A compiled library bound with cffi (ABI mode), plus the dtype of its ``pvtol_real``."""

    ffi: Any
    lib: Any
    real: type[np.floating[Any]]

    @property
    def ctype(self) -> str:
        return "float" if self.real is np.float32 else "double"


def build_and_load(src: Path, out_dir: Path, *, float_build: bool = False, extra_sources: tuple[Path, ...] = ()
                   ) -> CLib:
    """Compile the library in ``src`` (plus ``extra_sources``) with the strict flags and bind it with cffi."""
    import cffi

    define = ("-DPVTOL_FLOAT",) if float_build else ()
    name = "libpvtol_float.so" if float_build else "libpvtol.so"
    so = codegen.compile_library(src, out_dir / name, flags=(*codegen.STRICT_CFLAGS, *define),
                                 extra_sources=extra_sources)
    # Bind from the real header (preprocessed), so the binding cannot drift from the declarations.
    cdef = subprocess.run(
        ["gcc", "-E", "-P", *define, "-x", "c", str(src / "pvtol_controller.h")],
        capture_output=True, text=True, check=True,
    ).stdout
    ffi = cffi.FFI()
    ffi.cdef(cdef)
    return CLib(ffi, ffi.dlopen(str(so)), np.float32 if float_build else np.float64)


# ----------------------------------------------------------------------------------------------- sampling


def _hurwitz_gains(rng: np.random.Generator, n: int) -> Array:
    # Gains of (s + p1)(s + p2)(s^2 + 2 z w s + w^2) with p, w log-uniform in [0.1, 10]: Hurwitz by
    # construction and spread over several decades, as Params requires.
    p1, p2, w = (10 ** rng.uniform(-1, 1, n) for _ in range(3))
    zeta = rng.uniform(0.2, 1.0, n)
    out = np.empty((n, 4))
    for i in range(n):
        c = np.polymul(np.polymul([1, p1[i]], [1, p2[i]]), [1, 2 * zeta[i] * w[i], w[i] ** 2])
        out[i] = c[::-1][:4]  # [k1, k2, k3, k4] = coefficients of s^0 .. s^3
    return out


@dataclass
class Samples:
    """``n_vehicles`` random vehicles, ``per_vehicle`` random states/references/inputs each."""

    params: Array  # (N, 12): m, J, g, k_tra(4), k_alt(4), u_eps
    state: Array  # (N, 8)
    ref: Array  # (N, 10)
    inp: Array  # (N, 2)
    vehicle: npt.NDArray[np.int64]  # (N,) index of the vehicle of each sample
    vehicles: list[Params]

    def __len__(self) -> int:
        return int(self.state.shape[0])


def random_samples(n_vehicles: int, per_vehicle: int, seed: int) -> Samples:
    """Seeded samples over wide ranges (the ranges are the ones stated in docs/c-api.md).

    m in [1e-2, 1e2] kg, J in [1e-3, 1e2] kg m^2, g in [0.5, 30] m/s^2 (log-uniform); Hurwitz gains over
    four decades; u_eps = 1e-6 m g; |u| log-uniform from 1.001 u_eps to 100 m g with either sign; theta in
    [-20, 20] rad, theta' in [-50, 50] rad/s, u' in [-100, 100] m g per s; positions to 1e3 m, velocities
    to 1e2 m/s; reference derivatives to 1e2, 1e3, 1e4; inputs u'' to 1e3 m g, tau to 1e3 J.
    """
    rng = np.random.default_rng(seed)
    m = 10 ** rng.uniform(-2, 2, n_vehicles)
    J = 10 ** rng.uniform(-3, 2, n_vehicles)
    g = 10 ** rng.uniform(np.log10(0.5), np.log10(30), n_vehicles)
    kt, ka = _hurwitz_gains(rng, n_vehicles), _hurwitz_gains(rng, n_vehicles)
    vehicles = [Params(m=m[i], J=J[i], g=g[i], k_tra=tuple(kt[i]), k_alt=tuple(ka[i])) for i in range(n_vehicles)]
    veh = np.repeat(np.arange(n_vehicles), per_vehicle)
    n = veh.size
    mg = (m * g)[veh]
    eps = 1e-6 * mg
    params = np.column_stack([m[veh], J[veh], g[veh], kt[veh], ka[veh], eps])
    u = np.exp(rng.uniform(np.log(1.001 * eps), np.log(100 * mg))) * rng.choice([-1.0, 1.0], n)
    state = np.column_stack([
        rng.uniform(-1e3, 1e3, n), rng.uniform(-1e2, 1e2, n), rng.uniform(-1e3, 1e3, n), rng.uniform(-1e2, 1e2, n),
        rng.uniform(-20, 20, n), rng.uniform(-50, 50, n), u, rng.uniform(-100, 100, n) * mg,
    ])
    lim = np.array([1e3, 1e3, 1e2, 1e2, 1e2, 1e2, 1e3, 1e3, 1e4, 1e4])
    ref = rng.uniform(-1, 1, (n, 10)) * lim
    inp = np.column_stack([rng.uniform(-1e3, 1e3, n) * mg, rng.uniform(-1e3, 1e3, n) * J[veh]])
    return Samples(params, state, ref, inp, veh, vehicles)


# ------------------------------------------------------------------------------------------------ edge set


def edge_records() -> Array:
    """(M, 32) records (params 12, state 8, ref 10, input 2) of the edge set: NaN, +-inf, 0, -1, +-1e300
    and the smallest denormal in every position; thrust at and around u_eps; 400 rows of extreme magnitudes.
    """
    p0 = Params()
    base = np.concatenate([
        [p0.m, p0.J, p0.g, *p0.k_tra, *p0.k_alt, 1e-6 * p0.hover_thrust],
        [0.3, -0.2, 1.1, 0.4, 0.25, -0.3, 1.2 * p0.hover_thrust, 0.7],
        [-1.0, 1.5, 0.1, -0.1, 0.2, 0.05, 0.0, 0.01, 0.3, -0.2],
        [0.5, -0.05],
    ])
    rows = [base]
    for i in range(32):
        for v in (np.nan, np.inf, -np.inf, 0.0, -1.0, 1e300, -1e300, 5e-324):
            r = base.copy()
            r[i] = v
            rows.append(r)
    eps = base[11]
    for u in (0.0, eps, -eps, np.nextafter(eps, 1), np.nextafter(eps, 0), 2 * eps, 5e-324):
        r = base.copy()
        r[18] = u
        rows.append(r)
        r = r.copy()
        r[11] = 0.0
        rows.append(r)
    rng = np.random.default_rng(99)
    ext = rng.choice([1e-300, 1e-150, 1.0, 1e150, 1e300], size=(400, 32)) * rng.choice([-1.0, 1.0], (400, 32))
    ext[:, 0:3] = np.abs(ext[:, 0:3])
    ext[:, 11] = np.abs(ext[:, 11])
    rows.extend(ext)
    return np.array(rows)


# ------------------------------------------------------------------------------------------------ calling


def call_batch(c: CLib, params: Array, state: Array, ref: Array, inp: Array) -> dict[str, Array]:
    """Call the three functions on every row; outputs are pre-filled with :data:`SENTINEL`.

    Returns codes ``(N, 3)`` (controller, flat_state, dynamics) and outputs ``ctrl (N, 2)``, ``flat (N, 8)``,
    ``dyn (N, 8)`` as float64.
    """
    real = c.real
    n = state.shape[0]
    with np.errstate(over="ignore"):  # a float build sees a huge double as +-inf, which is what C would do
        P = np.ascontiguousarray(params, dtype=real)
        S = np.ascontiguousarray(state, dtype=real)
        R = np.ascontiguousarray(ref, dtype=real)
        W = np.ascontiguousarray(inp, dtype=real)
    out_c = np.full((n, 2), SENTINEL, dtype=np.float64).astype(real)
    out_f = np.full((n, 8), SENTINEL, dtype=np.float64).astype(real)
    out_d = np.full((n, 8), SENTINEL, dtype=np.float64).astype(real)
    codes = np.empty((n, 3), dtype=np.int64)
    ffi, lib = c.ffi, c.lib
    pp = ffi.cast("pvtol_params *", ffi.from_buffer(P))
    ps, pr, pw = (ffi.cast(f"{c.ctype} *", ffi.from_buffer(a)) for a in (S, R, W))
    oc, of, od = (ffi.cast(f"{c.ctype} *", ffi.from_buffer(a, require_writable=True)) for a in (out_c, out_f, out_d))
    ctrl, flat, dyn = lib.pvtol_controller, lib.pvtol_flat_state, lib.pvtol_dynamics
    for i in range(n):
        codes[i, 0] = ctrl(pp + i, ps + 8 * i, pr + 10 * i, oc + 2 * i)
        codes[i, 1] = flat(pp + i, ps + 8 * i, of + 8 * i)
        codes[i, 2] = dyn(pp + i, ps + 8 * i, pw + 2 * i, od + 8 * i)
    return {"codes": codes, "ctrl": out_c.astype(np.float64), "flat": out_f.astype(np.float64),
            "dyn": out_d.astype(np.float64)}


# ------------------------------------------------------------------------------------------ references


def split_params(params: Array) -> tuple[Array, ...]:
    """Columns of a (N, 12) parameter array: m, J, g, k_tra (N, 4), k_alt (N, 4), u_eps."""
    return params[:, 0], params[:, 1], params[:, 2], params[:, 3:7], params[:, 7:11], params[:, 11]


def numpy_reference(samples: Samples, state: Array | None = None, ref: Array | None = None,
                    inp: Array | None = None) -> dict[str, Array]:
    """pvtol_sym.dynamics.numeric per vehicle (it takes one Params at a time)."""
    from pvtol_sym.dynamics import numeric

    s = samples.state if state is None else state
    r = samples.ref if ref is None else ref
    w = samples.inp if inp is None else inp
    out = {"ctrl": np.empty((len(s), 2)), "flat": np.empty((len(s), 8)), "dyn": np.empty((len(s), 8))}
    for k, p in enumerate(samples.vehicles):
        idx = samples.vehicle == k
        with np.errstate(all="ignore"):
            out["ctrl"][idx] = numeric.control(p, s[idx], r[idx])
            out["flat"][idx] = numeric.flat_state(p, s[idx])
            out["dyn"][idx] = numeric.dynamics(p, s[idx], w[idx])
    return out


def _sympy_model() -> tuple[list[sp.Expr], list[sp.Expr], list[sp.Expr], tuple[sp.Symbol, ...]]:
    """An independent SymPy derivation from eqs (4)-(6): differentiate, substitute, solve for [u'', tau]."""
    t = sp.Symbol("t")
    m, J, g = sp.symbols("m J g", positive=True)
    TH, U = sp.Function("TH")(t), sp.Function("U")(t)
    xs = sp.symbols("x dx z dz th dth u du")
    x, dx, z, dz, th, dth, u, du = xs
    ddu, tau, v1, v2 = sp.symbols("ddu tau v1 v2")
    acc = [-U * sp.sin(TH) / m, U * sp.cos(TH) / m - g]  # eqs (4), (5)
    jerk = [sp.diff(a, t) for a in acc]
    snap = [sp.diff(j, t) for j in jerk]
    # Highest derivatives first; theta'' = tau / J is eq (6).
    subs = [(sp.Derivative(TH, (t, 2)), tau / J), (sp.Derivative(U, (t, 2)), ddu),
            (sp.Derivative(TH, t), dth), (sp.Derivative(U, t), du), (TH, th), (U, u)]
    acc_s, jerk_s, snap_s = ([sp.simplify(e.subs(subs)) for e in es] for es in (acc, jerk, snap))
    sol = sp.solve([snap_s[0] - v1, snap_s[1] - v2], [ddu, tau], dict=True)[0]
    flat = [x, z, dx, dz, acc_s[0], acc_s[1], jerk_s[0], jerk_s[1]]
    kt = sp.symbols("kt0:4")
    ka = sp.symbols("ka0:4")
    r = sp.symbols("r0:10")
    e = [flat[i] - r[i] for i in range(8)]
    vx = r[8] - sum(kt[i] * e[2 * i] for i in range(4))
    vz = r[9] - sum(ka[i] * e[2 * i + 1] for i in range(4))
    ctrl = [sol[ddu].subs({v1: vx, v2: vz}), sol[tau].subs({v1: vx, v2: vz})]
    dyn = [dx, acc_s[0], dz, acc_s[1], dth, tau / J, du, ddu]
    syms = (*xs, *r, m, J, g, *kt, *ka, ddu, tau)
    return ctrl, flat, dyn, syms


def sympy_reference(params: Array, state: Array, ref: Array, inp: Array) -> dict[str, Array]:
    """The SymPy derivation lambdified to numpy, evaluated on every row."""
    ctrl, flat, dyn, syms = _sympy_model()
    cols = [*state.T, *ref.T, *params[:, :11].T, *inp.T]
    n = state.shape[0]
    out = {}
    for key, exprs in (("ctrl", ctrl), ("flat", flat), ("dyn", dyn)):
        f = sp.lambdify(syms, exprs, modules="numpy")
        with np.errstate(all="ignore"):
            vals = f(*cols)
        out[key] = np.column_stack([np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in vals])
    return out


# ----------------------------------------------------------------------------------------- error scale


def _abs_flat(m: Array, g: Array, s: Array) -> Array:
    adx, az, sn, cs = np.abs(s[:, 1]), np.abs(s[:, 3]), np.abs(np.sin(s[:, 4])), np.abs(np.cos(s[:, 4]))
    dth, u, du = np.abs(s[:, 5]), np.abs(s[:, 6]), np.abs(s[:, 7])
    return np.column_stack([
        np.abs(s[:, 0]), np.abs(s[:, 2]), adx, az, u * sn / m, u * cs / m + g,
        (du * sn + u * dth * cs) / m, (du * cs + u * dth * sn) / m,
    ])


def flat_scale(params: Array, state: Array) -> Array:
    """Term scale S of each flat-state component (see the module docstring)."""
    m, _, g, *_ = split_params(params)
    with np.errstate(over="ignore", invalid="ignore"):  # an overflowing scale is inf: "no measure here"
        return _abs_flat(m, g, state)


def controller_scale(params: Array, state: Array, ref: Array) -> Array:
    """Term scale S of ``[u'', tau]``: the corrected eq (87) with every term made non-negative."""
    with np.errstate(over="ignore", invalid="ignore"):
        return _controller_scale(params, state, ref)


def _controller_scale(params: Array, state: Array, ref: Array) -> Array:
    m, J, g, kt, ka, _ = split_params(params)
    af = _abs_flat(m, g, state)
    ae = af + np.abs(ref[:, :8])
    v1 = np.abs(ref[:, 8]) + np.sum(np.abs(kt) * ae[:, 0::2], axis=1)
    v2 = np.abs(ref[:, 9]) + np.sum(np.abs(ka) * ae[:, 1::2], axis=1)
    sn, cs = np.abs(np.sin(state[:, 4])), np.abs(np.cos(state[:, 4]))
    dth, u, du = np.abs(state[:, 5]), np.abs(state[:, 6]), np.abs(state[:, 7])
    f1 = 2 * du * dth * cs + u * dth**2 * sn
    f2 = 2 * du * dth * sn + u * dth**2 * cs
    a1, a2 = m * v1 + f1, m * v2 + f2
    return np.column_stack([sn * a1 + cs * a2, J * (cs * a1 + sn * a2) / u])


def dynamics_scale(params: Array, state: Array, inp: Array) -> Array:
    """Term scale S of the dynamics."""
    m, J, g, *_ = split_params(params)
    with np.errstate(over="ignore", invalid="ignore"):
        af = _abs_flat(m, g, state)
        return np.column_stack([af[:, 2], af[:, 4], af[:, 3], af[:, 5], np.abs(state[:, 5]),
                                np.abs(inp[:, 1]) / J, np.abs(state[:, 7]), np.abs(inp[:, 0])])


def scaled_error(c: Array, r: Array, scale: Array) -> Array:
    """``|c - r| / max(|r|, FLOOR * S)`` elementwise (0 where both are exactly equal)."""
    den = np.maximum(np.abs(r), FLOOR * scale)
    diff = np.abs(c - r)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(diff == 0, 0.0, diff / den)


def derivation_reference(params: Array, state: Array, ref: Array, inp: Array) -> dict[str, Array]:
    """The lead's SymPy derivation (:func:`pvtol_sym.symbolic.derivation.derive`) lambdified to numpy.

    Controller: the linearising feedback (20) with ``u_l = q_d'''' - K (T - xi_d)`` (the flat reading, with
    the fourth-derivative feed-forward the C API takes); T of eq (24); the extended vector field.
    """
    from pvtol_sym.symbolic.derivation import derive
    from pvtol_sym.symbolic.model import GAIN_SYMBOLS, INPUTS, LINEAR_INPUTS, STATE, J, g, m, th2, vector_field

    d = derive()
    err = d.T - d.ref
    ul = {LINEAR_INPUTS[0]: d.ref4[0] - (d.K1 * err[0::2, :])[0],
          LINEAR_INPUTS[1]: d.ref4[1] - (d.K2 * err[1::2, :])[0]}
    ctrl = list(d.feedback.subs(ul, simultaneous=True))
    f = vector_field()
    u2, tau = INPUTS
    dyn = [f[s].subs(th2, tau / J) for s in STATE]
    k = [GAIN_SYMBOLS[f"K{i}{j}"] for j in (1, 2) for i in range(1, 5)]
    syms = [*STATE, *d.ref, *d.ref4, m, J, g, *k, u2, tau]
    cols = [*state.T, *ref.T, *params[:, :11].T, *inp.T]
    n = state.shape[0]
    out = {}
    for key, exprs in (("ctrl", ctrl), ("flat", list(d.T)), ("dyn", dyn)):
        fn = sp.lambdify(syms, exprs, modules="numpy")
        with np.errstate(all="ignore"):
            vals = fn(*cols)
        out[key] = np.column_stack([np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in vals])
    return out


# ------------------------------------------------------------------------------------------- harness runs


def harness_records(n_vehicles: int, per_vehicle: int, seed: int, *, float_build: bool = False) -> Array:
    """(N, 32) records for ``tests/c/harness.c``: seeded random samples followed by :func:`edge_records`.

    For the float build the values are rounded to float first (an out-of-range double -> float conversion
    is itself undefined behaviour in C).
    """
    smp = random_samples(n_vehicles, per_vehicle, seed=seed)
    rec = np.vstack([np.column_stack([smp.params, smp.state, smp.ref, smp.inp]), edge_records()])
    if float_build:
        with np.errstate(over="ignore"):
            rec = rec.astype(np.float32).astype(np.float64)
    return rec


def run_harness(exe: Path, rec: Array, tmp: Path, wrapper: list[str] | None = None) -> Array:
    """Run a harness build (optionally under ``wrapper``, e.g. valgrind or qemu) on ``rec``: (N, 21) results.

    Columns: the three return codes, out[2], xi[8], dstate[8] (outputs pre-filled with :data:`SENTINEL`).
    """
    data = np.concatenate([[float(len(rec)), SENTINEL], rec.ravel()]).astype("<f8")
    infile = tmp / "in.bin"
    infile.write_bytes(data.tobytes())
    with open(infile, "rb") as fin:
        proc = subprocess.run([*(wrapper or []), str(exe)], stdin=fin, capture_output=True, check=False)
    assert proc.returncode == 0, proc.stderr.decode(errors="replace")[-4000:]
    out = np.frombuffer(proc.stdout, dtype="<f8")
    assert out.size == 21 * len(rec)
    return out.reshape(len(rec), 21)
