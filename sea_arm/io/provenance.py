"""What made a result: sea-arm's version, the command line, the configuration files and their
hashes, the versions of Python and of the engines, and the machine. Written into every
``config.toml`` (as comments), ``metrics.json``, ``report.html``, ``campaign.json`` and
``summary.json``, so that a result found later can say what made it."""

from __future__ import annotations

import hashlib
import os
import platform
import shlex
import sys
from pathlib import Path

# the command line of this process's sea-arm command (set by the CLI; None: the Python API)
COMMAND: list[str] | None = None
# the --config files the last configuration built in this process read (runner.run.build_config)
CONFIG_FILES: list[str] = []
PACKAGES = ("sea-arm", "pybullet", "pin", "numpy", "scipy", "placo", "meshcat", "gymnasium")


def _version(name: str) -> str | None:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(name)
    except PackageNotFoundError:
        return None


def versions() -> dict[str, str | None]:
    """Python's and each package's version (None: not installed)."""
    return {"python": platform.python_version(), **{name: _version(name) for name in PACKAGES}}


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def file_hash(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def provenance(config_files=()) -> dict:
    """The provenance of a result made now (``config_files``: the TOML files it read)."""
    files = []
    for path in config_files:
        if path is None:
            continue
        try:
            files.append({"path": str(Path(path).resolve()), "sha256": file_hash(path)})
        except OSError:
            files.append({"path": str(path), "sha256": None})
    command = shlex.join(COMMAND) if COMMAND else f"(Python API: {shlex.join(sys.argv)})"
    return {
        "sea_arm": _version("sea-arm"),
        "command": command,
        "cwd": os.getcwd(),
        "config_files": files,
        "versions": versions(),
        "machine": {"cpu": _cpu(), "cores": os.cpu_count(), "platform": platform.platform()},
    }


def toml_comment(record: dict) -> str:
    """The provenance as ``# `` comment lines for the head of a TOML file."""
    v = record["versions"]
    lines = [
        f"sea-arm {record['sea_arm']}; {record['command']}",
        f"in {record['cwd']}",
        "Python {python}, pybullet {pybullet}, pin {pin}, numpy {numpy}".format(**v),
        f"machine: {record['machine']['cpu']}, {record['machine']['cores']} cores, "
        f"{record['machine']['platform']}",
    ]
    lines += [f"config file {f['path']} sha256 {f['sha256']}" for f in record["config_files"]]
    # a newline in an argument or a path must not end the comment (the TOML would break)
    return "".join("# " + line.replace("\r", "\\r").replace("\n", "\\n") + "\n"
                   for line in lines)  # fmt: skip


def read_files(config) -> list[str]:
    """The files a configuration came from: its ``--config`` files and its robot description."""
    files = list(CONFIG_FILES)
    robot = getattr(config, "robot", "")
    if isinstance(robot, str) and robot.endswith(".toml"):
        files.append(robot)
    return files
