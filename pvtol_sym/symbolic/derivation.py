"""Re-derivation of the paper's equations from eqs (4)-(6), by differentiation and linear algebra.

Nothing here is typed in from the paper: every matrix is a Jacobian, every inverse is computed, every
equilibrium is solved for. The paper's printed forms live in ``pvtol_sym/symbolic/data/paper_equations.toml`` and are
compared with these results by :mod:`pvtol_sym.verify.claims`.

Two readings of the paper's state are derived side by side (see ``docs/conventions.md``):

* ``"flat"``: xi as defined by eq (23), entry 6 is z'' (what eq 24 computes);
* ``"shifted"``: entry 6 is ``u cos(theta)/m = z'' + g``, the only reading under which the gravity terms
  of eqs (25), (28), (44), (45), (47), (61) hold.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from pvtol_sym.symbolic.model import (
    FLAT_SYMBOLS,
    GAIN_SYMBOLS,
    INPUTS,
    LINEAR_INPUTS,
    REF_SYMBOLS,
    STATE,
    J,
    g,
    m,
    th2,
    time_derivative,
    vector_field,
)

__all__ = ["READINGS", "Derivation", "Reading", "derive", "equilibrium", "gain_matrix", "hover_state", "is_zero"]

READINGS = ("flat", "shifted")

x, x1, z, z1, th, th1, u, u1 = STATE
u2, tau = INPUTS
ul1, ul2 = LINEAR_INPUTS


def is_zero(expr: sp.Expr | sp.MatrixBase) -> bool:
    """Targeted simplification to decide ``expr == 0`` (no blanket ``simplify``: it can hang)."""
    items = list(expr) if isinstance(expr, sp.MatrixBase) else [expr]
    for e in items:
        e = sp.expand(e)
        if e == 0:
            continue
        e = sp.cancel(sp.trigsimp(sp.expand_trig(e)))
        if e != 0 and sp.expand(sp.trigsimp(sp.together(e))) != 0:
            return False
    return True


def _simp(expr: sp.Expr) -> sp.Expr:
    e = sp.cancel(sp.expand(expr))
    if not e.has(sp.sin, sp.cos):
        return e
    return sp.factor_terms(sp.cancel(sp.trigsimp(e)))


def _simp_matrix(mat: sp.MatrixBase) -> sp.Matrix:
    return sp.Matrix(mat.shape[0], mat.shape[1], [_simp(e) for e in mat])


def gain_matrix() -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """``(K, K1, K2)`` with symbols ``K{i}{j}``: gain on the (i-1)-th derivative error, channel j (eq 38)."""
    k1 = sp.Matrix([[GAIN_SYMBOLS[f"K{i}1"] for i in range(1, 5)]])
    k2 = sp.Matrix([[GAIN_SYMBOLS[f"K{i}2"] for i in range(1, 5)]])
    # u_l = -K xi must act per channel; K is then the Jacobian of that decoupled law w.r.t. xi (eq 23 order).
    xi = sp.Matrix(sp.symbols("q0:8"))
    law = sp.Matrix([(k1 * xi[0::2, :])[0], (k2 * xi[1::2, :])[0]])
    return law.jacobian(xi), k1, k2


def hover_state() -> dict[sp.Symbol, sp.Expr]:
    """At rest at the origin, level, with thrust ``m g``: the equilibrium that Theorem 1 regulates to."""
    return {x: 0, x1: 0, z: 0, z1: 0, th: 0, th1: 0, u: m * g, u1: 0}


@dataclass(frozen=True)
class Reading:
    """Everything that depends on what the sixth entry of the paper's xi means."""

    name: str
    offset: sp.Matrix  # paper's xi = flat state + offset
    T: sp.Matrix  # xi as a function of the extended state
    xidot_open: sp.Matrix  # d/dt xi with u'' and theta'' still free (the feedback not yet substituted)
    A: sp.Matrix  # eq (26)
    B: sp.Matrix  # eq (27)
    gamma: sp.Matrix  # eq (28)
    gamma_u: sp.Matrix  # eq (43): the value of xi at hover, which the regulator subtracts
    xi_star: sp.Matrix  # eq (44): equilibrium of (25) under (42), solved for
    xi_star_tracking: sp.Matrix  # eq (61): equilibrium of the tracking loop, solved for
    control_87: sp.Matrix  # [u'', tau] of eq (87) in this reading


@dataclass(frozen=True)
class Derivation:
    """The derived equations, keyed as in the paper."""

    x2: sp.Expr  # eq (4): x''
    z2: sp.Expr  # eq (5): z''
    mx3: sp.Expr  # eq (9): m x'''
    mz3: sp.Expr  # eq (10)
    mx4_th2: sp.Expr  # eq (11): m x'''' with theta''
    mz4_th2: sp.Expr  # eq (12)
    mx4: sp.Expr  # eq (13): theta'' = tau / J substituted
    mz4: sp.Expr  # eq (14)
    E: sp.Matrix  # eq (16)
    F: sp.Matrix  # eq (17)
    detE: sp.Expr  # eq (19)
    singular_thrust: list[sp.Expr]  # roots of det E in u (Corollary 1)
    Einv: sp.Matrix  # eq (21)
    feedback: sp.Matrix  # eq (20): [u'', tau] giving [x'''', z''''] = u_l
    linearised: sp.Matrix  # eq (22): [x'''', z''''] after substituting (20)
    T: sp.Matrix  # eq (24), flat reading
    Tinv: sp.Matrix  # T^-1 on u > 0, in the flat symbols
    flat_symbols: sp.Matrix  # [x, z, x', z', x'', z'', x''', z''']
    K: sp.Matrix
    K1: sp.Matrix
    K2: sp.Matrix
    ref: sp.Matrix  # xi_d = [x_d, z_d, ..., x_d''', z_d''']
    ref4: sp.Matrix  # [x_d'''', z_d'''']
    readings: dict[str, Reading]


def _linear_form(xi: sp.Matrix, xidot: sp.Matrix) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """Write ``xidot = A xi + B u_l + gamma`` with constant A, B, gamma, or fail loudly.

    A = (d xidot / ds) (d xi / ds)^-1 by the chain rule (T is a local diffeomorphism for u != 0).
    """
    s = sp.Matrix(STATE)
    dxi = xi.jacobian(s)
    ddot = xidot.jacobian(s)
    a = _simp_matrix(ddot * dxi.inv(method="LU"))
    b = _simp_matrix(xidot.jacobian(sp.Matrix(LINEAR_INPUTS)))
    gamma = _simp_matrix(xidot - a * xi - b * sp.Matrix(LINEAR_INPUTS))
    for name, mat in (("A", a), ("B", b), ("gamma", gamma)):
        if mat.free_symbols - {g}:
            raise AssertionError(f"{name} is not constant: {mat}")
    return a, b, gamma


def equilibrium(a: sp.Matrix, b: sp.Matrix, k: sp.Matrix, gamma: sp.Matrix, gamma_u: sp.Matrix) -> sp.Matrix:
    """Solve ``(A - B K) q + B K gamma_u + gamma = 0`` for q (eqs 45 and 66 set to zero)."""
    q = sp.Matrix(sp.symbols("q0:8"))
    sol = sp.solve(list((a - b * k) * q + b * k * gamma_u + gamma), list(q), dict=True)
    if len(sol) != 1:
        raise AssertionError(f"expected a unique equilibrium, got {sol}")
    return sp.Matrix([sp.cancel(sol[0][qi]) for qi in q])


@cache
def derive() -> Derivation:
    """Derive every equation of the paper from eqs (4)-(6) alone (a few seconds the first time; cached).

    Returns
    -------
    Derivation
        The derived expressions, named after the paper's equations (``E`` eq 16, ``detE`` eq 19, ``Einv``
        eq 21, ``T`` eq 24, ...), and in ``readings`` the linear system (25)-(28), the equilibria (44), (61)
        and the control law (87) in both readings of the flat state's sixth entry (``"flat"``: ``z''``,
        ``"shifted"``: ``z'' + g``; see ``docs/conventions.md``).

    Examples
    --------
    >>> d = derive()
    >>> d.detE
    u/J
    >>> d.singular_thrust  # Corollary 1: E is singular exactly at u = 0
    [0]
    >>> d.readings["shifted"].A.shape, d.readings["shifted"].gamma.T  # xi' = A xi + B u_l + gamma, eq (25)
    ((8, 8), Matrix([[0, 0, 0, -g, 0, 0, 0, 0]]))
    """
    f = vector_field()
    x2 = f[x1]
    z2 = f[z1]
    mx3 = sp.expand(m * time_derivative(x2))
    mz3 = sp.expand(m * time_derivative(z2))
    mx4_th2 = time_derivative(mx3)
    mz4_th2 = time_derivative(mz3)
    mx4 = sp.expand(mx4_th2.subs(th2, tau / J))
    mz4 = sp.expand(mz4_th2.subs(th2, tau / J))

    w = sp.Matrix(INPUTS)
    lhs = sp.Matrix([mx4, mz4])
    E = lhs.jacobian(w)
    F = _simp_matrix(sp.expand(lhs - E * w))
    detE = sp.trigsimp(E.det())
    singular = sp.solve(sp.Eq(detE, 0), u)
    Einv = _simp_matrix(E.inv())
    ul = sp.Matrix(LINEAR_INPUTS)
    # Solve m [x'''', z''''] = m u_l for the inputs, rather than writing E^-1 (m u_l - F) down.
    sol = sp.solve(list(lhs - m * ul), list(w), dict=True)[0]
    feedback = _simp_matrix(sp.Matrix([sol[u2], sol[tau]]))
    linearised = _simp_matrix(lhs.subs({u2: feedback[0], tau: feedback[1]}, simultaneous=True) / m)

    x3 = mx3 / m
    z3 = mz3 / m
    T = sp.Matrix([x, z, x1, z1, x2, z2, sp.expand(x3), sp.expand(z3)])
    fs = FLAT_SYMBOLS
    flat = sp.Matrix([x, z, x1, z1, fs["x2"], fs["z2"], fs["x3"], fs["z3"]])
    # T^-1: (x'', z'' + g) = (u/m)(-sin th, cos th) fixes u > 0 and th; the jerks are a rotation of (u', u th').
    a_x, b_z = fs["x2"], fs["z2"] + g
    u_inv = m * sp.sqrt(a_x**2 + b_z**2)
    th_inv = sp.atan2(-a_x, b_z)
    sn, cs = -a_x * m / u_inv, b_z * m / u_inv
    du_inv = m * (-sn * fs["x3"] + cs * fs["z3"])
    dth_inv = m * (-cs * fs["x3"] - sn * fs["z3"]) / u_inv
    Tinv = sp.Matrix([x, x1, z, z1, th_inv, _simp(dth_inv), u_inv, _simp(du_inv)])

    K, K1, K2 = gain_matrix()
    ref = sp.Matrix([REF_SYMBOLS[f"{q}d{k}"] for k in range(4) for q in ("x", "z")])
    ref4 = sp.Matrix([REF_SYMBOLS["xd4"], REF_SYMBOLS["zd4"]])

    closed_field = dict(f)
    closed_field[th1] = feedback[1] / J
    closed_field[u1] = feedback[0]

    readings: dict[str, Reading] = {}
    hover = hover_state()
    for name in READINGS:
        offset = sp.zeros(8, 1)
        if name == "shifted":
            offset[5] = g
        xi = T + offset
        xidot = sp.Matrix([time_derivative(e, closed_field) for e in xi])
        A, B, gamma = _linear_form(xi, xidot)
        gamma_u = xi.subs(hover)
        xi_star = equilibrium(A, B, K, gamma, gamma_u)
        # Tracking law: u_l = q_d'''' - K (true flat error); in this reading the true error is xi - offset - xi_d.
        u_law = -K * (xi - ref - gamma_u)
        # Left unsimplified: it is only ever compared (equal() does its own reduction) and rendered factored.
        control_87 = feedback.subs({ul1: u_law[0], ul2: u_law[1]}, simultaneous=True)
        xidot_open = sp.Matrix([time_derivative(e) for e in xi])
        readings[name] = Reading(
            # Tracking error e = xi - xi_d with xi_d' = A xi_d (55) obeys the same equation as xi under (42),
            # so its equilibrium is solved from the same system and shifted by xi_d.
            name, offset, xi, xidot_open, A, B, gamma, gamma_u, xi_star, ref + equilibrium(A, B, K, gamma, gamma_u),
            control_87,
        )

    return Derivation(
        x2=x2, z2=z2, mx3=mx3, mz3=mz3, mx4_th2=mx4_th2, mz4_th2=mz4_th2, mx4=mx4, mz4=mz4,
        E=E, F=F, detE=detE, singular_thrust=singular, Einv=Einv, feedback=feedback, linearised=linearised,
        T=T, Tinv=Tinv, flat_symbols=flat, K=K, K1=K1, K2=K2, ref=ref, ref4=ref4, readings=readings,
    )
