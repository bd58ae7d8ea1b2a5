"""``sea-arm compare SCENARIO``: one scenario run several ways, metrics side by side.

- ``--by controller`` (default): ``sea-hybrid``, ``sea-pid`` and ``rigid``;
- ``--by joint``: a bench scenario on the bench and on each SEA joint of the arm (single-joint
  mode, ``arm.single_joint``).

Writes every run to ``OUT/<variant>/``, and ``OUT/compare.json`` and ``OUT/compare.csv``.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import tomllib

from .. import scenarios
from ..config.schema import CONTROLLER_MODES
from ..errors import ConfigError
from ..io.outputs import staged_folder
from ..io.tables import flatten
from ..model.description import ROBOTS
from ..safety.verdict import judge
from .run import _jsonable, build_config, run_scenario


def variants(scenario_name: str, by: str) -> dict[str, list[str]]:
    """``{variant label: extra --set assignments}``."""
    scenario = scenarios.get(scenario_name)
    if by == "controller":
        return {mode: [f"controller.mode={mode}"] for mode in CONTROLLER_MODES}
    if by == "joint":
        if scenario.single_joint_defaults is None:
            raise ConfigError(
                "--by", by, f"a scenario with a single-joint mode, not {scenario_name}"
            )
        out = {scenario.robot: []}
        for joint in ROBOTS["arm"].default_ks_nm_per_deg:
            out[f"arm.{joint}"] = [f"arm.single_joint={joint}"]
        return out
    raise ConfigError("--by", by, "controller or joint")


def compare(
    scenario_name: str,
    by: str,
    out_dir: str | Path,
    sets: list[str] | None = None,
    seed: int | None = None,
    progress=None,
) -> dict[str, dict[str, float]]:
    """Run every variant and return ``{variant: flat metrics}``; configs are all built (and so
    validated) before the first run starts."""
    sets = list(sets or [])
    plan = variants(scenario_name, by)
    if by == "controller":
        for assignment in sets:
            if assignment.partition("=")[0].strip() == "controller.mode":
                raise ConfigError("--set", assignment, "no controller.mode with --by controller "
                                  "(each run sets its own)")  # fmt: skip
    configs = {label: build_config(scenario_name, sets=sets + extra, seed=seed)
               for label, extra in plan.items()}  # fmt: skip
    table = {}
    # the runs and the tables replace OUT whole once all are written (an earlier comparison
    # never mixes with this one)
    with staged_folder(Path(out_dir)) as out:
        for k, (label, config) in enumerate(configs.items()):
            folder = out / label.replace(".", "_")
            metrics = run_scenario(scenario_name, config, folder)
            table[label] = flatten(metrics)
            verdict = judge(metrics, tomllib.loads((folder / "config.toml").read_text()))
            if verdict.checked:
                table[label]["verdict.safe"] = verdict.safe
                table[label]["verdict.failures"] = "; ".join(verdict.failures)
            if progress is not None:
                progress((k + 1) / len(configs))
        keys = sorted({key for row in table.values() for key in row})
        (out / "compare.json").write_text(json.dumps(_jsonable(table), indent=2) + "\n")
        with (out / "compare.csv").open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(["metric", *table])
            for key in keys:
                writer.writerow([key, *(table[label].get(key, "") for label in table)])
    return table


# the short table's rows: the verdict and the safety numbers, by key prefix (--all: every key)
SUMMARY_KEYS = ("verdict.safe", "peak_contact_force_n", "peak_servo_torque_nm.",
                "servo_at_cap_s.", "servo_overload.", "peak_spring_deflection_deg.",
                "recovery_time_s", "switch_count", "false_switches", "pfl.speed_scale")  # fmt: skip
SUMMARY_ROWS = 20


def summary_keys(table: dict[str, dict]) -> list[str]:
    """The keys of the short table: the verdict and the key safety numbers (at most
    ``SUMMARY_ROWS``), then each judged region's PFL margin while there is room."""
    keys = sorted({key for row in table.values() for key in row})
    chosen = [k for p in SUMMARY_KEYS for k in keys if k == p or (p.endswith(".") and
                                                                  k.startswith(p))]  # fmt: skip
    chosen += [k for k in keys if k.startswith("pfl.by_region.") and k.endswith(".min_margin_m_s")]
    return list(dict.fromkeys(chosen))[:SUMMARY_ROWS]


def all_safe(table: dict[str, dict]) -> bool:
    """Whether every variant that has a verdict is safe."""
    return all(row.get("verdict.safe", True) for row in table.values())


def format_table(table: dict[str, dict[str, float]], keys: list[str] | None = None) -> str:
    labels = list(table)
    keys = keys if keys is not None else sorted({key for row in table.values() for key in row})
    keys = [k for k in keys if k != "verdict.failures"]
    width = max([len(k) for k in keys] + [6])
    cell = max([len(label) + 2 for label in labels] + [12])
    lines = ["metric".ljust(width) + "".join(label.rjust(cell) for label in labels)]
    for key in keys:
        cells = []
        for label in labels:
            value = table[label].get(key, "")
            if isinstance(value, bool) or value == "":
                text = str(value)
            elif isinstance(value, int):
                text = str(value)
            else:
                text = f"{value:.4g}"
            cells.append(text.rjust(cell))
        lines.append(key.ljust(width) + "".join(cells))
    return "\n".join(lines)
