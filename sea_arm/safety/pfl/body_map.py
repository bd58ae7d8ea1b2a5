"""The person's body regions coloured by their PFL margin (``body_map.png``): for a person to
look at rather than read.

Each ISO/TS 15066 region is drawn on a front view of a standing adult (the back and shoulders,
behind, as a box beside it), coloured by the share of its permissible speed left at the
gesture's limiting instant, :math:`(v_{max} - |v|)/v_{max}` (green: half or more left, through
yellow to red at none; dark red: past it); the skull and face, where ISO/TS 15066 allows no
transient contact, are hatched. A region the scenario does not judge (its person cannot meet it)
is drawn pale, with its margin still written on it.
"""

from __future__ import annotations

from matplotlib.patches import Ellipse, FancyBboxPatch

# (region, centre x, centre y, width, height, ellipse?) on a 2 m tall figure, metres
SHAPES = (
    ("skull", 0.0, 1.82, 0.17, 0.10, True),
    ("face", 0.0, 1.71, 0.15, 0.12, True),
    ("neck", 0.0, 1.60, 0.09, 0.08, False),
    ("chest", 0.0, 1.40, 0.36, 0.30, False),
    ("abdomen", 0.0, 1.15, 0.32, 0.20, False),
    ("pelvis", 0.0, 0.98, 0.34, 0.14, False),
    ("upper_arm", -0.25, 1.38, 0.09, 0.30, False),
    ("upper_arm", 0.25, 1.38, 0.09, 0.30, False),
    ("lower_arm", -0.27, 1.08, 0.08, 0.28, False),
    ("lower_arm", 0.27, 1.08, 0.08, 0.28, False),
    ("hand", -0.28, 0.87, 0.09, 0.14, True),
    ("hand", 0.28, 0.87, 0.09, 0.14, True),
    ("thigh", -0.09, 0.70, 0.14, 0.36, False),
    ("thigh", 0.09, 0.70, 0.14, 0.36, False),
    ("lower_leg", -0.09, 0.28, 0.11, 0.44, False),
    ("lower_leg", 0.09, 0.28, 0.11, 0.44, False),
    ("back", 0.70, 1.78, 0.24, 0.22, False),
)
NO_TRANSIENT = ("skull", "face")


def _colour(share: float | None):
    import matplotlib as mpl

    if share is None:
        return (0.85, 0.85, 0.85)
    if share < 0.0:
        return (0.55, 0.0, 0.0)
    return mpl.colormaps["RdYlGn"](min(share / 0.5, 1.0) * 0.85 + 0.075)


def share_left(row: dict) -> float | None:
    """The share of the permissible speed left at a region's limiting instant (None: nothing
    moved, or no speed is permissible)."""
    margin, allowed = row.get("min_margin_m_s"), row.get("permissible_speed_m_s")
    if margin is None or not allowed:
        return -1.0 if row.get("transient_contact_allowed") is False else None
    return margin / allowed


def body_map_figure(by_region: dict[str, dict], judged, title: str = ""):
    """The body map of a ``pfl`` table's ``by_region`` (``judged``: the regions the scenario
    judges)."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.2, 6.4))
    for name, x, y, w, h, round_ in SHAPES:
        row = by_region.get(name, {})
        share = share_left(row)
        pale = name not in judged
        colour = _colour(share)
        style = {"facecolor": colour, "edgecolor": "0.3", "lw": 0.8, "alpha": 0.35 if pale else 1}
        if name in NO_TRANSIENT:
            style["hatch"] = "///"
        if round_:
            patch = Ellipse((x, y), w, h, **style)
        else:
            patch = FancyBboxPatch((x - w / 2, y - h / 2), w, h,
                                   boxstyle="round,pad=0,rounding_size=0.02", **style)  # fmt: skip
        ax.add_patch(patch)
        if x < 0 and name not in ("thigh", "lower_leg"):
            continue  # one label per pair
        margin = row.get("min_margin_m_s")
        text = name.replace("_", " ")
        text += f"\n{margin:+.2f} m/s" if margin is not None else "\n-"
        ax.text(x + (0.0 if abs(x) < 0.2 or name == "back" else 0.13), y, text, fontsize=6.5,
                ha="center" if abs(x) < 0.2 or name == "back" else "left", va="center",
                color="0.1" if not pale else "0.45")  # fmt: skip
    ax.text(0.70, 1.92, "(behind)", fontsize=6, ha="center", color="0.4")
    ax.set_xlim(-0.55, 0.85)
    ax.set_ylim(0.0, 1.98)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(title or "margin to the ISO/TS 15066 permissible speed", fontsize=9)
    legend = [
        ("half or more of v_max left", _colour(0.5)),
        ("a quarter left", _colour(0.25)),
        ("none left", _colour(0.0)),
        ("too fast / no contact allowed (hatched)", _colour(-1.0)),
        ("not judged for this gesture (pale)", (0.85, 0.85, 0.85)),
    ]
    for k, (label, colour) in enumerate(legend):
        ax.add_patch(FancyBboxPatch((0.45, 0.75 - 0.09 * k), 0.05, 0.05, facecolor=colour,
                                    edgecolor="0.3", lw=0.5, boxstyle="square,pad=0"))  # fmt: skip
        ax.text(0.53, 0.775 - 0.09 * k, label, fontsize=6, va="center")
    fig.tight_layout()
    return fig
