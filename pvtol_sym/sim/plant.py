"""The mismatched closed loop: a plant apart from the controller's model, actuator limits, sampled control.

One model, used by both simulators (:func:`pvtol_sym.sim.simulate.simulate` with ``plant=`` and
:func:`pvtol_sym.sim.batch.simulate_batch` with ``plant=``), so that a run of the batch and the same run of
``simulate`` integrate the same equations:

* **controller** (:func:`control_law`): the corrected linearising law of
  :func:`pvtol_sym.dynamics.numeric.control` with the *controller's* parameters ``p`` (mass, inertia, gains),
  evaluated on the measured rigid-body state ``[x, x', z, z', theta, theta']`` (plus measurement noise when
  sampled) and on its own dynamic-extension states ``u, u'`` (integrators inside the controller: known
  exactly);
* **actuators** (:func:`plant_rhs`): the commanded thrust ``u`` (the extension state) is clipped to
  ``[thrust_min or 0, thrust_max]`` when a thrust limit is set, the commanded torque to ``|tau| <= torque_max``;
* **plant**: ``x'' = (-u_a sin(theta) + f_x)/m_p``, ``z'' = (u_a cos(theta) + f_z)/m_p - g``,
  ``theta'' = tau_a/J_p``, with the plant's own mass ``m_p``, inertia ``J_p`` and a constant wind force
  ``(f_x, f_z)`` [N];
* **sampling**: with a control rate ``f`` the controller runs at ``t_j = j/f`` and holds ``[u'', tau]``
  constant until ``t_{j+1}`` (zero-order hold); without one it acts continuously.

The *singularity* is the controller's thrust ``u`` reaching ``u_eps`` (the law divides by it), whatever the
actuator does. A *limit hit* is an instant where a commanded input lies outside its actuator limit (so the
actuator saturates), or where ``|theta|`` / ``|theta'|`` exceed ``tilt_max`` / ``rate_max`` when those are set
(these two are not enforced, only reported).

Measurement noise is a counter-based stream (:func:`noise_normals`): the normal draw for a run depends only on
its noise seed and the sample index ``j``, not on how runs are grouped, so one run of a batch replays alone.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from pvtol_sym.core.errors import InputError
from pvtol_sym.core.limits import ActuatorLimits
from pvtol_sym.core.params import Params

__all__ = [
    "NOISE_NAMES",
    "Plant",
    "PlantBatch",
    "control_law",
    "control_law_trig",
    "limit_violation",
    "noise_normals",
    "plant_rhs",
]

Array = npt.NDArray[np.float64]

#: Measured components that carry noise, in state order (the extension states u, u' are the controller's own).
NOISE_NAMES = ("x", "x'", "z", "z'", "theta", "theta'")


def _positive(name: str, value: object) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise InputError(f"{name} must be positive and finite, got {value!r}")
    return v


def _finite(name: str, value: object) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise InputError(f"{name} must be finite, got {value!r}")
    return v


@dataclass(frozen=True)
class Plant:
    """The vehicle being flown, where it differs from the controller's model (``None``: as the controller).

    Parameters
    ----------
    mass, inertia : float or None
        Plant mass [kg] and inertia [kg m^2]; ``None`` takes the controller's ``p.m`` / ``p.J``.
    limits : ActuatorLimits
        Thrust and torque saturation (enforced), tilt and rate bounds (reported only).
    control_rate : float or None
        Sampling rate of the controller [Hz] with a zero-order hold; ``None``: continuous.
    noise : 6 floats
        Standard deviations of the measurement noise on ``x, x', z, z', theta, theta'`` (SI units); needs a
        control rate (noise is drawn at the sample instants).
    noise_seed : int
        Seed of the noise stream (:func:`noise_normals`).
    wind : 2 floats
        Constant force ``(f_x, f_z)`` [N] on the vehicle.

    Examples
    --------
    >>> Plant.from_errors(Params(), mass_error=0.1).mass
    1.98
    """

    mass: float | None = None
    inertia: float | None = None
    limits: ActuatorLimits = field(default_factory=ActuatorLimits)
    control_rate: float | None = None
    noise: tuple[float, float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    noise_seed: int = 0
    wind: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if self.mass is not None:
            set_(self, "mass", _positive("plant mass", self.mass))
        if self.inertia is not None:
            set_(self, "inertia", _positive("plant inertia", self.inertia))
        if not isinstance(self.limits, ActuatorLimits):
            raise InputError("limits must be an ActuatorLimits")
        if self.control_rate is not None:
            set_(self, "control_rate", _positive("control rate", self.control_rate))
        noise = tuple(self.noise)
        if len(noise) != 6:
            raise InputError(f"noise needs 6 standard deviations ({', '.join(NOISE_NAMES)}), got {len(noise)}")
        vals = []
        for name, v in zip(NOISE_NAMES, noise, strict=True):
            f = _finite(f"noise on {name}", v)
            if f < 0:
                raise InputError(f"noise on {name} must be a non-negative standard deviation, got {v!r}")
            vals.append(f)
        set_(self, "noise", tuple(vals))
        if any(vals) and self.control_rate is None:
            raise InputError("measurement noise needs a control rate (it is drawn at the sample instants)")
        if isinstance(self.noise_seed, bool) or int(self.noise_seed) != self.noise_seed or self.noise_seed < 0:
            raise InputError(f"noise seed must be a non-negative integer, got {self.noise_seed!r}")
        set_(self, "noise_seed", int(self.noise_seed))
        wind = tuple(self.wind)
        if len(wind) != 2:
            raise InputError(f"wind needs 2 components (f_x, f_z) [N], got {len(wind)}")
        set_(self, "wind", (_finite("wind f_x", wind[0]), _finite("wind f_z", wind[1])))

    @classmethod
    def from_errors(cls, p: Params, mass_error: float = 0.0, inertia_error: float = 0.0, **kw: Any) -> Plant:
        """Plant mass ``p.m (1 + mass_error)`` and inertia ``p.J (1 + inertia_error)`` (errors > -1)."""
        me = _finite("mass error", mass_error)
        ie = _finite("inertia error", inertia_error)
        if me <= -1 or ie <= -1:
            raise InputError("relative mass and inertia errors must be greater than -1 (a positive plant)")
        return cls(mass=p.m * (1 + me), inertia=p.J * (1 + ie), **kw)

    def masses(self, p: Params) -> tuple[float, float]:
        """``(m_p, J_p)`` with the controller's values filled in."""
        return (p.m if self.mass is None else self.mass, p.J if self.inertia is None else self.inertia)

    def as_json(self, p: Params | None = None) -> dict[str, Any]:
        """The ``plant`` entry of the JSON outputs."""
        m, j = self.masses(p) if p is not None else (self.mass, self.inertia)
        return {
            "mass": m,
            "inertia": j,
            "limits": self.limits.as_json(),
            "control_rate": self.control_rate,
            "noise": list(self.noise),
            "noise_seed": self.noise_seed,
            "wind": list(self.wind),
        }


@dataclass(frozen=True)
class PlantBatch:
    """N plants for the batch simulator: per-run mass, inertia, rate, wind and noise seed; shared limits and
    noise levels.

    Attributes
    ----------
    mass, inertia : (N,) arrays
    control_rate : (N,) array
        Hz; NaN for a continuous controller.
    wind : (N, 2) array
    noise_seed : (N,) uint64 array
    limits : ActuatorLimits
    noise : (6,) array
    """

    mass: Array
    inertia: Array
    control_rate: Array
    wind: Array
    noise_seed: npt.NDArray[np.uint64]
    limits: ActuatorLimits
    noise: Array

    @property
    def n(self) -> int:
        return int(self.mass.shape[0])

    @classmethod
    def from_plants(cls, p: Params, plants: Sequence[Plant]) -> PlantBatch:
        """Stack plants (they must share limits and noise levels)."""
        if not plants:
            raise InputError("need at least one plant")
        lim, noise = plants[0].limits, plants[0].noise
        if any(q.limits != lim or q.noise != noise for q in plants):
            raise InputError("the plants of one batch must share their limits and noise levels")
        mj = np.array([q.masses(p) for q in plants], dtype=float)
        rate = np.array([np.nan if q.control_rate is None else q.control_rate for q in plants])
        return cls(
            mass=mj[:, 0],
            inertia=mj[:, 1],
            control_rate=rate,
            wind=np.array([q.wind for q in plants], dtype=float),
            noise_seed=np.array([q.noise_seed for q in plants], dtype=np.uint64),
            limits=lim,
            noise=np.array(noise, dtype=float),
        )

    @classmethod
    def broadcast(cls, p: Params, plant: Plant, n: int) -> PlantBatch:
        """The same plant for ``n`` runs."""
        one = cls.from_plants(p, [plant])
        return cls(
            mass=np.repeat(one.mass, n),
            inertia=np.repeat(one.inertia, n),
            control_rate=np.repeat(one.control_rate, n),
            wind=np.repeat(one.wind, n, axis=0),
            noise_seed=np.repeat(one.noise_seed, n),
            limits=one.limits,
            noise=one.noise,
        )

    def plant(self, i: int) -> Plant:
        """Run ``i`` as a :class:`Plant` (for a replay with :func:`pvtol_sym.sim.simulate.simulate`)."""
        rate = float(self.control_rate[i])
        return Plant(
            mass=float(self.mass[i]),
            inertia=float(self.inertia[i]),
            limits=self.limits,
            control_rate=None if math.isnan(rate) else rate,
            noise=tuple(float(v) for v in self.noise),  # type: ignore[arg-type]
            noise_seed=int(self.noise_seed[i]),
            wind=(float(self.wind[i, 0]), float(self.wind[i, 1])),
        )


# --- the model (component-first arrays: s[k] is a scalar or an (N,) array) ------------------------------


def control_law(p: Params, s: Array, r: Array, feedforward: bool = True) -> tuple[Array, Array]:
    """``(u'', tau)`` of the corrected law with the controller's parameters, on component-first arrays.

    ``s`` is ``(8,)`` or ``(8, N)`` (measured rigid-body state and the controller's ``u, u'``), ``r`` is
    ``(10,)`` or ``(10, N)``. The same fused formulas as :func:`pvtol_sym.sim.batch.closed_loop_rhs` (tested
    equal to :func:`pvtol_sym.dynamics.numeric.control` to 1e-12).
    """
    ddu, tau, _, _ = control_law_trig(p, s, r, feedforward)
    return ddu, tau


def control_law_trig(p: Params, s: Array, r: Array, feedforward: bool = True) -> tuple[Array, Array, Array, Array]:
    """:func:`control_law` plus ``(sin theta, cos theta)`` of ``s``, for :func:`plant_rhs` on the same state."""
    x, dx, z, dz, th, dth, u, du = s
    kt, ka = p.k_tra, p.k_alt
    m = p.m
    sn = np.sin(th)
    cs = np.cos(th)
    usn = u * sn
    ucs = u * cs
    ax = -usn / m
    az = ucs / m - p.g
    jx = (-du * sn - dth * ucs) / m
    jz = (du * cs - dth * usn) / m
    vx = -(kt[0] * (x - r[0]) + kt[1] * (dx - r[2]) + kt[2] * (ax - r[4]) + kt[3] * (jx - r[6]))
    vz = -(ka[0] * (z - r[1]) + ka[1] * (dz - r[3]) + ka[2] * (az - r[5]) + ka[3] * (jz - r[7]))
    if feedforward:
        vx = vx + r[8]
        vz = vz + r[9]
    two_dudth = 2.0 * du * dth
    dth2 = dth * dth
    a1 = m * vx - (-two_dudth * cs + usn * dth2)
    a2 = m * vz - (-two_dudth * sn - ucs * dth2)
    ddu = -sn * a1 + cs * a2
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = p.J * (-cs * a1 - sn * a2) / u
    return ddu, tau, sn, cs


def _thrust_bounds(lim: ActuatorLimits) -> tuple[float, float] | None:
    if lim.thrust_min is None and lim.thrust_max is None:
        return None
    return (lim.thrust_min or 0.0, math.inf if lim.thrust_max is None else lim.thrust_max)


def plant_rhs(
    g: float,
    mass: Array | float,
    inertia: Array | float,
    limits: ActuatorLimits,
    wind: tuple[Array | float, Array | float],
    s: Array,
    ddu: Array,
    tau: Array,
    trig: tuple[Array, Array] | None = None,
) -> Array:
    """``s'`` of the plant under the commanded ``(u'', tau)``, after the actuator limits (component-first).

    ``trig`` is ``(sin theta, cos theta)`` of ``s`` when already computed (:func:`control_law_trig`).
    """
    dx, dz, th, dth, u, du = s[1], s[3], s[4], s[5], s[6], s[7]
    tb = _thrust_bounds(limits)
    ua = u if tb is None else np.clip(u, tb[0], tb[1])
    ta = tau if limits.torque_max is None else np.clip(tau, -limits.torque_max, limits.torque_max)
    sn, cs = (np.sin(th), np.cos(th)) if trig is None else trig
    out = np.empty_like(s)
    out[0] = dx
    out[1] = (-ua * sn + wind[0]) / mass
    out[2] = dz
    out[3] = (ua * cs + wind[1]) / mass - g
    out[4] = dth
    out[5] = ta / inertia
    out[6] = du
    out[7] = ddu
    return out


def limit_violation(limits: ActuatorLimits, s: Array, tau: Array) -> npt.NDArray[np.bool_]:
    """True where a commanded input lies outside its limit or an attitude bound is exceeded."""
    th, dth, u = s[4], s[5], s[6]
    hit: Any = np.zeros(np.shape(u), dtype=bool)
    tb = _thrust_bounds(limits)
    if tb is not None:
        hit = hit | (u < tb[0]) | (u > tb[1])
    with np.errstate(invalid="ignore"):
        if limits.torque_max is not None:
            hit = hit | ~(np.abs(tau) <= limits.torque_max)
        if limits.tilt_max is not None:
            hit = hit | (np.abs(th) > limits.tilt_max)
        if limits.rate_max is not None:
            hit = hit | (np.abs(dth) > limits.rate_max)
    return np.asarray(hit, dtype=bool)


_MASK64 = np.uint64(0xFFFFFFFFFFFFFFFF)


def _splitmix64(x: npt.NDArray[np.uint64]) -> npt.NDArray[np.uint64]:
    """SplitMix64's finaliser (Steele, Lea, Flood 2014): a bijective, well-mixing map of 64-bit words."""
    with np.errstate(over="ignore"):
        z = x + np.uint64(0x9E3779B97F4A7C15)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return z ^ (z >> np.uint64(31))


def noise_normals(seeds: npt.ArrayLike, j: int) -> Array:
    """Standard normal draws ``(6, N)`` for sample index ``j`` of runs with noise seeds ``seeds`` (N,).

    Counter-based: a pure function of ``(seed, j, component)`` (SplitMix64 hashing, Box-Muller), so a run
    gets the same noise alone or inside any batch.
    """
    sd = np.atleast_1d(np.asarray(seeds, dtype=np.uint64))
    with np.errstate(over="ignore"):
        base = _splitmix64(sd ^ _splitmix64(np.full_like(sd, np.uint64(j))))
        out = np.empty((6, sd.size))
        for k in range(3):
            a = _splitmix64(base + np.uint64(2 * k + 1))
            b = _splitmix64(base + np.uint64(2 * k + 2))
            # 53-bit uniforms in (0, 1]; Box-Muller gives two independent normals per pair.
            u1 = ((a >> np.uint64(11)).astype(np.float64) + 1.0) * 2.0**-53
            u2 = (b >> np.uint64(11)).astype(np.float64) * 2.0**-53
            rad = np.sqrt(-2.0 * np.log(u1))
            out[2 * k] = rad * np.cos(2 * np.pi * u2)
            out[2 * k + 1] = rad * np.sin(2 * np.pi * u2)
    return out
