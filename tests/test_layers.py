"""The package's layers (pyproject.toml's import-linter contracts) hold, and a lower layer that
imports a higher one breaks them."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LINT = Path(sys.executable).with_name("lint-imports")


def lint(root: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(LINT), "--config", str(root / "pyproject.toml"), "--no-cache"],
        cwd=root, env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"},
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip


def test_the_layers_and_no_circles_hold():
    result = lint(ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Contracts: 2 kept, 0 broken." in result.stdout


def copy_package(tmp_path: Path) -> Path:
    shutil.copytree(
        ROOT / "sea_arm", tmp_path / "sea_arm", ignore=shutil.ignore_patterns("__pycache__")
    )
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    return tmp_path


@pytest.mark.parametrize(
    ("module", "line", "broken"),
    [
        # the configuration (low) reaching for a campaign (high), even inside a function
        ("config/build.py", "    from ..campaign import run_campaign\n", "sea_arm's layers"),
        # the actuator and the controller are independent of each other
        ("actuator/servo.py", "from ..control import hybrid\n", "sea_arm's layers"),
        # two modules of one package importing each other
        ("campaign/rows.py", "from . import run\n", "no import circles"),
    ],
)
def test_an_upward_import_breaks_a_contract(tmp_path, module, line, broken):
    root = copy_package(tmp_path)
    path = root / "sea_arm" / module
    text = path.read_text()
    if line.startswith("    "):  # a function-level import: import-linter sees these too
        text += "\n\ndef _upward():\n" + line
    else:
        text = text.replace(
            "from __future__ import annotations\n", "from __future__ import annotations\n" + line, 1
        )
    path.write_text(text)
    result = lint(root)
    assert result.returncode != 0
    assert f"{broken} BROKEN" in result.stdout, result.stdout
