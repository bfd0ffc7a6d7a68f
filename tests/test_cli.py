"""The command line as a user meets it: one-line errors with exit status 2, nothing half-written."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from .conftest import run_cli

BAD = [
    (["--mass", "-1"], "mass"),
    (["--mass", "0"], "mass"),
    (["--mass", "nan"], "mass"),
    (["--inertia", "inf"], "inertia"),
    (["--gravity", "-9.81"], "gravity"),
    (["--gravity", "abc"], "gravity"),
    (["--gains-tra", "1,2,3"], "gains-tra"),
    (["--gains-alt", "1,2,3,4,5"], "gains-alt"),
    (["--gains-alt", "1,1,1,1"], "closed-loop poles"),
    (["--gains-tra", "1,x,3,4"], "gains-tra"),
]


@pytest.mark.parametrize("args,needle", BAD)
def test_bad_input_is_one_line_and_exit_2(args: list[str], needle: str, tmp_path: Path) -> None:
    out = tmp_path / "gen"
    out.mkdir()
    (out / "keep.txt").write_text("previous run\n")
    r = run_cli("all", "--out", str(out), *args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and lines[0].startswith("pvtol-sym: error:")
    assert "Traceback" not in r.stderr + r.stdout
    # The previous tree is untouched and no temporary folder is left beside it.
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["gen"]


def test_all_refuses_to_replace_a_foreign_folder(tmp_path: Path) -> None:
    (tmp_path / "thesis.tex").write_text("months of work\n")
    r = run_cli("all", "--out", str(tmp_path))
    assert r.returncode == 2 and "refusing to replace" in r.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["thesis.tex"]


def test_unknown_option_is_one_line() -> None:
    r = run_cli("verify", "--bogus")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def test_verify_json(tmp_path: Path) -> None:
    r = run_cli("verify", "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    ids = [c["id"] for c in doc["claims"]]
    assert [i for i in ids if i.startswith("eq")] == [f"eq{n}" for n in range(1, 89)]  # no gaps
    assert "thm4" in ids and doc["vehicle"]["m"] == 1.8
    assert doc["summary"]["refuted"] >= 2
