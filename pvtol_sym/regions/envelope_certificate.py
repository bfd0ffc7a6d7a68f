"""Envelope certificates: an invariant ellipsoid of flat errors inside every actuator limit, checked exactly.

A certificate claims that ``S = {e : e^T P e <= level}`` (8 flat error states, eq 23 order, constant
reference) is invariant under ``e' = A_cl e`` and that every state of ``S`` satisfies every limit of
:class:`pvtol_sym.core.limits.ActuatorLimits`. Inside ``S`` no limit is active, so the linearisation is exact,
the error really obeys ``e' = A_cl e`` and the claim holds for the nonlinear vehicle for all future time.
With ``G = level P^-1`` (the shape matrix; computed exactly) the checks are, in rational arithmetic only:

``P positive definite``, ``A^T P + P A negative definite``
    LDL^T pivots of ``P`` and of ``-(A^T P + P A)``.
linear limits ``c^T e <= b`` (thrust floor, the two tilt half-spaces)
    ``b > 0`` and ``c^T G c < b^2`` (the exact support function of the ellipsoid, squared).
thrust ceiling ``x''^2 + (z'' + g)^2 <= R^2``, ``R = u_max / m``
    S-lemma: with the recorded multiplier ``lambda >= 0`` the 9x9 matrix
    ``[[lambda P - D, -g d], [-g d^T, R^2 - g^2 - lambda level]]`` is positive definite (``D`` selects
    ``e_4, e_5``, ``d`` is the unit vector of ``e_5``), i.e. ``R^2 - |a|^2 >= lambda (level - e^T P e)``.
torque ``|tau| <= tau_max`` and rate ``|theta'| <= omega_max``
    from ``|theta''| <= |v| / a_lo + |j|^2 / a_lo^2`` and ``|theta'| <= |j| / a_lo``
    (:mod:`pvtol_sym.regions.envelope_constraints`) with three recorded rationals checked exactly:
    ``a_lo > 0`` with ``(g - a_lo)^2 >= G_55`` (so ``z'' + g >= a_lo`` on ``S``), and ``beta_v``, ``beta_j``
    with ``beta I - M`` positive semidefinite for the 2x2 matrices ``M = K G K^T`` (snap ``v = -K e``) and
    ``M = G[6:8, 6:8]`` (jerk). Then ``sqrt(beta_v)/a_lo + beta_j/a_lo^2 <= tau_max/J`` is decided by squaring.
ball
    ``level I - r^2 P`` positive definite for the recorded ``r^2``.

The tilt bound ``tan(theta_max)`` is replaced by a rational lower bound ``t`` (the Taylor partial sums
``sin x >= x - x^3/3! + ... - x^15/15!`` and ``cos x <= 1 - x^2/2! + ... + x^16/16!`` for ``x >= 0``, rounded
down to 12 digits), so ``|x''| <= t (z'' + g)`` implies the tilt limit. Everything derived (``A_cl``, the
linear constraints, ``t``) is recomputed from the recorded parameters and limits; a mismatch, a malformed
field or a float/exact disagreement makes the file *unreadable* (:class:`EnvelopeFormatError`, exit 2); a
well-formed file whose mathematics fails is *not verified* (exit 1, naming the check).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from pvtol_sym.core import exact
from pvtol_sym.core.errors import InputError
from pvtol_sym.core.limits import ActuatorLimits
from pvtol_sym.core.params import Params
from pvtol_sym.regions.checks import CheckResult

__all__ = [
    "COORDINATES",
    "FORMAT",
    "VERSION",
    "EnvelopeCheck",
    "EnvelopeFormatError",
    "ExactProblem",
    "closed_loop_exact",
    "exact_problem",
    "linear_constraints",
    "tan_lower",
    "verify",
]

FORMAT = "pvtol-sym envelope certificate"
VERSION = 1
COORDINATES = "e = xi - xi_d = [x, z, x', z', x'', z'', x''', z'''] errors (eq 23 order), constant reference"
N = 8
IX_AX, IX_AZ, IX_JX, IX_JZ = 4, 5, 6, 7
LIMIT_NAMES = ("thrust_min", "thrust_max", "tilt_max", "torque_max", "rate_max")


class EnvelopeFormatError(InputError):
    """The file is not a readable, self-consistent envelope certificate (exit status 2)."""


#: The envelope's checks have the same record as every certificate's.
EnvelopeCheck = CheckResult


# --- the exact problem data, derived from parameters and limits -------------------------------------------------


def _fr(x: float) -> Fraction:
    return exact.frac_from_float(float(x))


def _round_down(x: Fraction, digits: int = 12) -> Fraction:
    q = exact.round_fraction(float(x), digits)
    while q > x:
        q = exact.round_fraction(float(q) * (1 - 10.0 ** (1 - digits)), digits)
    return q


def tan_lower(theta: Fraction) -> Fraction:
    """A rational ``t <= tan(theta)`` for ``0 < theta < pi/2`` (Taylor bounds, rounded down to 12 digits)."""
    if not 0 < theta < Fraction(157, 100):
        raise ValueError("tilt must lie in (0, 1.57) rad")
    x2 = theta * theta
    sin_lo, term = Fraction(0), theta
    for k in range(8):  # x - x^3/3! + ... - x^15/15!: ends on a negative term, a lower bound for x >= 0
        sin_lo += term if k % 2 == 0 else -term
        term = term * x2 / ((2 * k + 2) * (2 * k + 3))
    cos_hi, term = Fraction(0), Fraction(1)
    for k in range(9):  # 1 - x^2/2! + ... + x^16/16!: ends on a positive term, an upper bound
        cos_hi += term if k % 2 == 0 else -term
        term = term * x2 / ((2 * k + 1) * (2 * k + 2))
    if cos_hi <= 0 or sin_lo <= 0:
        raise ValueError("tilt too close to 90 degrees for the Taylor bound")
    return _round_down(sin_lo / cos_hi)


def closed_loop_exact(p: Params) -> exact.Matrix:
    """``A_cl`` (8x8, eq 23 order) with the gains' exact binary values."""
    a: exact.Matrix = [[Fraction(0)] * N for _ in range(N)]
    for i in range(6):
        a[i][i + 2] = Fraction(1)
    for j, k in enumerate(p.k_tra):
        a[6][2 * j] = -_fr(k)
    for j, k in enumerate(p.k_alt):
        a[7][2 * j + 1] = -_fr(k)
    return a


def _unit(i: int, s: Fraction = Fraction(1)) -> list[Fraction]:
    return [s if j == i else Fraction(0) for j in range(N)]


def linear_constraints(p: Params, lim: ActuatorLimits) -> list[tuple[str, list[Fraction], Fraction]]:
    """The linear limits as ``(name, c, b)`` with ``c^T e <= b`` (exact rationals)."""
    m, g = _fr(p.m), _fr(p.g)
    out: list[tuple[str, list[Fraction], Fraction]] = []
    floor = Fraction(0) if lim.thrust_min is None else _fr(lim.thrust_min)
    # z'' + g >= u_min / m  <=>  -e_5 <= g - u_min/m  (also keeps u > 0 when no floor is given)
    out.append(("thrust floor: z'' + g >= u_min/m", _unit(IX_AZ, Fraction(-1)), g - floor / m))
    if lim.tilt_max is not None:
        t = tan_lower(_fr(lim.tilt_max))
        for sign, label in ((1, "+"), (-1, "-")):
            c = _unit(IX_AX, Fraction(sign))
            c[IX_AZ] = -t
            out.append((f"tilt {label}: {label}x'' <= t (z'' + g)", c, t * g))
    return out


@dataclass(frozen=True)
class ExactProblem:
    """Everything the checks need, exact: ``A_cl``, the snap gain ``K``, the limits' rationals."""

    a: exact.Matrix
    k: list[list[Fraction]]
    linear: list[tuple[str, list[Fraction], Fraction]]
    g: Fraction
    ceiling_sq: Fraction | None
    torque_accel: Fraction | None
    rate: Fraction | None


def exact_problem(p: Params, lim: ActuatorLimits) -> ExactProblem:
    """Derive the exact problem data from parameters and limits."""
    a = closed_loop_exact(p)
    k = [[-x for x in a[6]], [-x for x in a[7]]]
    ceiling = None if lim.thrust_max is None else (_fr(lim.thrust_max) / _fr(p.m)) ** 2
    torque = None if lim.torque_max is None else _fr(lim.torque_max) / _fr(p.J)
    rate = None if lim.rate_max is None else _fr(lim.rate_max)
    return ExactProblem(a, k, linear_constraints(p, lim), _fr(p.g), ceiling, torque, rate)


# --- checking ---------------------------------------------------------------------------------------------------


def _dot(u: Sequence[Fraction], w: Sequence[Fraction]) -> Fraction:
    return sum((x * y for x, y in zip(u, w, strict=True)), Fraction(0))


def inverse_columns(pm: exact.Matrix, cols: Sequence[Sequence[Fraction]]) -> list[list[Fraction]]:
    """``P^-1 c`` for each ``c`` (exact)."""
    return [exact.solve(pm, list(c)) for c in cols]


def _psd2(beta: Fraction, m: Sequence[Sequence[Fraction]]) -> bool:
    """``beta I - M >= 0`` for a symmetric 2x2 ``M``, exactly."""
    d0, d1 = beta - m[0][0], beta - m[1][1]
    return d0 >= 0 and d1 >= 0 and d0 * d1 >= m[0][1] * m[1][0]


def check_quadratic(
    prob: ExactProblem, pm: exact.Matrix, level: Fraction, wit: dict[str, Fraction | None], r2: Fraction
) -> EnvelopeCheck:
    """Run every exact check of the module docstring on ``(P, level)`` and the witnesses."""
    res = EnvelopeCheck("quadratic")
    if not res.add("P symmetric", all(pm[i][j] == pm[j][i] for i in range(N) for j in range(N))):
        return res
    pd = exact.is_positive_definite(pm)
    if not res.add("P positive definite", pd, "all LDL^T pivots > 0" if pd else "a pivot is <= 0"):
        return res
    if not res.add("level > 0", level > 0):
        return res
    at = exact.mat_transpose(prob.a)
    lyap = exact.mat_add(exact.mat_mul(at, pm), exact.mat_mul(pm, prob.a))
    nd = exact.is_positive_definite(exact.mat_scale(Fraction(-1), lyap))
    res.add("A_cl^T P + P A_cl negative definite (invariance)", nd)
    for name, c, b in prob.linear:
        y = exact.solve(pm, c)
        s = level * _dot(c, y)
        # strict: with no thrust floor the half-space z'' + g >= 0 must not touch u = 0
        res.add(f"{name}: level c^T P^-1 c < b^2", b > 0 and s < b * b, f"{float(s) ** 0.5:.9g} < {float(b):.9g}")
    g = prob.g
    if prob.ceiling_sq is not None:
        lam = wit.get("s_lemma_multiplier")
        ok = False
        if lam is not None and lam >= 0:
            mm = [[lam * pm[i][j] for j in range(N)] + [Fraction(0)] for i in range(N)] + [[Fraction(0)] * (N + 1)]
            mm[IX_AX][IX_AX] -= 1
            mm[IX_AZ][IX_AZ] -= 1
            mm[IX_AZ][N] = mm[N][IX_AZ] = -g
            mm[N][N] = prob.ceiling_sq - g * g - lam * level
            ok = exact.is_positive_definite(mm)
        res.add("thrust ceiling: S-lemma matrix positive definite", ok, f"lambda = {lam}")
    need_accel = prob.torque_accel is not None or prob.rate is not None
    if need_accel:
        a_lo, bv, bj = wit.get("accel_lower"), wit.get("snap_bound_sq"), wit.get("jerk_bound_sq")
        y5 = exact.solve(pm, _unit(IX_AZ))
        g55 = level * y5[IX_AZ]
        ok_a = a_lo is not None and 0 < a_lo < g and (g - a_lo) ** 2 >= g55
        res.add("z'' + g >= a_lo on the set: (g - a_lo)^2 >= G_55", ok_a, f"a_lo = {a_lo}")
        yj = inverse_columns(pm, [_unit(IX_JX), _unit(IX_JZ)])
        mj = [[level * yj[c][r] for c in range(2)] for r in (IX_JX, IX_JZ)]
        ok_j = bj is not None and _psd2(bj, mj)
        res.add("|j|^2 <= beta_j on the set: beta_j I - G_jj >= 0", ok_j, f"beta_j = {bj}")
        if prob.torque_accel is not None:
            yk = inverse_columns(pm, prob.k)
            mk = [[level * _dot(prob.k[r], yk[c]) for c in range(2)] for r in range(2)]
            ok_v = bv is not None and _psd2(bv, mk)
            res.add("|v|^2 <= beta_v on the set: beta_v I - K G K^T >= 0", ok_v, f"beta_v = {bv}")
            ok_t = False
            if ok_a and ok_j and ok_v and a_lo is not None and bj is not None and bv is not None:
                rhs = prob.torque_accel - bj / (a_lo * a_lo)
                ok_t = rhs >= 0 and bv <= (rhs * a_lo) ** 2
            res.add("torque: sqrt(beta_v)/a_lo + beta_j/a_lo^2 <= tau_max/J", ok_t)
        if prob.rate is not None:
            ok_r = ok_a and ok_j and a_lo is not None and bj is not None and bj <= (prob.rate * a_lo) ** 2
            res.add("rate: sqrt(beta_j)/a_lo <= omega_max", bool(ok_r))
    shifted = [[level * (i == j) - r2 * pm[i][j] for j in range(N)] for i in range(N)]
    res.add("ball of radius^2 = ball_radius_squared inside", r2 > 0 and exact.is_positive_definite(shifted))
    return res


# --- reading a file ---------------------------------------------------------------------------------------------


def _get(d: Any, key: str, where: str = "certificate") -> Any:
    if not isinstance(d, dict) or key not in d:
        raise EnvelopeFormatError(f"{where}: missing field {key!r}")
    return d[key]


def _frac(text: Any, what: str) -> Fraction:
    try:
        return exact.parse_fraction(text, what)
    except (ValueError, ZeroDivisionError) as exc:
        raise EnvelopeFormatError(str(exc)) from None


def _number(d: Any, what: str) -> float:
    f = _get(d, "float", what)
    q = _frac(_get(d, "exact", what), what)
    if isinstance(f, bool) or not isinstance(f, int | float) or not math.isfinite(float(f)):
        raise EnvelopeFormatError(f"{what}: 'float' must be a finite number")
    if Fraction(float(f)) != q:
        raise EnvelopeFormatError(f"{what}: float {f!r} and exact {exact.format_fraction(q)} disagree (tampered?)")
    return float(f)


def _matrix(d: Any, n: int, what: str) -> exact.Matrix:
    if not isinstance(d, list) or len(d) != n or any(not isinstance(r, list) or len(r) != n for r in d):
        raise EnvelopeFormatError(f"{what}: expected a {n}x{n} array of rational strings")
    return [[_frac(x, f"{what}[{i}][{j}]") for j, x in enumerate(row)] for i, row in enumerate(d)]


def num(x: float) -> dict[str, object]:
    """The ``{"float", "exact"}`` record of a parameter."""
    return {"float": float(x), "exact": exact.format_fraction(_fr(x))}


def params_and_limits(cert: dict[str, Any]) -> tuple[Params, ActuatorLimits]:
    """Rebuild the validated parameters and limits a certificate was written for."""
    pd = _get(cert, "params")
    try:
        vals = {k: _number(_get(pd, k, "params"), f"params.{k}") for k in ("m", "J", "g")}
        gains = {}
        for ch in ("k_tra", "k_alt"):
            gl = _get(pd, ch, "params")
            if not isinstance(gl, list) or len(gl) != 4:
                raise EnvelopeFormatError(f"params.{ch}: expected 4 gains")
            gains[ch] = tuple(_number(x, f"params.{ch}[{i}]") for i, x in enumerate(gl))
        p = Params(m=vals["m"], J=vals["J"], g=vals["g"], k_tra=gains["k_tra"], k_alt=gains["k_alt"])  # type: ignore[arg-type]
        ld = _get(cert, "limits")
        lv = {}
        for name in LIMIT_NAMES:
            v = _get(ld, name, "limits")
            lv[name] = None if v is None else _number(v, f"limits.{name}")
        lim = ActuatorLimits(**lv)
    except EnvelopeFormatError:
        raise
    except InputError as exc:
        raise EnvelopeFormatError(f"certificate parameters or limits are invalid: {exc}") from None
    if lim.thrust_max is not None and lim.thrust_max <= p.hover_thrust:
        raise EnvelopeFormatError("limits.thrust_max must exceed the hover thrust m g")
    if lim.thrust_min is not None and lim.thrust_min >= p.hover_thrust:
        raise EnvelopeFormatError("limits.thrust_min must be below the hover thrust m g")
    return p, lim


def header(p: Params, lim: ActuatorLimits, method: str) -> dict[str, Any]:
    """The fields every envelope certificate records (parameters, limits, derived data for the reader)."""
    prob = exact_problem(p, lim)
    fs = exact.format_fraction
    return {
        "format": FORMAT,
        "version": VERSION,
        "kind": "quadratic",
        "method": method,
        "coordinates": COORDINATES,
        "params": {"m": num(p.m), "J": num(p.J), "g": num(p.g),
                   "k_tra": [num(k) for k in p.k_tra], "k_alt": [num(k) for k in p.k_alt]},
        "limits": {k: (None if v is None else num(v)) for k, v in lim.as_json().items()},
        "closed_loop": [[fs(x) for x in row] for row in prob.a],
        "linear_constraints": [{"name": n, "c": [fs(x) for x in c], "b": fs(b)} for n, c, b in prob.linear],
    }


WITNESS_NAMES = ("s_lemma_multiplier", "accel_lower", "snap_bound_sq", "jerk_bound_sq")


def verify(cert: dict[str, Any]) -> EnvelopeCheck:
    """Re-check an envelope certificate from scratch in exact arithmetic.

    Raises
    ------
    EnvelopeFormatError
        Malformed fields, or recorded derived data that does not follow from the parameters and limits.
    """
    if not isinstance(cert, dict) or cert.get("format") != FORMAT:
        raise EnvelopeFormatError(f"not a {FORMAT!r} file")
    if _get(cert, "version") != VERSION:
        raise EnvelopeFormatError(f"unsupported envelope certificate version {cert.get('version')!r}")
    if _get(cert, "kind") != "quadratic":
        raise EnvelopeFormatError(f"unknown envelope certificate kind {cert.get('kind')!r}")
    p, lim = params_and_limits(cert)
    prob = exact_problem(p, lim)
    fs = exact.format_fraction
    if _matrix(_get(cert, "closed_loop"), N, "closed_loop") != prob.a:
        raise EnvelopeFormatError("closed_loop does not match the gains in params: tampered?")
    lin = _get(cert, "linear_constraints")
    want = [{"name": n, "c": [fs(x) for x in c], "b": fs(b)} for n, c, b in prob.linear]
    if lin != want:
        raise EnvelopeFormatError("linear_constraints do not match those derived from params and limits: tampered?")
    pm = _matrix(_get(cert, "P"), N, "P")
    level = _frac(_get(cert, "level"), "level")
    r2 = _frac(_get(cert, "ball_radius_squared"), "ball_radius_squared")
    wd = _get(cert, "witnesses")
    wit: dict[str, Fraction | None] = {}
    for name in WITNESS_NAMES:
        v = _get(wd, name, "witnesses")
        wit[name] = None if v is None else _frac(v, f"witnesses.{name}")
    return check_quadratic(prob, pm, level, wit, r2)
