"""The record of one verdict and how a report is rendered.

Shared by :mod:`pvtol_sym.verify.claims` (equations, corollaries, Theorems 1-2) and
:mod:`pvtol_sym.verify.region_claims` (the regions of Theorems 3-4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pvtol_sym.core.params import Params, format_poles
from pvtol_sym.symbolic.paper import PrintedEquation

__all__ = [
    "STATUSES",
    "Claim",
    "equation_claim",
    "format_poles",
    "report_json",
    "summary_line",
    "summary_table",
    "vehicle_line",
]

#: Every status a claim can have; ``definition``: a definition or a premise, consistent with its uses.
STATUSES = ("confirmed", "definition", "corrected", "conditional", "refuted", "unverified")
Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Claim:
    """One verdict of the report (the JSON record of ``pvtol-sym verify --json``)."""

    id: str
    kind: str  # equation | corollary | theorem | consistency
    status: str
    printed: str
    derived: str
    detail: str
    counterexample: dict[str, object] | None = None
    where: str = ""

    def as_json(self) -> dict[str, object]:
        return {
            "id": self.id, "kind": self.kind, "status": self.status, "printed": self.printed,
            "derived": self.derived, "detail": self.detail, "counterexample": self.counterexample,
        }


def equation_claim(c_eq: PrintedEquation, status: str, derived: str, detail: str,
              cx: dict[str, object] | None = None) -> Claim:
    return Claim(c_eq.id, "equation", status, c_eq.latex, derived, detail, cx, c_eq.where)


def summary_line(claims: list[Claim]) -> str:
    """``N claims: a confirmed, b definition, ...``: every status, always (also those counted 0)."""
    counts = {s: sum(c.status == s for c in claims) for s in STATUSES}
    return f"{len(claims)} claims: " + ", ".join(f"{n} {s}" for s, n in counts.items())


def vehicle_line(p: Params) -> str:
    """The vehicle and gains a report is for."""
    return (f"m = {p.m:g} kg, J = {p.J:g} kg m^2, g = {p.g:g} m/s^2, translation gains {list(p.k_tra)}, "
            f"altitude gains {list(p.k_alt)}")


def report_json(claims: list[Claim], p: Params | None = None) -> dict[str, object]:
    """The ``--json`` document: ``{"vehicle": {...}, "claims": [...], "summary": {...}}``."""
    counts = {s: sum(c.status == s for c in claims) for s in STATUSES}
    return {
        "vehicle": (p or Params()).as_dict(),
        "claims": [c.as_json() for c in claims],
        "summary": {"total": len(claims), **counts,
                    "not_confirmed": [c.id for c in claims if c.status != "confirmed"]},
    }


def summary_table(claims: list[Claim], brief: bool = True) -> str:
    """A fixed-width table for the terminal."""
    w = max(len(c.id) for c in claims) + 2
    lines = [f"{'id':<{w}}{'kind':<13}{'status':<13}detail", "-" * 100]
    for c in claims:
        text = c.detail if not brief else (c.detail[:72] + "..." if len(c.detail) > 75 else c.detail)
        lines.append(f"{c.id:<{w}}{c.kind:<13}{c.status:<13}{text}")
        if not brief:
            lines.append(f"{'':<{w + 26}}printed: {c.printed}")
            lines.append(f"{'':<{w + 26}}derived: {c.derived}")
    lines.append("-" * 100)
    lines.append(summary_line(claims))
    return "\n".join(lines)
