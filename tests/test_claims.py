"""The verification report: every id, computed verdicts, replayable counterexamples, a checker that can fail."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import numeric
from pvtol_sym.sim.simulate import simulate
from pvtol_sym.symbolic.equations import compare_equation
from pvtol_sym.symbolic.paper import printed_equations
from pvtol_sym.verify.claims import STATUSES, printed_law, report_json

REQUIRED = [f"eq{n}" for n in (*range(9, 29), 42, 43, 44, 45, 46, 47, *range(54, 62), 76, 82, 87, 88)]
REQUIRED += ["cor1", "cor2", "thm1", "thm2", "thm3", "thm4"]


def test_every_required_claim_has_a_verdict(claims) -> None:
    for cid in REQUIRED:
        assert cid in claims, cid
        c = claims[cid]
        assert c.status in STATUSES
        assert c.status != "unverified", (cid, c.detail)
        assert c.printed and c.derived and c.detail


def test_json_shape(claims) -> None:
    doc = report_json(list(claims.values()))
    assert set(doc) == {"vehicle", "claims", "summary"}
    for rec in doc["claims"]:
        assert set(rec) == {"id", "kind", "status", "printed", "derived", "detail", "counterexample"}
    assert doc["summary"]["total"] == len(claims)


@pytest.mark.parametrize("cid", ["thm3", "thm4"])
def test_refuted_theorems_replay_to_the_singularity(claims, paper_params: Params, cid: str) -> None:
    c = claims[cid]
    assert c.status == "refuted"
    cx = c.counterexample
    s0, ref = np.array(cx["initial_state"]), np.array(cx["reference"])
    assert s0.shape == (8,) and ref.shape == (10,)
    # The start lies inside the claimed ball: altitude error norm below the printed radius.
    err = numeric.flat_state(paper_params, s0)[1::2] - ref[1:8:2]
    radius = paper_params.g if cid == "thm3" else 2 * paper_params.g
    assert np.linalg.norm(err) < radius
    assert s0[6] > 0 and abs(s0[4]) < 1e-12  # upright, positive thrust: a physical start
    res = simulate(paper_params, s0, ref, 25.0)
    assert res.singular
    assert res.t_singular == pytest.approx(cx["t_fail"], abs=1e-6)


def test_printed_control_law_flies_the_paper_scenario_into_the_singularity(claims, paper_params: Params) -> None:
    c = claims["eq87"]
    assert c.status == "corrected"
    cx = c.counterexample
    res = simulate(paper_params, np.array(cx["initial_state"]), np.array(cx["reference"]), 25.0,
                   control=printed_law("eq87"))
    assert res.singular and res.t_singular == pytest.approx(cx["t_fail"], abs=1e-6)
    good = simulate(paper_params, np.array(cx["initial_state"]), np.array(cx["reference"]), 25.0)
    assert not good.singular


def test_known_typos_are_found(claims) -> None:
    assert claims["eq24"].status == "corrected"
    assert "entry 5" in claims["eq24"].detail and "entry 7" in claims["eq24"].detail
    assert claims["eq10"].status == "corrected"
    assert claims["eq43"].status == "corrected"
    assert claims["eq21"].status == "confirmed"
    assert claims["cor1"].status == "confirmed"
    assert claims["eq28"].status == "conditional"
    assert claims["inc_xi6"].status == "corrected"


def test_checker_detects_a_planted_typo() -> None:
    """Mutation test: the checker is not a rubber stamp."""
    eqs = {e.id: e for e in printed_equations()}
    good = eqs["eq21"]
    assert compare_equation(good).status == "confirmed"
    bad = dataclasses.replace(good, printed=good.printed.replace("-J*cos(th)/u", "J*cos(th)/u"))
    assert compare_equation(bad).status == "corrected"
    bad_sides = dataclasses.replace(eqs["eq9"], sides=("m*x3", "-u1*sin(th) + u*th1*cos(th)"))
    assert compare_equation(bad_sides).status == "corrected"


def test_thm2_feedforward_removes_the_circle_error(claims) -> None:
    assert claims["thm2"].status == "conditional"
    assert "without" in claims["thm2"].detail


def test_verdicts_follow_the_parameters() -> None:
    """The verdict is computed for the vehicle at hand, not stored. ||c^T exp(A t)|| = 1 at t = 0, so the exact
    limit never exceeds g: gains with no overshoot in z'' put Theorem 3's radius g exactly on the limit, which
    floating point cannot decide; the exact no-overshoot proof then confirms it (never a guess), while the 2g
    ball of Theorem 4 still fails."""
    from pvtol_sym.regions.linear import closed_loop, peak_output_gain, thrust_constraint
    from pvtol_sym.verify.claims import verify_all

    p = Params(k_alt=(0.5, 2.5, 3.0, 2.5))
    c_vec, _ = thrust_constraint(p)
    assert peak_output_gain(closed_loop(p), c_vec).gain == pytest.approx(1.0, abs=1e-9)
    c = {x.id: x for x in verify_all(p)}
    assert c["thm3"].status == "confirmed" and "exact proof" in c["thm3"].detail
    assert c["thm3"].counterexample is None
    assert c["thm4"].status == "refuted"


def test_json_is_strict(claims) -> None:
    """No NaN or infinity sneaks into the report (they are not JSON)."""
    import json

    text = json.dumps(report_json(list(claims.values())), allow_nan=False)
    json.loads(text, parse_constant=lambda name: pytest.fail(f"non-JSON constant {name}"))
    for c in claims.values():
        if c.counterexample:
            assert np.all(np.isfinite(c.counterexample["initial_state"])), c.id


def test_counterexample_start_on_the_limit_does_not_crash() -> None:
    """Found by the long property run: the ball of (82) leaves O_inf, but the best start with u(0) > 0 peaks
    below the limit (no time of violation); the report crashed with a TypeError formatting that time."""
    from pvtol_sym.symbolic.paper import printed_equations
    from pvtol_sym.verify.region_claims import region_claims

    p = Params(m=1.0, J=1.0, g=1.0, k_tra=(2.0, 6.0, 7.0, 4.0),
               k_alt=(7.438843167298515, 76.39996300016523, 161.72376685302083, 24.868202645815))
    eqs = {e.id: e for e in printed_equations()}
    claims = {c.id: c for c in region_claims(p, eqs["eq76"], eqs["eq82"])}
    assert claims["thm3"].status in ("confirmed", "refuted", "unverified")
    assert claims["thm4"].status in ("refuted", "unverified")
    if claims["thm4"].status == "unverified":
        assert "did not reach the singularity" in claims["thm4"].detail


def test_forked_claims_equal_one_process() -> None:
    """A full verify computes the long-replay claim (eq87) in a forked process: the claims are the same as
    computed in this process alone (jobs=1), counterexamples and details included."""
    from pvtol_sym.verify import claims as cl

    p = Params(J=0.7)  # not the session fixture's vehicle: nothing memoised
    one = cl.verify_all(p, jobs=1)
    cl._MEMO.clear()
    two = cl.verify_all(p, jobs=2)
    assert [c.id for c in one] == [c.id for c in two]
    assert one == two


def test_region_summary_says_when_the_best_start_is_no_counterexample() -> None:
    """Found by the long property run (region mode): the ball leaves O_inf, yet the best start with u(0) > 0 peaks
    below the limit (no time of violation); `region` crashed formatting that missing time."""
    from pvtol_sym.regions.analysis import analyse
    from pvtol_sym.verify.paper_regions import attach_verdicts

    p = Params(m=1.0, J=1.0, g=1.0, k_tra=(24.45198311053802, 50.90396622107604, 29.45198311053802, 4.0),
               k_alt=(4.917679628926178, 81.96857373822729, 345.5210785476057, 36.655518635258304))
    rep = attach_verdicts(analyse(p, sos_degrees=(), sos_volume_degrees=(), volume_samples=0))
    ce = rep.verdicts["eq82"].counterexample
    assert ce is not None and ce.t_violation is None and ce.peak_output < ce.b
    line = next(ln for ln in rep.summary_lines() if ln.startswith("paper eq82"))
    assert "never reaches u = u_min" in line
