"""Worker processes that stop with their parent: the pools of ``all``, of the cold symbolic cache and of verify.

A worker gets its own process group and ignores SIGINT (a terminal's Ctrl-C reaches every process of the
group; the parent alone decides what it means) and takes SIGTERM's default (exit at once). When the parent is
interrupted or a task fails, :func:`kill_pool` kills each worker's group, so that what a worker forked stops too,
and returns without waiting for the other tasks.
"""

from __future__ import annotations

import os
import signal
from concurrent.futures import ProcessPoolExecutor

__all__ = ["kill_pool", "worker_init"]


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
