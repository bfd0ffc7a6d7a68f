"""The figures stage: every promised file, deterministic bytes, modest sizes, and the summary numbers."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pvtol_sym.core.params import Params
from pvtol_sym.dynamics import numeric
from pvtol_sym.outputs.figures import PAPER_FIGURES, plot_counterexample, plot_paper_figures, write_figures
from pvtol_sym.sim.replay import replay_counterexample
from pvtol_sym.sim.simulate import simulate

P = Params()


def test_figures_stage_files_deterministic_and_small(tmp_path: Path) -> None:
    line = write_figures(P, tmp_path / "a")
    folder = tmp_path / "a" / "figures"
    names = {f.name for f in folder.iterdir()}
    expected = {f"{stem}.png" for stem in PAPER_FIGURES} | {
        "overview.png", "tracking_error_decay.png", "tracking_paths.png", "simulation_summary.json"}
    assert expected <= names
    assert not [n for n in names if n.startswith(".")]  # no temporary files left behind
    for f in folder.glob("*.png"):
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert 5_000 < f.stat().st_size < 150_000, f.name
        assert b"Software" not in f.read_bytes()  # no version/time metadata chunk
    assert "8 of 8 hold" in line
    # The same bytes as the committed generated/figures (drawn by another process, on another day).
    committed = Path(__file__).resolve().parents[1] / "generated" / "figures"
    for path in folder.iterdir():
        assert path.read_bytes() == (committed / path.name).read_bytes(), path.name
    res = simulate(P, numeric.hover_state(P), numeric.hover_reference(-1.0, 1.5), 25.0, dt=0.01)
    summary = json.loads((folder / "simulation_summary.json").read_text())
    assert summary["paper_scenario"]["u_min"] == float(np.min(res.states[:, 6]))
    assert set(summary["tracking"]) == {"paper", "circle", "figure8", "transition"}
    assert "_runs" not in summary["tracking"]["circle"]


def test_plot_counterexample(tmp_path: Path) -> None:
    cx = {"id": "thm3", "initial_state": list(numeric.hover_state(P)),
          "reference": list(numeric.hover_reference(0.0, -100.0)), "t_fail": 0.59}
    res = replay_counterexample(P, cx).run
    out = plot_counterexample(P, cx, res, tmp_path / "counterexample_thm3.png")
    assert out.exists() and out.stat().st_size > 5_000


HOSTILE_RC = {"lines.linewidth": 5.0, "font.size": 20.0, "axes.grid": True, "axes.facecolor": "black",
              "figure.dpi": 33.0, "axes.prop_cycle": __import__("matplotlib").cycler(color=["#ff00ff"])}


def test_region_figures_ignore_the_users_matplotlib_settings(tmp_path: Path) -> None:
    # The same computed slices drawn under matplotlib's defaults and under a hostile rc give the same bytes.
    import matplotlib as mpl

    from pvtol_sym.outputs import region_figures
    from pvtol_sym.regions.analysis import analyse
    from pvtol_sym.regions.sampling import plane_slice

    rep = analyse(P, objective="ball", sos_degrees=(), sos_volume_degrees=(), volume_samples=0)
    slices = {n: plane_slice(rep, u1, u2, half, n_grid=41, n_runs=8)
              for n, (u1, u2, half) in region_figures.plane_specs(rep).items()}
    plain = [f.read_bytes() for f in region_figures.write_figures(rep, slices, tmp_path / "plain")]
    with mpl.rc_context(HOSTILE_RC):
        hostile = [f.read_bytes() for f in region_figures.write_figures(rep, slices, tmp_path / "hostile")]
    assert plain == hostile
    assert not [f for f in (tmp_path / "hostile").iterdir() if f.name.startswith(".")]


def test_paper_figures_ignore_the_users_matplotlib_settings(tmp_path: Path) -> None:
    import matplotlib as mpl

    res = simulate(P, numeric.hover_state(P), numeric.hover_reference(-1.0, 1.5), 5.0, dt=0.05)
    plain = [f.read_bytes() for f in plot_paper_figures(P, res, tmp_path / "plain")]
    with mpl.rc_context(HOSTILE_RC):
        hostile = [f.read_bytes() for f in plot_paper_figures(P, res, tmp_path / "hostile")]
    assert plain == hostile


def test_no_module_selects_a_matplotlib_backend() -> None:
    import ast

    from pvtol_sym.core import layers

    for mod, path in layers.modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "use":
                assert not (isinstance(node.func.value, ast.Name) and node.func.value.id in {"matplotlib", "mpl"}), mod
