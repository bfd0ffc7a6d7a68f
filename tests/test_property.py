"""Property test over vehicles and gains (issue 9, item 7): any valid input gets an answer, and the answers agree.

Random masses, inertias, gravities and Hurwitz gain sets (poles spread over [-20, -0.01], real or in complex
pairs) go through ``simulate``, ``codegen``, ``region`` (the command, in-process) and the Theorem 3 claim.
Each command must end within a stated CPU time (:data:`DEFAULT_COMMAND_S`, :data:`PER_COMMAND_S`: a hang
guard, not a speed target) with exit 0 or 2, or 3 with a named solver bound, and never a traceback. Then:

* the exact limit matches a brute-force ``expm`` grid (plus a bounded local refinement) to 1e-6 relative;
* no certified ball (every certificate checked exactly) exceeds the exact limit's upper bracket.

``PVTOL_PROPERTY_EXAMPLES`` sets the number of examples (default 5 in CI, about a minute; the benchmark mode
of docs/performance.md uses 200). ``PVTOL_PROPERTY_REGION=1`` also runs the full ``region`` command (SOS
programmes included) on each example; by default only its quadratic certificates are built, which keeps CI
short.
"""

from __future__ import annotations

import os
import time
import traceback

import numpy as np
import pytest
import scipy.linalg as sla

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from pvtol_sym.cli.main import main  # noqa: E402
from pvtol_sym.core.errors import InputError, SolverError  # noqa: E402
from pvtol_sym.core.params import Params  # noqa: E402
from pvtol_sym.regions import linear  # noqa: E402

EXAMPLES = int(os.environ.get("PVTOL_PROPERTY_EXAMPLES", "5"))
FULL_REGION = os.environ.get("PVTOL_PROPERTY_REGION", "") == "1"
#: Hang guard per command: CPU seconds of this process (all threads), so that a loaded machine does not fail
#: it; the full ``region`` (SOS programmes, long mode only) gets more.
PER_COMMAND_S = {"region": 600.0}
DEFAULT_COMMAND_S = 120.0
#: Agreement of the exact limit with the brute-force grid (relative).
TOL_LIMIT = 1e-6


def _log_uniform(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(np.log(lo), np.log(hi)).map(lambda v: float(np.exp(v)))


@st.composite
def _poles(draw: st.DrawFn) -> list[complex]:
    """Four poles with real parts in [-20, -0.01]: real ones, or complex pairs with |imag| up to 5."""
    out: list[complex] = []
    while len(out) < 4:
        re = -draw(_log_uniform(0.01, 20.0))
        if len(out) <= 2 and draw(st.booleans()):
            im = draw(st.floats(0.05, 5.0))
            out += [complex(re, im), complex(re, -im)]
        else:
            out.append(complex(re, 0.0))
    return out


def _gains(poles: list[complex]) -> tuple[float, float, float, float]:
    co = np.real(np.poly(poles))
    return (float(co[4]), float(co[3]), float(co[2]), float(co[1]))


@st.composite
def vehicles(draw: st.DrawFn) -> Params:
    return Params(
        m=draw(_log_uniform(0.05, 50.0)),
        J=draw(_log_uniform(1e-4, 10.0)),
        g=draw(_log_uniform(0.5, 30.0)),
        k_tra=_gains(draw(_poles())),
        k_alt=_gains(draw(_poles())),
    )


def _vehicle_args(p: Params) -> list[str]:
    return ["--mass", repr(p.m), "--inertia", repr(p.J), "--gravity", repr(p.g),
            "--gains-tra", ",".join(map(repr, p.k_tra)), "--gains-alt", ",".join(map(repr, p.k_alt))]


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    t0 = time.process_time()
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own exit (status 2)
        code = int(exc.code or 0)
    except BaseException:  # a traceback is exactly what this test forbids
        pytest.fail(f"{argv[0]} raised:\n{traceback.format_exc()}")
    elapsed = time.process_time() - t0
    out, err = capsys.readouterr()
    bound = PER_COMMAND_S.get(argv[0], DEFAULT_COMMAND_S)
    assert elapsed < bound, f"{argv[0]} took {elapsed:.0f} s of CPU (bound {bound:.0f} s)"
    assert code in (0, 2, 3), (argv, code, err)
    if code:
        lines = [ln for ln in err.splitlines() if ln.startswith("pvtol-sym:")]
        assert lines, err
        if code == 3:  # a solver failure must name what failed or the bound hit
            assert "solver error" in err and ("limit" in err or "solver" in err), err
    return code, out, err


def _brute_peak(a: np.ndarray, c: np.ndarray, horizon: float) -> float:
    """max_t ||exp(A^T t) c||: a plain ``expm`` step recurrence on a grid of 1/20 of the fastest time constant
    (independent of the package's base-128 exponentials), refined by golden-section search around the best
    grid point with a direct ``expm`` at each trial time."""
    fastest = float(np.max(np.abs(np.linalg.eigvals(a))))
    n = int(np.ceil(horizon / (0.05 / fastest))) + 1
    dt = horizon / n
    step = sla.expm(a.T * dt)
    w = np.array(c, dtype=float)
    vals = np.empty(n + 1)
    for i in range(n + 1):
        vals[i] = w @ w
        w = step @ w
    i = int(np.argmax(vals))
    lo, hi = max(i - 1, 0) * dt, min(i + 1, n) * dt

    def f(t: float) -> float:
        return float(np.linalg.norm(sla.expm(a.T * t) @ c))

    gr = (np.sqrt(5) - 1) / 2
    for _ in range(60):
        x1, x2 = hi - gr * (hi - lo), lo + gr * (hi - lo)
        if f(x1) >= f(x2):
            hi = x2
        else:
            lo = x1
    return max(float(np.sqrt(vals[i])), f(0.5 * (lo + hi)))


@settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(p=vehicles())
def test_any_vehicle_any_gains(
    p: Params, capsys: pytest.CaptureFixture[str], tmp_path_factory: pytest.TempPathFactory
) -> None:
    args = _vehicle_args(p)
    # simulate: the paper's scenario (5 s), or a clear refusal.
    _run(["simulate", "--t-final", "5", "--json", *args], capsys)
    # codegen into a fresh folder.
    out = tmp_path_factory.mktemp("c")
    code, _, _ = _run(["codegen", "--out", str(out / "c"), *args], capsys)
    assert code != 0 or (out / "c" / "pvtol_controller.c").is_file()
    # region: the full command in the long mode; otherwise the exact limit and the quadratic certificates.
    if FULL_REGION:
        _run(["region", "--samples", "500", *args], capsys)

    # The exact limit against brute force, and every certified ball inside it.
    c, _ = linear.thrust_constraint(p)
    a = linear.closed_loop(p)
    try:
        lim = linear.exact_limit(p)
    except (SolverError, InputError) as exc:  # a named bound (grid size, tail bound)
        assert "limit" in str(exc) or "tail bound" in str(exc)
        return
    brute = _brute_peak(a, c, lim.peak.horizon)
    assert abs(brute - lim.peak.gain) <= TOL_LIMIT * lim.peak.gain
    assert brute <= lim.peak.upper * (1 + 1e-12)
    from pvtol_sym.regions.analysis import analyse

    try:
        rep = analyse(p, sos_degrees=(), sos_volume_degrees=(), volume_samples=0)
    except (SolverError, InputError) as exc:
        assert str(exc)
        return
    for r in rep.results:
        if r.verified:
            assert r.ball_radius <= lim.radius_upper * (1 + 1e-12), (r.name, r.ball_radius, lim.radius)

    # Theorem 3's claim for this vehicle (the function `verify --claim thm3` reports, called directly: the
    # command computes every claim): a status, never an exception, and a refutation carries its start.
    from pvtol_sym.symbolic.paper import printed_equations
    from pvtol_sym.verify.region_claims import region_claims

    # Every example, also where the radius g sits on the exact limit (the exact no-overshoot proof of
    # pvtol_sym.verify.no_overshoot decides it in about a second).
    eqs = {e.id: e for e in printed_equations()}
    thm3 = next(cl for cl in region_claims(p, eqs["eq76"], eqs["eq82"]) if cl.id == "thm3")
    assert thm3.status in ("confirmed", "refuted", "unverified")
    if thm3.status == "refuted":
        assert thm3.counterexample and len(thm3.counterexample["initial_state"]) == 8
