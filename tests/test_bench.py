"""The benchmark's baseline is the same law with the same guards, and ``pvtol-sym bench`` runs.

The speed targets themselves are measured by ``pvtol-sym bench`` and recorded in docs/performance.md, not
asserted here (timings on a shared CI machine are not a test).
"""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pvtol_sym.cli.main import main
from pvtol_sym.codegen import bench
from pvtol_sym.codegen import library as codegen
from pvtol_sym.core.params import Params

from . import _c_support as cs

try:
    codegen.find_compiler("gcc")
except Exception:  # pragma: no cover - CI has gcc
    pytest.skip("gcc is not installed", allow_module_level=True)


def _hw_controller(c: cs.CLib, rec: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ffi = c.ffi
    ffi.cdef("int hw_controller(const pvtol_params *p, const double s[8], const double r[10], double out[2]);")
    P, S, R = (np.ascontiguousarray(a) for a in (rec[:, :12], rec[:, 12:20], rec[:, 20:30]))
    out = np.full((len(rec), 2), cs.SENTINEL)
    codes = np.empty(len(rec), dtype=np.int64)
    pp = ffi.cast("pvtol_params *", ffi.from_buffer(P))
    ps, pr = (ffi.cast("double *", ffi.from_buffer(a)) for a in (S, R))
    po = ffi.cast("double *", ffi.from_buffer(out, require_writable=True))
    for i in range(len(rec)):
        codes[i] = c.lib.hw_controller(pp + i, ps + 8 * i, pr + 10 * i, po + 2 * i)
    return codes, out


def test_handwritten_baseline_is_the_same_law_with_the_same_guards(tmp_path: Path) -> None:
    src = tmp_path / "c"
    codegen.write_library(Params(), src)
    hw = bench.bench_sources(tmp_path / "bench_c") / "handwritten_controller.c"
    c = cs.build_and_load(src, tmp_path, extra_sources=(hw,))
    smp = cs.random_samples(40, 500, seed=5)
    rand = np.column_stack([smp.params, smp.state, smp.ref, smp.inp])
    rec = np.vstack([rand, cs.edge_records()])
    codes, out = _hw_controller(c, rec)
    lib = cs.call_batch(c, rec[:, :12], rec[:, 12:20], rec[:, 20:30], rec[:, 30:32])
    np.testing.assert_array_equal(codes, lib["codes"][:, 0])
    ok = codes == 0
    scale = cs.controller_scale(rec[ok, :12], rec[ok, 12:20], rec[ok, 20:30])
    assert np.all(cs.scaled_error(out[ok], lib["ctrl"][ok], scale) <= 1e-12)
    assert np.all(out[~ok] == cs.SENTINEL)


def test_bench_runs_and_reports(tmp_path: Path) -> None:
    res = bench.run(Params(), calls=2000, repeats=3, py_calls=3, py_repeats=1, workdir=tmp_path)
    assert len(res.timings) == 7
    assert all(t.min_ns > 0 and t.median_ns >= t.min_ns for t in res.timings)
    assert res.ratio_handwritten > 0 and res.speedup_numpy > 0
    text = bench.format_report(res)
    for needle in ("generated / hand-written (double)", "numpy / generated", "machine:"):
        assert needle in text
    # The two C implementations agree on the benchmark's own inputs, so they time the same computation.
    assert res.check < 1e-12 and res.check_float < 1e-5


@pytest.mark.parametrize("args", [["--repeats", "0"], ["--repeats", "5000"], ["--calls", "x"], ["--mass", "0"]])
def test_bench_bad_input_is_one_line_and_status_2(args: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        sys.exit(main(["bench", *args]))
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pvtol-sym: error:")


def test_codegen_bad_input_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "c"
    assert main(["codegen", "--out", str(out), "--gains-alt", "1,2,3"]) == 2
    assert not out.exists()
    assert capsys.readouterr().err.count("\n") == 1


def test_codegen_refuses_to_replace_a_foreign_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "notes.txt").write_text("mine")
    assert main(["codegen", "--out", str(tmp_path)]) == 2
    assert (tmp_path / "notes.txt").read_text() == "mine"
    assert "refusing" in capsys.readouterr().err
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert main(["codegen", "--out", str(afile)]) == 2
    assert afile.read_text() == "x"
    # Its own output it replaces, of course.
    lib = tmp_path / "lib"
    assert main(["codegen", "--out", str(lib)]) == 0
    assert main(["codegen", "--out", str(lib)]) == 0
    assert sorted(f.name for f in lib.iterdir()) == sorted(codegen.LIBRARY_FILES)


@pytest.mark.slow
def test_bench_runs_from_an_installed_wheel(tmp_path: Path) -> None:
    # Issue 13: `pvtol-sym bench` outside a source checkout. Build a wheel from a copy of the sources (so the
    # checkout gets no build/ or egg-info), install it into a fresh venv (numpy, CasADi, ... come from the
    # system site-packages), and run the command from an empty folder with no PYTHONPATH. ~40 s (the wheel
    # build installs setuptools into its isolated build environment).
    repo = Path(__file__).resolve().parents[1]
    src = tmp_path / "src"
    shutil.copytree(repo / "pvtol_sym", src / "pvtol_sym", ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(repo / name, src / name)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    run = functools.partial(subprocess.run, capture_output=True, text=True, check=False, env=env)
    proc = run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "-q", "-w", str(tmp_path / "dist")])
    assert proc.returncode == 0, proc.stderr[-3000:]
    (wheel,) = (tmp_path / "dist").glob("pvtol_sym-*.whl")
    venv = tmp_path / "venv"
    assert run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)]).returncode == 0
    py = venv / "bin" / "python"
    proc = run([str(py), "-m", "pip", "install", "--no-deps", "--no-index", "-q", str(wheel)])
    assert proc.returncode == 0, proc.stderr[-3000:]
    cwd = tmp_path / "elsewhere"
    cwd.mkdir()
    where = run([str(py), "-c", "import pvtol_sym; print(pvtol_sym.__file__)"], cwd=cwd).stdout.strip()
    assert Path(where).is_relative_to(venv), where  # the installed copy, not the checkout
    proc = run([str(venv / "bin" / "pvtol-sym"), "bench", "--calls", "2000", "--repeats", "3"], cwd=cwd)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "generated / hand-written (double)" in proc.stdout and "numpy / generated" in proc.stdout
    assert not any(cwd.iterdir())  # it built in a temporary folder, not in the working directory
