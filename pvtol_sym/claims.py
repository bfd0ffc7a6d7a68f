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
    z'' + g), so the only remaining difference is its printed E^-1. ``"eq24+eq87"``: eq (87) fed with the
    state of eq (24) as printed.
    """
    e6 = np.zeros(8)

    def law(p: Params, s: Array, r: Array) -> Array:
        x, dx, z, dz, th, dth, u, du = s
        sn, cs = np.sin(th), np.cos(th)
        e6[5] = p.g
        if name == "eq87":
            xi = numeric.flat_state(p, s) + e6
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
    """eq76/eq82 (the sets) and thm3/thm4 (their invariance), against the exact limit."""
    c, b = altitude.thrust_constraint(p, 0.0)
    peak = altitude.peak_output_gain(altitude.closed_loop(p), c)
    exact_radius = b / peak.gain
    instant_radius = b / float(np.linalg.norm(c))
    out: list[Claim] = []

    # eq76 read literally in the shifted coordinates puts the hover equilibrium on the boundary of Omega.
    hover_alt = np.array([0.0, 0.0, p.g, 0.0])
    literal_excludes_hover = not (np.linalg.norm(hover_alt) < p.g)
    r76 = p.g
    inside76 = r76 <= instant_radius
    out.append(_eq_claim(
        eq76, "conditional" if inside76 and literal_excludes_hover else ("confirmed" if inside76 else "refuted"),
        rf"\|e_{{alt}}\| < g = {p.g:g}\ \text{{keeps }} \ddot z + g > 0 \text{{ at }} t=0",
        f"Read in the error coordinates of eq (49) (Delta xi_alt, the error from hover), the ball ||e|| < g lies in "
        f"the half-space z'' + g > 0 where u != 0 (distance from the origin to its boundary: {instant_radius:.6g} "
        f">= {r76:.6g}), so it is a set of non-zero thrust at the initial instant. Read literally with xi_alt of "
        f"the shifted state (xi_alt,3 = z'' + g), the hover equilibrium has ||xi_alt*|| = "
        f"{np.linalg.norm(hover_alt):g} = g and is not inside Omega. Invariance is Theorem 3.",
    ))

    ud = sp.Symbol("ud", real=True)
    thd = sp.Symbol("thd", real=True)
    r82_expr = sp.parse_expr(str(eq82.extra["radius"]), local_dict={"ud": ud, "thd": thd, "m": m, "g": g})
    r82 = float(r82_expr.subs({ud: m * g, thd: 0}).subs({m: p.m, g: p.g}))
    singular_point = np.array([0.0, 0.0, -p.g, 0.0])
    ref4 = numeric.hover_reference(-1.0, 1.5)
    xi_sing = ref4[:8].copy()
    xi_sing[1::2] += singular_point
    s_sing = np.array([xi_sing[0], 0.0, xi_sing[1], 0.0, 0.0, 0.0, 0.0, 0.0])
    out.append(_eq_claim(
        eq82, "refuted" if np.linalg.norm(singular_point) < r82 else "confirmed",
        rf"\text{{at hover }} (u_d = m g, \theta_d = 0): \text{{radius}} = {r82:.6g} > "
        rf"\text{{distance to }} u = 0 = {instant_radius:.6g}",
        f"At the paper's own reference (hover, u_d = m g, theta_d = 0) the radius of (82) is |u_d cos(theta_d)/m + g| "
        f"= {r82:.6g}, but the singular point e = (0, 0, -g, 0) (x'' = 0, z'' = -g, so u = 0) has norm "
        f"{np.linalg.norm(singular_point):.6g} and lies inside Omega: the set contains the singularity itself. The "
        f"error is eq (84): z_d'' = u_d cos(theta_d)/m - g, so Delta z'' = (u cos th - u_d cos th_d)/m and at u = 0 "
        f"|Delta z''| = u_d cos(theta_d)/m = {p.g:g}, not {r82:.6g}.",
        {"initial_state": [float(v) for v in s_sing], "reference": [float(v) for v in ref4], "t_fail": 0.0,
         "control": "corrected", "singularity_reached": True, "what": "the state itself has u = 0"},
    ))

    for thm, radius, ref, law_eq in (("thm3", r76, numeric.hover_reference(0.0, 0.0), "42"),
                                     ("thm4", r82, ref4, "60")):
        eqno = "76" if thm == "thm3" else "82"
        limit = (
            f"The largest ball of initial altitude errors whose trajectories keep z'' + g > 0 (u != 0) has radius "
            f"g / sup_t ||c^T exp(A_cl t)|| = {b:g} / {peak.gain:.9g} = {exact_radius:.9g} (peak at t = "
            f"{peak.t:.6g} s); the claimed radius is {radius:.6g} ({radius / exact_radius:.4g} x the limit)."
        )
        cx = None
        if radius > exact_radius:
            r0 = 0.5 * (exact_radius + radius)  # halfway between the exact limit and the claimed radius
            e0, _ = altitude.worst_initial_error(p, r0)
            xi0 = ref[:8].copy()
            xi0[1::2] += e0
            s0 = numeric.flat_state_inverse(p, xi0)
            t_lin = _first_crossing(p, e0, b)
            cx = _counterexample(p, s0, ref, 25.0, "corrected",
                                 f"initial altitude error {np.round(e0, 6).tolist()} (norm {r0:.6g} < {radius:.6g}), "
                                 f"translation at rest; the linear error dynamics reach z'' = -g at t = {t_lin:.6g} s")
            detail = (
                f"{limit} Counterexample found by maximising the overshoot over the ball of radius {r0:.6g}; "
                f"replayed in the nonlinear closed loop (control law {law_eq} in its corrected form): "
                + (f"the thrust reaches the singularity at t = {cx['t_fail']} s (linear prediction {t_lin:.6g} s)."
                   if cx["singularity_reached"] else "the thrust did not reach the singularity in 25 s.")
                + " The proof's flaw is eq (80): a level set of V_alt bounds ||e(t)|| by sqrt(lambda_max/lambda_min)"
                  " ||e_0||, not by ||e_0||, so the norm of the error can grow."
            )
            refuted = bool(cx["singularity_reached"])
        else:
            detail = f"{limit} Every trajectory from the claimed ball keeps the thrust positive for these gains."
            refuted = False
        out.append(Claim(
            thm, "theorem", "refuted" if refuted else ("confirmed" if cx is None else "unverified"),
            rf"\text{{Theorem {3 if thm == 'thm3' else 4}: region (" + eqno + r") avoids } u = 0",
            f"exact limit radius {exact_radius:.9g} vs claimed {radius:.6g}",
            detail, cx if refuted else None, "Theorem 3" if thm == "thm3" else "Theorem 4",
        ))
    return out


def _first_crossing(p: Params, e0: Array, b: float) -> float:
    import scipy.linalg as sla

    a = altitude.closed_loop(p)
    ts = np.linspace(0.0, 30.0, 30001)
    step = sla.expm(a * (ts[1] - ts[0]))
    e = e0.copy()
    for t in ts:
        if -e[2] >= b:
            return float(t)
        e = step @ e
    return float("nan")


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
    status = "conditional" if stable and lyap else "refuted"
    return Claim(
        "thm1", "theorem", status,
        r"u_l = -K[\xi - \gamma_u] \text{ makes (25) locally asymptotically stable to } \xi^* \text{ (44)}",
        rf"\xi^* = {latex(r.xi_star.T)}^T \text{{ with }} \gamma_u = {latex(r.gamma_u.T)}^T",
        f"A - BK is Hurwitz for the gains (poles {_fmt_poles(poles)}) and the Lyapunov equations (39)-(40) have "
        f"positive definite solutions (exact), so the linear loop is globally exponentially stable. The "
        f"equilibrium is (44) only with gamma_u = [0_5; g; 0_2] (the vector that (45) and (47) actually use) and "
        f"xi_6 read as z'' + g (see inc_xi6). With gamma_u as printed in (43) (g in entry 4), solving (45) puts "
        f"the equilibrium altitude at z = {offset} = {offset_num:.6g} m instead of 0. 'Locally' refers "
        f"to the region of Theorem 3 (refuted there).",
        where="Theorem 1",
    )


def _thm2(p: Params) -> Claim:
    d = derive()
    r = d.readings["flat"]
    e = sp.Matrix(sp.symbols("e0:8"))
    # Flat-reading error dynamics under (60): e' = A e - B K e + B [x_d'''', z_d''''] (xi_d' = A xi_d + B ref4).
    edot = r.A * e - r.B * (d.K * e) + r.B * d.ref4
    residual = sp.simplify(edot - (r.A - r.B * d.K) * e)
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
        r"\dot e = (A - BK) e + B\,[x_d^{(4)}, z_d^{(4)}]^T",
        f"Derived error dynamics: e' = (A - BK) e + B [x_d'''', z_d'''']: the extra term is "
        f"{residual.T.tolist()[0]}, "
        f"so the error converges to 0 only under assumption (55) xi_d' = A xi_d, i.e. x_d'''' = z_d'''' = 0 "
        f"(polynomial references of degree <= 3); with the fourth derivatives fed forward it converges for any "
        f"smooth reference. Checked on a circle (R = {radius:g} m, omega = {omega:g} rad/s): predicted steady x-error "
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
            cx = _counterexample(p, numeric.hover_state(p), numeric.hover_reference(-1.0, 1.5), 25.0, "eq87",
                                 "the paper's Section 4 scenario flown with the printed law (87)")
            lit = simulate(p, numeric.hover_state(p), numeric.hover_reference(-1.0, 1.5), 25.0,
                           control=printed_law("eq24+eq87"))
            detail += (
                " The printed E^-1 has +J cos(theta)/u in row 2, column 1; eq (21) (confirmed) has -J cos(theta)/u. "
                "Flying the paper's own Section 4 scenario with (87) as printed: "
                + (f"the thrust reaches u = 0 at t = {cx['t_fail']} s." if cx["singularity_reached"]
                   else "no singularity in 25 s.")
                + " With (24) as printed feeding (87): "
                + (f"u = 0 at t = {lit.t_singular:.6g} s." if lit.singular else "no singularity in 25 s.")
            )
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
    obs = _section4(p)
    for o in obs:
        claims[o.id] = o
    eq_ids = sorted((k for k in claims if k.startswith("eq")), key=equation_number)
    order = [*eq_ids, "cor1", "cor2", "thm1", "thm2", "thm3", "thm4", "inc_xi6", *(o.id for o in obs)]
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



