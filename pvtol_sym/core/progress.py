"""Progress of long work: a bar on a terminal, plain lines otherwise, nothing with ``--quiet``.

One place for it, so every command reports the same way. On a terminal the bar is tqdm's; when standard
error is not a terminal (a log, CI) each step is one plain line ``label: i/n note``, at most one line per
``PLAIN_INTERVAL`` seconds for fast loops (the last step is always printed).
"""

from __future__ import annotations

import sys
import time
from types import TracebackType
from typing import TextIO

__all__ = ["PLAIN_INTERVAL", "Progress", "is_quiet", "set_quiet"]

#: Seconds between two plain progress lines of a fast loop.
PLAIN_INTERVAL = 2.0

_QUIET = False


def set_quiet(quiet: bool) -> None:
    """Silence (or restore) every progress report of this process (``--quiet``)."""
    global _QUIET
    _QUIET = bool(quiet)


def is_quiet() -> bool:
    return _QUIET


class Progress:
    """``with Progress(n, "claims") as bar: ... bar.update(note="thm3")``.

    Parameters
    ----------
    total : int or None
        Number of steps (None when unknown: the plain lines then omit ``/n``).
    label : str
        What is being done, e.g. ``"verify"``.
    stream : text stream, optional
        Where to report (default ``sys.stderr``, so that standard output stays machine-readable).
    enabled : bool, optional
        Force on or off; default: on unless :func:`set_quiet` was called.
    """

    def __init__(
        self,
        total: int | None,
        label: str,
        *,
        stream: TextIO | None = None,
        enabled: bool | None = None,
        unit: str = "step",
    ) -> None:
        self.total = total
        self.label = label
        self.count = 0
        self._stream = stream if stream is not None else sys.stderr
        self._enabled = (not _QUIET) if enabled is None else enabled
        self._last = -float("inf")
        self._bar = None
        if self._enabled and _isatty(self._stream):
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=label, file=self._stream, unit=unit, leave=False,
                             dynamic_ncols=True)

    def update(self, n: int = 1, note: str = "") -> None:
        """Record ``n`` finished steps; ``note`` names the last (a stage, a claim id)."""
        self.count += n
        if not self._enabled:
            return
        if self._bar is not None:
            if note:
                self._bar.set_postfix_str(note, refresh=False)
            self._bar.update(n)
            return
        now = time.monotonic()
        last_step = self.total is not None and self.count >= self.total
        if now - self._last < PLAIN_INTERVAL and not last_step:
            return
        self._last = now
        of = f"/{self.total}" if self.total is not None else ""
        try:
            print(f"{self.label}: {self.count}{of}" + (f" {note}" if note else ""), file=self._stream, flush=True)
        except (BrokenPipeError, ValueError):  # a closed log must not end the work
            self._enabled = False

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


def _isatty(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False
