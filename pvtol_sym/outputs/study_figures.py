"""Figures of a Monte Carlo study: failure probability against the mass error and against the control rate.

Drawing only: the counts and Clopper-Pearson intervals come from :func:`pvtol_sym.studies.summary.summarize_study`.
Each point is the fraction of failed runs in a bin, its bar the exact 95 % interval (so a bin without failures
still shows how small the probability is known to be).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from pvtol_sym.outputs.style import plot_style, save_figure
from pvtol_sym.studies.summary import Bin, StudySummary

__all__ = ["write_study_figures"]

_SERIES = (("singularity", "thrust reached u = 0", "tab:red", "o"), ("limit", "limit hit", "tab:blue", "s"))


def _panel(bins: list[Bin], xs: np.ndarray, xlabel: str, title: str, path: Path, log_x: bool = False) -> None:
    with plot_style(None):
        _draw_panel(bins, xs, xlabel, title, path, log_x)


def _draw_panel(bins: list[Bin], xs: np.ndarray, xlabel: str, title: str, path: Path, log_x: bool) -> None:
    fig = Figure(figsize=(6.4, 4.2))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    span = float(np.ptp(xs)) if xs.size > 1 else 1.0
    for i, (key, label, colour, marker) in enumerate(_SERIES):
        # the two series side by side, so that equal values do not hide each other
        shift = (-1) ** (i + 1) * 0.008
        xi = xs * (1 + 2 * shift) if log_x else xs + shift * span
        p = np.array([b.failures[key].estimate for b in bins])
        lo = np.array([b.failures[key].bounds[0] for b in bins])
        hi = np.array([b.failures[key].bounds[1] for b in bins])
        ax.errorbar(xi, p, yerr=[p - lo, hi - p], fmt=marker, color=colour, capsize=3, label=f"{label} (95 % CP)")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("failure probability")
    ax.set_ylim(-0.02, 1.02)
    if log_x:
        ax.set_xscale("log")
    n = sum(b.failures["any"].n for b in bins)
    ax.set_title(f"{title} ({n} runs)", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


def write_study_figures(summary: StudySummary, out: Path) -> list[Path]:
    """Write ``failure_vs_mass_error.png`` and ``failure_vs_control_rate.png`` into ``out``; return the paths."""
    out = Path(out)
    paths = [out / "failure_vs_mass_error.png", out / "failure_vs_control_rate.png"]
    mb = summary.by_mass_error
    xs = np.array([100 * 0.5 * ((b.lo or 0.0) + (b.hi or 0.0)) for b in mb])
    _panel(mb, xs, "plant mass error m_p / m - 1 [%] (bin centre)", "failure vs mass error", paths[0])
    rb = summary.by_control_rate
    if rb and rb[0].lo is None:
        xr = np.array([0.0])
        label = "control rate (continuous controller only)"
        log_x = False
    else:
        xr = np.array([b.lo for b in rb], dtype=float)
        label = "control rate [Hz] (zero-order hold)"
        log_x = len(rb) > 1 and float(xr.max()) / float(xr.min()) > 10
    _panel(rb, xr, label, "failure vs control rate", paths[1], log_x=log_x)
    return paths
