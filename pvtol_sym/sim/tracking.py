"""Tracking studies: each scenario flown with and without feed-forward, decay rates and steady errors."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from pvtol_sym.core.params import Params
from pvtol_sym.sim import trajectories as tr
from pvtol_sym.sim.simulate import DECAY_FIT_SPAN, LATE_WINDOW, SimResult, simulate

__all__ = ["FeedforwardRun", "NoFeedforwardRun", "TrackingStudy", "tracking_study"]



@dataclass(frozen=True)
class FeedforwardRun:
    """The run with the reference's fourth derivatives fed forward (Theorem 2 with the missing term)."""

    status: str
    initial_error_norm: float
    final_error_norm: float
    max_position_error_late: float
    max_deviation_from_closed_form: float
    fit_window: tuple[float, float]
    fitted_decay_rate: float | None
    closed_form_fitted_decay_rate: float | None


@dataclass(frozen=True)
class NoFeedforwardRun:
    """The run as the paper's law (87) flies it: no fourth-derivative feed-forward."""

    status: str
    max_position_error: float
    late_error_amplitude: dict[str, float]
    predicted_steady_state_amplitude: dict[str, float]
    #: Only meaningful for periodic references (None otherwise: see ``late_error_amplitude``).
    max_late_deviation_from_steady_state: float | None
    max_deviation_from_linear_prediction: float


@dataclass(frozen=True)
class TrackingStudy:
    """One scenario flown with and without feed-forward, and its comparison with the linear predictions."""

    scenario: str
    description: str
    reference: str
    t_final: float
    slowest_pole_rate: float
    with_feedforward: FeedforwardRun
    without_feedforward: NoFeedforwardRun
    run_feedforward: SimResult = field(repr=False)
    run_no_feedforward: SimResult = field(repr=False)

    def as_json(self) -> dict[str, Any]:
        """The numbers (the runs themselves are left out)."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if not f.name.startswith("run_")}
        out["with_feedforward"] = asdict(self.with_feedforward)
        out["with_feedforward"]["fit_window"] = list(self.with_feedforward.fit_window)
        out["without_feedforward"] = asdict(self.without_feedforward)
        return out


def tracking_study(p: Params, name: str, *, t_final: float | None = None, dt: float = 0.01) -> TrackingStudy:
    """Fly scenario ``name`` with and without feed-forward and compare with the linear predictions.

    With feed-forward the flat error must equal ``exp(A_cl t) e0`` (Theorem 2, exact linearisation), so
    ``log||e||`` decays at the slowest pole's rate; the fit over :data:`DECAY_FIT_SPAN` (times 1/alpha; no fit
    when the run is shorter than the window's end) is compared with ``-max Re(pole)``. Without feed-forward
    the error is driven by the reference's fourth derivative; its late amplitude over the last
    :data:`LATE_WINDOW` seconds is compared with the transfer-function prediction, and the whole error
    history with the linear forced response (:func:`pvtol_sym.sim.trajectories.linear_error_response`).

    Parameters
    ----------
    p : Params
    name : str
        A scenario of :data:`pvtol_sym.sim.trajectories.SCENARIOS`.
    t_final : float, optional
        Horizon [s] (default the scenario's).
    dt : float
        Output spacing [s].

    Returns
    -------
    TrackingStudy
    """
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
    periodic = amp_x > 0 or amp_z > 0
    return TrackingStudy(
        scenario=name,
        description=sc.description,
        reference=sc.reference.describe(),
        t_final=float(with_ff.t[-1]),
        slowest_pole_rate=rate,
        with_feedforward=FeedforwardRun(
            status=with_ff.status,
            initial_error_norm=float(norm[0]),
            final_error_norm=float(norm[-1]),
            max_position_error_late=float(np.max(np.hypot(e[late_ff, 0], e[late_ff, 1]))),
            max_deviation_from_closed_form=float(np.max(np.abs(e - pred))),
            fit_window=(lo, hi),
            fitted_decay_rate=fitted,
            closed_form_fitted_decay_rate=pred_fitted,
        ),
        without_feedforward=NoFeedforwardRun(
            status=without.status,
            max_position_error=float(np.max(np.hypot(e_nf[:, 0], e_nf[:, 1]))),
            late_error_amplitude={"x": float(np.max(np.abs(e_nf[late, 0]))),
                                  "z": float(np.max(np.abs(e_nf[late, 1])))},
            predicted_steady_state_amplitude={"x": amp_x, "z": amp_z},
            max_late_deviation_from_steady_state=(
                float(np.max(np.abs(e_nf[late, :2] - tr.steady_state_error(p, sc.reference, without.t[late]))))
                if periodic else None
            ),
            max_deviation_from_linear_prediction=float(np.max(np.abs(e_nf - lin))),
        ),
        run_feedforward=with_ff,
        run_no_feedforward=without,
    )
