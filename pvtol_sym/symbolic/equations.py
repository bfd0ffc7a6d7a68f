"""Comparing the paper's printed equations with the derivation.

Each printed expression is parsed in a namespace where the paper's names take their derived meaning
(x3 is the derived x''', xi is the derived state of the reading under test, ...). Names that a printed
equation *defines* (E, gamma_u, ...) are bound to their printed values, so an error propagates to the
equations that use it, exactly as it would for a reader; the verifier then retries with the derived values to
tell an inherited error from a new one.

Equality is decided numerically first (exact rational points, 40 significant digits: a difference above
1e-20 is a certain mismatch), then confirmed symbolically; a symbolic failure on an expression that vanishes
at every sample point falls back to more sample points at 60 digits, and the method is reported.
"""

from __future__ import annotations

import random
import re
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from itertools import product

import sympy as sp

from pvtol_sym.symbolic.derivation import READINGS, Derivation, Reading, derive, equilibrium, is_zero
from pvtol_sym.symbolic.model import (
    FLAT_SYMBOLS,
    GAIN_SYMBOLS,
    LINEAR_INPUTS,
    REF_SYMBOLS,
    STATE,
    J,
    m,
    symbols_namespace,
    th2,
    time_derivative,
    vector_field,
)
from pvtol_sym.symbolic.paper import PrintedEquation, printed_equations

__all__ = [
    "LATEX_NAMES",
    "Comparison",
    "compare_equation",
    "derived_quantities",
    "equal",
    "latex",
    "parse_printed",
]

x, x1, z, z1, th, th1, u, u1 = STATE
u2, tau = sp.symbols("u2 tau", real=True)
#: The lower-case k_{3,2} that (50) prints (a name defined nowhere in the paper).
K32_LOWER = sp.Symbol("k32", real=True)
thd, thd1, ud, ud1 = sp.symbols("thd thd1 ud ud1", real=True)

LATEX_NAMES: dict[sp.Symbol, str] = {
    x1: r"\dot{x}", z1: r"\dot{z}", th: r"\theta", th1: r"\dot{\theta}", th2: r"\ddot{\theta}",
    u1: r"\dot{u}", u2: r"\ddot{u}", tau: r"\tau",
    FLAT_SYMBOLS["x2"]: r"\ddot{x}", FLAT_SYMBOLS["z2"]: r"\ddot{z}",
    FLAT_SYMBOLS["x3"]: r"x^{(3)}", FLAT_SYMBOLS["z3"]: r"z^{(3)}",
    FLAT_SYMBOLS["x4"]: r"x^{(4)}", FLAT_SYMBOLS["z4"]: r"z^{(4)}",
    sp.Symbol("ul1", real=True): r"u_{l,1}", sp.Symbol("ul2", real=True): r"u_{l,2}",
    thd: r"\theta_d", thd1: r"\dot{\theta}_d", ud: "u_d", ud1: r"\dot{u}_d",
}
for _q in ("x", "z"):
    for _k, _name in enumerate(("{q}_d", r"\dot{{{q}}}_d", r"\ddot{{{q}}}_d", "{q}_d^{{(3)}}", "{q}_d^{{(4)}}")):
        LATEX_NAMES[REF_SYMBOLS[f"{_q}d{_k}"]] = _name.format(q=_q)
for _name, _sym in GAIN_SYMBOLS.items():
    LATEX_NAMES[_sym] = f"K_{{{_name[1]},{_name[2]}}}"


def latex(expr: object) -> str:
    """LaTeX with the paper's notation for derivatives (x^{(3)}, \\dot{\\theta}, ...)."""
    return sp.latex(expr, symbol_names=LATEX_NAMES)


def _sample_values(symbols: set[sp.Symbol], seed: int) -> dict[sp.Symbol, sp.Rational]:
    rng = random.Random(seed)
    # Rational points in [1/2, 2]: inside every domain the paper uses (u > 0, J > 0, angles away from 0).
    return {s: sp.Rational(rng.randint(50, 200), 100) for s in sorted(symbols, key=str)}


def equal(a: sp.Expr | sp.MatrixBase, b: sp.Expr | sp.MatrixBase) -> tuple[bool, str]:
    """Decide ``a == b`` for expressions or matrices of the same shape; returns (verdict, method)."""
    if isinstance(a, sp.MatrixBase) != isinstance(b, sp.MatrixBase):
        return False, "one side is a matrix, the other a scalar"
    if isinstance(a, sp.MatrixBase) and isinstance(b, sp.MatrixBase) and a.shape != b.shape:
        return False, f"shapes differ: {a.shape} vs {b.shape}"
    diff = sp.Matrix(a) - sp.Matrix(b) if isinstance(a, sp.MatrixBase) else sp.sympify(a) - sp.sympify(b)
    syms = diff.free_symbols
    items = list(diff) if isinstance(diff, sp.MatrixBase) else [diff]
    # evalf with subs= evaluates at the exact rational point with mpmath's precision tracking (it raises the
    # working precision where terms cancel), without building the exact substituted expression first.
    for seed in range(3):
        point = _sample_values(syms, seed)
        if any(abs(sp.N(v, 40, subs=point)) > 1e-20 for v in items):
            return False, "differs at an exact sample point (|difference| > 1e-20 at 40 digits)"
    if is_zero(diff):
        return True, "symbolic: difference reduces to 0"
    for seed in range(3, 12):
        point = _sample_values(syms, seed)
        if any(abs(sp.N(v, 60, subs=point)) > 1e-40 for v in items):
            return False, "differs at an exact sample point (60 digits)"
    return True, "numeric: difference below 1e-40 at 12 exact sample points (60 digits)"


#: The coordinates xi_1..xi_8 of a reading, for equations checked along the derived linear model (25).
XI = sp.Matrix(sp.symbols("xi_1:9", real=True))


@cache
def linear_field(reading: str) -> dict[sp.Symbol, sp.Expr]:
    """d/dt of each coordinate along the derived linear model xi' = A xi + B u_l + gamma, and of the reference."""
    r = derive().readings[reading]
    rhs = r.A * XI + r.B * sp.Matrix(LINEAR_INPUTS) + r.gamma
    return {**dict(zip(XI, rhs, strict=True)), **_REF_FIELD}


@cache
def derived_quantities(reading: str, linear: bool = False) -> dict[str, sp.Expr | sp.MatrixBase]:
    """The derived meaning of every name the transcription uses, in one reading of the paper's state.

    With ``linear``, xi is the vector of coordinates :data:`XI` (the state enters only through it), for the
    proof steps that are checked along the derived linear model (25) rather than through the plant.
    """
    d: Derivation = derive()
    r: Reading = d.readings[reading]
    xi = XI if linear else r.T
    ref = d.ref
    mx4, mz4 = d.mx4_th2, d.mz4_th2
    a_tra = r.A[0::2, 0::2]
    xi_d_flat = _flat_map_at(d, {x: REF_SYMBOLS["xd0"], x1: REF_SYMBOLS["xd1"], z: REF_SYMBOLS["zd0"],
                                 z1: REF_SYMBOLS["zd1"], th: thd, th1: thd1, u: ud, u1: ud1})
    ref_dot = sp.Matrix([*ref[2:, 0], d.ref4[0], d.ref4[1]])
    zd2 = sp.expand(xi_d_flat[5])
    dz2 = sp.expand(d.z2 - zd2)
    e = xi - ref  # the tracking error of (62); its equilibrium under (60) is solved for in this reading
    e_star = r.xi_star_tracking - ref
    return {
        # the model (4)-(7) and Definition 1
        "p": sp.Matrix([x, z]), "mx2": sp.expand(m * d.x2), "mz2": sp.expand(m * d.z2), "Jth2": J * th2,
        "xi_hat": sp.Matrix(STATE[:6]),
        "K_rows": sp.Matrix([list(d.K[0, 0::2]), list(d.K[1, 1::2])]),
        # errors from the equilibrium of the reading (what the proofs' Delta's must be for V(xi*) = 0)
        "Delta_xi_alt": xi[1::2, :] - r.xi_star[1::2, :],
        "e": e, "e_tra": e[0::2, :], "e_alt": e[1::2, :], "e_star": e_star,
        "Delta_e_alt": e[1::2, :] - e_star[1::2, :],
        "Delta_z": z - REF_SYMBOLS["zd0"],
        # derivatives of the flat outputs, from eqs (4), (5), (9)-(12)
        "x2": d.x2, "z2": d.z2, "x3": d.mx3 / m, "z3": d.mz3 / m, "x4": mx4 / m, "z4": mz4 / m,
        "E": d.E, "F": d.F, "detE": d.detE, "Einv": d.Einv, "feedback": d.feedback,
        "xi": xi, "xidot": r.xidot_open,
        "xi_tra": xi[0::2, :], "xi_alt": xi[1::2, :],
        "xi_tra_dot": r.xidot_open[0::2, :], "xi_alt_dot": r.xidot_open[1::2, :],
        "A": r.A, "B": r.B, "gamma": r.gamma,
        "A_tra": a_tra, "B_tra": r.B[0::2, 0:1], "A_alt": r.A[1::2, 1::2], "B_alt": r.B[1::2, 1:2],
        "gamma_alt": r.gamma[1::2, :],
        "K": d.K, "K1": d.K1, "K2": d.K2,
        "gamma_u": r.gamma_u, "xi_star": r.xi_star, "xi_star_tracking": r.xi_star_tracking,
        "ul_42": -d.K * (xi - r.gamma_u),
        "ul_46": -(d.K1 * xi[0::2, :])[0],
        "ul_47": -(d.K2 * (xi - r.gamma_u)[1::2, :])[0],
        "ul_60": -d.K * (xi - ref - r.gamma_u),
        "control_87": r.control_87,
        # The reference is the flat map applied to the desired motion (desired thrust, not the plant's).
        "xi_d": ref, "xi_d_54": xi_d_flat, "xi_d_dot": ref_dot,
        "xi_tra_d": ref[0::2, :], "xi_alt_d": ref[1::2, :],
        "xi_tra_d_dot": ref_dot[0::2, :], "xi_alt_d_dot": ref_dot[1::2, :],
        "dz2_84": dz2, "dz2_u0_85": sp.Abs(dz2.subs(u, 0)),
        "ul": sp.Matrix(sp.symbols("ul1 ul2", real=True)),
        "T": lambda *args: _flat_map_at(d, dict(zip(STATE, args, strict=True))),
    }


def _flat_map_at(d: Derivation, values: dict[sp.Symbol, sp.Expr]) -> sp.Matrix:
    return d.T.subs(values, simultaneous=True)


_FLAT_NAMES = ("x2", "z2", "x3", "z3", "x4", "z4")


#: d/dt along the model with u'' and theta'' free, and along the reference (x_d^(k)' = x_d^(k+1)).
_REF_FIELD = {REF_SYMBOLS[f"{q}d{k}"]: REF_SYMBOLS[f"{q}d{k + 1}"] for q in ("x", "z") for k in range(4)}


def _ddt(expr: sp.Expr | sp.MatrixBase, reading: str, linear: bool) -> sp.Expr | sp.MatrixBase:
    """``ddt(...)`` of the transcription: total time derivative along the plant (flat-output names first take
    their meaning), or along the derived linear model (25) with ``linear``."""
    field = linear_field(reading) if linear else {**vector_field(), **_REF_FIELD}
    e = _meaning(expr, reading, None)
    if isinstance(e, sp.MatrixBase):
        return e.applyfunc(lambda v: time_derivative(v, field))
    return time_derivative(sp.sympify(e), field)


def _namespace(reading: str, defined: dict[str, object], linear: bool = False) -> dict[str, object]:
    ns = symbols_namespace()
    ns.update({"thd": thd, "thd1": thd1, "ud": ud, "ud1": ud1, "k32": K32_LOWER})
    ns["ddt"] = lambda e: _ddt(e, reading, linear)
    ns.update({k: getattr(sp, k) for k in ("Matrix", "BlockMatrix", "sin", "cos", "sqrt", "Abs", "eye", "zeros")})
    q = derived_quantities(reading, linear)
    ns.update({k: v for k, v in q.items() if k not in _FLAT_NAMES})
    ns.update(defined)
    return ns


def _meaning(expr: sp.Expr | sp.MatrixBase, reading: str, closed_by: sp.MatrixBase | None,
             law: sp.MatrixBase | None = None) -> sp.Expr:
    q = derived_quantities(reading)
    subs = {FLAT_SYMBOLS[n]: q[n] for n in _FLAT_NAMES}
    out = _replace(_replace(expr, subs), {th2: tau / J})
    if closed_by is not None:
        out = _replace(out, {u2: closed_by[0], tau: closed_by[1]})
    if law is not None:
        out = _replace(out, dict(zip(LINEAR_INPUTS, law, strict=True)))
    return out


def _replace(expr: object, mapping: dict[sp.Symbol, sp.Expr]) -> sp.Expr | sp.MatrixBase:
    """Put expressions in for symbols, all at once: ``xreplace``, the structural form of
    ``subs(..., simultaneous=True)`` for symbol keys (same result, ~5x faster on the derived expressions)."""
    e = expr if isinstance(expr, sp.MatrixBase | sp.Basic) else sp.sympify(expr)
    return e.xreplace(mapping) if mapping else e


@dataclass(frozen=True)
class Comparison:
    """The outcome of checking one printed equation."""

    eq: PrintedEquation
    status: str  # confirmed | corrected | conditional
    derived_latex: str
    detail: str
    holds_as_printed_in: tuple[str, ...] = ()  # the readings of xi in which it holds with no change


def parse_printed(text: str, reading: str = "flat") -> sp.Expr | sp.MatrixBase:
    """Parse a transcribed expression (SymPy syntax of ``paper_equations.toml``) with the names' derived
    meanings in ``reading``; defined names (E, gamma_u, ...) take their derived values."""
    return _parse(text, _namespace(reading, {}))


def _parse(text: str, ns: dict[str, object]) -> sp.Expr | sp.MatrixBase:
    return sp.parse_expr(text, local_dict=ns)


def _assumptions(items: tuple[str, ...]) -> dict[sp.Symbol, sp.Expr]:
    out: dict[sp.Symbol, sp.Expr] = {}
    for a in items:
        name, value = (s.strip() for s in a.split("="))
        out[sp.Symbol(name, real=True)] = sp.parse_expr(value, local_dict=symbols_namespace())
    return out


def _holds(
    eq: PrintedEquation, reading: str, derived_names: tuple[str, ...], assume: bool, printed_defs: dict[str, str]
) -> tuple[bool, str, Callable[[], list[str]]]:
    """Does ``eq`` hold in this reading, with the names in ``derived_names`` taken as derived (the others as
    printed), with or without its assumptions? Returns ``(holds, method, explain)``; ``explain()`` gives the
    differences as text, computed only when a verdict quotes them (most tried readings are never quoted)."""
    linear = eq.context == "linear"
    q = derived_quantities(reading, linear)
    defined = dict(_parsed_definitions(reading, linear, derived_names, tuple(printed_defs.items())))
    ns = _namespace(reading, defined, linear)
    closed_by = None
    if eq.context == "closed":
        closed_by = defined.get("feedback", q["feedback"])
        closed_by = _meaning(closed_by, reading, None)
    subs = _assumptions(eq.assume) if assume else {}
    at = _assumptions(eq.at)
    law = None
    if eq.law:
        law = sp.Matrix([_meaning(sp.sympify(_parse(t, ns)), reading, None) for t in eq.law])
    if eq.kind == "identity":
        members = [_replace(_replace(_meaning(_parse(s, ns), reading, closed_by, law), at), subs) for s in eq.sides]
        verdicts = [equal(members[0], other) for other in members[1:]]
        ok = all(v for v, _ in verdicts)
        return ok, "; ".join(sorted({m for _, m in verdicts})), cache(lambda: _chain_differences(eq, members, verdicts))
    assert eq.printed is not None and eq.derived is not None
    printed = _replace(_replace(_meaning(_parse(eq.printed, ns), reading, closed_by, law), at), subs)
    derived = _derived_value(eq.derived, reading, defined, linear)
    derived = _replace(_replace(_meaning(derived, reading, closed_by, law), at), subs)
    ok, method = equal(printed, derived)
    return ok, method, cache(lambda: [] if ok else _value_differences(printed, derived, method))


def _chain_differences(eq: PrintedEquation, members: list[sp.Expr | sp.MatrixBase],
                       verdicts: list[tuple[bool, str]]) -> list[str]:
    diffs = [f"member {k + 1} `{eq.sides[k]}` is not equal to member 1 `{eq.sides[0]}`"
             + _difference_text(members[k], members[0])
             for k, (ok, _) in enumerate(verdicts, start=1) if not ok]
    if diffs and len(members) > 2:  # a chain of steps: name the first step that breaks it
        for k in range(len(members) - 1):
            if not equal(members[k], members[k + 1])[0]:
                diffs.insert(0, f"the chain first breaks at step {k + 1} -> {k + 2} (`{eq.sides[k]}` = "
                                f"`{eq.sides[k + 1]}`" + _difference_text(members[k + 1], members[k]) + ")")
                break
    return diffs


def _value_differences(printed: sp.Expr | sp.MatrixBase, derived: sp.Expr | sp.MatrixBase, method: str) -> list[str]:
    diffs = []
    if isinstance(printed, sp.MatrixBase) and isinstance(derived, sp.MatrixBase):
        if printed.shape == derived.shape:
            flat_p, flat_d = list(printed), list(derived)
            idx = [i for i in range(len(flat_p)) if not equal(flat_p[i], flat_d[i])[0]]
            label = "entry" if derived.shape[1] == 1 or derived.shape[0] == 1 else "entry (row-major)"
            for i in idx:
                diffs.append(f"{label} {i + 1}" + _difference_text(flat_p[i], flat_d[i]))
    else:
        diffs.append(method + _difference_text(printed, derived))
    return diffs


@cache
def _parsed_definitions(reading: str, linear: bool, derived_names: tuple[str, ...],
                        printed_defs: tuple[tuple[str, str], ...]) -> dict[str, object]:
    """The printed definitions parsed in order, each seeing the ones before it (shared by every equation that
    uses the same definitions: parsing them is most of the cost of a comparison otherwise)."""
    defined: dict[str, object] = {}
    base = _namespace(reading, {}, linear)
    for name, text in printed_defs:
        if name == "T" or name in derived_names:
            continue  # T(...) is used as a function of the desired motion; its entries are checked in eq24
        defined[name] = _parse(text, base)
        base[name] = defined[name]
    return defined


def _difference_text(printed: object, derived: object, limit: int = 160) -> str:
    """`` (printed ..., derived ..., difference ...)`` when short enough to read, else the shortest part."""
    try:
        p_e, d_e = sp.sympify(printed), sp.sympify(derived)
        if sp.count_ops(p_e) + sp.count_ops(d_e) > 200:
            return " (too long to print here)"
        d = sp.expand(_pythagoras(sp.expand(p_e - d_e)))
    except (TypeError, ValueError, sp.SympifyError):
        return ""
    text = f": printed {_short(p_e)}, derived {_short(d_e)}, printed - derived = {_short(d)}"
    if len(text) <= limit:
        return text
    return f": printed - derived = {_short(d)}" if len(_short(d)) < limit else " (too long to print here)"


def _pythagoras(e: sp.Expr | sp.MatrixBase) -> sp.Expr | sp.MatrixBase:
    """sin^2 -> 1 - cos^2, enough to show a difference without trigsimp's phase-shifted forms."""
    def is_sin_power(t: sp.Basic) -> bool:
        return bool(t.is_Pow and t.exp.is_Integer and t.exp >= 2 and isinstance(t.base, sp.sin))

    for _ in range(8):  # sin^n -> sin^(n-2) (1 - cos^2), a power at a time
        new = sp.expand(e.replace(is_sin_power,
                                  lambda t: t.base ** (t.exp - 2) * (1 - sp.cos(t.base.args[0]) ** 2)))
        if new == e:
            break
        e = new
    return e


def _short(e: object) -> str:
    if isinstance(e, sp.MatrixBase):
        return str(e.tolist())
    return sp.sstr(e)


#: Derived quantities that the paper states in terms of a printed definition: an equilibrium claimed for
#: (42) with gamma_u of (43) is solved with that gamma_u, so an error in (43) shows up here as it would for a reader.
_DEPENDS: dict[str, tuple[str, ...]] = {"xi_star": ("gamma_u",), "xi_star_tracking": ("gamma_u",),
                                        "e_star": ("gamma_u",)}


def _derived_value(name: str, reading: str, defined: dict[str, object],
                   linear: bool = False) -> sp.Expr | sp.MatrixBase:
    q = derived_quantities(reading, linear)
    if name in _DEPENDS and "gamma_u" in defined:
        gu = defined["gamma_u"]
        assert isinstance(gu, sp.MatrixBase)
        eq_ = equilibrium(q["A"], q["B"], q["K"], q["gamma"], sp.Matrix(gu))
        return eq_ if name in ("xi_star", "e_star") else q["xi_d"] + eq_
    value = q[name]
    assert not callable(value)
    return value


def _derived_latex(eq: PrintedEquation, reading: str) -> str:
    linear = eq.context == "linear"
    q = derived_quantities(reading, linear)
    if eq.kind == "value":
        assert eq.derived is not None
        val = q[eq.derived]
        lhs = eq.latex.split(":=")[0].split("=")[0].strip()
        lhs = lhs.removeprefix(r"\begin{aligned}").rstrip("&").strip()  # a printed aligned block's first lhs
        return f"{lhs} = {latex(val)}"
    ns = _namespace(reading, {}, linear)
    closed_by = q["feedback"] if eq.context == "closed" else None
    law = sp.Matrix([_meaning(sp.sympify(_parse(t, ns)), reading, None) for t in eq.law]) if eq.law else None
    first = _parse(eq.sides[0], ns)
    value = _replace(_replace(_meaning(first, reading, closed_by, law), _assumptions(eq.at)), _assumptions(eq.assume))
    if isinstance(value, sp.MatrixBase):
        value = sp.Matrix(value.shape[0], value.shape[1], [sp.factor_terms(sp.trigsimp(e)) for e in value])
    else:
        value = sp.factor_terms(sp.trigsimp(value))
    return f"{latex(first)} = {latex(value)}"


_DESCRIBE = {
    "shifted": "the sixth entry of xi read as u cos(theta)/m = z'' + g (not z'' as eq (23) defines it)",
    "derived": "{names} taken with its derived value instead of as printed",
}


def compare_equation(eq: PrintedEquation, printed_defs: dict[str, str] | None = None) -> Comparison:
    """Check one printed equation: confirmed, conditional (name the extra assumption) or corrected."""
    if printed_defs is None:
        printed_defs = _printed_definitions(exclude=eq.id)
    used = sorted(n for n in printed_defs
                  if n != "T" and (_uses(eq, n) or n in _DEPENDS.get(eq.derived or "", ())))
    # Fewest changes first: as printed, then one name at a time with its derived value, then all of them.
    refs_modes: list[tuple[str, ...]] = [()] + [(n,) for n in used] + ([tuple(used)] if len(used) > 1 else [])
    assume_modes = [False, True] if eq.assume else [False]
    memo: dict[tuple[str, tuple[str, ...], bool], tuple[bool, str, Callable[[], list[str]]]] = {}

    def holds(reading: str, refs: tuple[str, ...], assume: bool) -> tuple[bool, str, Callable[[], list[str]]]:
        if (reading, refs, assume) not in memo:  # each combination is asked for up to three times below
            memo[reading, refs, assume] = _holds(eq, reading, refs, assume, printed_defs)
        return memo[reading, refs, assume]

    as_printed = tuple(r for r in READINGS if holds(r, (), False)[0])
    failures: list[Callable[[], list[str]]] = []

    def first_failure_text() -> list[str]:
        """The differences of the first failed mode that has any to show (as the verdict text quotes)."""
        return next((d for d in (explain() for explain in failures) if d), [])

    for assume, refs, reading in product(assume_modes, refs_modes, READINGS):
        ok, method, explain = holds(reading, refs, assume)
        if not ok:
            failures.append(explain)
            continue
        first_failure = first_failure_text()
        if (reading, refs, assume) == ("flat", (), False):
            return Comparison(eq, "confirmed", _derived_latex(eq, "flat"), f"holds as printed ({method})", as_printed)
        needs = []
        if reading == "shifted":
            needs.append(_DESCRIBE["shifted"])
        if refs:
            needs.append(_DESCRIBE["derived"].format(names=", ".join(refs)))
        if assume:
            needs.append("the assumption " + ", ".join(eq.assume))
        text = "holds only with " + "; and ".join(needs)
        if first_failure:
            text += ". As printed: " + "; ".join(first_failure)
        if reading != "flat" and (refs or assume):
            in_reading = holds(reading, (), False)[2]()
            if in_reading and in_reading != first_failure:
                text += f". In the {reading} reading, as printed: " + "; ".join(in_reading)
        return Comparison(eq, "conditional", _derived_latex(eq, reading), text, as_printed)
    other = ""
    first_failure = first_failure_text()
    diffs_shift = holds("shifted", refs_modes[-1], assume_modes[-1])[2]()
    if diffs_shift and diffs_shift != first_failure:
        other = " In the shifted reading (xi_6 = z'' + g): " + "; ".join(diffs_shift) + "."
    return Comparison(
        eq, "corrected", _derived_latex(eq, "flat"),
        "the printed form differs from the derivation: " + "; ".join(first_failure or ["differs"]) + "." + other,
        as_printed,
    )


def _printed_definitions(exclude: str) -> dict[str, str]:
    """Names defined by printed equations, ordered so that each comes after the names it uses."""
    defs = {e.defines: e.printed for e in printed_equations() if e.defines and e.printed and e.id != exclude}
    ordered: dict[str, str] = {}
    while len(ordered) < len(defs):
        progress = False
        for name, text in defs.items():
            if name in ordered:
                continue
            if all(dep in ordered or dep == name or not _mentions(text, dep) for dep in defs):
                ordered[name] = text
                progress = True
        if not progress:
            raise ValueError(f"circular definitions among {sorted(set(defs) - set(ordered))}")
    return ordered


def _mentions(text: str, name: str) -> bool:
    return re.search(rf"\b{name}\b", text) is not None


def _uses(eq: PrintedEquation, name: str) -> bool:
    return any(_mentions(t, name) for t in (*eq.sides, *eq.law, eq.printed or ""))
