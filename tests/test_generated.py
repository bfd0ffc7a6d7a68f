"""generated/ is exactly what the package regenerates (SymForce-style: regenerate to a temporary folder and
compare file by file). If this fails, the message holds a diff per stale file and the command that updates
them (``pvtol-sym all``, then commit generated/).

CI regenerates once (the README's first command writes generated/ in place, after saving the committed
tree) and passes both trees in: ``PVTOL_FRESH_TREE`` (regenerated) and ``PVTOL_COMMITTED_TREE``. Run
locally, the fresh tree comes from a single regeneration shared by the tests of this module.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pvtol_sym.core.params import Params
from pvtol_sym.outputs.generate import regenerate
from pvtol_sym.outputs.tree_diff import UPDATE_COMMAND, compare_trees, read_tree

from .conftest import ROOT


@pytest.fixture(scope="module")
def fresh_tree(tmp_path_factory: pytest.TempPathFactory) -> Path:
    given = os.environ.get("PVTOL_FRESH_TREE")
    if given:
        return Path(given)
    out = tmp_path_factory.mktemp("fresh") / "generated"
    regenerate(out, Params(), log=lambda _: None)
    return out


def committed_tree() -> Path:
    return Path(os.environ.get("PVTOL_COMMITTED_TREE", ROOT / "generated"))


def test_generated_is_up_to_date(fresh_tree: Path) -> None:
    diff = compare_trees(read_tree(fresh_tree), read_tree(committed_tree()))
    assert diff.identical, diff.report()


def test_regeneration_is_deterministic(fresh_tree: Path, tmp_path: Path) -> None:
    # A second regeneration in a new interpreter with an empty cache folder: the verification, the
    # certificates and the figures are all recomputed, nothing is reused from the first run.
    out = tmp_path / "again"
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg", PYTHONHASHSEED="0",
               PVTOL_SYM_CACHE=str(tmp_path / "empty-cache"), XDG_CACHE_HOME=str(tmp_path / "xdg"))
    res = subprocess.run([sys.executable, "-m", "pvtol_sym", "all", "--out", str(out)], capture_output=True,
                         text=True, env=env, cwd=tmp_path, timeout=900)
    assert res.returncode == 0, res.stderr
    diff = compare_trees(read_tree(out), read_tree(fresh_tree))
    assert diff.identical, diff.report(committed_name="first regeneration")


def test_stale_files_are_reported_with_a_diff_and_the_update_command() -> None:
    committed = {"claims.md": b"a\nb\nc\n", "fig.png": b"\x89PNG\0old", "gone.txt": b"x"}
    fresh = {"claims.md": b"a\nB\nc\n", "fig.png": b"\x89PNG\0new", "new.txt": b"y"}
    diff = compare_trees(fresh, committed)
    assert not diff.identical
    assert (diff.missing, diff.extra, diff.changed) == (["gone.txt"], ["new.txt"], ["claims.md", "fig.png"])
    text = diff.report()
    assert "-b\n" in text.replace("    ", "") and "+B" in text
    assert "binary: committed" in text
    assert text.splitlines()[-1].startswith(f"to update: {UPDATE_COMMAND}")
    assert compare_trees(committed, committed).identical


def test_manifest_records_what_shapes_the_bytes(fresh_tree: Path) -> None:
    man = json.loads((fresh_tree / "MANIFEST.json").read_text())
    assert man["python"].count(".") == 1  # major.minor: the patch release does not change any byte
    assert set(man["files"]) == {n for n in read_tree(fresh_tree) if n != "MANIFEST.json"}
