"""Typed configuration: frozen dataclasses with SI defaults, read from TOML and ``--set`` overrides.

Every key carries its unit in its name (``ks_nm_per_deg``, ``rate_hz``). A resolved
configuration is written back as ``config.toml``; each key in it can be given again with
``--set dotted.key=value``. Bad values raise :class:`~sea_arm.errors.ConfigError` naming the key,
the value and what is expected, before any simulation starts. The sections are in
:mod:`sea_arm.config.schema`, building and reading them in :mod:`sea_arm.config.build`, every
key's unit, range and source in :mod:`sea_arm.config.keys`.
"""

from .build import (
    default_config,
    dump_toml,
    from_dict,
    input_files,
    load_toml,
    merge,
    parse_set,
    read_sea_toml,
    to_dict,
)
from .schema import (
    CONTROLLER_MODES,
    CUSTOM_ROBOT,
    PAYLOAD_RANGE_KG,
    PLANT_SCALE_RANGE,
    POPULATION_DEFAULTS,
    ArmConfig,
    BusConfig,
    Config,
    ControllerConfig,
    EstimatorConfig,
    LogConfig,
    PhysicsConfig,
    PlantConfig,
    PopulationConfig,
    ProbeConfig,
    SensorConfig,
    ServoConfig,
    SpringConfig,
)

__all__ = [
    "ArmConfig",
    "CONTROLLER_MODES",
    "CUSTOM_ROBOT",
    "Config",
    "ControllerConfig",
    "EstimatorConfig",
    "BusConfig",
    "LogConfig",
    "PAYLOAD_RANGE_KG",
    "PLANT_SCALE_RANGE",
    "POPULATION_DEFAULTS",
    "PhysicsConfig",
    "PlantConfig",
    "PopulationConfig",
    "ProbeConfig",
    "SensorConfig",
    "ServoConfig",
    "SpringConfig",
    "default_config",
    "dump_toml",
    "from_dict",
    "input_files",
    "load_toml",
    "merge",
    "parse_set",
    "read_sea_toml",
    "to_dict",
]
