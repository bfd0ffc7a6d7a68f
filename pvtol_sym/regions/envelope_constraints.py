"""The actuator and attitude limits as conditions on the flat error, derived with SymPy.

For a constant reference (hover; a constant-velocity cruise gives the same error equations, since its
accelerations, jerks and snaps are zero too) the flat error ``e = xi - xi_d`` (eq 23 order:
``x, z, x', z', x'', z'', x''', z'''``) has ``x'' = e_4``, ``z'' + g = e_5 + g``, ``x''' = e_6``, ``z''' = e_7``
(0-based indices), and the closed loop makes the snap ``v = q_d'''' - K e = -K e``. Writing
``a = (x'', z'' + g)`` (the thrust acceleration), ``j = (x''', z''')`` and ``v = (x'''', z'''')``:

* ``u = m |a|`` and ``theta = atan2(-x'', z'' + g)`` (the flat map, eq 24 corrected);
* ``theta' = (a_x j_z - a_z j_x) / |a|^2`` and ``tau = J theta''`` with
  ``theta'' = (a_x v_z - a_z v_x) / |a|^2 - 2 (a_x j_z - a_z j_x)(a . j) / |a|^4``;
* ``u' = m (a . j) / |a|`` and ``u'' = m (|j|^2 + a . v) / |a| - m (a . j)^2 / |a|^3``.

:func:`derive` obtains these by differentiating ``theta`` and ``u`` along the closed loop (Lie derivatives
of the symbolic flat map, no hand algebra) and checks each against the closed forms above by cancellation
to zero. Classification (:data:`CLASSES`):

``linear``
    the thrust floor, through ``u >= m (z'' + g)``: ``z'' + g >= u_min / m`` implies ``u >= u_min`` (sufficient;
    exact when ``x'' = 0``); the tilt, exactly: ``|theta| <= theta_max`` iff ``|x''| <= tan(theta_max) (z'' + g)``
    (two half-spaces, which also force ``z'' + g >= 0``).
``convex``
    the thrust ceiling, exactly: ``u <= u_max`` iff ``x''^2 + (z'' + g)^2 <= (u_max / m)^2`` (a disc in
    ``(x'', z'')``, a cylinder in ``e``).
``non-convex``
    the torque ``|tau| <= tau_max`` (a degree-4 polynomial inequality after clearing ``|a|^4``) and the rate
    ``|theta'| <= omega_max`` (degree 2 after clearing ``|a|^2``).

The certificates (:mod:`pvtol_sym.regions.envelope_certificate`) bound the non-convex ones with
``|theta'| <= |j| / |a|`` and ``|theta''| <= |v| / |a| + |j|^2 / |a|^2`` (Cauchy-Schwarz on the cross and dot
products above, and ``2 |a x j| |a . j| <= |a|^2 |j|^2``), with ``|a| >= z'' + g``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sp

__all__ = ["CLASSES", "EnvelopeExpressions", "derive"]

#: Which limit is which kind of condition on ``e`` (see the module docstring).
CLASSES: dict[str, str] = {
    "thrust_min": "linear (sufficient: z'' + g >= u_min/m)",
    "tilt_max": "linear (exact: |x''| <= tan(theta_max) (z'' + g))",
    "thrust_max": "convex (exact: x''^2 + (z'' + g)^2 <= (u_max/m)^2)",
    "torque_max": "non-convex (degree-4 polynomial inequality in e)",
    "rate_max": "non-convex (degree-2 polynomial inequality in e)",
}


@dataclass(frozen=True)
class EnvelopeExpressions:
    """Symbolic physical quantities as functions of the flat error (constant reference).

    Attributes
    ----------
    e : tuple of 8 symbols
        The flat error in eq (23) order.
    m, g, J : symbols
    k_tra, k_alt : tuple of 4 symbols each
        The gains; ``v_x = -k_tra . (e_0, e_2, e_4, e_6)``, ``v_z = -k_alt . (e_1, e_3, e_5, e_7)``.
    u, theta, theta_dot, tau, u_dot, u_ddot : sympy expressions
        Derived by Lie derivatives along the closed loop.
    checks : dict of str to bool
        Each derived expression minus its closed form cancels to zero.
    """

    e: tuple[sp.Symbol, ...]
    m: sp.Symbol
    g: sp.Symbol
    J: sp.Symbol
    k_tra: tuple[sp.Symbol, ...]
    k_alt: tuple[sp.Symbol, ...]
    u: sp.Expr
    theta: sp.Expr
    theta_dot: sp.Expr
    tau: sp.Expr
    u_dot: sp.Expr
    u_ddot: sp.Expr
    checks: dict[str, bool]


def _lie(expr: sp.Expr, e: tuple[sp.Symbol, ...], field: list[sp.Expr]) -> sp.Expr:
    return sp.Add(*[sp.diff(expr, ei) * fi for ei, fi in zip(e, field, strict=True)])


@functools.lru_cache(maxsize=1)
def derive() -> EnvelopeExpressions:
    """Derive ``u, theta, theta', tau, u', u''`` on the flat error and check them against the closed forms.

    Returns
    -------
    EnvelopeExpressions

    Examples
    --------
    >>> ex = derive()
    >>> all(ex.checks.values())
    True
    """
    e = sp.symbols("e0:8", real=True)
    m, g, jj = sp.symbols("m g J", positive=True)
    kt = sp.symbols("kt1:5", real=True)
    ka = sp.symbols("ka1:5", real=True)
    vx = -sum(k * ei for k, ei in zip(kt, e[0::2], strict=True))
    vz = -sum(k * ei for k, ei in zip(ka, e[1::2], strict=True))
    # e' = A_cl e for a constant reference: each entry's derivative is two slots on, the last two are v.
    field = [e[2], e[3], e[4], e[5], e[6], e[7], vx, vz]
    ax, az, jx, jz = e[4], e[5] + g, e[6], e[7]
    u = m * sp.sqrt(ax**2 + az**2)
    theta = sp.atan2(-ax, az)
    theta_dot = sp.cancel(_lie(theta, e, field))
    theta_ddot = sp.cancel(_lie(theta_dot, e, field))
    tau = jj * theta_ddot
    u_dot = _lie(u, e, field)
    u_ddot = _lie(u_dot, e, field)
    n2 = ax**2 + az**2
    cross = ax * jz - az * jx
    dot = ax * jx + az * jz
    closed = {
        "theta_dot": (theta_dot, cross / n2),
        "tau": (tau, jj * ((ax * vz - az * vx) / n2 - 2 * cross * dot / n2**2)),
        "u_dot": (u_dot, m * dot / sp.sqrt(n2)),
        "u_ddot": (u_ddot, m * (jx**2 + jz**2 + ax * vx + az * vz) / sp.sqrt(n2) - m * dot**2 / sp.sqrt(n2) ** 3),
    }
    checks = {name: sp.cancel(sp.expand(a - b)) == 0 for name, (a, b) in closed.items()}
    return EnvelopeExpressions(
        e=tuple(e), m=m, g=g, J=jj, k_tra=tuple(kt), k_alt=tuple(ka), u=u, theta=theta,
        theta_dot=theta_dot, tau=tau, u_dot=u_dot, u_ddot=u_ddot, checks=checks,
    )
