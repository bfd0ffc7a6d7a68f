"""``pvtol-sym bench``: how fast is the generated C controller?

Measured in one run, on the same inputs:

* the generated ``pvtol_controller`` (double and ``-DPVTOL_FLOAT`` builds) from a C loop,
* a careful hand-written C implementation of the same law with the same guards
  (``pvtol_sym/codegen/bench_c/handwritten_controller.c``), from the same loop through the same function
  pointer,
* the CasADi ``Function`` of :mod:`pvtol_sym.dynamics.casadi_model` called from Python on one state,
* the numpy reference :func:`pvtol_sym.dynamics.numeric.control` on one state.

Targets (issue 3): generated within 1.10x of hand-written, and at least 300x faster than numpy. Each time is
the minimum over repeats (the least disturbed by other processes on a shared machine); medians are printed
too; the generated/hand-written ratio is the median over repeats of the ratio of two adjacent timing windows
(a change of load on a shared machine hits both alike), with the ratio of the minima printed beside it. The
benchmark's C sources ship as package data (``pvtol_sym/codegen/bench_c``) and are built in a temporary
folder, so the command works from an installed wheel; it needs a C compiler.
"""

from __future__ import annotations

import os
import platform
import subprocess
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from pvtol_sym.codegen import library as codegen
from pvtol_sym.core.errors import InputError
from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import casadi_model, numeric

__all__ = [
    "BENCH_FILES",
    "MAX_REPEATS",
    "TARGET_NUMPY_SPEEDUP",
    "TARGET_RATIO_HANDWRITTEN",
    "BenchResult",
    "Timing",
    "bench_sources",
    "format_report",
    "main",
    "run",
]

TARGET_RATIO_HANDWRITTEN = 1.10
TARGET_NUMPY_SPEEDUP = 300.0
#: The most repeats bench_main.c keeps.
MAX_REPEATS = 1001


@dataclass(frozen=True)
class Timing:
    """Nanoseconds per call of one variant: the minimum and the median over the repeats."""

    name: str
    min_ns: float
    median_ns: float


#: The C files of the benchmark, package data under ``pvtol_sym/codegen/bench_c``.
BENCH_FILES: tuple[str, ...] = ("bench_main.c", "handwritten_controller.c")


def bench_sources(target: Path) -> Path:
    """Copy the benchmark's C sources (package data) into ``target`` and return it.

    Copied rather than used in place, because an installed package may live in a zip or a read-only folder.

    Raises
    ------
    InputError
        If the package data is missing (a broken installation).
    """
    data = resources.files("pvtol_sym.codegen").joinpath("bench_c")
    target = Path(target)
    target.mkdir(parents=True, exist_ok=True)
    for name in BENCH_FILES:
        src = data.joinpath(name)
        if not src.is_file():
            raise InputError(f"pvtol-sym bench: package data bench_c/{name} is missing; reinstall pvtol-sym")
        (target / name).write_bytes(src.read_bytes())
    return target


def _c_timings(p: Params, calls: int, repeats: int, cc: str | None, float_build: bool, tmp: Path
               ) -> tuple[dict[str, Timing], float]:
    src = bench_sources(tmp / "bench_c")
    lib = tmp / "c"
    if not lib.exists():
        codegen.write_library(p, lib)
    define = ("-DPVTOL_FLOAT",) if float_build else ()
    exe = codegen.compile_library(
        lib, tmp / ("bench_float" if float_build else "bench"), cc=cc, shared=False,
        flags=(*codegen.STRICT_CFLAGS, *define),
        extra_sources=[src / "bench_main.c", src / "handwritten_controller.c"],
    )
    proc = subprocess.run([str(exe), str(calls), str(repeats)], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"benchmark program failed: {proc.stderr.strip()}")
    timings: dict[str, Timing] = {}
    check = float("nan")
    for line in proc.stdout.splitlines():
        parts = line.split()
        if parts[0] == "check":
            check = float(parts[1])
        elif parts[0] == "paired_ratio":
            timings["paired_ratio"] = Timing("paired_ratio", float(parts[1]), float(parts[1]))
        else:
            timings[parts[0]] = Timing(parts[0], float(parts[1]), float(parts[2]))
    return timings, check


def _py_timing(name: str, fn: Callable[[], object], calls: int, repeats: int) -> Timing:
    fn()  # warm-up (CasADi builds its evaluator on the first call)
    per_call = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        for _ in range(calls):
            fn()
        per_call.append((time.perf_counter_ns() - t0) / calls)
    per_call.sort()
    return Timing(name, per_call[0], per_call[len(per_call) // 2])


def _machine(cc: str | None) -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    compiler = subprocess.run([codegen.find_compiler(cc), "--version"], capture_output=True, text=True,
                              check=False).stdout.splitlines()[:1]
    return (f"{cpu}, {os.cpu_count()} logical CPUs, {platform.system()} {platform.release()}; "
            f"{compiler[0] if compiler else 'unknown compiler'}; flags {' '.join(codegen.STRICT_CFLAGS)}; "
            f"Python {platform.python_version()}")


@dataclass(frozen=True)
class BenchResult:
    """Everything ``pvtol-sym bench`` measured.

    Attributes
    ----------
    timings : list of Timing
        Generated and hand-written C (double, float), the empty-call loop overhead, the CasADi Function from
        Python and the numpy reference, in that order.
    ratio_handwritten, ratio_handwritten_float : float
        Generated / hand-written: median over repeats of the ratio of two adjacent windows.
    ratio_handwritten_min : float
        Generated / hand-written from the minima (double).
    speedup_numpy, speedup_casadi : float
        numpy reference and CasADi-from-Python time over the generated C time (minima).
    check, check_float : float
        max |generated - hand-written| / (1 + |hand-written|) over the benchmark's inputs.
    machine : str
    calls, repeats : int
    """

    timings: list[Timing]
    ratio_handwritten: float
    ratio_handwritten_float: float
    ratio_handwritten_min: float
    speedup_numpy: float
    speedup_casadi: float
    check: float
    check_float: float
    machine: str
    calls: int
    repeats: int


def run(p: Params, *, calls: int = 50_000, repeats: int = 201, cc: str | None = None,
        py_calls: int = 2000, py_repeats: int = 7, workdir: Path | None = None) -> BenchResult:
    """Measure every variant (see the module docstring).

    The library and the benchmark programs are built in ``workdir`` (default: a temporary folder, removed).
    """
    rng = np.random.default_rng(0)
    s = numeric.hover_state(p) + rng.uniform(-0.1, 0.1, 8)
    r = numeric.hover_reference(-1.0, 1.5)
    pv = casadi_model.param_vector(p)
    f = casadi_model.controller_function()
    with tempfile.TemporaryDirectory(prefix="pvtol-bench-") as tmp:
        work = Path(tmp) if workdir is None else Path(workdir)
        c_double, check = _c_timings(p, calls, repeats, cc, False, work)
        c_float, check_f = _c_timings(p, calls, repeats, cc, True, work)
    timings = [
        Timing("generated C (double)", c_double["generated"].min_ns, c_double["generated"].median_ns),
        Timing("hand-written C (double)", c_double["handwritten"].min_ns, c_double["handwritten"].median_ns),
        Timing("generated C (float)", c_float["generated"].min_ns, c_float["generated"].median_ns),
        Timing("hand-written C (float)", c_float["handwritten"].min_ns, c_float["handwritten"].median_ns),
        Timing("empty C call (loop overhead)", c_double["empty"].min_ns, c_double["empty"].median_ns),
        _py_timing("CasADi Function from Python", lambda: f(s, r, pv), py_calls, py_repeats),
        _py_timing("numpy reference (numeric.control)", lambda: numeric.control(p, s, r), py_calls, py_repeats),
    ]
    gen = timings[0].min_ns
    return BenchResult(
        timings=timings,
        ratio_handwritten=c_double["paired_ratio"].min_ns,
        ratio_handwritten_float=c_float["paired_ratio"].min_ns,
        ratio_handwritten_min=gen / timings[1].min_ns,
        speedup_numpy=timings[6].min_ns / gen,
        speedup_casadi=timings[5].min_ns / gen,
        check=check,
        check_float=check_f,
        machine=_machine(cc),
        calls=calls,
        repeats=repeats,
    )


def format_report(res: BenchResult) -> str:
    """The table ``pvtol-sym bench`` prints."""
    gen = res.timings[0].min_ns
    lines = [
        f"machine: {res.machine}",
        f"C loop: {res.calls} calls x {res.repeats} repeats over 256 inputs; Python: per single-state call",
        "",
        f"{'variant':<36} {'ns/call (min)':>14} {'median':>10} {'/ generated':>12}",
    ]
    for t in res.timings:
        lines.append(f"{t.name:<36} {t.min_ns:>14.1f} {t.median_ns:>10.1f} {t.min_ns / gen:>12.2f}")
    rh, rn = res.ratio_handwritten, res.speedup_numpy
    lines += [
        "",
        f"generated / hand-written (double): {rh:.3f} median of paired windows, {res.ratio_handwritten_min:.3f} "
        f"of the minima (target <= {TARGET_RATIO_HANDWRITTEN:.2f}: "
        f"{'met' if rh <= TARGET_RATIO_HANDWRITTEN else 'NOT met'})",
        f"generated / hand-written (float):  {res.ratio_handwritten_float:.3f} median of paired windows",
        f"numpy / generated:                 {rn:.0f}x (target >= {TARGET_NUMPY_SPEEDUP:.0f}x: "
        f"{'met' if rn >= TARGET_NUMPY_SPEEDUP else 'NOT met'})",
        f"CasADi Function / generated:       {res.speedup_casadi:.0f}x",
        f"max |generated - hand-written| / (1 + |hand-written|) on the inputs: {res.check:.2g} (double), "
        f"{res.check_float:.2g} (float)",
    ]
    return "\n".join(lines)


def main(p: Params, *, calls: int = 50_000, repeats: int = 201, cc: str | None = None) -> int:
    """Entry point of ``pvtol-sym bench``: print the table. Exit status 0 once measured, targets met or not.

    Raises
    ------
    InputError
        For a bad count, no compiler, missing package data, or a benchmark that does not build or run.
    """
    if calls <= 0 or not 0 < repeats <= MAX_REPEATS:
        raise InputError(f"calls must be positive and repeats in 1..{MAX_REPEATS}, got {calls} and {repeats}")
    try:
        res = run(p, calls=calls, repeats=repeats, cc=cc)
    except RuntimeError as exc:
        raise InputError(str(exc).splitlines()[0]) from None
    print(format_report(res))
    return 0
