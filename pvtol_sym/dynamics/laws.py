"""Control laws a replay can fly: the corrected law (``None``) or one of the paper's, exactly as printed.

The name is checked when the law is looked up, not when it is first called.
"""

from __future__ import annotations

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


def _state_eq24(p: Params, s: Array) -> Array:
    x, dx, z, dz, th, dth, u, du = s
    sn, cs = np.sin(th), np.cos(th)
    return np.array([x, z, dx, dz, u * sn / p.m, u * cs / p.m - p.g, -du * sn - u * dth * cs,
                     (du * cs - u * dth * sn) / p.m])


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
    e6 = np.zeros(8)

    def law(p: Params, s: Array, r: Array) -> Array:
        _, _, _, _, th, dth, u, du = s
        sn, cs = np.sin(th), np.cos(th)
        e6[5] = p.g
        if name == "eq87":
            xi = numeric.flat_state(p, s) + e6
        elif name == "eq87-flat":
            xi = numeric.flat_state(p, s)
        else:
            xi = _state_eq24(p, s)
        k = p.gain_matrix()
        mat = np.array([[-sn, cs], [p.J * cs / u, -p.J * sn / u]])
        fm = np.array([[-2 * dth * cs, u * dth * sn], [-2 * dth * sn, -u * dth * cs]])
        return np.asarray(mat @ (-p.m * k @ (xi - r[:8] - e6) - fm @ np.array([du, dth])), dtype=float)

    return law


def named_law(name: str) -> Law | None:
    """``None`` (the corrected law, flown by the simulators' default) or :func:`printed_law` of ``name``."""
    return None if name == "corrected" else printed_law(name)
