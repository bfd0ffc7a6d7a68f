"""Closed-loop simulator: the paper's scenario against the closed-form flat response, the singularity event,
counterexample replay, the Section 4 observations and the ``simulate`` command."""

from __future__ import annotations

import json
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.optimize import brentq

from pvtol_sym.cli.main import main
from pvtol_sym.core.errors import InputError
from pvtol_sym.core.params import Params, channel_matrix
from pvtol_sym.dynamics import numeric
from pvtol_sym.dynamics.laws import LAW_NAMES, named_law, printed_law
from pvtol_sym.sim.replay import replay_counterexample
from pvtol_sym.sim.simulate import settling_time, simulate, summarize
from pvtol_sym.verify.section4 import paper_section4_observations

from .conftest import run_cli

P = Params()
# DOP853 at rtol = atol = 1e-10 over 25 s: the flat error follows exp(A t) e0 to ~5e-9 (measured), so states
# derived from it agree to 1e-7 and crossing times to 1e-5 s (the error's slope at the 2 % crossing is
# ~0.05 m/s, so 5e-9 m of error moves the crossing by ~1e-7 s).
TOL_STATE = 1e-7
TOL_TIME = 1e-5


def _closed_form_paper(t: np.ndarray, x_d: float = -1.0, z_d: float = 1.5) -> dict[str, np.ndarray]:
    """Independent answer: under exact linearisation each channel's error is exp(A_cl t) e0 (Theorem 2)."""
    out = {}
    for name, gains, e0 in (("x", P.k_tra, [0.0 - x_d, 0, 0, 0]), ("z", P.k_alt, [0.0 - z_d, 0, 0, 0])):
        a = channel_matrix(gains)
        out[name] = np.array([sla.expm(a * ti) @ np.array(e0) for ti in t])
    ax, bz = out["x"][:, 2], out["z"][:, 2] + P.g  # x'' and z'' + g (reference derivatives are zero)
    out["u"] = P.m * np.hypot(ax, bz)
    out["theta"] = np.arctan2(-ax, bz)
    out["pos"] = np.stack([out["x"][:, 0] + x_d, out["z"][:, 0] + z_d], axis=1)
    return out


def test_paper_json_matches_closed_form(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    for key in ("u_min", "u_max", "theta_max_abs", "final_state", "singularity_reached", "settling_time"):
        assert key in got
    t = np.linspace(0.0, 25.0, 2501)
    cf = _closed_form_paper(t)
    assert got["singularity_reached"] is False
    assert got["u_min"] == pytest.approx(np.min(cf["u"]), abs=TOL_STATE)
    assert got["u_max"] == pytest.approx(np.max(cf["u"]), abs=TOL_STATE)
    assert got["theta_max_abs"] == pytest.approx(np.max(np.abs(cf["theta"])), abs=TOL_STATE)
    xi_end = np.empty(8)
    xi_end[0::2] = cf["x"][-1] + np.array([-1.0, 0, 0, 0])
    xi_end[1::2] = cf["z"][-1] + np.array([1.5, 0, 0, 0])
    s_end = numeric.flat_state_inverse(P, xi_end)
    np.testing.assert_allclose(got["final_state"], s_end, atol=TOL_STATE)

    # Settling time from the closed form, same definition: last exit from 2 % of the peak position error.
    def err(tt: float) -> float:
        c = _closed_form_paper(np.array([tt]))
        return float(np.hypot(*(c["pos"][0] - [-1.0, 1.5])))

    e_grid = np.hypot(cf["pos"][:, 0] + 1.0, cf["pos"][:, 1] - 1.5)
    level = 0.02 * np.max(e_grid)
    i = int(np.nonzero(e_grid > level)[0][-1])
    t_s = brentq(lambda tt: err(tt) - level, t[i], t[i + 1], xtol=1e-12)
    assert got["settling_time"] == pytest.approx(t_s, abs=TOL_TIME)
    assert 5.0 < t_s < 25.0  # a real crossing inside the run, not an edge case


def test_paper_numbers_reported() -> None:
    res = simulate(P, numeric.hover_state(P), numeric.hover_reference(-1.0, 1.5), 25.0)
    s = summarize(res)
    # The thrust stays within 3 % of m g and the attitude within 1.2 deg (the closed form gives the same).
    assert 0.97 * P.hover_thrust < s["u_min"] < P.hover_thrust < s["u_max"] < 1.04 * P.hover_thrust
    assert 0.01 < s["theta_max_abs"] < 0.03


def _vertical_singular_time(z_d: float) -> float:
    """Pure vertical motion: theta = 0 and u = m (z'' + g) with z'' from the closed form."""
    a = channel_matrix(P.k_alt)
    e0 = np.array([0.0 - z_d, 0, 0, 0])
    eps = 1e-6 * P.hover_thrust

    def u_minus_eps(t: float) -> float:
        return P.m * ((sla.expm(a * t) @ e0)[2] + P.g) - eps

    ts = np.linspace(0.0, 5.0, 5001)
    vals = np.array([u_minus_eps(t) for t in ts])
    i = int(np.nonzero(vals <= 0)[0][0])
    return float(brentq(u_minus_eps, ts[i - 1], ts[i], xtol=1e-13))


def test_singularity_event_time_state_and_summary() -> None:
    res = simulate(P, numeric.hover_state(P), numeric.hover_reference(0.0, -100.0), 25.0)
    assert res.singular and res.status == "singular"
    assert res.t_singular == pytest.approx(_vertical_singular_time(-100.0), abs=1e-8)
    assert res.state_singular is not None
    assert abs(res.state_singular[6]) == pytest.approx(res.u_eps, rel=1e-6)
    assert res.t[-1] == res.t_singular
    text = res.summary()
    assert "singularity" in text and f"{res.t_singular:.6g}" in text
    s = summarize(res)
    assert s["singularity_reached"] is True
    assert s["singularity"]["t"] == res.t_singular
    assert s["singularity"]["distance_to_u0"] == pytest.approx(res.u_eps, rel=1e-6)
    assert s["settling_time"] is None


def test_event_catches_a_step_that_jumps_over_zero() -> None:
    # A large output step makes u pass through zero within one solver step; an event on |u| - eps would see
    # the same sign at both ends of that step and miss it (the base code did: u ended at -20 N).
    res = simulate(P, numeric.hover_state(P), numeric.hover_reference(0.0, -200.0), 5.0)
    assert res.singular
    assert np.all(res.states[:, 6] > 0)


def test_custom_control_hook_and_feedforward_flag() -> None:
    s0 = numeric.hover_state(P)
    r = numeric.hover_reference(-1.0, 1.5)
    a = simulate(P, s0, r, 5.0)
    b = simulate(P, s0, r, 5.0, control=lambda p, s, rr: numeric.control(p, s, rr, True))
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.inputs, b.inputs, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"s0": [0.0] * 7}, "8 finite numbers"),
        ({"s0": [0, 0, 0, 0, 0, 0, 0, 0]}, "singularity"),
        ({"t_final": -1.0}, "t_final"),
        ({"dt": 0.0}, "dt"),
        ({"dt": 30.0}, "longer than"),
    ],
)
def test_bad_inputs(kwargs: dict[str, object], match: str) -> None:
    args: dict[str, object] = {"s0": numeric.hover_state(P), "t_final": 1.0, "dt": 0.01}
    args.update(kwargs)
    with pytest.raises(InputError, match=match):
        simulate(P, args["s0"], numeric.hover_reference(), args["t_final"], dt=args["dt"])  # type: ignore[arg-type]


def test_settling_time_none_when_not_settled() -> None:
    res = simulate(P, numeric.hover_state(P), numeric.hover_reference(-1.0, 1.5), 4.0)
    assert settling_time(res) is None


CX = {"initial_state": list(numeric.hover_state(P)), "reference": list(numeric.hover_reference(0.0, -100.0)),
      "t_fail": 0.6}


def test_replay_counterexample_reaches_zero_thrust() -> None:
    rep = replay_counterexample(P, CX)
    assert rep.reached and rep.law == "corrected"
    assert rep.t_fail == pytest.approx(_vertical_singular_time(-100.0), abs=1e-8)
    assert rep.run.t[-1] < 1.5 * 0.6 + 1.0
    # The record of a replay replays to the same failure time, whatever the output spacing.
    again = replay_counterexample(P, {**rep.record("again"), "t_final": 3.0})
    assert again.t_fail == pytest.approx(rep.t_fail, abs=1e-9)


@pytest.mark.parametrize(
    ("cx", "match"),
    [
        ({"reference": [0] * 10}, "initial_state"),
        ({**CX, "reference": [0] * 9}, "10 finite"),
        ({**CX, "initial_state": ["a"] * 8}, "not a list of numbers"),
        ({**CX, "t_fail": -1}, "t_fail"),
    ],
)
def test_replay_bad_counterexample(cx: dict[str, object], match: str) -> None:
    with pytest.raises(InputError, match=match):
        replay_counterexample(P, cx)


def test_section4_observations_structure_and_values() -> None:
    res = simulate(P, numeric.hover_state(P), numeric.hover_reference(-1.0, 1.5), 25.0)
    obs = paper_section4_observations(P, res)
    ids = [o["id"] for o in obs]
    assert len(ids) == len(set(ids)) >= 6
    for o in obs:
        assert set(o) == {"id", "statement", "measured", "holds"}
        assert isinstance(o["holds"], bool)
    by = {o["id"]: o for o in obs}
    assert by["s4_thrust_never_zero"]["measured"]["u_min"] == summarize(res)["u_min"]
    assert all(o["holds"] for o in obs)


def test_section4_observations_can_fail() -> None:
    # Fed a run that hits the singularity, the thrust statements must come out false.
    res = simulate(P, numeric.hover_state(P), numeric.hover_reference(0.0, -100.0), 25.0)
    by = {o["id"]: o for o in paper_section4_observations(P, res)}
    assert by["s4_thrust_never_zero"]["holds"] is False
    assert by["s4_thrust_not_close_to_zero"]["holds"] is False
    assert by["s4_reaches_desired_state"]["holds"] is False


# --- command line --------------------------------------------------------------------------------------


def test_cli_text_output(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--scenario", "transition", "--t-final", "10"]) == 0
    out = capsys.readouterr().out
    # The transition is tracked to integrator noise (~1e-9 m): no settling time against a band of noise.
    assert out.startswith("transition:") and "already settled" in out and "settling time" not in out
    assert main(["simulate", "--t-final", "10"]) == 0
    out = capsys.readouterr().out
    assert "settling time (2 % of the peak error 1.8 m) = 9.3917 s" in out


def test_settling_against_noise_floor() -> None:
    from pvtol_sym.sim import trajectories as tr
    from pvtol_sym.sim.simulate import noise_floor

    sc = tr.scenario("transition", P)
    res = simulate(P, sc.s0, sc.reference, 10.0)
    s = summarize(res)
    assert s["max_position_error"] < noise_floor(res) == pytest.approx(1e-8 * 1.5)
    assert s["settling"] == "already settled" and s["settling_time"] == 0.0
    step = summarize(simulate(P, sc.s0, tr.SetPoint(-1.0, 1.5), 25.0))
    assert step["settling"] == "settled" and step["settling_time"] > 1.0


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--dt", "-1"], "--dt"),
        (["--t-final", "nan"], "--t-final"),
        (["--initial-state", "1,2"], "--initial-state"),
        (["--initial-state", "0,0,0,0,0,0,0,0"], "singularity"),
        (["--scenario", "nope"], "invalid choice"),
        (["--scenario", "circle", "--target", "1,2"], "--target"),
        (["--target", "1"], "--target"),
        (["--gains-alt", "1,1,1,1"], "gains-alt"),
        (["--counterexample", "/nonexistent/cx.json"], "cannot read"),
    ],
)
def test_cli_bad_input_one_line_exit_2(argv: list[str], match: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(["simulate", *argv]))
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pvtol-sym: error:") and match in err


def test_cli_counterexample_file_and_plot(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    f = tmp_path / "cx.json"
    f.write_text(json.dumps(CX))
    png = tmp_path / "cx.png"
    assert main(["simulate", "--counterexample", str(f), "--json", "--plot", str(png)]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["singularity_reached"] is True
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bad = tmp_path / "bad.json"
    bad.write_text("[1, 2")
    assert main(["simulate", "--counterexample", str(bad)]) == 2


def test_cli_from_claim_uses_claims_module(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    claim = types.SimpleNamespace(id="thm3", counterexample=CX)
    holds = types.SimpleNamespace(id="thm1", counterexample=None)
    fake = types.ModuleType("pvtol_sym.verify.claims")
    fake.verify_all = lambda p=None: [holds, claim]  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "pvtol_sym.verify.claims", fake)
    assert main(["simulate", "--from-claim", "thm3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["singularity_reached"] is True
    assert main(["simulate", "--from-claim", "thm1"]) == 2
    assert "no counterexample" in capsys.readouterr().err
    assert main(["simulate", "--from-claim", "zzz"]) == 2
    assert "unknown claim" in capsys.readouterr().err


def test_replay_uses_the_named_control_law() -> None:
    printed = replay_counterexample(P, {**CX, "control": "eq87", "t_final": 2.0})
    via_arg = replay_counterexample(P, {**CX, "t_final": 2.0}, control=printed_law("eq87"))
    assert printed.law == "eq87" and printed.reached
    np.testing.assert_array_equal(printed.run.states, via_arg.run.states)
    # With a lateral error the printed E^-1 entry (2,1) flies differently from the corrected law.
    cx2 = {**CX, "reference": list(numeric.hover_reference(-1.0, 1.5)), "t_fail": None, "t_final": 5.0}
    flown = replay_counterexample(P, {**cx2, "control": "eq87"}).run.states[-1]
    corrected = replay_counterexample(P, cx2).run.states[-1]
    assert np.max(np.abs(flown - corrected)) > 1e-3
    with pytest.raises(InputError, match="unknown control law 'eq99'"):
        replay_counterexample(P, {**CX, "control": "eq99"})


def test_unknown_law_is_refused_at_lookup() -> None:
    with pytest.raises(InputError, match="unknown control law"):
        printed_law("eq87-typo")  # not at the first call: the lookup itself refuses
    assert named_law("corrected") is None
    assert all(callable(named_law(n)) for n in LAW_NAMES if n != "corrected")


def test_cli_counterexample_with_unknown_law_is_one_line(tmp_path: Path) -> None:
    f = tmp_path / "cx.json"
    f.write_text(json.dumps({**CX, "control": "eq87-typo"}))
    res = run_cli("simulate", "--counterexample", str(f))
    err = res.stderr.strip().splitlines()
    assert res.returncode == 2, res.stderr
    assert len(err) == 1 and err[0].startswith("pvtol-sym: error:") and "eq87-typo" in err[0]


def test_cli_scenario_choices_match_trajectories() -> None:
    from pvtol_sym.cli.main import SIM_SCENARIOS
    from pvtol_sym.sim.trajectories import SCENARIOS

    assert tuple(SCENARIOS) == SIM_SCENARIOS


def test_section4_extrema_match_scipy_find_peaks() -> None:
    """verify.section4 counts extrema without importing scipy.signal (1 s of every verify): same values as
    find_peaks on v and -v, plateaus and short inputs included."""
    from scipy.signal import find_peaks

    from pvtol_sym.verify.section4 import _extrema

    rng = np.random.default_rng(0)
    for trial in range(2000):
        n = int(rng.integers(0, 14))
        v = rng.integers(-3, 4, size=n).astype(float) if trial % 2 else rng.normal(size=n)
        idx = np.concatenate([find_peaks(v)[0], find_peaks(-v)[0]])
        assert np.array_equal(np.sort(np.abs(v[idx]))[::-1], _extrema(v)), v
