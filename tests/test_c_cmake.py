"""The library's CMakeLists.txt and pkg-config file, used the way a firmware or ROS build uses them.

* A consumer project adds the folder in two lines (``add_subdirectory`` + ``target_link_libraries``) and
  links a program against ``pvtol::controller``; with ``-DPVTOL_FLOAT=ON`` the consumer sees the float API.
* The folder built on its own and installed gives a CMake package (``find_package(pvtol_controller)``)
  and a pkg-config file that a plain compiler command line can use.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from pvtol_sym.codegen import library as codegen
from pvtol_sym.core.params import Params

from .test_c_targets import require

PROGRAM = """#include <stdio.h>
#include "pvtol_controller.h"
#include "pvtol_params_default.h"
int main(void) {
  const pvtol_params p = PVTOL_PARAMS_DEFAULT;
  const pvtol_real s[8] = {0, 0, 0, 0, 0, 0, PVTOL_REAL_C(17.658), 0};
  const pvtol_real r[10] = {PVTOL_REAL_C(-1.0), PVTOL_REAL_C(1.5), 0, 0, 0, 0, 0, 0, 0, 0};
  pvtol_real out[2] = {0, 0};
  int rc = pvtol_controller(&p, s, r, out);
  printf("%d %u %.9g %.9g\\n", rc, (unsigned)sizeof(pvtol_real), (double)out[0], (double)out[1]);
  return rc;
}
"""


def _run(cmd: list[str], **kw: object) -> str:
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False, **kw)  # type: ignore[call-overload]
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))}\n{proc.stdout}\n{proc.stderr}"
    return str(proc.stdout)


@pytest.fixture(scope="module")
def lib(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("gen") / "pvtol"
    codegen.write_library(Params(), out)
    return out


def _check_output(text: str, real_size: int) -> None:
    rc, size, ddu, tau = text.split()
    assert (int(rc), int(size)) == (0, real_size)
    # Hover at the origin, set-point (-1, 1.5): the law commands a finite, nonzero u'' and tau.
    assert float(ddu) != 0 and float(tau) != 0


@pytest.mark.parametrize("float_build", [False, True], ids=["double", "float"])
def test_two_line_add_subdirectory(lib: Path, tmp_path: Path, float_build: bool) -> None:
    cmake = require("cmake")
    app = tmp_path / "app"
    app.mkdir()
    (app / "main.c").write_text(PROGRAM)
    (app / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.13)\nproject(app LANGUAGES C)\nadd_executable(app main.c)\n"
        f'add_subdirectory("{lib.as_posix()}" pvtol_controller)\n'
        "target_link_libraries(app PRIVATE pvtol::controller)\n")
    build = tmp_path / "build"
    strict = "-pedantic -Wall -Wextra -Werror"
    _run([cmake, "-S", str(app), "-B", str(build), f"-DCMAKE_C_FLAGS={strict}",
          f"-DPVTOL_FLOAT={'ON' if float_build else 'OFF'}"])
    _run([cmake, "--build", str(build)])
    _check_output(_run([str(build / "app")]), 4 if float_build else 8)
    # No install rules leak into the consumer's build.
    assert "pvtol_controller.pc" not in {p.name for p in build.rglob("*.pc")}


def test_install_gives_cmake_package_and_pkg_config(lib: Path, tmp_path: Path) -> None:
    cmake = require("cmake")
    pkg_config = require("pkg-config")
    build, prefix = tmp_path / "build", tmp_path / "prefix"
    _run([cmake, "-S", str(lib), "-B", str(build), "-DCMAKE_INSTALL_LIBDIR=lib"])
    _run([cmake, "--build", str(build)])
    _run([cmake, "--install", str(build), "--prefix", str(prefix)])
    assert (prefix / "include" / "pvtol_controller" / "pvtol_controller.h").is_file()
    assert not (prefix / "include" / "pvtol_controller" / "pvtol_casadi_kernels.h").exists()  # internal

    # pkg-config on a plain command line.
    env = {**os.environ, "PKG_CONFIG_PATH": str(prefix / "lib" / "pkgconfig")}
    flags = _run([pkg_config, "--cflags", "--libs", "--static", "pvtol_controller"], env=env).split()
    assert "-lpvtol_controller" in flags and "-lm" in flags
    main = tmp_path / "main.c"
    main.write_text(PROGRAM)
    _run(["gcc", "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", str(main), "-o",
          str(tmp_path / "pc_app"), *flags])
    _check_output(_run([str(tmp_path / "pc_app")]), 8)

    # find_package from another CMake project.
    app = tmp_path / "app"
    app.mkdir()
    (app / "main.c").write_text(PROGRAM)
    (app / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.13)\nproject(app LANGUAGES C)\n"
        "find_package(pvtol_controller 1.0 REQUIRED)\nadd_executable(app main.c)\n"
        "target_link_libraries(app PRIVATE pvtol::controller)\n")
    _run([cmake, "-S", str(app), "-B", str(tmp_path / "b2"), f"-DCMAKE_PREFIX_PATH={prefix}"])
    _run([cmake, "--build", str(tmp_path / "b2")])
    _check_output(_run([str(tmp_path / "b2" / "app")]), 8)
