"""Flat-output references with derivatives up to the fourth, the named scenarios, and their linear predictions.

A reference gives ``x_d(t), z_d(t)`` and their first four derivatives packed in the order of
:data:`pvtol_sym.dynamics.numeric.REF_NAMES`:
``[x_d, z_d, x_d', z_d', x_d'', z_d'', x_d''', z_d''', x_d'''', z_d'''']``.
The fourth derivatives are the feed-forward that the paper's law (87) lacks: it assumes ``xi_d' = A xi_d``,
which holds only when ``x_d'''' = z_d'''' = 0``.

Because the linearising feedback makes each channel an exact quadruple integrator, the tracking error of one
channel obeys ``e'''' = -K e - (1 - f) q_d''''`` (``f = 1`` with feed-forward, ``0`` without). The helpers at
the bottom turn that into predictions (error decay rate, steady-state error amplitude) that the simulations
are compared with.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.linalg as sla

from pvtol_sym.core.errors import InputError
from pvtol_sym.core.params import PAPER_SET_POINT, Params, channel_matrix
from pvtol_sym.dynamics import numeric

__all__ = [
    "SCENARIOS",
    "Circle",
    "FigureEight",
    "Scenario",
    "SetPoint",
    "Trajectory",
    "Transition",
    "closed_form_error",
    "fit_decay_rate",
    "linear_error_response",
    "scenario",
    "slowest_decay_rate",
    "smoothstep9",
    "state_on_reference",
    "steady_state_amplitudes",
    "steady_state_error",
    "steady_state_error_amplitude",
]

Array = npt.NDArray[np.float64]


class Trajectory(ABC):
    """A reference for the two flat outputs; subclasses give :meth:`derivatives`."""

    name: str = "trajectory"

    @abstractmethod
    def derivatives(self, t: npt.ArrayLike) -> Array:
        """``q_d^(k)(t)`` for ``k = 0..4``: shape ``t.shape + (5, 2)``, last axis ``(x_d, z_d)``."""

    def evaluate(self, t: npt.ArrayLike) -> Array:
        """The reference vector(s): shape ``t.shape + (10,)`` in :data:`pvtol_sym.dynamics.numeric.REF_NAMES` order."""
        d = self.derivatives(t)
        return d.reshape((*d.shape[:-2], 10))

    def __call__(self, t: float) -> Array:
        return self.evaluate(float(t))

    def describe(self) -> str:
        """One line for summaries."""
        return self.name


def _finite(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise InputError(f"{name} must be finite, got {value!r}")
    return v


def _positive(name: str, value: float) -> float:
    v = _finite(name, value)
    if v <= 0:
        raise InputError(f"{name} must be positive, got {value!r}")
    return v


def _pair(name: str, value: Sequence[float]) -> tuple[float, float]:
    vals = tuple(value)
    if len(vals) != 2:
        raise InputError(f"{name} needs 2 numbers (x, z), got {len(vals)}")
    return (_finite(name, vals[0]), _finite(name, vals[1]))


def _sinusoid(t: Array, amp: float, omega: float, phase: float) -> Array:
    """``d^k/dt^k amp sin(omega t + phase)`` for k = 0..4, on a new last axis."""
    k = np.arange(5)
    return np.asarray(amp * omega**k * np.sin(omega * t[..., None] + phase + k * (np.pi / 2)), dtype=np.float64)


@dataclass(frozen=True)
class SetPoint(Trajectory):
    """Constant position, all derivatives zero (the paper's Section 4 target)."""

    x: float = -1.0
    z: float = 1.5
    name: str = "set-point"

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", _finite("x_d", self.x))
        object.__setattr__(self, "z", _finite("z_d", self.z))

    def derivatives(self, t: npt.ArrayLike) -> Array:
        t = np.asarray(t, dtype=float)
        out = np.zeros((*t.shape, 5, 2))
        out[..., 0, 0] = self.x
        out[..., 0, 1] = self.z
        return out

    def describe(self) -> str:
        return f"set-point x_d = {self.x:g} m, z_d = {self.z:g} m"


@dataclass(frozen=True)
class Circle(Trajectory):
    """``x_d = c_x + R cos(w t)``, ``z_d = c_z + R sin(w t)``: constant speed ``R w``, ``|q_d''''| = R w^4``."""

    center: tuple[float, float] = (0.0, 1.5)
    radius: float = 1.0
    omega: float = 0.5
    name: str = "circle"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _pair("center", self.center))
        object.__setattr__(self, "radius", _positive("radius", self.radius))
        object.__setattr__(self, "omega", _positive("omega", self.omega))

    def derivatives(self, t: npt.ArrayLike) -> Array:
        t = np.asarray(t, dtype=float)
        x = _sinusoid(t, self.radius, self.omega, np.pi / 2)
        z = _sinusoid(t, self.radius, self.omega, 0.0)
        x[..., 0] += self.center[0]
        z[..., 0] += self.center[1]
        return np.stack([x, z], axis=-1)

    def describe(self) -> str:
        return (
            f"circle centre ({self.center[0]:g}, {self.center[1]:g}) m, radius {self.radius:g} m, "
            f"omega {self.omega:g} rad/s"
        )


@dataclass(frozen=True)
class FigureEight(Trajectory):
    """Lissajous 1:2 figure-eight: ``x_d = c_x + a_x sin(w t)``, ``z_d = c_z + a_z sin(2 w t)``."""

    center: tuple[float, float] = (0.0, 1.5)
    amplitude: tuple[float, float] = (1.5, 0.5)
    omega: float = 0.4
    name: str = "figure8"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _pair("center", self.center))
        ax, az = _pair("amplitude", self.amplitude)
        object.__setattr__(self, "amplitude", (_positive("amplitude x", ax), _positive("amplitude z", az)))
        object.__setattr__(self, "omega", _positive("omega", self.omega))

    def derivatives(self, t: npt.ArrayLike) -> Array:
        t = np.asarray(t, dtype=float)
        x = _sinusoid(t, self.amplitude[0], self.omega, 0.0)
        z = _sinusoid(t, self.amplitude[1], 2.0 * self.omega, 0.0)
        x[..., 0] += self.center[0]
        z[..., 0] += self.center[1]
        return np.stack([x, z], axis=-1)

    def describe(self) -> str:
        return (
            f"figure-eight centre ({self.center[0]:g}, {self.center[1]:g}) m, amplitudes "
            f"({self.amplitude[0]:g}, {self.amplitude[1]:g}) m, omega {self.omega:g} rad/s"
        )


#: ``s(tau) = 126 tau^5 - 420 tau^6 + 540 tau^7 - 315 tau^8 + 70 tau^9``: the degree-9 polynomial with
#: s(0) = 0, s(1) = 1 and derivatives 1..4 zero at both ends (so the fourth derivative is continuous).
_SMOOTHSTEP9 = np.polynomial.Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])
#: It and its derivatives 1..4, formed once (``deriv()`` per call made a reference evaluation cost ~0.4 ms).
_SMOOTHSTEP9_DERIVATIVES = tuple(_SMOOTHSTEP9.deriv(k) if k else _SMOOTHSTEP9 for k in range(5))


def smoothstep9(tau: npt.ArrayLike) -> Array:
    """Derivatives 0..4 of the degree-9 smoothstep on ``tau`` clipped to [0, 1]; shape ``tau.shape + (5,)``."""
    tau = np.asarray(tau, dtype=float)
    inside = (tau > 0.0) & (tau < 1.0)
    tc = np.clip(tau, 0.0, 1.0)
    out = np.empty((*tau.shape, 5))
    for k, poly in enumerate(_SMOOTHSTEP9_DERIVATIVES):
        val = poly(tc)
        out[..., k] = val if k == 0 else np.where(inside, val, 0.0)
    return out


@dataclass(frozen=True)
class Transition(Trajectory):
    """Rest-to-rest point-to-point move along a straight line with the degree-9 smoothstep profile."""

    start: tuple[float, float] = (0.0, 0.0)
    end: tuple[float, float] = PAPER_SET_POINT
    t_start: float = 1.0
    duration: float = 6.0
    name: str = "transition"

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _pair("start", self.start))
        object.__setattr__(self, "end", _pair("end", self.end))
        object.__setattr__(self, "t_start", _finite("t_start", self.t_start))
        object.__setattr__(self, "duration", _positive("duration", self.duration))

    def derivatives(self, t: npt.ArrayLike) -> Array:
        t = np.asarray(t, dtype=float)
        s = smoothstep9((t - self.t_start) / self.duration)
        scale = self.duration ** -np.arange(5)
        s = s * scale
        q0 = np.asarray(self.start)
        dq = np.asarray(self.end) - q0
        out = s[..., :, None] * dq
        out[..., 0, :] += q0
        return out

    def describe(self) -> str:
        return (
            f"transition ({self.start[0]:g}, {self.start[1]:g}) -> ({self.end[0]:g}, {self.end[1]:g}) m "
            f"from t = {self.t_start:g} s over {self.duration:g} s (degree-9 smoothstep)"
        )


def state_on_reference(p: Params, reference: Callable[[float], Array], t: float = 0.0) -> Array:
    """The extended state whose flat state equals the reference at ``t`` (zero tracking error), via T^-1."""
    r = np.asarray(reference(t), dtype=float)
    s = numeric.flat_state_inverse(p, r[:8])
    if not np.all(np.isfinite(s)):
        raise InputError("the reference asks for zero thrust at t = 0 (z_d'' = -g, x_d'' = 0): no state matches it")
    return s


@dataclass(frozen=True)
class Scenario:
    """A named run: reference, initial state and default horizon."""

    name: str
    description: str
    reference: Trajectory
    s0: Array
    t_final: float


def _paper(p: Params) -> Scenario:
    return Scenario(
        "paper",
        "Section 4: start hovering at the origin (u = m g), step to x_d = -1 m, z_d = 1.5 m",
        SetPoint(*PAPER_SET_POINT),
        numeric.hover_state(p),
        25.0,
    )


def _circle(p: Params) -> Scenario:
    return Scenario(
        "circle",
        "start hovering at the origin, track a 1 m circle around (0, 1.5) m at 0.5 rad/s",
        Circle(),
        numeric.hover_state(p),
        60.0,
    )


def _figure8(p: Params) -> Scenario:
    return Scenario(
        "figure8",
        "start hovering at the origin, track a 1:2 Lissajous figure-eight around (0, 1.5) m",
        FigureEight(),
        numeric.hover_state(p),
        60.0,
    )


def _transition(p: Params) -> Scenario:
    ref = Transition()
    return Scenario(
        "transition",
        "start hovering at the origin on the reference, smooth rest-to-rest move to (-1, 1.5) m",
        ref,
        state_on_reference(p, ref, 0.0),
        40.0,
    )


#: Scenario builders by name (``pvtol-sym simulate --scenario NAME``).
SCENARIOS: dict[str, Callable[[Params], Scenario]] = {
    "paper": _paper,
    "circle": _circle,
    "figure8": _figure8,
    "transition": _transition,
}


def scenario(name: str, p: Params) -> Scenario:
    """Build the named scenario for parameters ``p`` (raises :class:`InputError` for an unknown name)."""
    try:
        build = SCENARIOS[name]
    except KeyError:
        raise InputError(f"unknown scenario {name!r}; choose one of {', '.join(SCENARIOS)}") from None
    return build(p)


# --- linear predictions (Theorem 2 and the missing feed-forward) -------------------------------------------


def slowest_decay_rate(gains: Sequence[float]) -> float:
    """``-max Re(pole)`` of one channel: the asymptotic decay rate [1/s] of its tracking error."""
    return -float(np.max(np.linalg.eigvals(channel_matrix(gains)).real))


def closed_form_error(p: Params, e0: npt.ArrayLike, t: npt.ArrayLike) -> Array:
    """Flat tracking error ``e(t) = exp(A_cl t) e0`` per channel (exact under the feed-forward law).

    ``e0`` is in flat-state order ``[e_x, e_z, e_x', e_z', ...]`` (8,); returns ``t.shape + (8,)``.
    """
    e0 = np.asarray(e0, dtype=float)
    t = np.asarray(t, dtype=float)
    out = np.empty((*t.shape, 8))
    for ch, gains in ((0, p.k_tra), (1, p.k_alt)):
        a = channel_matrix(gains)
        w, v = sla.eig(a)
        # Modal form is exact and fast when the eigenvectors are well conditioned (distinct poles, as for
        # eq 88); repeated or nearly repeated poles fall back to one expm per time.
        if np.linalg.cond(v) < 1e6:
            c = np.linalg.solve(v, e0[ch::2].astype(complex))
            vals = np.real((v[None, :, :] * (np.exp(np.outer(t.ravel(), w)) * c)[:, None, :]).sum(axis=-1))
        else:
            vals = np.array([sla.expm(a * ti) @ e0[ch::2] for ti in t.ravel()])
        out[..., ch::2] = vals.reshape((*t.shape, 4))
    return out


def steady_state_error_amplitude(gains: Sequence[float], amplitude: float, omega: float) -> float:
    """Amplitude of the position error without feed-forward for ``q_d = amplitude sin(omega t + phi)``.

    ``e'''' + k4 e''' + k3 e'' + k2 e' + k1 e = -q_d''''``, so in steady state
    ``|e| = amplitude omega^4 / |s^4 + k4 s^3 + k3 s^2 + k2 s + k1|`` at ``s = j omega``.
    """
    k1, k2, k3, k4 = (float(k) for k in gains)
    s = 1j * omega
    return float(amplitude * omega**4 / abs(s**4 + k4 * s**3 + k3 * s**2 + k2 * s + k1))


def _sinusoids(reference: Trajectory) -> tuple[list[tuple[float, float, float]], list[tuple[float, float, float]]]:
    """``(amplitude, omega, phase)`` terms of ``x_d - c_x`` and ``z_d - c_z``; empty for non-periodic references."""
    if isinstance(reference, Circle):
        return [(reference.radius, reference.omega, np.pi / 2)], [(reference.radius, reference.omega, 0.0)]
    if isinstance(reference, FigureEight):
        return (
            [(reference.amplitude[0], reference.omega, 0.0)],
            [(reference.amplitude[1], 2.0 * reference.omega, 0.0)],
        )
    if isinstance(reference, SetPoint | Transition):
        return [], []
    raise TypeError(f"no steady-state prediction for {type(reference).__name__}")


def _char_poly(gains: Sequence[float], s: complex) -> complex:
    k1, k2, k3, k4 = (float(k) for k in gains)
    return complex(s**4 + k4 * s**3 + k3 * s**2 + k2 * s + k1)


def steady_state_error(p: Params, reference: Trajectory, t: npt.ArrayLike) -> Array:
    """Predicted steady-state position error ``(e_x, e_z)`` without feed-forward; shape ``t.shape + (2,)``.

    For ``q_d = c + a sin(w t + phi)`` the error obeys ``p(d/dt) e = -a w^4 sin(w t + phi)`` with
    ``p(s) = s^4 + k4 s^3 + k3 s^2 + k2 s + k1``, whose periodic solution is
    ``-a w^4 / |p(j w)| sin(w t + phi - arg p(j w))``. Zero for a set-point or a transition.
    """
    t = np.asarray(t, dtype=float)
    out = np.zeros((*t.shape, 2))
    for ch, (terms, gains) in enumerate(zip(_sinusoids(reference), (p.k_tra, p.k_alt), strict=True)):
        for amp, omega, phase in terms:
            pj = _char_poly(gains, 1j * omega)
            out[..., ch] -= amp * omega**4 / abs(pj) * np.sin(omega * t + phase - np.angle(pj))
    return out


def steady_state_amplitudes(p: Params, reference: Trajectory) -> tuple[float, float]:
    """Predicted late position-error amplitudes ``(x, z)`` [m] without feed-forward.

    Sinusoidal references (circle, figure-eight) give :func:`steady_state_error_amplitude` per channel; a
    set-point or a finished transition has no fourth derivative after a while, so the error decays to 0.
    """
    xs, zs = _sinusoids(reference)
    return (
        sum(steady_state_error_amplitude(p.k_tra, a, w) for a, w, _ in xs),
        sum(steady_state_error_amplitude(p.k_alt, a, w) for a, w, _ in zs),
    )


def fit_decay_rate(t: npt.ArrayLike, err: npt.ArrayLike, t_start: float, t_end: float) -> float:
    """Least-squares slope of ``-log(err)`` on ``[t_start, t_end]``: a measured exponential decay rate [1/s]."""
    t = np.asarray(t, dtype=float)
    err = np.asarray(err, dtype=float)
    sel = (t >= t_start) & (t <= t_end) & (err > 0)
    if np.count_nonzero(sel) < 3:
        raise ValueError("fit window holds fewer than 3 positive samples")
    slope = np.polyfit(t[sel], np.log(err[sel]), 1)[0]
    return -float(slope)


def linear_error_response(
    p: Params, reference: Trajectory, e0: npt.ArrayLike, t: npt.ArrayLike, feedforward: bool = True
) -> Array:
    """Flat tracking error predicted by the linear error dynamics alone (no vehicle model involved).

    Per channel ``e' = A_cl e - (1 - f) B q_d''''(t)``. With feed-forward this is :func:`closed_form_error`;
    without it the forced part is integrated (DOP853, rtol = atol = 1e-12) on the 8-dimensional linear system.
    Returns ``t.shape + (8,)`` in flat-state order.
    """
    from scipy.integrate import solve_ivp

    t = np.asarray(t, dtype=float)
    if feedforward:
        return closed_form_error(p, e0, t)
    a_x, a_z = channel_matrix(p.k_tra), channel_matrix(p.k_alt)

    def rhs(tt: float, e: Array) -> Array:
        q4 = reference.derivatives(tt)[4]
        out = np.empty(8)
        out[0::2] = a_x @ e[0::2]
        out[1::2] = a_z @ e[1::2]
        out[6] -= q4[0]
        out[7] -= q4[1]
        return out

    sol = solve_ivp(rhs, (float(t.min()), float(t.max())), np.asarray(e0, dtype=float), method="DOP853",
                    t_eval=np.sort(t.ravel()), rtol=1e-12, atol=1e-12)
    order = np.argsort(t.ravel(), kind="stable")
    out = np.empty((t.size, 8))
    out[order] = sol.y.T
    return out.reshape((*t.shape, 8))
