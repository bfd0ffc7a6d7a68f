"""pvtol-sym: re-derive, check and generate code from "PVTOL Exact Linearization Control"."""

from __future__ import annotations

from pvtol_sym.core.errors import InputError
from pvtol_sym.core.params import PAPER_GAINS, Params

__all__ = ["PAPER_GAINS", "InputError", "Params", "__version__"]

__version__ = "0.1.0"
