"""The C library on the targets it is for: Cortex-M4F (cross-compiled), AArch64 Linux (under qemu), clang.

* **Cortex-M4F** (``arm-none-eabi-gcc``, single-precision FPU, hard-float ABI): both builds compile under the
  strict warning set; the float build has no double arithmetic (no soft-float double helper is referenced,
  ``-Wdouble-promotion`` is an error) and links against newlib; code size (``arm-none-eabi-size``) and
  worst-case stack (``-fstack-usage``) are printed and bounded. Not run: there is no Cortex-M emulator here.
* **AArch64** (``aarch64-linux-gnu-gcc``, static, run under ``qemu-aarch64``): the harness on 20 000 seeded
  samples plus the edge set gives bit for bit the results of the x86-64 build, double and float.
* **clang**: both builds compile under the strict set (plus the float-hygiene warnings) and give bit for bit
  the results of the gcc build on the same records.

A missing toolchain skips its tests with the reason, except when ``PVTOL_REQUIRE_TOOLCHAINS=1`` (set by
``.ci/run``, which installs them): then it fails, so CI cannot pass by skipping.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from pvtol_sym.codegen import library as codegen
from pvtol_sym.core.params import Params

from . import _c_support as cs

M4_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard")
STRICT = ("-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror")
FLOAT_HYGIENE = ("-Wdouble-promotion", "-Wconversion", "-Wshadow", "-Wstrict-prototypes", "-Wmissing-prototypes")
API = ("pvtol_controller", "pvtol_flat_state", "pvtol_dynamics")
BUILDS = [pytest.param(False, id="double"), pytest.param(True, id="float")]

# Bounds on the Cortex-M4F float build at -Os (measured: docs/c-api.md; -O2 may have twice the code). Generous
# enough for a compiler update, tight enough that a regression (say, the double arithmetic coming back) fails.
M4_FLOAT_TEXT_MAX = 2048  # bytes of code of the library object
M4_FLOAT_STACK_MAX = 256  # bytes of worst-case stack of one API call, excluding libm's sinf/cosf


def require(tool: str) -> str:
    """Path of ``tool``; skip (or, under ``PVTOL_REQUIRE_TOOLCHAINS=1``, fail) if it is not installed."""
    path = shutil.which(tool)
    if path:
        return path
    msg = f"{tool} is not installed (Debian: see the toolchain line of .ci/run)"
    if os.environ.get("PVTOL_REQUIRE_TOOLCHAINS") == "1":
        pytest.fail(f"{msg}, and PVTOL_REQUIRE_TOOLCHAINS=1")
    pytest.skip(msg)


def _run(cmd: list[str], **kw: object) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False, **kw)  # type: ignore[call-overload]
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stdout}\n{proc.stderr}"
    return proc  # type: ignore[no-any-return]


@pytest.fixture(scope="module")
def src(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("gen") / "c"
    codegen.write_library(Params(), out)
    return out


def _define(float_build: bool) -> list[str]:
    return ["-DPVTOL_FLOAT"] if float_build else []


# ------------------------------------------------------------------------------------------ Cortex-M4F


def _stack_usage(su: Path) -> dict[str, int]:
    """Function -> frame bytes from a ``-fstack-usage`` file; every frame must be static (bounded)."""
    frames = {}
    for line in su.read_text().splitlines():
        loc, size, kind = line.rsplit("\t", 2)
        assert kind == "static", f"{line}: a frame whose size is not known at compile time"
        frames[loc.rsplit(":", 1)[-1]] = int(size)
    return frames


def m4_build(src: Path, tmp: Path, float_build: bool, opt: str) -> tuple[dict[str, int], int, set[str]]:
    """Compile for Cortex-M4F: (arm-none-eabi-size text/data/bss, worst-case stack, undefined symbols)."""
    gcc = require("arm-none-eabi-gcc")
    tmp.mkdir(parents=True, exist_ok=True)
    obj = tmp / "pvtol_controller.o"
    extra = list(FLOAT_HYGIENE) if float_build else []
    _run([gcc, *STRICT, *extra, opt, *M4_FLAGS, *_define(float_build), "-fstack-usage", "-I", str(src), "-c",
          str(src / "pvtol_controller.c"), "-o", str(obj)], cwd=tmp)
    size = _run([require("arm-none-eabi-size"), "-A", str(obj)]).stdout
    sections = {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\.\w+)\s+(\d+)", size, flags=re.M)}
    sizes = {"text": sections.get(".text", 0), "data": sections.get(".data", 0), "bss": sections.get(".bss", 0)}
    frames = _stack_usage(obj.with_suffix(".su"))
    assert set(API) <= set(frames), frames
    # Worst case: an API frame plus every static helper that was not inlined (an upper bound: the helpers
    # only call each other through pvtol_all_finite), plus nothing else from this library.
    helpers = sum(v for k, v in frames.items() if k not in API)
    stack = max(frames[f] for f in API) + helpers
    nm = _run([require("arm-none-eabi-nm"), str(obj)]).stdout
    undefined = {ln.split()[-1] for ln in nm.splitlines() if ln.split()[-2:-1] == ["U"]}
    return sizes, stack, undefined


@pytest.mark.parametrize(("float_build", "opt"), [(False, "-Os"), (True, "-Os"), (True, "-O2")],
                         ids=["double-Os", "float-Os", "float-O2"])
def test_cortex_m4f_strict_build_size_and_stack(src: Path, tmp_path: Path, float_build: bool, opt: str) -> None:
    sizes, stack, undefined = m4_build(src, tmp_path, float_build, opt)
    name = "float" if float_build else "double"
    print(f"Cortex-M4F {name} {opt}: text {sizes['text']} B, data {sizes['data']} B, bss {sizes['bss']} B, "
          f"worst-case stack {stack} B (+ libm), undefined {sorted(undefined)}")
    assert sizes["data"] == 0 and sizes["bss"] == 0  # no global state
    libm = {"sinf", "cosf"} if float_build else {"sin", "cos"}
    if float_build:
        # Single precision on the FPU only: no double call, no soft-float double helper (__aeabi_d*).
        assert undefined <= libm, undefined
        assert sizes["text"] <= (M4_FLOAT_TEXT_MAX if opt == "-Os" else 2 * M4_FLOAT_TEXT_MAX)
        assert stack <= M4_FLOAT_STACK_MAX
    else:
        # The double build compiles too, with software double arithmetic (the M4F FPU is single only).
        assert libm <= undefined and {s for s in undefined if s.startswith("__aeabi_d")}, undefined
        assert all(s in libm or s.startswith("__aeabi_") for s in undefined), undefined
        assert stack <= 2 * M4_FLOAT_STACK_MAX


def test_cortex_m4f_float_build_links_with_newlib(src: Path, tmp_path: Path) -> None:
    # A firmware image: the library, a caller and newlib's libm (nosys: no OS calls are needed).
    gcc = require("arm-none-eabi-gcc")
    main = tmp_path / "fw.c"
    main.write_text(
        '#include "pvtol_controller.h"\n#include "pvtol_params_default.h"\n'
        "int main(void) {\n  const pvtol_params p = PVTOL_PARAMS_DEFAULT;\n"
        "  const pvtol_real s[8] = {0, 0, 0, 0, 0.1f, 0, 17.658f, 0};\n"
        "  const pvtol_real r[10] = {-1, 1.5f, 0, 0, 0, 0, 0, 0, 0, 0};\n  pvtol_real out[2];\n"
        "  return pvtol_controller(&p, s, r, out);\n}\n")
    elf = tmp_path / "fw.elf"
    _run([gcc, *STRICT, *FLOAT_HYGIENE, "-Os", *M4_FLAGS, "-DPVTOL_FLOAT", "-ffunction-sections",
          "-Wl,--gc-sections", "--specs=nano.specs", "--specs=nosys.specs", "-I", str(src),
          str(src / "pvtol_controller.c"), str(main), "-o", str(elf), "-lm"])
    nm = _run([require("arm-none-eabi-nm"), str(elf)]).stdout
    defined = {ln.split()[-1] for ln in nm.splitlines() if len(ln.split()) == 3}
    assert {"pvtol_controller", "sinf", "cosf"} <= defined
    # The library reaches no double routine of newlib (sin, cos, or a soft-float double helper).
    assert not {"sin", "cos", "__aeabi_dmul", "__aeabi_ddiv", "__aeabi_dadd"} & defined


# ------------------------------------------------------------------------------------------- AArch64


def _harness(cc: str, src: Path, out: Path, float_build: bool, extra: tuple[str, ...] = ()) -> Path:
    _run([cc, *STRICT, "-O2", *_define(float_build), *extra, "-I", str(src), str(src / "pvtol_controller.c"),
          str(cs.HARNESS), "-o", str(out), "-lm"])
    return out


@pytest.fixture(scope="module")
def records() -> dict[bool, np.ndarray]:
    # 20 000 seeded random samples (40 vehicles x 500) and the edge set.
    return {fb: cs.harness_records(40, 500, seed=13, float_build=fb) for fb in (False, True)}


@pytest.mark.parametrize("float_build", BUILDS)
def test_aarch64_under_qemu_is_bit_identical_to_x86_64(src: Path, tmp_path: Path, float_build: bool,
                                                       records: dict[bool, np.ndarray]) -> None:
    cross = require("aarch64-linux-gnu-gcc")
    qemu = require("qemu-aarch64")
    rec = records[float_build]
    native = cs.run_harness(_harness(require("gcc"), src, tmp_path / "native", float_build), rec, tmp_path)
    arm = _harness(cross, src, tmp_path / "aarch64", float_build, ("-static",))
    got = cs.run_harness(arm, rec, tmp_path, [qemu])
    assert np.all(native[: len(rec) - len(cs.edge_records()), 0] == 0)  # the random samples all succeed
    # Same codes, and the same bits: ISO C mode contracts no a*b+c into an FMA on either target, and both
    # glibc's sin/cos (double) and sinf/cosf (float) give the same results on the two (measured, not assumed).
    np.testing.assert_array_equal(got[:, :3], native[:, :3])
    assert got[:, 3:].tobytes() == native[:, 3:].tobytes()


# --------------------------------------------------------------------------------------------- clang


@pytest.mark.parametrize("float_build", BUILDS)
def test_clang_strict_and_same_results_as_gcc(src: Path, tmp_path: Path, float_build: bool,
                                              records: dict[bool, np.ndarray]) -> None:
    clang = require("clang")
    extra = FLOAT_HYGIENE if float_build else ()
    _run([clang, *STRICT, "-O2", *extra, *_define(float_build), "-c", str(src / "pvtol_controller.c"),
          "-o", str(tmp_path / "clang.o")])
    rec = records[float_build]
    want = cs.run_harness(_harness(require("gcc"), src, tmp_path / "gcc_h", float_build), rec, tmp_path)
    got = cs.run_harness(_harness(clang, src, tmp_path / "clang_h", float_build), rec, tmp_path)
    np.testing.assert_array_equal(got[:, :3], want[:, :3])
    assert got[:, 3:].tobytes() == want[:, 3:].tobytes()


def test_missing_toolchain_skips_locally_and_fails_in_ci(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(shutil, "which", lambda _name: None)
    monkeypatch.delenv("PVTOL_REQUIRE_TOOLCHAINS", raising=False)
    with pytest.raises(pytest.skip.Exception, match="not installed"):
        require("arm-none-eabi-gcc")
    monkeypatch.setenv("PVTOL_REQUIRE_TOOLCHAINS", "1")
    with pytest.raises(pytest.fail.Exception, match="PVTOL_REQUIRE_TOOLCHAINS=1"):
        require("arm-none-eabi-gcc")
