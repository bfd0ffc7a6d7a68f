"""The altitude error subsystem and the thrust constraint that keeps it away from the singularity.

With a constant reference (``z_d'' = 0``) the altitude error ``e = [z - z_d, z' - z_d', z'', z''']`` obeys
``e' = A_cl e`` exactly under the linearising feedback. Because ``(x'', z'' + g) = (u/m)(-sin th, cos th)``
(eq 24), ``u >= u cos(th) = m (z'' + g)`` whenever ``u > 0``; and u cannot reach zero while ``z'' + g > 0``.
So ``e_3 >= u_min/m - g`` along the whole trajectory is sufficient for ``u >= u_min`` (and for u = 0 never
being reached when ``u_min = 0``): a single half-space ``c^T e <= b`` with ``c = -e_3``, ``b = g - u_min/m``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.linalg as sla
from scipy.optimize import minimize_scalar

from pvtol_sym.params import Params, channel_matrix

__all__ = ["Peak", "closed_loop", "peak_output_gain", "thrust_constraint", "worst_initial_error"]

Array = npt.NDArray[np.float64]


def closed_loop(p: Params) -> Array:
    """``A_alt - B_alt K_2`` for the altitude gains."""
    return channel_matrix(p.k_alt)


def thrust_constraint(p: Params, u_min: float = 0.0) -> tuple[Array, float]:
    """``(c, b)`` such that ``c^T e <= b`` at every instant implies ``u >= u_min`` (see the module docstring)."""
    if not np.isfinite(u_min) or u_min < 0 or u_min >= p.hover_thrust:
        raise ValueError(f"u_min must lie in [0, m g) = [0, {p.hover_thrust:g}), got {u_min!r}")
    return np.array([0.0, 0.0, -1.0, 0.0]), p.g - u_min / p.m


@dataclass(frozen=True)
class Peak:
    """``sup_t ||c^T exp(A t)||_2`` and where it is reached."""

    gain: float
    t: float
    direction: Array  # unit initial error that reaches the peak: exp(A t)^T c / ||.||


def peak_output_gain(a: Array, c: Array, t_max: float | None = None, n_grid: int = 4001) -> Peak:
    """Largest output gain over time of ``e' = A e``, ``y = c^T e``, from a unit initial error.

    A grid over ``[0, t_max]`` (default: ten times the slowest time constant) locates the peak and a bounded
    scalar search refines it. Past ``t_max`` the gain is below ``||c|| * cond * exp(-alpha t_max)`` which, for
    the default horizon, is far below 1, so the peak is inside the grid.
    """
    alpha = -float(np.max(np.linalg.eigvals(a).real))
    if alpha <= 0:
        raise ValueError("closed loop is not Hurwitz")
    horizon = 10.0 * max(1.0, 1.0 / alpha) if t_max is None else t_max
    ts = np.linspace(0.0, horizon, n_grid)
    step = sla.expm(a * (ts[1] - ts[0]))
    row = np.asarray(c, dtype=float).copy()
    gains = np.empty(n_grid)
    for i in range(n_grid):
        gains[i] = np.linalg.norm(row)
        row = row @ step
    i = int(np.argmax(gains))
    lo, hi = ts[max(i - 1, 0)], ts[min(i + 1, n_grid - 1)]

    def neg(t: float) -> float:
        return -float(np.linalg.norm(c @ sla.expm(a * t)))

    best_t, best = ts[i], gains[i]
    if hi > lo:
        res = minimize_scalar(neg, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
        if -res.fun > best:
            best_t, best = float(res.x), -float(res.fun)
    v = sla.expm(a.T * best_t) @ c
    return Peak(float(best), float(best_t), v / np.linalg.norm(v))


def worst_initial_error(p: Params, radius: float, u_min: float = 0.0) -> tuple[Array, Peak]:
    """The initial altitude error of norm ``radius`` that pushes ``c^T e(t)`` highest (towards ``u = u_min``).

    Maximising ``c^T exp(A t) e0`` over the ball gives ``e0 = radius * exp(A t)^T c / ||.||`` at the peak time.
    """
    c, _ = thrust_constraint(p, u_min)
    peak = peak_output_gain(closed_loop(p), c)
    return radius * peak.direction, peak
