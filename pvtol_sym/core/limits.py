"""Actuator and attitude limits: thrust in [thrust_min, thrust_max], |theta| <= tilt_max, |tau| <= torque_max.

One validated record shared by the envelope certificates (:mod:`pvtol_sym.regions`), the saturating
simulators (:mod:`pvtol_sym.sim`) and the studies. SI units throughout: N, rad, N m, rad/s; ``None`` means
"no limit". The command line takes the tilt and the rate in degrees and converts once, here.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from pvtol_sym.core.errors import InputError

__all__ = ["ActuatorLimits"]


def _opt(name: str, value: object, *, allow_zero: bool = False) -> float | None:
    if value is None:
        return None
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        kind = "non-negative" if allow_zero else "positive"
        raise InputError(f"{name} must be a {kind} finite number, got {value!r}")
    return v


@dataclass(frozen=True)
class ActuatorLimits:
    """Limits on the physical inputs and attitude (SI units; ``None``: unlimited).

    Parameters
    ----------
    thrust_min, thrust_max : float or None
        Bounds on the collective thrust ``u`` [N]; ``0 <= thrust_min < thrust_max``.
    tilt_max : float or None
        Bound on ``|theta|`` [rad], below ``pi/2``.
    torque_max : float or None
        Bound on ``|tau|`` [N m].
    rate_max : float or None
        Bound on ``|theta'|`` [rad/s].

    Examples
    --------
    >>> ActuatorLimits.from_degrees(thrust_min=2.0, thrust_max=40.0, tilt_max_deg=30.0).tilt_max
    0.5235987755982988
    """

    thrust_min: float | None = None
    thrust_max: float | None = None
    tilt_max: float | None = None
    torque_max: float | None = None
    rate_max: float | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "thrust_min", _opt("thrust-min", self.thrust_min, allow_zero=True))
        set_(self, "thrust_max", _opt("thrust-max", self.thrust_max))
        set_(self, "tilt_max", _opt("tilt-max", self.tilt_max))
        set_(self, "torque_max", _opt("torque-max", self.torque_max))
        set_(self, "rate_max", _opt("rate-max", self.rate_max))
        if self.thrust_min is not None and self.thrust_max is not None and self.thrust_min >= self.thrust_max:
            raise InputError(f"thrust-min ({self.thrust_min:g} N) must be below thrust-max ({self.thrust_max:g} N)")
        if self.tilt_max is not None and self.tilt_max >= math.pi / 2:
            raise InputError(f"tilt-max must be below 90 degrees, got {math.degrees(self.tilt_max):g}")

    @classmethod
    def from_degrees(
        cls,
        thrust_min: float | None = None,
        thrust_max: float | None = None,
        tilt_max_deg: float | None = None,
        torque_max: float | None = None,
        rate_max_deg: float | None = None,
    ) -> ActuatorLimits:
        """Build from the command line's units (tilt in degrees, rate in degrees per second)."""
        tilt = None if tilt_max_deg is None else math.radians(_opt("tilt-max", tilt_max_deg) or 0.0)
        rate = None if rate_max_deg is None else math.radians(_opt("rate-max", rate_max_deg) or 0.0)
        return cls(thrust_min, thrust_max, tilt, torque_max, rate)

    @property
    def any(self) -> bool:
        """True when at least one limit is set."""
        return any(v is not None for v in asdict(self).values())

    def as_json(self) -> dict[str, float | None]:
        """SI values, ``None`` where unset (the ``limits`` entry of the JSON outputs)."""
        return asdict(self)
