"""What a scenario declares for power and force limiting: the body regions it can meet, its
simulated contact, and how to run its gesture slower."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .body_model import REGIONS
from .contact import EDGE_RADIUS_M


@dataclass(frozen=True)
class PflSpec:
    """A scenario's PFL declaration.

    Attributes:
        regions: the body regions its person can meet: the verdict judges these (the others
            are computed and shown, never judged silently as passing).
        contact_region: the region of its simulated contact (None: nobody touches).
        contact_transient: the contact is a transient impact (a bump), judged against the
            transient limits; otherwise quasi-static (a grip, a hold).
        speed_scaled: ``(scenario params, scale) -> {key: value}`` of ``scenario.*`` keys that
            run the robot's gesture with every speed x ``scale`` (durations / scale,
            frequencies x scale); the person's own timing is kept. None: no time scale.
        gesture: ``handshake`` or ``wave``: a robot description's ``[regions]`` entry of that
            name replaces ``regions`` (the regions that robot's gesture can meet).
        edge_radius_m: the fillet of the robot's edges (a description's ``[surfaces]``;
            :mod:`.contact`).
    """

    regions: tuple[str, ...]
    contact_region: str | None = None
    contact_transient: bool = False
    speed_scaled: Callable[[Any, float], dict[str, float]] | None = None
    gesture: str = ""
    edge_radius_m: float = EDGE_RADIUS_M

    def __post_init__(self):
        for name in (*self.regions, *([self.contact_region] if self.contact_region else [])):
            if name not in REGIONS:
                raise ValueError(f"PflSpec: unknown body region {name!r}")
