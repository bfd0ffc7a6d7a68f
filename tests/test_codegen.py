"""The generated C library: files, determinism, strict compilation, and equality with the references.

The library is compiled with gcc using exactly the promised flags and called through cffi. Accuracy uses the
error measure of ``tests/_c_support.py``: relative error, with an absolute floor of FLOOR = 1e-3 times the
term scale S of each output (S = the formula with every term made non-negative; a double evaluation of ~20
operations has a rounding error of at most ~20 eps S = 4.4e-15 S, so at the floor 1e-12 leaves a margin).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from pvtol_sym.codegen import library as codegen
from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import casadi_model

from . import _c_support as cs

N_VEHICLES, PER_VEHICLE = 200, 500  # 1e5 samples
TOL_DOUBLE = 1e-12
#: Float build: error bound 1e-6 S (about 17 float epsilons) on float-rounded inputs; measured ~3e-7 S.
TOL_FLOAT_ABS = 1e-6
KEYS = ("ctrl", "flat", "dyn")


def _have_gcc() -> bool:
    try:
        codegen.find_compiler("gcc")
    except Exception:
        return False
    return True


if not _have_gcc():  # pragma: no cover - CI has gcc
    pytest.skip("gcc is not installed", allow_module_level=True)


@pytest.fixture(scope="module")
def gen_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("gen") / "c"
    codegen.write_library(Params(), out)
    return out


@pytest.fixture(scope="module")
def clib(gen_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> cs.CLib:
    return cs.build_and_load(gen_dir, tmp_path_factory.mktemp("build"))


@pytest.fixture(scope="module")
def clib_float(gen_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> cs.CLib:
    return cs.build_and_load(gen_dir, tmp_path_factory.mktemp("buildf"), float_build=True)


@pytest.fixture(scope="module")
def samples() -> cs.Samples:
    return cs.random_samples(N_VEHICLES, PER_VEHICLE, seed=20261214)


@pytest.fixture(scope="module")
def c_results(clib: cs.CLib, samples: cs.Samples) -> dict[str, np.ndarray]:
    return cs.call_batch(clib, samples.params, samples.state, samples.ref, samples.inp)


@pytest.fixture(scope="module")
def scales(samples: cs.Samples) -> dict[str, np.ndarray]:
    return {
        "ctrl": cs.controller_scale(samples.params, samples.state, samples.ref),
        "flat": cs.flat_scale(samples.params, samples.state),
        "dyn": cs.dynamics_scale(samples.params, samples.state, samples.inp),
    }


# ------------------------------------------------------------------------------------------------- files


def test_library_files_and_api(gen_dir: Path) -> None:
    assert sorted(p.name for p in gen_dir.iterdir()) == sorted(codegen.LIBRARY_FILES)
    header = (gen_dir / "pvtol_controller.h").read_text()
    assert cs.error_codes(gen_dir / "pvtol_controller.h") == {
        "PVTOL_OK": 0, "PVTOL_ERR_SINGULAR": 1, "PVTOL_ERR_NONFINITE": 2, "PVTOL_ERR_PARAM": 3,
    }
    flat = " ".join(header.split())
    for decl in (
        "int pvtol_controller(const pvtol_params *p, const pvtol_real state[8], const pvtol_real ref[10], "
        "pvtol_real out[2]);",
        "int pvtol_flat_state(const pvtol_params *p, const pvtol_real state[8], pvtol_real xi[8]);",
        "int pvtol_dynamics(const pvtol_params *p, const pvtol_real state[8], const pvtol_real input[2], "
        "pvtol_real dstate[8]);",
        "typedef double pvtol_real;",
    ):
        assert decl in flat
    for name, text in ((p.name, p.read_text()) for p in gen_dir.iterdir()):
        assert "main(" not in text, name  # the library holds no program
        assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(", text), name  # no heap
        assert str(gen_dir) not in text and "/tmp" not in text and "/home" not in text, name
    # The only statics are functions (no mutable or constant tables left from CasADi's metadata).
    kernels = (gen_dir / "pvtol_casadi_kernels.h").read_text()
    statics = re.findall(r"^static .*$", kernels, flags=re.M)
    assert statics and all(re.match(r"static (int|casadi_real) casadi_\w+\(", s) for s in statics), statics
    assert "CasADi " + ca.CasadiMeta.version() in kernels


def test_regeneration_is_byte_identical(gen_dir: Path, tmp_path: Path) -> None:
    # Once more in this process and once in a fresh interpreter through the command line.
    again = tmp_path / "again"
    codegen.write_library(Params(), again)
    cli = tmp_path / "cli"
    subprocess.run([sys.executable, "-m", "pvtol_sym", "codegen", "--out", str(cli)], check=True,
                   capture_output=True, cwd=Path(__file__).resolve().parents[1])
    for name in codegen.LIBRARY_FILES:
        ref = (gen_dir / name).read_bytes()
        assert (again / name).read_bytes() == ref, name
        assert (cli / name).read_bytes() == ref, name


def test_kernels_are_casadis_code(gen_dir: Path) -> None:
    # Every kernel body line is a line of CasADi's own output once the math calls get their names back
    # (pvtol_cg_sin -> sin): the trimming drops, it does not rewrite.
    raw = set(codegen.casadi_source().splitlines())
    text = (gen_dir / "pvtol_casadi_kernels.h").read_text()
    kernels = text.splitlines()
    start = kernels.index("/* pvtol_cg_controller:(state[8],ref[10],p[11],rcp[2])->(out[2]) */")
    body = [ln for ln in kernels[start:] if ln.startswith("  ") and "(void)" not in ln]
    assert len(body) > 100
    assert all(re.sub(r"\bpvtol_cg_(\w+)\(", r"\1(", ln) in raw for ln in body)
    # The float build calls sinf and cosf by name: no math call is left to <tgmath.h> or to a double.
    calls = set(re.findall(r"\b([a-z_]\w*)\(", "\n".join(body)))
    assert calls == {"pvtol_cg_sin", "pvtol_cg_cos", "casadi_sq"}, calls
    for f in ("sin", "cos"):
        assert f"#define pvtol_cg_{f} {f}f" in text and f"#define pvtol_cg_{f} {f}\n" in text
    # The divisions by m and J became products with the reciprocals; the one by u stays.
    assert len(re.findall(r"/a\d+\)", "\n".join(body))) == 1


def test_unmapped_math_call_fails_loudly() -> None:
    raw = codegen.casadi_source().replace("=sin(", "=sincos_unknown(", 1)
    with pytest.raises(RuntimeError, match="does not map"):
        codegen.kernels_source(raw)


def test_kernel_shape_check_fails_loudly() -> None:
    with pytest.raises(RuntimeError, match="entry points"):
        codegen.kernels_source("/* not CasADi output */\n")


def test_default_params_header(gen_dir: Path) -> None:
    text = (gen_dir / "pvtol_params_default.h").read_text()
    p = Params()
    init = text.split("#define PVTOL_PARAMS_DEFAULT \\")[1]
    nums = [float(x) for x in re.findall(r"[-+]?\d+\.\d*(?:e[-+]?\d+)?", init)]
    assert nums == [p.m, p.J, p.g, *p.k_tra, *p.k_alt, 1e-6 * (p.m * p.g)]


@pytest.mark.parametrize("float_build", [False, True], ids=["double", "float"])
def test_compiles_strict_with_libm_only_and_no_globals(gen_dir: Path, tmp_path: Path, float_build: bool) -> None:
    obj = tmp_path / "pvtol.o"
    flags = [*codegen.STRICT_CFLAGS, *(["-DPVTOL_FLOAT"] if float_build else [])]
    # Extra warnings that would reveal hidden double arithmetic in the float build or sloppy prototypes.
    extra = ["-Wconversion", "-Wdouble-promotion", "-Wshadow", "-Wstrict-prototypes", "-Wmissing-prototypes"]
    subprocess.run(["gcc", *flags, *extra, "-c", str(gen_dir / "pvtol_controller.c"), "-o", str(obj)],
                   check=True, capture_output=True, text=True)
    nm = subprocess.run(["nm", str(obj)], check=True, capture_output=True, text=True).stdout
    kinds = {(ln.split()[-2], ln.split()[-1]) for ln in nm.splitlines() if ln.strip()}
    exported = {name for kind, name in kinds if kind == "T"}
    assert exported == {"pvtol_controller", "pvtol_flat_state", "pvtol_dynamics"}
    # No writable data at all (D/d/B/b/C = initialised or zeroed globals and statics): re-entrant.
    assert not {name for kind, name in kinds if kind in "DdBbCG"}
    undefined = {name for kind, name in kinds if kind == "U"}
    libm = {"sin", "cos", "sincos", "sinf", "cosf", "sincosf"}
    assert undefined <= libm, undefined
    # Links into a program with -lm and nothing else.
    main = tmp_path / "main.c"
    main.write_text('#include "pvtol_controller.h"\nint main(void) { pvtol_real o[2] = {0, 0};\n'
                    "  return pvtol_controller(0, 0, 0, o) == PVTOL_ERR_PARAM ? 0 : 1; }\n")
    exe = tmp_path / "main"
    subprocess.run(["gcc", *flags, "-I", str(gen_dir), str(main), str(obj), "-o", str(exe), "-lm"],
                   check=True, capture_output=True)
    assert subprocess.run([str(exe)], check=False).returncode == 0


# ---------------------------------------------------------------------------------------------- accuracy


def test_random_samples_all_succeed(c_results: dict[str, np.ndarray], samples: cs.Samples) -> None:
    assert len(samples) == 100_000
    assert np.all(c_results["codes"] == 0)
    for k in KEYS:
        assert np.all(np.isfinite(c_results[k]))


def _check(c: np.ndarray, r: np.ndarray, scale: np.ndarray, tol: float, label: str) -> float:
    err = cs.scaled_error(c, r, scale)
    worst = float(err.max())
    i = np.unravel_index(int(err.argmax()), err.shape)
    assert worst <= tol, f"{label}: max error {worst:.3g} at sample {i[0]} component {i[1]}"
    return worst


def test_equal_to_numpy_reference(c_results: dict[str, np.ndarray], samples: cs.Samples,
                                  scales: dict[str, np.ndarray]) -> None:
    ref = cs.numpy_reference(samples)
    for k in KEYS:
        _check(c_results[k], ref[k], scales[k], TOL_DOUBLE, f"C vs numpy ({k})")


def test_equal_to_independent_sympy_derivation(c_results: dict[str, np.ndarray], samples: cs.Samples,
                                   scales: dict[str, np.ndarray]) -> None:
    ref = cs.sympy_reference(samples.params, samples.state, samples.ref, samples.inp)
    for k in KEYS:
        _check(c_results[k], ref[k], scales[k], TOL_DOUBLE, f"C vs SymPy ({k})")


def test_equal_to_the_package_derivation(c_results: dict[str, np.ndarray], samples: cs.Samples,
                                        scales: dict[str, np.ndarray]) -> None:
    # pvtol_sym.symbolic.derivation: eqs (4)-(6) differentiated, (20) solved, T of (24); lambdified to numpy.
    ref = cs.derivation_reference(samples.params, samples.state, samples.ref, samples.inp)
    for k in KEYS:
        _check(c_results[k], ref[k], scales[k], TOL_DOUBLE, f"C vs pvtol_sym.symbolic.derivation ({k})")


def test_equal_to_casadi_function(c_results: dict[str, np.ndarray], samples: cs.Samples,
                                  scales: dict[str, np.ndarray]) -> None:
    n = len(samples)
    p = samples.params[:, :11].T
    funcs = {
        "ctrl": (casadi_model.controller_function(), (samples.state.T, samples.ref.T, p)),
        "flat": (casadi_model.flat_state_function(), (samples.state.T, p)),
        "dyn": (casadi_model.dynamics_function(), (samples.state.T, samples.inp.T, p)),
    }
    for k, (f, args) in funcs.items():
        ref = np.asarray(f.map(n)(*args)).T
        _check(c_results[k], ref, scales[k], TOL_DOUBLE, f"C vs CasADi Function ({k})")


def test_float_build_accuracy(clib_float: cs.CLib, samples: cs.Samples) -> None:
    # Compare on float-rounded inputs, so the measure is the library's own error, not input rounding.
    P, S, R, W = (a.astype(np.float32).astype(np.float64)
                  for a in (samples.params, samples.state, samples.ref, samples.inp))
    res = cs.call_batch(clib_float, P, S, R, W)
    assert np.all(res["codes"] == 0)
    ref = cs.sympy_reference(P, S, R, W)
    scale = {"ctrl": cs.controller_scale(P, S, R), "flat": cs.flat_scale(P, S), "dyn": cs.dynamics_scale(P, S, W)}
    for k in KEYS:
        worst = float(np.max(np.abs(res[k] - ref[k]) / scale[k]))
        assert worst <= TOL_FLOAT_ABS, f"float build ({k}): |c - r| / S = {worst:.3g}"


def test_error_against_exact_arithmetic(c_results: dict[str, np.ndarray], samples: cs.Samples,
                                        scales: dict[str, np.ndarray]) -> None:
    # The SymPy derivation evaluated with 40-digit mpmath on the same double inputs is exact for our
    # purpose: the C controller's own rounding error must be a few eps S (bound ~20 eps S = 4.4e-15 S).
    import mpmath
    import sympy as sp

    ctrl, _, _, syms = cs._sympy_model()
    f = sp.lambdify(syms, ctrl, modules="mpmath")
    idx = np.random.default_rng(3).choice(len(samples), 300, replace=False)
    worst = 0.0
    with mpmath.workdps(40):
        for i in idx:
            args = [mpmath.mpf(float(v)) for v in
                    (*samples.state[i], *samples.ref[i], *samples.params[i, :11], *samples.inp[i])]
            exact = np.array([float(v) for v in f(*args)])
            worst = max(worst, float(np.max(np.abs(c_results["ctrl"][i] - exact) / scales["ctrl"][i])))
    print(f"C controller vs 40-digit arithmetic: max |c - exact| / S = {worst:.3g}")
    assert worst <= 20 * np.finfo(float).eps, worst


def test_stage_in_the_pipeline(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # The "c" stage inside generate.regenerate, run alone (the other stages belong to other modules).
    from pvtol_sym.outputs import generate

    monkeypatch.setattr(generate, "stages", lambda: [generate.Stage("c", codegen.run_stage)])
    out = tmp_path / "generated"
    lines = generate.regenerate(out, Params(), log=lambda _: None)
    assert len(lines) == 1 and lines[0].startswith("c ")
    manifest = (out / "MANIFEST.json").read_text()
    for name in codegen.LIBRARY_FILES:
        assert (out / "c" / name).is_file()
        assert f'"c/{name}"' in manifest


@pytest.mark.skipif(shutil.which("g++") is None, reason="g++ is not installed")
def test_header_is_usable_from_cpp(gen_dir: Path, tmp_path: Path) -> None:
    # Many firmware projects are C++: the header must compile as C++ and link against the C object.
    obj = tmp_path / "pvtol.o"
    subprocess.run(["gcc", *codegen.STRICT_CFLAGS, "-c", str(gen_dir / "pvtol_controller.c"), "-o", str(obj)],
                   check=True, capture_output=True)
    src = tmp_path / "main.cpp"
    src.write_text('#include "pvtol_controller.h"\n#include "pvtol_params_default.h"\n'
                   "int main() {\n  const pvtol_params p = PVTOL_PARAMS_DEFAULT;\n"
                   "  pvtol_real s[8] = {0, 0, 0, 0, 0, 0, p.m * p.g, 0};\n  pvtol_real r[10] = {-1, 1.5};\n"
                   "  pvtol_real out[2];\n  return pvtol_controller(&p, s, r, out) == PVTOL_OK ? 0 : 1;\n}\n")
    exe = tmp_path / "main"
    subprocess.run(["g++", "-std=c++11", "-pedantic", "-Wall", "-Wextra", "-Werror", "-I", str(gen_dir), str(src),
                    str(obj), "-o", str(exe), "-lm"], check=True, capture_output=True)
    assert subprocess.run([str(exe)], check=False).returncode == 0


@pytest.mark.parametrize("flag", ["-ffast-math", "-ffinite-math-only"])
def test_refuses_finite_math(gen_dir: Path, tmp_path: Path, flag: str) -> None:
    # Under finite-math the NaN/inf guards would silently compile to nothing: the build must fail instead.
    proc = subprocess.run(["gcc", "-std=c99", "-O2", flag, "-c", str(gen_dir / "pvtol_controller.c"),
                           "-o", str(tmp_path / "x.o")], capture_output=True, text=True, check=False)
    assert proc.returncode != 0 and "needs IEEE NaN and infinity" in proc.stderr
