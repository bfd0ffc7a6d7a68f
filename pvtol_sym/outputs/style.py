"""One plot style for every figure, independent of the user's matplotlib settings, and atomic PNG saves.

Every figure is drawn inside :func:`plot_style`, which starts from matplotlib's built-in defaults
(``rcdefaults`` inside an ``rc_context``), so a ``matplotlibrc`` that sets, say, ``lines.linewidth: 5`` cannot
change a byte; figures use the Agg canvas directly (no pyplot state, no ``matplotlib.use``), and
:func:`save_figure` writes through a temporary file without the version-dependent ``Software`` entry.
"""

from __future__ import annotations

import io
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import matplotlib as mpl
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from pvtol_sym.core.io import atomic_write_bytes

__all__ = ["DPI", "PAPER_STYLE", "new_figure", "plot_style", "save_figure"]

DPI = 100

#: The look of the paper's figures and the studies' plots (on top of matplotlib's defaults).
PAPER_STYLE: Mapping[str, Any] = {
    "font.size": 9,
    "axes.grid": True,
    "grid.alpha": 0.35,
    "lines.linewidth": 1.4,
    "legend.fontsize": 8,
    "figure.constrained_layout.use": True,
    "path.simplify": True,
}


@contextmanager
def plot_style(overrides: Mapping[str, Any] | None = PAPER_STYLE) -> Iterator[None]:
    """matplotlib's defaults plus ``overrides`` (``None``: the plain defaults), whatever the user's rc says."""
    with mpl.rc_context():
        mpl.rcdefaults()
        if overrides:
            mpl.rcParams.update(dict(overrides))  # type: ignore[arg-type]
        yield


def new_figure(size: tuple[float, float] = (6.4, 3.6), nrows: int = 1, ncols: int = 1) -> tuple[Figure, Any]:
    """A figure on its own Agg canvas and its axes array (``squeeze=False``). Call inside :func:`plot_style`."""
    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def save_figure(fig: Figure, path: Path, dpi: int = DPI) -> Path:
    """Save ``fig`` as PNG at ``path`` atomically, without the time- and version-dependent metadata."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    atomic_write_bytes(Path(path), buf.getvalue())
    return Path(path)
