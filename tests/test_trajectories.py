"""References and their derivatives; tracking error decay against the closed-loop poles (Theorem 2) and the
error left by omitting the feed-forward, against the transfer-function prediction."""

from __future__ import annotations

import numpy as np
import pytest

from pvtol_sym.core.errors import InputError
from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import numeric
from pvtol_sym.sim.tracking import tracking_study
from pvtol_sym.sim.trajectories import (
    SCENARIOS,
    Circle,
    FigureEight,
    SetPoint,
    Transition,
    closed_form_error,
    fit_decay_rate,
    scenario,
    slowest_decay_rate,
    smoothstep9,
    state_on_reference,
    steady_state_error_amplitude,
)

P = Params()
REFS = [SetPoint(), Circle(), FigureEight(), Transition(), Circle(center=(1, 2), radius=0.3, omega=1.3)]


@pytest.mark.parametrize("ref", REFS, ids=lambda r: r.name)
def test_derivatives_are_consistent(ref) -> None:  # type: ignore[no-untyped-def]
    # Central differences with h = 1e-4: truncation ~h^2 |q^(k+2)| / 6 < 1e-7, rounding ~1e-16 / h = 1e-12.
    t = np.linspace(0.3, 9.7, 41)
    h = 1e-4
    d = ref.derivatives(t)
    fd = (ref.derivatives(t + h) - ref.derivatives(t - h)) / (2 * h)
    np.testing.assert_allclose(fd[:, :4], d[:, 1:], atol=1e-6)
    r = ref.evaluate(t)
    assert r.shape == (41, 10)
    np.testing.assert_array_equal(r[7], ref(float(t[7])))
    np.testing.assert_array_equal(r[:, 8:], d[:, 4])


def test_smoothstep_boundary_conditions_exact() -> None:
    s = smoothstep9(np.array([-1.0, 0.0, 1.0, 2.0]))
    np.testing.assert_array_equal(s[:, 0], [0.0, 0.0, 1.0, 1.0])
    np.testing.assert_array_equal(s[:, 1:], 0.0)
    mid = smoothstep9(np.array([0.5]))[0]
    assert mid[0] == 0.5 and mid[1] > 0  # monotone rise through the middle


def test_transition_fourth_derivative_continuous_at_ends() -> None:
    tr = Transition(t_start=1.0, duration=4.0)
    for t_edge in (1.0, 5.0):
        # The fifth derivative jumps (|q^(5)| <= 15120 |dq| / T^5 ~ 22 here), so across +-1e-9 s every
        # derivative up to the fourth moves by under 1e-7.
        inside = tr.derivatives(np.array([t_edge - 1e-9, t_edge + 1e-9]))
        np.testing.assert_allclose(inside[0], inside[1], atol=1e-7)


def test_bad_trajectory_arguments() -> None:
    with pytest.raises(InputError, match="radius"):
        Circle(radius=-1)
    with pytest.raises(InputError, match="omega"):
        FigureEight(omega=float("nan"))
    with pytest.raises(InputError, match="center"):
        Circle(center=(1.0,))  # type: ignore[arg-type]
    with pytest.raises(InputError, match="unknown scenario"):
        scenario("loop", P)


def test_state_on_reference_has_zero_error() -> None:
    ref = Circle()
    for t in (0.0, 1.3):
        s = state_on_reference(P, ref, t)
        np.testing.assert_allclose(numeric.flat_state(P, s), ref(t)[:8], atol=1e-12)


def test_scenarios_build() -> None:
    for name in SCENARIOS:
        sc = scenario(name, P)
        assert sc.s0.shape == (8,) and sc.t_final > 0


def test_steady_state_amplitude_formula() -> None:
    # omega -> 0: the error vanishes like omega^4 / k1; large omega: the error tends to the amplitude itself.
    assert steady_state_error_amplitude(P.k_tra, 2.0, 1e-3) == pytest.approx(2.0 * 1e-12 / P.k_tra[0], rel=1e-2)
    assert steady_state_error_amplitude(P.k_tra, 2.0, 1e3) == pytest.approx(2.0, rel=1e-2)


def test_fit_decay_rate_recovers_a_known_exponential() -> None:
    t = np.linspace(0, 10, 101)
    assert fit_decay_rate(t, 3.0 * np.exp(-0.7 * t), 1.0, 9.0) == pytest.approx(0.7, rel=1e-12)
    with pytest.raises(ValueError, match="fewer than 3"):
        fit_decay_rate(t, np.exp(-t), 20.0, 30.0)


@pytest.mark.parametrize("name", ["circle", "figure8"])
def test_tracking_error_decays_at_slowest_pole_rate(name: str) -> None:
    st = tracking_study(P, name)
    ff = st.with_feedforward
    rate = slowest_decay_rate(P.k_alt)
    assert st.slowest_pole_rate == pytest.approx(rate)
    # Exact linearisation: the flat error is exp(A_cl t) e0 up to the integrator (1e-10 tolerances).
    assert ff.max_deviation_from_closed_form < 1e-7
    # The fitted rate over 4/alpha..14/alpha (15.4..53.9 s) is within 1 % of -max Re(pole) (the second
    # slowest pole, -0.37, still biases it by ~0.1 %), and equals the fit of the closed form itself to 1e-6.
    assert ff.fitted_decay_rate == pytest.approx(rate, rel=1e-2)
    assert ff.fitted_decay_rate == pytest.approx(ff.closed_form_fitted_decay_rate, rel=1e-6)
    assert ff.final_error_norm < 1e-5 * ff.initial_error_norm


@pytest.mark.parametrize("name", ["circle", "figure8"])
def test_no_feedforward_leaves_predicted_steady_state_error(name: str) -> None:
    st = tracking_study(P, name)
    nf = st.without_feedforward
    pred = nf.predicted_steady_state_amplitude
    for ch in ("x", "z"):
        assert pred[ch] > 1e-2  # a real, visible error: the fourth derivative is not zero
        # Late window starts at 40 s, where the transient is exp(-0.26 * 40) ~ 3e-5 of its start (~2 m):
        # 1e-4 m absolute covers it.
        assert nf.late_error_amplitude[ch] == pytest.approx(pred[ch], abs=1e-4)
    assert nf.max_late_deviation_from_steady_state < 1e-4
    assert nf.max_deviation_from_linear_prediction < 1e-7


def test_transition_exact_with_feedforward_not_without() -> None:
    st = tracking_study(P, "transition", t_final=20.0)
    assert st.with_feedforward.initial_error_norm == 0.0
    assert st.with_feedforward.max_deviation_from_closed_form < 1e-7
    assert st.without_feedforward.max_position_error > 0.1
    assert st.without_feedforward.max_deviation_from_linear_prediction < 1e-7


def test_closed_form_error_matches_expm_fallback() -> None:
    # Gains with a repeated pole (s + 1)^4 exercise the expm branch; both must satisfy e(0) = e0.
    p4 = Params(k_tra=(1.0, 4.0, 6.0, 4.0), k_alt=(1.0, 4.0, 6.0, 4.0))
    e0 = np.arange(1.0, 9.0)
    np.testing.assert_allclose(closed_form_error(p4, e0, np.array([0.0]))[0], e0, atol=1e-12)
    t = np.array([0.5, 2.0])
    e = closed_form_error(P, e0, t)
    e2 = closed_form_error(p4, e0, t)
    assert e.shape == e2.shape == (2, 8)
    # (s+1)^4: x(t) = e^{-t} (x0 + ...); check the first component against the explicit formula.
    x0, v0, a0, j0 = e0[0::2]
    tt = 2.0
    c = [x0, v0 + x0, (a0 + 2 * v0 + x0) / 2, (j0 + 3 * a0 + 3 * v0 + x0) / 6]
    assert e2[1, 0] == pytest.approx(np.exp(-tt) * (c[0] + c[1] * tt + c[2] * tt**2 + c[3] * tt**3), rel=1e-12)
