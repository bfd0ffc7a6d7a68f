"""generated/ is exactly what the package regenerates (SymForce-style: regenerate to a temporary folder and
compare file by file). If this fails, run ``pvtol-sym all`` and commit the result."""

from __future__ import annotations

from pathlib import Path

from pvtol_sym.core.params import Params
from pvtol_sym.outputs.generate import regenerate

from .conftest import ROOT


def _tree(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_generated_is_up_to_date(tmp_path: Path) -> None:
    out = tmp_path / "generated"
    regenerate(out, Params(), log=lambda _: None)
    fresh, committed = _tree(out), _tree(ROOT / "generated")
    assert sorted(fresh) == sorted(committed), "file lists differ"
    stale = [name for name in fresh if fresh[name] != committed[name]]
    assert not stale, f"regenerated files differ from generated/: {stale}"


def test_regeneration_is_deterministic(tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    regenerate(a, Params(), log=lambda _: None)
    regenerate(b, Params(), log=lambda _: None)
    assert _tree(a) == _tree(b)
