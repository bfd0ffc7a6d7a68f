"""Exact arithmetic, the certificate format, and the rejection of forged or broken certificates."""

from __future__ import annotations

import copy
import json
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pvtol_sym.cli.main import main
from pvtol_sym.core import exact
from pvtol_sym.core.params import Params
from pvtol_sym.regions import certificates, linear, sos
from pvtol_sym.regions.sdp import lyapunov_p, sdp_quadratic

P0 = Params()


@pytest.fixture(scope="module")
def quad_cert() -> dict[str, Any]:
    pm, _ = sdp_quadratic(P0, "ball")
    return certificates.build_quadratic(P0, pm, 0.0, "sdp-ball")


@pytest.fixture(scope="module")
def sos_cert() -> dict[str, Any]:
    a = linear.closed_loop(P0)
    c, _ = linear.thrust_constraint(P0)
    return certificates.build_sos(P0, sos.solve_sos_ball(a, c, 4), 0.0)


# --- exact linear algebra -------------------------------------------------------------------------------


def _q(m: list[list[int]]) -> exact.Matrix:
    return [[Fraction(x) for x in row] for row in m]


def test_ldl_decides_definiteness_exactly() -> None:
    assert exact.is_positive_definite(_q([[2, -1, 0], [-1, 2, -1], [0, -1, 2]]))
    # Singular (PSD, not PD): the last pivot is exactly zero, which floating point could get either way.
    assert not exact.is_positive_definite(_q([[1, 1], [1, 1]]))
    assert not exact.is_positive_definite(_q([[1, 2], [2, 1]]))
    assert not exact.is_positive_definite(_q([[1, 0], [1, 1]]))  # not symmetric
    eps = Fraction(1, 10**30)  # far below double precision: PD by a hair
    assert exact.is_positive_definite([[Fraction(1), Fraction(1)], [Fraction(1), 1 + eps]])
    assert not exact.is_positive_definite([[Fraction(1), Fraction(1)], [Fraction(1), 1 - eps]])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(-20, 20), min_size=16, max_size=16), st.integers(-30, 30))
def test_ldl_agrees_with_eigenvalues(entries: list[int], shift: int) -> None:
    m = np.array(entries, dtype=float).reshape(4, 4)
    m = m + m.T + shift * np.eye(4)
    lam = np.linalg.eigvalsh(m)
    if np.min(np.abs(lam)) < 1e-6:
        return  # eigenvalue near zero: floating point is not a reliable oracle there
    assert exact.is_positive_definite(_q(m.astype(int).tolist())) == bool(np.all(lam > 0))


def test_exact_solve_and_lie_derivative() -> None:
    a = _q([[0, 1], [-2, -3]])
    x = exact.solve(a, [Fraction(1), Fraction(5)])
    assert exact.mat_mul(a, [[v] for v in x]) == [[Fraction(1)], [Fraction(5)]]
    # V = y0^2 y1: grad V . A y = 2 y0 y1 (y1) + y0^2 (-2 y0 - 3 y1)
    v = {(2, 1): Fraction(1)}
    assert exact.poly_lie_derivative(v, a) == {(1, 2): Fraction(2), (3, 0): Fraction(-2), (2, 1): Fraction(-3)}


def test_fraction_strings_round_trip_and_reject_garbage() -> None:
    for q in (Fraction(-3, 7), Fraction(5), Fraction(1, 3 * 2**60)):
        assert exact.parse_fraction(exact.format_fraction(q), "x") == q
    for bad in ("1.5", "1/0", "abc", "", " 1/2", 3, None, "1/-2"):
        with pytest.raises((ValueError, ZeroDivisionError)):
            exact.parse_fraction(bad, "x")
    assert exact.frac_from_float(0.1) == Fraction(3602879701896397, 36028797018963968)


# --- valid certificates ---------------------------------------------------------------------------------


def test_quadratic_certificate_verifies(quad_cert: dict[str, Any]) -> None:
    res = certificates.verify(quad_cert)
    assert res.verified, res.as_dict()
    assert len(res.checks) == 5
    # The certified ball is the SDP's: within rounding of the floating-point radius.
    assert abs(certificates.quadratic_ball_radius(quad_cert) - quad_cert["summary"]["ball_radius"]) < 1e-12


def test_paper_construction_certificate_verifies() -> None:
    cert = certificates.build_quadratic(P0, lyapunov_p(P0), 0.0, "lyapunov-eq39")
    assert certificates.verify(cert).verified


def test_sos_certificate_verifies(sos_cert: dict[str, Any]) -> None:
    res = certificates.verify(sos_cert)
    assert res.verified, res.failed
    assert sum("every coefficient" in n for n, _, _ in res.checks) == 3


def test_certificate_json_round_trip(tmp_path: Path, quad_cert: dict[str, Any]) -> None:
    path = tmp_path / "c.json"
    certificates.write(path, quad_cert)
    assert certificates.verify_file(path).verified
    assert main(["check-certificate", str(path)]) == 0


# --- not verified (exit 1) ------------------------------------------------------------------------------


def _with(cert: dict[str, Any], edit: Any) -> dict[str, Any]:
    out = copy.deepcopy(cert)
    edit(out)
    return out


def test_level_too_large_is_not_verified(quad_cert: dict[str, Any]) -> None:
    level = exact.parse_fraction(quad_cert["level"], "level")
    bad = _with(quad_cert, lambda c: c.__setitem__("level", exact.format_fraction(level * Fraction(1001, 1000))))
    res = certificates.verify(bad)
    assert not res.verified
    assert res.failed == ["level set strictly inside c^T e < b"]


def test_indefinite_p_is_not_verified(quad_cert: dict[str, Any]) -> None:
    def edit(c: dict[str, Any]) -> None:
        c["P"][0][0] = "-1"

    res = certificates.verify(_with(quad_cert, edit))
    assert res.failed == ["P positive definite"]


def test_non_invariant_p_is_not_verified(quad_cert: dict[str, Any]) -> None:
    # The identity is positive definite but not a Lyapunov matrix of this A_cl (A + A^T has a positive eigenvalue).
    def edit(c: dict[str, Any]) -> None:
        c["P"] = [["1" if i == j else "0" for j in range(4)] for i in range(4)]

    res = certificates.verify(_with(quad_cert, edit))
    assert "A^T P + P A + 2 decay P negative definite" in res.failed


def test_ball_claim_too_large_is_not_verified(quad_cert: dict[str, Any]) -> None:
    r2 = exact.parse_fraction(quad_cert["ball_radius_squared"], "r2")
    bad = _with(quad_cert, lambda c: c.__setitem__("ball_radius_squared", exact.format_fraction(r2 * 2)))
    assert certificates.verify(bad).failed == ["ball of radius^2 = ball_radius_squared inside the level set"]


def test_claimed_decay_rate_is_checked(quad_cert: dict[str, Any]) -> None:
    bad = _with(quad_cert, lambda c: c.__setitem__("decay_rate", "1/4"))  # slower than the SDP's margin allows
    assert "A^T P + P A + 2 decay P negative definite" in certificates.verify(bad).failed


def test_sos_tampered_gram_or_v_is_not_verified(sos_cert: dict[str, Any]) -> None:
    def gram(c: dict[str, Any]) -> None:
        q = exact.parse_fraction(c["grams"]["decrease"][0][1], "q")
        c["grams"]["decrease"][0][1] = c["grams"]["decrease"][1][0] = exact.format_fraction(q + Fraction(1, 10**15))

    res = certificates.verify(_with(sos_cert, gram))
    assert res.failed == ["decrease: z^T Q z == -grad V . A y (every coefficient)"]

    def vcoef(c: dict[str, Any]) -> None:
        c["V"]["coeffs"][0] = exact.format_fraction(exact.parse_fraction(c["V"]["coeffs"][0], "v") * 2)

    failed = certificates.verify(_with(sos_cert, vcoef)).failed
    assert failed and all("every coefficient" in f for f in failed)

    def radius(c: dict[str, Any]) -> None:
        c["ball_radius_normalised"] = "1"

    assert certificates.verify(_with(sos_cert, radius)).failed == ["ball: gamma r^2d <= 1"]


def test_cli_exit_1_names_the_failed_check(
    tmp_path: Path, quad_cert: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.json"
    level = exact.parse_fraction(quad_cert["level"], "level")
    certificates.write(path, _with(quad_cert, lambda c: c.__setitem__("level", exact.format_fraction(level * 2))))
    assert main(["check-certificate", str(path)]) == 1
    out = capsys.readouterr().out
    assert "FAIL  level set strictly inside" in out
    assert "NOT verified" in out


# --- unreadable or forged (exit 2) ----------------------------------------------------------------------


def _forgeries(cert: dict[str, Any]) -> list[tuple[str, Any]]:
    def drop(key: str) -> Any:
        return lambda c: c.pop(key)

    def setp(path: list[Any], value: Any) -> Any:
        def edit(c: dict[str, Any]) -> None:
            node = c
            for k in path[:-1]:
                node = node[k]
            node[path[-1]] = value

        return edit

    return [
        ("missing P", drop("P")),
        ("missing constraint", drop("constraint")),
        ("wrong format", setp(["format"], "something else")),
        ("wrong version", setp(["version"], 99)),
        ("unknown kind", setp(["kind"], "cubic")),
        ("float P entry", setp(["P", 0, 0], 0.5)),
        ("bad fraction", setp(["level"], "1/0")),
        ("garbage fraction", setp(["level"], "twelve")),
        ("P not 4x4", setp(["P"], [["1"]])),
        ("gain float vs exact", setp(["params", "k_alt", 1, "float"], 3.6)),
        ("gain changed consistently but A_cl not", setp(["params", "k_alt", 1], {"float": 3.5, "exact": "7/2"})),
        ("b tampered", setp(["constraint", "b"], "10")),
        ("c tampered", setp(["constraint", "c"], ["0", "0", "-2", "0"])),
        ("u_min out of range", setp(["u_min"], {"float": 100.0, "exact": "100"})),
        ("closed loop edited", setp(["closed_loop", 3, 0], "-2")),
        ("negative decay", setp(["decay_rate"], "-1")),
        ("boolean float", setp(["params", "g", "float"], True)),
    ]


def test_forged_certificates_are_unreadable(quad_cert: dict[str, Any]) -> None:
    for label, edit in _forgeries(quad_cert):
        with pytest.raises(certificates.CertificateFormatError):
            certificates.verify(_with(quad_cert, edit))
        assert label  # each case raised


def test_forged_sos_structure_is_unreadable(sos_cert: dict[str, Any]) -> None:
    def basis(c: dict[str, Any]) -> None:
        c["gram_basis"] = c["gram_basis"][1:]

    def term(c: dict[str, Any]) -> None:
        c["V"]["terms"][0] = [1, 0, 0, 0]

    def degree(c: dict[str, Any]) -> None:
        c["degree"] = 5

    def decay(c: dict[str, Any]) -> None:
        c["decay_rate"] = "1/10"

    for edit in (basis, term, degree, decay):
        with pytest.raises(certificates.CertificateFormatError):
            certificates.verify(_with(sos_cert, edit))


def test_mass_is_checked_against_the_constraint_when_it_matters() -> None:
    # With u_min = 0 the constraint b = g does not involve m, so a certificate stays valid for any mass;
    # with u_min > 0 a different mass changes b and the recorded constraint no longer matches.
    pm, _ = sdp_quadratic(P0, "ball")
    zero = certificates.build_quadratic(P0, pm, 0.0, "sdp-ball")
    heavier = _with(zero, lambda c: c["params"].__setitem__("m", {"float": 2.0, "exact": "2"}))
    assert certificates.verify(heavier).verified
    floor = certificates.build_quadratic(P0, pm, 2.0, "sdp-ball")
    assert certificates.verify(floor).verified
    with pytest.raises(certificates.CertificateFormatError, match="constraint does not match"):
        certificates.verify(_with(floor, lambda c: c["params"].__setitem__("m", {"float": 2.0, "exact": "2"})))


@pytest.mark.parametrize("content", ["", "{", "[1, 2]", "not json", '{"format": 1}', "\x00\x01"])
def test_cli_exit_2_on_unreadable_files(tmp_path: Path, content: str, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "x.json"
    path.write_text(content, encoding="utf-8")
    assert main(["check-certificate", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("pvtol-sym: error:")


def test_cli_exit_2_on_truncated_and_missing_files(tmp_path: Path, quad_cert: dict[str, Any]) -> None:
    path = tmp_path / "t.json"
    text = json.dumps(quad_cert, indent=2)
    path.write_text(text[: len(text) // 2], encoding="utf-8")
    assert main(["check-certificate", str(path)]) == 2
    assert main(["check-certificate", str(tmp_path / "does-not-exist.json")]) == 2


@st.composite
def _stable_gains(draw: st.DrawFn) -> tuple[float, float, float, float]:
    # Products of two stable quadratics s^2 + a s + b: always Hurwitz, with varied damping.
    a1, b1, a2, b2 = (draw(st.floats(0.3, 4.0)) for _ in range(4))
    c = np.polymul([1.0, a1, b1], [1.0, a2, b2])
    return (float(c[4]), float(c[3]), float(c[2]), float(c[1]))


@settings(max_examples=12, deadline=None)
@given(_stable_gains(), st.floats(0.0, 10.0))
def test_certified_ball_never_exceeds_the_exact_limit(gains: tuple[float, float, float, float], u_min: float) -> None:
    # Two independent computations: the exact-arithmetic certificate and the floating-point bracket of r*.
    p = Params(k_alt=gains)
    pm, _ = sdp_quadratic(p, "ball", u_min)
    cert = certificates.build_quadratic(p, pm, u_min, "sdp-ball")
    res = certificates.verify(cert)
    assert res.verified, res.failed
    lim = linear.exact_limit(p, u_min)
    assert certificates.quadratic_ball_radius(cert) <= lim.radius_upper
