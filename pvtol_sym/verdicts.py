"""The record of one verdict, how a report is rendered, and the printed control laws a replay can fly.

Shared by :mod:`pvtol_sym.claims` (equations, corollaries, Theorems 1-2) and :mod:`pvtol_sym.region_claims`
(the regions of Theorems 3-4).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pvtol_sym import numeric
from pvtol_sym.paper import PrintedEquation
from pvtol_sym.params import Params
from pvtol_sym.simulate import simulate

__all__ = [
    "STATUSES",
    "Claim",
    "equation_claim",
    "format_poles",
    "named_law",
    "printed_law",
    "replay_record",
    "report_json",
    "summary_table",
]

STATUSES = ("confirmed", "corrected", "conditional", "refuted", "unverified")
Array = npt.NDArray[np.float64]
Law = Callable[[Params, Array, Array], Array]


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


def printed_law(name: str) -> Law:
    """Control laws exactly as printed, to fly the paper's own equations.

    ``"eq87"``: eq (87) with xi computed correctly in the reading where its gravity term is right (xi_6 =
    z'' + g), so the only remaining difference is its printed E^-1. ``"eq87-flat"``: the same with xi as eq (23)
    defines it. ``"eq24+eq87"``: eq (87) fed with the state of eq (24) as printed.
    """
    e6 = np.zeros(8)

    def law(p: Params, s: Array, r: Array) -> Array:
        x, dx, z, dz, th, dth, u, du = s
        sn, cs = np.sin(th), np.cos(th)
        e6[5] = p.g
        if name == "eq87":
            xi = numeric.flat_state(p, s) + e6
        elif name == "eq87-flat":
            xi = numeric.flat_state(p, s)
        elif name == "eq24+eq87":
            xi = np.array([x, z, dx, dz, u * sn / p.m, u * cs / p.m - p.g, -du * sn - u * dth * cs,
                           (du * cs - u * dth * sn) / p.m])
        else:
            raise ValueError(f"unknown printed law {name!r}")
        k = np.zeros((2, 8))
        k[0, 0::2], k[1, 1::2] = p.k_tra, p.k_alt
        mat = np.array([[-sn, cs], [p.J * cs / u, -p.J * sn / u]])
        fm = np.array([[-2 * dth * cs, u * dth * sn], [-2 * dth * sn, -u * dth * cs]])
        return np.asarray(mat @ (-p.m * k @ (xi - r[:8] - e6) - fm @ np.array([du, dth])), dtype=float)

    return law


def named_law(law: str) -> Law | None:
    return None if law == "corrected" else printed_law(law)


def replay_record(p: Params, s0: Array, ref: Array, t_final: float, law: str, what: str) -> dict[str, object]:
    """Replay in the nonlinear closed loop and record what happened."""
    res = simulate(p, s0, ref, t_final, dt=0.01, control=named_law(law))
    return {
        "initial_state": [float(v) + 0.0 for v in s0],  # + 0.0 turns -0.0 into 0.0
        "reference": [float(v) + 0.0 for v in ref],
        "control": law,
        "t_final": t_final,
        "singularity_reached": bool(res.singular),
        "t_fail": None if res.t_singular is None else round(float(res.t_singular), 9),
        "u_min": float(np.min(res.states[:, 6])),
        "what": what,
    }


def format_poles(poles: npt.NDArray[np.complex128]) -> str:
    return ", ".join(f"{z.real:.6g}" if abs(z.imag) < 1e-12 else f"{z.real:.6g}{z.imag:+.6g}j" for z in poles)


def equation_claim(c_eq: PrintedEquation, status: str, derived: str, detail: str,
              cx: dict[str, object] | None = None) -> Claim:
    return Claim(c_eq.id, "equation", status, c_eq.latex, derived, detail, cx, c_eq.where)


def report_json(claims: list[Claim]) -> dict[str, object]:
    """The ``--json`` document: ``{"claims": [...], "summary": {...}}``."""
    counts = {s: sum(c.status == s for c in claims) for s in STATUSES}
    return {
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
    counts = {s: sum(c.status == s for c in claims) for s in STATUSES}
    lines.append("-" * 100)
    lines.append(f"{len(claims)} claims: " + ", ".join(f"{n} {s}" for s, n in counts.items()))
    return "\n".join(lines)

