"""Worker processes that stop with their parent: the pools of ``all``, of the cold symbolic cache and of verify.

A worker gets its own process group and ignores SIGINT (a terminal's Ctrl-C reaches every process of the
group; the parent alone decides what it means) and takes SIGTERM's default (exit at once). When the parent is
interrupted or a task fails, :func:`kill_pool` kills each worker's group, so that what a worker forked stops too,
and returns without waiting for the other tasks.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager

__all__ = ["default_jobs", "fork_pool", "kill_pool", "stopping_on_error", "worker_init"]


def default_jobs(jobs: int | None) -> int:
    """``jobs``, or by default up to 2 processes (the cores CI has)."""
    return jobs if jobs is not None else min(2, os.cpu_count() or 1)


def fork_pool(n: int) -> ProcessPoolExecutor | None:
    """A pool of ``n`` forked workers that inherit this process's state (no pickling of what they run) and stay
    in its process group (so they are killed with a pool worker they may run in); None without ``fork``."""
    if "fork" not in mp.get_all_start_methods():
        return None
    return ProcessPoolExecutor(n, mp_context=mp.get_context("fork"), initializer=worker_init, initargs=(False,))


@contextmanager
def stopping_on_error(pool: ProcessPoolExecutor) -> Iterator[ProcessPoolExecutor]:
    """Use ``pool``; on Ctrl-C, SIGTERM or a failed task kill its workers at once (:func:`kill_pool`) instead
    of waiting for the tasks still running, else shut it down normally."""
    try:
        yield pool
    except BaseException:
        kill_pool(pool)
        raise
    pool.shutdown(wait=True)


def worker_init(own_group: bool = True) -> None:
    """``initializer=`` of a :class:`~concurrent.futures.ProcessPoolExecutor` whose workers stop with the parent.

    ``own_group=False`` (``initargs=(False,)``) for a pool that may itself run inside a worker (the symbolic
    prefetch inside ``all``'s claims stage): its workers then stay in that worker's group and are killed with it,
    instead of lingering on a queue whose other end is gone.
    """
    if own_group:
        os.setpgid(0, 0)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def kill_pool(pool: ProcessPoolExecutor) -> None:
    """SIGKILL every worker of ``pool`` with its process group, then shut the pool down without waiting."""
    for pid in list(pool._processes or {}):  # the executor has no public terminate()
        # the group exists once the worker ran worker_init(own_group=True); else the worker alone
        for kill in (os.killpg, os.kill):
            try:
                kill(pid, signal.SIGKILL)
                break
            except (ProcessLookupError, PermissionError):
                continue
    # Not cancel_futures=True: the executor's manager thread then marks the queued futures broken, and on 3.11
    # it raises InvalidStateError (printed as a thread traceback) for one that was cancelled meanwhile.
    pool.shutdown(wait=False)
