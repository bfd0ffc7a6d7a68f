"""Monte Carlo studies on dask: same results whatever the workers, resumable, surviving a killed worker;
exact bounds; the certified mass interval; bad options.

One 2-worker LocalCluster is shared by the module (starting one costs seconds); the study is small (runs of
10 s, chunks of 30 runs) but wide enough (mass error 50 %, rates down to 1 Hz) to have failures of both kinds.
"""

from __future__ import annotations

import json
import os
import signal
import time
from collections.abc import Iterator
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from pvtol_sym.core.errors import InputError
from pvtol_sym.core.limits import ActuatorLimits
from pvtol_sym.core.params import Params
from pvtol_sym.studies.montecarlo import InitialStates, StudySpec, draw_chunk
from pvtol_sym.studies.runner import chunk_path, run_study
from pvtol_sym.studies.stats import clopper_pearson
from pvtol_sym.studies.summary import summarize_study
from tests.conftest import ROOT, run_cli

P = Params()


def _spec(**kw: object) -> StudySpec:
    base: dict[str, object] = dict(
        params=P, runs=180, chunk_size=30, seed=11, mass_error=0.5, control_rates=(1.0, 5.0, 20.0),
        limits=ActuatorLimits(torque_max=1.0), initial=InitialStates.box((0.5, 0.2, 0.5, 0.2, 0.1, 0.1)),
        t_final=10.0,
    )
    base.update(kw)
    return StudySpec(**base)  # type: ignore[arg-type]


def _chunks(spec: StudySpec, out: Path) -> list[bytes]:
    return [chunk_path(out, c).read_bytes() for c in range(spec.n_chunks)]


@pytest.fixture(scope="module")
def cluster() -> Iterator[object]:
    from distributed import LocalCluster

    os.environ.setdefault("PYTHONPATH", str(ROOT))
    # A random dashboard port: the suite runs on several processes, and another test's cluster may hold 8787.
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=50) as c:
        yield c


@pytest.fixture(scope="module")
def serial_study(tmp_path_factory: pytest.TempPathFactory) -> tuple[StudySpec, Path]:
    spec = _spec()
    out = tmp_path_factory.mktemp("serial") / "study"
    run_study(spec, out, serial=True, progress=False)
    return spec, out


def test_two_workers_equal_a_serial_loop(cluster: object, serial_study: tuple[StudySpec, Path], tmp_path: Path) -> None:
    spec, ref = serial_study
    run = run_study(spec, tmp_path / "s", scheduler=cluster.scheduler_address, progress=False)  # type: ignore[attr-defined]
    assert run.workers == 2 and run.computed == spec.n_chunks
    assert _chunks(spec, tmp_path / "s") == _chunks(spec, ref)  # byte for byte
    s = summarize_study(spec, ref)
    assert s.failures["singularity"].k > 0 and s.failures["limit"].k > 0  # the study exercises both
    assert s.runs == spec.runs


def _columns_equal(a: Path, b: Path) -> None:
    import pyarrow.parquet as pq

    ta, tb = pq.read_table(a), pq.read_table(b)
    assert ta.column_names == tb.column_names
    for name in ta.column_names:
        np.testing.assert_array_equal(ta.column(name).to_numpy(), tb.column(name).to_numpy())


def test_one_worker_cli_equals_serial(serial_study: tuple[StudySpec, Path], tmp_path: Path) -> None:
    """The first two chunks through the command line on a 1-worker cluster: the same runs as the serial study
    (a chunk depends on the seed and its index only; the file metadata differ, as the run count does)."""
    spec, ref = serial_study
    out = tmp_path / "one"
    r = run_cli("montecarlo", "--runs", "60", "--chunk-size", "30", "--seed", "11", "--mass-error", "0.5",
                "--control-rate", "1,5,20", "--torque-max", "1", "--box", "0.5,0.2,0.5,0.2,0.1,0.1",
                "--t-final", "10", "--workers", "1", "--out", str(out), "--json", "--certify")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    # +-50 % is beyond the certified reach (R = 0.317): the exact part says so instead of guessing.
    assert data["certified"]["verified"] is False and data["certified"]["ball_radius"] == 0.0
    for key in ("runs", "failures", "bounds", "chunks", "workers", "out"):
        assert key in data
    assert data["workers"] == 1 and data["runs"] == 60 and data["chunks"] == 2
    assert set(data["failures"]) >= {"singularity", "limit"}
    for c in range(2):
        _columns_equal(chunk_path(out, c), chunk_path(ref, c))
    assert (out / "failure_vs_mass_error.png").stat().st_size > 0
    sub = StudySpec(**{**spec.__dict__, "runs": 60})
    s = summarize_study(sub, out)
    assert data["failures"]["singularity"] == s.failures["singularity"].k
    lo, hi = data["bounds"]["singularity"]
    assert lo <= data["probabilities"]["singularity"] <= hi


def test_killed_worker_is_survived(cluster: object, serial_study: tuple[StudySpec, Path], tmp_path: Path) -> None:
    from distributed import Client

    spec, ref = serial_study
    with Client(cluster.scheduler_address) as client:  # type: ignore[attr-defined]
        pids = sorted(client.run(os.getpid).values())
    killed: list[int] = []

    def kill_one(c: int) -> None:
        if not killed:  # after the first chunk: the other worker is in the middle of one
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

    out = tmp_path / "k"
    run = run_study(spec, out, scheduler=cluster.scheduler_address, progress=False, on_written=kill_one)  # type: ignore[attr-defined]
    assert killed and run.computed == spec.n_chunks
    assert _chunks(spec, out) == _chunks(spec, ref)
    # The nanny restarts the killed worker: the shared cluster is whole again for the other tests.
    with Client(cluster.scheduler_address) as client:  # type: ignore[attr-defined]
        client.wait_for_workers(2, timeout=60)
        assert pids[0] not in client.run(os.getpid).values()


def test_resumed_study_equals_an_uninterrupted_one(serial_study: tuple[StudySpec, Path], tmp_path: Path) -> None:
    spec, ref = serial_study
    out = tmp_path / "r"

    class Stop(Exception):
        pass

    def stop_after_two(c: int) -> None:
        if c == 1:
            raise Stop

    with pytest.raises(Stop):
        run_study(spec, out, serial=True, progress=False, on_written=stop_after_two)
    assert sorted(p.name for p in (out / "chunks").iterdir()) == ["chunk-000000.parquet", "chunk-000001.parquet"]
    run = run_study(spec, out, serial=True, progress=False)
    assert (run.skipped, run.computed) == (2, spec.n_chunks - 2)
    assert _chunks(spec, out) == _chunks(spec, ref)
    with pytest.raises(InputError, match="different study"):
        run_study(_spec(seed=12), out, serial=True, progress=False)


def test_chunk_draws_depend_only_on_seed_and_index() -> None:
    a, b = _spec(), _spec(runs=600)
    da, db = draw_chunk(a, 3), draw_chunk(b, 3)
    np.testing.assert_array_equal(da.s0, db.s0)
    np.testing.assert_array_equal(da.mass_ratio, db.mass_ratio)
    assert not np.array_equal(draw_chunk(a, 2).mass_ratio, da.mass_ratio)
    assert np.all(np.abs(da.mass_ratio - 1) <= 0.5) and set(np.unique(da.control_rate)) <= {1.0, 5.0, 20.0}


def test_replay_of_a_run_agrees_with_its_record(serial_study: tuple[StudySpec, Path]) -> None:
    import pyarrow.parquet as pq

    from pvtol_sym.sim.simulate import simulate
    from pvtol_sym.studies.replay import load_run

    _, ref = serial_study
    t = pq.read_table(chunk_path(ref, 0), columns=["singular"]).to_pydict()
    singular_row, regular_row = t["singular"].index(True), t["singular"].index(False)
    run = load_run(chunk_path(ref, 0), regular_row)
    res = simulate(run.params, run.s0, run.reference, run.t_final, dt=run.dt, plant=run.plant)
    assert run.agrees(res) and not res.singular
    r = run_cli("simulate", "--from-run", str(ref), str(singular_row), "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["replay_agrees"] is True and out["singularity_reached"] is True


def test_region_initial_states_lie_in_the_certified_set() -> None:
    from pvtol_sym.regions.certificates import load, members

    path = ROOT / "generated" / "certificates" / "ball.json"
    spec = _spec(initial=InitialStates.region(path, P), runs=200, chunk_size=200)
    d = draw_chunk(spec, 0)
    e = np.column_stack([d.s0[:, 2] - 1.5, d.s0[:, 3], d.s0[:, 6] * np.cos(d.s0[:, 4]) / P.m - P.g,
                         d.s0[:, 7] / P.m])
    assert np.all(members(load(path), e))
    with pytest.raises(InputError, match="is for m"):
        InitialStates.region(path, Params(m=2.0))


def test_clopper_pearson_exact_values() -> None:
    # k = 0 has the closed form upper = 1 - (alpha/2)^(1/n); k = n mirrors it.
    lo, hi = clopper_pearson(0, 3000)
    assert lo == 0.0 and hi == pytest.approx(1 - 0.025 ** (1 / 3000), rel=1e-12)
    lo2, hi2 = clopper_pearson(3000, 3000)
    assert hi2 == 1.0 and lo2 == pytest.approx(0.025 ** (1 / 3000), rel=1e-12)
    lo3, hi3 = clopper_pearson(7, 20)
    assert lo3 == pytest.approx(1 - clopper_pearson(13, 20)[1], rel=1e-12) and lo3 < 0.35 < hi3
    with pytest.raises(InputError):
        clopper_pearson(5, 3)


def test_certified_mass_interval_is_exact_and_not_vacuous() -> None:
    from pvtol_sym.studies.robust import _check, _sigmas, _solve, derive_mismatched_altitude, robust_certificate

    assert len(derive_mismatched_altitude()) == 4
    cert = robust_certificate(P, 0.9 * P.m, 1.1 * P.m, bisections=3)
    assert cert.verified and cert.paper_start and cert.ball_radius > 0
    assert cert.ball_radius < 8.6367  # inside the nominal exact limit (README), as it must be
    # A tampered P (the ellipsoid blown up 100x) fails the exact containment check.
    assert cert.P is not None
    s_lo, s_hi = _sigmas(P, 0.9 * P.m, 1.1 * P.m)
    big = np.array([[float(x) / 100 for x in row] for row in cert.P])
    checks, _, _, _ = _check(P, s_lo, s_hi, big, [], 0.0, None)
    assert not all(ok for _, ok in checks)
    assert s_lo == Fraction(P.m) / Fraction(1.1 * P.m)
    # Far outside the stable range (sigma up to 1/0.3) no common Lyapunov function exists.
    assert _solve(P, *_sigmas(P, 0.3 * P.m, P.m), 0.0, None) is None


def test_certified_ball_survives_in_simulation() -> None:
    """Starts on the certified ball, at both interval ends, never reach the singularity (a sanity check of
    the certificate's meaning, not part of its proof)."""
    from pvtol_sym.dynamics import numeric
    from pvtol_sym.sim.batch import simulate_batch
    from pvtol_sym.sim.plant import Plant
    from pvtol_sym.studies.robust import robust_certificate

    cert = robust_certificate(P, 0.9 * P.m, 1.1 * P.m, bisections=3)
    rng = np.random.default_rng(3)
    d = rng.normal(size=(200, 4))
    e = cert.ball_radius * d / np.linalg.norm(d, axis=1, keepdims=True)
    for mass in (0.9 * P.m, 1.1 * P.m):
        pm = Params(m=mass)
        s0 = numeric.hover_initial_state(pm, e, -1.0, 1.5)  # true errors: flat map with the plant's mass
        b = simulate_batch(P, s0, numeric.hover_reference(-1.0, 1.5), 20.0, 0.01, plant=Plant(mass=mass))
        assert not b.singular.any() and float(np.min(b.min_thrust)) > 0


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--runs", "0"], "runs must be at least 1"),
        (["--mass", "-1"], "mass"),
        (["--mass-error", "1.5"], "mass-error"),
        (["--control-rate", "30"], "whole number of RK4 steps"),
        (["--scheduler", "tcp://127.0.0.1:9"], "cannot reach the dask scheduler"),
    ],
)
def test_bad_options_exit_2_with_one_line(args: list[str], needle: str, tmp_path: Path) -> None:
    t0 = time.monotonic()
    r = run_cli("montecarlo", "--runs", "10", *args, "--out", str(tmp_path / "o"))  # a later --runs wins
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("pvtol-sym: error:") and needle in r.stderr
    assert time.monotonic() - t0 < 60
