"""The embeddable C library: CasADi-generated kernels behind a small hand-kept, guarded API.

``pvtol-sym codegen --out DIR`` (and the ``c`` stage of ``pvtol-sym all``) writes four files:

``pvtol_controller.h``, ``pvtol_controller.c``
    The API and its guards (NULL, parameter, NaN/infinity, singularity and overflow checks), copied verbatim
    from ``pvtol_sym/codegen/c_templates``.
``pvtol_casadi_kernels.h``
    The arithmetic: CasADi's code generator run on the functions of :mod:`pvtol_sym.dynamics.casadi_model` (after
    common-subexpression elimination, so ``sin theta`` and ``cos theta`` are computed once). Only CasADi's
    evaluation functions are kept; its run-time metadata entry points (sparsity, names, work sizes,
    checkout/release), which a firmware never calls, are dropped, the one helper it needs is made ``static``,
    and the three unused workspace arguments of CasADi's calling convention are cast to ``void`` so the file
    compiles under ``-Wextra -Werror``. :func:`kernels_source` checks the shape of CasADi's output and fails
    loudly if a CasADi release changes it.
``pvtol_params_default.h``
    ``PVTOL_PARAMS_DEFAULT``, an initialiser for the vehicle and gains the generator was given.

Nothing in the files depends on the machine, the time or the output path, so regenerating gives identical
bytes (CasADi is pinned in ``pyproject.toml``).
"""

from __future__ import annotations

import re
import shutil
import subprocess
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import casadi as ca

from pvtol_sym.core.errors import InputError
from pvtol_sym.core.io import atomic_dir
from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import casadi_model

__all__ = [
    "CASADI_OPTIONS",
    "KERNELS",
    "LIBRARY_FILES",
    "STRICT_CFLAGS",
    "Kernel",
    "casadi_source",
    "compile_library",
    "default_params_source",
    "default_u_eps",
    "find_compiler",
    "kernel_functions",
    "kernels_source",
    "library_sources",
    "run_stage",
    "write_library",
]

#: The flags the library is promised to compile cleanly with (the tests use exactly these).
STRICT_CFLAGS: tuple[str, ...] = ("-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2")

#: File names of the library, in the order a reader should open them.
LIBRARY_FILES: tuple[str, ...] = (
    "pvtol_controller.h",
    "pvtol_controller.c",
    "pvtol_casadi_kernels.h",
    "pvtol_params_default.h",
)

#: CasADi code-generator options. ``pvtol_real`` is the library's scalar type (double, or float under
#: ``-DPVTOL_FLOAT``); ``<math.h>`` is included once by ``pvtol_controller.c`` (with ``<tgmath.h>`` in the
#: float build), not by the kernels. ``avoid_stack`` stays off: CasADi then keeps temporaries in local
#: scalars, which the compiler holds in registers once the kernel is inlined.
CASADI_OPTIONS: dict[str, bool | int | str] = {
    "casadi_real": "pvtol_real",
    "casadi_int": "int",
    "with_header": False,
    "with_export": False,
    "include_math": False,
    "main": False,
    "mex": False,
    "avoid_stack": False,
    "prefix": "pvtol_cg_",
    "indent": 2,
}


@dataclass(frozen=True)
class Kernel:
    """One generated kernel: the C API function it serves and the CasADi function it comes from."""

    api_name: str
    casadi_name: str
    factory: Callable[[], ca.Function]

    @property
    def eval_name(self) -> str:
        """Name of the static C evaluation function that ``pvtol_controller.c`` calls."""
        return f"{self.casadi_name}_eval"


KERNELS: tuple[Kernel, ...] = (
    Kernel("pvtol_controller", "pvtol_cg_controller", casadi_model.controller_function),
    Kernel("pvtol_flat_state", "pvtol_cg_flat_state", casadi_model.flat_state_function),
    Kernel("pvtol_dynamics", "pvtol_cg_dynamics", casadi_model.dynamics_function),
)


def _with_cse(f: ca.Function, name: str) -> ca.Function:
    # Re-trace the function on fresh symbols and merge repeated subexpressions: casadi_model builds sin/cos
    # of theta and u*theta' more than once (in T and again in F). gcc -O2 merges them anyway (no speed
    # difference measured, docs/performance.md), but the kernel should not rely on a compiler doing so.
    args = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
    outs = [ca.cse(o) for o in f.call(args)]
    return ca.Function(name, args, outs, f.name_in(), f.name_out())


def kernel_functions() -> list[ca.Function]:
    """The CasADi functions that are code-generated, renamed so they cannot clash with the C API."""
    return [_with_cse(k.factory(), k.casadi_name) for k in KERNELS]


def casadi_source() -> str:
    """CasADi's raw generated C for :func:`kernel_functions` (before :func:`kernels_source` trims it)."""
    cg = ca.CodeGenerator("pvtol_casadi_kernels.c", CASADI_OPTIONS)
    for f in kernel_functions():
        cg.add(f)
    return str(cg.dump())


_KERNEL_START = re.compile(r"^static int (casadi_f\d+)\(const casadi_real\*\* arg, casadi_real\*\* res, "
                           r"casadi_int\* iw, casadi_real\* w, int mem\) \{$")
_ENTRY_POINT = re.compile(r"^int (\w+)\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, "
                          r"casadi_real\* w, int mem\)\{$")
_FORWARD = re.compile(r"^  return (casadi_f\d+)\(arg, res, iw, w, mem\);$")
_AUX = re.compile(r"^casadi_real (casadi_\w+)\(.*\}$")
_IDENT = re.compile(r"\bcasadi_\w+\b")


def _parse(raw: str) -> tuple[dict[str, list[str]], dict[str, str], dict[str, str], dict[str, str]]:
    """Split CasADi's output into kernel bodies, the entry-point -> kernel map, helpers and their comments."""
    lines = raw.splitlines()
    kernels: dict[str, list[str]] = {}
    comments: dict[str, str] = {}
    entry: dict[str, str] = {}
    aux: dict[str, str] = {}
    i = 0
    while i < len(lines):
        line = lines[i]
        if m := _KERNEL_START.match(line):
            body = []
            i += 1
            while lines[i] != "}":
                body.append(lines[i])
                i += 1
            kernels[m.group(1)] = body
            prev = lines[i - len(body) - 2]
            comments[m.group(1)] = prev if prev.startswith("/* ") else ""
        elif m := _ENTRY_POINT.match(line):
            fwd = _FORWARD.match(lines[i + 1])
            if fwd is None:
                raise RuntimeError(f"unexpected CasADi entry point for {m.group(1)}: {lines[i + 1]!r}")
            entry[m.group(1)] = fwd.group(1)
        elif m := _AUX.match(line):
            aux[m.group(1)] = line
        i += 1
    return kernels, entry, aux, comments


def kernels_source(raw: str | None = None) -> str:
    """``pvtol_casadi_kernels.h``: CasADi's evaluation functions, trimmed and renamed (see module doc).

    Raises
    ------
    RuntimeError
        If CasADi's output does not have the shape this trimming was written for (a different release).
    """
    raw = casadi_source() if raw is None else raw
    kernels, entry, aux, comments = _parse(raw)
    names = {k.casadi_name for k in KERNELS}
    if set(entry) != names or len(kernels) != len(KERNELS):
        raise RuntimeError(f"CasADi output has entry points {sorted(entry)}, expected {sorted(names)}")
    rename = {entry[k.casadi_name]: k.eval_name for k in KERNELS}
    used = set()
    for body in kernels.values():
        used |= set(_IDENT.findall("\n".join(body)))
    unknown = used - {"casadi_real", "casadi_int"} - set(aux) - set(rename)
    if unknown:
        raise RuntimeError(f"CasADi kernels use helpers this generator does not copy: {sorted(unknown)}")

    version = ca.CasadiMeta.version()
    out = [
        f"/* pvtol_casadi_kernels.h: generated by `pvtol-sym codegen` with CasADi {version}. Do not edit.",
        " *",
        " * The evaluation functions of CasADi's code generator, verbatim except that CasADi's run-time",
        " * metadata entry points are dropped, helpers are static, and the unused workspace arguments are cast",
        " * to void. Included by pvtol_controller.c only; not a public header.",
        " */",
        "#ifndef PVTOL_CASADI_KERNELS_H",
        "#define PVTOL_CASADI_KERNELS_H",
        "",
        "#ifndef PVTOL_CONTROLLER_INTERNAL",
        '#error "pvtol_casadi_kernels.h is part of pvtol_controller.c; include pvtol_controller.h instead"',
        "#endif",
        "",
        "#define casadi_real pvtol_real",
        "#define casadi_int int",
    ]
    for cname, new in sorted(rename.items(), key=lambda kv: int(kv[0][len("casadi_f"):])):
        out.append(f"#define {cname} {new}")
    helpers = sorted(a for a in aux if a in used)
    for a in helpers:
        out.append(f"#define {a} pvtol_cg_{a[len('casadi_'):]}")
    out.append("")
    for a in helpers:
        out.append(f"static {aux[a]}")
    for cname in sorted(kernels, key=lambda c: int(c[len("casadi_f"):])):
        out.append("")
        if comments[cname]:
            out.append(comments[cname])
        out.append(f"static int {cname}(const casadi_real** arg, casadi_real** res, casadi_int* iw, "
                   "casadi_real* w, int mem) {")
        out.append("  (void)iw; (void)w; (void)mem;")
        out.extend(kernels[cname])
        out.append("}")
    out += ["", "#endif /* PVTOL_CASADI_KERNELS_H */", ""]
    return "\n".join(out)


def default_u_eps(p: Params) -> float:
    """The singularity threshold used by default everywhere: ``1e-6 m g`` (as in :func:`simulate`)."""
    return 1e-6 * p.hover_thrust


def _c_double(v: float) -> str:
    # repr() is the shortest string that round-trips, so the initialiser is exact and deterministic.
    text = repr(float(v))
    return text if any(c in text for c in ".en") else text + ".0"


def default_params_source(p: Params, u_eps: float | None = None) -> str:
    """``pvtol_params_default.h``: an initialiser ``PVTOL_PARAMS_DEFAULT`` for ``p``."""
    eps = default_u_eps(p) if u_eps is None else float(u_eps)
    kt = ", ".join(_c_double(k) for k in p.k_tra)
    ka = ", ".join(_c_double(k) for k in p.k_alt)
    return "\n".join([
        "/* pvtol_params_default.h: generated by `pvtol-sym codegen`. Do not edit.",
        " *",
        " * The vehicle and gains the library was generated for, as a pvtol_params initialiser:",
        " *   pvtol_params p = PVTOL_PARAMS_DEFAULT;",
        f" * m = {p.m!r} kg, J = {p.J!r} kg m^2, g = {p.g!r} m/s^2, u_eps = 1e-6 m g N.",
        " */",
        "#ifndef PVTOL_PARAMS_DEFAULT_H",
        "#define PVTOL_PARAMS_DEFAULT_H",
        "",
        "#define PVTOL_PARAMS_DEFAULT \\",
        f"  {{ {_c_double(p.m)}, {_c_double(p.J)}, {_c_double(p.g)}, \\",
        f"    {{ {kt} }}, \\",
        f"    {{ {ka} }}, \\",
        f"    {_c_double(eps)} }}",
        "",
        "#endif /* PVTOL_PARAMS_DEFAULT_H */",
        "",
    ])


def _template(name: str) -> str:
    return resources.files("pvtol_sym.codegen").joinpath("c_templates", name).read_text(encoding="utf-8")


def library_sources(p: Params) -> dict[str, str]:
    """File name -> text of the whole library (see :data:`LIBRARY_FILES`)."""
    return {
        "pvtol_controller.h": _template("pvtol_controller.h"),
        "pvtol_controller.c": _template("pvtol_controller.c"),
        "pvtol_casadi_kernels.h": kernels_source(),
        "pvtol_params_default.h": default_params_source(p),
    }


def write_library(p: Params, target: Path) -> list[Path]:
    """Write the embeddable C controller library into ``target`` (replaced whole and atomically).

    The library is C99 with no allocation: the controller ``pvtol_controller.c``/``.h``, the CasADi-generated
    kernels, and the default parameters of ``p`` (``docs/c-api.md``).

    Parameters
    ----------
    p : Params
        Vehicle and gains written into ``pvtol_params_default.h``.
    target : Path
        Output folder; created, or replaced if it holds only an earlier library.

    Returns
    -------
    list of Path
        The files written, in :data:`LIBRARY_FILES` order.

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp()) / "c"
    >>> [f.name for f in write_library(Params(m=1.2, J=0.05), folder)]
    ['pvtol_controller.h', 'pvtol_controller.c', 'pvtol_casadi_kernels.h', 'pvtol_params_default.h']
    >>> import shutil; shutil.rmtree(folder.parent)

    Raises
    ------
    InputError
        If ``target`` exists and is not a folder holding only the library (so that ``--out .`` cannot wipe a
        working directory), or cannot be written.
    """
    target = Path(target)
    if target.exists() or target.is_symlink():
        if not target.is_dir() or target.is_symlink():
            raise InputError(f"--out {target}: exists and is not a folder")
        others = sorted(e.name for e in target.iterdir() if e.name not in LIBRARY_FILES)
        if others:
            raise InputError(f"--out {target}: folder holds other files ({', '.join(others[:3])}"
                             f"{', ...' if len(others) > 3 else ''}); refusing to replace it")
    sources = library_sources(p)
    try:
        with atomic_dir(target) as tmp:
            for name in LIBRARY_FILES:
                (tmp / name).write_bytes(sources[name].encode("utf-8"))
    except OSError as exc:
        raise InputError(f"--out {target}: cannot write ({exc.strerror or exc})") from None
    return [target / name for name in LIBRARY_FILES]


def run_stage(p: Params, out_dir: Path) -> str:
    """The ``c`` stage of ``pvtol-sym all``: the library in ``<out>/c/``."""
    files = write_library(p, Path(out_dir) / "c")
    size = sum(f.stat().st_size for f in files)
    return f"{len(files)} files in c/ ({size} bytes), kernels: {', '.join(k.api_name for k in KERNELS)}"


def find_compiler(cc: str | None = None) -> str:
    """The C compiler to use: ``cc`` if given, else the first of ``cc``, ``gcc``, ``clang`` on PATH.

    Raises
    ------
    InputError
        If none is found.
    """
    for name in [cc] if cc else ["cc", "gcc", "clang"]:
        path = shutil.which(name)
        if path:
            return path
    raise InputError(f"no C compiler found (tried {cc or 'cc, gcc, clang'}); install one or pass --cc")


def compile_library(
    src_dir: Path,
    output: Path,
    *,
    cc: str | None = None,
    flags: Sequence[str] = STRICT_CFLAGS,
    extra_sources: Sequence[Path] = (),
    shared: bool = True,
) -> Path:
    """Compile ``pvtol_controller.c`` of ``src_dir`` (plus ``extra_sources``) into ``output``.

    ``shared=True`` builds a position-independent shared object (for ctypes/cffi); otherwise an executable
    (``extra_sources`` must then hold a ``main``). Links with ``-lm`` only.

    Raises
    ------
    RuntimeError
        With the compiler's messages if compilation fails.
    """
    cmd = [find_compiler(cc), *flags]
    if shared:
        cmd += ["-shared", "-fPIC"]
    cmd += ["-I", str(src_dir), "-o", str(output), str(Path(src_dir) / "pvtol_controller.c")]
    cmd += [str(s) for s in extra_sources]
    cmd.append("-lm")
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"compilation failed ({' '.join(cmd)}):\n{proc.stderr}")
    return Path(output)
