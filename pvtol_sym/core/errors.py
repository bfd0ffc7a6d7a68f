"""The two failures the command line reports in one line: bad input (exit 2) and solver trouble (exit 3).

``InputError`` means the user can fix it (a parameter, a gain vector, a file, an option); ``SolverError``
means a numerical solver failed on valid input (an SDP with no usable solution, a bound that could not be
certified): retrying with other options may help, but nothing the user typed is wrong.
"""

from __future__ import annotations

__all__ = ["EXIT_INPUT", "EXIT_NOT_VERIFIED", "EXIT_SOLVER", "InputError", "SolverError"]

#: Exit status of a certificate that fails its exact verification.
EXIT_NOT_VERIFIED = 1
#: Exit status of bad input.
EXIT_INPUT = 2
#: Exit status of a solver failure on valid input.
EXIT_SOLVER = 3


class InputError(ValueError):
    """Bad user input: a parameter, a gain vector, a file. The message names the problem in one line."""


class SolverError(RuntimeError):
    """A numerical solver failed on valid input. The message names the solver and what it returned."""
