"""Issue 9: every input gets an answer (a result or one line), no traceback, no hang, nothing of the user's lost."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from pvtol_sym.cli.main import _attach_negative_values, _build_parser, main
from pvtol_sym.core.errors import InputError
from pvtol_sym.core.params import Params, channel_matrix
from pvtol_sym.regions import linear

from .conftest import ROOT, run_cli

P = Params()
C = np.array([0.0, 0.0, -1.0, 0.0])


def _gains(poles: list[complex]) -> tuple[float, float, float, float]:
    """``(k0, k1, k2, k3)`` of the monic quartic with these roots (``channel_matrix`` order)."""
    co = np.real(np.poly(poles))
    return (float(co[4]), float(co[3]), float(co[2]), float(co[1]))


def _one_error_line(err: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("pvtol-sym:"), err
    assert "Traceback" not in err


# --- negative numbers in list options --------------------------------------------------------------------


def test_every_value_option_takes_a_negative_number_list() -> None:
    ap, _ = _build_parser()
    argv = ["simulate", "--target", "-1,1.5", "--initial-state", "-0.5,0,0,0,0,0,17,0", "--gains-alt", "-1,2,3,4",
            "--json"]
    assert _attach_negative_values(ap, argv) == [
        "simulate", "--target=-1,1.5", "--initial-state=-0.5,0,0,0,0,0,17,0", "--gains-alt=-1,2,3,4", "--json"]
    # A flag is never glued to a following number, an option's own value that is not numbers is left alone,
    # and after "--" nothing changes.
    assert _attach_negative_values(ap, ["region", "--json", "-1"]) == ["region", "--json", "-1"]
    assert _attach_negative_values(ap, ["region", "--direction", "-x"]) == ["region", "--direction", "-x"]
    assert _attach_negative_values(ap, ["check-certificate", "--", "-1"]) == ["check-certificate", "--", "-1"]


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        # Each list option of every command, typed with a leading '-' as a user would.
        (["simulate", "--gains-alt", "-1,4,6,4"], "gains-alt"),
        (["simulate", "--gains-tra", "-1,4,6,4"], "gains-tra"),
        (["region", "--direction", "-1,0,0", "--objective", "direction"], "direction needs 4 numbers"),
        (["region", "--lyapunov-q", "-1,1,1,1"], "lyapunov-q needs 4 positive"),
        (["region", "--u-min", "-1"], "u_min must lie in"),
        (["region", "--decay", "-0.5"], "decay rate must be >= 0"),
        (["simulate", "--target", "-1,1.5,3"], "--target"),
        (["simulate", "--initial-state", "-0.5,0"], "--initial-state"),
        (["simulate", "--mass", "-1"], "mass"),
    ],
)
def test_negative_values_reach_the_checks(argv: list[str], match: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    _one_error_line(err)
    assert match in err and "expected one argument" not in err


def test_negative_target_and_state_run(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["simulate", "--target", "-1,1.5", "--initial-state", "-0.5,0,0,0,0,0,17.658,0", "--t-final", "1",
            "--json"]
    assert main(argv) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["final_state"][0] < -0.5  # heading for x_d = -1 from x(0) = -0.5


# --- numerics that scale with the gains ------------------------------------------------------------------


@pytest.mark.parametrize("poles", [[-8.0] * 4, [-20.0] * 4, [-0.01] * 4, [-0.01, -1.0, -5.0, -20.0],
                                   [-0.01 + 0.5j, -0.01 - 0.5j, -20.0, -20.0]])
def test_tail_bound_and_peak_for_fast_and_slow_gains(poles: list[complex]) -> None:
    a = channel_matrix(_gains(poles))
    tb = linear.tail_bound(a, C)
    assert tb.exact_checked and tb.alpha > 0
    pk = linear.peak_output_gain(a, C)
    assert pk.gain <= pk.upper <= pk.gain * (1 + 1e-9)
    # Independent: a plain expm grid never exceeds the certified upper end, and its maximum, refined by the
    # grid's own curvature, comes within 1e-6 of the bracket.
    ts = np.linspace(0.0, pk.horizon, 4001)
    step = sla.expm(a.T * (ts[1] - ts[0]))
    w, best = C.copy(), 0.0
    for _ in ts:
        best = max(best, float(np.linalg.norm(w)))
        w = step @ w
    assert best <= pk.upper * (1 + 1e-12)
    fine = np.linspace(max(pk.t - 2 * (ts[1] - ts[0]), 0.0), pk.t + 2 * (ts[1] - ts[0]), 2001)
    brute = max(float(np.linalg.norm(sla.expm(a.T * t) @ C)) for t in fine)
    assert abs(brute - pk.gain) <= 1e-6 * pk.gain


def test_extreme_gains_are_refused_with_the_bound_named() -> None:
    a = channel_matrix(_gains([-100.0] * 4))
    with pytest.raises(InputError, match=r"grid points \(limit 2e\+06"):
        linear.peak_output_gain(a, C)
    # A slowest pole at -1e-4 (outside the supported [-20, -0.01]): refused up front, the limit named.
    p = Params(k_alt=(1e-6, 0.01, 1.0, 1.0))
    with pytest.raises(InputError, match=r"time steps needed \(limit 2e\+06\)"):
        linear.check_grids(p)


def test_issue_rows_give_a_result_or_one_line() -> None:
    # Poles at -8: the tail bound used to fail its exact check (traceback).
    t0 = time.perf_counter()
    r = run_cli("region", "--gains-alt", "4096,2048,384,32", "--samples", "0", "--json")
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr and "Solution may be inaccurate" not in r.stderr
    rep = json.loads(r.stdout)
    assert all(x["ball_radius"] <= rep["exact_limit"]["radius_bracket"][1] for x in rep["results"] if x["verified"])
    # The stiff gains of the issue: refused up front with the work bound named, not a run of minutes.
    r = run_cli("simulate", "--gains-alt", "1e10,1e10,1e10,1e3")
    assert r.returncode == 2 and "right-hand-side evaluations (limit 500000" in r.stderr
    _one_error_line(r.stderr)
    # A vehicle whose numbers overflow: the integrator's failure in one line, exit 3.
    r = run_cli("simulate", "--mass", "1e300")
    assert r.returncode == 3 and "integrator stopped" in r.stderr
    _one_error_line(r.stderr)
    # A sample count that would not fit: refused before any work, the memory figure named.
    r = run_cli("region", "--samples", "10000000")
    assert r.returncode == 2 and "GB" in r.stderr and "at most 5000000" in r.stderr
    _one_error_line(r.stderr)
    assert time.perf_counter() - t0 < 300


# --- signals and pipes -----------------------------------------------------------------------------------


def _start(*args: str, cwd: Path, env: dict[str, str] | None = None,
           new_session: bool = False) -> subprocess.Popen[str]:
    env = dict(os.environ if env is None else env, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    return subprocess.Popen([sys.executable, "-m", "pvtol_sym", *args], cwd=cwd, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=new_session)


@pytest.mark.parametrize("command", [("all", "--out", "term"), ("verify", "--quiet")])
def test_ctrl_c_on_a_cold_cache_stops_every_process_at_once(tmp_path: Path, command: tuple[str, ...]) -> None:
    """A terminal's Ctrl-C reaches the whole process group, workers and their forked workers included: the
    command exits 130 within seconds with one line, and no process of it is left (before, `all` waited for its
    stages to finish, and forked workers could be left waiting on a dead queue)."""
    env = dict(os.environ, PVTOL_SYM_CACHE=str(tmp_path / "cache"))  # cold: the symbolic workers are running
    proc = _start(*command, cwd=tmp_path, env=env, new_session=True)
    time.sleep(6.0)
    assert proc.poll() is None, "finished before the signal"
    t0 = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)  # the pipes close only when every process holding them is gone
    assert time.monotonic() - t0 < 10
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert err.strip().splitlines() == ["pvtol-sym: interrupted (Ctrl-C); no partial output was kept"]
    with pytest.raises(ProcessLookupError):
        os.killpg(proc.pid, 0)  # the group is empty
    assert sorted(q.name for q in tmp_path.iterdir() if q.name != "cache") == []


@pytest.mark.parametrize(("sig", "status", "word"), [(signal.SIGINT, 130, "interrupted"),
                                                     (signal.SIGTERM, 143, "terminated")])
def test_signal_during_all_leaves_no_temporary_files(tmp_path: Path, sig: int, status: int, word: str) -> None:
    proc = _start("all", "--out", "term", cwd=tmp_path)
    # Wait until the temporary tree exists (the work has started), then signal.
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".term.tmp-*")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert list(tmp_path.glob(".term.tmp-*")), "the run never started its temporary tree"
    time.sleep(1.0)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == status, err
    assert word in err and "Traceback" not in err
    assert [ln for ln in err.splitlines() if ln.startswith("pvtol-sym:")] == [err.strip().splitlines()[-1]]
    assert sorted(q.name for q in tmp_path.iterdir()) == [], "temporary files left behind"


def test_closed_pipe_exits_quietly(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    class Closed(io.StringIO):
        def write(self, s: str) -> int:
            raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(sys, "stdout", Closed())
    assert main(["simulate", "--t-final", "1"]) == 141
    assert capsys.readouterr().err == ""


def test_closed_pipe_subprocess(tmp_path: Path) -> None:
    # `pvtol-sym check-certificate ... | head -0`: the reader is gone before the first line.
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    r = subprocess.run(f"'{sys.executable}' -m pvtol_sym simulate --t-final 1 | head -c 0", shell=True,
                       capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    assert r.stderr == ""


# --- nothing of the user's is deleted --------------------------------------------------------------------


def test_all_refuses_a_folder_with_files_its_manifest_does_not_list(tmp_path: Path) -> None:
    from pvtol_sym.outputs.generate import _check_replaceable

    gen = tmp_path / "gen"
    (gen / "c").mkdir(parents=True)
    (gen / "c" / "a.h").write_text("x")
    (gen / "MANIFEST.json").write_text(json.dumps({"files": {"c/a.h": "0"}}))
    _check_replaceable(gen)  # exactly what it wrote: may be replaced
    (gen / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match=r"did not write \(notes.txt\)"):
        _check_replaceable(gen)
    (gen / "MANIFEST.json").write_text("not json")
    with pytest.raises(InputError, match=r"MANIFEST\.json is unreadable"):
        _check_replaceable(gen)
    r = run_cli("all", "--out", str(gen))
    assert r.returncode == 2 and (gen / "notes.txt").read_text() == "mine"
    _one_error_line(r.stderr)


# --- certificates for the user's vehicle -----------------------------------------------------------------


def test_region_out_then_check_certificate_all_files(tmp_path: Path) -> None:
    out = tmp_path / "certs"
    r = run_cli("region", "--mass", "0.5", "--inertia", "0.003", "--gains-alt", "2,8,12,6", "--gains-tra",
                "1,4,6,4", "--samples", "0", "--out", str(out))
    assert r.returncode == 0, r.stderr
    files = sorted(str(f) for f in out.glob("*.json"))
    assert str(out / "summary.json") in files and len(files) >= 4
    r = run_cli("check-certificate", *files)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "summary.json: skipped" in r.stdout and f"{len(files) - 1} of {len(files)} files checked" in r.stdout
    cert = json.loads((out / "ball.json").read_text())
    assert cert["params"]["m"]["float"] == 0.5
    # A forged certificate among them makes the whole run exit 1; a PNG among them exit 2, named.
    cert["level"] = str(2 * int(cert["level"].split("/")[0])) + "/" + cert["level"].split("/")[-1] \
        if "/" in cert["level"] else str(2 * int(cert["level"]))
    (tmp_path / "forged.json").write_text(json.dumps(cert))
    r = run_cli("check-certificate", *files, str(tmp_path / "forged.json"))
    assert r.returncode == 1
    (tmp_path / "fig.png").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(100))
    r = run_cli("check-certificate", *files, str(tmp_path / "fig.png"), str(tmp_path / "forged.json"))
    assert r.returncode == 2 and "fig.png is a PNG image, not a certificate" in r.stderr
    r = run_cli("check-certificate", str(tmp_path / "fig.png"))
    assert r.returncode == 2 and "utf-8" not in r.stderr
    _one_error_line(r.stderr)
    r = run_cli("check-certificate", str(out / "summary.json"))
    assert r.returncode == 2 and "region summary" in r.stderr
    # The folder now holds a user's file: region --out refuses before doing the work.
    (out / "notes.txt").write_text("mine")
    r = run_cli("region", "--out", str(out))
    assert r.returncode == 2 and "notes.txt" in r.stderr and (out / "notes.txt").exists()
