"""``pfl.png``: what the spring changes in effective mass, and permissible vs actual speed over
the gesture for every body region."""

from __future__ import annotations

import numpy as np

from .body_model import REGION_NAMES, REGIONS
from .effective_mass import LIMIT_LABELS, LIMITS
from .gesture import MOVING_SPEED_M_S, GestureSpeeds, permissible, speed_use

COLOURS = {"sea": "tab:blue", "locked": "tab:orange", "rigid_sim": "0.55"}
STYLES = {"sea": "-", "locked": "--", "rigid_sim": ":"}
REFERENCE_STYLES = {"palm": 1.3, "forearm": 0.8}  # line widths


def pfl_figure(speeds: GestureSpeeds, regions=REGION_NAMES, summary: dict | None = None):
    """Top: the effective mass along the motion at the reference points (palm, forearm), in
    each limit, while they move. Then one panel per region: at every instant, the outer point
    that uses the largest share of its permissible speed, its speed and its permissible speed
    for the arm as run and in the other limits; the person's contact (not judged) shaded.
    ``summary``: the ``by_region`` table, to mark each region's limiting instant."""
    import matplotlib.pyplot as plt

    from ...io.figures import legend_beside

    t = speeds.time_s
    fig, axes = plt.subplots(
        1 + len(regions), 1, figsize=(9.5, 1.75 * len(regions) + 2.4), sharex=True
    )
    axes = np.atleast_1d(axes)
    ax = axes[0]
    for name, series in speeds.reference.items():
        moving = speeds.judged & (series["speed_m_s"] > MOVING_SPEED_M_S)
        for lim in LIMITS:
            ax.plot(
                t,
                np.where(moving, series[lim], np.nan),
                color=COLOURS[lim],
                ls=STYLES[lim],
                lw=REFERENCE_STYLES.get(name, 1.0),
                label=f"{name}: {LIMIT_LABELS[lim]}",
            )
    ax.set_ylabel("effective mass\nalong motion [kg]")
    ax.set_ylim(bottom=0)
    ax.set_title(
        "the arm's effective mass at the palm (thick) and the forearm (thin), while they move",
        fontsize=9,
    )
    legend_beside(ax)
    rows = np.arange(len(t))
    for ax, name in zip(axes[1:], regions, strict=True):
        body = REGIONS[name]
        allowed = permissible(speeds, body, speeds.as_run)
        use = speed_use(speeds, allowed)
        use = np.where(np.isinf(use), speeds.speed_m_s, use)
        point = np.argmax(use, axis=1)
        active = use[rows, point] > 0
        ax.plot(
            t,
            np.where(active, speeds.speed_m_s[rows, point], np.nan),
            color="k",
            lw=1.0,
            label="actual speed",
        )
        for lim in LIMITS:
            limit_speed = permissible(speeds, body, lim)[rows, point]
            label = f"permissible, {LIMIT_LABELS[lim]}" + (
                " (as run)" if lim == speeds.as_run else ""
            )
            ax.plot(
                t,
                np.where(active, limit_speed, np.nan),
                color=COLOURS[lim],
                ls=STYLES[lim],
                lw=1.6 if lim == speeds.as_run else 0.9,
                label=label,
            )
        touching = ~speeds.judged
        if touching.any():
            ax.fill_between(
                t,
                0,
                1,
                where=touching,
                transform=ax.get_xaxis_transform(),
                color="tab:red",
                alpha=0.15,
                lw=0,
                label="person touching (not judged)",
            )
        row = (summary or {}).get(name, {})
        title = f"{body.label}: transient limit {body.transient_force_n:.0f} N"
        if not body.transient_allowed:
            title = f"{body.label}: NO transient contact allowed (ISO/TS 15066), permissible 0"
        if row.get("min_margin_m_s") is not None:
            ax.plot(
                [row["time_s"]],
                [row["speed_m_s"]],
                "o",
                color="tab:red",
                ms=5,
                label="limiting instant",
            )
            title += f"; min margin {row['min_margin_m_s']:+.2f} m/s at {row['time_s']:.2f} s"
            title += f" ({row['link']})"
        ax.set_title(title, fontsize=9)
        ax.set_ylabel("speed [m/s]")
        ax.set_ylim(bottom=0)
        if ax is axes[1]:  # the same lines in every panel: one legend
            legend_beside(ax)
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    return fig
