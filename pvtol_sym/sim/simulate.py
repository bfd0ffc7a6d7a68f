"""Closed-loop simulation of the extended PVTOL under the linearising controller.

Integration is scipy's ``solve_ivp`` (DOP853, rtol = atol = 1e-10 by default: the closed loop is smooth and
non-stiff, and these tolerances keep the flat-coordinate error of the paper's scenario below 1e-8, far under
anything the claims compare). A terminal event stops the run when the thrust magnitude falls to ``u_eps``:
past that the feedback divides by a vanishing ``u`` and a solver would return garbage, not a trajectory.

Besides the integrator this module holds the run summaries (:func:`summarize`, :func:`settling_time`);
the replays of counterexamples are in :mod:`pvtol_sym.sim.replay`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from pvtol_sym.core.errors import InputError, SolverError
from pvtol_sym.core.limits import ActuatorLimits
from pvtol_sym.core.params import Params, channel_matrix
from pvtol_sym.dynamics import numeric
from pvtol_sym.sim.plant import Plant, control_law, control_law_trig, limit_violation, noise_normals, plant_rhs

__all__ = [
    "ATOL",
    "DECAY_FIT_SPAN",
    "LATE_WINDOW",
    "MAX_RHS_EVALS",
    "RTOL",
    "SETTLING_BAND",
    "SETTLING_NOISE",
    "Reference",
    "SimResult",
    "constant_reference",
    "settling_time",
    "simulate",
    "summarize",
    "summarize_plant",
]

Array = npt.NDArray[np.float64]
#: A reference is a function of time returning the 10-vector of eq (23) order plus fourth derivatives.
Reference = Callable[[float], Array]

RTOL = 1e-10
ATOL = 1e-10
#: Decay-rate fit window in units of the slowest time constant 1/alpha: from 4/alpha (the next pole's share
#: has shrunk; for eq 88 that is 15.4 s, where the -0.37 pole's term is down by exp(-0.11 * 15.4) ~ 0.18
#: relative to the slowest) to 14/alpha (53.9 s; the error is then ~1e-6 of its start, far above the
#: integrator's ~1e-9 noise).
DECAY_FIT_SPAN = (4.0, 14.0)
#: The last this many seconds of a run give the "late" error amplitude (at least one period of every scenario).
LATE_WINDOW = 20.0
#: Most right-hand-side evaluations of one run (about 1 min at ~0.1 ms each). DOP853 at rtol = atol = 1e-10
#: needs ~15 evaluations per unit of ``t_final * |fastest closed-loop pole|`` (measured: 13 for poles at -5
#: and -20, 21 for eq 88), so a run that would need more is refused before it starts, and one that needs
#: more than planned is stopped at this count.
MAX_RHS_EVALS = 500_000
#: Evaluations per unit of ``t_final * |fastest pole|`` in the up-front estimate (with 1000 for the start).
EVALS_PER_POLE_TIME = 15.0
#: Settling band: the position error must stay within this fraction of its peak (see :func:`settling_time`).
SETTLING_BAND = 0.02
#: Position errors below this fraction of the run's length scale (the largest reference or start position,
#: at least 1 m) are integrator noise (rtol = atol = 1e-10 leaves ~1e-9): a run whose error never leaves that
#: floor is "already settled", and no band is drawn below it.
SETTLING_NOISE = 1e-8


def constant_reference(r: npt.ArrayLike) -> Reference:
    """Wrap a fixed 10-vector as a :data:`Reference`."""
    vec = np.array(r, dtype=float)
    if vec.shape != (10,):
        raise InputError(f"reference must have 10 entries, got shape {vec.shape}")
    if not np.all(np.isfinite(vec)):
        raise InputError("reference must be 10 finite numbers")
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
    u_eps : float
        The thrust magnitude treated as the singularity [N].
    status : str
        ``"completed"``, ``"singular"`` or ``"solver failed: <message>"``.
    feedforward : bool
        Whether the reference's fourth derivatives were fed forward.
    dense : callable or None
        The solver's dense output ``t -> state`` over ``[0, t[-1]]`` (used to refine crossing times).
    reference : callable or None
        The reference function that was tracked.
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
    status: str = "completed"
    feedforward: bool = True
    dense: Callable[[float], Array] | None = field(default=None, repr=False, compare=False)
    reference: Reference | None = field(default=None, repr=False, compare=False)
    #: The mismatched plant flown (``None``: the controller's own model) and the first time a limit was hit.
    plant: Plant | None = field(default=None, repr=False, compare=False)
    t_limit: float | None = None

    @property
    def error(self) -> Array:
        """Flat tracking error ``xi - r[:8]`` at ``t`` (flat-state order)."""
        return self.flat - self.refs[:, :8]

    @property
    def distance_to_singularity(self) -> float:
        """Smallest ``|u|`` reached [N]: the distance, in thrust, to the singular set u = 0."""
        return float(np.min(np.abs(self.states[:, 6])))

    def summary(self) -> str:
        """One line: how the run ended, and the singularity event if there was one."""
        if self.singular:
            assert self.state_singular is not None and self.t_singular is not None
            s = self.state_singular
            return (
                f"stopped at the singularity: t = {self.t_singular:.6g} s, |u| = {abs(s[6]):.3g} N "
                f"(u_eps = {self.u_eps:.3g} N), state x = {s[0]:.4g} m, z = {s[2]:.4g} m, "
                f"theta = {s[4]:.4g} rad, theta' = {s[5]:.4g} rad/s, u' = {s[7]:.4g} N/s"
            )
        if self.status != "completed":
            return f"{self.status} at t = {self.t[-1]:.6g} s (min |u| = {self.distance_to_singularity:.3g} N)"
        return (
            f"ran to t = {self.t[-1]:.6g} s; thrust stayed above u_eps = {self.u_eps:.3g} N "
            f"(min |u| = {self.distance_to_singularity:.4g} N)"
        )


def _check_horizon(t_final: float, dt: float) -> tuple[float, float]:
    for name, v in (("t_final", t_final), ("dt", dt)):
        if not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
            raise InputError(f"{name} must be a positive finite number of seconds, got {v!r}")
    if dt > t_final:
        raise InputError(f"dt = {dt:g} s is longer than t_final = {t_final:g} s")
    if t_final / dt > 1e7:
        raise InputError(f"t_final / dt = {t_final / dt:.3g} output samples is more than 1e7; raise dt")
    return float(t_final), float(dt)


class _TooLong(Exception):
    def __init__(self, t: float) -> None:
        super().__init__(t)
        self.t = float(t)


def _fastest_pole(p: Params) -> float:
    """Largest ``|pole|`` of the two closed-loop channels [1/s] (the error dynamics are exactly linear)."""
    return max(float(np.max(np.abs(np.linalg.eigvals(channel_matrix(k))))) for k in (p.k_alt, p.k_tra))


def _reference_values(ref: Reference, t: Array) -> Array:
    evaluate = getattr(ref, "evaluate", None)
    if callable(evaluate):
        return np.asarray(evaluate(t), dtype=float)
    return np.array([ref(float(ti)) for ti in t], dtype=float).reshape(len(t), 10)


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
    plant: Plant | None = None,
) -> SimResult:
    """Integrate the closed loop from ``s0`` over ``[0, t_final]``.

    Parameters
    ----------
    p : Params
    s0 : (8,) array
        Initial extended state.
    reference : Reference or (10,) array
        Desired flat outputs and derivatives (a :class:`pvtol_sym.sim.trajectories.Trajectory` is a Reference).
    t_final, dt : float
        Horizon and output spacing [s].
    feedforward : bool
        Add the reference's fourth derivatives to ``u_l`` (the paper's law omits them).
    u_eps : float, optional
        Thrust magnitude treated as the singularity; default ``1e-6 m g``.
    rtol, atol : float
        DOP853 tolerances.
    control : callable, optional
        ``control(p, s, r) -> [u'', tau]``; default the corrected law of :func:`pvtol_sym.dynamics.numeric.control`.
        Used to fly the paper's printed (incorrect) law.
    plant : Plant, optional
        Fly a plant apart from the controller's model (:mod:`pvtol_sym.sim.plant`: mass, inertia, actuator
        limits, zero-order-hold sampling, noise, wind). With a control rate the integration runs piecewise
        between the sample instants; ``dense`` is then ``None``. Default: the controller's own model,
        continuous, unlimited (the code path above is unchanged).

    Returns
    -------
    SimResult
        Times, states, inputs and references on the output grid; if the thrust reached ``u_eps`` the run
        stops there (``singular`` is True, ``t_singular`` the time) and the event is the last sample.

    Raises
    ------
    InputError
        If ``s0`` is not 8 finite numbers, starts at the singularity, or the horizon is not valid.

    Examples
    --------
    The paper's Section 4 run: hover at the origin, step to the set-point (-1, 1.5) m.

    >>> p = Params()
    >>> s0 = [0, 0, 0, 0, 0, 0, p.hover_thrust, 0]  # [x, x', z, z', theta, theta', u, u']
    >>> res = simulate(p, s0, [-1.0, 1.5, 0, 0, 0, 0, 0, 0, 0, 0], t_final=25.0)
    >>> res.singular, res.states.shape
    (False, (2501, 8))
    >>> print(res.summary())
    ran to t = 25 s; thrust stayed above u_eps = 1.77e-05 N (min |u| = 17.16 N)
    """
    s0 = np.asarray(s0, dtype=float)
    if s0.shape != (8,) or not np.all(np.isfinite(s0)):
        raise InputError("initial state must be 8 finite numbers [x, x', z, z', theta, theta', u, u']")
    t_final, dt = _check_horizon(t_final, dt)
    ref: Reference = reference if callable(reference) else constant_reference(reference)
    eps = 1e-6 * p.hover_thrust if u_eps is None else float(u_eps)
    if not math.isfinite(eps) or eps <= 0:
        raise InputError(f"u_eps must be a positive finite thrust, got {u_eps!r}")
    if abs(s0[6]) <= eps:
        raise InputError(f"initial thrust |u(0)| = {abs(s0[6]):.3g} N is at the singularity (u_eps = {eps:.3g} N)")
    fastest = _fastest_pole(p)
    planned = EVALS_PER_POLE_TIME * t_final * fastest + 1000
    if planned > MAX_RHS_EVALS:
        t_ok = (MAX_RHS_EVALS - 1000) / (EVALS_PER_POLE_TIME * fastest)
        raise InputError(
            f"a run of {t_final:g} s with the fastest closed-loop pole at {-fastest:.4g} 1/s needs about "
            f"{planned:.3g} right-hand-side evaluations (limit {MAX_RHS_EVALS}, ~1 min): shorten --t-final to "
            f"at most {t_ok:.3g} s or choose slower gains"
        )
    if plant is not None:
        if control is not None:
            raise InputError("a plant model flies the corrected law only; drop control= or plant=")
        return _simulate_plant(p, plant, s0, ref, t_final, dt, feedforward, eps, rtol, atol)
    evals = [0]
    unlimited = ActuatorLimits()

    def law(s: Array, r: Array) -> Array:
        assert control is not None
        return np.asarray(control(p, s, r), dtype=float)

    def rhs(t: float, s: Array) -> Array:
        evals[0] += 1
        if evals[0] > MAX_RHS_EVALS:
            raise _TooLong(t)
        # The fused formulas of the plant model (no limits, no wind): ~7x cheaper per evaluation than
        # numeric.dynamics(numeric.control(...)), which stays the reference they are tested against.
        if control is not None:
            ddu, tau = law(s, ref(t))
            return plant_rhs(p.g, p.m, p.J, unlimited, (0.0, 0.0), s, ddu, tau)
        ddu, tau, sn, cs = control_law_trig(p, s, ref(t), feedforward)
        return plant_rhs(p.g, p.m, p.J, unlimited, (0.0, 0.0), s, ddu, tau, (sn, cs))

    # Signed, not abs(u) - eps: a step that carries u from +0.1 to -0.1 leaves |u| - eps positive at both
    # ends, so the solver's sign-change test would miss the crossing.
    side = 1.0 if s0[6] > 0 else -1.0

    def near_zero(t: float, s: Array) -> float:
        return side * s[6] - eps

    near_zero.terminal = True  # type: ignore[attr-defined]
    near_zero.direction = -1  # type: ignore[attr-defined]

    n = round(t_final / dt)
    grid = np.linspace(0.0, t_final, n + 1)
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            sol = solve_ivp(
                rhs,
                (0.0, t_final),
                s0,
                method="DOP853",
                t_eval=grid,
                events=near_zero,
                rtol=rtol,
                atol=atol,
                dense_output=True,
            )
    except _TooLong as exc:
        raise SolverError(
            f"stopped after {MAX_RHS_EVALS} right-hand-side evaluations at t = {exc.t:.4g} s of {t_final:g} s "
            f"(the closed loop is stiffer than its poles suggest); shorten --t-final or loosen the gains"
        ) from None
    t = np.asarray(sol.t, dtype=float)
    states = np.asarray(sol.y, dtype=float).reshape(8, -1).T
    if t.size == 0:  # the solver failed on its first step (e.g. overflow for an extreme vehicle)
        t, states = np.zeros(1), s0[None, :].copy()
    singular = sol.status == 1 and len(sol.t_events[0]) > 0
    t_sing = float(sol.t_events[0][0]) if singular else None
    s_sing = np.asarray(sol.y_events[0][0], dtype=float) if singular else None
    if singular:
        assert t_sing is not None and s_sing is not None
        t = np.append(t, t_sing)
        states = np.vstack([states, s_sing])
        status = "singular"
    elif sol.status != 0:
        status = f"solver failed: {sol.message}"
    else:
        status = "completed"
    refs = _reference_values(ref, t)
    if control is None:
        inputs = numeric.control(p, states, refs, feedforward)
    else:
        inputs = np.array([law(si, ri) for si, ri in zip(states, refs, strict=True)]).reshape(len(t), 2)
    return SimResult(
        t,
        states,
        inputs,
        refs,
        numeric.flat_state(p, states),
        singular,
        t_sing,
        s_sing,
        eps,
        status=status,
        feedforward=feedforward,
        dense=sol.sol,
        reference=ref,
    )


def _simulate_plant(
    p: Params,
    plant: Plant,
    s0: Array,
    ref: Reference,
    t_final: float,
    dt: float,
    feedforward: bool,
    eps: float,
    rtol: float,
    atol: float,
) -> SimResult:
    """:func:`simulate` with a :class:`pvtol_sym.sim.plant.Plant`: one solve_ivp per hold interval."""
    m_p, j_p = plant.masses(p)
    lim, wind = plant.limits, plant.wind
    noise_sd = np.array(plant.noise)[:, None]
    seed = np.array([plant.noise_seed], dtype=np.uint64)
    side = 1.0 if s0[6] > 0 else -1.0

    def near_zero(t: float, s: Array) -> float:
        return side * s[6] - eps

    near_zero.terminal = True  # type: ignore[attr-defined]
    near_zero.direction = -1  # type: ignore[attr-defined]
    n = round(t_final / dt)
    grid = np.linspace(0.0, t_final, n + 1)

    def measure(j: int, s: Array) -> Array:
        if not noise_sd.any():
            return s
        meas = s.copy()
        meas[:6] += (noise_sd * noise_normals(seed, j))[:, 0]
        return meas

    ts: list[Array] = []
    ys: list[Array] = []
    ws: list[Array] = []
    status = "completed"
    t_sing: float | None = None
    s_sing: Array | None = None
    dense = None
    with np.errstate(over="ignore", invalid="ignore"):
        if plant.control_rate is None:
            def rhs(t: float, s: Array) -> Array:
                ddu, tau = control_law(p, s, ref(t), feedforward)
                return plant_rhs(p.g, m_p, j_p, lim, wind, s, ddu, tau)

            sol = solve_ivp(rhs, (0.0, t_final), s0, method="DOP853", t_eval=grid, events=near_zero,
                            rtol=rtol, atol=atol, dense_output=True)
            ts.append(sol.t)
            ys.append(sol.y.T)
            dense = sol.sol
            if sol.status == 1 and len(sol.t_events[0]) > 0:
                t_sing, s_sing = float(sol.t_events[0][0]), np.asarray(sol.y_events[0][0], dtype=float)
            elif sol.status != 0:
                status = f"solver failed: {sol.message}"
        else:
            rate = plant.control_rate
            n_samples = math.ceil(t_final * rate - 1e-9)
            s = s0.copy()
            for j in range(n_samples):
                t0, t1 = j / rate, min((j + 1) / rate, t_final)
                ddu, tau = control_law(p, measure(j, s), ref(t0), feedforward)
                w = np.array([ddu, tau], dtype=float)
                last = j == n_samples - 1
                sel = (grid >= t0 - 1e-12) & ((grid < t1 - 1e-12) | last)
                # t1 is always evaluated (it starts the next hold); it is kept only if it is a grid point.
                t_eval = np.union1d(grid[sel], [t1])
                on_grid = np.isin(t_eval, grid[sel])

                def rhs_held(t: float, y: Array, w: Array = w) -> Array:
                    return plant_rhs(p.g, m_p, j_p, lim, wind, y, w[0], w[1])

                sol = solve_ivp(rhs_held, (t0, t1), s, method="DOP853", t_eval=t_eval, events=near_zero,
                                rtol=rtol, atol=atol, dense_output=False)
                keep = on_grid[: len(sol.t)]
                ts.append(sol.t[keep])
                ys.append(sol.y.T[keep])
                ws.append(np.tile(w, (int(np.count_nonzero(keep)), 1)))
                if sol.status == 1 and len(sol.t_events[0]) > 0:
                    t_sing, s_sing = float(sol.t_events[0][0]), np.asarray(sol.y_events[0][0], dtype=float)
                    ws.append(w[None, :])
                    break
                if sol.status != 0:
                    status = f"solver failed: {sol.message}"
                    break
                s = np.asarray(sol.y[:, -1], dtype=float)
    t = np.concatenate(ts)
    states = np.vstack(ys) if ys else np.empty((0, 8))
    singular = t_sing is not None
    if singular:
        assert t_sing is not None and s_sing is not None
        t = np.append(t, t_sing)
        states = np.vstack([states, s_sing])
        status = "singular"
    refs = _reference_values(ref, t)
    if plant.control_rate is None:
        ddu_all, tau_all = control_law(p, states.T, refs.T, feedforward)
        inputs = np.column_stack([ddu_all, tau_all])
    else:
        inputs = np.vstack(ws)
    hits = np.nonzero(limit_violation(lim, states.T, inputs[:, 1]))[0]
    return SimResult(
        t,
        states,
        inputs,
        refs,
        numeric.flat_state(Params(m_p, j_p, p.g, p.k_tra, p.k_alt), states),
        singular,
        t_sing,
        s_sing,
        eps,
        status=status,
        feedforward=feedforward,
        dense=dense,
        reference=ref,
        plant=plant,
        t_limit=float(t[hits[0]]) if hits.size else None,
    )


# --- summaries ------------------------------------------------------------------------------------------


def _position_error(states: Array, refs: Array) -> Array:
    return np.hypot(states[..., 0] - refs[..., 0], states[..., 2] - refs[..., 1])


def settling_time(res: SimResult, band: float = SETTLING_BAND) -> float | None:
    """Time after which the position error stays within ``band`` times its peak.

    The position error is ``E(t) = ||(x - x_d, z - z_d)||_2``, its peak ``E_max = max E`` over the output
    grid. Errors under :func:`noise_floor` are integrator noise: if ``E`` never exceeds it the run is already
    settled (0 is returned; :func:`summarize` says ``"already settled"``), and the band is never drawn below
    it. The settling time is the smallest ``t_s`` with ``E(t) <= band * E_max`` for all ``t`` in
    ``[t_s, t_final]``: the last grid crossing of the band, refined to 1e-10 s on the solver's dense output.
    Returns ``None`` if the run is still outside the band at its end or stopped at the singularity, and 0 if
    the error is identically zero.
    """
    if res.singular or res.status != "completed":
        return None
    err = _position_error(res.states, res.refs)
    peak = float(np.max(err))
    noise = noise_floor(res)
    if peak <= noise:
        return 0.0
    level = max(band * peak, noise)
    outside = np.nonzero(err > level)[0]
    if len(outside) == 0:
        return float(res.t[0])
    i = int(outside[-1])
    if i == len(res.t) - 1:
        return None
    t_lo, t_hi = float(res.t[i]), float(res.t[i + 1])
    if res.dense is None or res.reference is None:
        e_lo, e_hi = err[i], err[i + 1]
        return t_lo + (t_hi - t_lo) * float((e_lo - level) / (e_lo - e_hi))
    dense, ref = res.dense, res.reference

    def excess(t: float) -> float:
        s = np.asarray(dense(t))
        r = np.asarray(ref(t))
        return float(np.hypot(s[0] - r[0], s[2] - r[1]) - level)

    return float(brentq(excess, t_lo, t_hi, xtol=1e-10, rtol=4 * np.finfo(float).eps))


def noise_floor(res: SimResult) -> float:
    """Position error [m] below which a difference is integrator noise: ``SETTLING_NOISE`` x the length scale.

    The length scale is the largest reference or start position of the run, at least 1 m.
    """
    scale = max(1.0, float(np.max(np.abs(res.refs[:, :2]))), abs(float(res.states[0, 0])), abs(float(res.states[0, 2])))
    return SETTLING_NOISE * scale


def _settling_word(res: SimResult, st: float | None) -> str:
    if st is None:
        return "not settled"
    if st == 0.0 and float(np.max(_position_error(res.states, res.refs))) <= noise_floor(res):
        return "already settled"
    return "settled"


def _num(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


def summarize(res: SimResult) -> dict[str, Any]:
    """The JSON summary of a run (``pvtol-sym simulate --json``).

    Keys: ``u_min``, ``u_max`` [N] (over the output grid and the event), ``theta_max_abs`` [rad],
    ``theta_dot_max_abs`` [rad/s], ``tau_max_abs`` [N m], ``final_state`` (8 numbers), ``final_time``,
    ``final_position_error`` [m], ``singularity_reached``, ``singularity`` (time, state, ``|u|``, or null),
    ``settling_time`` [s] (:func:`settling_time`, 2 % band), ``settling`` (``"settled"``, ``"not settled"``
    or ``"already settled"`` when the error never leaves the noise floor), ``settling_noise_floor`` [m],
    ``max_position_error`` [m], ``status``, ``feedforward``.

    Parameters
    ----------
    res : SimResult
        A run of :func:`simulate` (or the ``run`` of a :func:`pvtol_sym.sim.replay.replay`).

    Returns
    -------
    dict
        The keys above; every value is a JSON number, list, string, bool or None (no NaN).

    Examples
    --------
    >>> p = Params()
    >>> res = simulate(p, [0, 0, 0, 0, 0, 0, p.hover_thrust, 0], [-1.0, 1.5, 0, 0, 0, 0, 0, 0, 0, 0])
    >>> s = summarize(res)
    >>> s["singularity_reached"], round(s["settling_time"], 2), round(s["u_min"], 2)
    (False, 13.01, 17.16)
    """
    s = res.states
    sing = None
    if res.singular:
        assert res.state_singular is not None
        sing = {
            "t": res.t_singular,
            "state": [float(v) for v in res.state_singular],
            "distance_to_u0": abs(float(res.state_singular[6])),
            "u_eps": res.u_eps,
        }
    with np.errstate(invalid="ignore"):
        tau_max = float(np.nanmax(np.abs(res.inputs[:, 1])))
    st = settling_time(res)
    return {
        "u_min": float(np.min(s[:, 6])),
        "u_max": float(np.max(s[:, 6])),
        "theta_max_abs": float(np.max(np.abs(s[:, 4]))),
        "theta_dot_max_abs": float(np.max(np.abs(s[:, 5]))),
        "tau_max_abs": _num(tau_max),
        "final_time": float(res.t[-1]),
        "final_state": [float(v) for v in s[-1]],
        "final_position_error": float(_position_error(s[-1], res.refs[-1])),
        "singularity_reached": bool(res.singular),
        "singularity": sing,
        "settling_time": _num(st),
        "settling": _settling_word(res, st),
        "settling_band": SETTLING_BAND,
        "settling_noise_floor": noise_floor(res),
        "max_position_error": float(np.max(_position_error(s, res.refs))),
        "status": res.status,
        "feedforward": res.feedforward,
    }


def summarize_plant(res: SimResult) -> dict[str, Any]:
    """:func:`summarize` plus, for a run with a plant model, ``plant`` (its parameters), ``limit_hit`` and
    ``t_limit`` (first output-grid time a limit was exceeded, or null)."""
    out = summarize(res)
    if res.plant is not None:
        out["plant"] = res.plant.as_json()
        out["limit_hit"] = res.t_limit is not None
        out["t_limit"] = res.t_limit
    return out
