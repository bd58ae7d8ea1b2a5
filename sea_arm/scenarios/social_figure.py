"""The social scenarios' figure: each SEA's torque estimate against its threshold, each servo's
torque against its cap, each spring's deflection against its design limit, and the contact force."""

from __future__ import annotations

import numpy as np


def _figure(log, robot, metrics, config):
    """The safety question over time: the estimate against each SEA's own threshold (with its
    compensation shaded), each servo's torque against its cap, each spring's deflection against
    its design limit, and the contact force."""
    import matplotlib.pyplot as plt

    from ..io.figures import legend_beside, shade_compensation

    t = log["time_s"]
    rigid = config.controller.mode == "rigid"
    rows = 3 if rigid else 4
    fig, axes = plt.subplots(rows, 1, figsize=(9.5, 2.1 * rows + 0.6), sharex=True)
    colours = dict(zip(robot.servo_names, plt.rcParams["axes.prop_cycle"].by_key()["color"],
                       strict=False))  # fmt: skip
    k = 0
    if not rigid:  # a rigid arm has no spring, so no estimate: nothing to draw against tau0
        ax = axes[k]
        for name in robot.springs:
            c, tau0 = colours[name], config.springs[name].tau0_nm
            ax.plot(t, log[f"{name}.tau_interaction_nm"], color=c, lw=0.9,
                    label=f"{name} estimate")  # fmt: skip
            ax.axhline(tau0, color=c, ls="--", lw=0.8, label=f"{name} +-tau0 = {tau0:g} N m")
            ax.axhline(-tau0, color=c, ls="--", lw=0.8)
            shade_compensation(ax, t, log[f"{name}.mode"], c, f"{name} compensating")
        ax.set_ylabel("interaction\nestimate [N m]")
        ax.set_title("interaction torque estimate vs each joint's threshold", fontsize=9)
        legend_beside(ax)
        k += 1
    ax = axes[k]
    for name in robot.servo_names:
        cap = robot.servos[name].max_torque_nm
        ax.plot(t, np.abs(log[f"{name}.servo_torque_nm"]) / cap, color=colours[name], lw=0.9,
                label=f"{name} (cap {cap:.2f} N m)")  # fmt: skip
    ax.axhline(1.0, color="k", lw=1.2, label="Torque Limit cap")
    ax.set_ylim(0, 1.15)
    ax.set_ylabel("|servo torque|\n/ cap [-]")
    ax.set_title("servo torque against its cap (100 Hz log; peaks in the report are per step)",
                 fontsize=9)  # fmt: skip
    legend_beside(ax)
    k += 1
    ax = axes[k]
    if rigid:
        ax.text(0.5, 0.5, "rigid: springs locked, no deflection", ha="center", va="center",
                transform=ax.transAxes, fontsize=9, color="0.4")  # fmt: skip
    for name in robot.springs if not rigid else ():
        design = config.springs[name].design_deflection_deg
        ax.plot(t, np.degrees(np.abs(log[f"{name}.spring_rad"])) / design, color=colours[name],
                lw=0.9, label=f"{name} (design {design:g} deg)")  # fmt: skip
    ax.axhline(1.0, color="k", lw=1.2, label="design deflection")
    ax.set_ylim(0, 1.15)
    ax.set_ylabel("|spring deflection|\n/ design [-]")
    legend_beside(ax)
    k += 1
    ax = axes[k]
    ax.plot(t, log.get("human.force_n", np.zeros_like(t)), color="tab:red", label="contact force")
    iso = metrics["iso15066"]
    ax.set_ylabel("contact\nforce [N]")
    ax.set_xlabel("time [s]")
    ax.set_title(f"peak {iso['peak_force_n']:.1f} N; ISO/TS 15066 {iso['body_region']} limit "
                 f"{iso['quasi_static_limit_n']:.0f} N (off the scale)", fontsize=9)  # fmt: skip
    legend_beside(ax)
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    return fig
