"""``docs/keys.md``: every configuration key of every scenario, generated from
:mod:`sea_arm.config.keys` (``python -m sea_arm.cli.keys_doc > docs/keys.md``; a test keeps the page
equal to what this prints)."""

from __future__ import annotations

import json


def page() -> str:
    from .. import scenarios
    from ..config.keys import table
    from ..runner.run import build_config

    lines = [
        "# Configuration keys",
        "",
        "Generated from `sea_arm/config/keys.py` by `python -m sea_arm.cli.keys_doc` (a test",
        "keeps this page equal to what it prints). Every key of a scenario's `config.toml`,",
        "with its unit, default, allowed range and where the range comes from; `sea-arm keys",
        "SCENARIO` prints the same for one scenario (`--set robot=ROBOT.toml`: the keys of",
        "that robot's joints).",
        "",
    ]
    seen: dict[str, dict] = {}
    first: dict[str, str] = {}
    for scenario in scenarios.all_scenarios():
        for row in table(build_config(scenario.name)):
            if row["key"] not in seen:
                seen[row["key"]], first[row["key"]] = row, scenario.name
    lines += [
        "| key | unit | default (first scenario that has it) | range | source | what |",
        "|---|---|---|---|---|---|",
    ]
    for key in sorted(seen):
        row = seen[key]
        default = json.dumps(row["default"]).replace("|", "\\|")
        cells = [f"`{key}`", row["unit"] or "-", f"{default} ({first[key]})", row["range"],
                 row["source"], row["what"]]  # fmt: skip
        lines.append("| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(page(), end="")
