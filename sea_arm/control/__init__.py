"""What the SEAs are told to do: the hybrid threshold-switching controller, trajectories and
gestures."""

from .gestures import GestureTrajectory
from .hybrid import HybridCommand, HybridInputs, HybridParams, HybridState, hybrid_step

__all__ = [
    "GestureTrajectory",
    "HybridCommand",
    "HybridInputs",
    "HybridParams",
    "HybridState",
    "hybrid_step",
]
