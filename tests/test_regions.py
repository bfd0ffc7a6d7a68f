"""The thrust constraint, the exact limit, the certified regions and the paper's claimed regions (76), (82)."""

from __future__ import annotations

import hashlib
import json
import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st

from pvtol_sym.cli.main import main
from pvtol_sym.core.errors import InputError
from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import numeric
from pvtol_sym.outputs import stages
from pvtol_sym.regions import analysis, certificates, linear, sampling, sdp
from pvtol_sym.regions.ball import ball_verdict
from pvtol_sym.sim.replay import replay_altitude_error, replay_counterexample
from pvtol_sym.sim.simulate import SimResult, simulate
from pvtol_sym.verify import paper_regions

P0 = Params()


@pytest.fixture(scope="module")
def report() -> analysis.RegionReport:
    return paper_regions.attach_verdicts(analysis.analyse(P0, volume_samples=3000))


# --- the constraint -------------------------------------------------------------------------------------


@pytest.mark.parametrize("u_min", [0.0, 0.5, 10.0])
def test_derived_constraint_matches_closed_form_exactly(u_min: float) -> None:
    con = linear.derive_thrust_constraint(P0, u_min)
    c, b = linear.thrust_constraint(P0, u_min)
    assert con.c_exact == (0, 0, -1, 0)
    assert con.b_exact == Fraction(P0.g) - Fraction(u_min) / Fraction(P0.m)
    assert np.array_equal(con.c, c) and con.b == pytest.approx(b, rel=1e-15, abs=0)


@settings(max_examples=80, deadline=None)
@given(
    st.floats(-math.pi, math.pi),
    st.floats(0.01, 60.0),
    st.floats(-5.0, 5.0),
    st.floats(-5.0, 5.0),
)
def test_constraint_is_sufficient_for_any_attitude(th: float, u: float, dth: float, du: float) -> None:
    s = np.array([0.0, 0.0, 0.0, 0.0, th, dth, u, du])
    xi = numeric.flat_state(P0, s)
    # u >= m (z'' + g) on the branch u > 0 (equality iff theta = 0): the half-space only ever under-estimates u.
    assert u >= P0.m * (xi[5] + P0.g) - 1e-12 * u


def test_constraint_is_exact_for_vertical_motion() -> None:
    # x channel at rest: theta stays 0 and u = m (z'' + g) along the nonlinear run.
    s0 = numeric.hover_initial_state(P0, [1.0, -2.0, 1.5, -0.5], z_d=1.5)
    sim = simulate(P0, s0, numeric.hover_reference(0.0, 1.5), 8.0, dt=0.05)
    assert np.max(np.abs(sim.states[:, 4])) < 1e-12
    np.testing.assert_allclose(sim.states[:, 6], P0.m * (sim.flat[:, 5] + P0.g), rtol=0, atol=1e-9)


def test_bad_u_min_is_rejected() -> None:
    for bad in (-1.0, P0.hover_thrust, math.nan):
        with pytest.raises(ValueError, match="u_min"):
            linear.thrust_constraint(P0, bad)


# --- the exact limit ------------------------------------------------------------------------------------


def test_exact_limit_bracket_and_value() -> None:
    lim = linear.exact_limit(P0)
    # The numbers worked out in the brief (sup 1.13585 at t = 1.854 s, radius 8.6367 < g).
    assert lim.peak.gain == pytest.approx(1.13585, abs=1e-5)
    assert lim.peak.t == pytest.approx(1.854, abs=1e-3)
    assert lim.radius == pytest.approx(8.6367, abs=1e-4)
    assert lim.radius_lower <= lim.radius <= lim.radius_upper
    assert lim.radius_upper - lim.radius_lower < 1e-9
    # Independent brute force: a dense grid of direct matrix exponentials never beats the certified upper bound.
    a = linear.closed_loop(P0)
    c, _ = linear.thrust_constraint(P0)
    lam, vec = np.linalg.eig(a.T)  # independent route: modal form instead of expm
    coef = np.linalg.solve(vec, c.astype(complex))
    ts = np.linspace(0.0, 40.0, 200001)
    gains = np.linalg.norm(np.real((vec * coef) @ np.exp(np.outer(lam, ts))), axis=0)
    assert max(gains) <= lim.peak.upper
    assert max(gains) >= lim.peak.gain - 1e-6  # grid spacing 5 ms around a smooth maximum


def test_tail_bound_holds() -> None:
    a = linear.closed_loop(P0)
    c, _ = linear.thrust_constraint(P0)
    tb = linear.tail_bound(a, c)
    assert tb.exact_checked and 0 < tb.alpha < 0.26
    for t in np.linspace(0.0, 60.0, 601):
        assert np.linalg.norm(sla.expm(a.T * t) @ c) <= tb.k * math.exp(-tb.alpha * t)


def test_exact_limit_is_sharp() -> None:
    lim = linear.exact_limit(P0)
    d = lim.peak.direction
    inside, unc = linear.admissible(P0, np.array([0.999 * lim.radius * d, 1.001 * lim.radius * d]))
    assert inside.tolist() == [True, False] and not unc.any()
    assert linear.first_violation_time(P0, 0.999 * lim.radius * d) is None
    assert linear.first_violation_time(P0, 1.001 * lim.radius * d) == pytest.approx(lim.peak.t, abs=0.2)


def test_o_inf_is_unbounded_along_a_real_mode() -> None:
    # The paper's gains have real poles; along -sign(c.v) v the output never becomes positive.
    a = linear.closed_loop(P0)
    lam, vec = np.linalg.eig(a)
    k = int(np.argmin(np.abs(lam.imag) + (lam.real > -0.3) * 10))  # the real pole near -0.37
    v = np.real(vec[:, k])
    v = -np.sign(v[2] * -1.0) * v / np.linalg.norm(v)
    inside, _ = linear.admissible(P0, np.array([1e3 * v]))
    assert inside[0]


# --- certified regions ----------------------------------------------------------------------------------


def test_all_certificates_verified_and_ordered(report: analysis.RegionReport) -> None:
    names = [r.name for r in report.results]
    assert names == ["paper", "ball", "volume", "sos-4", "sos-6", "sos-4-vol", "sos-6-vol"]
    assert all(r.verified for r in report.results), [r.check.failed for r in report.results]
    radius = {r.name: r.ball_radius / report.limit.radius for r in report.results}
    # Every certified ball lies inside the exact limit: a certificate above 1 would be a bug.
    assert all(v < 1.0 for v in radius.values())
    assert radius["paper"] < radius["volume"] < radius["ball"] < radius["sos-4"] < radius["sos-6"]
    assert radius["sos-6"] >= 0.95  # the target
    vol = {r.name: r.volume for r in report.results if r.volume is not None}
    assert vol["volume"] > vol["ball"] > vol["paper"]


def _sample_inside(report: analysis.RegionReport, name: str, n: int, seed: int) -> np.ndarray:
    """Uniform samples of a certified set: directly for ellipsoids, by rejection from a box for SOS sets."""
    cert = report.by_name(name).cert
    rng = np.random.default_rng(seed)
    if cert["kind"] == "quadratic":
        pm = np.array([[float(Fraction(x)) for x in row] for row in cert["P"]])
        level = float(Fraction(cert["level"]))
        u = rng.normal(size=(n, 4))
        u *= (rng.uniform(size=(n, 1)) ** 0.25) / np.linalg.norm(u, axis=1, keepdims=True)
        chol = np.linalg.cholesky(pm / level)  # e^T P e / level = |L^T e|^2
        pts = np.linalg.solve(chol.T, u.T).T
    else:
        w = 2.0 * report.limit.radius
        pts = rng.uniform(-w, w, size=(60 * n, 4))
        pts = pts[certificates.members(cert, pts)][:n]
    assert len(pts) >= n // 2
    return pts


@pytest.mark.parametrize("name", ["paper", "ball", "volume", "sos-4", "sos-6", "sos-4-vol", "sos-6-vol"])
def test_no_sampled_run_inside_a_certified_set_reaches_the_constraint(
    report: analysis.RegionReport, name: str
) -> None:
    pts = _sample_inside(report, name, 400, seed=3)
    # Also the boundary: scale each sample to the edge of the set.
    vals = certificates.values(report.by_name(name).cert, pts)
    if report.by_name(name).cert["kind"] == "quadratic":
        edge = pts / np.sqrt(vals)[:, None]
    else:
        edge = pts / vals[:, None] ** (1.0 / report.by_name(name).cert["degree"])
    inside, _ = linear.admissible(P0, np.vstack([pts, 0.999999 * edge]))
    assert inside.all()


def test_certified_boundary_runs_in_the_nonlinear_loop(report: analysis.RegionReport) -> None:
    cert = report.by_name("sos-6").cert
    pts = _sample_inside(report, "sos-6", 3, seed=8)
    vals = certificates.values(cert, pts)
    for e0 in pts / vals[:, None] ** (1.0 / 6):
        s0 = numeric.hover_initial_state(P0, 0.9999 * e0)
        sim = simulate(P0, s0, numeric.hover_reference(), 25.0, dt=0.05)
        assert not sim.singular
        assert np.min(sim.states[:, 6]) > 0


def test_volume_ratios_are_estimated(report: analysis.RegionReport) -> None:
    for r in report.results:
        assert r.volume_ratio is not None and r.volume_ratio_se is not None
        assert 0.0 <= r.volume_ratio < 1.0
    ratio = {r.name: r.volume_ratio for r in report.results}
    # The volume objectives cover more of O_inf (in the box) than the ball objectives; SOS beats quadratic.
    assert ratio["volume"] > ratio["ball"]  # type: ignore[operator]
    assert ratio["sos-6-vol"] > ratio["volume"]  # type: ignore[operator]
    assert report.union_volume_ratio is not None
    assert report.union_volume_ratio >= max(ratio.values())  # type: ignore[type-var]


def test_direction_and_decay_objectives() -> None:
    d = np.array([0.0, 1.0, 0.0, 0.0])
    pm_dir, _ = sdp.sdp_quadratic(P0, "direction", direction=d)
    pm_ball, _ = sdp.sdp_quadratic(P0, "ball")
    c, b = linear.thrust_constraint(P0)

    def reach(pm: np.ndarray) -> float:  # how far along d the level-b^2/(c'P^-1c) ellipsoid extends
        level = b * b / (c @ np.linalg.solve(pm, c))
        return math.sqrt(level / (d @ pm @ d))

    assert reach(pm_dir) >= reach(pm_ball) * (1 - 1e-6)
    rep = analysis.analyse(P0, objective="ball", decay=0.1, sos_degrees=(), volume_samples=0)
    cert = rep.by_name("ball-decay").cert
    assert rep.by_name("ball-decay").verified and cert["decay_rate"] == "1/10"
    with pytest.raises(InputError, match="infeasible"):
        analysis.analyse(P0, decay=0.3, sos_degrees=(), volume_samples=0)
    with pytest.raises(InputError, match="direction"):
        sdp.sdp_quadratic(P0, "direction")


def test_other_gains_and_u_min() -> None:
    # A different vehicle and a thrust floor: the whole chain still certifies and stays below the limit.
    p = Params(m=1.2, g=9.81, k_alt=(4.0, 8.0, 8.0, 4.0))
    rep = analysis.analyse(p, u_min=3.0, sos_degrees=(4,), sos_volume_degrees=(4,), volume_samples=0)
    assert rep.limit.b == pytest.approx(9.81 - 3.0 / 1.2)
    assert all(r.verified for r in rep.results)
    assert all(r.ball_radius < rep.limit.radius_lower for r in rep.results)
    # Fast gains: the degree-6 Gram margin 1e-7 does not survive rounding, a larger one (retried) does.
    fast = Params(k_alt=(16.0, 32.0, 24.0, 8.0))
    rep = analysis.analyse(fast, sos_degrees=(6,), sos_volume_degrees=(), volume_samples=0)
    sos6 = rep.by_name("sos-6")
    assert sos6.verified and sos6.cert["sdp_margin"] != "1e-07"
    assert 0.999 < sos6.ball_radius / rep.limit.radius < 1.0


# --- the paper's regions --------------------------------------------------------------------------------


@pytest.mark.parametrize("key", ["eq76", "eq82"])
def test_paper_regions_fail_with_a_replayed_counterexample(key: str) -> None:
    radius = paper_regions.paper_claim_radii(P0)[key]
    v = ball_verdict(P0, radius)
    assert v.inside is False
    ce = v.counterexample
    assert ce is not None
    e0 = np.array(ce.e0)
    assert np.linalg.norm(e0) < radius  # strictly inside the claimed ball
    assert e0[2] > -P0.g and ce.u0 > 0  # realisable: u(0) > 0 with theta(0) = 0
    t_pred = ce.t_violation
    assert t_pred is not None and t_pred > 0
    s0 = numeric.hover_initial_state(P0, e0, x_d=-1.0, z_d=1.5)
    assert s0[4] == 0.0 and s0[6] == pytest.approx(ce.u0)
    sim = simulate(P0, s0, numeric.hover_reference(-1.0, 1.5), 5.0, dt=0.001)
    assert _first_thrust_zero(sim) == pytest.approx(t_pred, abs=1e-3)
    rec = replay_altitude_error(P0, e0)
    assert rec.reached and rec.t_fail == pytest.approx(t_pred, abs=1e-3)
    # The same start through the region verdict's record and a counterexample replay: one failure time.
    again = replay_counterexample(P0, rec.record("test"))
    assert again.t_fail == rec.t_fail


def _first_thrust_zero(sim: SimResult) -> float | None:
    """When u first reaches zero in a nonlinear run: the simulator's event, or a sign change of u.

    With theta = 0 and the x channel at rest the feedback's 1/u multiplies zero, so the run can cross u = 0
    smoothly; the simulator's |u| event then sees no sign change between two solver steps and misses it.
    """
    if sim.singular:
        return sim.t_singular
    u = sim.states[:, 6]
    neg = np.nonzero(u <= 0)[0]
    if neg.size == 0:
        return None
    i = int(neg[0])
    return float(sim.t[i - 1] + (sim.t[i] - sim.t[i - 1]) * u[i - 1] / (u[i - 1] - u[i]))


def test_paper_verdict_inside_below_the_limit() -> None:
    v = ball_verdict(P0, 0.99 * linear.exact_limit(P0).radius)
    assert v.inside is True and v.counterexample is None and "counterexample" not in v.as_json()
    # Exactly at r* the bracket cannot decide: undecided, never a fake counterexample.
    v = ball_verdict(P0, linear.exact_limit(P0).radius)
    assert v.inside is None and v.counterexample is None
    with pytest.raises(ValueError):
        ball_verdict(P0, -1.0)


# --- command and stage ----------------------------------------------------------------------------------


def test_region_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["region", "--json", "--samples", "500"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("P", "level", "ball_radius", "volume", "verified"):
        assert key in data["quadratic"]
    assert data["quadratic"]["verified"] is True and data["quadratic"]["method"] == "sdp-ball"
    assert data["best"]["name"] == "sos-6"
    assert data["exact_limit_radius"] == pytest.approx(8.6367, abs=1e-4)
    assert data["paper_claim_radius"] == P0.g
    assert data["paper_verdicts"]["eq76"]["inside"] is False


@pytest.mark.parametrize(
    "argv",
    [
        ["region", "--u-min", "-1"],
        ["region", "--u-min", "x"],
        ["region", "--decay", "5"],
        ["region", "--objective", "direction"],
        ["region", "--objective", "direction", "--direction", "1,2"],
        ["region", "--gains-alt", "1,1,1,1"],
        ["region", "--objective", "cube"],
        ["region", "--samples", "-3"],
        ["region", "--lyapunov-q", "1,1,0,1"],
    ],
)
def test_region_bad_input_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(argv))
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("pvtol-sym: error:")


def test_lyapunov_q_changes_the_paper_construction() -> None:
    q = np.diag([1.0, 1.0, 10.0, 1.0])
    rep = analysis.analyse(P0, lyapunov_q=q, sos_degrees=(), sos_volume_degrees=(), volume_samples=0)
    paper = rep.by_name("paper")
    assert paper.verified
    pm = sdp.lyapunov_p(P0, q)
    a = linear.closed_loop(P0)
    np.testing.assert_allclose(a.T @ pm + pm @ a, -q, atol=1e-12)  # eq (39) itself
    default = analysis.analyse(P0, sos_degrees=(), sos_volume_degrees=(), volume_samples=0)
    assert paper.ball_radius != pytest.approx(default.by_name("paper").ball_radius, rel=1e-3)


def test_stage_is_deterministic_and_rechecks(tmp_path: Path) -> None:
    """The stage run here gives, byte for byte, the files of the committed generated/ (written by another
    process, on another day: a stronger check than two runs in this process, at half the cost)."""
    out = tmp_path / "gen"
    line = stages.write_stage(P0, out)
    assert "7/7 certificates verified" in line
    files = sorted(p for p in out.rglob("*") if p.is_file())
    assert {"figures/region_hover_slice.png", "figures/region_thrust_slice.png"} <= {
        p.relative_to(out).as_posix() for p in files}
    committed = Path(__file__).resolve().parents[1] / "generated"
    for p in files:
        rel = p.relative_to(out).as_posix()
        assert hashlib.sha256(p.read_bytes()).digest() == hashlib.sha256((committed / rel).read_bytes()).digest(), rel
    for path in sorted((tmp_path / "gen" / "certificates").glob("*.json")):
        if path.name != "summary.json":
            assert main(["check-certificate", str(path)]) == 0


def test_physical_table(report: analysis.RegionReport) -> None:
    rows = {r["quantity"]: r for r in analysis.physical_table(report)}
    assert len(rows) == 8
    for r in rows.values():
        assert r["exact_limit"] is not None and r["certified"] is not None
        assert 0 < r["certified_fraction"] <= 1.0  # type: ignore[operator]
    # Starting at rest on the set-point, any u(0) > 0 is safe (e_3 = -g is exactly u = 0) ...
    assert rows["thrust u(0) below m g: lowest safe thrust"]["exact_limit"] == pytest.approx(0.0, abs=1e-9)
    # ... and the climb-rate limit is where braking needs z'' < -g: check it against an independent expm run.
    up = rows["climb rate z'(0) upwards: largest safe value"]["exact_limit"]
    assert isinstance(up, float)
    a = linear.closed_loop(P0)
    ts = np.linspace(0.0, 20.0, 20001)
    z2 = [(sla.expm(a * t) @ np.array([0.0, up, 0.0, 0.0]))[2] for t in ts[::20]]
    assert min(z2) == pytest.approx(-P0.g, abs=1e-3)


def test_batch_runs_agree_with_the_linear_prediction_and_the_certificates(report: analysis.RegionReport) -> None:
    rng = np.random.default_rng(17)
    pts = rng.uniform(-15.0, 15.0, size=(300, 4))
    pts = pts[pts[:, 2] > -0.95 * P0.g]  # starts with u(0) > 0 at theta = 0
    inside, uncertain = linear.admissible(P0, pts)
    runs = sampling.batch_reaches(P0, pts)
    # Every run that reached u = 0 must start outside O_inf; every run that stayed clear of it (sampled margin
    # well above the RK4 sampling bound) inside. Borderline linear-grid cases are left out.
    clear = ~uncertain & (runs.reached | (runs.margin > 10 * runs.sampling_error))
    assert clear.sum() > 0.9 * len(pts) and 0 < runs.reached.sum() < len(pts)
    assert np.array_equal(runs.reached[clear], ~inside[clear])
    checks = sampling.sampled_check(report, n_per_set=40)
    assert set(checks) == {r.name for r in report.results}
    for v in checks.values():
        assert v.runs == 40 and v.reached == 0
        assert v.min_margin > v.max_sampling_error


def test_one_batch_for_several_sets_equals_a_batch_per_set() -> None:
    """The certificates stage flies all sets' starts in one batch: each run's result is bit-for-bit the one of
    its own batch (the RK4 loop is elementwise over runs)."""
    rng = np.random.default_rng(5)
    groups = [rng.uniform(-6.0, 6.0, size=(n, 4)) for n in (7, 1, 12)]
    together = sampling.batch_reaches_groups(P0, groups)
    for g, t in zip(groups, together, strict=True):
        alone = sampling.batch_reaches(P0, g)
        for field in ("reached", "margin", "sampling_error"):
            assert np.array_equal(getattr(alone, field), getattr(t, field)), field
    assert sampling.batch_reaches_groups(P0, []) == []
