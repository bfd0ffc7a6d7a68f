"""Plain numpy reference of the extended PVTOL, written from the paper's equations (corrected forms).

This is the independent implementation that the SymPy derivation, the CasADi functions and the generated C
code are all compared with. Every function broadcasts over leading axes, so a batch of N states is an
``(N, 8)`` array.

Conventions (see ``docs/conventions.md``):

* state ``s = [x, x', z, z', theta, theta', u, u']`` (eq 7 followed by the thrust and its rate);
* input ``w = [u'', tau]``;
* flat state ``xi = [x, z, x', z', x'', z'', x''', z''']`` (eq 23, with the true derivatives);
* reference ``r = [x_d, z_d, x_d', z_d', x_d'', z_d'', x_d''', z_d''', x_d'''', z_d'''']`` (eq 23 order,
  then the two fourth derivatives, used as a feed-forward; zero gives the paper's law).
"""

from __future__ import annotations

from typing import TypeVar

import numpy as np
import numpy.typing as npt

from pvtol_sym.core.params import Params

__all__ = [
    "FLAT_NAMES",
    "REF_NAMES",
    "STATE_NAMES",
    "control",
    "dynamics",
    "flat_entries",
    "flat_state",
    "flat_state_inverse",
    "hover_reference",
    "hover_state",
    "linear_input",
]

Array = npt.NDArray[np.float64]
F = TypeVar("F", float, Array)

STATE_NAMES = ("x", "x'", "z", "z'", "theta", "theta'", "u", "u'")
FLAT_NAMES = ("x", "z", "x'", "z'", "x''", "z''", "x'''", "z'''")
REF_NAMES = ("x_d", "z_d", "x_d'", "z_d'", "x_d''", "z_d''", "x_d'''", "z_d'''", "x_d''''", "z_d''''")


def dynamics(p: Params, s: npt.ArrayLike, w: npt.ArrayLike) -> Array:
    """Time derivative of the extended state under input ``w = [u'', tau]`` (eqs 4-6 plus u'' as input)."""
    s = np.asarray(s, dtype=float)
    w = np.asarray(w, dtype=float)
    th, u = s[..., 4], s[..., 6]
    out = np.empty(np.broadcast_shapes(s.shape, (*w.shape[:-1], 8)))
    out[..., 0] = s[..., 1]
    out[..., 1] = -u * np.sin(th) / p.m
    out[..., 2] = s[..., 3]
    out[..., 3] = u * np.cos(th) / p.m - p.g
    out[..., 4] = s[..., 5]
    out[..., 5] = w[..., 1] / p.J
    out[..., 6] = s[..., 7]
    out[..., 7] = w[..., 0]
    return out


def flat_state(p: Params, s: npt.ArrayLike) -> Array:
    """The map T of eq (24), corrected: ``x'' = -u sin(theta)/m`` and ``x''' = (...)/m``."""
    s = np.asarray(s, dtype=float)
    x, dx, z, dz, th, dth, u, du = np.moveaxis(s, -1, 0)
    entries = flat_entries(p, x, dx, z, dz, np.sin(th), np.cos(th), dth, u, du)
    # One state (the integrators' right-hand sides): np.array of 8 scalars is ~5x cheaper than np.stack.
    return np.array(entries) if s.ndim == 1 else np.stack(entries, axis=-1)


def flat_entries(p: Params, x: F, dx: F, z: F, dz: F, sn: F, cs: F, dth: F, u: F, du: F) -> list[F]:
    """The eight entries of :func:`flat_state` from the state's components and ``sin, cos`` of theta.

    Plain floats or arrays alike: the one place of T's formulas, for the printed laws of
    :mod:`pvtol_sym.dynamics.laws` (which fly one state in Python floats) as well as :func:`flat_state`.
    """
    return [
        x,
        z,
        dx,
        dz,
        -u * sn / p.m,
        u * cs / p.m - p.g,
        (-du * sn - u * dth * cs) / p.m,
        (du * cs - u * dth * sn) / p.m,
    ]


def flat_state_inverse(p: Params, xi: npt.ArrayLike) -> Array:
    """T^-1 on the branch u > 0, theta in (-pi, pi].

    The thrust acceleration ``(x'', z'' + g) = (u/m) (-sin theta, cos theta)`` fixes u and theta; the jerks
    then fix u' and theta'. Undefined where ``x'' = 0`` and ``z'' = -g`` (u = 0, the singularity): returns
    NaN there rather than an arbitrary angle.
    """
    xi = np.asarray(xi, dtype=float)
    x, z, dx, dz, ax, az, jx, jz = np.moveaxis(xi, -1, 0)
    bz = az + p.g
    u = p.m * np.hypot(ax, bz)
    th = np.arctan2(-ax, bz)
    sn, cs = np.sin(th), np.cos(th)
    du = p.m * (-sn * jx + cs * jz)
    with np.errstate(divide="ignore", invalid="ignore"):
        dth = np.where(u > 0, p.m * (-cs * jx - sn * jz) / u, np.nan)
    th = np.where(u > 0, th, np.nan)
    return np.stack([x, dx, z, dz, th, dth, u, du], axis=-1)


def linear_input(p: Params, s: npt.ArrayLike, r: npt.ArrayLike, feedforward: bool = True) -> Array:
    """The desired fourth derivatives ``u_l = q_d'''' - K (xi - xi_d)`` per channel (eq 60, corrected)."""
    e = flat_state(p, s) - np.asarray(r, dtype=float)[..., :8]
    r = np.asarray(r, dtype=float)
    kt = np.asarray(p.k_tra)
    ka = np.asarray(p.k_alt)
    vx = -(e[..., 0::2] @ kt)
    vz = -(e[..., 1::2] @ ka)
    if feedforward:
        vx = vx + r[..., 8]
        vz = vz + r[..., 9]
    return np.stack([vx, vz], axis=-1)


def control(p: Params, s: npt.ArrayLike, r: npt.ArrayLike, feedforward: bool = True) -> Array:
    """The linearising feedback (20)/(87) in its corrected form: ``[u'', tau] = E^-1 (m u_l - F)``.

    Diverges as u -> 0 (Corollary 1); callers that need a guard test ``|u|`` first.
    """
    s = np.asarray(s, dtype=float)
    v = linear_input(p, s, r, feedforward)
    th, dth, u, du = s[..., 4], s[..., 5], s[..., 6], s[..., 7]
    sn, cs = np.sin(th), np.cos(th)
    f1 = -2.0 * du * dth * cs + u * dth**2 * sn
    f2 = -2.0 * du * dth * sn - u * dth**2 * cs
    a1 = p.m * v[..., 0] - f1
    a2 = p.m * v[..., 1] - f2
    ddu = -sn * a1 + cs * a2
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = p.J * (-cs * a1 - sn * a2) / u
    return np.stack([ddu, tau], axis=-1)


def hover_state(p: Params, x: float = 0.0, z: float = 0.0) -> Array:
    """At rest, level, thrust ``m g``: the paper's initial condition of Section 4."""
    return np.array([x, 0.0, z, 0.0, 0.0, 0.0, p.hover_thrust, 0.0])


def hover_reference(x_d: float = 0.0, z_d: float = 0.0) -> Array:
    """A constant set-point: all derivatives zero."""
    r = np.zeros(10)
    r[0], r[1] = x_d, z_d
    return r



# --- physical meaning ----------------------------------------------------------------------------------


def embed_error(e_alt: npt.ArrayLike) -> Array:
    """An 8-vector flat error (eq 23 order) with the altitude error in the z slots and zero x error."""
    e_alt = np.asarray(e_alt, dtype=float)
    out = np.zeros((*e_alt.shape[:-1], 8))
    out[..., 1::2] = e_alt
    return out


def hover_initial_state(p: Params, e_alt: npt.ArrayLike, x_d: float = 0.0, z_d: float = 0.0) -> Array:
    """Physical initial state ``T^-1(xi_d + embedded error)`` at a hover set-point (x channel at rest).

    With ``x'' = 0`` this is ``theta = 0`` (for ``e_3 > -g``), ``u(0) = m (g + e_3)``, ``u'(0) = m e_4``.
    """
    from pvtol_sym.dynamics.numeric import flat_state_inverse, hover_reference

    xi = hover_reference(x_d, z_d)[:8] + embed_error(e_alt)
    return flat_state_inverse(p, xi) + 0.0  # + 0.0 turns arctan2's -0.0 into 0.0 (cleaner JSON)
