"""Tracking studies: each scenario flown with and without feed-forward, decay rates and steady errors."""

from __future__ import annotations

from typing import Any

import numpy as np

from pvtol_sym.core.params import Params
from pvtol_sym.sim.simulate import DECAY_FIT_SPAN, LATE_WINDOW, simulate

__all__ = [
    "tracking_study",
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
    (:func:`pvtol_sym.sim.trajectories.linear_error_response`).

    Returns
    -------
    dict
        Numbers (JSON-ready) plus the two :class:`SimResult` under the private key ``"_runs"``.
    """
    from pvtol_sym.sim import trajectories as tr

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
