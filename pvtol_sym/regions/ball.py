"""Is a ball of initial altitude errors admissible? Decided on the exact limit, with an optimised counterexample.

A ball ``||e|| < radius`` lies inside ``O_inf`` exactly when ``radius <= r*`` (the exact limit of
:mod:`pvtol_sym.regions.linear`); the decision uses its certified bracket. When it is not admissible, the start
of norm ``0.99 radius`` that drives the thrust furthest towards ``u_min`` is found in closed form along the
peak-time direction. :mod:`pvtol_sym.verify.paper_regions` applies this to the paper's radii (76), (82).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import numpy.typing as npt
import scipy.linalg as sla
from scipy.optimize import minimize_scalar

from pvtol_sym.core.params import Params
from pvtol_sym.regions.linear import closed_loop, exact_limit, first_violation_time, output_rows, thrust_constraint
from pvtol_sym.sim.replay import replay_altitude_error

__all__ = ["BallCounterexample", "BallVerdict", "ball_verdict"]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class BallCounterexample:
    """A start inside the ball whose thrust reaches ``u_min`` (linear prediction, optionally replayed).

    ``t_violation`` is None when the linear prediction from ``e0`` never reaches the limit: the ball leaves
    ``O_inf``, but the best start found among those with ``u(0) > 0`` peaks below ``b`` (``peak_output < b``), so
    it is no counterexample, which callers must say.
    """

    e0: tuple[float, ...]
    norm: float
    t_peak: float
    peak_output: float
    b: float
    t_violation: float | None
    u0: float
    du0: float
    #: The replay record of :class:`pvtol_sym.sim.replay.Replay` (replayable by ``simulate --counterexample``).
    nonlinear_replay: dict[str, object] | None = None


@dataclass(frozen=True)
class BallVerdict:
    """Whether ``||e|| < radius`` lies inside the exact limit ``O_inf`` (None: within the certified bracket)."""

    inside: bool | None
    radius: float
    exact_limit_radius: float
    exact_limit_bracket: tuple[float, float]
    ratio: float
    u_min: float
    counterexample: BallCounterexample | None = None

    def as_json(self) -> dict[str, object]:
        out: dict[str, object] = {k: v for k, v in asdict(self).items() if k != "counterexample"}
        out["exact_limit_bracket"] = list(self.exact_limit_bracket)
        if self.counterexample is not None:
            ce = asdict(self.counterexample)
            ce["e0"] = list(self.counterexample.e0)
            if ce["nonlinear_replay"] is None:
                del ce["nonlinear_replay"]
            out["counterexample"] = ce
        return out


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


def ball_verdict(
    p: Params,
    radius: float,
    u_min: float = 0.0,
    shrink: float = 0.99,
    floor_margin: float = 0.01,
    replay: bool = False,
) -> BallVerdict:
    """Does the ball ``||e|| < radius`` lie inside ``O_inf``? With an optimised counterexample when it does not.

    The counterexample maximises the peak of ``c^T exp(A t) e0`` (towards ``u = u_min``) over initial errors of
    norm ``shrink * radius`` (strictly inside the claimed ball) that are physically realisable with
    ``theta(0) = 0`` and the x channel at rest: ``e_3 >= -(1 - floor_margin) g`` so that ``u(0) = m (g + e_3) > 0``.
    ``t_violation`` is the predicted first time ``c^T e = b`` (for ``u_min = 0`` the time at which ``u = 0``:
    with ``x'' = 0`` the constraint is exact).

    Parameters
    ----------
    p : Params
    radius : float
        The ball's radius (flat altitude-error units).
    u_min : float
        Thrust floor [N].
    shrink, floor_margin : float
        Where the counterexample is sought (see above).
    replay : bool
        Also fly the counterexample in the nonlinear closed loop (:func:`pvtol_sym.sim.replay.replay_altitude_error`).

    Returns
    -------
    BallVerdict
        ``inside`` is decided on the certified bracket of the exact limit: True if ``radius <= radius_lower``,
        False if ``radius > radius_upper``, None in between.
    """
    r = float(radius)
    if not math.isfinite(r) or r <= 0:
        raise ValueError(f"radius must be positive and finite, got {radius!r}")
    lim = exact_limit(p, u_min)
    base = {"radius": r, "exact_limit_radius": lim.radius, "exact_limit_bracket": (lim.radius_lower, lim.radius_upper),
            "ratio": r / lim.radius, "u_min": float(u_min)}
    if r <= lim.radius_lower:
        return BallVerdict(inside=True, **base)  # type: ignore[arg-type]
    if r <= lim.radius_upper:
        # Inside the certified bracket of r*: floating point cannot decide (e.g. radius == r* exactly).
        return BallVerdict(inside=None, **base)  # type: ignore[arg-type]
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
    replayed = None
    if replay:
        what = f"altitude error {np.round(e0, 6).tolist()}, x channel at rest, theta(0) = 0"
        replayed = replay_altitude_error(p, e0, u_min).record(what)
    ce = BallCounterexample(
        e0=tuple(float(x) for x in e0),
        norm=float(np.linalg.norm(e0)),
        t_peak=t_star,
        peak_output=peak_val,
        b=b,
        t_violation=first_violation_time(p, e0, u_min),
        u0=p.m * (p.g + float(e0[2])),
        du0=p.m * float(e0[3]),
        nonlinear_replay=replayed,
    )
    return BallVerdict(inside=False, counterexample=ce, **base)  # type: ignore[arg-type]
