"""The README's Python snippets run as written (from a fresh folder, with the package
installed), and its quick-start CLI lines name commands, scenarios and options that exist."""

from __future__ import annotations

import json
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


def _marked_block(marker: str) -> tuple[int, str]:
    """The shell block that follows ``<!-- run: MARKER -->`` in the README."""
    text = README.read_text()
    match = re.search(rf"<!-- run: {marker} -->\n```sh\n(.*?)^```", text, re.S | re.M)
    assert match, marker
    return text[: match.start()].count("\n") + 2, match.group(1)


def test_your_own_robot_runs_verbatim(tmp_path):
    """README "Your own robot": seaify -> robot init -> run -> campaign -> pfl -> report, each line
    as written, in an empty folder; each exits 0 and leaves what the next one reads."""
    import os

    line, block = _marked_block("your-own-robot")
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env['PATH']}"
    for k, command in enumerate(block.strip().splitlines()):
        done = subprocess.run(["bash", "-c", command], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=900)  # fmt: skip
        assert done.returncode == 0, f"README line {line + k}: {command}\n{done.stderr[-2000:]}"
        if command.startswith("sea-arm run handshake-tug"):
            assert "r_sho_pitch" in done.stdout and "r_el" in done.stdout  # its joints
    summary = json.loads((tmp_path / "runs" / "my-campaign" / "summary.json").read_text())
    assert summary["rows"] == 200 and summary["errors"] == 0
    assert (tmp_path / "runs" / "my-handshake-tug" / "report.html").is_file()
