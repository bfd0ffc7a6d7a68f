"""The C library under AddressSanitizer + UndefinedBehaviorSanitizer and under valgrind memcheck.

The inputs are the accuracy test's 1e5 seeded random samples (seed and ranges of test_codegen.py) plus an
edge set: NaN, +inf and -inf in every input position, non-positive parameters, thrust at and around u_eps,
and extreme finite values. They go through ``tests/c/harness.c`` (a program, so the sanitizer runtime and
valgrind do not have to be loaded into Python), and the results must equal, bit for bit, those of the plain
build called through cffi: same source, same compiler, no FP contraction in ISO C mode.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from pvtol_sym.codegen import library as codegen
from pvtol_sym.core.params import Params

from . import _c_support as cs

SAN_FLAGS = ("-fsanitize=address,undefined", "-fsanitize=float-divide-by-zero", "-fno-sanitize-recover=all",
             "-fno-omit-frame-pointer", "-g")

try:
    codegen.find_compiler("gcc")
except Exception:  # pragma: no cover - CI has gcc
    pytest.skip("gcc is not installed", allow_module_level=True)


def _records(float_build: bool) -> np.ndarray:
    return cs.harness_records(200, 500, seed=20261214, float_build=float_build)


def _run_harness(exe: Path, rec: np.ndarray, tmp: Path, wrapper: list[str] | None = None) -> np.ndarray:
    return cs.run_harness(exe, rec, tmp, wrapper)


def _expected(c: cs.CLib, rec: np.ndarray) -> np.ndarray:
    res = cs.call_batch(c, rec[:, :12], rec[:, 12:20], rec[:, 20:30], rec[:, 30:32])
    return np.column_stack([res["codes"].astype(float), res["ctrl"], res["flat"], res["dyn"]])


def _assert_same(got: np.ndarray, want: np.ndarray) -> None:
    np.testing.assert_array_equal(got[:, :3], want[:, :3])
    # Bitwise on the values (NaN never occurs in an output: errors leave the sentinel).
    np.testing.assert_array_equal(got[:, 3:], want[:, 3:])


@pytest.fixture(scope="module")
def src(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("gen") / "c"
    codegen.write_library(Params(), out)
    return out


def _sanitizers_work(tmp: Path) -> bool:
    probe = tmp / "probe.c"
    probe.write_text("int main(void) { return 0; }\n")
    proc = subprocess.run(["gcc", *SAN_FLAGS, str(probe), "-o", str(tmp / "probe")], capture_output=True,
                          check=False)
    return proc.returncode == 0 and subprocess.run([str(tmp / "probe")], check=False).returncode == 0


@pytest.mark.parametrize("float_build", [False, True], ids=["double", "float"])
def test_sanitizers(src: Path, tmp_path: Path, float_build: bool) -> None:
    if not _sanitizers_work(tmp_path):
        pytest.skip("gcc here cannot build and run -fsanitize=address,undefined programs")
    # The sanitizers are live: an out-of-bounds read in the same kind of build must be caught.
    bad = tmp_path / "bad.c"
    bad.write_text("#include <stdlib.h>\nint main(void) { volatile double *v = malloc(2 * sizeof *v);\n"
                   "  double x = v[2]; free((void *)v); return (int)x; }\n")
    subprocess.run(["gcc", *SAN_FLAGS, str(bad), "-o", str(tmp_path / "bad")], check=True, capture_output=True)
    caught = subprocess.run([str(tmp_path / "bad")], capture_output=True, check=False)
    assert caught.returncode != 0 and b"AddressSanitizer" in caught.stderr

    define = ("-DPVTOL_FLOAT",) if float_build else ()
    exe = codegen.compile_library(src, tmp_path / "harness_san", shared=False, extra_sources=[cs.HARNESS],
                                  flags=(*codegen.STRICT_CFLAGS, *define, *SAN_FLAGS))
    rec = _records(float_build)
    plain = cs.build_and_load(src, tmp_path, float_build=float_build)
    _assert_same(_run_harness(exe, rec, tmp_path), _expected(plain, rec))


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
@pytest.mark.parametrize("float_build", [False, True], ids=["double", "float"])
def test_valgrind_memcheck(src: Path, tmp_path: Path, float_build: bool) -> None:
    define = ("-DPVTOL_FLOAT",) if float_build else ()
    exe = codegen.compile_library(src, tmp_path / "harness", shared=False, extra_sources=[cs.HARNESS],
                                  flags=(*codegen.STRICT_CFLAGS, *define, "-g"))
    rec = _records(float_build)
    wrapper = ["valgrind", "--tool=memcheck", "--error-exitcode=97", "--leak-check=full",
               "--errors-for-leak-kinds=definite,indirect,possible", "-q"]
    # memcheck is live: a branch on uninitialised heap memory must fail with its error status.
    bad = tmp_path / "bad.c"
    bad.write_text("#include <stdlib.h>\nint main(void) { double *v = malloc(2 * sizeof *v); int r = v[1] > 0;\n"
                   "  free(v); return r ? 3 : 4; }\n")
    subprocess.run(["gcc", "-O0", "-g", str(bad), "-o", str(tmp_path / "bad")], check=True, capture_output=True)
    assert subprocess.run([*wrapper, str(tmp_path / "bad")], capture_output=True, check=False).returncode == 97
    plain = cs.build_and_load(src, tmp_path, float_build=float_build)
    _assert_same(_run_harness(exe, rec, tmp_path, wrapper), _expected(plain, rec))


@pytest.mark.parametrize("opt", [("-O0",), ("-Os",), ("-O3", "-march=native")], ids=["O0", "Os", "O3-native"])
def test_other_optimisation_levels(src: Path, tmp_path: Path, opt: tuple[str, ...]) -> None:
    # Firmware builds use other flags: the guards and results must not depend on the optimiser. ISO C mode
    # keeps FP contraction off, but -march=native may change libm paths, so this compares with the error
    # measure, not bit for bit.
    flags = (*(f for f in codegen.STRICT_CFLAGS if f != "-O2"), *opt)
    exe = codegen.compile_library(src, tmp_path / "harness", shared=False, extra_sources=[cs.HARNESS], flags=flags)
    rec = _records(False)
    got = _run_harness(exe, rec, tmp_path)
    want = _expected(cs.build_and_load(src, tmp_path), rec)
    np.testing.assert_array_equal(got[:, :3], want[:, :3])
    ok = got[:, 0] == 0
    P, S, R = rec[ok, :12], rec[ok, 12:20], rec[ok, 20:30]
    with np.errstate(all="ignore"):
        scale = cs.controller_scale(P, S, R)
    err = cs.scaled_error(got[ok, 3:5], want[ok, 3:5], scale)
    assert np.all((err <= 1e-12) | ~np.isfinite(scale))
    assert np.all(got[~ok, 3:5] == cs.SENTINEL)
