"""Matplotlib figures of the report: made without a display, saved atomically as PNG.

Matplotlib is imported when the first figure is drawn, after its backend is chosen.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rfp_sim.process.files import write_atomic

#: Resolution of every figure [dots per inch].
DPI = 110


def subplots(rows: int, cols: int, *, width_in: float = 4.2, height_in: float = 3.0,
             **kwargs: Any) -> tuple[Any, Any]:
    """``plt.subplots`` on the Agg backend with a 2-D axes array, sized per panel [in]."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(rows, cols, figsize=(width_in * cols, height_in * rows),
                        squeeze=False, **kwargs)


def save(fig: Any, out_dir: Path, name: str) -> str:
    """Write ``fig`` to ``out_dir / name`` atomically, close it; returns ``name``."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    write_atomic(out_dir / name, lambda f: fig.savefig(f, format="png", dpi=DPI))
    plt.close(fig)
    return name


#: Style of a limit (torque limit, tolerance, threshold): neutral, not a data colour.
LIMIT_STYLE = {"color": "0.4", "linestyle": "--", "linewidth": 1.0}


def limit_line(ax: Any, y: float, *, horizontal: bool = True) -> None:
    """A limit at ``y`` in :data:`LIMIT_STYLE` (grey dashed)."""
    (ax.axhline if horizontal else ax.axvline)(y, **LIMIT_STYLE)


def style_legend(ax: Any, entries: list[tuple[str, dict]], **kwargs: Any) -> None:
    """A legend of line styles: one proxy line per ``(label, plot keywords)``; a legend the
    axes already has stays."""
    from matplotlib.lines import Line2D

    if ax.get_legend() is not None:
        ax.add_artist(ax.get_legend())
    handles = [Line2D([], [], **{"color": "k", **style}) for _, style in entries]
    ax.legend(handles, [label for label, _ in entries], fontsize=kwargs.pop("fontsize", 7),
              **kwargs)
