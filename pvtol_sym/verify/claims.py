"""``pvtol-sym verify``: a computed verdict on every numbered equation, corollary and theorem.

Statuses: ``confirmed`` (holds as printed), ``corrected`` (the printed form differs from the derivation; both
are shown), ``refuted`` (false; a counterexample found by optimisation and replayed in the nonlinear closed
loop), ``conditional`` (holds only under an extra assumption, named), ``unverified`` (not checked; why).
No verdict is typed in: each comes from a symbolic reduction, an exact rational computation, or a simulation.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import nullcontext
from fractions import Fraction
from functools import partial
from typing import Any

import numpy as np
import numpy.typing as npt
import sympy as sp

from pvtol_sym.core import exact
from pvtol_sym.core.errors import InputError
from pvtol_sym.core.params import PAPER_GAINS, Params
from pvtol_sym.core.progress import Progress
from pvtol_sym.core.workers import default_jobs, fork_pool, stopping_on_error
from pvtol_sym.dynamics import numeric
from pvtol_sym.dynamics.laws import printed_law
from pvtol_sym.sim.replay import replay_record
from pvtol_sym.sim.simulate import SimResult, simulate
from pvtol_sym.symbolic import cache as symbolic_cache
from pvtol_sym.symbolic.derivation import READINGS, derive, equilibrium
from pvtol_sym.symbolic.equations import compare_equation, derived_quantities, equal, latex, parse_printed
from pvtol_sym.symbolic.model import GAIN_SYMBOLS, STATE, J, g, m
from pvtol_sym.symbolic.paper import PrintedEquation, equation_number, printed_equations
from pvtol_sym.verify import proof_steps
from pvtol_sym.verify.record import STATUSES, Claim, equation_claim, format_poles, report_json, summary_table
from pvtol_sym.verify.region_claims import eq80_claim, reference_claim, region_claims, translation_claim
from pvtol_sym.verify.section4 import OBSERVATION_IDS, PAPER_STEP, sampled_run

__all__ = [
    "STATUSES",
    "Claim",
    "check_claim_ids",
    "claim_ids",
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
    def compute() -> dict[str, Any]:
        d = derive()
        roots = d.singular_thrust
        return {"ok": bool(roots == [0] and J.is_positive), "detE": str(d.detE), "roots": str(roots),
                "derived": rf"\det E = {latex(d.detE)}, \text{{roots in }} u: {latex(roots)}"}

    r = _cached("cor1", compute)
    return Claim(
        "cor1", "corollary", "confirmed" if r["ok"] and eq19.status == "confirmed" else "corrected",
        r"E(u,\theta) \text{ is singular} \iff u = 0, \ \det E = u/J",
        r["derived"],
        f"det E computed from the derived E reduces to {r['detE']}; solving det E = 0 for u gives {r['roots']}; "
        f"with J > 0 (declared) E is singular exactly when u = 0. Eq (19): {eq19.status}.",
        where="Corollary 1",
    )


def _cor2_symbolic() -> dict[str, Any]:
    """T and T^-1 are inverse (symbolically one way, at exact random states the other)."""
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
    return {"names": names, "ok1": ok1, "method1": method1, "worst": worst}


_COR2_TASK = ("cor2", _cor2_symbolic)


def _cor2(eq24: Claim) -> Claim:
    r = _cached(*_COR2_TASK)
    names, ok1, method1, worst = r["names"], r["ok1"], r["method1"], r["worst"]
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


def _thm1(p: Params, run: _Run) -> Claim:
    def compute() -> dict[str, str]:
        d = derive()
        r = d.readings["shifted"]
        gamma_u_printed = sp.Matrix([0, 0, 0, g, 0, 0, 0, 0])
        off = sp.factor(equilibrium(r.A, r.B, d.K, r.gamma, gamma_u_printed)[1])
        return {"offset": sp.srepr(off), "xi_star": latex(r.xi_star.T), "gamma_u": latex(r.gamma_u.T)}

    sym = _cached("thm1", compute)
    offset = sp.parse_expr(sym["offset"], local_dict={"Symbol": sp.Symbol, "Integer": sp.Integer,
                                                      "Mul": sp.Mul, "Pow": sp.Pow, "Rational": sp.Rational,
                                                      "Add": sp.Add}, evaluate=True)
    comps = {k: run.get(k) for k in ("eq39", "eq40", "eq43", "eq44")}
    chain = _first_failing(run, ("eq45", "eq48", "eq49", "eq50", "eq51", "eq52", "eq53"))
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
        rf"\xi^* = {sym['xi_star']}^T \text{{ with }} \gamma_u = {sym['gamma_u']}^T",
        f"A - BK is Hurwitz for the gains (poles {format_poles(poles)}) and the Lyapunov equations (39)-(40) have "
        f"positive definite solutions (exact), so the linear loop is globally exponentially stable. The "
        f"equilibrium is (44) only with gamma_u = [0_5; g; 0_2] (the vector that (45) and (47) actually use) and "
        f"xi_6 read as z'' + g (see inc_xi6). With gamma_u as printed in (43) (g in entry 4), solving (45) puts "
        f"the equilibrium altitude at z = {offset} = {offset_num:.6g} m instead of 0. Local exponential "
        f"stability of the nonlinear loop holds, since it equals the linear loop wherever u != 0; the size of the "
        f"region is Theorem 3's claim ({run.get('thm3').status} there). {chain}",
        where="Theorem 1",
    )


def _thm2(p: Params, run: _Run) -> Claim:
    def compute() -> dict[str, Any]:
        d = derive()
        r = d.readings["flat"]
        e = sp.Matrix(sp.symbols("e0:8"))
        # Flat reading, law (60) without feed-forward: xi' = A xi + B u_l (derived from the plant), u_l = -K e,
        # and the reference moves as xi_d' = [x_d', z_d', ..., x_d, z_d] (its own derivative).
        xi_d = d.ref
        xi_d_dot = sp.Matrix([*xi_d[2:, 0], *d.ref4])
        edot = r.A * (e + xi_d) + r.B * (-d.K * e) - xi_d_dot
        residual = sp.expand(edot - (r.A - r.B * d.K) * e)
        return {"residual": str(residual.T.tolist()[0]),
                "zero_ref4": all(v == 0 for v in residual.subs({d.ref4[0]: 0, d.ref4[1]: 0}))}

    sym = _cached("thm2", compute)
    chain = _first_failing(run, tuple(f"eq{n}" for n in range(62, 76)))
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
    holds_zero_ref4 = bool(sym["zero_ref4"])
    status = "conditional" if holds_zero_ref4 and amp[False] > 1e-3 else "confirmed"
    return Claim(
        "thm2", "theorem", status,
        r"u_l = -K[\xi - \xi_d - \gamma_u] \Rightarrow \xi \to \xi^* = \xi_d + [0_5; g; 0_2]",
        r"\dot e = (A - BK) e - B\,[x_d^{(4)}, z_d^{(4)}]^T",
        f"Derived error dynamics (flat reading, A and B derived from the plant, law (60) without feed-forward): "
        f"e' = (A - BK) e + r with r = {sym['residual']}, so the error converges to 0 only under "
        f"assumption (55) xi_d' = A xi_d, i.e. x_d'''' = z_d'''' = 0 (references cubic in t); with the fourth "
        f"derivatives fed forward it converges for any smooth reference. The equilibrium is (61) only with xi_6 "
        f"read as z'' + g and gamma_u = [0_5; g; 0_2] (see eq61); in flat coordinates the law is "
        f"u_l = -K(xi - xi_d) and xi -> xi_d. Checked on a circle (R = {radius:g} m, omega = {omega:g} rad/s): "
        f"predicted steady x-error "
        f"amplitude without feed-forward R w^4/|p(jw)| = {predicted:.6g} m; nonlinear simulation over the last "
        f"period of 60 s: {amp[False]:.6g} m without, {amp[True]:.2e} m with the feed-forward. {chain}",
        where="Theorem 2",
    )


def _inconsistency(p: Params, run: _Run) -> Claim:
    holds = {e.id: tuple(_comparison(e)["holds"]) for e in printed_equations() if e.kind != "claim"}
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
    sym = _eq87_symbolic(e)
    wrong = sym["wrong"]
    cx = replay_record(p, numeric.hover_state(p), numeric.hover_reference(-1.0, 1.5), 25.0, "eq87",
                         "the paper's Section 4 scenario flown with the printed law (87)")
    # Only the time of u = 0 is read from these two: a coarse output grid (the steps and the event location do
    # not depend on it) saves interpolating 4500 states.
    flat = simulate(p, numeric.hover_state(p), numeric.hover_reference(-1.0, 1.5), 100.0, dt=10.0,
                    control=printed_law("eq87-flat"))
    lit = simulate(p, numeric.hover_state(p), numeric.hover_reference(-1.0, 1.5), 25.0, dt=5.0,
                   control=printed_law("eq24+eq87"))

    def outcome(singular: bool, t: float | None, horizon: float) -> str:
        return f"u = 0 at t = {t:.6g} s" if singular else f"no singularity in {horizon:g} s"

    detail += (
        f" With E^-1 of (21) in place of its printed matrix, (87) is {sym['fixed_status']}"
        f" ({sym['fixed_detail']}); the printed matrix differs from E^-1 in entry "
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


def _eq45_last_member() -> str:
    """The last member of (45): (A - BK)^-1 [0_3; g; 0_3; -K32 g], with A, B, K derived."""
    d = derive()
    r = d.readings["flat"]  # A and B are the same in both readings
    vec = sp.Matrix([0, 0, 0, g, 0, 0, 0, -GAIN_SYMBOLS["K32"] * g])
    sol = (r.A - r.B * d.K).LUsolve(vec)
    target = sp.Matrix([0, 0, 0, 0, 0, g, 0, 0])
    ok, _ = equal(sp.Matrix([sp.cancel(v) for v in sol]), target)
    return (" Its last member, xi = (A - BK)^-1 [0_3; g; 0_3; -K32 g], is " + ("indeed" if ok else "NOT")
            + " [0_5; g; 0_2] (solved with the derived A, B and symbolic K): the algebra after the vector is right.")


def _section4(p: Params, res: SimResult) -> list[Claim]:
    """What Section 4's text says about its figures, measured on the simulated scenario."""
    from pvtol_sym.verify.section4 import paper_section4_observations

    out = []
    for o in paper_section4_observations(p, res):
        measured = ", ".join(f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}"
                             for k, v in sorted(o["measured"].items()))
        out.append(Claim(
            o["id"], "observation", "confirmed" if o["holds"] else "refuted", o["statement"].split(" (checked:")[0],
            measured, f"{o['statement']}; measured on the Section 4 scenario (corrected law): {measured}.",
            where="Section 4",
        ))
    return out



# ---------------------------------------------------------------- the proof steps and definitions

_SOUND = ("confirmed", "definition")


def _first_failing(run: _Run, chain: tuple[str, ...]) -> str:
    """The proof's chain of steps: which is the first that does not hold as printed (computed verdicts)."""
    for cid in chain:
        c = run.get(cid)
        if c.status not in _SOUND:
            return (f"The proof's chain ({', '.join(chain)}) first breaks at {cid} ({c.status}: "
                    f"{_first_clause(c.detail)}).")
    return f"Every step of the proof's chain ({', '.join(chain)}) holds as printed."


def _first_clause(text: str, limit: int = 160) -> str:
    t = text.split(". ")[0]
    return t if len(t) <= limit else t[: limit - 3] + "..."


def _motor_claim(eq: PrintedEquation, run: _Run) -> Claim:
    r = _cached("motors", proof_steps.motor_definitions)
    res = run.section4_run()
    ok = bool(r["unique"])
    ratio = float(np.max(np.abs(res.inputs[:, 1]) / np.maximum(res.states[:, 6], 1e-300)))
    if eq.id == "eq2":
        detail = (f"definition of the motor thrusts; with k_mi > 0 it makes each f_mi >= 0, so u = {r['u_of_omega']} "
                  f">= 0 for every motor speed (nonnegative: {r['u_nonnegative']}): u = 0 is the edge of what the "
                  f"motors can produce, reached only with both motors stopped. Consistent with the later uses, which "
                  f"need u > 0 (T^-1, E^-1 of (21)).")
        derived = r"u = k_{m_1}\omega_1^2 + k_{m_2}\omega_2^2 \ge 0"
    else:
        detail = (f"definition of the inputs; solved exactly for the motor forces: f_m1 = {r['f1']}, "
                  f"f_m2 = {r['f2']} (unique for l != 0: {ok}). With (2) (f_mi >= 0) the pair (u, tau) is realisable "
                  f"only when |tau| <= l u, a constraint the control law (87) never enforces; on the paper's Section 4 "
                  f"run (corrected law) max |tau|/u = {ratio:.6g} m, so any arm l >= that delivers it.")
        derived = rf"\begin{{bmatrix}} f_{{m_1}} \\ f_{{m_2}} \end{{bmatrix}} = {r['latex']}"
    return Claim(eq.id, "definition", "definition" if ok else "corrected", eq.latex, derived, detail, None, eq.where)


def _objective_claim(eq: PrintedEquation, run: _Run) -> Claim:
    res = run.section4_run()
    ref = numeric.hover_reference(-1.0, 1.5)
    s = res.states[-1]
    hat_d = np.array([ref[0], 0.0, ref[1], 0.0, 0.0, 0.0])
    err_end = float(np.linalg.norm(s[:6] - hat_d))
    err_0 = float(np.linalg.norm(res.states[0, :6] - hat_d))
    thm2, thm3, e87 = run.get("thm2"), run.get("thm3"), run.get("eq87")
    cx87 = e87.counterexample or {}
    reached = (not res.singular) and err_end <= 0.01 * err_0
    status = "conditional" if reached else "refuted"
    return Claim(
        eq.id, "objective", status, eq.latex,
        rf"\|\hat\xi(25) - \hat\xi_d\| = {err_end:.3g}\ (\text{{from }} {err_0:.3g})",
        f"The objective is met by the corrected law (60)/(87) only under the theorems' conditions: tracking needs "
        f"x_d'''' = z_d'''' = 0 or their feed-forward (thm2: {thm2.status}), and the start must lie in a region that "
        f"keeps u != 0 (thm3: {thm3.status}). On the paper's Section 4 run (corrected law) ||xi_hat - xi_hat_d|| "
        f"falls from {err_0:.6g} to {err_end:.3g} in 25 s (singularity reached: {res.singular}); with (87) as "
        f"printed the same run reaches u = 0: {cx87.get('singularity_reached')} (eq87).",
        None, eq.where,
    )


def _zero_claim(eq: PrintedEquation, which: str, run: _Run) -> Claim:
    r = _cached(*_zero_task(which))
    holds_in = r["holds_in"]
    defn = "eq49" if which == "V" else "eq69"
    pd = run.get("eq39").status == "confirmed" and run.get("eq40").status == "confirmed"
    readings = "; ".join(f"{k}: {'0' if v['zero'] else 'not 0 (altitude part ' + v['w_at_equilibrium'] + ')'}"
                         for k, v in r["readings"].items())
    status = ("definition" if holds_in == ["flat", "shifted"] else "conditional" if holds_in else "corrected")
    name = "V" if which == "V" else "V_e"
    return Claim(
        eq.id, "definition", status if pd else "refuted", eq.latex,
        rf"{name}(\text{{equilibrium}}) = 0 \text{{ only in: }} {', '.join(holds_in) or 'no reading'}",
        f"definition of the Lyapunov candidate; P_alt, P_tra > 0 (eq39, eq40 exact: {pd}) so {name} >= 0, with "
        f"'> 0' true only away from its zero. The proof needs {name} = 0 exactly at the equilibrium; with {defn}'s "
        f"offset and the derived equilibrium of each reading of xi, the quadratic form's argument at the "
        f"equilibrium is: {readings}."
        + (" So the definition is consistent only with xi_6 read as z'' + g (see inc_xi6)." if holds_in == ["shifted"]
           else ""),
        None, eq.where,
    )


def _step_chain_claim(eq: PrintedEquation, run: _Run) -> Claim:
    step = str(eq.extra["step"])
    r = _cached(*_lyapunov_task(step))
    n = equation_number(eq.id)
    prev = {51: ("eq48", "eq49"), 52: ("eq51", "eq50"), 53: ("eq52", "eq39", "eq40"),
            73: ("eq72", "eq69"), 74: ("eq73", "eq70", "eq67"), 75: ("eq74", "eq39", "eq40")}[n]
    deps = [run.get(c) for c in prev]
    weak = [c for c in deps if c.status not in _SOUND]
    status = "refuted" if not r["holds"] else ("conditional" if weak else "confirmed")
    detail = f"{'The step holds' if r['holds'] else 'The step fails'}: {r['detail']}"
    if weak:
        detail += (" It rests on " + ", ".join(f"{c.id} ({c.status})" for c in weak)
                   + ", so it holds only as they do: " + _first_clause(weak[0].detail))
    return Claim(eq.id, "equation", status, eq.latex, r["derived"], detail, None, eq.where)


def _eq78_claim(eq: PrintedEquation) -> Claim:
    r = _cached("region:78", lambda: proof_steps.region_step("78"))
    return Claim(
        eq.id, "equation", "corrected" if r["holds"] is False else "unverified", eq.latex,
        r"V(\xi, t) - V_{alt}(\xi_{alt}) = " + r["gap_at_hover"].replace("**", "^")
        + r" \text{ at } \xi_{tra} = 0,\ \xi_{alt} = [0, 0, g, 0]",
        f"the printed V_alt uses xi_alt where (48) uses Delta xi_alt = xi_alt - [0, 0, g, 0], so the inequality "
        f"fails at the point xi_tra = 0, xi_alt = [0, 0, g, 0] (the hover equilibrium where (49) holds): V - V_alt = "
        f"{r['gap_at_hover']} < 0 for every positive definite P_alt (p33 > 0; exact, symbolic P). It holds with "
        f"V_alt := Delta xi_alt^T P_alt Delta xi_alt (then V - V_alt = xi_tra^T P_tra xi_tra >= 0). A point, not a "
        f"trajectory: no replay.",
        None, eq.where,
    )


def _eq79_claim(eq: PrintedEquation, run: _Run) -> Claim:
    r = _cached("region:79", lambda: proof_steps.region_step("79"))
    e50 = run.get("eq50")
    status = "confirmed" if r["holds_as_printed"] else ("conditional" if r["holds_without_offset"] else "corrected")
    return Claim(
        eq.id, "equation", status, eq.latex,
        r"\dot V_{alt} + \xi_{alt}^T Q_{alt} \xi_{alt} = " + r["residual"].replace("**", "^"),
        f"along (50) (xi_alt' = (A_alt - B_alt K2)(xi_alt - [0, 0, g, 0]); eq50 {e50.status}) and Q_alt from (39), "
        f"V_alt' + xi_alt^T Q_alt xi_alt = {r['residual']} (exact, symbolic P and gains): "
        + ("zero." if r["holds_as_printed"] else
           "not zero. It holds only when xi_alt is itself the error from the equilibrium (no offset: the flat "
           f"reading, where the derived gamma_u is 0): {r['holds_without_offset']}, which is not the reading in "
           "which (49)-(50) hold. With Delta xi_alt in place of xi_alt it is (53)'s altitude part."),
        None, eq.where,
    )


def _conclusion_claim(eq: PrintedEquation, run: _Run, thm: str, chain: tuple[str, ...]) -> Claim:
    t = run.get(thm)
    radius = str(eq.extra["radius"])
    text = _first_failing(run, chain)
    if t.status == "refuted":
        status = "refuted"
        tail = (f"Its conclusion, that the ball keeps u > 0, is {thm}'s claim, refuted there (counterexample below, "
                f"replayed in the nonlinear loop).")
    elif t.status == "confirmed":
        status, tail = "confirmed", f"Its conclusion holds for these gains ({thm} confirmed), though not by this proof."
    else:
        status, tail = "unverified", f"Whether its conclusion holds is {thm}'s verdict: {t.status}."
    return Claim(
        eq.id, "equation", status, eq.latex, rf"\|\xi_{{alt,0}}\| < {proof_steps.printed_radius(radius)}",
        f"The implication itself is valid (lambda_max(P_alt) > 0 by eq39), but it bounds only the start: keeping "
        f"u > 0 needs ||xi_alt(t)|| below the radius for all t, and the Lyapunov bound gives "
        f"||xi_alt(t)|| <= sqrt(lambda_max/lambda_min) ||xi_alt,0|| (the factor (80) drops). {text} {tail}",
        t.counterexample if status == "refuted" else None, eq.where,
    )


def _step_claim(p: Params, run: _Run) -> Claim:
    held = sampled_run(p, PAPER_STEP)
    cont = run.section4_run()
    ok = not (held["singular"] or held["diverged"]) and held["final_position_error_m"] <= 0.01 * np.hypot(1.0, 1.5)
    u_cont = float(np.min(cont.states[:, 6]))
    return Claim(
        "s4_step", "observation", "confirmed" if ok else "refuted",
        r"\Delta t = 0.25\ \mathrm{s}",
        rf"\text{{ZOH at }} {PAPER_STEP:g}\ \mathrm{{s}}: \min u = {held['u_min']:.6g},\ "
        rf"\text{{final error}} = {held['final_position_error_m']:.3g}\ \mathrm{{m}}",
        f"Section 4 lists a step of {PAPER_STEP:g} s. Read as a sampling period (the corrected law computed from the "
        f"state every {PAPER_STEP:g} s and held, zero-order hold; plant integrated with DOP853, rtol = atol = 1e-10, "
        f"pvtol_sym.verify.section4.sampled_run), the paper's run "
        + ("still reaches the target with u > 0" if ok else "does not reach the target")
        + f": min u = {held['u_min']:.6g} N (continuous law: {u_cont:.6g} N), max |theta| = "
        f"{held['theta_max_abs_rad']:.4g} rad, position error at {held['t_end']:g} s = "
        f"{held['final_position_error_m']:.3g} m, singularity: {held['singular']}, divergence: {held['diverged']}. "
        f"Checked: no singularity and final error below 1 % of the initial step.",
        None, "Section 4, simulation parameters",
    )


# ---------------------------------------------------------------- the symbolic cache

#: Modules whose code shapes a cached (vehicle-independent) result, besides pvtol_sym.symbolic.
_CACHE_MODULES = ("pvtol_sym.verify.claims", "pvtol_sym.verify.proof_steps", "pvtol_sym.verify.region_claims")


def _cached(name: str, compute: Callable[[], Any]) -> Any:
    return symbolic_cache.cached(name, compute, _CACHE_MODULES)


# The cached symbolic computations that a cold full run prefetches (see _prefetch_symbolic): each as
# (entry name, computation), so that the builders and the prefetch name an entry in one place.
Task = tuple[str, Callable[[], Any]]


def _comparison_task(e: PrintedEquation) -> Task:
    return f"compare:{e.id}", partial(_comparison_value, e)


def _eq87_matrix_task(e: PrintedEquation) -> Task:
    return "eq87:matrix", partial(_eq87_matrix_value, e)


def _lyapunov_task(step: str) -> Task:
    return f"lyapunov:{step}", partial(proof_steps.lyapunov_step, step)


def _zero_task(which: str) -> Task:
    return f"zero:{which}", partial(proof_steps.zero_at_equilibrium, which)


def _comparison_value(e: PrintedEquation) -> dict[str, Any]:
    c = compare_equation(e)
    return {"status": c.status, "derived": c.derived_latex, "detail": c.detail, "holds": list(c.holds_as_printed_in)}


def _comparison(e: PrintedEquation) -> dict[str, Any]:
    return dict(_cached(*_comparison_task(e)))


def _eq87_matrix_value(e: PrintedEquation) -> dict[str, Any]:
    """(87) with E^-1 in place of its printed matrix, and the entries where that matrix differs from E^-1."""
    import dataclasses

    matrix = str(e.extra["matrix"])
    assert e.printed is not None and matrix in e.printed, "eq87: `matrix` must be a part of `printed`"
    fixed = compare_equation(dataclasses.replace(e, printed=e.printed.replace(matrix, "Einv")))
    d = derive()
    printed_m = parse_printed(matrix)
    wrong = [f"({i + 1},{j + 1}): printed {printed_m[i, j]}, E^-1 {d.Einv[i, j]}"
             for i in range(2) for j in range(2) if not equal(printed_m[i, j], d.Einv[i, j])[0]]
    return {"fixed_status": fixed.status, "fixed_detail": fixed.detail.split(". As printed")[0], "wrong": wrong}


def _eq87_symbolic(e: PrintedEquation) -> dict[str, Any]:
    return dict(_cached(*_eq87_matrix_task(e)))


# ---------------------------------------------------------------- ids and dependencies

#: Claims that are not numbered equations, in report order.
_OTHER_IDS = ("cor1", "cor2", "thm1", "thm2", "thm3", "thm4", "inc_xi6", "sec3_translation", "conc_reference",
              *OBSERVATION_IDS, "s4_step")
#: Claims computed together (one builder writes all of them).
_REGION_GROUP = ("eq82", "thm3", "thm4", "eq76")


def claim_ids() -> list[str]:
    """Every claim id, in report order, known without computing anything (``--claim`` validates against it)."""
    return [*(e.id for e in printed_equations()), *_OTHER_IDS]


def check_claim_ids(ids: list[str]) -> None:
    """Raise :class:`InputError` naming the unknown ids (before anything is computed)."""
    known = claim_ids()
    missing = [i for i in ids if i not in known]
    if missing:
        raise InputError(f"unknown claim id {', '.join(missing)}; known: {', '.join(known)}")


class _Run:
    """Computes claims on demand: each builder asks for what it depends on, nothing else is computed."""

    def __init__(self, p: Params, progress: Progress | None) -> None:
        self.p = p
        self.done: dict[str, Claim] = {}
        self.eqs = {e.id: e for e in printed_equations()}
        self.progress = progress
        self._s4: SimResult | None = None
        #: claims being computed in a forked process (see verify_all), by id
        self.forked: dict[str, Future[dict[str, Claim]]] = {}

    def get(self, cid: str) -> Claim:
        if cid not in self.done and cid in self.forked:
            self.done.update(self.forked.pop(cid).result())
        if cid not in self.done:
            self._build(cid)
        return self.done[cid]

    def section4_run(self) -> SimResult:
        if self._s4 is None:
            self._s4 = simulate(self.p, numeric.hover_state(self.p), numeric.hover_reference(-1.0, 1.5), 25.0,
                                dt=0.01)
        return self._s4

    def _put(self, c: Claim) -> None:
        self.done[c.id] = c

    def _build(self, cid: str) -> None:
        p, eqs = self.p, self.eqs
        if cid in _REGION_GROUP:
            for rc in region_claims(p, eqs["eq76"], eqs["eq82"]):
                self._put(rc)
            return
        if cid in OBSERVATION_IDS:
            for o in _section4(p, self.section4_run()):
                self._put(o)
            return
        builders: dict[str, Callable[[], Claim]] = {
            "eq2": lambda: _motor_claim(eqs["eq2"], self),
            "eq3": lambda: _motor_claim(eqs["eq3"], self),
            "eq8": lambda: _objective_claim(eqs["eq8"], self),
            "eq39": lambda: _lyapunov_claim(eqs["eq39"], p.k_alt, "altitude"),
            "eq40": lambda: _lyapunov_claim(eqs["eq40"], p.k_tra, "translation"),
            "eq48": lambda: _zero_claim(eqs["eq48"], "V", self),
            "eq72": lambda: _zero_claim(eqs["eq72"], "Ve", self),
            "eq78": lambda: _eq78_claim(eqs["eq78"]),
            "eq79": lambda: _eq79_claim(eqs["eq79"], self),
            "eq80": lambda: eq80_claim(p, eqs["eq80"], self.get("thm3")),
            "eq81": lambda: _conclusion_claim(eqs["eq81"], self, "thm3", ("eq77", "eq78", "eq79", "eq80")),
            "eq86": lambda: _conclusion_claim(eqs["eq86"], self, "thm4", ("eq83", "eq84", "eq85")),
            "eq88": lambda: _gains_claim(eqs["eq88"], p),
            "cor1": lambda: _cor1(self.get("eq19")),
            "cor2": lambda: _cor2(self.get("eq24")),
            "thm1": lambda: _thm1(p, self),
            "thm2": lambda: _thm2(p, self),
            "inc_xi6": lambda: _inconsistency(p, self),
            "sec3_translation": lambda: translation_claim(p, self.get("thm3")),
            "conc_reference": lambda: reference_claim(p),
            "s4_step": lambda: _step_claim(p, self),
        }
        for n in ("eq51", "eq52", "eq53", "eq73", "eq74", "eq75"):
            builders[n] = lambda n=n: _step_chain_claim(eqs[n], self)  # type: ignore[misc]
        if cid in builders:
            self._put(builders[cid]())
            return
        e = eqs[cid]
        self._put(_equation_verdict(p, e, eqs))


def _equation_verdict(p: Params, e: PrintedEquation, eqs: dict[str, PrintedEquation]) -> Claim:
    c = _comparison(e)
    status, detail, cx = c["status"], c["detail"], None
    if e.id == "eq87":
        detail, cx = _eq87_diagnosis(p, e, detail)
    elif e.id == "eq85":
        detail += _cached("eq85:inherited", lambda: _eq85_inherited(e, eqs["eq84"]))
    elif e.id == "eq54":
        detail += (" (T is taken with its derived entries here; the typos of its printed entries are reported "
                   "under eq24.) The reference must be built from the desired thrust: u, u' -> u_d, u_d'.")
    elif e.id == "eq43":
        detail += _cached("eq43:hint", _eq43_hint)
    elif e.id == "eq45":
        detail += _cached("eq45:last", _eq45_last_member)
    kind = "equation"
    if e.definition:
        kind = "definition"
        if status == "confirmed":
            status = "definition"
            detail = "definition, consistent with its uses: " + detail
    return Claim(e.id, kind, status, e.latex, c["derived"], detail, cx, e.where)


def _prefetch_symbolic(jobs: int | None) -> None:
    """On a cold cache, compute the vehicle-independent comparisons on ``jobs`` cores before the claims ask."""
    n = default_jobs(jobs)
    if n < 2:
        return
    eqs = {e.id: e for e in printed_equations()}
    tasks: dict[str, Callable[[], Any]] = dict(
        [_COR2_TASK, _eq87_matrix_task(eqs["eq87"])]
        + [_comparison_task(e) for e in eqs.values() if e.kind != "claim"]
        # the Lyapunov steps of (51)-(53), (73)-(75), as _step_chain_claim asks for them
        + [_lyapunov_task(str(eqs[i].extra["step"])) for i in ("eq51", "eq52", "eq53", "eq73", "eq74", "eq75")]
        + [_zero_task(which) for which in ("V", "Ve")]
    )

    def prepare() -> None:
        for reading in READINGS:
            for linear in (False, True):
                derived_quantities(reading, linear)

    symbolic_cache.prefetch(tasks, _CACHE_MODULES, n, prepare)


#: The claim with the longest replays (the printed law (87) flown 100 s, 25 s and 25 s): a full run computes it in
#: a forked process while this one computes the rest (each about half of a warm verify's work) ...
_LONG_CLAIMS = ("eq87",)
#: ... and asks for it, and for what needs it (the objective (8)), last.
_AFTER_LONG = ("eq87", "eq8")


def _claims_of(p: Params, ids: tuple[str, ...]) -> dict[str, Claim]:
    run = _Run(p, None)
    return {cid: run.get(cid) for cid in ids}


def _fork_long_claims(run: _Run, jobs: int | None) -> ProcessPoolExecutor | None:
    pool = fork_pool(1) if default_jobs(jobs) >= 2 else None
    if pool is not None:
        run.forked = dict.fromkeys(_LONG_CLAIMS, pool.submit(_claims_of, run.p, _LONG_CLAIMS))
    return pool


def verify_all(p: Params | None = None, ids: list[str] | None = None, progress: bool = False,
               jobs: int | None = None) -> list[Claim]:
    """Every claim (or only ``ids`` and what they depend on), in report order.

    Parameters
    ----------
    p : Params, optional
        The vehicle and gains (default: the paper's).
    ids : list of str, optional
        Compute only these claims (validated first: :class:`InputError` for an unknown id).
    progress : bool
        Report progress (one step per claim) through :class:`pvtol_sym.core.progress.Progress`.
    jobs : int, optional
        Processes for the symbolic comparisons when the disk cache does not hold them (default: up to 2;
        1 computes everything here). Only for a full run (``ids`` None).

    Returns
    -------
    list of Claim

    Examples
    --------
    >>> [c.status for c in verify_all(ids=["eq19"])]
    ['confirmed']
    """
    p = p or Params()
    wanted = claim_ids() if ids is None else list(dict.fromkeys(ids))
    check_claim_ids(wanted)
    key = (p, tuple(wanted))
    if key not in _MEMO:
        if ids is None:
            _prefetch_symbolic(jobs)  # before the progress bar: fork with no other thread running
        run = _Run(p, None)
        pool = _fork_long_claims(run, jobs) if ids is None else None
        bar = Progress(len(wanted), "verify") if progress else None
        run.progress = bar
        order = wanted
        if pool is not None:
            order = [c for c in wanted if c not in _AFTER_LONG] + [c for c in wanted if c in _AFTER_LONG]
        try:
            with stopping_on_error(pool) if pool is not None else nullcontext():
                for cid in order:  # one step per claim (dependencies are computed inside a step)
                    run.get(cid)
                    if bar is not None:
                        bar.update(note=cid)
        finally:
            if bar is not None:
                bar.close()
        _MEMO[key] = tuple(run.done[c] for c in wanted)
    return list(_MEMO[key])


_MEMO: dict[tuple[Params, tuple[str, ...]], tuple[Claim, ...]] = {}
