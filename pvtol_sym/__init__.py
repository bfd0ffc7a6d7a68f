"""pvtol-sym: re-derive, check and generate code from "PVTOL Exact Linearization Control".

The public API is what this module exports; everything else is reachable through the subpackages but may
change between releases. ``import pvtol_sym`` is cheap: each name below is imported from its module on first
use (PEP 562), so SymPy, CasADi and CVXPY load only when a function that needs them is called.

==========================  ================================================================================
parameters                  :class:`Params`, :data:`PAPER_GAINS`, :class:`ActuatorLimits`
derivation                  :func:`derive` (:class:`Derivation`)
verification of the paper   :func:`verify_all`, :func:`verify_claim` (:class:`Claim`)
simulation                  :func:`simulate` (:class:`SimResult`), :func:`summarize`
regions and certificates    :func:`analyse` (:class:`RegionReport`), :func:`exact_limit` (:class:`ExactLimit`),
                            :func:`verify_certificate`, :func:`verify_certificate_file` (:class:`CheckResult`)
C library                   :func:`write_library`
errors                      :class:`InputError` (bad input), :class:`SolverError` (a solver failed)
==========================  ================================================================================

Examples
--------
>>> import pvtol_sym
>>> p = pvtol_sym.Params(m=1.2, J=0.05)
>>> round(pvtol_sym.exact_limit(p).radius, 4)
8.6367
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from pvtol_sym.core.errors import InputError, SolverError

if TYPE_CHECKING:  # what mypy and IDEs see; at run time these come from __getattr__ below
    from pvtol_sym.codegen.library import write_library
    from pvtol_sym.core.limits import ActuatorLimits
    from pvtol_sym.core.params import PAPER_GAINS, Params
    from pvtol_sym.regions.analysis import RegionReport, analyse
    from pvtol_sym.regions.certificates import CheckResult
    from pvtol_sym.regions.certificates import verify as verify_certificate
    from pvtol_sym.regions.certificates import verify_file as verify_certificate_file
    from pvtol_sym.regions.linear import ExactLimit, exact_limit
    from pvtol_sym.sim.simulate import SimResult, simulate, summarize
    from pvtol_sym.symbolic.derivation import Derivation, derive
    from pvtol_sym.verify.claims import verify_all
    from pvtol_sym.verify.record import Claim

__all__ = [
    "PAPER_GAINS",
    "ActuatorLimits",
    "CheckResult",
    "Claim",
    "Derivation",
    "ExactLimit",
    "InputError",
    "Params",
    "RegionReport",
    "SimResult",
    "SolverError",
    "__version__",
    "analyse",
    "derive",
    "exact_limit",
    "simulate",
    "summarize",
    "verify_all",
    "verify_certificate",
    "verify_certificate_file",
    "verify_claim",
    "write_library",
    # Envelope and design (issue 13, once they exist): add their functions and result types here, in
    # _LAZY and in the TYPE_CHECKING block, and list them in docs/api.md.
]

#: Public name -> (module, attribute) it is imported from on first use.
_LAZY: dict[str, tuple[str, str]] = {
    "Params": ("pvtol_sym.core.params", "Params"),
    "PAPER_GAINS": ("pvtol_sym.core.params", "PAPER_GAINS"),
    "ActuatorLimits": ("pvtol_sym.core.limits", "ActuatorLimits"),
    "derive": ("pvtol_sym.symbolic.derivation", "derive"),
    "Derivation": ("pvtol_sym.symbolic.derivation", "Derivation"),
    "verify_all": ("pvtol_sym.verify.claims", "verify_all"),
    "Claim": ("pvtol_sym.verify.record", "Claim"),
    "simulate": ("pvtol_sym.sim.simulate", "simulate"),
    "SimResult": ("pvtol_sym.sim.simulate", "SimResult"),
    "summarize": ("pvtol_sym.sim.simulate", "summarize"),
    "analyse": ("pvtol_sym.regions.analysis", "analyse"),
    "RegionReport": ("pvtol_sym.regions.analysis", "RegionReport"),
    "exact_limit": ("pvtol_sym.regions.linear", "exact_limit"),
    "ExactLimit": ("pvtol_sym.regions.linear", "ExactLimit"),
    "verify_certificate": ("pvtol_sym.regions.certificates", "verify"),
    "verify_certificate_file": ("pvtol_sym.regions.certificates", "verify_file"),
    "CheckResult": ("pvtol_sym.regions.certificates", "CheckResult"),
    "write_library": ("pvtol_sym.codegen.library", "write_library"),
}


def _package_version() -> str:
    # Single source: the version in pyproject.toml, read back from the installed package's metadata.
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("pvtol-sym")
    except PackageNotFoundError:  # a source tree on sys.path that was never installed
        return "0+unknown"


def __getattr__(name: str) -> Any:
    if name == "__version__":
        value: Any = _package_version()
    elif name in _LAZY:
        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
    else:
        raise AttributeError(f"module 'pvtol_sym' has no attribute {name!r}")
    globals()[name] = value  # later look-ups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


def verify_claim(claim_id: str, params: Params | None = None) -> Claim:
    """The verdict on one claim of the paper (an equation, corollary, theorem or observation).

    Parameters
    ----------
    claim_id : str
        A claim id of the report, e.g. ``"thm3"``, ``"eq87"``, ``"cor1"`` (``pvtol-sym verify`` lists them).
    params : Params, optional
        Vehicle and gains; default the paper's Section 4 vehicle and the gains (88).

    Returns
    -------
    Claim
        The computed verdict: ``status`` is one of ``confirmed``, ``corrected``, ``conditional``,
        ``refuted``, ``unverified``; ``detail`` says why; ``counterexample`` is set for refuted claims
        that have one.

    Raises
    ------
    InputError
        If ``claim_id`` is not a claim of the report (the message lists the known ids).

    Notes
    -----
    This computes the whole report once per ``params`` (cached; about 30 s the first time) and picks the
    claim from it.

    Examples
    --------
    >>> c = verify_claim("thm3")
    >>> c.status
    'refuted'
    >>> verify_claim("thm99")
    Traceback (most recent call last):
    ...
    pvtol_sym.core.errors.InputError: unknown claim id 'thm99'; known: ...
    """
    from pvtol_sym.verify.claims import verify_all

    claims = verify_all(params)
    for c in claims:
        if c.id == claim_id:
            return c
    raise InputError(f"unknown claim id {claim_id!r}; known: {', '.join(c.id for c in claims)}")
