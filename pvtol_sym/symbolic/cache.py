"""A disk cache for the vehicle-independent symbolic results (comparisons of the printed equations).

The comparison of a transcribed equation with the derivation depends only on the transcription, on the code
that derives and compares, and on SymPy. The cache is therefore keyed by a SHA-256 of

* the transcription ``data/paper_equations.toml``,
* the source of every module of :mod:`pvtol_sym.symbolic` (the derivation and the comparison),
* the source of each module that registers a cached function (its own code shapes its result),
* the SymPy version and this file's format number,

and a cache that was computed under any other key is never read. Entries are JSON (no pickle: a cache file is
data, never code), written atomically; an unreadable or malformed file is ignored and rewritten. The folder is
the user's cache folder, never the package directory: ``$PVTOL_SYM_CACHE`` if set, else
``$XDG_CACHE_HOME/pvtol-sym``, else ``~/.cache/pvtol-sym``. ``PVTOL_SYM_CACHE=off`` disables it.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import sys
from collections.abc import Callable, Mapping
from functools import cache
from importlib.resources import files
from pathlib import Path
from typing import Any

import sympy as sp

from pvtol_sym.core.io import atomic_write_text
from pvtol_sym.core.workers import fork_pool, stopping_on_error

__all__ = ["FORMAT", "cache_dir", "cache_key", "cache_path", "cached", "clear_memory", "prefetch"]

#: Bumped when the layout of the cache file changes.
FORMAT = 1

_SYMBOLIC_MODULES = ("cache", "derivation", "equations", "model", "paper")


def cache_dir() -> Path | None:
    """Where the cache lives (None: disabled with ``PVTOL_SYM_CACHE=off``)."""
    env = os.environ.get("PVTOL_SYM_CACHE")
    if env:
        return None if env.strip().lower() == "off" else Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "pvtol-sym"


def _module_source(name: str) -> bytes:
    mod = sys.modules.get(name)
    path = getattr(mod, "__file__", None)
    if path is None:
        raise ValueError(f"cannot key the cache on module {name!r}: no source file")
    return Path(path).read_bytes()


def cache_key(extra_modules: tuple[str, ...] = ()) -> str:
    """SHA-256 of every key input (see the module docstring); memoised per process, see :func:`clear_memory`."""
    return _cache_key(tuple(sorted(set(extra_modules))))


@cache
def _cache_key(extra_modules: tuple[str, ...]) -> str:
    h = hashlib.sha256()
    h.update(f"format {FORMAT}\nsympy {sp.__version__}\n".encode())
    h.update(files("pvtol_sym.symbolic").joinpath("data/paper_equations.toml").read_bytes())
    for name in (*(f"pvtol_sym.symbolic.{m}" for m in _SYMBOLIC_MODULES), *sorted(set(extra_modules))):
        __import__(name)
        h.update(b"\0" + name.encode() + b"\0")
        h.update(_module_source(name))
    return h.hexdigest()


def cache_path(key: str) -> Path | None:
    d = cache_dir()
    return None if d is None else d / f"symbolic-{key[:32]}.json"


class _Store:
    """The entries of one key, loaded once and written back (atomically) after each new entry."""

    def __init__(self, key: str) -> None:
        self.key = key
        self.path = cache_path(key)
        self.entries: dict[str, Any] = {}
        if self.path is not None:
            try:
                doc = json.loads(self.path.read_text(encoding="utf-8"))
                if isinstance(doc, dict) and doc.get("key") == key and isinstance(doc.get("entries"), dict):
                    self.entries = doc["entries"]
            except (OSError, ValueError, UnicodeDecodeError):
                self.entries = {}  # missing or corrupt: recomputed and rewritten

    def put(self, name: str, value: Any) -> None:
        self.entries[name] = value
        if self.path is None:
            return
        # a read-only home must not stop the verification; it only stays slow
        with contextlib.suppress(OSError):
            atomic_write_text(self.path, json.dumps({"key": self.key, "sympy": sp.__version__,
                                                     "entries": self.entries}, sort_keys=True, allow_nan=False))


@cache
def _store(key: str) -> _Store:
    return _Store(key)


def cached(name: str, compute: Callable[[], Any], modules: tuple[str, ...] = ()) -> Any:
    """``compute()`` (a JSON value), from the disk cache when it holds ``name`` under the current key.

    Parameters
    ----------
    name : str
        Entry name, unique among the callers (e.g. ``"compare:eq24"``).
    compute : callable
        Computes the value when it is not cached; must return JSON-serialisable data.
    modules : tuple of str
        Extra module names whose source shapes the value (the caller's own module).

    Examples
    --------
    >>> cached("doc:example", lambda: [1, 2])
    [1, 2]
    """
    store = _store(cache_key(modules))
    if name in store.entries:
        return store.entries[name]
    value = compute()
    json.dumps(value, allow_nan=False)  # fail here, not in a later read, on a value JSON cannot hold
    store.put(name, value)
    return value


#: The computations a forked :func:`prefetch` worker runs (set just before the fork, so nothing is pickled).
_FORKED: list[Callable[[], Any]] = []


def _run_forked(i: int) -> Any:
    value = _FORKED[i]()
    json.dumps(value, allow_nan=False)
    return value


def prefetch(tasks: Mapping[str, Callable[[], Any]], modules: tuple[str, ...] = (), jobs: int = 2,
             prepare: Callable[[], None] | None = None) -> int:
    """Compute the entries of ``tasks`` that the cache does not hold yet in ``jobs`` forked processes.

    For a cold cache: the comparisons are independent, so two cores halve their cost. The workers are forked
    (they inherit the derivation and SymPy's caches, and the callables need not be picklable) and only
    compute; this process stores each value as :func:`cached` would. Without ``fork`` (not Linux) or with
    ``jobs < 2`` nothing is done here and :func:`cached` computes each entry when it is asked for. Returns the
    number of entries computed. ``prepare`` runs here first when there is work (what every task needs, e.g.
    the derivation, computed once instead of once per worker).
    """
    store = _store(cache_key(modules))
    todo = [(name, fn) for name, fn in tasks.items() if name not in store.entries]
    pool = fork_pool(min(jobs, len(todo))) if jobs >= 2 and len(todo) >= 2 else None
    if pool is None:
        return 0
    if prepare is not None:
        prepare()  # before the workers start: they fork when the first task is submitted
    _FORKED[:] = [fn for _, fn in todo]
    try:
        with stopping_on_error(pool):  # Ctrl-C or a failed task: what is stored so far stays valid
            # submit, not map: an interrupted map cancels its futures, and on 3.11 the executor's thread then
            # raises InvalidStateError (a printed traceback) when kill_pool breaks the pool
            futures = [pool.submit(_run_forked, i) for i in range(len(todo))]
            for (name, _), future in zip(todo, futures, strict=True):
                store.put(name, future.result())
    finally:
        _FORKED.clear()
    return len(todo)


def clear_memory() -> None:
    """Forget the loaded stores and keys (tests that change a key input call this)."""
    _store.cache_clear()
    _cache_key.cache_clear()
