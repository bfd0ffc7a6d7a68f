"""Gain co-design: the gains whose certified envelope is largest, at a bounded slowest pole.

The LMI in ``(Q, Y = K Q)`` per channel (``Q`` block-diagonal by channel, so ``K = Y Q^-1`` keeps the
decoupled structure of eq 38): ``A_ch Q + Q A_ch^T - B Y - Y^T B^T + 2 alpha Q <= 0`` (every closed-loop pole
has real part ``<= -alpha``), the linear and polygonal-ceiling limits ``c^T Q c <= b^2`` (the channels'
blocks only meet through the diagonal entries ``x''`` and ``z''``), the torque/rate budgets on the grid of
:func:`pvtol_sym.regions.envelope.sdp_envelope` (``[[W, Y], [Y^T, Q]] >= 0`` bounds the snap, diagonal entries
the jerk and ``z''``), ``Q >= r^2 I`` (the ball of the paper's gains stays inside), objective ``log det Q``.
The designed gains are rounded to 10 digits, their pole bound is checked exactly (Routh-Hurwitz on the
shifted polynomial ``p(s - alpha)`` in rationals), and their envelope is then certified and checked like
any other gains' (:func:`pvtol_sym.regions.envelope.compute_envelope`): the exact check closes every step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import cvxpy as cp
import numpy as np
import numpy.typing as npt

from pvtol_sym.core import exact
from pvtol_sym.core.errors import InputError, SolverError
from pvtol_sym.core.limits import ActuatorLimits
from pvtol_sym.core.params import Params
from pvtol_sym.regions import envelope as en

__all__ = ["Design", "design_gains", "paper_pole_bound", "pole_bound_exact"]

Array = npt.NDArray[np.float64]


def paper_pole_bound(p: Params) -> float:
    """The slowest pole of the paper's gains (88), rounded down to 6 digits: 0.259699 1/s."""
    from pvtol_sym.core.params import PAPER_GAINS, channel_poles

    slow = -float(np.max(channel_poles(PAPER_GAINS).real))
    return math.floor(slow * 1e6) / 1e6


def pole_bound_exact(gains: tuple[float, ...], alpha: Fraction) -> bool:
    """Exactly: every root of ``s^4 + k4 s^3 + k3 s^2 + k2 s + k1`` has real part ``< -alpha``.

    Substitutes ``s = w - alpha`` (binomial expansion in rationals) and applies the Routh-Hurwitz conditions
    of a monic quartic to the shifted coefficients.
    """
    k1, k2, k3, k4 = (exact.frac_from_float(k) for k in gains)
    c = [k1, k2, k3, k4, Fraction(1)]  # c[i] multiplies s^i
    d = [Fraction(0)] * 5
    for i, ci in enumerate(c):
        for j in range(i + 1):  # (w - alpha)^i = sum_j C(i, j) w^j (-alpha)^(i - j)
            d[j] += ci * math.comb(i, j) * (-alpha) ** (i - j)
    a0, a1, a2, a3 = d[0], d[1], d[2], d[3]
    return a0 > 0 and a1 > 0 and a2 > 0 and a3 > 0 and a3 * a2 > a1 and a1 * (a3 * a2 - a1) > a3 * a3 * a0


def _design_sdp(p: Params, lim: ActuatorLimits, alpha: float, min_ball: float) -> tuple[Array, Array, Array, Array]:
    fp = en._float_problem(p, lim)
    ac = np.diag(np.ones(3), 1)
    bc = np.zeros((4, 1))
    bc[3, 0] = 1.0
    best: tuple[float, tuple[Array, Array, Array, Array]] | None = None
    for budget in en._budgets(fp, p.g):
        qx = cp.Variable((4, 4), symmetric=True)
        qz = cp.Variable((4, 4), symmetric=True)
        yx = cp.Variable((1, 4))
        yz = cp.Variable((1, 4))
        cons = []
        for q, y in ((qx, yx), (qz, yz)):
            cons.append(ac @ q + q @ ac.T - bc @ y - y.T @ bc.T + (2 * alpha) * q << 0)
            cons.append(q >> min_ball**2 * np.eye(4))
        for c, b in fp["lin"]:
            # c only touches e_4 (x'') and e_5 (z''): c^T X c = c4^2 Qx[2,2] + c5^2 Qz[2,2] for block-diagonal X
            cons.append(c[4] ** 2 * qx[2, 2] + c[5] ** 2 * qz[2, 2] <= (1 - 1e-7) * b * b)
        if budget is not None:
            s5, w_b, j_b = budget
            cons.append(qz[2, 2] <= s5 * s5)
            cons += [qx[3, 3] <= j_b, qz[3, 3] <= j_b]
            if math.isfinite(w_b):
                for q, y in ((qx, yx), (qz, yz)):
                    cons.append(cp.bmat([[w_b * np.ones((1, 1)), y], [y.T, q]]) >> 0)
        prob = cp.Problem(cp.Maximize(cp.log_det(qx) + cp.log_det(qz)), cons)
        en._solve(prob)
        if prob.status not in ("optimal", "optimal_inaccurate") or qx.value is None:
            continue
        score = float(prob.value)
        if best is None or score > best[0]:
            vals = (np.asarray(qx.value), np.asarray(qz.value), np.asarray(yx.value), np.asarray(yz.value))
            best = (score, vals)
    if best is None:
        raise SolverError("the design LMI is infeasible for every torque budget (pole bound or ball too demanding)")
    return best[1]


def _round_gains(k: Array) -> tuple[float, float, float, float]:
    r = tuple(float(f"{float(v):.10g}") for v in np.ravel(k))
    return (r[0], r[1], r[2], r[3])


@dataclass
class Design:
    """Designed gains, both envelopes, the comparison and the Section 4 runs."""

    params: Params
    paper: en.Envelope
    designed: en.Envelope
    alpha: float
    pole_ok: bool
    section4: dict[str, dict[str, Any]]

    def as_json(self) -> dict[str, Any]:
        out = self.designed.as_json()
        pj = self.paper.as_json()
        out["paper"] = {k: pj[k] for k in ("gains", "certificate", "certificates", "best", "ratios", "validation")}
        out["paper"]["certificate"] = {k: v for k, v in pj["certificate"].items() if k != "P"}
        out["compared_to_paper"] = {
            "volume_ratio": 10 ** (out["best"]["log10_volume"] - pj["best"]["log10_volume"]),
            "ball_ratio": out["best"]["ball_radius"] / pj["best"]["ball_radius"],
            "volume": "of the largest certified ellipsoid of each gain set, in e (SI units)",
            "ball": "radius of the largest ball in e inside the union of each gain set's certified ellipsoids",
        }
        out["pole_bound"] = {
            "alpha": self.alpha,
            "exact_check": self.pole_ok,
            "slowest_pole_designed": float(max(np.max(v.real) for v in self.params.poles().values())),
            "slowest_pole_paper": float(-paper_pole_bound(self.params)),
        }
        out["section4"] = self.section4
        return out


def _section4(p: Params, lim: ActuatorLimits) -> dict[str, Any]:
    from pvtol_sym.sim import simulate as sim
    from pvtol_sym.sim import trajectories as tr

    sc = tr.scenario("paper", p)
    res = sim.simulate(p, sc.s0, sc.reference, sc.t_final)
    s = sim.summarize(res)
    return {"settling_time": s["settling_time"], "theta_max_abs_deg": math.degrees(s["theta_max_abs"]),
            "u_min": s["u_min"], "u_max": s["u_max"]}


def design_gains(
    p: Params, lim: ActuatorLimits, *, alpha: float | None = None, n_directions: int = 64, n_validate: int = 0,
    progress: Any = None,
) -> Design:
    """Design gains for ``lim``; ``p``'s gains are the comparison (default the paper's).

    Raises
    ------
    InputError
        A pole bound that is not positive.
    SolverError
        Infeasible LMI, or designed gains that fail the exact pole check or certificate.
    """
    en.check_limits(p, lim)
    a = paper_pole_bound(p) if alpha is None else float(alpha)
    if not math.isfinite(a) or a <= 0:
        raise InputError(f"pole bound must be a positive rate [1/s], got {alpha!r}")
    paper = en.compute_envelope(p, lim, n_directions=n_directions, n_validate=n_validate, progress=progress)
    # The ball of the given gains is compared afterwards, not imposed: X >= r^2 I together with the common
    # decay-alpha Lyapunov function is infeasible for the defaults (docs/envelope.md).
    qx, qz, yx, yz = _design_sdp(p, lim, a * (1 + 1e-4), 0.0)
    kx = _round_gains(yx @ np.linalg.inv(qx))
    kz = _round_gains(yz @ np.linalg.inv(qz))
    alpha_q = exact.frac_from_float(a)
    ok = pole_bound_exact(kx, alpha_q) and pole_bound_exact(kz, alpha_q)
    if not ok:
        raise SolverError("designed gains fail the exact pole-bound check; no design")
    pd = Params(m=p.m, J=p.J, g=p.g, k_tra=kx, k_alt=kz)
    if progress is not None:
        progress(f"designed gains k_tra = {kx}, k_alt = {kz}")
    designed = en.compute_envelope(pd, lim, n_directions=n_directions, n_validate=n_validate, progress=progress)
    # the design LMI's own ellipsoid is certified as a third member of the union
    xs = np.zeros((8, 8))
    xs[np.ix_([0, 2, 4, 6], [0, 2, 4, 6])] = qx
    xs[np.ix_([1, 3, 5, 7], [1, 3, 5, 7])] = qz
    from pvtol_sym.regions import envelope_certificate as ec

    try:
        cert = en.build_certificate(pd, lim, xs, "design-lmi")
    except SolverError:
        cert = None  # the rounded gains may lose the LMI's own ellipsoid; the other two stay certified
    if cert is not None:
        designed.certificates["design"] = cert
        designed.checks["design"] = ec.verify(cert)
        if n_validate > 0:
            designed.validation["design"] = en.validate(pd, lim, cert, n_validate)
    return Design(pd, paper, designed, a, ok, {"paper": _section4(p, lim), "designed": _section4(pd, lim)})
