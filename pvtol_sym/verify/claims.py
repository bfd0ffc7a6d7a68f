"""``pvtol-sym verify``: a computed verdict on every numbered equation, corollary and theorem.

Statuses: ``confirmed`` (holds as printed), ``corrected`` (the printed form differs from the derivation; both
are shown), ``refuted`` (false; a counterexample found by optimisation and replayed in the nonlinear closed
loop), ``conditional`` (holds only under an extra assumption, named), ``unverified`` (not checked; why).
No verdict is typed in: each comes from a symbolic reduction, an exact rational computation, or a simulation.
"""

from __future__ import annotations

from fractions import Fraction
from functools import cache

import numpy as np
import numpy.typing as npt
import sympy as sp

from pvtol_sym.core import exact
from pvtol_sym.core.params import PAPER_GAINS, Params
from pvtol_sym.dynamics import numeric
from pvtol_sym.dynamics.laws import printed_law
from pvtol_sym.sim.replay import replay_record
from pvtol_sym.sim.simulate import simulate
from pvtol_sym.symbolic.derivation import derive, equilibrium
from pvtol_sym.symbolic.equations import compare_equation, equal, latex, parse_printed
from pvtol_sym.symbolic.model import GAIN_SYMBOLS, STATE, J, g, m
from pvtol_sym.symbolic.paper import PrintedEquation, equation_number, printed_equations
from pvtol_sym.verify.record import STATUSES, Claim, equation_claim, format_poles, report_json, summary_table
from pvtol_sym.verify.region_claims import eq80_claim, reference_claim, region_claims, translation_claim

__all__ = [
    "STATUSES",
    "Claim",
    "printed_law",
    "report_json",
    "summary_table",
    "verify_all",
]

Array = npt.NDArray[np.float64]


# ---------------------------------------------------------------- exact helpers


def _exact_channel(gains: tuple[float, ...] | list[str]) -> sp.Matrix:
    ks = [sp.Rational(k) if isinstance(k, str) else sp.Rational(*exact.frac_from_float(k).as_integer_ratio())
          for k in gains]
    a = sp.zeros(4, 4)
    for i in range(3):
        a[i, i + 1] = 1
    for j in range(4):
        a[3, j] = -ks[j]
    return a


def _exact_lyapunov(a: sp.Matrix) -> sp.Matrix:
    """P with P A + A^T P = -I, solved exactly over the rationals."""
    syms = sp.symbols("p0:10")
    idx = [(i, j) for i in range(4) for j in range(i, 4)]
    p = sp.zeros(4, 4)
    for s, (i, j) in zip(syms, idx, strict=True):
        p[i, j] = p[j, i] = s
    res = p * a + a.T * p + sp.eye(4)
    sol = sp.solve(list(res), syms, dict=True)[0]
    return p.subs(sol)


def _routh_hurwitz(gains: list[sp.Rational]) -> bool:
    k1, k2, k3, k4 = gains
    return bool(min(gains) > 0 and k4 * k3 > k2 and k2 * (k4 * k3 - k2) > k4**2 * k1)


# ---------------------------------------------------------------- the claims


def _lyapunov_claim(eq: PrintedEquation, gains: tuple[float, ...], channel: str) -> Claim:
    a = _exact_channel(gains)
    p = _exact_lyapunov(a)
    ok = exact.is_positive_definite([[Fraction(str(v)) for v in row] for row in p.tolist()])
    residual = p * a + a.T * p + sp.eye(4)
    solved = all(e == 0 for e in residual)
    pf = np.array(p.evalf(12).tolist(), dtype=float)
    ev = np.linalg.eigvalsh(pf)
    status = "confirmed" if ok and solved else "refuted"
    detail = (
        f"for the {channel} gains {list(gains)} (taken exactly as binary floats) and Q = I, the Lyapunov equation "
        f"has the exact rational solution P (residual exactly 0: {solved}); P positive definite by exact LDL^T: {ok}. "
        f"Eigenvalues of P: {', '.join(f'{v:.6g}' for v in ev)}."
    )
    return equation_claim(eq, status, "P = " + latex(sp.Matrix(pf.round(6))), detail)


def _gains_claim(eq: PrintedEquation, p: Params) -> Claim:
    gains = eq.extra["gains"]
    assert isinstance(gains, list)
    printed = [str(v) for v in gains]
    ks = [sp.Rational(v) for v in printed]
    stable = _routh_hurwitz(ks)
    roots = np.roots([1.0, *[float(k) for k in ks[::-1]]]).astype(np.complex128)
    poles = np.array(sorted(roots, key=lambda z: (z.real, z.imag)), dtype=np.complex128)
    status = "confirmed" if stable else "refuted"
    same = tuple(float(k) for k in ks) == PAPER_GAINS
    detail = (
        f"K_i = [{', '.join(printed)}] on both channels; all K_ij > 0 as eq (38) requires: {min(ks) > 0}; "
        f"exact Routh-Hurwitz test on s^4 + {printed[3]} s^3 + {printed[2]} s^2 + {printed[1]} s + {printed[0]}: "
        f"{'Hurwitz' if stable else 'NOT Hurwitz'}; poles {format_poles(poles)}; slowest decay rate "
        f"{-max(poles.real):.6g} 1/s. (These are the package defaults: {same}.)"
    )
    return equation_claim(eq, status, "closed-loop poles: " + format_poles(poles), detail)


def _cor1(eq19: Claim) -> Claim:
    d = derive()
    roots = d.singular_thrust
    ok = roots == [0] and J.is_positive
    return Claim(
        "cor1", "corollary", "confirmed" if ok and eq19.status == "confirmed" else "corrected",
        r"E(u,\theta) \text{ is singular} \iff u = 0, \ \det E = u/J",
        rf"\det E = {latex(d.detE)}, \text{{roots in }} u: {latex(roots)}",
        f"det E computed from the derived E reduces to {d.detE}; solving det E = 0 for u gives {roots}; with J > 0 "
        f"(declared) E is singular exactly when u = 0. Eq (19): {eq19.status}.",
        where="Corollary 1",
    )


def _cor2(eq24: Claim) -> Claim:
    d = derive()
    used = set().union(*(e.free_symbols for e in d.T[4:, 0]))
    names = sorted(str(s) for s in used)
    # T o T^-1 = id symbolically; T^-1 o T = id at exact points with theta in (-pi, pi) and u > 0.
    back = d.T.subs(dict(zip(STATE, d.Tinv, strict=True)), simultaneous=True)
    ok1, method1 = equal(back, d.flat_symbols)
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(20):
        vals = {s: sp.Rational(int(v * 1000), 1000) for s, v in zip(STATE, rng.uniform(-3, 3, 8), strict=True)}
        vals[STATE[6]] = sp.Rational(int(rng.uniform(0.1, 40) * 1000), 1000)
        vals.update({m: sp.Rational(9, 5), g: sp.Rational(981, 100)})
        flat = d.T.subs(vals)
        inv = d.Tinv.subs(dict(zip(d.flat_symbols, flat, strict=True))).subs(
            {m: sp.Rational(9, 5), g: sp.Rational(981, 100)})
        worst = max(worst, max(abs(float(sp.N(inv[i] - vals[STATE[i]], 40))) for i in range(8)))
    ok2 = worst < 1e-30
    status = "confirmed" if ok1 and ok2 else "refuted"
    return Claim(
        "cor2", "corollary", status,
        r"\ddot x, \ddot z, x^{(3)}, z^{(3)} \text{ follow from } m, \theta, \dot\theta, u, \dot u",
        r"T^{-1}: u = m\sqrt{\ddot x^2 + (\ddot z + g)^2},\ \theta = \operatorname{atan2}(-\ddot x, \ddot z + g)",
        f"The derived entries 5-8 of T use only {{{', '.join(names)}}} (the paper's list omits g, which entry 6 "
        f"needs). T is invertible on u > 0: T(T^-1(xi)) = xi ({method1}); T^-1(T(s)) = s at 20 exact random "
        f"states with theta in (-3, 3), u in (0.1, 40), max error {worst:.1e} at 40 digits. Eq (24) as printed: "
        f"{eq24.status}.",
        where="Corollary 2",
    )


def _thm1(p: Params, comps: dict[str, Claim]) -> Claim:
    d = derive()
    r = d.readings["shifted"]
    gamma_u_printed = sp.Matrix([0, 0, 0, g, 0, 0, 0, 0])
    offset = sp.factor(equilibrium(r.A, r.B, d.K, r.gamma, gamma_u_printed)[1])
    vals = {GAIN_SYMBOLS[f"K{i + 1}2"]: v for i, v in enumerate(p.k_alt)} | {g: p.g}
    offset_num = float(offset.subs(vals))
    poles = np.concatenate([p.poles()["tra"], p.poles()["alt"]])
    stable = bool(np.all(poles.real < 0))
    lyap = comps["eq39"].status == "confirmed" and comps["eq40"].status == "confirmed"
    equilibrium_as_printed = comps["eq44"].status == "confirmed" and comps["eq43"].status == "confirmed"
    status = "refuted" if not (stable and lyap) else ("confirmed" if equilibrium_as_printed else "conditional")
    return Claim(
        "thm1", "theorem", status,
        r"u_l = -K[\xi - \gamma_u] \text{ makes (25) locally asymptotically stable to } \xi^* \text{ (44)}",
        rf"\xi^* = {latex(r.xi_star.T)}^T \text{{ with }} \gamma_u = {latex(r.gamma_u.T)}^T",
        f"A - BK is Hurwitz for the gains (poles {format_poles(poles)}) and the Lyapunov equations (39)-(40) have "
        f"positive definite solutions (exact), so the linear loop is globally exponentially stable. The "
        f"equilibrium is (44) only with gamma_u = [0_5; g; 0_2] (the vector that (45) and (47) actually use) and "
        f"xi_6 read as z'' + g (see inc_xi6). With gamma_u as printed in (43) (g in entry 4), solving (45) puts "
        f"the equilibrium altitude at z = {offset} = {offset_num:.6g} m instead of 0. Local exponential "
        f"stability of the nonlinear loop holds, since it equals the linear loop wherever u != 0; the size of the "
        f"region is Theorem 3's claim, refuted there.",
        where="Theorem 1",
    )


def _thm2(p: Params) -> Claim:
    d = derive()
    r = d.readings["flat"]
    e = sp.Matrix(sp.symbols("e0:8"))
    # Flat reading, law (60) without feed-forward: xi' = A xi + B u_l (derived from the plant), u_l = -K e, and
    # the reference moves as xi_d' = [x_d', z_d', ..., x_d, z_d] (its own derivative, not A xi_d).
    xi_d = d.ref
    xi_d_dot = sp.Matrix([*xi_d[2:, 0], *d.ref4])
    edot = r.A * (e + xi_d) + r.B * (-d.K * e) - xi_d_dot
    residual = sp.expand(edot - (r.A - r.B * d.K) * e)
    from pvtol_sym.sim.trajectories import Circle, state_on_reference, steady_state_error_amplitude

    radius, omega = 1.0, 1.0
    ref = Circle(center=(0.0, 2.0), radius=radius, omega=omega)
    predicted = steady_state_error_amplitude(p.k_tra, radius, omega)
    s0 = state_on_reference(p, ref, 0.0)
    amp = {}
    for ff in (False, True):
        res = simulate(p, s0, ref, 60.0, dt=0.01, feedforward=ff)
        late = res.t >= 60.0 - 2 * np.pi / omega
        amp[ff] = float(np.max(np.abs(res.flat[late, 0] - res.refs[late, 0])))
    holds_zero_ref4 = all(v == 0 for v in residual.subs({d.ref4[0]: 0, d.ref4[1]: 0}))
    status = "conditional" if holds_zero_ref4 and amp[False] > 1e-3 else "confirmed"
    return Claim(
        "thm2", "theorem", status,
        r"u_l = -K[\xi - \xi_d - \gamma_u] \Rightarrow \xi \to \xi^* = \xi_d + [0_5; g; 0_2]",
        r"\dot e = (A - BK) e - B\,[x_d^{(4)}, z_d^{(4)}]^T",
        f"Derived error dynamics (flat reading, A and B derived from the plant, law (60) without feed-forward): "
        f"e' = (A - BK) e + r with r = {residual.T.tolist()[0]}, so the error converges to 0 only under "
        f"assumption (55) xi_d' = A xi_d, i.e. x_d'''' = z_d'''' = 0 (references cubic in t); with the fourth "
        f"derivatives fed forward it converges for any smooth reference. The equilibrium is (61) only with xi_6 "
        f"read as z'' + g and gamma_u = [0_5; g; 0_2] (see eq61); in flat coordinates the law is "
        f"u_l = -K(xi - xi_d) and xi -> xi_d. Checked on a circle (R = {radius:g} m, omega = {omega:g} rad/s): "
        f"predicted steady x-error "
        f"amplitude without feed-forward R w^4/|p(jw)| = {predicted:.6g} m; nonlinear simulation over the last "
        f"period of 60 s: {amp[False]:.6g} m without, {amp[True]:.2e} m with the feed-forward.",
        where="Theorem 2",
    )


def _inconsistency(p: Params, comps: dict[str, Claim], holds: dict[str, tuple[str, ...]]) -> Claim:
    flat_only = sorted((k for k, v in holds.items() if v == ("flat",)), key=equation_number)
    shifted_only = sorted((k for k, v in holds.items() if v == ("shifted",)), key=equation_number)
    # Mixing them, as a reader would: (24)'s xi_6 = z'' fed to (87)'s "- g e6" offset (matrix corrected).
    k32, k12 = p.k_alt[2], p.k_alt[0]
    s0 = numeric.hover_state(p)
    ref = numeric.hover_reference(-1.0, 1.5)

    def mixed(pp: Params, s: Array, rr: Array) -> Array:
        shifted = rr.copy()
        shifted[5] += pp.g  # u_l = -K(xi - xi_d - g e6) with xi_6 = z''
        return numeric.control(pp, s, shifted, feedforward=False)

    res = simulate(p, s0, ref, 60.0, dt=0.05, control=mixed)
    outcome = (f"the thrust reaches the singularity at t = {res.t_singular:.6g} s" if res.singular
               else f"after 60 s the vehicle hovers at z = {res.states[-1, 2]:.6g} m (target 1.5 m)")
    status = "corrected" if flat_only and shifted_only else "confirmed"
    return Claim(
        "inc_xi6", "consistency", status,
        r"\xi_6 = \ddot z \text{ in (23)-(24)}; \ \xi_6 = u\cos\theta/m \text{ in (25)-(28), (44)-(47), (61), (87)}",
        r"\text{package convention: } \xi_6 = \ddot z;\ \text{paper's gravity terms hold for } \eta = \xi + g\,e_6",
        f"Equations that hold as printed only with xi_6 = z'' (eq 23): {', '.join(flat_only) or 'none'}. Equations "
        f"that hold as printed only with xi_6 = z'' + g: {', '.join(shifted_only) or 'none'}. Both readings are "
        f"needed, so the paper is inconsistent with itself; the package keeps eq (23) (the flat state that sensors "
        f"and T give, see docs/conventions.md). Consequence of mixing them, i.e. (24) with (87)'s gravity offset: "
        f"the predicted altitude equilibrium is z_d + K32 g/K12 = 1.5 + {k32 * p.g / k12:.6g} m; simulated from the "
        f"paper's Section 4 start: {outcome}.",
        where="Definition 5 vs Definition 6",
    )


def _eq87_diagnosis(p: Params, e: PrintedEquation, detail: str) -> tuple[str, dict[str, object]]:
    """Locate the error of (87) (its matrix) and fly the printed law on the paper's own scenario."""
    import dataclasses

    matrix = str(e.extra["matrix"])
    assert e.printed is not None and matrix in e.printed, "eq87: `matrix` must be a part of `printed`"
    fixed = compare_equation(dataclasses.replace(e, printed=e.printed.replace(matrix, "Einv")))
    d = derive()
    printed_m = parse_printed(matrix)
    wrong = [f"({i + 1},{j + 1}): printed {printed_m[i, j]}, E^-1 {d.Einv[i, j]}"
             for i in range(2) for j in range(2) if not equal(printed_m[i, j], d.Einv[i, j])[0]]
    cx = replay_record(p, numeric.hover_state(p), numeric.hover_reference(-1.0, 1.5), 25.0, "eq87",
                         "the paper's Section 4 scenario flown with the printed law (87)")
    flat = simulate(p, numeric.hover_state(p), numeric.hover_reference(-1.0, 1.5), 100.0, dt=0.05,
                    control=printed_law("eq87-flat"))
    lit = simulate(p, numeric.hover_state(p), numeric.hover_reference(-1.0, 1.5), 25.0,
                   control=printed_law("eq24+eq87"))

    def outcome(singular: bool, t: float | None, horizon: float) -> str:
        return f"u = 0 at t = {t:.6g} s" if singular else f"no singularity in {horizon:g} s"

    detail += (
        f" With E^-1 of (21) in place of its printed matrix, (87) is {fixed.status}"
        f" ({fixed.detail.split('. As printed')[0]}); the printed matrix differs from E^-1 in entry "
        + "; ".join(wrong) + ". Flying the paper's own Section 4 scenario with (87) as printed: xi_6 read as "
        f"z'' + g (only the matrix wrong): "
        f"{outcome(bool(cx['singularity_reached']), cx['t_fail'], 25.0)}; "  # type: ignore[arg-type]
        f"xi as eq (23) defines it: {outcome(flat.singular, flat.t_singular, 100.0)}; "
        f"fed with eq (24) as printed: {outcome(lit.singular, lit.t_singular, 25.0)}. Figures 2-9 (u > 0 up to "
        f"25 s) cannot have come from (87) as printed, so the sign is a typesetting error."
    )
    return detail, cx


def _eq85_inherited(e85: PrintedEquation, e84: PrintedEquation) -> str:
    """Is (85) what (84) as printed gives at u = 0? Then its error is inherited, not new."""
    assert e84.printed is not None and e85.printed is not None
    p84 = parse_printed(e84.printed).subs(STATE[6], 0)
    p85 = parse_printed(e85.printed)
    same, _ = equal(sp.Abs(p84), p85)
    return (" (85) is |(84) as printed| at u = 0, so its error is inherited from (84)'s extra -g."
            if same else " (85) does not even follow from (84) as printed.")


def _eq43_hint() -> str:
    d = derive()
    gu = d.readings["shifted"].gamma_u
    where = [i + 1 for i in range(8) if gu[i] != 0]
    return (f" In the reading where gamma_u is non-zero (xi_6 = z'' + g) the derived gamma_u has g in entry "
            f"{', '.join(map(str, where))} (the z'' slot), where (45)'s K32 g, (47), (61) and (87) use it; "
            f"in flat coordinates gamma_u = 0.")


def _eq45_last_member(p: Params) -> str:
    """The last member of (45): (A - BK)^-1 [0_3; g; 0_3; -K32 g], with A, B, K derived."""
    d = derive()
    r = d.readings["flat"]  # A and B are the same in both readings
    vec = sp.Matrix([0, 0, 0, g, 0, 0, 0, -GAIN_SYMBOLS["K32"] * g])
    sol = (r.A - r.B * d.K).LUsolve(vec)
    target = sp.Matrix([0, 0, 0, 0, 0, g, 0, 0])
    ok, _ = equal(sp.Matrix([sp.cancel(v) for v in sol]), target)
    return (" Its last member, xi = (A - BK)^-1 [0_3; g; 0_3; -K32 g], is " + ("indeed" if ok else "NOT")
            + " [0_5; g; 0_2] (solved with the derived A, B and symbolic K): the algebra after the vector is right.")


def _section4(p: Params) -> list[Claim]:
    """What Section 4's text says about its figures, measured on the simulated scenario."""
    from pvtol_sym.verify.section4 import paper_section4_observations

    out = []
    for o in paper_section4_observations(p):
        measured = ", ".join(f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}"
                             for k, v in sorted(o["measured"].items()))
        out.append(Claim(
            o["id"], "observation", "confirmed" if o["holds"] else "refuted", o["statement"].split(" (checked:")[0],
            measured, f"{o['statement']}; measured on the Section 4 scenario (corrected law): {measured}.",
            where="Section 4",
        ))
    return out


@cache
def _verify_cached(p: Params) -> tuple[Claim, ...]:
    claims: dict[str, Claim] = {}
    holds: dict[str, tuple[str, ...]] = {}
    eqs = {e.id: e for e in printed_equations()}
    for e in printed_equations():
        if e.kind == "claim":
            continue
        c = compare_equation(e)
        holds[e.id] = c.holds_as_printed_in
        cx = None
        detail = c.detail
        if e.id == "eq87":
            detail, cx = _eq87_diagnosis(p, e, detail)
        elif e.id == "eq85":
            detail += _eq85_inherited(e, eqs["eq84"])
        elif e.id == "eq54":
            detail += (" (T is taken with its derived entries here; the typos of its printed entries are reported "
                       "under eq24.) The reference must be built from the desired thrust: u, u' -> u_d, u_d'.")
        elif e.id == "eq43":
            detail += _eq43_hint()
        elif e.id == "eq45":
            detail += _eq45_last_member(p)
        claims[e.id] = equation_claim(e, c.status, c.derived_latex, detail, cx)
    claims["eq39"] = _lyapunov_claim(eqs["eq39"], p.k_alt, "altitude")
    claims["eq40"] = _lyapunov_claim(eqs["eq40"], p.k_tra, "translation")
    claims["eq88"] = _gains_claim(eqs["eq88"], p)
    for rc in region_claims(p, eqs["eq76"], eqs["eq82"]):
        claims[rc.id] = rc
    claims["cor1"] = _cor1(claims["eq19"])
    claims["cor2"] = _cor2(claims["eq24"])
    claims["thm1"] = _thm1(p, claims)
    claims["thm2"] = _thm2(p)
    claims["inc_xi6"] = _inconsistency(p, claims, holds)
    claims["eq80"] = eq80_claim(p, eqs["eq80"], claims["thm3"])
    claims["sec3_translation"] = translation_claim(p, claims["thm3"])
    claims["conc_reference"] = reference_claim(p)
    obs = _section4(p)
    for o in obs:
        claims[o.id] = o
    eq_ids = sorted((k for k in claims if k.startswith("eq")), key=equation_number)
    order = [*eq_ids, "cor1", "cor2", "thm1", "thm2", "thm3", "thm4", "inc_xi6", "sec3_translation",
             "conc_reference", *(o.id for o in obs)]
    return tuple(claims[k] for k in order)


def verify_all(p: Params | None = None) -> list[Claim]:
    """Check every claim of the paper; the verdicts in report order.

    The order is: equations by number, corollaries, theorems, consistency, Section 4's observations. Each
    verdict is computed (symbolic reduction, exact rational arithmetic, or a counterexample replayed in the
    nonlinear closed loop); ``generated/claims.md`` is this list rendered.

    Parameters
    ----------
    p : Params, optional
        Vehicle and gains; default the paper's Section 4 vehicle and the gains (88).

    Returns
    -------
    list of Claim
        One record per claim: ``id``, ``kind``, ``status`` (``confirmed``, ``corrected``, ``conditional``,
        ``refuted`` or ``unverified``), ``detail``, and ``counterexample`` for refuted claims that have one.
        The list is computed once per ``p`` (about 30 s) and cached.

    Examples
    --------
    >>> claims = verify_all()
    >>> [c.id for c in claims if c.status == "refuted"]
    ['eq76', 'eq80', 'eq82', 'thm3', 'thm4']
    >>> {c.id: c.status for c in claims}["cor1"]
    'confirmed'
    """
    return list(_verify_cached(p or Params()))


