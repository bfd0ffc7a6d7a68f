"""Replays: fly a start in the nonlinear closed loop until the thrust reaches a floor. One definition.

Every failure time the package reports (the claims' counterexamples, the paper's regions in ``region``,
``simulate --counterexample``/``--from-claim``, the counterexample figures) comes from :func:`replay`: the
closed loop of :func:`pvtol_sym.sim.simulate.simulate` with its signed terminal event placed at the floor
(``u_eps = u_floor``, or the simulator's singularity threshold ``1e-6 m g`` for ``u_floor = 0``). The event is
located by the integrator to its tolerance, independent of the output spacing ``dt``, so two callers with the
same start always report the same time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from pvtol_sym.core.errors import InputError
from pvtol_sym.core.params import PAPER_SET_POINT, Params
from pvtol_sym.dynamics import numeric
from pvtol_sym.dynamics.laws import LAW_NAMES, Law, named_law
from pvtol_sym.sim.simulate import SimResult, simulate

__all__ = [
    "REPLAY_DT",
    "REPLAY_T_FINAL",
    "Replay",
    "replay",
    "replay_altitude_error",
    "replay_counterexample",
    "replay_record",
]

Array = npt.NDArray[np.float64]

#: Output spacing of a replay [s] (the failure time does not depend on it: it is the integrator's event).
REPLAY_DT = 0.01
#: Default horizon of a replay [s] (the paper's Section 4 run).
REPLAY_T_FINAL = 25.0


@dataclass(frozen=True)
class Replay:
    """A start flown in the nonlinear closed loop, and when (if ever) the thrust reached ``u_floor``."""

    run: SimResult
    law: str
    u_floor: float
    t_final: float

    @property
    def reached(self) -> bool:
        """True if the thrust reached the floor (the run stopped there)."""
        return bool(self.run.singular)

    @property
    def t_fail(self) -> float | None:
        """First time the thrust reached the floor [s], or ``None``."""
        return None if self.run.t_singular is None else float(self.run.t_singular)

    @property
    def min_thrust(self) -> float:
        return float(np.min(self.run.states[:, 6]))

    def record(self, what: str) -> dict[str, object]:
        """The replayable counterexample record (the ``counterexample`` of a claim; ``simulate --counterexample``)."""
        out: dict[str, object] = {
            "initial_state": [float(v) + 0.0 for v in self.run.states[0]],  # + 0.0 turns -0.0 into 0.0
            "reference": [float(v) + 0.0 for v in self.run.refs[0]],
            "control": self.law,
            "t_final": self.t_final,
            "singularity_reached": self.reached,
            "t_fail": None if self.t_fail is None else round(self.t_fail, 9),
            "u_min": self.min_thrust,
            "what": what,
        }
        if self.u_floor > 0:
            out["u_floor"] = self.u_floor
        return out


def replay(
    p: Params,
    s0: npt.ArrayLike,
    reference: npt.ArrayLike,
    t_final: float = REPLAY_T_FINAL,
    *,
    law: str = "corrected",
    u_floor: float = 0.0,
    dt: float = REPLAY_DT,
    feedforward: bool = True,
    control: Law | None = None,
) -> Replay:
    """Fly ``s0`` towards a constant ``reference`` (10 numbers) until ``t_final`` or until ``u <= u_floor``.

    Parameters
    ----------
    p : Params
    s0 : (8,) array
        Initial extended state ``[x, x', z, z', theta, theta', u, u']``.
    reference : (10,) array
        The reference (flat outputs and derivatives, :data:`pvtol_sym.dynamics.numeric.REF_NAMES`).
    t_final : float
        Horizon [s].
    law : str
        ``"corrected"`` or a printed law of :data:`pvtol_sym.dynamics.laws.LAW_NAMES`.
    u_floor : float
        Thrust floor [N]; 0 means the singularity.
    dt : float
        Output spacing [s].
    feedforward : bool
        Add the reference's fourth derivatives (irrelevant for a constant reference).
    control : callable, optional
        A control law overriding ``law`` (its name is still recorded as ``law``).

    Returns
    -------
    Replay
    """
    if not math.isfinite(u_floor) or u_floor < 0:
        raise InputError(f"thrust floor must be >= 0 and finite, got {u_floor!r}")
    fn = control if control is not None else named_law(law)
    eps = u_floor if u_floor > 0 else None
    run = simulate(p, s0, reference, t_final, dt=min(dt, t_final), feedforward=feedforward, u_eps=eps, control=fn)
    return Replay(run, law, float(u_floor), float(t_final))


def replay_record(p: Params, s0: npt.ArrayLike, reference: npt.ArrayLike, t_final: float, law: str,
                  what: str) -> dict[str, object]:
    """:func:`replay` and its :meth:`Replay.record` in one call (the claims' counterexamples)."""
    return replay(p, s0, reference, t_final, law=law).record(what)


def replay_altitude_error(
    p: Params,
    e_alt: npt.ArrayLike,
    u_floor: float = 0.0,
    t_final: float = REPLAY_T_FINAL,
    set_point: tuple[float, float] = PAPER_SET_POINT,
) -> Replay:
    """Fly an altitude error ``e_alt`` (4 numbers; x channel at rest) at a hover set-point.

    The start is ``T^-1`` of the set-point plus the embedded error (:func:`pvtol_sym.dynamics.numeric.
    hover_initial_state`): ``theta(0) = 0``, ``u(0) = m (g + e_3)``, ``u'(0) = m e_4``.
    """
    x_d, z_d = set_point
    s0 = numeric.hover_initial_state(p, e_alt, x_d=x_d, z_d=z_d)
    return replay(p, s0, numeric.hover_reference(x_d, z_d), t_final, u_floor=u_floor)


def _vector(cx: Mapping[str, Any], key: str, n: int) -> Array:
    if key not in cx:
        raise InputError(f"counterexample has no {key!r} entry")
    try:
        v = np.asarray(cx[key], dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"counterexample {key!r} is not a list of numbers") from None
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise InputError(f"counterexample {key!r} must be {n} finite numbers, got shape {v.shape}")
    return v


def _number(cx: Mapping[str, Any], key: str) -> float | None:
    v = cx.get(key)
    if v is None:
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise InputError(f"counterexample {key} must be a number, got {v!r}") from None
    if not math.isfinite(x) or x < 0:
        raise InputError(f"counterexample {key} must be a non-negative finite number, got {v!r}")
    return x


def replay_counterexample(p: Params, cx: Mapping[str, Any], *, control: Law | None = None) -> Replay:
    """Fly a counterexample record: ``{"initial_state": 8, "reference": 10, "t_fail": s}``.

    Optional keys: ``"t_final"`` (default ``1.5 t_fail + 1`` s, or 25 s without ``t_fail``), ``"control"``
    (``"corrected"``, the default, or a name of :data:`pvtol_sym.dynamics.laws.LAW_NAMES`; an explicit
    ``control`` argument takes precedence), ``"u_floor"`` (default 0: the singularity) and ``"feedforward"``
    (default true). The caller compares the replay's ``t_fail`` with the record's.

    Raises
    ------
    InputError
        If the record is malformed or names an unknown control law.
    """
    if not isinstance(cx, Mapping):
        raise InputError("counterexample must be a mapping with initial_state, reference and t_fail")
    s0 = _vector(cx, "initial_state", 8)
    r = _vector(cx, "reference", 10)
    t_fail = _number(cx, "t_fail")
    t_final = _number(cx, "t_final")
    if t_final is None:
        t_final = REPLAY_T_FINAL if t_fail is None else 1.5 * t_fail + 1.0
    if t_final <= 0:
        raise InputError(f"counterexample t_final must be positive, got {t_final!r}")
    name = cx.get("control") or "corrected"
    if str(name) not in LAW_NAMES:
        raise InputError(f"counterexample names an unknown control law {name!r} (known: {', '.join(LAW_NAMES)})")
    # A finer output grid for short replays, so that their plots resolve the approach to the floor.
    return replay(p, s0, r, t_final, law=str(name), u_floor=_number(cx, "u_floor") or 0.0,
                  dt=min(REPLAY_DT, t_final / 1000), feedforward=bool(cx.get("feedforward", True)), control=control)
