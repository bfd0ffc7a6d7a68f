"""Figures ``region_*.png``: two-dimensional slices of the certified sets, the exact limit and sampled runs.

The sampled runs are nonlinear closed-loop runs of the RK4 batch simulator (:mod:`pvtol_sym.sim.batch`), x
channel at rest, at the paper's set-point; the exact-limit shading is the linear prediction
(:func:`pvtol_sym.regions.linear.admissible`), so the markers also cross-check the two. Deterministic: Agg
canvas, matplotlib's default style whatever the user's rc says
(:func:`pvtol_sym.outputs.style.plot_style`), fixed seed, no software/date metadata, atomic saves. The
simulations and grids are computed by :func:`pvtol_sym.regions.sampling.plane_slice`; this module only draws.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
import numpy.typing as npt
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from pvtol_sym.outputs.style import plot_style, save_figure
from pvtol_sym.regions.analysis import RegionReport
from pvtol_sym.regions.sampling import PlaneSlice

__all__ = ["plane_specs", "write_figures"]

Array = npt.NDArray[np.float64]

_STYLE = {
    "paper": ("tab:purple", ":"),
    "ball": ("tab:blue", "-"),
    "volume": ("tab:cyan", "--"),
    "sos-4": ("tab:olive", "-."),
    "sos-6": ("tab:green", "-"),
    "sos-6-vol": ("tab:orange", "--"),
}


def _draw_slice(
    rep: RegionReport,
    sl: PlaneSlice,
    to_axes: Callable[[Array, Array], tuple[Array, Array]],
    labels: tuple[str, str],
    title: str,
    path: Path,
    mark: Array | None = None,
) -> Path:
    g1, g2 = np.meshgrid(sl.grid, sl.grid)
    ax1, ax2 = to_axes(g1, g2)
    fig = Figure(figsize=(9.0, 5.6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.contourf(ax1, ax2, sl.inside.astype(float), levels=[0.5, 1.5], colors=["0.88"])
    ax.contour(ax1, ax2, sl.inside.astype(float), levels=[0.5], colors=["0.3"], linewidths=1.2)
    handles: list[Artist] = [Patch(color="0.88", label="exact limit O_inf (slice)")]
    for r in rep.results:
        if not r.verified or r.name not in _STYLE:
            continue
        color, ls = _STYLE[r.name]
        ax.contour(ax1, ax2, sl.values[r.name], levels=[1.0], colors=[color], linestyles=[ls], linewidths=1.5)
        ratio = r.ball_radius / rep.limit.radius
        handles.append(Line2D([], [], color=color, ls=ls, label=f"{r.name} (ball {ratio:.3f} r*)"))
    th = np.linspace(0.0, 2 * np.pi, 400)
    for radius, color, label in (
        (rep.limit.radius, "k", f"exact-limit ball r* = {rep.limit.radius:.3f}"),
        (rep.params.g, "tab:red", f"paper (76) ball ||e|| < g = {rep.params.g:g}"),
    ):
        c1, c2 = to_axes(radius * np.cos(th), radius * np.sin(th))
        ax.plot(c1, c2, color=color, lw=1.0, ls=(0, (4, 2)))
        handles.append(Line2D([], [], color=color, ls=(0, (4, 2)), label=label))
    safe = sl.safe
    s1, s2 = to_axes(sl.samples[:, 0], sl.samples[:, 1])
    ax.scatter(s1[safe], s2[safe], s=10, marker="o", color="tab:green", zorder=3)
    ax.scatter(s1[~safe], s2[~safe], s=14, marker="x", color="tab:red", zorder=3)
    handles.append(Line2D([], [], ls="", marker="o", color="tab:green", label="sampled run: safe"))
    handles.append(
        Line2D([], [], ls="", marker="x", color="tab:red", label="sampled run: reaches u = u_min")
    )
    if mark is not None:
        m1, m2 = to_axes(np.array([mark[0]]), np.array([mark[1]]))
        ax.plot(m1, m2, marker="*", ms=12, color="tab:red", ls="")
        handles.append(Line2D([], [], ls="", marker="*", color="tab:red", label="counterexample (76)"))
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_title(title, fontsize=10)
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)


def plane_specs(rep: RegionReport) -> dict[str, tuple[Array, Array, float]]:
    """The planes of the three figures: file stem -> (u1, u2, half-width); no computation beyond the basis."""
    eye = np.eye(4)
    half = 1.6 * max(rep.limit.radius, rep.params.g)
    d = rep.limit.peak.direction
    w = eye[0] - (eye[0] @ d) * d
    w /= np.linalg.norm(w)
    return {
        "region_hover_slice": (eye[0], eye[1], half),
        "region_thrust_slice": (eye[2], eye[3], half),
        "region_worst_slice": (d, w, half),
    }


def write_figures(rep: RegionReport, slices: Mapping[str, PlaneSlice], folder: Path) -> list[Path]:
    """Draw the slices of :func:`plane_specs` (computed by :func:`pvtol_sym.regions.sampling.plane_slice`)."""
    folder.mkdir(parents=True, exist_ok=True)
    p = rep.params
    mark = None
    v76 = rep.verdicts.get("eq76")
    if v76 is not None and v76.counterexample is not None:
        worst = slices["region_worst_slice"]
        e0 = np.asarray(v76.counterexample.e0)
        mark = np.array([e0 @ worst.u1, e0 @ worst.u2])
    with plot_style(None):
        return [
            _draw_slice(
                rep,
                slices["region_hover_slice"],
                lambda a, b: (a, b),
                ("initial altitude error z(0) - z_d [m]", "initial climb rate z'(0) [m/s]"),
                "Safe starts at hover thrust: u(0) = m g, u'(0) = 0, theta(0) = 0",
                folder / "region_hover_slice.png",
            ),
            _draw_slice(
                rep,
                slices["region_thrust_slice"],
                lambda a, b: (p.m * (p.g + a), p.m * b),
                ("initial thrust u(0) [N]", "initial thrust rate u'(0) [N/s]"),
                "Admissible u(0), u'(0) at zero position and velocity error, theta(0) = 0",
                folder / "region_thrust_slice.png",
            ),
            _draw_slice(
                rep,
                slices["region_worst_slice"],
                lambda a, b: (a, b),
                ("along the worst unit error d* [flat units]", "along e_1 orthogonalised against d*"),
                "Plane through the worst initial direction: the paper's ball leaves O_inf",
                folder / "region_worst_slice.png",
                mark=mark,
            ),
        ]
