"""Identification of an SEA from a bench recording: what ``sea-arm identify`` does.

It owns the recording formats (:mod:`.recording`: a run folder or a CSV), the cutting of a
recording into holds and releases (:mod:`.windows`), the static fits of Ks, the servo's holding
stiffness and its torque cap (:mod:`.fits`), the damping from ring-downs (:mod:`.ringdown`), the
procedure that runs them and replays the fitted model (:mod:`.procedure`) and the files it
writes (:mod:`.report`). The recording to fit from is the ``bench-identify`` scenario, or its
protocol on a real bench (README, "From the bench to the model and back").
"""

from .fits import Estimate, MissingDataError
from .procedure import Identification, identify
from .recording import BenchFacts, Recording, read_recording
from .report import to_json, to_toml

__all__ = [
    "BenchFacts",
    "Estimate",
    "Identification",
    "MissingDataError",
    "Recording",
    "identify",
    "read_recording",
    "to_json",
    "to_toml",
]
