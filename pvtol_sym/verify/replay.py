"""Replays of counterexamples in the nonlinear closed loop."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from pvtol_sym.core.params import PAPER_SET_POINT, Params
from pvtol_sym.dynamics.laws import named_law
from pvtol_sym.dynamics.numeric import hover_initial_state
from pvtol_sym.sim.simulate import simulate

Array = npt.NDArray[np.float64]

__all__ = [
    "replay_in_nonlinear_loop",
]

def replay_in_nonlinear_loop(
    p: Params,
    e0: npt.ArrayLike,
    u_min: float = 0.0,
    t_final: float = 10.0,
    dt: float = 1e-3,
    x_d: float = PAPER_SET_POINT[0],
    z_d: float = PAPER_SET_POINT[1],
) -> dict[str, object]:
    """Fly the altitude error ``e0`` (x channel at rest) in the nonlinear closed loop; when does u reach u_min?

    The start is ``T^-1`` of the set-point (default the paper's Section 4 one) plus the embedded error. The
    first time ``u <= u_min`` is the simulator's singularity event if it fired, otherwise the first sign change
    of ``u - u_min`` on the output grid (linear interpolation; with ``theta = 0`` the feedback's ``1/u``
    multiplies zero, so the integration can pass through ``u = 0`` without the ``|u|`` event noticing).
    """
    from pvtol_sym.dynamics.numeric import hover_reference
    from pvtol_sym.sim.simulate import simulate

    s0 = hover_initial_state(p, e0, x_d=x_d, z_d=z_d)
    sim = simulate(p, s0, hover_reference(x_d, z_d), t_final, dt=dt)
    u = sim.states[:, 6] - u_min
    hit = np.nonzero(u <= 0)[0]
    t_hit: float | None
    if hit.size:
        i = int(hit[0])
        if i == 0:
            t_hit = float(sim.t[0])
        else:
            t_hit = float(sim.t[i - 1] + (sim.t[i] - sim.t[i - 1]) * u[i - 1] / (u[i - 1] - u[i]))
    elif sim.singular:
        t_hit = sim.t_singular
    else:
        t_hit = None
    return {
        "t_thrust_floor": t_hit,
        "min_thrust": float(np.min(sim.states[:, 6])),
        "singular_event": bool(sim.singular),
        "set_point": [x_d, z_d],
        "initial_state": [float(x) for x in s0],
        "dt": dt,
    }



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
