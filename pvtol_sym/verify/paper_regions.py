"""The paper's regions (76) and (82) against the exact limit, with optimised counterexamples.

A ball ``||e|| < radius`` of altitude errors is decided on the certified bracket of the exact limit of
:mod:`pvtol_sym.regions.linear`; when it is not admissible, the start of norm ``0.99 radius`` that drives the
thrust furthest towards ``u_min`` is found in closed form along the peak-time direction and replayed.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import scipy.linalg as sla
from scipy.optimize import minimize_scalar

from pvtol_sym.core.params import Params
from pvtol_sym.regions.analysis import RegionReport
from pvtol_sym.regions.linear import closed_loop, exact_limit, first_violation_time, output_rows, thrust_constraint
from pvtol_sym.verify.replay import replay_in_nonlinear_loop

Array = npt.NDArray[np.float64]

__all__ = [
    "attach_verdicts",
    "paper_claim_radii",
    "paper_region_verdict",
]

# --- the paper's regions -------------------------------------------------------------------------------


def paper_claim_radii(p: Params, u_d: float | None = None, theta_d: float = 0.0) -> dict[str, float]:
    """The radii the paper claims: (76) ``g`` and (82) ``|u_d cos(theta_d)/m + g|`` (= 2 g at hover)."""
    ud = p.hover_thrust if u_d is None else float(u_d)
    return {"eq76": p.g, "eq82": abs(ud * math.cos(theta_d) / p.m + p.g)}


def _max_over_ball_and_floor(w: Array, rho: float, floor: float) -> Array:
    """argmax of ``w . e`` over ``{||e|| <= rho, e_3 >= floor}`` (closed form; both constraints may be active)."""
    e = rho * w / np.linalg.norm(w)
    if e[2] >= floor or abs(floor) >= rho:
        return e
    rest = w.copy()
    rest[2] = 0.0
    if not np.any(rest):
        out = np.zeros_like(w)
        out[2] = floor
        return out
    out = rest / np.linalg.norm(rest) * math.sqrt(rho * rho - floor * floor)
    out[2] = floor
    return out


def paper_region_verdict(
    p: Params,
    radius: float,
    u_min: float = 0.0,
    shrink: float = 0.99,
    floor_margin: float = 0.01,
    replay: bool = False,
) -> dict[str, object]:
    """Does the ball ``||e|| < radius`` lie inside ``O_inf``? With an optimised counterexample when it does not.

    The counterexample maximises the peak of ``c^T exp(A t) e0`` (towards ``u = u_min``) over initial errors of
    norm ``shrink * radius`` (strictly inside the claimed ball) that are physically realisable with
    ``theta(0) = 0`` and the x channel at rest: ``e_3 >= -(1 - floor_margin) g`` so that ``u(0) = m (g + e_3) > 0``.
    ``t_violation`` is the predicted first time ``c^T e = b`` (for ``u_min = 0`` the time at which ``u = 0``:
    with ``x'' = 0`` the constraint is exact).

    Returns
    -------
    dict with ``inside`` (decided on the certified bracket: True if ``radius <= radius_lower``, False if
    ``radius > radius_upper``, None in between),
    ``radius``, ``exact_limit_radius``, ``exact_limit_bracket``, ``ratio`` (= radius / exact limit), and,
    when not inside, ``counterexample`` ``{"e0", "norm", "t_violation", "peak_output", "b", "u0", "du0"}``
    (plus ``nonlinear_replay`` from :func:`replay_in_nonlinear_loop` when ``replay``).
    """
    r = float(radius)
    if not math.isfinite(r) or r <= 0:
        raise ValueError(f"radius must be positive and finite, got {radius!r}")
    lim = exact_limit(p, u_min)
    out: dict[str, object] = {
        "radius": r,
        "exact_limit_radius": lim.radius,
        "exact_limit_bracket": [lim.radius_lower, lim.radius_upper],
        "ratio": r / lim.radius,
        "u_min": float(u_min),
    }
    if r <= lim.radius_lower:
        out["inside"] = True
        return out
    if r <= lim.radius_upper:
        # Inside the certified bracket of r*: floating point cannot decide (e.g. radius == r* exactly).
        out["inside"] = None
        return out
    out["inside"] = False
    c, b = thrust_constraint(p, u_min)
    a = closed_loop(p)
    rho = shrink * r
    floor = -(1.0 - floor_margin) * p.g

    def peak_for(t: float) -> tuple[float, Array]:
        w = sla.expm(a.T * t) @ c
        e = _max_over_ball_and_floor(w, rho, floor)
        return float(w @ e), e

    ts = np.linspace(0.0, max(lim.peak.horizon, 1.0), 2001)
    vals = [float(w @ _max_over_ball_and_floor(w, rho, floor)) for w in output_rows(a, c, ts)]
    i = int(np.argmax(vals))
    res = minimize_scalar(
        lambda t: -peak_for(t)[0], bounds=(ts[max(i - 1, 0)], ts[min(i + 1, ts.size - 1)]), method="bounded"
    )
    t_star = float(res.x) if -res.fun >= vals[i] else float(ts[i])
    peak_val, e0 = peak_for(t_star)
    ce: dict[str, object] = {
        "e0": [float(x) for x in e0],
        "norm": float(np.linalg.norm(e0)),
        "t_peak": t_star,
        "peak_output": peak_val,
        "b": b,
        "t_violation": first_violation_time(p, e0, u_min),
        "u0": p.m * (p.g + float(e0[2])),
        "du0": p.m * float(e0[3]),
    }
    if replay:
        ce["nonlinear_replay"] = replay_in_nonlinear_loop(p, e0, u_min)
    out["counterexample"] = ce
    return out


def attach_verdicts(rep: RegionReport) -> RegionReport:
    """Decide the paper's regions (76), (82) for a region report, with replayed counterexamples; returns ``rep``."""
    rep.claim_radii = paper_claim_radii(rep.params)
    for key, radius in rep.claim_radii.items():
        rep.verdicts[key] = paper_region_verdict(rep.params, radius, rep.u_min, replay=True)
    return rep
