"""What every run figure shares: compensation shading, legends beside the data, and a stamp
naming the scenario, the controller and the seed."""

from __future__ import annotations

import numpy as np


def shade_compensation(ax, t, mode, color: str = "tab:red", label: str | None = None) -> None:
    """Shade the spans where ``mode`` is on (torque compensation)."""
    on = np.asarray(mode).astype(bool)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
    for k, (begin, end) in enumerate(zip(edges[::2], edges[1::2], strict=True)):
        ax.axvspan(t[begin], t[min(end, len(t) - 1)], color=color, alpha=0.22, lw=0,
                   label=label if k == 0 else None)  # fmt: skip


def legend_beside(ax, **kwargs) -> None:
    """The legend right of the axes, never on the data (none on axes with nothing labelled)."""
    if not ax.get_legend_handles_labels()[0]:
        return
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, borderaxespad=0.0,
              **kwargs)  # fmt: skip


def stamp(fig, scenario: str, config) -> None:
    """Name the run on the figure: scenario, controller and seed."""
    fig.text(0.995, 0.003, f"sea-arm {scenario} | controller {config.controller.mode} | "
             f"seed {config.seed}", ha="right", va="bottom", fontsize=7, color="0.35")  # fmt: skip
