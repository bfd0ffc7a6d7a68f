"""Envelope slices in physical units and replayed runs (drawing only; the data come from regions.envelope)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from pvtol_sym.outputs.style import new_figure, plot_style, save_figure
from pvtol_sym.regions.envelope import EnvelopeSlice, LimitRun

__all__ = ["plot_envelope_slices", "plot_replays"]

_COLOURS = ("tab:blue", "tab:orange", "tab:green")


def plot_envelope_slices(slices: Mapping[str, Sequence[EnvelopeSlice]], path: Path, title: str = "") -> Path:
    """One panel per slice; per gain set the certified boundary (solid) and the nonlinear limit (dashed).

    Parameters
    ----------
    slices : gain-set label -> its slices (same variables and grids for every label, panel by panel).
    path : PNG to write (atomically).
    """
    labels = list(slices)
    n = len(slices[labels[0]])
    with plot_style():
        fig, axes = new_figure((4.2 * n, 3.8), 1, n)
        for j in range(n):
            ax = axes[0][j]
            first = slices[labels[0]][j]
            ax.contourf(first.xs, first.ys, np.asarray(first.peak_use >= 1.0, dtype=float), levels=[0.5, 1.5],
                        colors=["0.88"])
            for lab, col in zip(labels, _COLOURS, strict=False):
                sl = slices[lab][j]
                ax.contour(sl.xs, sl.ys, sl.certified, levels=[1.0], colors=[col], linewidths=1.8)
                ax.contour(sl.xs, sl.ys, sl.peak_use, levels=[1.0], colors=[col], linestyles="--", linewidths=1.0)
                ax.plot([], [], color=col, lw=1.8, label=f"{lab}: certified")
                ax.plot([], [], color=col, lw=1.0, ls="--", label=f"{lab}: a limit is reached (nonlinear runs)")
            sl = first
            ax.set_xlabel(f"initial {sl.names[0]} [{sl.units[0]}]")
            ax.set_ylabel(f"initial {sl.names[1]} [{sl.units[1]}]")
            ax.set_title(f"{sl.names[0]} vs {sl.names[1]} (others: hover at the set-point)", fontsize=8)
            if j == 0:
                ax.legend(loc="lower left", fontsize=6)
        if title:
            fig.suptitle(title, fontsize=9)
        return save_figure(fig, path)


def plot_replays(replays: Sequence[LimitRun], path: Path, title: str = "") -> Path:
    """Thrust, tilt, torque and rate of replayed runs against their limits (dotted)."""
    with plot_style():
        fig, axes = new_figure((9.0, 5.4), 2, 2)
        names = list(replays[0].series)
        for k, name in enumerate(names):
            ax = axes[k // 2][k % 2]
            for rp, col in zip(replays, _COLOURS, strict=False):
                vals, lo, hi = rp.series[name]
                ax.plot(rp.t, vals, color=col, label=f"{rp.label} (peak use {rp.peak_use:.3f})")
            _, lo, hi = replays[0].series[name]
            for b in (lo, hi):
                if b is not None:
                    ax.axhline(b, color="k", ls=":", lw=1.0)
            ax.set_xlabel("t [s]")
            ax.set_ylabel(name)
            if k == 0:
                ax.legend(fontsize=6)
        if title:
            fig.suptitle(title, fontsize=9)
        return save_figure(fig, path)
