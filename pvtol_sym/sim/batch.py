"""Many closed-loop runs at once: fixed-step RK4 on N states, vectorised with numpy.

The state of all runs is held as an ``(8, N)`` array (components contiguous), and the closed-loop right-hand
side is a fused transcription of :func:`pvtol_sym.dynamics.numeric.control` followed by
:func:`pvtol_sym.dynamics.numeric.dynamics` (tested equal to them to 1e-12); fusing avoids the ``np.stack`` and strided
temporaries of the general functions and is about 4x faster at N = 10^4.

Step and accuracy. The default step ``dt = 0.01 s`` is 1/54 of the fastest closed-loop time constant of
eq (88) (pole -1.865); the final RK4 state after 25 s differs from ``solve_ivp`` (DOP853, rtol = atol =
1e-10) by about 5e-11 for the paper's scenario and by under 1e-10 for random starts within 3 m of the target
(``benchmarks/bench_batch.py`` prints it: at dt = 0.02 s it is ~1e-9, at 0.005 s it stays ~1e-10 because the
reference solution's own tolerance is reached). The tests assert 1e-7. Close to the singularity ``theta''`` grows
like 1/u and a fixed step loses accuracy there; runs are stopped before that (below).

Singularity. A run stops at the end of the first step where ``sign(u0) u <= u_eps`` (u reached the
singular band or crossed zero) or the state stopped being finite. Its ``t_singular`` is located within that
step by linear interpolation of ``u`` (to one step ``dt`` when the step result is not finite), and its
``final_state`` is the last state before the event. Replay the run with
:func:`pvtol_sym.sim.simulate.simulate` for the exact event.

Minima over time (thrust, ``z'' + g``) are taken on the step grid. Between grid points a C^2 function dips
below its samples by at most ``max|f''| dt^2 / 8``; that bound, with ``f'' = u''`` (the control input) and
``(z'' + g)'' = z''''`` (the linear input ``v_z``) maximised over the samples, is returned per run as
``*_sampling_error`` so a certificate check can subtract it.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from pvtol_sym.core.errors import InputError
from pvtol_sym.core.params import Params
from pvtol_sym.sim.plant import (
    Plant,
    PlantBatch,
    control_law,
    control_law_trig,
    limit_violation,
    noise_normals,
    plant_rhs,
)

__all__ = ["DEFAULT_DT", "BatchResult", "closed_loop_rhs", "hold_steps", "simulate_batch", "stderr_progress"]

Array = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
#: Reference accepted by the batch: one 10-vector, one per run ``(N, 10)``, or ``t -> (10,) | (N, 10)``.
BatchReference = npt.ArrayLike | Callable[[float], npt.ArrayLike]
Progress = Callable[[int, int], None]

DEFAULT_DT = 0.01
#: Below this much work (runs x steps) progress is not shown by default.
_AUTO_PROGRESS_WORK = 20_000_000
#: Refuse to record more than this many floats of trajectory.
_MAX_RECORD = 100_000_000


def closed_loop_rhs(p: Params, s: Array, r: Array, feedforward: bool = True) -> tuple[Array, Array]:
    """Closed-loop ``s'`` for states ``s`` of shape ``(8, N)`` and reference ``r`` of shape ``(10,)`` or ``(10, N)``.

    Returns ``(s', v_z)`` where ``v_z`` is the commanded ``z''''``. Same formulas as
    ``numeric.dynamics(p, s, numeric.control(p, s, r))`` (transposed), written without temporaries stacks.
    """
    x, dx, z, dz, th, dth, u, du = s
    kt, ka = p.k_tra, p.k_alt
    m = p.m
    sn = np.sin(th)
    cs = np.cos(th)
    usn = u * sn
    ucs = u * cs
    ax = -usn / m
    az = ucs / m - p.g
    jx = (-du * sn - dth * ucs) / m
    jz = (du * cs - dth * usn) / m
    vx = -(kt[0] * (x - r[0]) + kt[1] * (dx - r[2]) + kt[2] * (ax - r[4]) + kt[3] * (jx - r[6]))
    vz = -(ka[0] * (z - r[1]) + ka[1] * (dz - r[3]) + ka[2] * (az - r[5]) + ka[3] * (jz - r[7]))
    if feedforward:
        vx = vx + r[8]
        vz = vz + r[9]
    two_dudth = 2.0 * du * dth
    dth2 = dth * dth
    a1 = m * vx - (-two_dudth * cs + usn * dth2)
    a2 = m * vz - (-two_dudth * sn - ucs * dth2)
    out = np.empty_like(s)
    out[0] = dx
    out[1] = ax
    out[2] = dz
    out[3] = az
    out[4] = dth
    out[5] = (-cs * a1 - sn * a2) / u  # tau / J with tau = (J/u)(-cos th a1 - sin th a2)
    out[6] = du
    out[7] = -sn * a1 + cs * a2
    return out, vz


@dataclass(frozen=True)
class BatchResult:
    """Per-run outcome of :func:`simulate_batch` (arrays of length N unless noted).

    Attributes
    ----------
    t_final, dt : float
        Horizon and RK4 step [s].
    final_state : (N, 8)
        State at ``t_final``, or the last state before the singularity.
    final_time : (N,)
        ``t_final``, or the time of ``final_state`` for a stopped run.
    min_thrust, max_thrust : (N,)
        Extremes of ``u`` over the step grid [N].
    min_vertical_accel : (N,)
        Minimum over the step grid of ``z'' + g = u cos(theta) / m`` [m/s^2] (the certificate quantity).
    min_thrust_sampling_error, min_vertical_accel_sampling_error : (N,)
        ``max|f''| dt^2 / 8`` for each minimum (see the module docstring).
    theta_max_abs : (N,)
        ``max |theta|`` [rad].
    singular : (N,) bool
        The run reached ``|u| <= u_eps`` (or crossed zero, or went non-finite).
    t_singular : (N,)
        Time of that event (NaN if none).
    u_eps : float
        Singular band [N].
    u_min : float or None
        Thrust threshold asked for; then ``below_u_min`` / ``t_below_u_min`` say if and when ``u < u_min``.
    t_record, states_record : optional
        Times ``(K,)`` and states ``(N, K, 8)`` every ``record_every`` steps (NaN after a run stopped).
    """

    t_final: float
    dt: float
    final_state: Array
    final_time: Array
    min_thrust: Array
    max_thrust: Array
    min_vertical_accel: Array
    min_thrust_sampling_error: Array
    min_vertical_accel_sampling_error: Array
    theta_max_abs: Array
    singular: BoolArray
    t_singular: Array
    u_eps: float
    u_min: float | None = None
    below_u_min: BoolArray | None = None
    t_below_u_min: Array | None = None
    t_record: Array | None = None
    states_record: Array | None = None
    #: With a plant model: whether and when (first step-grid time) a limit was exceeded (see sim.plant).
    limit_hit: BoolArray | None = None
    t_limit: Array | None = None

    @property
    def n(self) -> int:
        """Number of runs."""
        return int(self.final_state.shape[0])

    @property
    def n_singular(self) -> int:
        """Number of runs that reached the singularity."""
        return int(np.count_nonzero(self.singular))

    def summary(self) -> str:
        """One line for logs."""
        text = (
            f"{self.n} runs of {self.t_final:g} s (RK4, dt = {self.dt:g} s): {self.n_singular} reached the "
            f"singularity; min thrust over all runs {np.min(self.min_thrust):.4g} N"
        )
        if self.u_min is not None and self.below_u_min is not None:
            text += f"; {int(np.count_nonzero(self.below_u_min))} went below u_min = {self.u_min:g} N"
        return text


def stderr_progress(label: str = "batch") -> Progress:
    """A progress callback printing ``label: 40% (3.1 s, ~4.6 s left)`` lines on stderr."""
    t0 = time.perf_counter()

    def report(step: int, total: int) -> None:
        elapsed = time.perf_counter() - t0
        frac = step / total
        left = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
        print(f"{label}: {100 * frac:3.0f}% ({elapsed:.1f} s, ~{left:.1f} s left)", file=sys.stderr, flush=True)

    return report


def _check_states(s0s: npt.ArrayLike) -> Array:
    try:
        s = np.array(s0s, dtype=float)
    except (TypeError, ValueError):
        raise InputError("initial states must be an (N, 8) array of numbers") from None
    if s.ndim == 1:
        s = s[None, :]
    if s.ndim != 2 or s.shape[1] != 8 or s.shape[0] == 0:
        raise InputError(f"initial states must have shape (N, 8) with N >= 1, got {s.shape}")
    if not np.all(np.isfinite(s)):
        bad = int(np.nonzero(~np.all(np.isfinite(s), axis=1))[0][0])
        raise InputError(f"initial state {bad} is not finite")
    return s


def _reference_fn(reference: BatchReference, n: int) -> tuple[Callable[[float], Array], bool]:
    """``(t -> r of shape (10,) or (10, n_active_all), per_run)``; per-run arrays are transposed once."""

    def shape_check(r: Array) -> Array:
        if r.shape == (10,):
            return r
        if r.shape == (n, 10):
            return np.ascontiguousarray(r.T)
        raise InputError(f"reference must have shape (10,) or ({n}, 10), got {r.shape}")

    if callable(reference):
        ref_call = reference
        probe = shape_check(np.asarray(ref_call(0.0), dtype=float))
        return (lambda t: shape_check(np.asarray(ref_call(t), dtype=float))), probe.ndim == 2
    r = shape_check(np.asarray(reference, dtype=float))
    if not np.all(np.isfinite(r)):
        raise InputError("reference must be finite")
    return (lambda t: r), r.ndim == 2


def simulate_batch(
    p: Params,
    s0s: npt.ArrayLike,
    reference: BatchReference,
    t_final: float = 25.0,
    dt: float = DEFAULT_DT,
    u_min: float | None = None,
    *,
    feedforward: bool = True,
    u_eps: float | None = None,
    record_every: int | None = None,
    progress: bool | Progress | None = None,
    plant: Plant | PlantBatch | None = None,
) -> BatchResult:
    """Integrate N closed-loop runs at once with fixed-step RK4.

    Parameters
    ----------
    p : Params
    s0s : (N, 8) array
        Initial states ``[x, x', z, z', theta, theta', u, u']``.
    reference : (10,) array, (N, 10) array, or callable ``t -> (10,) | (N, 10)``
        Shared or per-run reference (a :class:`pvtol_sym.sim.trajectories.Trajectory` works).
    t_final, dt : float
        Horizon and step [s]; ``t_final`` is rounded to a whole number of steps.
    u_min : float, optional
        Thrust threshold to test (e.g. a certificate's); fills ``below_u_min`` and ``t_below_u_min``.
    feedforward : bool
        Add the reference's fourth derivatives.
    u_eps : float, optional
        Singular band; default ``1e-6 m g`` as in :func:`pvtol_sym.sim.simulate.simulate`.
    record_every : int, optional
        Keep the states every this many steps (memory ``N * K * 64`` bytes).
    progress : bool or callable, optional
        ``True`` prints to stderr, a callable gets ``(step, n_steps)`` about every 10 %; default: print only
        for batches of more than 2e7 run-steps.
    plant : Plant or PlantBatch, optional
        Fly a plant apart from the controller's model (:mod:`pvtol_sym.sim.plant`), one for all runs or one
        per run. A control rate must make its hold period a whole number of steps ``dt``; the controller then
        acts at the start of those steps and holds. Fills ``limit_hit`` and ``t_limit``. Not with
        ``record_every``.

    Returns
    -------
    BatchResult
    """
    if plant is not None:
        return _simulate_batch_plant(p, s0s, reference, t_final, dt, u_min, feedforward, u_eps, plant, progress)
    s_all = _check_states(s0s)
    n = s_all.shape[0]
    for name, v in (("t_final", t_final), ("dt", dt)):
        if not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
            raise InputError(f"{name} must be a positive finite number of seconds, got {v!r}")
    n_steps = max(1, round(t_final / dt))
    t_end = n_steps * dt
    eps = 1e-6 * p.hover_thrust if u_eps is None else float(u_eps)
    if not math.isfinite(eps) or eps <= 0:
        raise InputError(f"u_eps must be a positive finite thrust, got {u_eps!r}")
    if u_min is not None and (not math.isfinite(u_min)):
        raise InputError(f"u_min must be finite, got {u_min!r}")
    ref, per_run = _reference_fn(reference, n)
    if record_every is not None:
        if int(record_every) != record_every or record_every < 1:
            raise InputError(f"record_every must be a positive whole number of steps, got {record_every!r}")
        k_rec = n_steps // int(record_every) + 1
        if n * k_rec * 8 > _MAX_RECORD:
            raise InputError(f"recording {n} runs x {k_rec} samples is too large; raise record_every")
    report: Progress | None
    if progress is None:
        report = stderr_progress() if n * n_steps >= _AUTO_PROGRESS_WORK else None
    elif progress is True:
        report = stderr_progress()
    elif progress is False:
        report = None
    else:
        report = progress
    report_every = max(1, n_steps // 10)

    side_all = np.where(s_all[:, 6] >= 0, 1.0, -1.0)
    # Global outputs (length n); per-run statistics live in `loc` aligned with the active set and are
    # flushed into the globals when a run stops and at the end.
    final_state = s_all.copy()
    final_time = np.full(n, t_end)
    singular = np.zeros(n, dtype=bool)
    t_sing = np.full(n, np.nan)
    stats: dict[str, Any] = {
        "min_u": s_all[:, 6].copy(),
        "max_u": s_all[:, 6].copy(),
        "min_acc": s_all[:, 6] * np.cos(s_all[:, 4]) / p.m,
        "err_u": np.zeros(n),
        "err_acc": np.zeros(n),
        "th_max": np.abs(s_all[:, 4]),
        "below": s_all[:, 6] < u_min if u_min is not None else np.zeros(n, dtype=bool),
    }
    stats["t_below"] = np.where(stats["below"], 0.0, np.nan)
    rec_t: Array | None = None
    rec: Array | None = None
    if record_every is not None:
        rec_t = np.arange(k_rec, dtype=np.float64) * float(record_every * dt)
        rec = np.full((n, k_rec, 8), np.nan)
        rec[:, 0] = s_all

    at_start = side_all * s_all[:, 6] <= eps
    singular[at_start] = True
    t_sing[at_start] = 0.0
    final_time[at_start] = 0.0
    idx = np.nonzero(~at_start)[0]
    loc: dict[str, Any] = {key: v[idx] for key, v in stats.items()}
    s = np.ascontiguousarray(s_all[idx].T)
    side = side_all[idx]
    h = dt
    ff = feedforward
    all_cols = np.arange(n)

    def r_at(t: float, cols: npt.NDArray[np.intp]) -> Array:
        r = ref(t)
        if not per_run or cols.size == n:
            return r
        return r[:, cols]

    with np.errstate(all="ignore"):
        for k in range(n_steps):
            if idx.size == 0:
                break
            t = k * h
            cols = idx if idx.size < n else all_cols
            r1 = r_at(t, cols)
            rh = r_at(t + 0.5 * h, cols)
            r2 = r_at(t + h, cols)
            k1, vz = closed_loop_rhs(p, s, r1, ff)
            k2, _ = closed_loop_rhs(p, s + (0.5 * h) * k1, rh, ff)
            k3, _ = closed_loop_rhs(p, s + (0.5 * h) * k2, rh, ff)
            k4, _ = closed_loop_rhs(p, s + h * k3, r2, ff)
            s_new = s + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            # Second derivatives of u and z'' + g at the step start, for the sampling bound of the minima.
            np.maximum(loc["err_u"], np.abs(k1[7]), out=loc["err_u"])
            np.maximum(loc["err_acc"], np.abs(vz), out=loc["err_acc"])
            bad = (side * s_new[6] <= eps) | ~np.all(np.isfinite(s_new), axis=0)
            if np.any(bad):
                gone = idx[bad]
                u_old = side[bad] * s[6, bad]
                u_end = side[bad] * s_new[6, bad]
                with np.errstate(divide="ignore", invalid="ignore"):
                    frac = np.where(np.isfinite(u_end), (u_old - eps) / (u_old - u_end), 1.0)
                t_sing[gone] = t + h * np.clip(np.nan_to_num(frac, nan=1.0), 0.0, 1.0)
                singular[gone] = True
                final_state[gone] = s[:, bad].T
                final_time[gone] = t
                for key, v in loc.items():
                    stats[key][gone] = v[bad]
                keep = ~bad
                idx, s, s_new, side = idx[keep], s[:, keep], s_new[:, keep], side[keep]
                loc = {key: v[keep] for key, v in loc.items()}
            s = s_new
            u_new = s[6]
            np.minimum(loc["min_u"], u_new, out=loc["min_u"])
            np.maximum(loc["max_u"], u_new, out=loc["max_u"])
            np.minimum(loc["min_acc"], u_new * np.cos(s[4]) / p.m, out=loc["min_acc"])
            np.maximum(loc["th_max"], np.abs(s[4]), out=loc["th_max"])
            if u_min is not None:
                newly = (u_new < u_min) & ~loc["below"]
                if np.any(newly):
                    loc["below"][newly] = True
                    loc["t_below"][newly] = t + h
            if rec is not None and record_every is not None and (k + 1) % record_every == 0:
                rec[idx, (k + 1) // record_every] = s.T
            if report is not None and ((k + 1) % report_every == 0 or k + 1 == n_steps):
                report(k + 1, n_steps)
    final_state[idx] = s.T
    for key, v in loc.items():
        stats[key][idx] = v
    return BatchResult(
        t_final=t_end,
        dt=h,
        final_state=final_state,
        final_time=final_time,
        min_thrust=stats["min_u"],
        max_thrust=stats["max_u"],
        min_vertical_accel=stats["min_acc"],
        min_thrust_sampling_error=stats["err_u"] * h * h / 8.0,
        min_vertical_accel_sampling_error=stats["err_acc"] * h * h / 8.0,
        theta_max_abs=stats["th_max"],
        singular=singular,
        t_singular=t_sing,
        u_eps=eps,
        u_min=u_min,
        below_u_min=stats["below"] if u_min is not None else None,
        t_below_u_min=stats["t_below"] if u_min is not None else None,
        t_record=rec_t,
        states_record=rec,
    )


#: A control period must be this close (relative) to a whole number of RK4 steps.
_PERIOD_RTOL = 1e-9


def hold_steps(rate: npt.ArrayLike, dt: float) -> npt.NDArray[np.int64]:
    """RK4 steps per hold period ``1/(rate dt)`` (0 for a continuous controller, NaN rate); InputError if a
    period is not a whole number of steps."""
    r = np.asarray(rate, dtype=float)
    cont = np.isnan(r)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where(cont, 0.0, 1.0 / (r * dt))
    n = np.rint(q)
    bad = ~cont & ((n < 1) | (np.abs(q - n) > _PERIOD_RTOL * np.maximum(n, 1.0)))
    if np.any(bad):
        f = float(r[bad][0])
        raise InputError(
            f"control rate {f:g} Hz: its period 1/{f:g} s is not a whole number of RK4 steps dt = {dt:g} s "
            f"(choose a rate that divides 1/dt = {1 / dt:g} Hz, or change dt)"
        )
    return n.astype(np.int64)


def _fused_continuous(
    p: Params, coef: tuple[Array, Array, Array, Array], s: Array, r: Array, ff: bool
) -> tuple[Array, None]:
    """Continuous law on an unlimited plant, fused like :func:`closed_loop_rhs` (the law's products serve the
    plant too). ``coef = (1/m_p, J/J_p, f_x/m_p, f_z/m_p - g)`` per run, precomputed once; equal to
    ``plant_rhs(..., *control_law(...))`` to rounding (tests/test_plant.py)."""
    inv_m, j_ratio, ax0, az0 = coef
    x, dx, z, dz, th, dth, u, du = s
    kt, ka = p.k_tra, p.k_alt
    m = p.m
    sn = np.sin(th)
    cs = np.cos(th)
    usn = u * sn
    ucs = u * cs
    jx = (-du * sn - dth * ucs) / m
    jz = (du * cs - dth * usn) / m
    vx = -(kt[0] * (x - r[0]) + kt[1] * (dx - r[2]) + kt[2] * (-usn / m - r[4]) + kt[3] * (jx - r[6]))
    vz = -(ka[0] * (z - r[1]) + ka[1] * (dz - r[3]) + ka[2] * (ucs / m - p.g - r[5]) + ka[3] * (jz - r[7]))
    if ff:
        vx = vx + r[8]
        vz = vz + r[9]
    two_dudth = 2.0 * du * dth
    dth2 = dth * dth
    a1 = m * vx - (-two_dudth * cs + usn * dth2)
    a2 = m * vz - (-two_dudth * sn - ucs * dth2)
    out = np.empty_like(s)
    out[0] = dx
    out[1] = ax0 - usn * inv_m
    out[2] = dz
    out[3] = ucs * inv_m + az0
    out[4] = dth
    out[5] = j_ratio * (-cs * a1 - sn * a2) / u  # tau / J_p with tau = J (...) / u
    out[6] = du
    out[7] = -sn * a1 + cs * a2
    return out, None


def _plant_stage(
    p: Params,
    mod: tuple[Any, ...],
    y: Array,
    r: Array | None,
    held: tuple[Array, Array],
    cont: BoolArray | None,
    ff: bool,
    fused: tuple[Array, Array, Array, Array],
) -> tuple[Array, Array | None]:
    """One RK4 stage: held inputs for sampled runs, the law at this stage for continuous ones (``r`` given)."""
    g, mass, inertia, lim, wind = mod
    ddu, tau = held
    if r is None:
        return plant_rhs(g, mass, inertia, lim, wind, y, ddu, tau), tau
    if cont is None and not lim.any:
        return _fused_continuous(p, fused, y, r, ff)
    cu, ct, sn, cs = control_law_trig(p, y, r, ff)
    if cont is None:  # every run continuous: no mixing, and the law's sin/cos serve the plant
        return plant_rhs(g, mass, inertia, lim, wind, y, cu, ct, (sn, cs)), ct
    ddu, tau = np.where(cont, cu, ddu), np.where(cont, ct, tau)
    return plant_rhs(g, mass, inertia, lim, wind, y, ddu, tau, (sn, cs)), tau


def _simulate_batch_plant(
    p: Params,
    s0s: npt.ArrayLike,
    reference: BatchReference,
    t_final: float,
    dt: float,
    u_min: float | None,
    feedforward: bool,
    u_eps: float | None,
    plant: Plant | PlantBatch,
    progress: bool | Progress | None,
) -> BatchResult:
    """:func:`simulate_batch` with a plant model (same bookkeeping, the plant's right-hand side, ZOH)."""
    s_all = _check_states(s0s)
    n = s_all.shape[0]
    for name, v in (("t_final", t_final), ("dt", dt)):
        if not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
            raise InputError(f"{name} must be a positive finite number of seconds, got {v!r}")
    pb = PlantBatch.broadcast(p, plant, n) if isinstance(plant, Plant) else plant
    if pb.n != n:
        raise InputError(f"plant batch has {pb.n} runs for {n} initial states")
    n_steps = max(1, round(t_final / dt))
    t_end = n_steps * dt
    eps = 1e-6 * p.hover_thrust if u_eps is None else float(u_eps)
    if not math.isfinite(eps) or eps <= 0:
        raise InputError(f"u_eps must be a positive finite thrust, got {u_eps!r}")
    if u_min is not None and (not math.isfinite(u_min)):
        raise InputError(f"u_min must be finite, got {u_min!r}")
    ref, per_run = _reference_fn(reference, n)
    hold = hold_steps(pb.control_rate, dt)
    report: Progress | None
    if progress is True:
        report = stderr_progress()
    elif progress is None or progress is False:
        report = None
    else:
        report = progress
    report_every = max(1, n_steps // 10)
    lim = pb.limits
    noise_sd = pb.noise[:, None]
    noisy = bool(np.any(pb.noise > 0))

    side_all = np.where(s_all[:, 6] >= 0, 1.0, -1.0)
    final_state = s_all.copy()
    final_time = np.full(n, t_end)
    singular = np.zeros(n, dtype=bool)
    t_sing = np.full(n, np.nan)
    stats: dict[str, Any] = {
        "min_u": s_all[:, 6].copy(),
        "max_u": s_all[:, 6].copy(),
        "min_acc": s_all[:, 6] * np.cos(s_all[:, 4]) / pb.mass,
        "err_u": np.zeros(n),
        "err_acc": np.zeros(n),
        "th_max": np.abs(s_all[:, 4]),
        "below": s_all[:, 6] < u_min if u_min is not None else np.zeros(n, dtype=bool),
        "hit": np.zeros(n, dtype=bool),
        "t_hit": np.full(n, np.nan),
        # per-run constants travel with the active set
        "m": pb.mass.copy(),
        "J": pb.inertia.copy(),
        "fx": pb.wind[:, 0].copy(),
        "fz": pb.wind[:, 1].copy(),
        "hold": hold.copy(),
        "seed": pb.noise_seed.copy(),
        "w_u": np.zeros(n),
        "w_tau": np.zeros(n),
        # the fused continuous stage's per-run coefficients
        "inv_m": 1.0 / pb.mass,
        "j_ratio": p.J / pb.inertia,
        "ax0": pb.wind[:, 0] / pb.mass,
        "az0": pb.wind[:, 1] / pb.mass - p.g,
    }
    stats["t_below"] = np.where(stats["below"], 0.0, np.nan)
    at_start = side_all * s_all[:, 6] <= eps
    singular[at_start] = True
    t_sing[at_start] = 0.0
    final_time[at_start] = 0.0
    idx = np.nonzero(~at_start)[0]
    loc: dict[str, Any] = {key: v[idx] for key, v in stats.items()}
    s = np.ascontiguousarray(s_all[idx].T)
    side = side_all[idx]
    h = dt
    ff = feedforward
    all_cols = np.arange(n)
    any_cont = bool(np.any(hold == 0))
    any_held = bool(np.any(hold > 0))
    check_limits = lim.any
    g = p.g

    def r_at(t: float, cols: npt.NDArray[np.intp]) -> Array:
        r = ref(t)
        if not per_run or cols.size == n:
            return r
        return r[:, cols]

    with np.errstate(all="ignore"):
        for k in range(n_steps):
            if idx.size == 0:
                break
            t = k * h
            cols = idx if idx.size < n else all_cols
            r1 = r_at(t, cols)
            hold_l = loc["hold"]
            cont = hold_l == 0
            m_l, j_l, wind_l = loc["m"], loc["J"], (loc["fx"], loc["fz"])
            # Sampled runs: the controller acts at steps k = j * hold (measurement + noise of sample j).
            if any_held:
                sample = (~cont) & (k % np.maximum(hold_l, 1) == 0)
                if np.any(sample):
                    meas = s[:, sample]
                    rs = r1 if r1.ndim == 1 else r1[:, sample]
                    if noisy:
                        meas = meas.copy()
                        js = k // hold_l[sample]
                        seeds = loc["seed"][sample]
                        for jv in np.unique(js):
                            sel = js == jv
                            meas[:6, sel] += noise_sd * noise_normals(seeds[sel], int(jv))
                    ddu_s, tau_s = control_law(p, meas, rs, ff)
                    loc["w_u"][sample] = ddu_s
                    loc["w_tau"][sample] = tau_s

            rh = r_at(t + 0.5 * h, cols) if any_cont else None
            r2 = r_at(t + h, cols) if any_cont else None
            held = (loc["w_u"], loc["w_tau"])
            mod = (g, m_l, j_l, lim, wind_l)
            mix = None if not any_held else cont
            fz = (loc["inv_m"], loc["j_ratio"], loc["ax0"], loc["az0"])
            k1, tau1 = _plant_stage(p, mod, s, r1 if any_cont else None, held, mix, ff, fz)
            k2, _ = _plant_stage(p, mod, s + (0.5 * h) * k1, rh, held, mix, ff, fz)
            k3, _ = _plant_stage(p, mod, s + (0.5 * h) * k2, rh, held, mix, ff, fz)
            k4, _ = _plant_stage(p, mod, s + h * k3, r2, held, mix, ff, fz)
            s_new = s + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            if check_limits:
                assert tau1 is not None
                newly_hit = limit_violation(lim, s, tau1) & ~loc["hit"]
                if np.any(newly_hit):
                    loc["hit"][newly_hit] = True
                    loc["t_hit"][newly_hit] = t
            np.maximum(loc["err_u"], np.abs(k1[7]), out=loc["err_u"])
            bad = (side * s_new[6] <= eps) | ~np.all(np.isfinite(s_new), axis=0)
            if np.any(bad):
                gone = idx[bad]
                u_old = side[bad] * s[6, bad]
                u_end = side[bad] * s_new[6, bad]
                with np.errstate(divide="ignore", invalid="ignore"):
                    frac = np.where(np.isfinite(u_end), (u_old - eps) / (u_old - u_end), 1.0)
                t_sing[gone] = t + h * np.clip(np.nan_to_num(frac, nan=1.0), 0.0, 1.0)
                singular[gone] = True
                final_state[gone] = s[:, bad].T
                final_time[gone] = t
                for key, v in loc.items():
                    stats[key][gone] = v[bad]
                keep = ~bad
                idx, s, s_new, side = idx[keep], s[:, keep], s_new[:, keep], side[keep]
                loc = {key: v[keep] for key, v in loc.items()}
            s = s_new
            u_new = s[6]
            np.minimum(loc["min_u"], u_new, out=loc["min_u"])
            np.maximum(loc["max_u"], u_new, out=loc["max_u"])
            np.minimum(loc["min_acc"], u_new * np.cos(s[4]) * loc["inv_m"], out=loc["min_acc"])
            np.maximum(loc["th_max"], np.abs(s[4]), out=loc["th_max"])
            if u_min is not None:
                newly = (u_new < u_min) & ~loc["below"]
                if np.any(newly):
                    loc["below"][newly] = True
                    loc["t_below"][newly] = t + h
            if report is not None and ((k + 1) % report_every == 0 or k + 1 == n_steps):
                report(k + 1, n_steps)
    final_state[idx] = s.T
    for key, v in loc.items():
        stats[key][idx] = v
    return BatchResult(
        t_final=t_end,
        dt=h,
        final_state=final_state,
        final_time=final_time,
        min_thrust=stats["min_u"],
        max_thrust=stats["max_u"],
        min_vertical_accel=stats["min_acc"],
        min_thrust_sampling_error=stats["err_u"] * h * h / 8.0,
        # z'' + g is not C^2 across hold instants and saturation kinks: no sampling bound is claimed.
        min_vertical_accel_sampling_error=np.full(n, np.nan),
        theta_max_abs=stats["th_max"],
        singular=singular,
        t_singular=t_sing,
        u_eps=eps,
        u_min=u_min,
        below_u_min=stats["below"] if u_min is not None else None,
        t_below_u_min=stats["t_below"] if u_min is not None else None,
        limit_hit=stats["hit"],
        t_limit=np.where(stats["hit"], stats["t_hit"], np.nan),
    )
