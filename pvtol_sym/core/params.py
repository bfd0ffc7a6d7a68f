"""Vehicle parameters and feedback gains, validated once at the boundary.

Every command takes a :class:`Params`; nothing downstream re-checks positivity or the gain count.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from pvtol_sym.core.errors import InputError

__all__ = [
    "PAPER_GAINS",
    "Params",
    "channel_matrix",
    "channel_poles",
    "format_poles",
    "parse_gains",
]

#: Eq (88): K = [I2, 3.58776721 I2, 3.29779822 I2, 2.75601096 I2], i.e. the same four gains on both
#: channels, acting on the errors of [q, q', q'', q'''].
PAPER_GAINS: tuple[float, float, float, float] = (1.0, 3.58776721, 3.29779822, 2.75601096)


def channel_matrix(gains: Sequence[float]) -> npt.NDArray[np.float64]:
    """Closed-loop matrix ``A_cl = A_ch - B_ch K_ch`` of one quadruple integrator channel.

    Parameters
    ----------
    gains : sequence of 4 floats
        ``[k1, k2, k3, k4]`` acting on the errors of ``[q, q', q'', q''']``, so that
        ``q'''' = -(k1 e + k2 e' + k3 e'' + k4 e''')``.
    """
    a = np.diag(np.ones(3), 1)
    a[3, :] = -np.asarray(gains, dtype=float)
    return a


def channel_poles(gains: Sequence[float]) -> npt.NDArray[np.complex128]:
    """Roots of ``s^4 + k4 s^3 + k3 s^2 + k2 s + k1``, sorted by real part then imaginary part."""
    k1, k2, k3, k4 = (float(k) for k in gains)
    roots = np.roots([1.0, k4, k3, k2, k1]).astype(np.complex128)
    return np.array(sorted(roots, key=lambda r: (r.real, r.imag)))


def _hurwitz(gains: Sequence[float]) -> bool:
    # Routh-Hurwitz for a monic quartic: exact on the coefficients, unlike a root-finder near the axis.
    k1, k2, k3, k4 = (float(k) for k in gains)
    return k1 > 0 and k2 > 0 and k3 > 0 and k4 > 0 and k4 * k3 > k2 and k2 * (k4 * k3 - k2) > k4 * k4 * k1


def format_poles(poles: npt.NDArray[np.complex128]) -> str:
    parts = []
    for p in poles:
        if abs(p.imag) < 1e-12:
            parts.append(f"{p.real:.6g}")
        else:
            parts.append(f"{p.real:.6g}{p.imag:+.6g}j")
    return ", ".join(parts)


def _check_positive(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0.0:
        raise InputError(f"{name} must be positive and finite, got {value!r}")
    return v


def _check_gains(name: str, gains: Sequence[float]) -> tuple[float, float, float, float]:
    values = tuple(gains)
    if len(values) != 4:
        raise InputError(f"{name} needs exactly 4 gains (on the errors of q, q', q'', q'''), got {len(values)}")
    out = []
    for v in values:
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise InputError(f"{name}: gain {v!r} is not a number") from None
        if not math.isfinite(f):
            raise InputError(f"{name}: gain {v!r} is not finite")
        out.append(f)
    if not _hurwitz(out):
        raise InputError(
            f"{name} = {','.join(f'{g:g}' for g in out)} does not stabilise the channel: "
            f"closed-loop poles {format_poles(channel_poles(out))}"
        )
    return (out[0], out[1], out[2], out[3])


def parse_gains(text: str, name: str = "gains") -> tuple[float, ...]:
    """Parse ``"a,b,c,d"`` into floats (the count and stability are checked by :class:`Params`)."""
    parts = [p.strip() for p in text.split(",")]
    try:
        return tuple(float(p) for p in parts)
    except ValueError:
        raise InputError(f"{name}: expected comma-separated numbers like 1,3.5,3.3,2.7, got {text!r}") from None


@dataclass(frozen=True)
class Params:
    """PVTOL parameters (Section 4 of the paper by default) and the two channel gains.

    Parameters
    ----------
    m : float
        Mass [kg].
    J : float
        Moment of inertia [kg m^2].
    g : float
        Gravity [m/s^2].
    k_tra, k_alt : 4 floats each
        Gains on the errors of ``[x, x', x'', x''']`` and ``[z, z', z'', z''']`` (eq 38 read per channel:
        ``k_tra = K_1``, ``k_alt = K_2`` of eq 41).

    Raises
    ------
    InputError
        If a parameter is not positive and finite, a channel does not have four gains, or the gains do not
        make that channel Hurwitz (the message lists the closed-loop poles).

    Examples
    --------
    >>> p = Params(m=1.2, J=0.05)  # the paper's gains (88) on both channels
    >>> round(p.hover_thrust, 3)
    11.772
    >>> Params(k_alt=(1, 1, 1, 1))
    Traceback (most recent call last):
    ...
    pvtol_sym.core.errors.InputError: gains-alt = 1,1,1,1 does not stabilise the channel: closed-loop poles ...
    """

    m: float = 1.8
    J: float = 0.79
    g: float = 9.81
    k_tra: tuple[float, float, float, float] = field(default=PAPER_GAINS)
    k_alt: tuple[float, float, float, float] = field(default=PAPER_GAINS)

    def __post_init__(self) -> None:
        object.__setattr__(self, "m", _check_positive("mass", self.m))
        object.__setattr__(self, "J", _check_positive("inertia", self.J))
        object.__setattr__(self, "g", _check_positive("gravity", self.g))
        object.__setattr__(self, "k_tra", _check_gains("gains-tra", self.k_tra))
        object.__setattr__(self, "k_alt", _check_gains("gains-alt", self.k_alt))

    @property
    def hover_thrust(self) -> float:
        """Thrust ``m g`` that holds the vehicle level at rest."""
        return self.m * self.g

    def poles(self) -> dict[str, npt.NDArray[np.complex128]]:
        """Closed-loop poles of the translation and altitude channels."""
        return {"tra": channel_poles(self.k_tra), "alt": channel_poles(self.k_alt)}

    def gain_matrix(self) -> npt.NDArray[np.float64]:
        """``K`` of eq (38): 2 x 8, rows for x and z, columns in the order of the flat state (23)."""
        k = np.zeros((2, 8))
        k[0, 0::2], k[1, 1::2] = self.k_tra, self.k_alt
        return k

    def as_dict(self) -> dict[str, object]:
        return {"m": self.m, "J": self.J, "g": self.g, "k_tra": list(self.k_tra), "k_alt": list(self.k_alt)}


#: The paper's Section 4 set-point, used to embed counterexamples into full initial states and references.
PAPER_SET_POINT = (-1.0, 1.5)
