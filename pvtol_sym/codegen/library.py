"""The embeddable C library: CasADi-generated kernels behind a small hand-kept, guarded API.

``pvtol-sym codegen --out DIR`` (and the ``c`` stage of ``pvtol-sym all``) writes four source files:

``pvtol_controller.h``, ``pvtol_controller.c``
    The API and its guards (NULL, parameter, NaN/infinity, singularity and overflow checks), copied verbatim
    from ``pvtol_sym/codegen/c_templates``.
``pvtol_casadi_kernels.h``
    The arithmetic: CasADi's code generator run on the functions of :mod:`pvtol_sym.dynamics.casadi_model` (after
    common-subexpression elimination, so ``sin theta`` and ``cos theta`` are computed once, and with the
    divisions by m and J made products with reciprocals computed once per call). Only CasADi's
    evaluation functions are kept; its run-time metadata entry points (sparsity, names, work sizes,
    checkout/release), which a firmware never calls, are dropped, the one helper it needs is made ``static``,
    and the three unused workspace arguments of CasADi's calling convention are cast to ``void`` so the file
    compiles under ``-Wextra -Werror``. Calls of ``<math.h>`` functions (``sin``, ``cos``) are renamed
    ``pvtol_cg_sin`` ..., macros that name ``sinf`` ... under ``-DPVTOL_FLOAT`` and ``sin`` ... otherwise, so
    the float build needs no ``<tgmath.h>`` (newlib's cannot be used on Cortex-M). :func:`kernels_source`
    checks the shape of CasADi's output and fails loudly if a CasADi release changes it.
``pvtol_params_default.h``
    ``PVTOL_PARAMS_DEFAULT``, an initialiser for the vehicle and gains the generator was given.

and, for build systems, two files that are copied verbatim from ``c_templates`` too:

``CMakeLists.txt``
    The CMake target ``pvtol::controller`` (``add_subdirectory`` + ``target_link_libraries``), its install
    rules and the CMake package ``pvtol_controller``; option ``PVTOL_FLOAT``.
``pvtol_controller.pc.in``
    The pkg-config file that the CMake install configures (``pkg-config --cflags --libs pvtol_controller``).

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
    "MATH_FUNCTIONS",
    "STRICT_CFLAGS",
    "TEMPLATE_FILES",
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
    "CMakeLists.txt",
    "pvtol_controller.pc.in",
)

#: Files of :data:`LIBRARY_FILES` copied verbatim from ``pvtol_sym/codegen/c_templates``.
TEMPLATE_FILES: tuple[str, ...] = (
    "pvtol_controller.h",
    "pvtol_controller.c",
    "CMakeLists.txt",
    "pvtol_controller.pc.in",
)

#: The C99 ``<math.h>`` functions a kernel may call; each has a float version named with an ``f`` suffix.
MATH_FUNCTIONS: frozenset[str] = frozenset({
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh",
    "exp", "expm1", "log", "log1p", "log10", "log2", "sqrt", "cbrt", "pow", "fabs", "floor", "ceil", "fmod",
    "fmin", "fmax", "copysign", "erf", "erfc", "hypot", "round", "trunc",
})

#: CasADi code-generator options. ``pvtol_real`` is the library's scalar type (double, or float under
#: ``-DPVTOL_FLOAT``); ``<math.h>`` is included once by ``pvtol_controller.c``, not by the kernels.
#: ``avoid_stack`` stays off: CasADi then keeps temporaries in local scalars, which the compiler holds in
#: registers once the kernel is inlined.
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


#: Entries of the parameter vector ``p`` (m = 0, J = 1) that the kernels divide by through a reciprocal:
#: each kernel takes an extra last input ``rcp = [1/m, 1/J]``, which ``pvtol_controller.c`` computes once per
#: call. See :func:`_divisions_to_products`.
RECIPROCAL_PARAMS: tuple[int, ...] = (0, 1)


def _divisions_to_products(f: ca.Function) -> tuple[list[ca.SX], list[ca.SX], list[str]]:
    """Replay the SX algorithm of ``f`` on fresh symbols, with ``x / m`` made ``x * rcp[0]`` (J: ``rcp[1]``).

    A division costs 13-20 cycles on x86-64 and 14 on a Cortex-M4F against 1-5 for a product, and the
    controller divides by m four times: one reciprocal per call saves about 8 % of its time (measured,
    docs/performance.md). The reciprocal is a new input symbol, because CasADi folds ``x * (1 / m)`` back
    into ``x / m``. Each product is within 1.5 ulp instead of 0.5 ulp of the quotient, so the kernels are no
    longer bit-identical with the numpy reference (the error bounds of docs/c-api.md hold). Every other
    operation is replayed unchanged, in CasADi's order. Returns the inputs, the outputs and the input names.
    """
    names = [*f.name_in(), "rcp"]
    if "p" not in f.name_in() or "rcp" in f.name_in():
        raise RuntimeError(f"kernel {f.name()} has inputs {f.name_in()}: expected a 'p' and no 'rcp'")
    args = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
    rcp = ca.SX.sym("rcp", len(RECIPROCAL_PARAMS))
    p_index = f.name_in().index("p")
    slot_of = {k: j for j, k in enumerate(RECIPROCAL_PARAMS)}
    outs = [ca.SX.zeros(f.sparsity_out(i)) for i in range(f.n_out())]
    w: dict[int, ca.SX] = {}
    src: dict[int, tuple[int, int]] = {}  # work slot -> (input, nonzero) while it holds an input unchanged
    for k in range(f.n_instructions()):
        op, i, o = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            w[o[0]] = args[i[0]].nz[i[1]]
            src[o[0]] = (i[0], i[1])
            continue
        if op == ca.OP_OUTPUT:
            outs[o[0]].nz[o[1]] = w[i[0]]
            continue
        if op == ca.OP_CONST:
            w[o[0]] = ca.SX(f.instruction_constant(k))
        elif op == ca.OP_DIV and src.get(i[1], (-1, -1))[0] == p_index and src[i[1]][1] in slot_of:
            w[o[0]] = w[i[0]] * rcp[slot_of[src[i[1]][1]]]
        elif len(i) == 2:
            w[o[0]] = ca.SX.binary(op, w[i[0]], w[i[1]])
        else:
            w[o[0]] = ca.SX.unary(op, w[i[0]])
        src.pop(o[0], None)
    return [*args, rcp], outs, names


def _kernel(f: ca.Function, name: str) -> ca.Function:
    # Re-trace the function on fresh symbols (with the reciprocals above) and merge repeated subexpressions:
    # casadi_model builds sin/cos of theta and u*theta' more than once (in T and again in F). gcc -O2 merges
    # them anyway, but the kernel should not rely on a compiler doing so.
    args, outs, names = _divisions_to_products(f)
    return ca.Function(name, args, [ca.cse(o) for o in outs], names, f.name_out())


def kernel_functions() -> list[ca.Function]:
    """The CasADi functions that are code-generated, renamed so they cannot clash with the C API."""
    return [_kernel(k.factory(), k.casadi_name) for k in KERNELS]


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
_CALL = re.compile(r"\b([A-Za-z_]\w*)\(")


def _rename_math(line: str) -> str:
    """``cos(a00)`` -> ``pvtol_cg_cos(a00)``: a macro for ``cos`` or ``cosf`` (see :func:`kernels_source`)."""
    return _CALL.sub(lambda m: f"pvtol_cg_{m.group(1)}(" if m.group(1) in MATH_FUNCTIONS else m.group(0), line)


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
    code = "\n".join([*(ln for body in kernels.values() for ln in body), *(aux[a] for a in aux if a in used)])
    calls = set(_CALL.findall(code))
    others = calls - MATH_FUNCTIONS - set(aux) - set(rename)
    if others:
        raise RuntimeError(f"CasADi kernels call functions this generator does not map: {sorted(others)}")
    math = sorted(calls & MATH_FUNCTIONS)

    version = ca.CasadiMeta.version()
    out = [
        f"/* pvtol_casadi_kernels.h: generated by `pvtol-sym codegen` with CasADi {version}. Do not edit.",
        " *",
        " * The evaluation functions of CasADi's code generator, verbatim except that CasADi's run-time",
        " * metadata entry points are dropped, helpers are static, the unused workspace arguments are cast",
        " * to void, and math calls name pvtol_cg_<f>: <f>f in the float build (no <tgmath.h> needed), <f>",
        " * otherwise. Included by pvtol_controller.c only; not a public header.",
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
    if math:
        out.append("#ifdef PVTOL_FLOAT")
        out += [f"#define pvtol_cg_{f} {f}f" for f in math]
        out.append("#else")
        out += [f"#define pvtol_cg_{f} {f}" for f in math]
        out += ["#endif", ""]
    for a in helpers:
        out.append(f"static {_rename_math(aux[a])}")
    for cname in sorted(kernels, key=lambda c: int(c[len("casadi_f"):])):
        out.append("")
        if comments[cname]:
            out.append(comments[cname])
        out.append(f"static int {cname}(const casadi_real** arg, casadi_real** res, casadi_int* iw, "
                   "casadi_real* w, int mem) {")
        out.append("  (void)iw; (void)w; (void)mem;")
        out.extend(_rename_math(line) for line in kernels[cname])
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

    def lit(v: float) -> str:
        return f"PVTOL_REAL_C({_c_double(v)})"

    kt = ", ".join(lit(k) for k in p.k_tra)
    ka = ", ".join(lit(k) for k in p.k_alt)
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
        "/* A constant of type pvtol_real: 1.5 or 1.5f, so the float build needs no conversion (-Wconversion). */",
        "#ifdef PVTOL_FLOAT",
        "#define PVTOL_REAL_C(x) x##f",
        "#else",
        "#define PVTOL_REAL_C(x) x",
        "#endif",
        "",
        "#define PVTOL_PARAMS_DEFAULT \\",
        f"  {{ {lit(p.m)}, {lit(p.J)}, {lit(p.g)}, \\",
        f"    {{ {kt} }}, \\",
        f"    {{ {ka} }}, \\",
        f"    {lit(eps)} }}",
        "",
        "#endif /* PVTOL_PARAMS_DEFAULT_H */",
        "",
    ])


def _template(name: str) -> str:
    return resources.files("pvtol_sym.codegen").joinpath("c_templates", name).read_text(encoding="utf-8")


def library_sources(p: Params) -> dict[str, str]:
    """File name -> text of the whole library (see :data:`LIBRARY_FILES`)."""
    sources = {name: _template(name) for name in TEMPLATE_FILES}
    sources["pvtol_casadi_kernels.h"] = kernels_source()
    sources["pvtol_params_default.h"] = default_params_source(p)
    return {name: sources[name] for name in LIBRARY_FILES}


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
    ['pvtol_controller.h', 'pvtol_controller.c', 'pvtol_casadi_kernels.h', 'pvtol_params_default.h', 'CMakeLists.txt',
     'pvtol_controller.pc.in']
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
