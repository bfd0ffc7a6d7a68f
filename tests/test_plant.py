"""The mismatched closed loop (sim/plant.py): one model in simulate and in the batch, run by run.

Tolerances (measured on the cases below, then given a margin of 10-30x):

* final state, batch RK4 (dt = 0.01 s) vs solve_ivp (DOP853, 1e-10), smooth cases (mass/inertia mismatch,
  wind, zero-order hold with noise): measured <= 6e-11; asserted 1e-7, as tests/test_batch.py;
* with saturation the right-hand side has kinks (clip), where RK4 drops to low order: measured 4e-9 in the
  final state and 3e-7 N in the sampled minimum thrust; asserted 1e-6 and 1e-5;
* a singular run: the event time to within one step dt (the batch locates it by linear interpolation).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from pvtol_sym.core.errors import InputError
from pvtol_sym.core.limits import ActuatorLimits
from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import numeric
from pvtol_sym.sim.batch import simulate_batch
from pvtol_sym.sim.plant import Plant, PlantBatch, control_law, noise_normals
from pvtol_sym.sim.simulate import simulate
from pvtol_sym.studies.robust import mismatched_matrices
from tests.conftest import run_cli

P = Params()
REF = numeric.hover_reference(-1.0, 1.5)
S0 = numeric.hover_state(P)
SMOOTH_TOL = 1e-7
KINK_TOL = 1e-6
KINK_MIN_TOL = 1e-5

CASES = {
    "mass+inertia": (Plant.from_errors(P, 0.1, -0.05), SMOOTH_TOL, SMOOTH_TOL),
    "wind": (Plant(wind=(0.4, -0.3)), SMOOTH_TOL, SMOOTH_TOL),
    "zoh+noise": (Plant.from_errors(P, -0.1, 0.1, control_rate=50.0, noise=(0.01, 0.01, 0.01, 0.01, 1e-3, 1e-3),
                                    noise_seed=7, wind=(0.3, -0.2)), SMOOTH_TOL, SMOOTH_TOL),
    "saturation": (Plant(limits=ActuatorLimits(thrust_min=0.0, thrust_max=18.0, torque_max=0.05)), KINK_TOL,
                   KINK_MIN_TOL),
    "saturation+zoh": (Plant(control_rate=20.0, limits=ActuatorLimits(thrust_max=18.0, torque_max=0.05)), KINK_TOL,
                       KINK_MIN_TOL),
}


@pytest.mark.parametrize("name", list(CASES))
def test_batch_agrees_with_simulate(name: str) -> None:
    plant, tol, tol_min = CASES[name]
    a = simulate(P, S0, REF, 25.0, dt=0.01, plant=plant)
    b = simulate_batch(P, S0[None], REF, 25.0, 0.01, plant=plant)
    assert a.status == "completed" and not b.singular[0]
    np.testing.assert_allclose(b.final_state[0], a.states[-1], atol=tol)
    assert b.min_thrust[0] == pytest.approx(np.min(a.states[:, 6]), abs=tol_min)
    assert b.theta_max_abs[0] == pytest.approx(np.max(np.abs(a.states[:, 4])), abs=tol_min)
    assert b.limit_hit is not None and b.t_limit is not None
    assert bool(b.limit_hit[0]) == (a.t_limit is not None)
    if a.t_limit is not None:
        assert abs(b.t_limit[0] - a.t_limit) <= 0.01 + 1e-9
    if "saturation" in name:
        assert a.t_limit is not None  # the case does exercise the limits


def test_slow_sampling_reaches_the_singularity_in_both() -> None:
    plant = Plant(control_rate=1.0)
    a = simulate(P, S0, REF, 25.0, dt=0.01, plant=plant)
    b = simulate_batch(P, S0[None], REF, 25.0, 0.01, plant=plant)
    assert a.singular and b.singular[0]
    assert a.t_singular is not None and abs(b.t_singular[0] - a.t_singular) <= 0.01


def test_nominal_plant_equals_the_unmismatched_loop() -> None:
    a = simulate(P, S0, REF, 25.0, dt=0.01)
    b = simulate(P, S0, REF, 25.0, dt=0.01, plant=Plant())
    np.testing.assert_allclose(b.states, a.states, atol=1e-9)
    bb = simulate_batch(P, S0[None], REF, 25.0, 0.01, plant=Plant())
    b0 = simulate_batch(P, S0[None], REF, 25.0, 0.01)
    np.testing.assert_allclose(bb.final_state, b0.final_state, atol=1e-12)


def test_control_law_equals_numeric(rng: np.random.Generator) -> None:
    s = np.tile(S0, (50, 1)) + rng.normal(scale=0.3, size=(50, 8))
    r = rng.normal(size=(50, 10))
    want = numeric.control(P, s, r)
    ddu, tau = control_law(P, np.ascontiguousarray(s.T), np.ascontiguousarray(r.T))
    np.testing.assert_allclose(np.column_stack([ddu, tau]), want, rtol=1e-12, atol=1e-12)


def test_per_run_plants_do_not_depend_on_grouping() -> None:
    plants = [Plant.from_errors(P, e, -e, control_rate=rate, noise=(0.02,) * 6, noise_seed=k)
              for k, (e, rate) in enumerate([(0.1, 50.0), (-0.2, 20.0), (0.3, 10.0)])]
    s0 = np.tile(S0, (3, 1))
    together = simulate_batch(P, s0, REF, 10.0, 0.01, plant=PlantBatch.from_plants(P, plants))
    for i, pl in enumerate(plants):
        alone = simulate_batch(P, s0[i:i + 1], REF, 10.0, 0.01, plant=pl)
        np.testing.assert_array_equal(alone.final_state[0], together.final_state[i])


def test_noise_stream_is_standard_normal_and_counter_based() -> None:
    seeds = np.arange(20000, dtype=np.uint64)
    z = noise_normals(seeds, 3)
    assert z.shape == (6, 20000)
    # 120 000 draws: the mean's standard error is 0.0029 and the variance's 0.0041; 5 sigma bounds.
    assert abs(float(z.mean())) < 5 * 0.0029
    assert abs(float(z.var()) - 1.0) < 5 * 0.0041
    np.testing.assert_array_equal(noise_normals(seeds[7:8], 3)[:, 0], z[:, 7])
    assert not np.array_equal(noise_normals(seeds, 4), z)


def test_altitude_error_follows_the_affine_mismatch_model() -> None:
    """Vertical flight (x at the target): the simulated altitude error equals exp(A t)(e0 - e*) + e*."""
    for sigma in (0.8, 1.25):
        plant = Plant(mass=P.m / sigma)
        s0 = numeric.hover_state(P, x=-1.0)
        res = simulate(P, s0, REF, 10.0, dt=0.05, plant=plant)
        a, b = mismatched_matrices(P, sigma)
        e_star = -np.linalg.solve(a, b)
        xi = res.flat  # true flat state with the plant's mass
        e = np.column_stack([xi[:, 1] - 1.5, xi[:, 3], xi[:, 5], xi[:, 7]])
        pred = np.array([sla.expm(a * t) @ (e[0] - e_star) + e_star for t in res.t])
        np.testing.assert_allclose(e, pred, atol=1e-7)
        assert e_star[0] == pytest.approx(P.k_alt[2] * P.g * (sigma - 1) / (P.k_alt[0] * sigma), rel=1e-12)


def test_bad_plants_are_input_errors() -> None:
    with pytest.raises(InputError, match="plant mass"):
        Plant(mass=-1.0)
    with pytest.raises(InputError, match="control rate"):
        Plant(noise=(0.1,) * 6)
    with pytest.raises(InputError, match="whole number of RK4 steps"):
        simulate_batch(P, S0[None], REF, 1.0, 0.01, plant=Plant(control_rate=30.0))
    with pytest.raises(InputError, match="greater than -1"):
        Plant.from_errors(P, mass_error=-1.0)


def test_cli_simulate_with_a_plant() -> None:
    import json

    r = run_cli("simulate", "--mass-error", "0.1", "--control-rate", "50", "--torque-max", "0.05", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["plant"]["mass"] == pytest.approx(1.98) and out["plant"]["control_rate"] == 50.0
    assert out["limit_hit"] is True and out["t_limit"] is not None
    plain = json.loads(run_cli("simulate", "--json").stdout)
    assert "plant" not in plain  # the unmismatched summary keeps its keys
    bad = run_cli("simulate", "--plant-mass", "-1")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "plant mass" in bad.stderr


def test_fused_continuous_stage_equals_the_model(rng: np.random.Generator) -> None:
    from pvtol_sym.sim.batch import _fused_continuous
    from pvtol_sym.sim.plant import plant_rhs

    s = np.ascontiguousarray((np.tile(S0, (40, 1)) + rng.normal(scale=0.3, size=(40, 8))).T)
    r = np.ascontiguousarray(rng.normal(size=(40, 10)).T)
    mass, inertia = rng.uniform(1.0, 2.5, 40), rng.uniform(0.5, 1.0, 40)
    wind = (rng.normal(size=40), rng.normal(size=40))
    coef = (1.0 / mass, P.J / inertia, wind[0] / mass, wind[1] / mass - P.g)
    got, _ = _fused_continuous(P, coef, s, r, True)
    ddu, tau_ref = control_law(P, s, r, True)
    want = plant_rhs(P.g, mass, inertia, ActuatorLimits(), wind, s, ddu, tau_ref)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
