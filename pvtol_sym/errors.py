"""The one exception type that the command line turns into a one-line message and exit status 2."""

from __future__ import annotations

__all__ = ["InputError"]


class InputError(ValueError):
    """Bad user input: a parameter, a gain vector, a file. The message names the problem in one line."""
