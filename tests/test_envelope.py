"""Issue 11: envelope constraints, exact envelope certificates, their forgeries, the CLI's limits, the design."""

from __future__ import annotations

import copy
import json
import math
import os
import warnings
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from pvtol_sym.cli.main import main
from pvtol_sym.core.limits import ActuatorLimits
from pvtol_sym.core.params import PAPER_GAINS, Params
from pvtol_sym.regions import certificates
from pvtol_sym.regions import envelope as en
from pvtol_sym.regions import envelope_certificate as ec
from pvtol_sym.regions.envelope_constraints import derive
from pvtol_sym.regions.envelope_design import paper_pole_bound, pole_bound_exact
from tests.conftest import run_cli

LIM = ActuatorLimits.from_degrees(2.65, 35.3, 30.0, 4.0, None)


@pytest.fixture(scope="module")
def cert(paper_params: Params) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        xs = en.sdp_envelope(paper_params, LIM, "volume")
    return en.build_certificate(paper_params, LIM, xs, "sdp-volume")


def test_derived_expressions_match_closed_forms_and_the_numeric_model(paper_params: Params, rng) -> None:
    ex = derive()
    assert all(ex.checks.values()), ex.checks
    p = paper_params
    subs = {ex.m: p.m, ex.g: p.g, ex.J: p.J, **dict(zip(ex.k_tra, p.k_tra, strict=True)),
            **dict(zip(ex.k_alt, p.k_alt, strict=True))}
    f_tau = sp.lambdify([ex.e], ex.tau.subs(subs), "numpy")
    f_dth = sp.lambdify([ex.e], ex.theta_dot.subs(subs), "numpy")
    from pvtol_sym.dynamics.numeric import hover_reference
    from pvtol_sym.sim.batch import closed_loop_rhs

    e = rng.uniform(-2, 2, (50, 8))
    s = en.to_physical(p, e)
    rhs, _ = closed_loop_rhs(p, np.ascontiguousarray(s.T), hover_reference())
    # tau from the derived expression == J theta'' of the nonlinear closed loop; theta' == the state's
    np.testing.assert_allclose(f_tau(e.T), p.J * rhs[5], rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(f_dth(e.T), s[:, 5], rtol=1e-10, atol=1e-10)


def test_tan_lower_bound() -> None:
    for deg in (1.0, 30.0, 60.0, 85.0):
        x = math.radians(deg)
        t = ec.tan_lower(Fraction(x))
        assert float(t) <= math.tan(x) and math.tan(x) - float(t) < 1e-9 * max(1.0, math.tan(x))


def test_certificate_verifies_and_dispatches(cert: dict, tmp_path: Path) -> None:
    res = ec.verify(cert)
    assert res.verified, res.failed
    names = " ".join(n for n, _, _ in res.checks)
    for part in ("invariance", "tilt +", "tilt -", "thrust floor", "S-lemma", "torque"):
        assert part in names
    path = tmp_path / "env.json"
    certificates.write(path, cert)
    assert certificates.verify_file(path).verified
    r = run_cli("check-certificate", str(path))
    assert r.returncode == 0, r.stdout + r.stderr


def test_forged_level_fails_exit_1(cert: dict, tmp_path: Path) -> None:
    bad = copy.deepcopy(cert)
    bad["level"] = ec.exact.format_fraction(Fraction(bad["level"]) * Fraction(11, 10))
    res = ec.verify(bad)
    assert not res.verified and any("tilt" in f for f in res.failed), res.failed
    path = tmp_path / "forged.json"
    certificates.write(path, bad)
    r = run_cli("check-certificate", str(path))
    assert r.returncode == 1 and "NOT verified" in r.stdout and "tilt" in r.stdout


def test_forged_torque_witness_fails(cert: dict) -> None:
    bad = copy.deepcopy(cert)
    bad["witnesses"]["snap_bound_sq"] = "1"  # a bound that K G K^T does not respect
    res = ec.verify(bad)
    assert not res.verified and any("beta_v" in f for f in res.failed)


def test_non_invariant_p_fails(cert: dict) -> None:
    bad = copy.deepcopy(cert)
    bad["P"] = [["1" if i == j else "0" for j in range(8)] for i in range(8)]
    res = ec.verify(bad)
    assert "A_cl^T P + P A_cl negative definite (invariance)" in res.failed


@pytest.mark.parametrize("field", ["gains", "limit", "constraint", "closed_loop", "format"])
def test_tampered_files_are_unreadable_exit_2(cert: dict, tmp_path: Path, field: str) -> None:
    bad = copy.deepcopy(cert)
    if field == "gains":
        bad["params"]["k_alt"][0]["float"] = 1.5  # float and exact disagree
    elif field == "limit":
        bad["limits"]["tilt_max"] = {"float": 0.6, "exact": ec.exact.format_fraction(Fraction(0.6))}
    elif field == "constraint":
        bad["linear_constraints"][0]["b"] = "100"
    elif field == "closed_loop":
        bad["closed_loop"][7][1] = "-2"
    else:
        bad["version"] = 99
    with pytest.raises(ec.EnvelopeFormatError):
        ec.verify(bad)
    path = tmp_path / "t.json"
    path.write_text(json.dumps(bad))
    if field == "gains":  # one end-to-end run of the command; the others in-process (CI time)
        r = run_cli("check-certificate", str(path))
        assert r.returncode == 2 and r.stderr.startswith("pvtol-sym: error:"), r.stderr
    else:
        assert main(["check-certificate", str(path)]) == 2


@pytest.mark.parametrize(
    "opts",
    [
        ["--thrust-min", "-1"],
        ["--thrust-min", "30", "--thrust-max", "20"],
        ["--thrust-max", "10"],  # below the hover thrust
        ["--thrust-min", "18"],  # above the hover thrust
        ["--tilt-max", "95"],
        ["--tilt-max", "abc"],
        ["--torque-max", "0"],
        ["--rate-max", "nan"],
        ["--directions", "-3"],
        ["--thrust-max", "none", "--thrust-min", "none", "--tilt-max", "none", "--torque-max", "-2"],
    ],
)
def test_bad_limits_exit_2(opts: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["envelope", "--directions", "0", *opts]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pvtol-sym: error:") and err.count("\n") == 1, err


def test_bad_limit_from_the_shell() -> None:
    r = run_cli("design", "--tilt-max", "90")
    assert r.returncode == 2 and r.stderr.startswith("pvtol-sym: error: tilt-max") and "Traceback" not in r.stderr


def test_boundary_runs_reach_no_limit_and_outside_runs_do(paper_params: Params, cert: dict) -> None:
    # 300 boundary points here (CI time); docs/envelope.md records the 10^4-point run of the CLI.
    val = en.validate(paper_params, LIM, cert, n=300, scales=(1.0, 1.5), t_final=20.0)
    assert val["scales"]["1"]["reached"] == 0 and val["scales"]["1"]["max_use"] < 1.0
    assert val["scales"]["1.5"]["reached"] > 0


def test_pole_bound_exact() -> None:
    assert paper_pole_bound(Params()) == 0.259699
    assert pole_bound_exact(PAPER_GAINS, Fraction(259699, 1000000))
    assert not pole_bound_exact(PAPER_GAINS, Fraction(2597, 10000))  # the slowest pole is -0.25969973


def test_codegen_gains_from(tmp_path: Path) -> None:
    from pvtol_sym.cli.envelope import gains_file

    gf = tmp_path / "gains.json"
    gf.write_text(json.dumps(gains_file(Params(k_tra=(0.3, 1.8, 3.7, 1.6), k_alt=(0.25, 1.5, 3.2, 1.2)))))
    r = run_cli("codegen", "--gains-from", str(gf), "--out", str(tmp_path / "c"))
    assert r.returncode == 0, r.stderr
    header = (tmp_path / "c" / "pvtol_params_default.h").read_text()
    assert "1.8" in header and "0.25" in header
    gf.write_text('{"format": "pvtol-sym gains", "k_tra": [1, 2], "k_alt": [1, 2, 3, 4]}')
    r = run_cli("codegen", "--gains-from", str(gf), "--out", str(tmp_path / "c2"))
    assert r.returncode == 2 and "k_tra" in r.stderr


@pytest.mark.skipif(not os.environ.get("PVTOL_SLOW"), reason="slow (~30 s): set PVTOL_SLOW=1")
def test_design_beats_paper(paper_params: Params) -> None:
    from pvtol_sym.regions.envelope_design import design_gains

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = design_gains(paper_params, LIM, n_directions=0)
    rep = d.as_json()
    assert all(c.verified for c in d.designed.checks.values())
    assert rep["compared_to_paper"]["volume_ratio"] >= 2.0
    assert rep["compared_to_paper"]["ball_ratio"] >= 1.0
    assert rep["pole_bound"]["exact_check"]


def test_slice_consistent_and_plotted(paper_params: Params, cert: dict, tmp_path: Path) -> None:
    from pvtol_sym.outputs.envelope_figures import plot_envelope_slices, plot_replays

    env = en.Envelope(paper_params, LIM, {"volume": cert}, {"volume": ec.verify(cert)})
    sl = en.envelope_slice(env, ("theta", "z'"), np.linspace(-40, 40, 9), np.linspace(-12, 12, 7), t_final=15.0)
    inside = sl.certified <= 1.0
    assert inside.any() and (~inside).any()
    assert np.all(sl.peak_use[inside] < 1.0)  # certified physical starts never reach a limit
    assert np.all(sl.peak_use[np.abs(sl.xs)[None, :].repeat(7, 0) > 30] >= 1.0)  # tilt beyond 30 deg at t = 0
    path = plot_envelope_slices({"paper": [sl]}, tmp_path / "s.png")
    assert path.stat().st_size > 10_000
    rp = en.limit_run(paper_params, LIM, en.support_points(paper_params, LIM, cert)[2] * 1.1, "outside", t_final=5.0)
    assert rp.peak_use >= 1.0  # 10 % beyond the tilt support point: the tilt limit is exceeded
    assert plot_replays([rp], tmp_path / "r.png").stat().st_size > 10_000


def test_unset_limits_and_rate_limit(paper_params: Params) -> None:
    # Only a thrust floor: one SDP, no ceiling/torque witnesses; then a rate limit, which adds its checks.
    for lim in (ActuatorLimits(thrust_min=0.0), ActuatorLimits(thrust_min=2.0, rate_max=0.5)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            c = en.build_certificate(paper_params, lim, en.sdp_envelope(paper_params, lim, "ball"), "sdp-ball")
        res = ec.verify(c)
        assert res.verified, res.failed
        names = " ".join(n for n, _, _ in res.checks)
        assert ("rate" in names) == (lim.rate_max is not None) and "S-lemma" not in names


def test_cli_defaults_match_the_documented_limits() -> None:
    from pvtol_sym.cli import envelope as cli_env

    d = en.DEFAULT_LIMITS
    assert {"thrust_min": d["thrust_min"], "thrust_max": d["thrust_max"],
                          "tilt_max": d["tilt_max_deg"], "torque_max": d["torque_max"]} == cli_env._D
    assert d["rate_max_deg"] is None


@pytest.mark.parametrize("name", ["circle", "figure8", "transition"])
def test_reference_bounds_are_rigorous(paper_params: Params, name: str) -> None:
    from pvtol_sym.regions.envelope_tube import reference_bounds
    from pvtol_sym.sim import trajectories as tr

    ref = tr.scenario(name, paper_params).reference
    rb = reference_bounds(ref)
    d = ref.derivatives(np.linspace(0.0, 80.0, 40001))  # (t, order, channel)
    eps = 1e-12
    assert np.max(np.abs(d[:, 2, 0])) <= float(rb.ax) + eps
    assert np.min(d[:, 2, 1]) >= float(rb.z_lo) - eps
    for k, bound in ((2, rb.acc), (3, rb.jerk), (4, rb.snap)):
        assert np.max(np.linalg.norm(d[:, k, :], axis=1)) <= float(bound) + eps


def test_circle_tube_certified_and_flown(paper_params: Params, cert: dict) -> None:
    from pvtol_sym.regions import envelope_tube as et
    from pvtol_sym.sim import trajectories as tr

    ref = tr.Circle()
    tc = et.tube_certificate(paper_params, LIM, ref, cert)
    assert tc.check.verified, tc.check.failed
    assert tc.level < Fraction(cert["level"])  # the reference uses part of every limit
    bad = et.check_tube(paper_params, LIM, tc.bounds, tc.pm, tc.level * Fraction(11, 10), tc.witnesses,
                        tc.ball_radius_squared)
    assert not bad.verified
    val = et.validate_tube(paper_params, LIM, tc, ref, n=100, t_final=20.0)
    assert val["reached"] == 0 and val["max_use"] < 1.0
