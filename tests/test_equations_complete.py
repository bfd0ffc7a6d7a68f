"""Every numbered equation has a computed verdict, and no report contradicts itself (issue 9 item 4, issue 10)."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import pytest

from pvtol_sym.core.params import Params
from pvtol_sym.outputs.report import claims_markdown, write_claims
from pvtol_sym.symbolic.paper import printed_equations
from pvtol_sym.verify.claims import claim_ids, verify_all
from pvtol_sym.verify.record import STATUSES, report_json, summary_line, summary_table

from .conftest import run_cli

RESEARCHER = Params(m=0.5, J=0.003, k_alt=(2.0, 8.0, 12.0, 6.0), k_tra=(1.0, 4.0, 6.0, 4.0))


def test_transcription_has_eq1_to_eq88_without_gaps() -> None:
    assert [e.id for e in printed_equations()] == [f"eq{n}" for n in range(1, 89)]
    assert [i for i in claim_ids() if i.startswith("eq")] == [f"eq{n}" for n in range(1, 89)]


def test_definitions_are_reported_as_definitions(claims) -> None:
    for e in printed_equations():
        if e.definition:
            c = claims[e.id]
            assert c.kind == "definition", e.id
            # consistent -> `definition`; otherwise the status names what is wrong (never `confirmed`)
            assert c.status != "confirmed", e.id
    assert claims["eq62"].status == "definition"
    assert claims["eq49"].status == "conditional" and "z'' + g" in claims["eq49"].detail


def test_proof_chains_name_the_first_failing_step(claims) -> None:
    assert claims["eq50"].status == "conditional"
    assert "k32 = K32" in claims["eq50"].detail and "breaks at step 4 -> 5" in claims["eq50"].detail
    for n in (66, 68, 70):
        assert claims[f"eq{n}"].status == "conditional", n
        assert "z'' + g" in claims[f"eq{n}"].detail
    assert claims["eq81"].status == "refuted" and "sqrt(lambda_max/lambda_min)" in claims["eq81"].detail
    assert "first breaks at eq78" in claims["eq81"].detail
    assert "first breaks at eq84" in claims["eq86"].detail
    assert claims["eq78"].status == "corrected" and claims["eq79"].status == "conditional"


def test_section4_step_is_checked_as_a_zero_order_hold(claims) -> None:
    c = claims["s4_step"]
    assert c.status in ("confirmed", "refuted")
    assert "zero-order hold" in c.detail and "min u =" in c.detail


def _check_report_coherent(p: Params, claims: list, tmp_path: Path) -> None:
    md = claims_markdown(claims, p)
    doc = report_json(claims, p)
    texts = {"claims.md": md, "claims.json": json.dumps(doc), "verify": summary_table(claims, brief=False)}
    line = write_claims(p, tmp_path)
    texts["stage line"] = line
    for name, text in texts.items():
        assert not re.search(r"\bnan\b", text, re.IGNORECASE), name
        assert not re.search(r"\binf\b", text), name
    # every status counted in every summary line
    for name in ("claims.md", "verify", "stage line"):
        for s in STATUSES:
            assert re.search(rf"\d+ {s}\b", texts[name]), (name, s)
    assert summary_line(claims) in texts["stage line"]
    # no counterexample announced without one
    for c in claims:
        if "counterexample below" in c.detail:
            assert c.counterexample, c.id
        if c.status == "refuted" and c.kind in ("theorem",):
            assert c.counterexample, c.id
    # the vehicle is named
    assert f"m = {p.m:g} kg" in md and doc["vehicle"]["k_alt"] == list(p.k_alt)


def test_paper_vehicle_reports_are_coherent(claims, paper_params: Params, tmp_path: Path) -> None:
    _check_report_coherent(paper_params, list(claims.values()), tmp_path)


def test_researcher_vehicle_thm3_is_proved_and_reports_are_coherent(tmp_path: Path) -> None:
    claims = verify_all(RESEARCHER)
    by = {c.id: c for c in claims}
    assert by["thm3"].status == "confirmed" and "exact proof" in by["thm3"].detail
    assert by["eq76"].status == "confirmed" and by["eq76"].counterexample is None
    _check_report_coherent(RESEARCHER, claims, tmp_path)


def test_unknown_claim_id_is_refused_before_any_work() -> None:
    t0 = time.perf_counter()
    r = run_cli("verify", "--claim", "eq999")
    assert r.returncode == 2
    assert r.stderr.startswith("pvtol-sym: error: unknown claim id eq999")
    assert time.perf_counter() - t0 < 20  # imports only; the verification takes far longer cold


def test_claim_computes_only_what_it_needs() -> None:
    got = verify_all(Params(), ids=["eq19"])
    assert [c.id for c in got] == ["eq19"] and got[0].status == "confirmed"


@pytest.mark.parametrize("bad", [["nope"], ["eq1", "eq0"]])
def test_check_claim_ids(bad: list[str]) -> None:
    from pvtol_sym.core.errors import InputError
    from pvtol_sym.verify.claims import check_claim_ids

    with pytest.raises(InputError):
        check_claim_ids(bad)
