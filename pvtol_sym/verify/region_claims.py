"""Verdicts on the paper's regions: Theorems 3-4, eqs (76), (80), (82), and the statements that lean on them.

The exact limit and the optimised counterexamples come from :mod:`pvtol_sym.regions.linear`; each counterexample is
replayed in the nonlinear closed loop before anything is called refuted.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import scipy.linalg as sla
import sympy as sp

from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import numeric
from pvtol_sym.regions import linear
from pvtol_sym.regions.ball import ball_verdict
from pvtol_sym.sim.replay import replay_record
from pvtol_sym.sim.simulate import simulate
from pvtol_sym.symbolic.derivation import derive
from pvtol_sym.symbolic.model import g, m
from pvtol_sym.symbolic.paper import PrintedEquation
from pvtol_sym.verify.record import Claim, equation_claim, format_poles

__all__ = ["eq80_claim", "reference_claim", "region_claims", "translation_claim"]

Array = npt.NDArray[np.float64]


def region_claims(p: Params, eq76: PrintedEquation, eq82: PrintedEquation) -> list[Claim]:
    """eq82 (the set at t = 0), thm3/thm4 (invariance of the balls (76), (82)) against the exact limit, and eq76."""
    c, b = linear.thrust_constraint(p, 0.0)
    lim = linear.exact_limit(p)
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
    out.append(equation_claim(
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
            f"pvtol_sym.regions.linear.exact_limit); the claimed radius is {radius:.6g} "
            f"({radius / exact_radius:.4g} x the limit)"
            + (" at the paper's hover reference." if thm == "thm4" else ".")
        )
        verdict = ball_verdict(p, radius)
        cx = None
        refuted = False
        if verdict.inside is False:
            ce = verdict.counterexample
            assert ce is not None
            e0 = np.array(ce.e0, dtype=float)
            s0 = numeric.hover_initial_state(p, e0, x_d=float(ref[0]), z_d=float(ref[1]))
            # None: the best start with u(0) > 0 peaks below the limit (the ball leaves O_inf only elsewhere)
            t_lin = (f"{ce.t_violation:.6g} s" if ce.t_violation is not None
                     else f"no time: its output peaks at {ce.peak_output / ce.b:.6g} of the limit")
            cx = replay_record(p, s0, ref, 25.0, "corrected",
                                 f"initial altitude error {np.round(e0, 6).tolist()} (norm {ce.norm:.6g} < "
                                 f"{radius:.6g}), translation at rest, theta(0) = 0; the linear error dynamics reach "
                                 f"z'' = -g at t = {t_lin}")
            refuted = bool(cx["singularity_reached"])
            detail = (
                f"{limit} Counterexample found by maximising the overshoot over the starts of norm {ce.norm:.6g} "
                f"that are upright with u(0) > 0 (pvtol_sym.regions.ball.ball_verdict); replayed in "
                f"the nonlinear closed loop (control law {law_eq} in its corrected form): "
                + (f"the thrust reaches the singularity at t = {cx['t_fail']} s (linear prediction {t_lin})."
                   if refuted else "the thrust did not reach the singularity in 25 s.")
                + " The proof's flaw is eq (80): a level set of V_alt bounds ||e(t)|| by sqrt(lambda_max/lambda_min)"
                  " ||e_0||, not by ||e_0||, so the norm of the error can grow."
            )
            status = "refuted" if refuted else "unverified"
        elif verdict.inside is True:
            detail = f"{limit} Every trajectory from the claimed ball keeps the thrust positive for these gains."
            status = "confirmed"
        else:
            proof = _no_overshoot(p) if thm == "thm3" else None
            if proof is not None and proof["verified"]:
                detail = (f"{limit} The claimed radius g lies inside the certified bracket of r*, and r* = g exactly: "
                          f"{proof['detail']}. So every trajectory from the open ball of radius g keeps "
                          f"z'' + g > 0, hence u > 0, for these gains (the proof's own step (80) is still wrong).")
                status = "confirmed"
            else:
                why = f" ({proof['detail']})" if proof is not None else ""
                detail = (f"{limit} The claimed radius lies inside the certified bracket of r*: floating point cannot "
                          f"decide, and no exact argument settled it{why}. Nothing was replayed: no counterexample.")
                status = "unverified"
        out.append(Claim(
            thm, "theorem", status,
            rf"\text{{Theorem {3 if thm == 'thm3' else 4}: region (" + eqno + r") avoids } u = 0",
            f"exact limit radius {exact_radius:.9g} vs claimed {radius:.6g}",
            detail, cx if refuted else None, "Theorem 3" if thm == "thm3" else "Theorem 4",
        ))
    out.append(_eq76_claim(p, eq76, out[-2], instant_radius, exact_radius))
    return out


def _no_overshoot(p: Params) -> dict[str, object]:
    """The exact no-overshoot proof for the altitude gains (cached on disk: a function of the gains and the code)."""
    from pvtol_sym.symbolic.cache import cached
    from pvtol_sym.verify.no_overshoot import prove_no_overshoot

    def compute() -> dict[str, object]:
        r = prove_no_overshoot(p)
        return {"verified": r.verified, "detail": r.detail}

    return dict(cached(f"no_overshoot:{[float(k).hex() for k in p.k_alt]}", compute,
                       ("pvtol_sym.verify.no_overshoot", "pvtol_sym.verify.region_claims")))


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
    return equation_claim(
        eq76, thm3.status,
        rf"\text{{largest admissible ball radius}} = {exact_radius:.9g}\ \text{{vs}}\ g = {p.g:g}",
        f"(76) is the region Theorem 3 claims; its verdict is Theorem 3's ({thm3.status}): "
        + {"refuted": "trajectories from inside it reach u = 0 (counterexample below, replayed in the nonlinear loop).",
           "confirmed": "every trajectory from inside it keeps u > 0 (exact proof under thm3).",
           }.get(thm3.status, "not decided (see thm3); no counterexample.")
        + f" Only as a condition at t = 0, in the "
        f"error coordinates of eq (49), does it keep u != 0 (distance from the origin to z'' = -g: "
        f"{instant_radius:.6g} {'>=' if at_t0 else '<'} g). Read literally with xi_alt of the shifted state "
        f"(xi_alt,3 = z'' + g), Omega even contains the singular state xi_alt = 0 (u = {u_at_zero:g}) and leaves "
        f"the hover equilibrium (norm {hover_norm:g} = g) outside.",
        thm3.counterexample,
    )


def eq80_claim(p: Params, eq80: PrintedEquation, thm3: Claim) -> Claim:
    """(80)-(81) bound ||xi_alt(t)|| by ||xi_alt,0||; that needs sup_t ||exp(A_cl t)|| <= 1."""
    a = linear.closed_loop(p)
    ts = np.linspace(0.0, 30.0, 3001)
    # exp(A t_k) = exp(A dt)^k: one expm and 3000 4x4 products (A is Hurwitz, so the powers do not blow up)
    step = sla.expm(a * (ts[1] - ts[0]))
    mats = np.empty((ts.size, 4, 4))
    mats[0] = np.eye(4)
    for k in range(1, ts.size):
        mats[k] = mats[k - 1] @ step
    norms = np.linalg.norm(mats, ord=2, axis=(1, 2)).tolist()
    i = int(np.argmax(norms))
    pl = sla.solve_continuous_lyapunov(a.T, -np.eye(4))  # P A + A^T P = -I, eq (39) with Q = I
    ev = np.linalg.eigvalsh(pl)
    cx = thm3.counterexample
    e0 = None
    if cx is not None:
        s0 = np.array(cx["initial_state"], dtype=float)
        e0 = numeric.flat_state(p, s0)[1::2] - np.array(cx["reference"], dtype=float)[1:8:2]
    if e0 is None:  # no counterexample: illustrate with the worst start on the sphere of radius g
        e0 = linear.worst_initial_error(p, p.g)[0]
        start = "for the worst start of norm g"
    else:
        start = "for thm3's start"
    v0 = float(e0 @ pl @ e0)
    lam_bound = float(ev[-1] * e0 @ e0)
    grows = norms[i] > 1.0
    return equation_claim(
        # refuted needs a replayed counterexample; without one the wrong bound is a correction (the missing factor)
        eq80, ("refuted" if cx is not None else "corrected") if grows else "confirmed",
        rf"\sup_t \|e^{{A_{{cl}} t}}\|_2 = {norms[i]:.6g}\ (t = {ts[i]:.4g}\,\mathrm{{s}})",
        f"The first inequality holds (V_alt decreases, V_alt(0) <= lambda_max ||xi_0||^2); the second, "
        f"lambda_max ||xi_0||^2 <= V(xi, t), cannot hold for all t since V -> 0 ({start}: V(0) = {v0:.6g}, "
        f"lambda_max ||xi_0||^2 = {lam_bound:.6g}). What (81) needs is ||xi_alt(t)|| <= ||xi_alt,0||, i.e. "
        f"sup_t ||exp(A_cl t)||_2 <= 1; it is {norms[i]:.6g} at t = {ts[i]:.4g} s (grid of 3001 points on [0, 30] s), "
        f"so the error norm can grow by that factor; the correct bound from the Lyapunov function is "
        f"sqrt(lambda_max/lambda_min) = {np.sqrt(ev[-1] / ev[0]):.6g} (Q = I). "
        + ("Counterexample: thm3's." if grows and thm3.counterexample else
           "The step is wrong as an argument even where the ball happens to be admissible (thm3: "
           f"{thm3.status})." if grows else ""),
        cx if grows else None,
    )


def translation_claim(p: Params, thm3: Claim) -> Claim:
    """Section 3.4 and Conclusions: the translation dynamics stay globally asymptotically stable."""
    from pvtol_sym.symbolic.cache import cached

    def compute() -> list[list[int]]:
        d = derive()
        r = d.readings["flat"]
        acl = r.A - r.B * d.K
        return [[i + 1, j + 1] for i in range(0, 8, 2) for j in range(1, 8, 2) if acl[i, j] != 0 or acl[j, i] != 0]

    coupled = [tuple(c) for c in cached("translation:coupling", compute, ("pvtol_sym.verify.region_claims",))]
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
        f"{'none' if decoupled else coupled}), and the translation poles are {format_poles(poles)}: the translation "
        f"error obeys a Hurwitz linear system, but only while the feedback exists, i.e. u != 0 (det E = u/J), and "
        f"the singular set {{u = 0}} = {{x'' = 0, z'' = -g}} involves the translation state. An altitude-only "
        f"condition (z'' + g > 0 for all t) is sufficient for it; without one the run ends at u = 0 (thm3), where "
        f"tau = J(...)/u is undefined. Global asymptotic stability of the translation holds only under that condition.",
        where="Section 3.4, Conclusions",
    )


def reference_claim(p: Params) -> Claim:
    """Conclusions: the size of the region depends on xi_d, which can be chosen to make it bigger."""
    gain = linear.exact_limit(p).peak.gain
    accel = 2.0  # a reference climbing with constant z_d'' = 2 m/s^2 (cubic in t, so (55) holds)
    radius = (p.g + accel) / gain  # z'' + g > 0 is e_3 > -(g + z_d'') in the error coordinates
    e_dir, _ = linear.worst_initial_error(p, 1.0)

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

