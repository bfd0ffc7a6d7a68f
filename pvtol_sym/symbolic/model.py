"""The symbolic PVTOL model (SymPy): symbols, eqs (4)-(6) and the dynamic extension.

Time derivatives are plain symbols (``u1`` is u', ``th2`` is theta'', ``x3`` is x'''), so expressions stay
small and can be compared, printed and lambdified directly. :func:`time_derivative` applies the chain rule
through the extended state.
"""

from __future__ import annotations

import sympy as sp

__all__ = [
    "FLAT_SYMBOLS",
    "GAIN_SYMBOLS",
    "INPUTS",
    "LINEAR_INPUTS",
    "PARAMS",
    "REF_SYMBOLS",
    "STATE",
    "J",
    "g",
    "m",
    "symbols_namespace",
    "time_derivative",
    "vector_field",
]

m, J, g = sp.symbols("m J g", positive=True)
PARAMS = (m, J, g)

x, x1, z, z1, th, th1, u, u1 = sp.symbols("x x1 z z1 th th1 u u1", real=True)
#: Extended state in the package's order [x, x', z, z', theta, theta', u, u'].
STATE = (x, x1, z, z1, th, th1, u, u1)

u2, tau = sp.symbols("u2 tau", real=True)
#: Inputs of the extended model: u'' and the torque.
INPUTS = (u2, tau)

th2 = sp.Symbol("th2", real=True)

ul1, ul2 = sp.symbols("ul1 ul2", real=True)
#: The new input of the linearised system, eq (22): [x'''', z''''] = u_l.
LINEAR_INPUTS = (ul1, ul2)

#: Names for the flat outputs and their derivatives, as the paper writes them (x2 is x'', z4 is z'''').
FLAT_SYMBOLS = {name: sp.Symbol(name, real=True) for name in ("x2", "x3", "x4", "z2", "z3", "z4")}

#: Reference: x_d, z_d and their derivatives up to the fourth (xd2 is x_d'').
REF_SYMBOLS = {f"{q}d{k}": sp.Symbol(f"{q}d{k}", real=True) for q in ("x", "z") for k in range(5)}


#: Gains of eq (38): K{i}{j} acts on the (i-1)-th derivative error of channel j (1: x, 2: z).
GAIN_SYMBOLS = {f"K{i}{j}": sp.Symbol(f"K{i}{j}", positive=True) for j in (1, 2) for i in range(1, 5)}


def vector_field() -> dict[sp.Symbol, sp.Expr]:
    """d/dt of each extended-state symbol (and of theta'), from eqs (4)-(6) and the extension."""
    return {
        x: x1,
        x1: -u * sp.sin(th) / m,  # eq (4)
        z: z1,
        z1: u * sp.cos(th) / m - g,  # eq (5)
        th: th1,
        th1: th2,  # eq (6) is th2 = tau / J; kept symbolic until eq (13)
        u: u1,
        u1: u2,
    }


def time_derivative(expr: sp.Expr, field: dict[sp.Symbol, sp.Expr] | None = None) -> sp.Expr:
    """Total time derivative of ``expr`` along ``field`` (default :func:`vector_field`)."""
    f = vector_field() if field is None else field
    return sp.expand(sum((sp.diff(expr, s) * ds for s, ds in f.items()), sp.Integer(0)))


def symbols_namespace() -> dict[str, object]:
    """Every symbol by name, for parsing the paper's transcription."""
    ns: dict[str, object] = {str(s): s for s in (*PARAMS, *STATE, *INPUTS, th2, *LINEAR_INPUTS)}
    ns.update(FLAT_SYMBOLS)
    ns.update(REF_SYMBOLS)
    ns.update(GAIN_SYMBOLS)
    return ns
