"""Figures ``region_*.png``: two-dimensional slices of the certified sets, the exact limit and sampled runs.

The sampled runs are nonlinear closed-loop runs of the RK4 batch simulator (:mod:`pvtol_sym.sim.batch`), x
channel at rest, at the paper's set-point; the exact-limit shading is the linear prediction
(:func:`pvtol_sym.regions.linear.admissible`), so the markers also cross-check the two. Deterministic: Agg
backend, fixed seed, no software/date metadata.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
import numpy.typing as npt
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from pvtol_sym.regions import linear
from pvtol_sym.regions.analysis import RegionReport
from pvtol_sym.regions.certificates import values
from pvtol_sym.regions.sampling import batch_reaches

__all__ = ["write_figures"]

Array = npt.NDArray[np.float64]

_STYLE = {
    "paper": ("tab:purple", ":"),
    "ball": ("tab:blue", "-"),
    "volume": ("tab:cyan", "--"),
    "sos-4": ("tab:olive", "-."),
    "sos-6": ("tab:green", "-"),
    "sos-6-vol": ("tab:orange", "--"),
}


def _slice(
    rep: RegionReport,
    u1: Array,
    u2: Array,
    half: float,
    to_axes: Callable[[Array, Array], tuple[Array, Array]],
    labels: tuple[str, str],
    title: str,
    path: Path,
    n_grid: int = 161,
    n_runs: int = 160,
    mark: Array | None = None,
) -> None:
    s = np.linspace(-half, half, n_grid)
    g1, g2 = np.meshgrid(s, s)
    pts = g1.ravel()[:, None] * u1 + g2.ravel()[:, None] * u2
    inside, _ = linear.admissible(rep.params, pts, rep.u_min, dt=0.01)
    ax1, ax2 = to_axes(g1, g2)
    fig = Figure(figsize=(9.0, 5.6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.contourf(ax1, ax2, inside.reshape(g1.shape).astype(float), levels=[0.5, 1.5], colors=["0.88"])
    ax.contour(ax1, ax2, inside.reshape(g1.shape).astype(float), levels=[0.5], colors=["0.3"], linewidths=1.2)
    handles: list[Artist] = [Patch(color="0.88", label="exact limit O_inf (slice)")]
    for r in rep.results:
        if not r.verified or r.name not in _STYLE:
            continue
        color, ls = _STYLE[r.name]
        vals = values(r.cert, pts).reshape(g1.shape)
        ax.contour(ax1, ax2, vals, levels=[1.0], colors=[color], linestyles=[ls], linewidths=1.5)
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
    rng = np.random.default_rng(11)
    samp = rng.uniform(-half, half, size=(n_runs, 2))
    spts = samp[:, :1] * u1 + samp[:, 1:] * u2
    safe: npt.NDArray[np.bool_] = np.logical_not(batch_reaches(rep.params, spts, rep.u_min)["reached"])
    s1, s2 = to_axes(samp[:, 0], samp[:, 1])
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
    fig.savefig(path, dpi=110, metadata={"Software": None})


def write_figures(rep: RegionReport, folder: Path) -> list[Path]:
    """Write the three slices into ``folder`` (created if needed, never emptied); return their paths."""
    folder.mkdir(parents=True, exist_ok=True)
    p = rep.params
    eye = np.eye(4)
    half = 1.6 * max(rep.limit.radius, p.g)
    out = []

    path = folder / "region_hover_slice.png"
    _slice(
        rep,
        eye[0],
        eye[1],
        half,
        lambda a, b: (a, b),
        ("initial altitude error z(0) - z_d [m]", "initial climb rate z'(0) [m/s]"),
        "Safe starts at hover thrust: u(0) = m g, u'(0) = 0, theta(0) = 0",
        path,
    )
    out.append(path)

    path = folder / "region_thrust_slice.png"
    _slice(
        rep,
        eye[2],
        eye[3],
        half,
        lambda a, b: (p.m * (p.g + a), p.m * b),
        ("initial thrust u(0) [N]", "initial thrust rate u'(0) [N/s]"),
        "Admissible u(0), u'(0) at zero position and velocity error, theta(0) = 0",
        path,
    )
    out.append(path)

    d = rep.limit.peak.direction
    w = eye[0] - (eye[0] @ d) * d
    w /= np.linalg.norm(w)
    ce = rep.verdicts.get("eq76", {}).get("counterexample")
    mark = None
    if isinstance(ce, dict):
        e0 = np.asarray(ce["e0"])
        mark = np.array([e0 @ d, e0 @ w])
    path = folder / "region_worst_slice.png"
    _slice(
        rep,
        d,
        w,
        half,
        lambda a, b: (a, b),
        ("along the worst unit error d* [flat units]", "along e_1 orthogonalised against d*"),
        "Plane through the worst initial direction: the paper's ball leaves O_inf",
        path,
        mark=mark,
    )
    out.append(path)
    return out
