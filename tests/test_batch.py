"""The vectorised RK4 batch simulator: its fused right-hand side against numeric.py, its runs against single
solve_ivp runs, the per-run singularity detection and the bookkeeping."""

from __future__ import annotations

import numpy as np
import pytest

from pvtol_sym.core.errors import InputError
from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import numeric
from pvtol_sym.sim.batch import closed_loop_rhs, simulate_batch
from pvtol_sym.sim.simulate import simulate
from pvtol_sym.sim.trajectories import Circle

P = Params()
# RK4 with dt = 0.01 s against DOP853 at 1e-10: measured differences ~5e-11 in the final state (25 s, paper
# scenario) and < 1e-9 for the random starts below; 1e-7 leaves margin without hiding a wrong formula
# (a wrong sign or a missing term moves the state by >= 1e-3).
TOL = 1e-7


def _random_states(n: int, seed: int, spread: float = 1.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    s = np.tile(numeric.hover_state(P), (n, 1))
    s[:, [0, 2]] += spread * rng.uniform(-3, 3, (n, 2))
    s[:, [1, 3]] += spread * rng.uniform(-1, 1, (n, 2))
    s[:, 4] += spread * rng.uniform(-0.3, 0.3, n)
    s[:, 5] += spread * rng.uniform(-0.3, 0.3, n)
    s[:, 6] *= rng.uniform(0.7, 1.3, n)
    s[:, 7] += spread * rng.uniform(-2, 2, n)
    return s


@pytest.mark.parametrize("feedforward", [True, False])
def test_fused_rhs_equals_numeric(feedforward: bool) -> None:
    s = _random_states(200, 0, spread=2.0)
    rng = np.random.default_rng(1)
    r = rng.normal(size=(200, 10))
    p = Params(m=0.7, J=0.2, g=3.7, k_tra=(2.0, 6.0, 6.5, 3.5))
    want = numeric.dynamics(p, s, numeric.control(p, s, r, feedforward))
    got, vz = closed_loop_rhs(p, np.ascontiguousarray(s.T), np.ascontiguousarray(r.T), feedforward)
    np.testing.assert_allclose(got.T, want, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(vz, numeric.linear_input(p, s, r, feedforward)[:, 1], rtol=1e-12, atol=1e-12)


def test_batch_equals_single_runs() -> None:
    s0 = _random_states(6, 2)
    r = numeric.hover_reference(-1.0, 1.5)
    b = simulate_batch(P, s0, r, 25.0, 0.01)
    assert b.n == 6 and not b.singular.any()
    for i in range(6):
        one = simulate(P, s0[i], r, 25.0, dt=0.01)
        np.testing.assert_allclose(b.final_state[i], one.states[-1], atol=TOL)
        # Same 0.01 s grid, so the sampled extremes agree to the state tolerance.
        assert b.min_thrust[i] == pytest.approx(np.min(one.states[:, 6]), abs=TOL)
        assert b.max_thrust[i] == pytest.approx(np.max(one.states[:, 6]), abs=TOL)
        assert b.theta_max_abs[i] == pytest.approx(np.max(np.abs(one.states[:, 4])), abs=TOL)
        assert b.min_vertical_accel[i] == pytest.approx(np.min(one.flat[:, 5] + P.g), abs=TOL)
        # The sampling bound covers the gap to the dense solution's minimum (checked on a 10x finer grid).
        fine = simulate(P, s0[i], r, 25.0, dt=0.001)
        assert np.min(fine.states[:, 6]) >= b.min_thrust[i] - b.min_thrust_sampling_error[i] - TOL


def test_batch_tracks_a_trajectory_and_per_run_references() -> None:
    s0 = _random_states(3, 3)
    ref = Circle()
    b = simulate_batch(P, s0, ref, 10.0, 0.01, feedforward=False, record_every=100)
    for i in range(3):
        one = simulate(P, s0[i], ref, 10.0, dt=0.01, feedforward=False)
        np.testing.assert_allclose(b.final_state[i], one.states[-1], atol=TOL)
        assert b.states_record is not None and b.t_record is not None
        np.testing.assert_allclose(b.states_record[i], one.states[::100], atol=TOL)
    refs = np.stack([numeric.hover_reference(x, 1.0) for x in (-1.0, 0.0, 2.0)])
    b2 = simulate_batch(P, s0, refs, 10.0)
    for i in range(3):
        one = simulate(P, s0[i], refs[i], 10.0)
        np.testing.assert_allclose(b2.final_state[i], one.states[-1], atol=TOL)


def test_singular_runs_are_flagged_and_stopped() -> None:
    s0 = np.tile(numeric.hover_state(P), (4, 1))
    refs = np.stack([numeric.hover_reference(0.0, z) for z in (1.0, -100.0, -200.0, 2.0)])
    refs[3, 0] = 3.0
    b = simulate_batch(P, s0, refs, 25.0, 0.01)
    np.testing.assert_array_equal(b.singular, [False, True, True, False])
    for i in (1, 2):
        one = simulate(P, s0[i], refs[i], 25.0)
        assert one.singular
        # Located within the step by linear interpolation of u: well inside one step.
        assert abs(b.t_singular[i] - one.t_singular) < 0.01
        assert b.final_time[i] <= one.t_singular <= b.final_time[i] + 0.01
        assert np.all(np.isfinite(b.final_state[i])) and b.final_state[i, 6] > 0
    assert np.isnan(b.t_singular[[0, 3]]).all()
    assert b.n_singular == 2 and "2 reached the singularity" in b.summary()


def test_u_min_threshold_and_start_at_singularity() -> None:
    s0 = np.tile(numeric.hover_state(P), (3, 1))
    s0[2, 6] = 0.0
    refs = np.stack([numeric.hover_reference(0.0, z) for z in (1.0, -30.0, 0.0)])
    b = simulate_batch(P, s0, refs, 10.0, 0.01, u_min=10.0)
    assert b.below_u_min is not None and b.t_below_u_min is not None
    assert not b.below_u_min[0] and b.below_u_min[1]
    assert 0 < b.t_below_u_min[1] < 10
    assert b.singular[2] and b.t_singular[2] == 0.0
    one = simulate(P, s0[1], refs[1], 10.0)
    i = int(np.nonzero(one.states[:, 6] < 10.0)[0][0])
    assert abs(b.t_below_u_min[1] - one.t[i]) <= 0.01 + 1e-9


def test_progress_callback() -> None:
    calls: list[tuple[int, int]] = []
    simulate_batch(P, numeric.hover_state(P), numeric.hover_reference(), 1.0, 0.01,
                   progress=lambda k, n: calls.append((k, n)))
    assert calls and calls[-1] == (100, 100) and len(calls) <= 11


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"s0s": np.zeros((2, 7))}, "shape"),
        ({"s0s": [[np.nan] * 8]}, "not finite"),
        ({"reference": np.zeros(9)}, "reference"),
        ({"dt": -0.1}, "dt"),
        ({"record_every": 0}, "record_every"),
    ],
)
def test_bad_inputs(kwargs: dict[str, object], match: str) -> None:
    args: dict[str, object] = {"s0s": numeric.hover_state(P)[None], "reference": numeric.hover_reference(),
                               "dt": 0.01, "record_every": None}
    args.update(kwargs)
    with pytest.raises(InputError, match=match):
        simulate_batch(P, args["s0s"], args["reference"], 1.0, args["dt"],  # type: ignore[arg-type]
                       record_every=args["record_every"])  # type: ignore[arg-type]
