"""``pvtol-sym verify``: a computed verdict on every numbered equation, corollary and theorem.

Statuses: ``confirmed`` (holds as printed), ``corrected`` (the printed form differs from the derivation; both
are shown), ``refuted`` (false; a counterexample found by optimisation and replayed in the nonlinear closed
loop), ``conditional`` (holds only under an extra assumption, named), ``unverified`` (not checked; why).
No verdict is typed in: each comes from a symbolic reduction, an exact rational computation, or a simulation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from functools import cache

import numpy as np
import numpy.typing as npt
import sympy as sp

from pvtol_sym import altitude, numeric
from pvtol_sym.derivation import derive
from pvtol_sym.equations import compare_equation, equal, latex
from pvtol_sym.model import GAIN_SYMBOLS, STATE, J, g, m
from pvtol_sym.paper import PrintedEquation, equation_number, printed_equations
from pvtol_sym.params import PAPER_GAINS, Params
from pvtol_sym.simulate import simulate

__all__ = [
    "STATUSES",
    "Claim",
    "printed_law",
    "report_json",
    "summary_table",
    "verify_all",
]

STATUSES = ("confirmed", "corrected", "conditional", "refuted", "unverified")
Array = npt.NDArray[np.float64]
Law = Callable[[Params, Array, Array], Array]


@dataclass(frozen=True)
class Claim:
    """One verdict of the report (the JSON record of ``pvtol-sym verify --json``)."""

    id: str
    kind: str  # equation | corollary | theorem | consistency
    status: str
    printed: str
    derived: str
    detail: str
    counterexample: dict[str, object] | None = None
    where: str = ""

    def as_json(self) -> dict[str, object]:
        return {
            "id": self.id, "kind": self.kind, "status": self.status, "printed": self.printed,
            "derived": self.derived, "detail": self.detail, "counterexample": self.counterexample,
        }


# ---------------------------------------------------------------- printed control laws (for replays)


def printed_law(name: str) -> Law:
    """Control laws exactly as printed, to fly the paper's own equations.

    ``"eq87"``: eq (87) with xi computed correctly in the reading where its gravity term is right (xi_6 =
    z'' + g), so the only remaining difference is its printed E^-1. ``"eq87-flat"``: the same with xi as eq (23)
    defines it. ``"eq24+eq87"``: eq (87) fed with the state of eq (24) as printed.
    """
    e6 = np.zeros(8)

    def law(p: Params, s: Array, r: Array) -> Array:
        x, dx, z, dz, th, dth, u, du = s
        sn, cs = np.sin(th), np.cos(th)
        e6[5] = p.g
        if name == "eq87":
            xi = numeric.flat_state(p, s) + e6
        elif name == "eq87-flat":
            xi = numeric.flat_state(p, s)
        elif name == "eq24+eq87":
            xi = np.array([x, z, dx, dz, u * sn / p.m, u * cs / p.m - p.g, -du * sn - u * dth * cs,
                           (du * cs - u * dth * sn) / p.m])
        else:
            raise ValueError(f"unknown printed law {name!r}")
        k = np.zeros((2, 8))
        k[0, 0::2], k[1, 1::2] = p.k_tra, p.k_alt
        mat = np.array([[-sn, cs], [p.J * cs / u, -p.J * sn / u]])
        fm = np.array([[-2 * dth * cs, u * dth * sn], [-2 * dth * sn, -u * dth * cs]])
        return np.asarray(mat @ (-p.m * k @ (xi - r[:8] - e6) - fm @ np.array([du, dth])), dtype=float)

    return law


def _control_name(law: str) -> Law | None:
    return None if law == "corrected" else printed_law(law)


def _counterexample(p: Params, s0: Array, ref: Array, t_final: float, law: str, what: str) -> dict[str, object]:
    """Replay in the nonlinear closed loop and record what happened."""
    res = simulate(p, s0, ref, t_final, dt=0.01, control=_control_name(law))
    return {
        "initial_state": [float(v) + 0.0 for v in s0],  # + 0.0 turns -0.0 into 0.0
        "reference": [float(v) + 0.0 for v in ref],
        "control": law,
        "t_final": t_final,
        "singularity_reached": bool(res.singular),
        "t_fail": None if res.t_singular is None else round(float(res.t_singular), 9),
        "u_min": float(np.min(res.states[:, 6])),
        "what": what,
    }


# ---------------------------------------------------------------- exact helpers


def _exact(v: float) -> sp.Rational:
    f = Fraction(v)  # the binary value of the float, exactly
    return sp.Rational(f.numerator, f.denominator)


def _exact_channel(gains: tuple[float, ...] | list[str]) -> sp.Matrix:
    ks = [sp.Rational(k) if isinstance(k, str) else _exact(k) for k in gains]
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


def _exact_positive_definite(p: sp.Matrix) -> bool:
    """LDL^T over the rationals: positive definite iff every pivot is positive."""
    a = [[sp.Rational(p[i, j]) for j in range(p.shape[1])] for i in range(p.shape[0])]
    n = len(a)
    for k in range(n):
        if a[k][k] <= 0:
            return False
        for i in range(k + 1, n):
            f = a[i][k] / a[k][k]
            for j in range(k, n):
                a[i][j] -= f * a[k][j]
    return True


def _routh_hurwitz(gains: list[sp.Rational]) -> bool:
    k1, k2, k3, k4 = gains
    return bool(min(gains) > 0 and k4 * k3 > k2 and k2 * (k4 * k3 - k2) > k4**2 * k1)


def _fmt_poles(poles: npt.NDArray[np.complex128]) -> str:
    return ", ".join(f"{z.real:.6g}" if abs(z.imag) < 1e-12 else f"{z.real:.6g}{z.imag:+.6g}j" for z in poles)


# ---------------------------------------------------------------- the claims


def _eq_claim(c_eq: PrintedEquation, status: str, derived: str, detail: str,
              cx: dict[str, object] | None = None) -> Claim:
    return Claim(c_eq.id, "equation", status, c_eq.latex, derived, detail, cx, c_eq.where)


def _lyapunov_claim(eq: PrintedEquation, gains: tuple[float, ...], channel: str) -> Claim:
    a = _exact_channel(gains)
    p = _exact_lyapunov(a)
    ok = _exact_positive_definite(p)
    residual = p * a + a.T * p + sp.eye(4)
    exact = all(e == 0 for e in residual)
    pf = np.array(p.evalf(12).tolist(), dtype=float)
    ev = np.linalg.eigvalsh(pf)
    status = "confirmed" if ok and exact else "refuted"
    detail = (
        f"for the {channel} gains {list(gains)} (taken exactly as binary floats) and Q = I, the Lyapunov equation "
        f"has the exact rational solution P (residual exactly 0: {exact}); P positive definite by exact LDL^T: {ok}. "
        f"Eigenvalues of P: {', '.join(f'{v:.6g}' for v in ev)}."
    )
    return _eq_claim(eq, status, "P = " + latex(sp.Matrix(pf.round(6))), detail)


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
        f"{'Hurwitz' if stable else 'NOT Hurwitz'}; poles {_fmt_poles(poles)}; slowest decay rate "
        f"{-max(poles.real):.6g} 1/s. (These are the package defaults: {same}.)"
    )
    return _eq_claim(eq, status, "closed-loop poles: " + _fmt_poles(poles), detail)


def _region_claims(p: Params, eq76: PrintedEquation, eq82: PrintedEquation) -> list[Claim]:
    """eq82 (the set at t = 0), thm3/thm4 (invariance of the balls (76), (82)) against the exact limit, and eq76."""
    c, b = altitude.thrust_constraint(p, 0.0)
    lim = altitude.exact_limit(p)
    exact_radius = lim.radius
    instant_radius = b / float(np.linalg.norm(c))
    out: list[Claim] = []

    ud = sp.Symbol("ud", real=True)
    thd = sp.Symbol("thd", real=True)
    r82_expr = sp.parse_expr(str(eq82.extra["radius"]), local_dict={"ud": ud, "thd": thd, "m": m, "g": g})
    r82 = float(r82_expr.subs({ud: m * g, thd: 0}).subs({m: p.m, g: p.g}))
    singular_point = np.array([0.0, 0.0, -p.g, 0.0])
    ref4 = numeric.hover_reference(-1.0, 1.5)
    # T^-1 leaves theta free at u = 0; take the level attitude: at rest at the set-point with no thrust.
    s_sing = np.array([ref4[0], 0.0, ref4[1] + singular_point[0], 0.0, 0.0, 0.0, 0.0, 0.0])
    out.append(_eq_claim(
        eq82, "refuted" if np.linalg.norm(singular_point) < r82 else "confirmed",
        rf"\text{{at hover }} (u_d = m g, \theta_d = 0): \text{{radius}} = {r82:.6g} > "
        rf"\text{{distance to }} u = 0 = {instant_radius:.6g}",
        f"At the paper's own reference (hover, u_d = m g, theta_d = 0) the radius of (82) is |u_d cos(theta_d)/m + g| "
        f"= {r82:.6g}, but the singular point e = (0, 0, -g, 0) (x'' = 0, z'' = -g, so u = 0) has norm "
        f"{np.linalg.norm(singular_point):.6g} and lies inside Omega: the set contains the singularity itself. The "
        f"error is eq (84): z_d'' = u_d cos(theta_d)/m - g, so Delta z'' = (u cos th - u_d cos th_d)/m and at u = 0 "
        f"|Delta z''| = u_d cos(theta_d)/m = {p.g:g}, not {r82:.6g}.",
        {"initial_state": [float(v) + 0.0 for v in s_sing], "reference": [float(v) for v in ref4], "t_fail": 0.0,
         "control": "corrected", "singularity_reached": True, "what": "the state itself has u = 0"},
    ))

    r76 = p.g  # the printed radius of (76)
    for thm, radius, ref, law_eq in (("thm3", r76, numeric.hover_reference(0.0, 0.0), "42"),
                                     ("thm4", r82, ref4, "60")):
        eqno = "76" if thm == "thm3" else "82"
        limit = (
            f"The largest ball of initial altitude errors from which z'' + g stays > 0 for all t (which guarantees "
            f"u != 0, and is also necessary for it when the translation is at rest, as Omega allows) has radius "
            f"g / sup_t ||c^T exp(A_cl t)|| = {b:g} / {lim.peak.gain:.9g} = {exact_radius:.9g}, certified within "
            f"[{lim.radius_lower:.11g}, {lim.radius_upper:.11g}] (peak at t = {lim.peak.t:.6g} s; "
            f"pvtol_sym.altitude.exact_limit); the claimed radius is {radius:.6g} "
            f"({radius / exact_radius:.4g} x the limit)"
            + (" at the paper's hover reference." if thm == "thm4" else ".")
        )
        verdict = altitude.paper_region_verdict(p, radius)
        cx = None
        refuted = False
        if verdict["inside"] is False:
            ce = verdict["counterexample"]
            assert isinstance(ce, dict)
            e0 = np.array(ce["e0"], dtype=float)
            s0 = altitude.hover_initial_state(p, e0, x_d=float(ref[0]), z_d=float(ref[1]))
            t_lin = ce["t_violation"]
            cx = _counterexample(p, s0, ref, 25.0, "corrected",
                                 f"initial altitude error {np.round(e0, 6).tolist()} (norm {ce['norm']:.6g} < "
                                 f"{radius:.6g}), translation at rest, theta(0) = 0; the linear error dynamics reach "
                                 f"z'' = -g at t = {t_lin:.6g} s")
            refuted = bool(cx["singularity_reached"])
            detail = (
                f"{limit} Counterexample found by maximising the overshoot over the starts of norm {ce['norm']:.6g} "
                f"that are upright with u(0) > 0 (pvtol_sym.altitude.paper_region_verdict); replayed in the "
                f"nonlinear closed loop (control law {law_eq} in its corrected form): "
                + (f"the thrust reaches the singularity at t = {cx['t_fail']} s (linear prediction {t_lin:.6g} s)."
                   if refuted else "the thrust did not reach the singularity in 25 s.")
                + " The proof's flaw is eq (80): a level set of V_alt bounds ||e(t)|| by sqrt(lambda_max/lambda_min)"
                  " ||e_0||, not by ||e_0||, so the norm of the error can grow."
            )
            status = "refuted" if refuted else "unverified"
        elif verdict["inside"] is True:
            detail = f"{limit} Every trajectory from the claimed ball keeps the thrust positive for these gains."
            status = "confirmed"
        else:
            detail = f"{limit} The claimed radius lies inside the certified bracket: floating point cannot decide."
            status = "unverified"
        out.append(Claim(
            thm, "theorem", status,
            rf"\text{{Theorem {3 if thm == 'thm3' else 4}: region (" + eqno + r") avoids } u = 0",
            f"exact limit radius {exact_radius:.9g} vs claimed {radius:.6g}",
            detail, cx if refuted else None, "Theorem 3" if thm == "thm3" else "Theorem 4",
        ))
    out.append(_eq76_claim(p, eq76, out[-2], instant_radius, exact_radius))
    return out


def _eq76_claim(p: Params, eq76: PrintedEquation, thm3: Claim, instant_radius: float,
                exact_radius: float) -> Claim:
    """(76) is Theorem 3's region: its verdict is Theorem 3's, plus what the set means at t = 0."""
    # Literally, in the shifted coordinates (xi_alt,3 = z'' + g): xi_alt = 0 is x'' = 0, z'' = -g, so u = 0,
    # and the hover equilibrium xi_alt = (0, 0, g, 0) has norm g, on the boundary, outside the open ball.
    xi_zero_shifted = np.zeros(8)
    xi_zero_shifted[5] -= p.g  # back to flat coordinates
    u_at_zero = float(p.m * np.hypot(xi_zero_shifted[4], xi_zero_shifted[5] + p.g))  # T^-1's u
    hover_norm = float(np.linalg.norm([0.0, 0.0, p.g, 0.0]))
    at_t0 = p.g <= instant_radius
    return _eq_claim(
        eq76, thm3.status,
        rf"\text{{largest admissible ball radius}} = {exact_radius:.9g}\ \text{{vs}}\ g = {p.g:g}",
        f"(76) is the region Theorem 3 claims; its verdict is Theorem 3's ({thm3.status}): trajectories from inside "
        f"it reach u = 0 (counterexample below, replayed in the nonlinear loop). Only as a condition at t = 0, in the "
        f"error coordinates of eq (49), does it keep u != 0 (distance from the origin to z'' = -g: "
        f"{instant_radius:.6g} {'>=' if at_t0 else '<'} g). Read literally with xi_alt of the shifted state "
        f"(xi_alt,3 = z'' + g), Omega even contains the singular state xi_alt = 0 (u = {u_at_zero:g}) and leaves "
        f"the hover equilibrium (norm {hover_norm:g} = g) outside.",
        thm3.counterexample,
    )


def _eq80_claim(p: Params, eq80: PrintedEquation, thm3: Claim) -> Claim:
    """(80)-(81) bound ||xi_alt(t)|| by ||xi_alt,0||; that needs sup_t ||exp(A_cl t)|| <= 1."""
    import scipy.linalg as sla

    a = altitude.closed_loop(p)
    ts = np.linspace(0.0, 30.0, 3001)
    norms = [float(np.linalg.norm(sla.expm(a * t), 2)) for t in ts]
    i = int(np.argmax(norms))
    pl = np.array(_exact_lyapunov(_exact_channel(p.k_alt)).evalf(15).tolist(), dtype=float)
    ev = np.linalg.eigvalsh(pl)
    cx = thm3.counterexample
    e0 = None
    if cx is not None:
        s0 = np.array(cx["initial_state"], dtype=float)
        e0 = numeric.flat_state(p, s0)[1::2] - np.array(cx["reference"], dtype=float)[1:8:2]
    v0 = float(e0 @ pl @ e0) if e0 is not None else float("nan")
    lam_bound = float(ev[-1] * e0 @ e0) if e0 is not None else float("nan")
    grows = norms[i] > 1.0
    return _eq_claim(
        eq80, "refuted" if grows else "confirmed",
        rf"\sup_t \|e^{{A_{{cl}} t}}\|_2 = {norms[i]:.6g}\ (t = {ts[i]:.4g}\,\mathrm{{s}})",
        f"The first inequality holds (V_alt decreases, V_alt(0) <= lambda_max ||xi_0||^2); the second, "
        f"lambda_max ||xi_0||^2 <= V(xi, t), cannot hold for all t since V -> 0 (for thm3's start: V(0) = {v0:.6g}, "
        f"lambda_max ||xi_0||^2 = {lam_bound:.6g}). What (81) needs is ||xi_alt(t)|| <= ||xi_alt,0||, i.e. "
        f"sup_t ||exp(A_cl t)||_2 <= 1; it is {norms[i]:.6g} at t = {ts[i]:.4g} s (grid of 3001 points on [0, 30] s), "
        f"so the error norm can grow by that factor; the correct bound from the Lyapunov function is "
        f"sqrt(lambda_max/lambda_min) = {np.sqrt(ev[-1] / ev[0]):.6g} (Q = I). Counterexample: thm3's.",
        thm3.counterexample if grows else None,
    )


def _translation_claim(p: Params, thm3: Claim) -> Claim:
    """Section 3.4 and Conclusions: the translation dynamics stay globally asymptotically stable."""
    d = derive()
    r = d.readings["flat"]
    acl = r.A - r.B * d.K
    coupled = [(i + 1, j + 1) for i in range(0, 8, 2) for j in range(1, 8, 2) if acl[i, j] != 0 or acl[j, i] != 0]
    decoupled = not coupled
    poles = p.poles()["tra"]
    return Claim(
        "sec3_translation", "statement",
        # Whether u can reach 0 from the paper's region is thm3's computed verdict; decoupling and poles are here.
        "refuted" if not (decoupled and np.all(poles.real < 0))
        else ("conditional" if thm3.status == "refuted" else "confirmed"),
        r"\text{the singularity only affects the altitude; the translation stays globally asymptotically stable}",
        r"\dot e_{tra} = (A_{tra} - B_{tra} K_1) e_{tra} \text{ while } u \neq 0",
        f"The closed loop A - BK has no coupling between the x and z entries of xi (checked entry by entry: "
        f"{'none' if decoupled else coupled}), and the translation poles are {_fmt_poles(poles)}: the translation "
        f"error obeys a Hurwitz linear system, but only while the feedback exists, i.e. u != 0 (det E = u/J), and "
        f"the singular set {{u = 0}} = {{x'' = 0, z'' = -g}} involves the translation state. An altitude-only "
        f"condition (z'' + g > 0 for all t) is sufficient for it; without one the run ends at u = 0 (thm3), where "
        f"tau = J(...)/u is undefined. Global asymptotic stability of the translation holds only under that condition.",
        where="Section 3.4, Conclusions",
    )


def _reference_claim(p: Params) -> Claim:
    """Conclusions: the size of the region depends on xi_d, which can be chosen to make it bigger."""
    gain = altitude.exact_limit(p).peak.gain
    accel = 2.0  # a reference climbing with constant z_d'' = 2 m/s^2 (cubic in t, so (55) holds)
    radius = (p.g + accel) / gain  # z'' + g > 0 is e_3 > -(g + z_d'') in the error coordinates
    e_dir, _ = altitude.worst_initial_error(p, 1.0)

    def ref(t: float) -> Array:
        r = np.zeros(10)
        r[1], r[3], r[5] = 1.5 + 0.5 * accel * t * t, accel * t, accel
        return r

    outcome = {}
    for scale in (0.99, 1.01):
        xi0 = ref(0.0)[:8].copy()
        xi0[1::2] += scale * radius * e_dir
        res = simulate(p, numeric.flat_state_inverse(p, xi0), ref, 10.0, dt=0.01)
        outcome[scale] = res.singular
    paper = p.g + accel + p.g  # |u_d cos(theta_d)/m + g| with u_d cos(theta_d)/m = g + z_d''
    ok = (not outcome[0.99]) and outcome[1.01] and radius > p.g / gain
    return Claim(
        "conc_reference", "statement", "conditional" if ok else "refuted",
        r"\text{the region (82) depends on } \xi_d \text{ and can be made bigger by choosing it}",
        rf"r^* = (u_d\cos\theta_d/m)/\sup_t\|c^T e^{{A_{{cl}}t}}\| = (g + \ddot z_d)/{gain:.6g}",
        f"True once (82) is corrected: with constant reference acceleration z_d'' (a reference cubic in t, as (55) "
        f"requires), u > 0 needs e_3 > -(g + z_d'') = -u_d cos(theta_d)/m, so the safe radius is "
        f"(u_d cos(theta_d)/m) / {gain:.6g}, not |u_d cos(theta_d)/m + g|. For z_d'' = {accel:g} m/s^2 it is "
        f"{radius:.6g} (hover: {p.g / gain:.6g}; the paper's formula would say {paper:.6g}). Checked in the nonlinear "
        f"loop along z_d = 1.5 + {accel / 2:g} t^2 from the worst direction: at 0.99 of that radius the thrust "
        f"{'reaches' if outcome[0.99] else 'stays away from'} zero, at 1.01 it "
        f"{'reaches' if outcome[1.01] else 'does not reach'} zero. Condition: the reference obeys (55).",
        where="Conclusions",
    )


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
    q = sp.Matrix(sp.symbols("q0:8"))
    gamma_u_printed = sp.Matrix([0, 0, 0, g, 0, 0, 0, 0])
    eqs = (r.A - r.B * d.K) * q + r.B * d.K * gamma_u_printed + r.gamma
    sol = sp.solve(list(eqs), list(q), dict=True)[0]
    offset = sp.simplify(sol[q[1]])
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
        f"A - BK is Hurwitz for the gains (poles {_fmt_poles(poles)}) and the Lyapunov equations (39)-(40) have "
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
    from pvtol_sym.trajectories import Circle, state_on_reference, steady_state_error_amplitude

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
    printed_m = sp.parse_expr(matrix, local_dict={"th": STATE[4], "u": STATE[6], "J": J})
    wrong = [f"({i + 1},{j + 1}): printed {printed_m[i, j]}, E^-1 {d.Einv[i, j]}"
             for i in range(2) for j in range(2) if not equal(printed_m[i, j], d.Einv[i, j])[0]]
    cx = _counterexample(p, numeric.hover_state(p), numeric.hover_reference(-1.0, 1.5), 25.0, "eq87",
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
    from pvtol_sym.equations import _namespace  # the parser namespace of the transcription

    ns = _namespace("flat", {})
    assert e84.printed is not None and e85.printed is not None
    p84 = sp.parse_expr(e84.printed, local_dict=ns).subs(STATE[6], 0)
    p85 = sp.parse_expr(e85.printed, local_dict=ns)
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
    from pvtol_sym.simulate import paper_section4_observations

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
        claims[e.id] = _eq_claim(e, c.status, c.derived_latex, detail, cx)
    claims["eq39"] = _lyapunov_claim(eqs["eq39"], p.k_alt, "altitude")
    claims["eq40"] = _lyapunov_claim(eqs["eq40"], p.k_tra, "translation")
    claims["eq88"] = _gains_claim(eqs["eq88"], p)
    for rc in _region_claims(p, eqs["eq76"], eqs["eq82"]):
        claims[rc.id] = rc
    claims["cor1"] = _cor1(claims["eq19"])
    claims["cor2"] = _cor2(claims["eq24"])
    claims["thm1"] = _thm1(p, claims)
    claims["thm2"] = _thm2(p)
    claims["inc_xi6"] = _inconsistency(p, claims, holds)
    claims["eq80"] = _eq80_claim(p, eqs["eq80"], claims["thm3"])
    claims["sec3_translation"] = _translation_claim(p, claims["thm3"])
    claims["conc_reference"] = _reference_claim(p)
    obs = _section4(p)
    for o in obs:
        claims[o.id] = o
    eq_ids = sorted((k for k in claims if k.startswith("eq")), key=equation_number)
    order = [*eq_ids, "cor1", "cor2", "thm1", "thm2", "thm3", "thm4", "inc_xi6", "sec3_translation",
             "conc_reference", *(o.id for o in obs)]
    return tuple(claims[k] for k in order)


def verify_all(p: Params | None = None) -> list[Claim]:
    """Every claim, in report order: equations by number, corollaries, theorems, consistency."""
    return list(_verify_cached(p or Params()))


def report_json(claims: list[Claim]) -> dict[str, object]:
    """The ``--json`` document: ``{"claims": [...], "summary": {...}}``."""
    counts = {s: sum(c.status == s for c in claims) for s in STATUSES}
    return {
        "claims": [c.as_json() for c in claims],
        "summary": {"total": len(claims), **counts,
                    "not_confirmed": [c.id for c in claims if c.status != "confirmed"]},
    }


def summary_table(claims: list[Claim], brief: bool = True) -> str:
    """A fixed-width table for the terminal."""
    w = max(len(c.id) for c in claims) + 2
    lines = [f"{'id':<{w}}{'kind':<13}{'status':<13}detail", "-" * 100]
    for c in claims:
        text = c.detail if not brief else (c.detail[:72] + "..." if len(c.detail) > 75 else c.detail)
        lines.append(f"{c.id:<{w}}{c.kind:<13}{c.status:<13}{text}")
        if not brief:
            lines.append(f"{'':<{w + 26}}printed: {c.printed}")
            lines.append(f"{'':<{w + 26}}derived: {c.derived}")
    counts = {s: sum(c.status == s for c in claims) for s in STATUSES}
    lines.append("-" * 100)
    lines.append(f"{len(claims)} claims: " + ", ".join(f"{n} {s}" for s, n in counts.items()))
    return "\n".join(lines)



