"""Every code block of the README and of docs/ runs as written: Python snippets from a fresh
folder with the package installed, TOML blocks parse (a --config example builds a
configuration), the `sea-arm ...` lines of shell blocks parse with the real parser, and the
"Your own robot" walk-through runs line by line. `make docs` builds the guides strictly, and
the keys page is what `python -m sea_arm.cli.keys_doc` prints."""

from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = [README, *sorted((ROOT / "docs").glob("*.md"))]


def _blocks(language: str) -> list[tuple[str, str]]:
    """(``FILE:LINE``, code) of every ``language`` block of the README and docs/."""
    found = []
    for path in PAGES:
        text = path.read_text()
        for match in re.finditer(rf"^```{language}\n(.*?)^```", text, re.S | re.M):
            line = text[: match.start()].count("\n") + 1
            found.append((f"{path.relative_to(ROOT)}:{line}", match.group(1)))
    return found


PYTHON = _blocks("python")


def test_the_readme_and_docs_have_python_snippets():
    assert len(PYTHON) >= 4


@pytest.mark.parametrize("where, code", PYTHON, ids=[w for w, _ in PYTHON])
def test_python_snippet_runs_as_written(where, code, tmp_path):
    script = tmp_path / "snippet.py"
    script.write_text(code)
    done = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                          text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, f"{where}:\n{done.stderr[-2000:]}"


@pytest.mark.parametrize("where, code", _blocks("toml"), ids=[w for w, _ in _blocks("toml")])
def test_toml_blocks_parse(where, code, tmp_path):
    """Every TOML block parses; a configuration example (it has no preset tables) builds a
    configuration of the handshake or the arm-hold scenario."""
    import tomllib

    data = tomllib.loads(code)
    assert data, where
    if any(key in data for key in ("seed", "controller", "springs", "scenario", "physics")):
        from sea_arm.runner import build_config

        path = tmp_path / "config.toml"
        path.write_text(code)
        build_config("handshake", path)


def test_cli_lines_parse():
    """Every `sea-arm ...` line of the README's and the guides' shell blocks is a valid command
    line (parsed by the real parser, not run: some are campaigns of thousands)."""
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
    """The shell block that follows ``<!-- run: MARKER -->`` in the README or a guide."""
    for path in PAGES:
        text = path.read_text()
        match = re.search(rf"<!-- run: {marker} -->\n```sh\n(.*?)^```", text, re.S | re.M)
        if match:
            return text[: match.start()].count("\n") + 2, match.group(1)
    raise AssertionError(f"no block marked {marker}")


@pytest.mark.slow  # seaify to a 200-person campaign and a report: about 75 s (make test-all)
def test_your_own_robot_runs_verbatim(tmp_path):
    """docs/your-robot.md: seaify -> robot init -> run -> campaign -> pfl -> report, each line as
    written, in an empty folder; each exits 0 and leaves what the next one reads."""
    import os

    line, block = _marked_block("your-own-robot")
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env['PATH']}"
    for k, command in enumerate(block.strip().splitlines()):
        done = subprocess.run(["bash", "-c", command], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=900)  # fmt: skip
        assert done.returncode == 0, f"line {line + k}: {command}\n{done.stderr[-2000:]}"
        if command.startswith("sea-arm run handshake-tug"):
            assert "r_sho_pitch" in done.stdout and "r_el" in done.stdout  # its joints
    summary = json.loads((tmp_path / "runs" / "my-campaign" / "summary.json").read_text())
    assert summary["rows"] == 200 and summary["errors"] == 0
    assert (tmp_path / "runs" / "my-handshake-tug" / "report.html").is_file()


def test_the_readme_is_short():
    assert len(README.read_text().splitlines()) <= 300


def test_the_keys_page_is_generated_from_keys_py():
    from sea_arm.cli.keys_doc import page

    assert (ROOT / "docs" / "keys.md").read_text() == page(), (
        "docs/keys.md is stale: python -m sea_arm.cli.keys_doc > docs/keys.md"
    )


def test_the_docs_build_strictly(tmp_path):
    """`make docs`: MkDocs in strict mode (a broken link, nav entry or API reference fails)."""
    mkdocs = Path(sys.executable).parent / "mkdocs"
    done = subprocess.run([str(mkdocs), "build", "--strict", "--site-dir", str(tmp_path / "site")],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    assert (tmp_path / "site" / "api" / "index.html").is_file()
