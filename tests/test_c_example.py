"""The C-only closed-loop example (examples/c_closed_loop): build with its Makefile, run, compare with Python.

Both integrate the same ODE (dynamics under the controller evaluated continuously): the C program with
fixed-step RK4, :func:`pvtol_sym.sim.simulate.simulate` with DOP853 at rtol = atol = 1e-10. At dt = 1e-3 the
RK4 truncation error of the final state is ~1e-13 (measured against DOP853 at 1e-13), so the difference is
DOP853's own global error at 1e-10, measured at 5.4e-11; the tolerance 1e-9 leaves a 20x margin.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from pvtol_sym.codegen import library as codegen
from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import numeric
from pvtol_sym.sim.simulate import simulate

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "c_closed_loop"
NAMES = ["x", "x'", "z", "z'", "theta", "theta'", "u", "u'"]

if shutil.which("make") is None or shutil.which("cc") is None:  # pragma: no cover - CI has both
    pytest.skip("make and cc are needed to build the example", allow_module_level=True)


def _build(tmp: Path, cppflags: str = "") -> Path:
    lib = tmp / "c"
    codegen.write_library(Params(), lib)
    out = tmp / "build"
    subprocess.run(["make", "-s", "-C", str(EXAMPLE), f"PVTOL_DIR={lib}", f"OUT={out}", f"CPPFLAGS={cppflags}"],
                   check=True, capture_output=True, text=True)
    return out / "closed_loop"


def _run(exe: Path, *args: str) -> tuple[float, np.ndarray]:
    proc = subprocess.run([str(exe), *args], check=True, capture_output=True, text=True)
    lines = [ln.split() for ln in proc.stdout.splitlines()]
    assert [ln[0] for ln in lines] == ["t", *NAMES]
    return float(lines[0][1]), np.array([float(ln[1]) for ln in lines[1:]])


@pytest.fixture(scope="module")
def exe(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _build(tmp_path_factory.mktemp("example"))


def _python(rtol: float = 1e-10) -> np.ndarray:
    p = Params()
    res = simulate(p, numeric.hover_state(p), numeric.hover_reference(-1.0, 1.5), 25.0, dt=0.25,
                   rtol=rtol, atol=rtol)
    assert not res.singular
    return res.states[-1]


def test_example_matches_python_simulation(exe: Path) -> None:
    t, final = _run(exe)
    assert t == 25.0
    np.testing.assert_allclose(final, _python(), rtol=0, atol=1e-9)
    # And it did what the paper shows: reached the set-point at hover thrust.
    assert abs(final[0] + 1) < 1e-4 and abs(final[2] - 1.5) < 1e-4 and abs(final[6] - Params().hover_thrust) < 1e-2


def test_example_is_fourth_order_on_the_same_ode(exe: Path) -> None:
    # Against a tighter Python run, halving dt must cut the C error ~16x: the C loop integrates the same
    # closed loop, with a genuine RK4 (a wrong stage or a controller frozen per step would show order 1-2).
    truth = _python(rtol=1e-12)
    e1 = np.max(np.abs(_run(exe, "0.02")[1] - truth))
    e2 = np.max(np.abs(_run(exe, "0.01")[1] - truth))
    assert 10 < e1 / e2 < 24, (e1, e2)


def test_example_float_build(tmp_path: Path) -> None:
    # Single precision: the state increments are rounded to 24 bits every step; measured final error 2e-4 m.
    _, final = _run(_build(tmp_path, "-DPVTOL_FLOAT"))
    assert abs(final[0] + 1) < 1e-3 and abs(final[2] - 1.5) < 1e-3


def test_example_rejects_bad_arguments(exe: Path) -> None:
    for args in (["-1"], ["abc"], ["0.01", "0"], ["1", "2", "3"]):
        proc = subprocess.run([str(exe), *args], capture_output=True, text=True, check=False)
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1, args


def test_example_cmake_build_gives_the_same_run(exe: Path, tmp_path: Path) -> None:
    # examples/c_closed_loop/CMakeLists.txt: the library added with add_subdirectory + target_link_libraries.
    cmake = shutil.which("cmake")
    if cmake is None:  # pragma: no cover - CI installs cmake (.ci/run)
        pytest.skip("cmake is not installed")
    lib = tmp_path / "c"
    codegen.write_library(Params(), lib)
    build = tmp_path / "build"
    subprocess.run([cmake, "-S", str(EXAMPLE), "-B", str(build), f"-DPVTOL_DIR={lib}", "-DCMAKE_BUILD_TYPE=Release",
                    "-DCMAKE_C_FLAGS=-pedantic -Wall -Wextra -Werror"], check=True, capture_output=True)
    subprocess.run([cmake, "--build", str(build)], check=True, capture_output=True)
    # Same source, same IEEE operations in ISO C mode (no contraction): the same bits as the Makefile build.
    (t_cmake, x_cmake), (t_make, x_make) = _run(build / "closed_loop"), _run(exe)
    assert t_cmake == t_make and x_cmake.tobytes() == x_make.tobytes()
