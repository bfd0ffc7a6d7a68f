"""Closed-loop simulation of the extended PVTOL under the linearising controller.

Integration is scipy's ``solve_ivp`` (DOP853, rtol = atol = 1e-10 by default: the closed loop is smooth and
non-stiff, and these tolerances keep the flat-coordinate error of the paper's scenario below 1e-8, far under
anything the claims compare). A terminal event stops the run when the thrust magnitude falls to ``u_eps``:
past that the feedback divides by a vanishing ``u`` and a solver would return garbage, not a trajectory.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.integrate import solve_ivp

from pvtol_sym import numeric
from pvtol_sym.params import Params

__all__ = ["Reference", "SimResult", "constant_reference", "simulate"]

Array = npt.NDArray[np.float64]
#: A reference is a function of time returning the 10-vector of eq (23) order plus fourth derivatives.
Reference = Callable[[float], Array]

RTOL = 1e-10
ATOL = 1e-10


def constant_reference(r: npt.ArrayLike) -> Reference:
    """Wrap a fixed 10-vector as a :data:`Reference`."""
    vec = np.array(r, dtype=float)
    if vec.shape != (10,):
        raise ValueError(f"reference must have 10 entries, got shape {vec.shape}")
    return lambda t: vec


@dataclass(frozen=True)
class SimResult:
    """A closed-loop run.

    Attributes
    ----------
    t : (N,) array
        Times [s], on the requested output grid, ending at the singularity if one was hit.
    states : (N, 8) array
        ``[x, x', z, z', theta, theta', u, u']`` at ``t``.
    inputs : (N, 2) array
        ``[u'', tau]`` applied at ``t``.
    refs : (N, 10) array
        The reference at ``t``.
    flat : (N, 8) array
        Flat states ``xi`` (eq 23) along the run.
    singular : bool
        True if the run stopped because ``|u|`` reached ``u_eps``.
    t_singular : float or None
        Time of that event.
    state_singular : (8,) array or None
        State at that event.
    """

    t: Array
    states: Array
    inputs: Array
    refs: Array
    flat: Array
    singular: bool
    t_singular: float | None
    state_singular: Array | None
    u_eps: float

    def summary(self) -> str:
        if self.singular:
            assert self.state_singular is not None
            return (
                f"stopped at the singularity: t = {self.t_singular:.6g} s, |u| = {abs(self.state_singular[6]):.3g} N "
                f"(u_eps = {self.u_eps:.3g} N)"
            )
        return f"ran to t = {self.t[-1]:.6g} s; thrust stayed above u_eps = {self.u_eps:.3g} N"


def simulate(
    p: Params,
    s0: npt.ArrayLike,
    reference: Reference | npt.ArrayLike,
    t_final: float = 25.0,
    *,
    dt: float = 0.01,
    feedforward: bool = True,
    u_eps: float | None = None,
    rtol: float = RTOL,
    atol: float = ATOL,
    control: Callable[[Params, Array, Array], Array] | None = None,
) -> SimResult:
    """Integrate the closed loop from ``s0`` over ``[0, t_final]``.

    Parameters
    ----------
    p : Params
    s0 : (8,) array
        Initial extended state.
    reference : Reference or (10,) array
        Desired flat outputs and derivatives.
    t_final, dt : float
        Horizon and output spacing [s].
    feedforward : bool
        Add the reference's fourth derivatives to ``u_l`` (the paper's law omits them).
    u_eps : float, optional
        Thrust magnitude treated as the singularity; default ``1e-6 m g``.
    control : callable, optional
        ``control(p, s, r) -> [u'', tau]``; default the corrected law of :func:`pvtol_sym.numeric.control`.
        Used to fly the paper's printed (incorrect) law.
    """
    s0 = np.asarray(s0, dtype=float)
    if s0.shape != (8,) or not np.all(np.isfinite(s0)):
        raise ValueError("initial state must be 8 finite numbers [x, x', z, z', theta, theta', u, u']")
    ref: Reference = reference if callable(reference) else constant_reference(reference)
    eps = 1e-6 * p.hover_thrust if u_eps is None else float(u_eps)
    if abs(s0[6]) <= eps:
        raise ValueError(f"initial thrust |u(0)| = {abs(s0[6]):.3g} N is at the singularity (u_eps = {eps:.3g} N)")

    def law(s: Array, r: Array) -> Array:
        if control is not None:
            return np.asarray(control(p, s, r), dtype=float)
        return numeric.control(p, s, r, feedforward)

    def rhs(t: float, s: Array) -> Array:
        return numeric.dynamics(p, s, law(s, ref(t)))

    sign = float(np.sign(s0[6]))

    def near_zero(t: float, s: Array) -> float:
        # Signed, not |u|: u can pass through zero within one step, and |u| - eps would not change sign.
        return sign * s[6] - eps

    near_zero.terminal = True  # type: ignore[attr-defined]
    near_zero.direction = -1  # type: ignore[attr-defined]

    n = round(t_final / dt)
    grid = np.linspace(0.0, t_final, n + 1)
    sol = solve_ivp(rhs, (0.0, t_final), s0, method="DOP853", t_eval=grid, events=near_zero, rtol=rtol, atol=atol)
    t = sol.t
    states = sol.y.T
    singular = sol.status == 1 and len(sol.t_events[0]) > 0
    t_sing = float(sol.t_events[0][0]) if singular else None
    s_sing = np.asarray(sol.y_events[0][0], dtype=float) if singular else None
    if singular:
        assert t_sing is not None and s_sing is not None
        t = np.append(t, t_sing)
        states = np.vstack([states, s_sing])
    refs = np.array([ref(float(ti)) for ti in t])
    inputs = np.array([law(si, ri) for si, ri in zip(states, refs, strict=True)])
    return SimResult(t, states, inputs, refs, numeric.flat_state(p, states), singular, t_sing, s_sing, eps)
