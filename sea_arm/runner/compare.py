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

from .. import scenarios
from ..config.schema import CONTROLLER_MODES
from ..errors import ConfigError
from ..io.outputs import staged_folder
from ..io.tables import flatten
from ..model.description import ROBOTS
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
            metrics = run_scenario(scenario_name, config, out / label.replace(".", "_"))
            table[label] = flatten(metrics)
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


def format_table(table: dict[str, dict[str, float]]) -> str:
    labels = list(table)
    keys = sorted({key for row in table.values() for key in row})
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
