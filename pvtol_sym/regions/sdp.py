"""Quadratic certificates by semidefinite programming, and the paper's Lyapunov construction (39).

SDPs in ``X = level P^-1`` (the ellipsoid ``{e^T X^-1 e <= 1}``), all subject to invariance
``A X + X A^T + 2 beta X <= -eta X`` and containment ``c^T X c <= b^2``: ``ball`` maximises ``t`` with
``X >= t I``, ``volume`` maximises ``log det X``, ``direction`` maximises ``s`` with ``s d`` in the ellipsoid.
They run in the normalised error ``e / b`` with Clarabel, SCS as the fallback; ``eta`` and ``Q >= eps I``
leave room for the rounding that :mod:`pvtol_sym.regions.certificates` then checks exactly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import cvxpy as cp
import numpy as np
import numpy.typing as npt
import scipy.linalg as sla

from pvtol_sym.core.errors import InputError, SolverError
from pvtol_sym.core.params import Params
from pvtol_sym.regions import linear

Array = npt.NDArray[np.float64]

__all__ = [
    "ETA",
    "OBJECTIVES",
    "check_decay",
    "lyapunov_p",
    "sdp_quadratic",
]

OBJECTIVES = ("ball", "volume", "direction")
#: Invariance margin of the SDPs (relative, normalised coordinates): room for the exact check after rounding.
ETA = 1e-6


def lyapunov_p(p: Params, q: npt.ArrayLike | None = None) -> Array:
    """``P`` with ``A_cl^T P + P A_cl = -Q`` (eq 39; default ``Q = I``)."""
    a = linear.closed_loop(p)
    qm = np.eye(4) if q is None else np.asarray(q, dtype=float)
    if qm.shape != (4, 4) or not np.allclose(qm, qm.T) or np.min(np.linalg.eigvalsh(qm)) <= 0:
        raise InputError("Q must be a symmetric positive definite 4x4 matrix")
    pm = sla.solve_continuous_lyapunov(a.T, -qm)
    return 0.5 * (pm + pm.T)


def check_decay(p: Params, decay: float) -> float:
    d = float(decay)
    slowest = -float(np.max(np.linalg.eigvals(linear.closed_loop(p)).real))
    if not math.isfinite(d) or d < 0:
        raise InputError(f"decay rate must be >= 0, got {decay!r}")
    if d >= slowest:
        raise InputError(
            f"decay rate {d:g} is infeasible: the slowest closed-loop pole has real part {-slowest:.6g} 1/s"
        )
    return d


def sdp_quadratic(
    p: Params,
    objective: str = "ball",
    u_min: float = 0.0,
    direction: Sequence[float] | None = None,
    decay: float = 0.0,
    solver: str | None = None,
) -> tuple[Array, str]:
    """Solve one quadratic SDP; returns ``(P, solver)`` with ``P = X^-1`` in ``e`` coordinates (level 1).

    Raises
    ------
    InputError
        Unknown objective, bad direction or infeasible decay rate.
    SolverError
        A solver that does not reach optimality, or a singular ellipsoid.
    """
    if objective not in OBJECTIVES:
        raise InputError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    beta = check_decay(p, decay)
    a = linear.closed_loop(p)
    c, b = linear.thrust_constraint(p, u_min)
    x = cp.Variable((4, 4), symmetric=True)
    cons = [
        a @ x + x @ a.T + (2 * beta + ETA) * x << 0,
        c @ x @ c <= 1.0 - 1e-7,
        x >> 1e-9 * np.eye(4),
    ]
    if objective == "ball":
        t = cp.Variable()
        cons.append(x >> t * np.eye(4))
        goal: Any = cp.Maximize(t)
    elif objective == "volume":
        goal = cp.Maximize(cp.log_det(x))
    else:
        if direction is None:
            raise InputError("objective 'direction' needs --direction a,b,c,d")
        dvec = np.asarray(direction, dtype=float)
        if dvec.shape != (4,) or not np.all(np.isfinite(dvec)) or not np.any(dvec):
            raise InputError("direction must be 4 finite numbers, not all zero")
        dvec = dvec / np.linalg.norm(dvec)
        s = cp.Variable()
        cons.append(cp.bmat([[np.ones((1, 1)), s * dvec[None, :]], [s * dvec[:, None], x]]) >> 0)
        goal = cp.Maximize(s)
    prob = cp.Problem(goal, cons)
    from pvtol_sym.regions.sos import _solve

    used, _ = _solve(prob, solver)
    if x.value is None:
        raise SolverError(f"quadratic SDP ({objective}) returned no solution")
    xv = 0.5 * (np.asarray(x.value) + np.asarray(x.value).T) * b * b
    if np.min(np.linalg.eigvalsh(xv)) <= 0:
        raise SolverError(f"quadratic SDP ({objective}) returned a singular ellipsoid; no certificate")
    return np.linalg.inv(xv), used
