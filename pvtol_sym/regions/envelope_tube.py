"""Tubes along a reference: initial tracking errors from which every limit holds for the whole reference.

With the fourth-derivative feed-forward the flat error obeys ``e' = A_cl e`` along any smooth reference, while
the physical quantities see the reference: ``a = a_d(t) + (e_4, e_5)``, ``j = j_d(t) + (e_6, e_7)``,
``v = v_d(t) - K e``. With rational bounds over all time ``A >= sup |x_d''|``, ``Z <= inf z_d''``,
``A_d >= sup |(x_d'', z_d'')|``, ``J_d >= sup |j_d|``, ``V_d >= sup |v_d|`` (:func:`reference_bounds`: the
sinusoids' amplitudes for the circle and the figure-eight; for the transition, exact rational interval
arithmetic of the smoothstep's derivatives on 1024 subintervals of [0, 1] -- no sampling) the limits hold when

* ``-e_5 <= g + Z - u_min/m`` and ``+-e_4 - t e_5 <= t (g + Z) - A`` (support function, exact),
* ``|(e_4, e_5 + g)| <= R - A_d`` (S-lemma, exact),
* ``(V_d + n_v)/a_lo + (J_d + n_j)^2 / a_lo^2 <= tau_max/J`` and ``(J_d + n_j)/a_lo <= omega_max`` with
  rationals ``n_v^2 I - K G K^T >= 0``, ``n_j^2 I - G_jj >= 0``, ``(g + Z - a_lo)^2 >= G_55``.

The ellipsoid's shape is the hover envelope's volume-optimal one; only the level is chosen for the tube.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np
import numpy.typing as npt

from pvtol_sym.core import exact
from pvtol_sym.core.errors import InputError, SolverError
from pvtol_sym.core.limits import ActuatorLimits
from pvtol_sym.core.params import Params
from pvtol_sym.regions import envelope as en
from pvtol_sym.regions import envelope_certificate as ec

__all__ = [
    "ReferenceBounds", "TubeCertificate", "check_tube", "reference_bounds", "tube_certificate", "validate_tube",
]

Array = npt.NDArray[np.float64]
_SMOOTHSTEP9 = [0, 0, 0, 0, 0, 126, -420, 540, -315, 70]


@dataclass(frozen=True)
class ReferenceBounds:
    """Rational bounds over all time on the reference's derivatives (see the module docstring)."""

    ax: Fraction
    z_lo: Fraction
    acc: Fraction
    jerk: Fraction
    snap: Fraction
    source: str

    def as_json(self) -> dict[str, object]:
        return {k: float(getattr(self, k)) for k in ("ax", "z_lo", "acc", "jerk", "snap")} | {"source": self.source}


def _poly_sup(coeffs: list[Fraction], pieces: int = 1024) -> Fraction:
    """A rational upper bound of ``max |p(tau)|`` on [0, 1]: exact interval Horner on ``pieces`` subintervals."""
    best = Fraction(0)
    for i in range(pieces):
        lo, hi = Fraction(i, pieces), Fraction(i + 1, pieces)
        a, b = Fraction(0), Fraction(0)
        for c in reversed(coeffs):  # [a, b] * [lo, hi] + c, with lo >= 0
            prods = (a * lo, a * hi, b * lo, b * hi)
            a, b = min(prods) + c, max(prods) + c
        best = max(best, abs(a), abs(b))
    return best


def _deriv(coeffs: list[Fraction]) -> list[Fraction]:
    return [k * c for k, c in enumerate(coeffs)][1:]


def reference_bounds(ref: Any) -> ReferenceBounds:
    """Bounds for :class:`pvtol_sym.sim.trajectories` references (SetPoint, Circle, FigureEight, Transition)."""
    from pvtol_sym.sim import trajectories as tr

    f = exact.frac_from_float
    zero = Fraction(0)
    if isinstance(ref, tr.SetPoint):
        return ReferenceBounds(zero, zero, zero, zero, zero, "set-point: all derivatives zero")
    if isinstance(ref, tr.Circle):
        r, w = f(ref.radius), f(ref.omega)
        return ReferenceBounds(r * w**2, -r * w**2, r * w**2, r * w**3, r * w**4,
                               "circle: |q_d^(k)| = R w^k exactly")
    if isinstance(ref, tr.FigureEight):
        ax_, az_, w = f(ref.amplitude[0]), f(ref.amplitude[1]), f(ref.omega)
        w2 = 2 * w
        return ReferenceBounds(ax_ * w**2, -az_ * w2**2, ax_ * w**2 + az_ * w2**2, ax_ * w**3 + az_ * w2**3,
                               ax_ * w**4 + az_ * w2**4, "figure-eight: amplitudes A w^k, triangle inequality")
    if isinstance(ref, tr.Transition):
        d = f(ref.duration)
        dqx = abs(f(ref.end[0]) - f(ref.start[0]))
        dqz = abs(f(ref.end[1]) - f(ref.start[1]))
        c = [Fraction(x) for x in _SMOOTHSTEP9]
        sups = []
        for _k in range(4):
            c = _deriv(c)
            sups.append(_poly_sup(c))
        m2, m3, m4 = sups[1] / d**2, sups[2] / d**3, sups[3] / d**4
        return ReferenceBounds(m2 * dqx, -m2 * dqz, m2 * (dqx + dqz), m3 * (dqx + dqz), m4 * (dqx + dqz),
                               "transition: interval Horner of the smoothstep derivatives on 1024 pieces")
    raise InputError(f"no rigorous bounds for reference {type(ref).__name__}")


def _problem(p: Params, lim: ActuatorLimits, rb: ReferenceBounds) -> tuple[ec.ExactProblem, Fraction]:
    """The hover problem with the reference's bounds folded into the linear limits and the ceiling."""
    base = ec.exact_problem(p, lim)
    g = base.g
    lin = []
    for name, c, b in base.linear:
        if name.startswith("thrust floor"):
            lin.append((name, c, b + rb.z_lo))
        else:  # tilt: t (g + Z) - A, with t = -c_5
            lin.append((name, c, -c[ec.IX_AZ] * (g + rb.z_lo) - rb.ax))
    ceiling = None
    if base.ceiling_sq is not None:
        r = Fraction(math.isqrt(int(base.ceiling_sq * 10**24)), 10**12)  # a rational <= sqrt(R^2)
        ceiling = (r - rb.acc) ** 2 if r > rb.acc else Fraction(0)
    prob = ec.ExactProblem(base.a, base.k, lin, g, ceiling, None, None)
    return prob, g + rb.z_lo


@dataclass
class TubeCertificate:
    """A tube certificate (in memory): ``P``, level, witnesses, and its exact check."""

    reference: str
    bounds: ReferenceBounds
    pm: exact.Matrix
    level: Fraction
    witnesses: dict[str, Fraction | None]
    ball_radius_squared: Fraction
    check: ec.EnvelopeCheck

    def as_json(self) -> dict[str, object]:
        return {"reference": self.reference, "bounds": self.bounds.as_json(), "level": float(self.level),
                "ball_radius": math.sqrt(float(self.ball_radius_squared)), "verified": self.check.verified,
                "checks": self.check.as_dict()["checks"]}


def check_tube(
    p: Params, lim: ActuatorLimits, rb: ReferenceBounds, pm: exact.Matrix, level: Fraction,
    wit: dict[str, Fraction | None], r2: Fraction,
) -> ec.EnvelopeCheck:
    """Every exact check of the module docstring (``r2``: the claimed inscribed ball radius squared)."""
    prob, gz = _problem(p, lim, rb)
    res = ec.check_quadratic(prob, pm, level, wit, r2)
    if not res.verified:
        return res
    base = ec.exact_problem(p, lim)
    if base.torque_accel is None and base.rate is None:
        return res
    a_lo, nv, nj = wit.get("accel_lower"), wit.get("snap_norm"), wit.get("jerk_norm")
    y5 = exact.solve(pm, ec._unit(ec.IX_AZ))
    ok_a = a_lo is not None and 0 < a_lo < gz and (gz - a_lo) ** 2 >= level * y5[ec.IX_AZ]
    res.add("z'' + g >= a_lo along the reference: (g + Z - a_lo)^2 >= G_55", ok_a)
    yj = ec.inverse_columns(pm, [ec._unit(ec.IX_JX), ec._unit(ec.IX_JZ)])
    mj = [[level * yj[c][r] for c in range(2)] for r in (ec.IX_JX, ec.IX_JZ)]
    ok_j = nj is not None and nj >= 0 and ec._psd2(nj * nj, mj)
    res.add("|e_j| <= n_j on the set", ok_j)
    if base.torque_accel is not None:
        yk = ec.inverse_columns(pm, base.k)
        mk = [[level * ec._dot(base.k[r], yk[c]) for c in range(2)] for r in range(2)]
        ok_v = nv is not None and nv >= 0 and ec._psd2(nv * nv, mk)
        res.add("|K e| <= n_v on the set", ok_v)
        ok_t = bool(ok_a and ok_j and ok_v) and a_lo is not None and nv is not None and nj is not None and (
            (rb.snap + nv) / a_lo + (rb.jerk + nj) ** 2 / a_lo**2 <= base.torque_accel)
        res.add("torque: (V_d + n_v)/a_lo + (J_d + n_j)^2/a_lo^2 <= tau_max/J", ok_t)
    if base.rate is not None:
        ok_r = bool(ok_a and ok_j) and a_lo is not None and nj is not None and (rb.jerk + nj) / a_lo <= base.rate
        res.add("rate: (J_d + n_j)/a_lo <= omega_max", ok_r)
    return res


def _up(x: float) -> Fraction:
    return en._round_up(x)


def tube_certificate(p: Params, lim: ActuatorLimits, ref: Any, hover_cert: dict[str, Any]) -> TubeCertificate:
    """The largest level of the hover volume ellipsoid's shape that passes :func:`check_tube` for ``ref``."""
    from scipy.optimize import brentq

    rb = reference_bounds(ref)
    pq = [[Fraction(x) for x in row] for row in hover_cert["P"]]
    pf = np.array([[float(x) for x in row] for row in pq])
    h = np.linalg.inv(pf)
    prob, gz = _problem(p, lim, rb)
    levels = []
    for _, c, b in prob.linear:
        if b <= 0:
            raise SolverError(f"the reference alone violates a limit (margin {float(b):.4g}); no tube")
        cf = np.array([float(x) for x in c])
        levels.append(float(b) ** 2 / float(cf @ h @ cf))
    if prob.ceiling_sq is not None:
        # |(e4, e5 + g)| <= |(e4, e5)| + g: a conservative level for the ceiling (the S-lemma then passes)
        r_eff = math.sqrt(float(prob.ceiling_sq))
        if r_eff <= p.g:
            raise SolverError("the reference alone uses the whole thrust ceiling; no tube")
        levels.append((r_eff - p.g) ** 2 / float(np.max(np.linalg.eigvalsh(h[4:6, 4:6]))))
    base = ec.exact_problem(p, lim)
    kf = np.array([[float(x) for x in row] for row in base.k])
    kv = float(np.max(np.linalg.eigvalsh(kf @ h @ kf.T)))
    kj = float(np.max(np.linalg.eigvalsh(h[6:8, 6:8])))
    T = None if base.torque_accel is None else float(base.torque_accel)
    w = None if base.rate is None else float(base.rate)
    if T is not None or w is not None:
        def slack(level: float) -> float:
            amin = float(gz) - math.sqrt(level * h[5, 5])
            if amin <= 0:
                return -1.0
            s = math.inf
            if T is not None:
                jerk = float(rb.jerk) + math.sqrt(level * kj)
                s = T - (float(rb.snap) + math.sqrt(level * kv)) / amin - jerk**2 / amin**2
            if w is not None:
                s = min(s, w - (float(rb.jerk) + math.sqrt(level * kj)) / amin)
            return s

        if slack(0.0) <= 0:
            raise SolverError("the reference alone uses the whole torque/rate budget; no tube")
        hi = float(gz) ** 2 / h[5, 5] * (1 - 1e-12)
        levels.append(hi if slack(hi) > 0 else brentq(slack, 0.0, hi, xtol=1e-14, rtol=1e-13))
    lev = min(levels) * (1 - 1e-8)
    res = None
    for _ in range(8):
        level = ec._round_down(Fraction(lev))
        wit: dict[str, Fraction | None] = {"s_lemma_multiplier": None, "accel_lower": None,
                                           "snap_norm": None, "jerk_norm": None}
        lv = float(level)
        if prob.ceiling_sq is not None:
            wit["s_lemma_multiplier"] = _ceiling(pf, lv, float(prob.ceiling_sq), p.g)
        wit["accel_lower"] = ec._round_down(Fraction(float(gz) - math.sqrt(lv * h[5, 5]) * (1 + 1e-9)))
        wit["jerk_norm"] = _up(math.sqrt(lv * kj) * (1 + 1e-9))
        wit["snap_norm"] = _up(math.sqrt(lv * kv) * (1 + 1e-9))
        r2 = ec._round_down(Fraction(lv / float(np.max(np.linalg.eigvalsh(pf))) * (1 - 1e-9)))
        res = check_tube(p, lim, rb, pq, level, wit, r2)
        if res.verified:
            return TubeCertificate(ref.describe(), rb, pq, level, wit, r2, res)
        lev *= 1 - 1e-5
    assert res is not None
    raise SolverError(f"no tube level passed the exact check: failed {'; '.join(res.failed)}")


def _ceiling(pf: Array, level: float, r2: float, g: float) -> Fraction:
    from scipy.optimize import minimize_scalar

    def mat(lam: float) -> Array:
        m = np.zeros((9, 9))
        m[:8, :8] = lam * pf
        m[4, 4] -= 1
        m[5, 5] -= 1
        m[5, 8] = m[8, 5] = -g
        m[8, 8] = r2 - g * g - lam * level
        return m

    opt = minimize_scalar(lambda s: -float(np.min(np.linalg.eigvalsh(mat(math.exp(s))))), bounds=(-10, 10),
                          method="bounded")
    return exact.round_fraction(math.exp(float(opt.x)), 12)


def validate_tube(
    p: Params, lim: ActuatorLimits, tc: TubeCertificate, ref: Any, n: int = 1000, scale: float = 1.0,
    t_final: float = 40.0, seed: int = 11,
) -> dict[str, float | int]:
    """Start on the reference plus boundary errors of the tube, fly the reference, monitor the limits."""
    from pvtol_sym.dynamics.numeric import flat_state_inverse

    pm = np.array([[float(x) for x in row] for row in tc.pm])
    rng = np.random.default_rng(seed)
    lchol = np.linalg.cholesky(np.linalg.inv(pm) * float(tc.level))
    w = rng.standard_normal((n, 8))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    e = scale * w @ lchol.T
    s0 = flat_state_inverse(p, np.asarray(ref(0.0))[:8] + e)
    mon = en.monitor(p, lim, s0, t_final, reference=ref)
    return {"n": n, "scale": scale, "reached": int(np.count_nonzero(mon.reached())), "max_use": float(np.max(mon.peak))}
