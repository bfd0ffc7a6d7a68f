"""What the paper's Section 4 text says about Figures 2-9, measured on a simulation of its scenario."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import numeric
from pvtol_sym.sim.simulate import SimResult, simulate

Array = npt.NDArray[np.float64]

__all__ = [
    "OBSERVATION_IDS",
    "PAPER_STEP",
    "SMALL_ANGLE",
    "paper_section4_observations",
    "sampled_run",
]

#: The ids of :func:`paper_section4_observations`, in its order (known before anything is computed).
OBSERVATION_IDS = (
    "s4_thrust_never_zero", "s4_thrust_not_close_to_zero", "s4_small_angles", "s4_attitude_jump_at_start",
    "s4_altitude_no_early_drop", "s4_two_velocity_spikes", "s4_gravity_compensated_at_start",
    "s4_reaches_desired_state",
)

# --- the paper's Section 4 text, measured ---------------------------------------------------------------

#: Largest |theta| for which ``sin(theta)`` differs from ``theta`` by under 1 %: our reading of "small angles".
SMALL_ANGLE = 0.2447


def _extrema(v: Array) -> Array:
    """Values of the interior local extrema of ``v`` (maxima of v and of -v), largest magnitude first.

    A flat run of equal samples counts once, and only if both its neighbours are on the same side, as in
    ``scipy.signal.find_peaks`` (whose import alone costs ~1 s of every ``verify``; tested equal).
    """
    v = np.asarray(v, dtype=float)
    keep = np.concatenate([[True], v[1:] != v[:-1]]) if v.size else np.zeros(0, dtype=bool)
    w = v[keep]  # one sample per run of equal values
    if w.size < 3:
        return np.zeros(0)
    mid, left, right = w[1:-1], w[:-2], w[2:]
    is_ext = ((mid > left) & (mid > right)) | ((mid < left) & (mid < right))
    return np.sort(np.abs(mid[is_ext]))[::-1]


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


# --- Section 4's step dt = 0.25 s as a sampling period --------------------------------------------------

#: The step Section 4 lists among its simulation parameters.
PAPER_STEP = 0.25


def sampled_run(p: Params, period: float = PAPER_STEP, t_final: float = 25.0) -> dict[str, Any]:
    """The paper's Section 4 run with the control law sampled every ``period`` s and held (zero-order hold).

    The inputs ``[u'', tau]`` of the corrected law are computed from the state at ``t_k = k period`` and held
    until ``t_(k+1)``; in between, the plant (4)-(6) is integrated with DOP853 (rtol = atol = 1e-10). The run
    stops early when ``|u| <= 1e-6 m g`` (the singularity) or the state leaves a box of 1e6 (divergence).
    A minimal local loop: the general sampled-data simulator lives in :mod:`pvtol_sym.sim`.

    Returns
    -------
    dict
        ``t_end``, ``singular``, ``diverged``, ``u_min``, ``final_position_error_m``, ``theta_max_abs_rad``.
    """
    from scipy.integrate import solve_ivp

    if not (math.isfinite(period) and 0.0 < period <= t_final):
        raise ValueError(f"period must be in (0, t_final], got {period!r}")
    s = numeric.hover_state(p)
    ref = numeric.hover_reference(-1.0, 1.5)
    n = round(t_final / period)
    u_min, th_max = float(s[6]), 0.0
    singular = diverged = False
    t = 0.0
    for k in range(n):
        w = numeric.control(p, s, ref)
        if not np.all(np.isfinite(w)):
            singular = True
            break

        def rhs(_t: float, y: Array, w: Array = w) -> Array:
            return numeric.dynamics(p, y, w)

        def hit(_t: float, y: Array) -> float:
            return abs(float(y[6])) - 1e-6 * p.hover_thrust

        hit.terminal = True  # type: ignore[attr-defined]
        sol = solve_ivp(rhs, (k * period, (k + 1) * period), s, method="DOP853", rtol=1e-10, atol=1e-10,
                        events=hit, dense_output=False)
        u_min = min(u_min, float(np.min(sol.y[6])))
        th_max = max(th_max, float(np.max(np.abs(sol.y[4]))))
        s = sol.y[:, -1]
        t = float(sol.t[-1])
        if sol.status == 1:
            singular = True
            break
        if not np.all(np.isfinite(s)) or float(np.max(np.abs(s))) > 1e6:
            diverged = True
            break
    err = float(np.hypot(s[0] - ref[0], s[2] - ref[1]))
    return {"period_s": period, "t_end": t, "singular": singular, "diverged": diverged, "u_min": u_min,
            "final_position_error_m": err, "theta_max_abs_rad": th_max}
