"""Configurations from data: the defaults of a robot, a nested dict or a TOML file merged onto a
configuration with every value coerced and checked, ``--set key=value`` assignments, and the
configuration written back as TOML."""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from pathlib import Path
from typing import Any

import tomllib

from ..catalogue.paper import (
    TPU_RETARDATION_TIME_S,
)
from ..errors import ConfigError
from ..model.description import load as load_description
from .schema import ArmConfig, Config, ServoConfig, SpringConfig, _check


def default_config(
    robot: str, scenario_params: Any = None, seed: int = 0, single_joint: str = ""
) -> Config:
    """The defaults of ``robot`` (a built-in name or a robot.toml path) with every servo and
    spring of its description listed by joint name. A spring table without a damping gets the
    TPU's Kelvin-Voigt damping, Ks x :data:`TPU_RETARDATION_TIME_S`."""
    description = load_description(robot)
    robot = description.key
    servos = {name: from_dict(ServoConfig, table, f"servos.{name}")
              for name, table in description.servo_tables.items()}  # fmt: skip
    springs = {}
    for name, table in description.spring_tables.items():
        table = dict(table)
        if "damping_nm_s_per_rad" not in table:
            ks = table.get("ks_nm_per_deg", SpringConfig.ks_nm_per_deg)
            table["damping_nm_s_per_rad"] = round(ks * 180.0 / math.pi * TPU_RETARDATION_TIME_S, 4)
        springs[name] = from_dict(SpringConfig, table, f"springs.{name}")
    return Config(
        robot=robot,
        seed=seed,
        servos=servos,
        springs=springs,
        arm=ArmConfig(single_joint),
        scenario=scenario_params,
    )


# ---------------------------------------------------------------------------------------------
# dict <-> dataclass


def to_dict(obj: Any) -> Any:
    """A TOML-ready plain structure (tuples become lists, None values are dropped)."""
    if dataclasses.is_dataclass(obj):
        return {
            f.name: to_dict(getattr(obj, f.name))
            for f in dataclasses.fields(obj)
            if getattr(obj, f.name) is not None
        }
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    if isinstance(obj, (tuple, list)):
        return [to_dict(v) for v in obj]
    return obj


def _coerce(tp: Any, value: Any, key: str, default: Any) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        _check(isinstance(value, dict), key, value, "a table")
        return from_dict(tp, value, key, default)
    if origin is dict:
        _check(isinstance(value, dict), key, value, "a table of tables by joint name")
        _, item_tp = typing.get_args(tp)
        out = dict(default or {})
        for name, sub in value.items():
            out[name] = _coerce(item_tp, sub, f"{key}.{name}", out.get(name))
        return out
    if origin is tuple:
        _check(isinstance(value, (list, tuple)), key, value, "a list of numbers")
        args = typing.get_args(tp)
        if args and args[-1] is not Ellipsis:
            _check(len(value) == len(args), key, value, f"a list of {len(args)} numbers")
        return tuple(_coerce(float, v, key, None) for v in value)
    if tp is bool:
        _check(isinstance(value, bool), key, value, "true or false")
        return value
    if tp is int:
        _check(isinstance(value, int) and not isinstance(value, bool), key, value, "an integer")
        return value
    if tp is float:
        _check(
            isinstance(value, (int, float)) and not isinstance(value, bool), key, value, "a number"
        )
        _check(math.isfinite(float(value)), key, value, "a finite number")
        return float(value)
    if tp is str:
        _check(isinstance(value, str), key, value, "a string")
        return value
    return value


def from_dict(cls: type, data: dict, prefix: str = "", default: Any = None) -> Any:
    """Build ``cls`` from ``data`` over ``default`` (or the class defaults), checking every key."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    base = default if default is not None else cls()
    kwargs = {name: getattr(base, name) for name in fields}
    # a new servo model brings its own supply, limit and gain defaults unless given here
    if "model" in data and data["model"] != kwargs.get("model"):
        for name in getattr(cls, "MODEL_DEPENDENT", ()):
            if name not in data:
                kwargs[name] = None
    for key, value in data.items():
        full = f"{prefix}.{key}" if prefix else key
        if key not in fields:
            raise ConfigError(full, value, f"an unknown key; expected one of {', '.join(fields)}")
        tp = hints[key]
        if key == "scenario":
            tp = type(base.scenario)
            _check(dataclasses.is_dataclass(tp), full, value, "no parameters for this scenario")
        if isinstance(tp, types.UnionType):  # X | None
            tp = next(a for a in typing.get_args(tp) if a is not type(None))
        kwargs[key] = _coerce(tp, value, full, kwargs[key])
    try:
        return cls(**kwargs)
    except ConfigError as err:
        raise err.prefixed(prefix) from None


def merge(config: Config, data: dict) -> Config:
    """``config`` with the values of ``data`` (a nested dict as read from TOML) laid over it."""
    return from_dict(Config, data, "", config)


def parse_set(assignment: str) -> dict:
    """``'a.b.c=value'`` -> ``{'a': {'b': {'c': value}}}``; the value is read as TOML."""
    key, sep, raw = assignment.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ConfigError("--set", assignment, "dotted.key=value")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()  # a bare word such as sea-hybrid
    out: dict = {}
    node = out
    parts = key.split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = value
    return out


def load_toml(path: str | Path, key: str = "--config") -> dict:
    """A TOML file as a dict; ``key`` names the option it came from in errors."""
    path = Path(path)
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError:
        raise ConfigError(key, str(path), "an existing TOML file") from None
    except IsADirectoryError:
        raise ConfigError(key, str(path), "a TOML file, not a folder") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(key, str(path), f"a readable TOML file ({err})") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(key, str(path), f"valid TOML ({err})") from None


def dump_toml(config: Config) -> str:
    import tomli_w

    return tomli_w.dumps(to_dict(config))


def read_sea_toml(
    path: str | Path, key: str = "sea_toml"
) -> tuple[dict[str, ServoConfig], dict[str, SpringConfig]]:
    """The servos and springs of a ``.sea.toml`` (as :func:`sea_arm.robot.seaify.seaify` writes it),
    by SEA name: ``([servos.NAME] tables, [springs.NAME] tables)``."""
    data = load_toml(path, key)
    unknown = set(data) - {"servos", "springs"}
    if unknown:
        raise ConfigError(key, str(path), f"a .sea.toml with [servos.NAME] and [springs.NAME] "
                          f"tables only (it has [{sorted(unknown)[0]}])")  # fmt: skip
    out: tuple[dict, dict] = ({}, {})
    for tables, section, cls in zip(out, ("servos", "springs"), (ServoConfig, SpringConfig),
                                    strict=True):  # fmt: skip
        section_data = data.get(section, {})
        _check(isinstance(section_data, dict), section, section_data, "a table of tables")
        for name, table in section_data.items():
            _check(isinstance(table, dict), f"{section}.{name}", table, "a table")
            tables[name] = from_dict(cls, table, f"{section}.{name}")
    return out


def input_files(config: Config) -> list[str]:
    """The files a run of ``config`` reads (springs' designs and curves)."""
    return [path for spring in config.springs.values()
            for path in (spring.design, spring.curve_csv) if path]  # fmt: skip
