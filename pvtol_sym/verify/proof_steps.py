"""Verdicts on the proof steps of Theorems 1-4 that are not equations between two expressions.

The Lyapunov steps (48), (51)-(53), (72)-(75), (78), (79) are checked as polynomial identities in fresh
coordinates (``w`` for the altitude error the proof uses, ``v`` for the translation error) with symbolic
symmetric ``P`` and the printed closed-loop matrices: small exact problems, vehicle-independent, so their
results are cached on disk with the symbolic comparisons. Whether ``w = 0`` is the equilibrium (so that
``V(xi*) = 0``) is decided with the derived equilibria of each reading of the paper's state. The definitions
(2)-(3) and the conclusions (81), (86) lean on computed verdicts named in their details.
"""

from __future__ import annotations

from typing import Any

import sympy as sp

from pvtol_sym.symbolic.equations import derived_quantities, latex
from pvtol_sym.symbolic.model import GAIN_SYMBOLS, g, m

__all__ = ["lyapunov_step", "motor_definitions", "printed_radius", "region_step", "zero_at_equilibrium"]

_W = sp.Matrix(sp.symbols("w1:5", real=True))
_V = sp.Matrix(sp.symbols("v1:5", real=True))
_WD = sp.Matrix(sp.symbols("wd1:5", real=True))
_VD = sp.Matrix(sp.symbols("vd1:5", real=True))
_C = sp.Matrix([0, 0, g, 0])  # the offset that (47), (49), (69) subtract


def _sym(name: str) -> sp.Matrix:
    s = sp.zeros(4, 4)
    for i in range(4):
        for j in range(i, 4):
            s[i, j] = s[j, i] = sp.Symbol(f"{name}{i + 1}{j + 1}", real=True)
    return s


def _closed(channel: int) -> sp.Matrix:
    a = sp.zeros(4, 4)
    for i in range(3):
        a[i, i + 1] = 1
    for j in range(4):
        a[3, j] = -GAIN_SYMBOLS[f"K{j + 1}{channel}"]
    return a


def _is_zero(e: sp.MatrixBase | sp.Expr) -> bool:
    items = list(e) if isinstance(e, sp.MatrixBase) else [e]
    return all(sp.expand(v) == 0 for v in items)


def lyapunov_step(step: str) -> dict[str, Any]:
    """(51)/(73) product rule, (52)/(74) error dynamics substituted, (53)/(75) Lyapunov equations substituted.

    Returns a JSON record ``{"holds": bool, "detail": str, "derived": str}`` (polynomial identities, exact).
    """
    p, pt = _sym("p"), _sym("r")
    aa, at = _closed(2), _closed(1)
    v_fun = (_W.T * p * _W + _V.T * pt * _V)[0]
    if step == "product rule":
        dv = sum((sp.diff(v_fun, s) * d for s, d in zip([*_W, *_V], [*_WD, *_VD], strict=True)), sp.Integer(0))
        printed = (_W.T * p * _WD + _WD.T * p * _W + _V.T * pt * _VD + _VD.T * pt * _V)[0]
        ok = _is_zero(dv - printed)
        return {"holds": ok, "derived": r"\dot V = 2 w^T P_{alt} \dot w + 2 v^T P_{tra} \dot v",
                "detail": "the derivative of the quadratic form (with w the altitude error of the proof, v the "
                          "translation error, P symmetric 4x4 symbols) equals the printed sum term by term: "
                          + ("exact polynomial identity." if ok else "NOT equal.")}
    if step == "error dynamics substituted":
        prev = (_W.T * p * _WD + _WD.T * p * _W + _V.T * pt * _VD + _VD.T * pt * _V)[0]
        sub = prev.subs(dict(zip([*_WD, *_VD], [*(aa * _W), *(at * _V)], strict=True)), simultaneous=True)
        m1 = (_W.T * p * aa * _W + _W.T * aa.T * p * _W + _V.T * pt * at * _V + _V.T * at.T * pt * _V)[0]
        m2 = (_W.T * (p * aa + aa.T * p) * _W + _V.T * (pt * at + at.T * pt) * _V)[0]
        ok1, ok2 = _is_zero(sub - m1), _is_zero(m1 - m2)
        return {"holds": ok1 and ok2, "derived": r"\dot V = w^T (P A_{cl} + A_{cl}^T P) w + \dots",
                "detail": f"with w' = (A_alt - B_alt K2) w and v' = (A_tra - B_tra K1) v (the last members of the "
                          f"error dynamics), the previous step becomes the first member: {ok1}; the first member "
                          f"equals the bracketed second: {ok2} (exact polynomial identities, symbolic gains)."}
    if step == "Lyapunov equations substituted":
        q, qt = -(p * aa + aa.T * p), -(pt * at + at.T * pt)  # (39), (40) define Q from P
        prev = (_W.T * (p * aa + aa.T * p) * _W + _V.T * (pt * at + at.T * pt) * _V)[0]
        printed = (-_W.T * q * _W - _V.T * qt * _V)[0]
        ok = _is_zero(prev - printed)
        return {"holds": ok, "derived": r"\dot V = -w^T Q_{alt} w - v^T Q_{tra} v",
                "detail": "with Q = -(P A_cl + A_cl^T P) as (39)-(40) state, the bracketed form equals "
                          f"-w^T Q w - v^T Q v: {ok} (exact); it is < 0 for (w, v) != 0 since Q > 0."}
    raise ValueError(f"unknown step {step!r}")


def zero_at_equilibrium(which: str) -> dict[str, Any]:
    """(48) / (72): does the printed V vanish at the equilibrium, in each reading of the state?"""
    out: dict[str, Any] = {"readings": {}}
    for reading in ("flat", "shifted"):
        q = derived_quantities(reading)
        if which == "V":  # (48) with (49): Delta xi_alt = xi_alt - [0, 0, g, 0], at xi* of (44) derived
            star = q["xi_star"]
            assert isinstance(star, sp.MatrixBase)
            w, v = star[1::2, :] - _C, star[0::2, :]
        else:  # (72) with (69): Delta e_alt = e_alt - [0, 0, g, 0], at the error equilibrium (71) derived
            star = q["e_star"]
            assert isinstance(star, sp.MatrixBase)
            w, v = star[1::2, :] - _C, star[0::2, :]
        w = sp.Matrix([sp.cancel(x) for x in w])
        out["readings"][reading] = {"zero": bool(_is_zero(w) and _is_zero(v)), "w_at_equilibrium": str(list(w))}
    out["holds_in"] = [r for r, d in out["readings"].items() if d["zero"]]
    return out


def region_step(which: str) -> dict[str, Any]:
    """(78): V >= V_alt; (79): V_alt' = -xi_alt^T Q xi_alt along (50). Exact, symbolic P and gains."""
    p, _pt = _sym("p"), _sym("r")
    aa = _closed(2)
    if which == "78":
        # V - V_alt at xi_tra = 0, xi_alt = c (the hover equilibrium in the reading where (49) holds): -c^T P c.
        gap = ((_C - _C).T * p * (_C - _C) - _C.T * p * _C)[0]
        return {"gap_at_hover": str(sp.expand(gap)), "holds": False if sp.expand(gap + g**2 * p[2, 2]) == 0 else None}
    if which == "79":
        q = -(p * aa + aa.T * p)
        # along (50): xi_alt' = A_cl (xi_alt - c)
        dv = (2 * _W.T * p * aa * (_W - _C))[0]
        residual = sp.expand(dv + (_W.T * q * _W)[0])
        dv0 = (2 * _W.T * p * aa * _W)[0]
        ok_flat = sp.expand(dv0 + (_W.T * q * _W)[0]) == 0
        return {"residual": str(residual), "holds_as_printed": residual == 0, "holds_without_offset": ok_flat}
    raise ValueError(which)


def motor_definitions() -> dict[str, Any]:
    """(2)-(3): motor thrusts and inputs; solved for the motor forces exactly."""
    f1, f2, lv, u, tau = sp.symbols("f1 f2 l u tau", real=True)
    k1, k2, w1, w2 = sp.symbols("k1 k2 w1 w2", positive=True)
    sol = sp.solve([sp.Eq(u, f1 + f2), sp.Eq(tau, lv * (f2 - f1))], [f1, f2], dict=True)
    ok = len(sol) == 1
    s = sol[0] if ok else {}
    u_of_w = sp.expand(k1 * w1**2 + k2 * w2**2)
    return {
        "unique": ok,
        "f1": str(s.get(f1)), "f2": str(s.get(f2)),
        "u_of_omega": str(u_of_w),
        "u_nonnegative": bool(u_of_w.is_nonnegative),
        "latex": latex(sp.Matrix([s.get(f1, 0), s.get(f2, 0)])) if ok else "",
    }


def printed_radius(text: str) -> str:
    """LaTeX of a printed radius ((81)'s ``g``, (86)'s ``|u_d cos(theta_d)/m + g|``); no derivation needed."""
    ns = {"ud": sp.Symbol("ud", real=True), "thd": sp.Symbol("thd", real=True), "m": m, "g": g,
          "Abs": sp.Abs, "cos": sp.cos}
    return latex(sp.parse_expr(text, local_dict=ns))
