import math

import numpy as np
import pytest

from pvtol_sym.core.errors import InputError
from pvtol_sym.core.params import PAPER_GAINS, Params, channel_matrix, channel_poles, parse_gains


def test_defaults_are_the_papers_section_4() -> None:
    p = Params()
    assert (p.m, p.J, p.g) == (1.8, 0.79, 9.81)
    assert p.k_tra == p.k_alt == PAPER_GAINS == (1.0, 3.58776721, 3.29779822, 2.75601096)
    assert p.hover_thrust == pytest.approx(1.8 * 9.81, rel=1e-15)


@pytest.mark.parametrize("field,name", [("m", "mass"), ("J", "inertia"), ("g", "gravity")])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf, -math.inf, "abc"])
def test_non_positive_or_non_finite_parameters_are_rejected(field: str, name: str, value: object) -> None:
    with pytest.raises(InputError, match=name) as info:
        Params(**{field: value})  # type: ignore[arg-type]
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("gains", [(1, 2, 3), (1, 2, 3, 4, 5), ()])
def test_wrong_gain_count(gains: tuple[float, ...]) -> None:
    with pytest.raises(InputError, match="exactly 4 gains"):
        Params(k_tra=gains)  # type: ignore[arg-type]


def test_non_hurwitz_gains_report_the_poles() -> None:
    # s^4 + s^3 + s^2 + s + 1 has roots on both sides of the imaginary axis: not stabilising.
    with pytest.raises(InputError, match=r"gains-alt .* does not stabilise .* closed-loop poles") as info:
        Params(k_alt=(1.0, 1.0, 1.0, 1.0))
    poles = channel_poles((1.0, 1.0, 1.0, 1.0))
    assert np.max(poles.real) > 0
    assert f"{poles[-1].real:.6g}" in str(info.value)


def test_hurwitz_test_agrees_with_the_roots(rng: np.random.Generator) -> None:
    for _ in range(2000):
        k = tuple(rng.uniform(-1, 6, 4))
        stable = bool(np.all(np.linalg.eigvals(channel_matrix(k)).real < -1e-9))
        marginal = bool(np.any(np.abs(np.linalg.eigvals(channel_matrix(k)).real) < 1e-6))
        if marginal:
            continue
        try:
            Params(k_tra=k)  # type: ignore[arg-type]
            accepted = True
        except InputError:
            accepted = False
        assert accepted == stable, k


def test_parse_gains() -> None:
    assert parse_gains("1, 2.5,3,4") == (1.0, 2.5, 3.0, 4.0)
    with pytest.raises(InputError, match="comma-separated"):
        parse_gains("1;2;3;4")


def test_channel_matrix_is_the_companion_form() -> None:
    a = channel_matrix(PAPER_GAINS)
    assert np.allclose(np.poly(a), [1.0, *PAPER_GAINS[::-1]], rtol=0, atol=1e-12)
