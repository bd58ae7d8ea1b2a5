"""The README's Python snippets run as written (from a fresh folder, with the package
installed), and its quick-start CLI lines name commands, scenarios and options that exist."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def _blocks(language: str) -> list[tuple[int, str]]:
    text = README.read_text()
    found = []
    for match in re.finditer(rf"^```{language}\n(.*?)^```", text, re.S | re.M):
        found.append((text[: match.start()].count("\n") + 1, match.group(1)))
    return found


PYTHON = _blocks("python")


def test_the_readme_has_python_snippets():
    assert len(PYTHON) >= 2


@pytest.mark.parametrize("line, code", PYTHON, ids=[f"line-{n}" for n, _ in PYTHON])
def test_python_snippet_runs_as_written(line, code, tmp_path):
    script = tmp_path / "snippet.py"
    script.write_text(code)
    done = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                          text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, f"README line {line}:\n{done.stderr[-2000:]}"


def test_cli_lines_parse():
    """Every `sea-arm ...` line of the README's shell blocks is a valid command line (parsed by
    the real parser, not run: some are campaigns of thousands)."""
    from sea_arm.cli import build_parser

    parser = build_parser()
    lines = []
    for _, block in _blocks("sh"):
        joined = block.replace("\\\n", " ")
        for raw in joined.splitlines():
            command = raw.split("#", 1)[0].strip()
            if command.startswith("sea-arm "):
                lines.append(command)
    assert len(lines) >= 10
    for command in lines:
        argv = shlex.split(command)[1:]
        try:
            parser.parse_args(argv)
        except SystemExit as exit_:
            assert exit_.code == 0, command
