"""The paper's Figures 2-9 regenerated, an overview page, the tracking study plots and counterexample plots.

Plots use :mod:`pvtol_sym.outputs.style` (matplotlib's defaults whatever the user's rc says, atomic saves
without the ``Software`` metadata entry), so regenerating gives byte-identical PNGs with the pinned
matplotlib. 100 dpi keeps each file well under 100 KB.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes

from pvtol_sym.core.io import atomic_write_text
from pvtol_sym.core.params import PAPER_SET_POINT, Params
from pvtol_sym.dynamics import numeric
from pvtol_sym.outputs.style import new_figure, plot_style, save_figure
from pvtol_sym.sim.replay import replay_counterexample
from pvtol_sym.sim.simulate import SimResult, simulate, summarize
from pvtol_sym.sim.tracking import TrackingStudy, tracking_study
from pvtol_sym.sim.trajectories import SCENARIOS, Trajectory, steady_state_error
from pvtol_sym.verify.record import Claim
from pvtol_sym.verify.section4 import paper_section4_observations

__all__ = [
    "PAPER_FIGURES",
    "plot_counterexample",
    "plot_overview",
    "plot_paper_figures",
    "plot_tracking",
    "simulation_summary",
    "write_counterexample_figures",
    "write_figures",
    "write_paper_figures",
    "write_tracking",
]

Array = npt.NDArray[np.float64]


#: file stem -> (paper figure number, title) for Figures 2-9 of Section 4.
PAPER_FIGURES: dict[str, tuple[int, str]] = {
    "fig2_position": (2, "PVTOL position"),
    "fig3_velocity": (3, "PVTOL velocity"),
    "fig4_attitude": (4, "PVTOL attitude"),
    "fig5_angular_velocity": (5, "PVTOL angular velocity"),
    "fig6_torque": (6, "PVTOL input torque"),
    "fig7_thrust": (7, "PVTOL thrust"),
    "fig8_thrust_derivative": (8, "PVTOL thrust derivative"),
    "fig9_thrust_second_derivative": (9, "PVTOL thrust second derivative"),
}

TRACKING_SCENARIOS = tuple(SCENARIOS)


def _series(res: SimResult) -> dict[str, list[tuple[Array, str, str]]]:
    """Per paper figure: list of (values, label, line style)."""
    s, w, r = res.states, res.inputs, res.refs
    return {
        "fig2_position": [
            (s[:, 0], "x", "C0-"),
            (s[:, 2], "z (the paper's y)", "C1-"),
            (r[:, 0], "x_d", "C0:"),
            (r[:, 1], "z_d", "C1:"),
        ],
        "fig3_velocity": [(s[:, 1], "x'", "C0-"), (s[:, 3], "z'", "C1-")],
        "fig4_attitude": [(s[:, 4], "theta", "C2-")],
        "fig5_angular_velocity": [(s[:, 5], "theta'", "C2-")],
        "fig6_torque": [(w[:, 1], "tau", "C3-")],
        "fig7_thrust": [(s[:, 6], "u", "C4-")],
        "fig8_thrust_derivative": [(s[:, 7], "u'", "C4-")],
        "fig9_thrust_second_derivative": [(w[:, 0], "u''", "C4-")],
    }


_YLABEL = {
    "fig2_position": "position [m]",
    "fig3_velocity": "velocity [m/s]",
    "fig4_attitude": "attitude theta [rad]",
    "fig5_angular_velocity": "angular velocity theta' [rad/s]",
    "fig6_torque": "torque tau [N m]",
    "fig7_thrust": "thrust u [N]",
    "fig8_thrust_derivative": "thrust rate u' [N/s]",
    "fig9_thrust_second_derivative": "u'' [N/s^2]",
}


def _draw(ax: Axes, stem: str, res: SimResult, p: Params) -> None:
    for values, label, style in _series(res)[stem]:
        ax.plot(res.t, values, style, label=label)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(_YLABEL[stem])
    num, title = PAPER_FIGURES[stem]
    ax.set_title(f"Fig. {num}: {title}")
    ax.set_xlim(res.t[0], res.t[-1])
    if stem == "fig7_thrust":
        u = res.states[:, 6]
        ax.axhline(p.hover_thrust, color="0.5", ls="--", lw=0.9, label=f"m g = {p.hover_thrust:.4g} N")
        ax.annotate(
            f"min u = {np.min(u):.4g} N = {np.min(u) / p.hover_thrust:.3f} m g\n(singularity at u = 0)",
            xy=(0.98, 0.05),
            xycoords="axes fraction",
            ha="right",
            va="bottom",
            fontsize=8,
        )
    if stem == "fig4_attitude":
        th = np.max(np.abs(res.states[:, 4]))
        ax.annotate(f"max |theta| = {th:.3g} rad = {np.degrees(th):.2f} deg", xy=(0.98, 0.92),
                    xycoords="axes fraction", ha="right", va="top", fontsize=8)
    if res.singular:
        ax.axvline(float(res.t_singular or 0.0), color="r", lw=0.9, label="singularity")
    if len(_series(res)[stem]) > 1 or stem == "fig7_thrust":
        ax.legend(loc="best")


def plot_paper_figures(p: Params, res: SimResult, out_dir: Path) -> list[Path]:
    """Figures 2-9 of the paper as ``out_dir/fig2_position.png`` ... ``fig9_thrust_second_derivative.png``."""
    paths = []
    with plot_style():
        for stem in PAPER_FIGURES:
            fig, axes = new_figure()
            _draw(axes[0, 0], stem, res, p)
            paths.append(save_figure(fig, Path(out_dir) / f"{stem}.png"))
    return paths


def plot_overview(p: Params, res: SimResult, path: Path, title: str | None = None) -> Path:
    """Figures 2-9 on one page (4 x 2 panels)."""
    with plot_style():
        fig, axes = new_figure((10.0, 10.0), 4, 2)
        for ax, stem in zip(axes.ravel(), PAPER_FIGURES, strict=True):
            _draw(ax, stem, res, p)
        fig.suptitle(
            title
            or (
                f"Section 4 scenario: m = {p.m:g} kg, J = {p.J:g} kg m^2, g = {p.g:g} m/s^2, gains (88); "
                f"{res.summary()}"
            ),
            fontsize=9,
        )
        return save_figure(fig, Path(path), dpi=66)


def plot_tracking(p: Params, studies: Mapping[str, TrackingStudy], out_dir: Path) -> list[Path]:
    """``tracking_error_decay.png`` (Theorem 2 rate and the missing feed-forward) and ``tracking_paths.png``."""
    out_dir = Path(out_dir)
    paths = []
    with plot_style():
        fig, axes = new_figure((11.0, 4.2), 1, 2)
        ax, ax2 = axes[0]
        rate = None
        for i, (name, st) in enumerate(studies.items()):
            run: SimResult = st.run_feedforward
            e = np.linalg.norm(run.error, axis=1)
            if e[0] == 0:
                continue
            rate = st.slowest_pole_rate
            fitted = st.with_feedforward.fitted_decay_rate
            label = f"{name}" + (f" (fitted rate {fitted:.4f} 1/s)" if fitted is not None else "")
            ax.semilogy(run.t, e, f"C{i}-", label=label)
        if rate is not None:
            tt = np.linspace(0.0, max(st.t_final for st in studies.values()), 200)
            ax.semilogy(tt, 2.0 * np.exp(-rate * tt), "k--", lw=1.0, label=f"exp(-{rate:.4f} t): slowest pole")
        ax.set_xlabel("time t [s]")
        ax.set_ylabel("flat tracking error ||xi - xi_d|| (mixed units)")
        ax.set_title("With feed-forward: error decays at the slowest pole's rate")
        ax.legend(loc="lower left")
        for i, (name, st) in enumerate(studies.items()):
            run = st.run_no_feedforward
            ep = np.hypot(run.error[:, 0], run.error[:, 1])
            ax2.semilogy(run.t, np.maximum(ep, 1e-12), f"C{i}-", label=f"{name}, no feed-forward")
            amp = st.without_feedforward.predicted_steady_state_amplitude
            if (amp["x"] > 0 or amp["z"] > 0) and isinstance(run.reference, Trajectory):
                pred = steady_state_error(p, run.reference, run.t)
                ax2.semilogy(run.t, np.hypot(pred[:, 0], pred[:, 1]), "k:", lw=1.0)
            ff = st.run_feedforward
            ax2.semilogy(ff.t, np.maximum(np.hypot(ff.error[:, 0], ff.error[:, 1]), 1e-12), f"C{i}--", lw=0.8)
        ax2.plot([], [], "k:", label="predicted steady state (transfer function)")
        ax2.set_xlabel("time t [s]")
        ax2.set_ylabel("position error ||(x - x_d, z - z_d)|| [m]")
        ax2.set_title("Position error without feed-forward (solid) and with it (dashed)")
        ax2.set_ylim(1e-11, 10)
        ax2.legend(loc="lower left")
        paths.append(save_figure(fig, out_dir / "tracking_error_decay.png", dpi=80))

        fig, axes = new_figure((11.0, 3.8), 1, 3)
        for ax, name in zip(axes[0], ("circle", "figure8", "transition"), strict=True):
            if name not in studies:
                ax.set_visible(False)
                continue
            ff = studies[name].run_feedforward
            nf = studies[name].run_no_feedforward
            ax.plot(ff.refs[:, 0], ff.refs[:, 1], "k:", lw=1.2, label="reference")
            ax.plot(ff.states[:, 0], ff.states[:, 2], "C0-", lw=1.0, label="flown, feed-forward")
            ax.plot(nf.states[:, 0], nf.states[:, 2], "C3-", lw=0.8, alpha=0.8, label="flown, no feed-forward")
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel("x [m]")
            ax.set_ylabel("z [m]")
            ax.set_title(name)
        axes[0][0].legend(loc="lower right")
        paths.append(save_figure(fig, out_dir / "tracking_paths.png", dpi=80))
    return paths


def plot_counterexample(p: Params, cx: Mapping[str, Any], result: SimResult, path: Path) -> Path:
    """Thrust (and ``z'' + g``, the quantity the certificates bound) of a replayed counterexample."""
    claim = str(cx.get("id", cx.get("claim", "counterexample")))
    with plot_style():
        fig, axes = new_figure((6.4, 5.0), 2, 1)
        ax, ax2 = axes[0, 0], axes[1, 0]
        ax.plot(result.t, result.states[:, 6], "C4-", label="u")
        ax.axhline(0.0, color="r", lw=0.9, label="singularity u = 0")
        ax.axhline(p.hover_thrust, color="0.5", ls="--", lw=0.9, label="m g")
        t_fail = cx.get("t_fail")
        if t_fail is not None:
            ax.axvline(float(t_fail), color="0.3", ls=":", lw=1.0, label=f"claimed t_fail = {float(t_fail):.4g} s")
        if result.singular:
            ax.plot([result.t_singular], [result.state_singular[6] if result.state_singular is not None else 0.0],
                    "rx", ms=8, label=f"stopped, t = {result.t_singular:.4g} s")
        ax.set_ylabel("thrust u [N]")
        ax.set_title(f"Replay of {claim}: {'singularity reached' if result.singular else 'no singularity'}")
        ax.legend(loc="best")
        ax2.plot(result.t, result.flat[:, 5] + p.g, "C1-", label="z'' + g = u cos(theta)/m")
        ax2.axhline(0.0, color="r", lw=0.9)
        ax2.set_xlabel("time t [s]")
        ax2.set_ylabel("z'' + g [m/s^2]")
        ax2.legend(loc="best")
        t_end = max(float(result.t[-1]), float(t_fail) if t_fail is not None else 0.0)
        for a in (ax, ax2):
            a.set_xlim(result.t[0], t_end * 1.02)
        return save_figure(fig, Path(path))


#: Claims whose counterexamples are drawn by ``pvtol-sym all`` (the others share these starts or start at u = 0).
COUNTEREXAMPLE_FIGURES = ("thm3", "thm4", "eq87")


def simulation_summary(
    p: Params, res: SimResult, studies: Mapping[str, TrackingStudy]
) -> dict[str, Any]:
    """Numbers behind the figures: the paper run's summary, the Section 4 observations, the tracking study."""
    return {
        "paper_scenario": summarize(res),
        "section4_observations": paper_section4_observations(p, res),
        "tracking": {name: st.as_json() for name, st in studies.items()},
    }


def write_counterexample_figures(p: Params, out: Path, claims: Sequence[Claim]) -> list[Path]:
    """``out/figures/counterexample_<id>.png``: the thrust of each replayable counterexample of ``claims`` reaching
    zero (part of the claims stage, which has the claims: the figures stage would have to verify them again)."""
    folder = Path(out) / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for c in claims:
        cx = c.counterexample
        if not cx or c.id not in COUNTEREXAMPLE_FIGURES:
            continue
        res = replay_counterexample(p, cx).run
        paths.append(plot_counterexample(p, {"id": c.id, **cx}, res, folder / f"counterexample_{c.id}.png"))
    return paths


def write_paper_figures(p: Params, out: Path) -> str:
    """Stage ``figures`` of ``pvtol-sym all``: Figs. 2-9 of the paper's run and the overview, in ``out/figures/``."""
    folder = Path(out) / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    res = _paper_run(p)
    paths = [*plot_paper_figures(p, res, folder), plot_overview(p, res, folder / "overview.png")]
    return f"{len(paths)} PNGs of the paper's run (Figs. 2-9, overview)"


def write_tracking(p: Params, out: Path, scenarios: Sequence[str] = TRACKING_SCENARIOS) -> str:
    """Stage ``tracking`` of ``pvtol-sym all``: the tracking studies' figures and ``simulation_summary.json``
    (with the paper's run and the Section 4 observations), in ``out/figures/``; returns a summary line."""
    folder = Path(out) / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    res = _paper_run(p)
    studies = {name: tracking_study(p, name) for name in scenarios}
    paths = plot_tracking(p, studies, folder)
    summary = simulation_summary(p, res, studies)
    text = json.dumps(summary, indent=2, sort_keys=True, allow_nan=False) + "\n"
    atomic_write_text(folder / "simulation_summary.json", text)
    s = summary["paper_scenario"]
    fails = [o["id"] for o in summary["section4_observations"] if not o["holds"]]
    return (
        f"{len(paths)} PNGs; paper run u in [{s['u_min']:.4f}, {s['u_max']:.4f}] N, max|theta| = "
        f"{s['theta_max_abs']:.4g} rad, settling "
        + ("none within 25 s" if s["settling_time"] is None else f"{s['settling_time']:.3f} s")
        + "; Section 4 text: "
        + f"{len(summary['section4_observations']) - len(fails)} of {len(summary['section4_observations'])} hold"
        + (f" (not: {', '.join(fails)})" if fails else "")
    )


def write_figures(p: Params, out: Path, scenarios: Sequence[str] = TRACKING_SCENARIOS) -> str:
    """Both figure stages (:func:`write_paper_figures`, :func:`write_tracking`) in one call; their summary lines."""
    return write_paper_figures(p, out) + "; " + write_tracking(p, out, scenarios)


def _paper_run(p: Params) -> SimResult:
    return simulate(p, numeric.hover_state(p), numeric.hover_reference(*PAPER_SET_POINT), 25.0, dt=0.01)
