"""The paper's regions (76) and (82) against the exact limit, with optimised counterexamples.

Each claimed ball is decided by :func:`pvtol_sym.regions.ball.ball_verdict` on the certified bracket of the
exact limit, with an optimised counterexample replayed in the nonlinear closed loop.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from pvtol_sym.core.params import Params
from pvtol_sym.regions.ball import ball_verdict

if TYPE_CHECKING:  # the SDP module imports cvxpy (2 s); verify needs only the type
    from pvtol_sym.regions.analysis import RegionReport

Array = npt.NDArray[np.float64]

__all__ = [
    "attach_verdicts",
    "paper_claim_radii",
]

# --- the paper's regions -------------------------------------------------------------------------------


def paper_claim_radii(p: Params, u_d: float | None = None, theta_d: float = 0.0) -> dict[str, float]:
    """The radii the paper claims: (76) ``g`` and (82) ``|u_d cos(theta_d)/m + g|`` (= 2 g at hover)."""
    ud = p.hover_thrust if u_d is None else float(u_d)
    return {"eq76": p.g, "eq82": abs(ud * math.cos(theta_d) / p.m + p.g)}


def attach_verdicts(rep: RegionReport) -> RegionReport:
    """Decide the paper's regions (76), (82) for a region report, with replayed counterexamples; returns ``rep``."""
    rep.claim_radii = paper_claim_radii(rep.params)
    for key, radius in rep.claim_radii.items():
        rep.verdicts[key] = ball_verdict(rep.params, radius, rep.u_min, replay=True)
    return rep
