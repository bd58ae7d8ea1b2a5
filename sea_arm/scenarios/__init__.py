"""Scenario registry: ``sea-arm list`` shows these, ``sea-arm run NAME`` runs one."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..errors import ConfigError


@dataclass
class ScenarioResult:
    metrics: dict[str, Any]
    log: dict[str, Any] = field(default_factory=dict)  # name -> numpy array
    # file stem -> matplotlib Figure, or a callable returning one (built only when saved)
    figures: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Scenario:
    name: str
    robot: str
    summary: str
    params_type: type
    run: Callable[..., ScenarioResult]  # (config, progress) -> ScenarioResult
    defaults: dict[str, Any] = field(default_factory=dict)  # config overrides, e.g. controller mode
    # single-joint mode: (SEA joint name) -> config overrides for running on that arm joint;
    # None: the scenario has no single-joint mode
    single_joint_defaults: Callable[[str], dict] | None = None
    # power and force limiting (sea_arm.safety.pfl.PflSpec): the body regions the scenario can meet,
    # its contact and its time scale; None: no PFL analysis (``sea-arm pfl`` refuses it)
    pfl: Any = None
    # the scenario runs on any robot description with a hand (``robot = "PATH/robot.toml"``),
    # not only on ``robot``
    any_robot: bool = False


REGISTRY: dict[str, Scenario] = {}


def register(scenario: Scenario) -> Scenario:
    REGISTRY[scenario.name] = scenario
    return scenario


def get(name: str) -> Scenario:
    _load_all()
    if name not in REGISTRY:
        raise ConfigError("scenario", name, f"one of {', '.join(sorted(REGISTRY))}")
    return REGISTRY[name]


def all_scenarios() -> list[Scenario]:
    _load_all()
    return [REGISTRY[k] for k in sorted(REGISTRY)]


def _load_all() -> None:
    from . import arm_hold, bench, clamp, identify, rig, social  # noqa: F401  (each registers itself)
