"""Exact binomial confidence bounds for failure probabilities (Clopper-Pearson).

For ``k`` failures in ``n`` independent runs the two-sided ``1 - alpha`` interval is
``[B(alpha/2; k, n - k + 1), B(1 - alpha/2; k + 1, n - k)]`` with ``B(q; a, b)`` the quantile of the Beta
distribution (lower bound 0 when ``k = 0``, upper 1 when ``k = n``). It is *exact* in the sense that its
coverage is at least ``1 - alpha`` for every true probability (conservative), unlike the normal
approximation, which fails for rare events, the case that matters here.
"""

from __future__ import annotations

from dataclasses import dataclass

from scipy.stats import beta

from pvtol_sym.core.errors import InputError

__all__ = ["Proportion", "clopper_pearson"]


def clopper_pearson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Two-sided exact interval for a binomial proportion.

    Parameters
    ----------
    k, n : int
        Failures and runs, ``0 <= k <= n``, ``n >= 1``.
    confidence : float
        ``1 - alpha``, in (0, 1).

    Returns
    -------
    (lower, upper) : floats in [0, 1]

    Examples
    --------
    >>> lo, hi = clopper_pearson(0, 3000)
    >>> lo, round(hi, 6)
    (0.0, 0.001229)
    """
    if isinstance(k, bool) or isinstance(n, bool) or int(k) != k or int(n) != n or n < 1 or not 0 <= k <= n:
        raise InputError(f"need whole numbers 0 <= k <= n with n >= 1, got k = {k!r}, n = {n!r}")
    if not 0 < confidence < 1:
        raise InputError(f"confidence must lie in (0, 1), got {confidence!r}")
    alpha = 1.0 - confidence
    k, n = int(k), int(n)
    lo = 0.0 if k == 0 else float(beta.ppf(alpha / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1 - alpha / 2, k + 1, n - k))
    return lo, hi


@dataclass(frozen=True)
class Proportion:
    """``k`` of ``n`` with its Clopper-Pearson interval."""

    k: int
    n: int
    confidence: float = 0.95

    @property
    def estimate(self) -> float:
        return self.k / self.n if self.n else float("nan")

    @property
    def bounds(self) -> tuple[float, float]:
        return clopper_pearson(self.k, self.n, self.confidence) if self.n else (0.0, 1.0)

    def as_json(self) -> dict[str, object]:
        lo, hi = self.bounds
        return {"failures": self.k, "runs": self.n, "p": self.estimate if self.n else None, "lower": lo,
                "upper": hi, "confidence": self.confidence}
