"""Control laws a replay can fly: the corrected law (``None``) or one of the paper's, exactly as printed.

The name is checked when the law is looked up, not when it is first called.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from pvtol_sym.core.errors import InputError
from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import numeric

Array = npt.NDArray[np.float64]

__all__ = [
    "LAW_NAMES",
    "PRINTED_LAWS",
    "Law",
    "named_law",
    "printed_law",
]

Law = Callable[[Params, Array, Array], Array]

#: The printed laws a replay can fly, with what each one feeds eq (87).
PRINTED_LAWS: dict[str, str] = {
    "eq87": "eq (87) with xi computed correctly in the reading where its gravity term is right (xi_6 = z'' + g); "
    "the only remaining difference is its printed E^-1",
    "eq87-flat": "eq (87) with xi as eq (23) defines it (xi_6 = z'')",
    "eq24+eq87": "eq (87) fed with the state of eq (24) as printed",
}
#: Every name :func:`named_law` accepts: the corrected law, then the printed ones.
LAW_NAMES: tuple[str, ...] = ("corrected", *PRINTED_LAWS)


def _state_eq24(p: Params, x: float, dx: float, z: float, dz: float, sn: float, cs: float, dth: float, u: float,
                du: float) -> list[float]:
    """The state of eq (24) as printed (x'' with the wrong sign, x''' without its 1/m)."""
    return [x, z, dx, dz, u * sn / p.m, u * cs / p.m - p.g, -du * sn - u * dth * cs, (du * cs - u * dth * sn) / p.m]


def printed_law(name: str) -> Law:
    """A control law exactly as the paper prints it, to fly the paper's own equations.

    Parameters
    ----------
    name : str
        One of :data:`PRINTED_LAWS` (``"eq87"``, ``"eq87-flat"``, ``"eq24+eq87"``).

    Returns
    -------
    callable
        ``law(p, s, r) -> [u'', tau]`` for the extended state ``s`` and the reference ``r``.

    Raises
    ------
    InputError
        For an unknown name, at lookup (not at the first call).
    """
    if name not in PRINTED_LAWS:
        raise InputError(f"unknown control law {name!r} (known: {', '.join(LAW_NAMES)})")
    xi_of = _state_eq24 if name == "eq24+eq87" else numeric.flat_entries
    offset = 1.0 if name == "eq87" else 0.0  # xi_6 read as z'' + g

    def law(p: Params, s: Array, r: Array) -> Array:
        # Python floats, not numpy scalars: a replay calls this ~10^4 times, and float arithmetic is ~10x cheaper.
        x, dx, z, dz, th, dth, u, du = np.asarray(s, dtype=float).tolist()
        rr = np.asarray(r, dtype=float).tolist()
        sn, cs = math.sin(th), math.cos(th)
        xi = xi_of(p, x, dx, z, dz, sn, cs, dth, u, du)
        xi[5] += offset * p.g
        err = [xi[i] - rr[i] for i in range(8)]
        err[5] -= p.g  # the "- g e6" of (87)
        # (87) as printed: [u'', tau] = [[-sin, cos], [J cos/u, -J sin/u]] (-m K (xi - xi_d - g e6) - F [u', th']),
        # F = [[-2 th' cos, u th' sin], [-2 th' sin, -u th' cos]], K of eq (38) (x gains on xi_1, xi_3, ...).
        kt, ka = p.k_tra, p.k_alt
        v1 = -p.m * (kt[0] * err[0] + kt[1] * err[2] + kt[2] * err[4] + kt[3] * err[6])
        v2 = -p.m * (ka[0] * err[1] + ka[1] * err[3] + ka[2] * err[5] + ka[3] * err[7])
        a1 = v1 - (-2 * dth * cs * du + u * dth * sn * dth)
        a2 = v2 - (-2 * dth * sn * du - u * dth * cs * dth)
        inv_u = 1.0 / u if u != 0.0 else math.copysign(math.inf, u)  # u = 0: inf/nan, as numpy would give
        return np.array([-sn * a1 + cs * a2, p.J * cs * inv_u * a1 - p.J * sn * inv_u * a2])

    return law


def named_law(name: str) -> Law | None:
    """``None`` (the corrected law, flown by the simulators' default) or :func:`printed_law` of ``name``."""
    return None if name == "corrected" else printed_law(name)
