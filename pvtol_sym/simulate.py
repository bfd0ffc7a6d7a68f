"""Closed-loop simulation of the extended PVTOL under the linearising controller.

Integration is scipy's ``solve_ivp`` (DOP853, rtol = atol = 1e-10 by default: the closed loop is smooth and
non-stiff, and these tolerances keep the flat-coordinate error of the paper's scenario below 1e-8, far under
anything the claims compare). A terminal event stops the run when the thrust magnitude falls to ``u_eps``:
past that the feedback divides by a vanishing ``u`` and a solver would return garbage, not a trajectory.

Besides the integrator this module holds the run summaries (:func:`summarize`, :func:`settling_time`), the
counterexample replay (:func:`replay_counterexample`) and the computed comparison with what the paper's
Section 4 text says about its figures (:func:`paper_section4_observations`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.signal import find_peaks

from pvtol_sym import numeric
from pvtol_sym.errors import InputError
from pvtol_sym.params import Params

__all__ = [
    "ATOL",
    "RTOL",
    "SETTLING_BAND",
    "Reference",
    "SimResult",
    "constant_reference",
    "paper_section4_observations",
    "replay_counterexample",
    "settling_time",
    "simulate",
    "summarize",
    "tracking_study",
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
#: Settling band: the position error must stay within this fraction of its peak (see :func:`settling_time`).
SETTLING_BAND = 0.02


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
) -> SimResult:
    """Integrate the closed loop from ``s0`` over ``[0, t_final]``.

    Parameters
    ----------
    p : Params
    s0 : (8,) array
        Initial extended state.
    reference : Reference or (10,) array
        Desired flat outputs and derivatives (a :class:`pvtol_sym.trajectories.Trajectory` is a Reference).
    t_final, dt : float
        Horizon and output spacing [s].
    feedforward : bool
        Add the reference's fourth derivatives to ``u_l`` (the paper's law omits them).
    u_eps : float, optional
        Thrust magnitude treated as the singularity; default ``1e-6 m g``.
    rtol, atol : float
        DOP853 tolerances.
    control : callable, optional
        ``control(p, s, r) -> [u'', tau]``; default the corrected law of :func:`pvtol_sym.numeric.control`.
        Used to fly the paper's printed (incorrect) law.

    Returns
    -------
    SimResult

    Raises
    ------
    InputError
        If ``s0`` is not 8 finite numbers, starts at the singularity, or the horizon is not valid.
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

    def law(s: Array, r: Array) -> Array:
        if control is not None:
            return np.asarray(control(p, s, r), dtype=float)
        return numeric.control(p, s, r, feedforward)

    def rhs(t: float, s: Array) -> Array:
        return numeric.dynamics(p, s, law(s, ref(t)))

    # Signed, not abs(u) - eps: a step that carries u from +0.1 to -0.1 leaves |u| - eps positive at both
    # ends, so the solver's sign-change test would miss the crossing.
    side = 1.0 if s0[6] > 0 else -1.0

    def near_zero(t: float, s: Array) -> float:
        return side * s[6] - eps

    near_zero.terminal = True  # type: ignore[attr-defined]
    near_zero.direction = -1  # type: ignore[attr-defined]

    n = round(t_final / dt)
    grid = np.linspace(0.0, t_final, n + 1)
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
    t = sol.t
    states = sol.y.T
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


# --- summaries ------------------------------------------------------------------------------------------


def _position_error(states: Array, refs: Array) -> Array:
    return np.hypot(states[..., 0] - refs[..., 0], states[..., 2] - refs[..., 1])


def settling_time(res: SimResult, band: float = SETTLING_BAND) -> float | None:
    """Time after which the position error stays within ``band`` times its peak.

    The position error is ``E(t) = ||(x - x_d, z - z_d)||_2``, its peak ``E_max = max E`` over the output
    grid. The settling time is the smallest ``t_s`` with ``E(t) <= band * E_max`` for all ``t`` in
    ``[t_s, t_final]``: the last grid crossing of the band, refined to 1e-10 s on the solver's dense output.
    Returns ``None`` if the run is still outside the band at its end or stopped at the singularity, and 0 if
    the error is identically zero.
    """
    if res.singular or res.status != "completed":
        return None
    err = _position_error(res.states, res.refs)
    peak = float(np.max(err))
    if peak == 0.0:
        return 0.0
    level = band * peak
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


def _num(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


def summarize(res: SimResult) -> dict[str, Any]:
    """The JSON summary of a run (``pvtol-sym simulate --json``).

    Keys: ``u_min``, ``u_max`` [N] (over the output grid and the event), ``theta_max_abs`` [rad],
    ``theta_dot_max_abs`` [rad/s], ``tau_max_abs`` [N m], ``final_state`` (8 numbers), ``final_time``,
    ``final_position_error`` [m], ``singularity_reached``, ``singularity`` (time, state, ``|u|``, or null),
    ``settling_time`` [s] (:func:`settling_time`, 2 % band), ``status``, ``feedforward``.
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
        "settling_time": _num(settling_time(res)),
        "settling_band": SETTLING_BAND,
        "status": res.status,
        "feedforward": res.feedforward,
    }


# --- counterexamples ------------------------------------------------------------------------------------


def _vector(cx: Mapping[str, Any], key: str, n: int) -> Array:
    if key not in cx:
        raise InputError(f"counterexample has no {key!r} entry")
    try:
        v = np.asarray(cx[key], dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"counterexample {key!r} is not a list of numbers") from None
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise InputError(f"counterexample {key!r} must be {n} finite numbers, got shape {v.shape}")
    return v


def _law_from_name(name: object) -> Callable[[Params, Array, Array], Array] | None:
    """``None`` for the corrected law; a printed law from :mod:`pvtol_sym.claims` otherwise."""
    if name is None or name == "corrected":
        return None
    try:
        from pvtol_sym.claims import printed_law
    except ImportError:
        raise InputError(f"counterexample flies control law {name!r}, but pvtol_sym.claims is not available") from None
    try:
        law: Callable[[Params, Array, Array], Array] = printed_law(str(name))
    except ValueError:
        raise InputError(f"counterexample names an unknown control law {name!r}") from None
    return law


def replay_counterexample(
    p: Params,
    cx: Mapping[str, Any],
    *,
    dt: float | None = None,
    control: Callable[[Params, Array, Array], Array] | None = None,
) -> SimResult:
    """Fly a claim's counterexample: ``{"initial_state": 8, "reference": 10, "t_fail": s}``.

    Optional keys: ``"t_final"`` (default ``1.5 t_fail + 1`` s, or 25 s without ``t_fail``),
    ``"feedforward"`` (default true; irrelevant for a constant reference) and ``"control"`` (``"corrected"``,
    the default, or the name of a printed law known to ``pvtol_sym.claims.printed_law``; an explicit
    ``control`` argument takes precedence). The run is expected to stop at the singularity near ``t_fail``;
    the caller compares.
    """
    if not isinstance(cx, Mapping):
        raise InputError("counterexample must be a mapping with initial_state, reference and t_fail")
    s0 = _vector(cx, "initial_state", 8)
    r = _vector(cx, "reference", 10)
    t_fail = cx.get("t_fail")
    if t_fail is not None:
        try:
            t_fail = float(t_fail)
        except (TypeError, ValueError):
            raise InputError(f"counterexample t_fail must be a number, got {t_fail!r}") from None
        if not math.isfinite(t_fail) or t_fail < 0:
            raise InputError(f"counterexample t_fail must be a non-negative time, got {t_fail!r}")
    t_final = cx.get("t_final")
    if t_final is None:
        t_final = 25.0 if t_fail is None else 1.5 * t_fail + 1.0
    try:
        t_final = float(t_final)
    except (TypeError, ValueError):
        raise InputError(f"counterexample t_final must be a number, got {t_final!r}") from None
    law = control if control is not None else _law_from_name(cx.get("control"))
    step = dt if dt is not None else min(0.01, t_final / 1000)
    return simulate(p, s0, r, t_final, dt=step, feedforward=bool(cx.get("feedforward", True)), control=law)


# --- the paper's Section 4 text, measured ---------------------------------------------------------------

#: Largest |theta| for which ``sin(theta)`` differs from ``theta`` by under 1 %: our reading of "small angles".
SMALL_ANGLE = 0.2447


def _extrema(v: Array) -> Array:
    """Values of the interior local extrema of ``v`` (maxima of v and of -v), largest magnitude first."""
    idx = np.concatenate([find_peaks(v)[0], find_peaks(-v)[0]])
    vals = np.abs(v[idx])
    return np.sort(vals)[::-1]


def _spikes(v: Array, rel: float) -> tuple[int, float]:
    """Extrema reaching ``rel`` of the peak ``|v|``, and the ratio of the second largest extremum to the peak."""
    ext = _extrema(v)
    peak = float(np.max(np.abs(v)))
    if peak == 0.0 or len(ext) == 0:
        return 0, 0.0
    return int(np.count_nonzero(ext >= rel * peak)), float(ext[1] / peak) if len(ext) > 1 else 0.0


def paper_section4_observations(p: Params, res: SimResult | None = None) -> list[dict[str, Any]]:
    """What Section 4's text says about Figures 2-9, checked on a simulation of its scenario.

    Parameters
    ----------
    p : Params
    res : SimResult, optional
        A run of the paper's scenario (default: simulated here, 0..25 s, dt = 0.01 s).

    Returns
    -------
    list of dict
        One per statement, with keys ``id``, ``statement`` (the paper's words, then our reading of them as a
        checkable criterion), ``measured`` (numbers) and ``holds`` (bool).
    """
    if res is None:
        res = simulate(p, numeric.hover_state(p), numeric.hover_reference(-1.0, 1.5), 25.0, dt=0.01)
    t, s = res.t, res.states
    u, th, dth = s[:, 6], s[:, 4], s[:, 5]
    mg = p.hover_thrust
    u_min, u_max = float(np.min(u)), float(np.max(u))
    th_max = float(np.max(np.abs(th)))
    i_th = int(np.argmax(np.abs(th)))
    early = t <= 3.0
    drop = max(0.0, float(s[0, 2] - np.min(s[early, 2])))
    spikes_x, second_x = _spikes(s[:, 1], 0.5)
    spikes_z, second_z = _spikes(s[:, 3], 0.5)
    z_acc0 = float(res.flat[0, 5])
    step = float(np.hypot(*(s[0, [0, 2]] - res.refs[0, :2])))
    final_err = float(np.hypot(*(s[-1, [0, 2]] - res.refs[-1, :2])))
    return [
        {
            "id": "s4_thrust_never_zero",
            "statement": "Fig. 7: the thrust u does not pass through zero, which avoids the singularity "
            "(checked: the run never reaches |u| = u_eps and min u > 0)",
            "measured": {"u_min": u_min, "u_max": u_max, "singular": res.singular},
            "holds": bool(not res.singular and u_min > 0.0),
        },
        {
            "id": "s4_thrust_not_close_to_zero",
            "statement": "Sec. 4: the thrust does not come close to zero in this case "
            "(checked: min u >= 0.5 m g)",
            "measured": {"u_min_over_mg": u_min / mg, "u_max_over_mg": u_max / mg},
            "holds": bool(u_min >= 0.5 * mg),
        },
        {
            "id": "s4_small_angles",
            "statement": "Figs. 4-5: both attitude plots have small angle changes "
            f"(checked: max |theta| <= {SMALL_ANGLE} rad, where sin(theta) is within 1 % of theta)",
            "measured": {
                "theta_max_abs_rad": th_max,
                "theta_max_abs_deg": math.degrees(th_max),
                "theta_dot_max_abs_rad_s": float(np.max(np.abs(dth))),
            },
            "holds": bool(th_max <= SMALL_ANGLE),
        },
        {
            "id": "s4_attitude_jump_at_start",
            "statement": "Fig. 4: the attitude has a jump at the start "
            "(checked: |theta| peaks within the first 2.5 s, a tenth of the horizon)",
            "measured": {"t_theta_peak": float(t[i_th]), "theta_at_peak": float(th[i_th]),
                         "tau_at_t0": float(res.inputs[0, 1])},
            "holds": bool(t[i_th] <= 2.5),
        },
        {
            "id": "s4_altitude_no_early_drop",
            "statement": "Fig. 2: the altitude does not drop significantly in the first seconds "
            "(checked: z stays within 1 cm below z(0) over 0..3 s)",
            "measured": {"max_drop_m_first_3s": drop, "z_min_first_3s": float(np.min(s[early, 2]))},
            "holds": bool(drop <= 0.01),
        },
        {
            "id": "s4_two_velocity_spikes",
            "statement": "Fig. 3: two spikes can be seen in the velocity "
            "(checked: x' and z' each have exactly one extremum reaching half of its peak |velocity|; "
            "the smaller later lobes of the lightly damped slow poles are reported as ratios)",
            "measured": {"spikes_x_dot": spikes_x, "spikes_z_dot": spikes_z,
                         "second_lobe_ratio_x_dot": second_x, "second_lobe_ratio_z_dot": second_z,
                         "x_dot_peak": float(s[np.argmax(np.abs(s[:, 1])), 1]),
                         "z_dot_peak": float(s[np.argmax(np.abs(s[:, 3])), 3])},
            "holds": bool(spikes_x == 1 and spikes_z == 1),
        },
        {
            "id": "s4_gravity_compensated_at_start",
            "statement": "Sec. 4: u_0 = m g compensates gravity from the start (checked: |z''(0)| <= 1e-12 g)",
            "measured": {"z_ddot_at_t0": z_acc0},
            "holds": bool(abs(z_acc0) <= 1e-12 * p.g),
        },
        {
            "id": "s4_reaches_desired_state",
            "statement": "Sec. 4: thrust and attitude take the vehicle to the desired state "
            "(checked: position error at 25 s below 1 % of the initial step)",
            "measured": {"final_position_error_m": final_err, "initial_step_m": step},
            "holds": bool(res.status == "completed" and final_err <= 0.01 * step),
        },
    ]


# --- tracking (Theorem 2) and the missing feed-forward ---------------------------------------------------


def tracking_study(p: Params, name: str, *, t_final: float | None = None, dt: float = 0.01) -> dict[str, Any]:
    """Fly scenario ``name`` with and without feed-forward and compare with the linear predictions.

    With feed-forward the flat error must equal ``exp(A_cl t) e0`` (Theorem 2, exact linearisation), so
    ``log||e||`` decays at the slowest pole's rate; the fit over :data:`DECAY_FIT_SPAN` (times 1/alpha; no fit
    when the run is shorter than the window's end) is compared with
    ``-max Re(pole)``. Without feed-forward the error is driven by the reference's fourth derivative; its
    late amplitude over the last :data:`LATE_WINDOW` seconds is compared with the transfer-function
    prediction, and the whole error history with the linear forced response
    (:func:`pvtol_sym.trajectories.linear_error_response`).

    Returns
    -------
    dict
        Numbers (JSON-ready) plus the two :class:`SimResult` under the private key ``"_runs"``.
    """
    from pvtol_sym import trajectories as tr

    sc = tr.scenario(name, p)
    horizon = sc.t_final if t_final is None else t_final
    with_ff = simulate(p, sc.s0, sc.reference, horizon, dt=dt, feedforward=True)
    without = simulate(p, sc.s0, sc.reference, horizon, dt=dt, feedforward=False)
    rate = min(tr.slowest_decay_rate(p.k_tra), tr.slowest_decay_rate(p.k_alt))
    e = with_ff.error
    e0 = e[0]
    pred = tr.closed_form_error(p, e0, with_ff.t)
    norm = np.linalg.norm(e, axis=1)
    lo, hi = DECAY_FIT_SPAN[0] / rate, DECAY_FIT_SPAN[1] / rate
    fitted = pred_fitted = None
    if np.linalg.norm(e0) > 0 and with_ff.t[-1] >= hi and not with_ff.singular:
        fitted = tr.fit_decay_rate(with_ff.t, norm, lo, hi)
        pred_fitted = tr.fit_decay_rate(with_ff.t, np.linalg.norm(pred, axis=1), lo, hi)
    e_nf = without.error
    lin = tr.linear_error_response(p, sc.reference, e_nf[0], without.t, feedforward=False)
    late = without.t >= without.t[-1] - LATE_WINDOW
    late_ff = with_ff.t >= with_ff.t[-1] - LATE_WINDOW
    amp_x, amp_z = tr.steady_state_amplitudes(p, sc.reference)
    return {
        "scenario": name,
        "description": sc.description,
        "reference": sc.reference.describe(),
        "t_final": float(with_ff.t[-1]),
        "slowest_pole_rate": rate,
        "with_feedforward": {
            "status": with_ff.status,
            "initial_error_norm": float(norm[0]),
            "final_error_norm": float(norm[-1]),
            "max_position_error_late": float(np.max(np.hypot(e[late_ff, 0], e[late_ff, 1]))),
            "max_deviation_from_closed_form": float(np.max(np.abs(e - pred))),
            "fit_window": [lo, hi],
            "fitted_decay_rate": fitted,
            "closed_form_fitted_decay_rate": pred_fitted,
        },
        "without_feedforward": {
            "status": without.status,
            "max_position_error": float(np.max(np.hypot(e_nf[:, 0], e_nf[:, 1]))),
            "late_error_amplitude": {
                "x": float(np.max(np.abs(e_nf[late, 0]))),
                "z": float(np.max(np.abs(e_nf[late, 1]))),
            },
            "predicted_steady_state_amplitude": {"x": amp_x, "z": amp_z},
            # Only meaningful for periodic references (zero prediction otherwise: see late_error_amplitude).
            "max_late_deviation_from_steady_state": (
                float(np.max(np.abs(e_nf[late, :2] - tr.steady_state_error(p, sc.reference, without.t[late]))))
                if amp_x > 0 or amp_z > 0
                else None
            ),
            "max_deviation_from_linear_prediction": float(np.max(np.abs(e_nf - lin))),
        },
        "_runs": {"feedforward": with_ff, "no_feedforward": without},
    }
