"""Resolve a configuration, run a scenario and write its results to a folder.

Precedence, lowest first: package defaults, the scenario's defaults, ``--config FILE.toml``,
``--set key=value`` (in order), ``--seed``. Everything is validated before the run starts.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import scenarios
from ..config.build import default_config, dump_toml, load_toml, merge, parse_set
from ..config.keys import check_ranges
from ..config.schema import Config
from ..errors import ConfigError, OutputError
from ..io.figures import stamp
from ..io.outputs import staged_folder
from ..model.description import ROBOTS
from ..model.description import load as load_description


def build_config(
    scenario_name: str,
    config_file: str | Path | None = None,
    sets: tuple[str, ...] | list[str] = (),
    seed: int | None = None,
) -> Config:
    """The validated configuration of ``scenario_name``: defaults, the scenario's defaults (and
    its single-joint defaults), ``config_file`` (TOML), ``sets`` (``dotted.key=value``) and
    ``seed``, in that order. Raises :class:`~sea_arm.errors.ConfigError` on any bad key."""
    scenario = scenarios.get(scenario_name)
    user: list[dict] = []
    from ..io import provenance

    provenance.CONFIG_FILES[:] = [str(config_file)] if config_file is not None else []
    if config_file is not None:
        user.append(load_toml(config_file))
    user.extend(parse_set(item) for item in sets)
    if seed is not None:
        user.append({"seed": seed})
    single_joint = ""
    for layer in user:
        arm = layer.get("arm", {})
        if isinstance(arm, dict) and "single_joint" in arm:
            single_joint = arm["single_joint"]
    robot, layers = scenario.robot, [scenario.defaults]
    for layer in user:
        if "robot" in layer:
            robot = _robot_of(scenario, scenario_name, layer["robot"])
    if single_joint and robot not in (scenario.robot, "arm"):
        raise ConfigError("robot", robot, f"'arm' for arm.single_joint ({scenario_name})")
    if single_joint:
        if scenario.single_joint_defaults is None:
            raise ConfigError(
                "arm.single_joint",
                single_joint,
                f"not supported by {scenario_name} (bench scenarios only)",
            )
        robot = "arm"
        seas = ROBOTS["arm"].default_ks_nm_per_deg
        if isinstance(single_joint, str) and single_joint in seas:
            layers.append(scenario.single_joint_defaults(single_joint))
        # else: Config refuses the name below, with the list of SEA joints
    config = default_config(robot, scenario.params_type())
    robot = config.robot  # a description's absolute path
    from ..scenarios.social import scenario_defaults

    description = load_description(robot)
    layers[:0] = [description.config, scenario_defaults(description, scenario.params_type)]
    for layer in layers + user:
        if "robot" in layer:
            layer = {**layer, "robot": robot}  # checked above, as given
        config = merge(config, layer)
    check_ranges(config)
    whole = getattr(config.scenario, "check_whole", None)  # checks across the scenario's keys
    if whole is not None:
        try:
            whole()
        except ConfigError as err:
            raise err.prefixed("scenario") from None
    return config


def _robot_of(scenario, scenario_name: str, value: Any) -> str:
    """The robot a ``robot =`` layer names for ``scenario``, checked: its own robot, or (a
    scenario that runs on any robot) a built-in name or a robot.toml path."""
    if value == scenario.robot:
        return value
    if not scenario.any_robot:
        raise ConfigError("robot", value, f"'{scenario.robot}' for {scenario_name}")
    if not isinstance(value, str):
        raise ConfigError("robot", value, "a robot name or the path of a robot.toml")
    description = load_description(value)
    description.require_hand(scenario_name)
    return value


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def run_scenario(
    scenario_name: str,
    config: Config,
    out_dir: str | Path,
    progress=None,
    replay: bool = True,
    report: bool = True,
) -> dict[str, Any]:
    """Run ``scenario_name`` with ``config``; writes ``config.toml`` (before the run),
    ``metrics.json``, ``log.npz``, the figures, ``replay.html`` (a standalone meshcat page of the
    run) and ``report.html`` to ``out_dir``. Returns the metrics; ``metrics["warnings"]`` lists
    what could not be written (the results are kept)."""
    scenario = scenarios.get(scenario_name)
    out = Path(out_dir)
    with staged_folder(out) as stage:  # the old results go only when the new ones are whole
        metrics = _run_into(
            scenario, scenario_name, config, stage, progress, replay, report, out.name
        )
    return metrics


def _run_into(scenario, scenario_name: str, config: Config, stage: Path, progress, replay, report,
              title: str):  # fmt: skip
    """The run itself, writing into ``stage`` (a fresh folder that becomes ``title``)."""
    from ..io.provenance import provenance, read_files, toml_comment

    made = provenance(read_files(config))
    (stage / "config.toml").write_text(
        f"# sea-arm run {scenario_name}: fully resolved configuration; every key can be given\n"
        f"# back with --set dotted.key=value. Units are in the key names.\n"
        + toml_comment(made)
        + dump_toml(config)
    )
    started = time.perf_counter()
    result = scenario.run(config, progress)
    metrics = {"scenario": scenario_name, **result.metrics, "provenance": made}
    metrics["wall_time_s"] = round(time.perf_counter() - started, 3)
    (stage / "metrics.json").write_text(json.dumps(_jsonable(metrics), indent=2) + "\n")
    if result.log:
        np.savez_compressed(stage / "log.npz", **result.log)
    for stem, figure in result.figures.items():
        figure = figure() if callable(figure) else figure  # figures may be built lazily
        stamp(figure, scenario_name, config)
        figure.savefig(stage / f"{stem}.png", dpi=110, bbox_inches="tight")
        import matplotlib.pyplot as plt

        plt.close(figure)
    warnings = []
    if replay and result.log:
        try:
            from ..viz.scene import RunScene

            size = RunScene(load_description(config.robot).model(), result.log).write_replay(
                stage / "replay.html"
            )
            metrics["replay_html_bytes"] = size
        except OSError as err:  # a full disk, a quota: the run fails whole, the old results stay
            raise OutputError(
                f"replay.html could not be written ({err.strerror or err}); nothing was "
                "replaced: the previous results in the folder are as they were"
            ) from None
        except Exception as err:  # the viewer's own failure: the results stand without it
            (stage / "replay.html").unlink(missing_ok=True)  # never a half page listed
            warnings.append(f"replay.html not written: {err}")
    if report:
        try:
            from .report import write_report

            if warnings:
                metrics["warnings"] = warnings
            (stage / "metrics.json").write_text(json.dumps(_jsonable(metrics), indent=2) + "\n")
            write_report([stage], titles=[title])
        except OSError as err:
            raise OutputError(
                f"report.html could not be written ({err.strerror or err}); nothing was "
                "replaced: the previous results in the folder are as they were"
            ) from None
        except Exception as err:
            (stage / "report.html").unlink(missing_ok=True)
            warnings.append(f"report.html not written: {err}")
    if warnings:
        metrics["warnings"] = warnings
        (stage / "metrics.json").write_text(json.dumps(_jsonable(metrics), indent=2) + "\n")
    return metrics
