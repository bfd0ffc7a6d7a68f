"""The extended PVTOL and its controller as CasADi SX functions.

Written directly in CasADi (not translated from the SymPy derivation) so that the two can be checked against
each other. Parameters are a function input, not constants, so one generated C library serves any vehicle:
``p = [m, J, g, k_tra(4), k_alt(4)]``.
"""

from __future__ import annotations

from functools import cache

import casadi as ca
import numpy as np
import numpy.typing as npt

from pvtol_sym.core.params import Params

__all__ = [
    "N_PARAMS",
    "controller_function",
    "dynamics_function",
    "flat_state_function",
    "flat_state_inverse_function",
    "linear_input_function",
    "param_vector",
]

N_PARAMS = 11


def param_vector(p: Params) -> npt.NDArray[np.float64]:
    """Pack :class:`Params` in the order the CasADi functions expect."""
    return np.array([p.m, p.J, p.g, *p.k_tra, *p.k_alt], dtype=float)


def _flat(s: ca.SX, m: ca.SX, g: ca.SX) -> ca.SX:
    th, dth, u, du = s[4], s[5], s[6], s[7]
    sn, cs = ca.sin(th), ca.cos(th)
    return ca.vertcat(
        s[0],
        s[2],
        s[1],
        s[3],
        -u * sn / m,
        u * cs / m - g,
        (-du * sn - u * dth * cs) / m,
        (du * cs - u * dth * sn) / m,
    )


@cache
def dynamics_function() -> ca.Function:
    """``dstate = f(state[8], input[2], p[11])``: eqs (4)-(6) with u, u' as states and u'' as input."""
    s = ca.SX.sym("state", 8)
    w = ca.SX.sym("input", 2)
    p = ca.SX.sym("p", N_PARAMS)
    m, J, g = p[0], p[1], p[2]
    th, u = s[4], s[6]
    ds = ca.vertcat(s[1], -u * ca.sin(th) / m, s[3], u * ca.cos(th) / m - g, s[5], w[1] / J, s[7], w[0])
    return ca.Function("pvtol_dynamics", [s, w, p], [ds], ["state", "input", "p"], ["dstate"])


@cache
def flat_state_function() -> ca.Function:
    """``xi = T(state, p)``, eq (24) corrected, in the order of eq (23)."""
    s = ca.SX.sym("state", 8)
    p = ca.SX.sym("p", N_PARAMS)
    return ca.Function("pvtol_flat_state", [s, p], [_flat(s, p[0], p[2])], ["state", "p"], ["xi"])


@cache
def flat_state_inverse_function() -> ca.Function:
    """``state = T^-1(xi, p)`` on the branch u > 0, theta in (-pi, pi]."""
    xi = ca.SX.sym("xi", 8)
    p = ca.SX.sym("p", N_PARAMS)
    m, g = p[0], p[2]
    ax, bz, jx, jz = xi[4], xi[5] + g, xi[6], xi[7]
    u = m * ca.sqrt(ax**2 + bz**2)
    th = ca.atan2(-ax, bz)
    sn, cs = ca.sin(th), ca.cos(th)
    du = m * (-sn * jx + cs * jz)
    dth = m * (-cs * jx - sn * jz) / u
    out = ca.vertcat(xi[0], xi[2], xi[1], xi[3], th, dth, u, du)
    return ca.Function("pvtol_flat_state_inverse", [xi, p], [out], ["xi", "p"], ["state"])


def _linear_input(s: ca.SX, r: ca.SX, p: ca.SX) -> ca.SX:
    e = _flat(s, p[0], p[2]) - r[0:8]
    kt, ka = p[3:7], p[7:11]
    vx = r[8] - (kt[0] * e[0] + kt[1] * e[2] + kt[2] * e[4] + kt[3] * e[6])
    vz = r[9] - (ka[0] * e[1] + ka[1] * e[3] + ka[2] * e[5] + ka[3] * e[7])
    return ca.vertcat(vx, vz)


@cache
def linear_input_function() -> ca.Function:
    """``u_l = q_d'''' - K (xi - xi_d)`` per channel (eq 60 with the fourth-derivative feed-forward)."""
    s = ca.SX.sym("state", 8)
    r = ca.SX.sym("ref", 10)
    p = ca.SX.sym("p", N_PARAMS)
    return ca.Function("pvtol_linear_input", [s, r, p], [_linear_input(s, r, p)], ["state", "ref", "p"], ["u_l"])


@cache
def controller_function() -> ca.Function:
    """``[u'', tau] = E^-1 (m u_l - F)``: eq (87) in its corrected form, with feed-forward."""
    s = ca.SX.sym("state", 8)
    r = ca.SX.sym("ref", 10)
    p = ca.SX.sym("p", N_PARAMS)
    m, J = p[0], p[1]
    th, dth, u, du = s[4], s[5], s[6], s[7]
    sn, cs = ca.sin(th), ca.cos(th)
    v = _linear_input(s, r, p)
    f1 = -2 * du * dth * cs + u * dth**2 * sn
    f2 = -2 * du * dth * sn - u * dth**2 * cs
    a1 = m * v[0] - f1
    a2 = m * v[1] - f2
    out = ca.vertcat(-sn * a1 + cs * a2, J * (-cs * a1 - sn * a2) / u)
    return ca.Function("pvtol_controller", [s, r, p], [out], ["state", "ref", "p"], ["out"])
