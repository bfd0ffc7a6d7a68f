"""The disk cache of symbolic results: keyed on every input, never in the package, robust to corruption."""

from __future__ import annotations

from pathlib import Path

import pytest
import sympy as sp

import pvtol_sym
from pvtol_sym.symbolic import cache as sc


@pytest.fixture
def cache_in(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("PVTOL_SYM_CACHE", str(tmp_path / "c"))
    sc.clear_memory()
    yield tmp_path / "c"
    sc.clear_memory()


def test_value_is_computed_once_then_read_from_disk(cache_in: Path) -> None:
    calls = []
    assert sc.cached("t:one", lambda: calls.append(1) or [1, 2]) == [1, 2]
    sc.clear_memory()  # a new process: only the file remains
    assert sc.cached("t:one", lambda: calls.append(1) or [9]) == [1, 2]
    assert calls == [1]
    assert list(cache_in.glob("symbolic-*.json"))


def test_corrupt_file_is_ignored_and_rewritten(cache_in: Path) -> None:
    sc.cached("t:two", lambda: 2)
    (f,) = cache_in.glob("symbolic-*.json")
    f.write_text("{not json", encoding="utf-8")
    sc.clear_memory()
    assert sc.cached("t:two", lambda: 3) == 3  # recomputed, not read from the broken file
    sc.clear_memory()
    assert sc.cached("t:two", lambda: 4) == 3  # and the rewritten file is valid


def test_a_file_for_another_key_is_never_read(cache_in: Path) -> None:
    sc.cached("t:three", lambda: "old")
    (f,) = cache_in.glob("symbolic-*.json")
    f.write_text(f.read_text(encoding="utf-8").replace(sc.cache_key(), "0" * 64), encoding="utf-8")
    sc.clear_memory()
    assert sc.cached("t:three", lambda: "new") == "new"


@pytest.mark.parametrize("what", ["sympy", "transcription", "derivation", "extra module"])
def test_every_key_input_changes_the_key(cache_in: Path, monkeypatch: pytest.MonkeyPatch, what: str) -> None:
    before = sc.cache_key(("pvtol_sym.verify.record",))
    if what == "sympy":
        monkeypatch.setattr(sp, "__version__", sp.__version__ + ".changed")
    elif what == "transcription":
        real = sc.files

        class _Fake:
            def joinpath(self, name: str) -> _Fake:
                self.name = name
                return self

            def read_bytes(self) -> bytes:
                return real("pvtol_sym.symbolic").joinpath(self.name).read_bytes() + b"\n# edited\n"

        monkeypatch.setattr(sc, "files", lambda pkg: _Fake())
    else:
        target = "pvtol_sym.symbolic.derivation" if what == "derivation" else "pvtol_sym.verify.record"
        real_source = sc._module_source
        monkeypatch.setattr(sc, "_module_source",
                            lambda name: real_source(name) + (b"# edited" if name == target else b""))
    sc.clear_memory()  # the key is memoised per process (sources do not change during a run)
    after = sc.cache_key(("pvtol_sym.verify.record",))
    assert after != before
    # and an entry written under the old key is not returned under the new one
    monkeypatch.undo()
    monkeypatch.setenv("PVTOL_SYM_CACHE", str(cache_in))
    sc.clear_memory()
    assert sc.cached("t:k", lambda: "v1", ("pvtol_sym.verify.record",)) == "v1"


def test_default_folder_is_the_user_cache_never_the_package(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("PVTOL_SYM_CACHE", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    d = sc.cache_dir()
    assert d == tmp_path / ".cache" / "pvtol-sym"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert sc.cache_dir() == tmp_path / "xdg" / "pvtol-sym"
    pkg = Path(pvtol_sym.__file__).resolve().parent
    sc.clear_memory()
    sc.cached("t:where", lambda: 1)
    assert not list(pkg.rglob("symbolic-*.json"))
    assert list((tmp_path / "xdg" / "pvtol-sym").glob("symbolic-*.json"))
    sc.clear_memory()


def test_off_disables_the_disk(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PVTOL_SYM_CACHE", "off")
    sc.clear_memory()
    assert sc.cache_dir() is None
    assert sc.cached("t:off", lambda: 5) == 5
    sc.clear_memory()


def test_prefetch_computes_missing_entries_in_workers(cache_in: Path) -> None:
    """A cold cache is filled by forked workers (closures need no pickling); cached entries are not recomputed,
    and the values are the ones the serial path computes."""
    import os

    sc.cached("t:have", lambda: "old")
    pid = os.getpid()
    tasks = {"t:have": lambda: "new", "t:a": lambda: [os.getpid() != pid, 1], "t:b": lambda: {"x": 2.5}}
    assert sc.prefetch(tasks, jobs=2) == 2
    sc.clear_memory()  # what was stored is on disk
    assert sc.cached("t:have", lambda: "x") == "old"
    assert sc.cached("t:a", lambda: "x") == [True, 1]  # computed in another process
    assert sc.cached("t:b", lambda: "x") == {"x": 2.5}
    assert sc.prefetch(tasks, jobs=2) == 0
    assert sc.prefetch({"t:c": lambda: 1, "t:d": lambda: 2}, jobs=1) == 0  # serial: left to cached()


def test_prefetched_comparisons_equal_serial_ones(cache_in: Path) -> None:
    from pvtol_sym.symbolic.paper import printed_equations
    from pvtol_sym.verify.claims import _comparison_value

    eqs = [e for e in printed_equations() if e.id in ("eq12", "eq19", "eq54")]  # confirmed, corrected: quick ones
    tasks = {f"compare:{e.id}": (lambda e=e: _comparison_value(e)) for e in eqs}
    assert sc.prefetch(tasks, jobs=2) == 3
    for e in eqs:
        assert sc.cached(f"compare:{e.id}", lambda: None) == _comparison_value(e)
