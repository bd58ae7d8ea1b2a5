"""What every command shares: the results folder, progress bars, warnings as one line, bounds."""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
from pathlib import Path

from ..errors import ConfigError

DEFAULT_RUNS = Path("runs")


def _progress_bar(description: str, enabled: bool):
    """``(update, close)`` of a progress bar on stderr that appears with the first update (a
    refusal before any work prints its one line alone)."""
    if not enabled:
        return None, lambda: None
    if not sys.stderr.isatty():  # redirected: one line a stage (a quarter), not a flood
        said = [-1]

        def quarter(fraction: float) -> None:
            step = int(4 * min(max(fraction, 0.0), 1.0))
            if step > said[0]:
                said[0] = step
                print(f"{description}: {25 * step}%", file=sys.stderr, flush=True)

        return quarter, lambda: None
    bar = None

    def update(fraction: float) -> None:
        nonlocal bar
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(
                total=100,
                desc=description,
                unit="%",
                file=sys.stderr,
                leave=False,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}",
            )
        bar.n = round(100 * fraction)
        bar.refresh()

    def close() -> None:
        if bar is not None:
            bar.close()

    return update, close


MAX_POSES = 100_000  # sea-arm check / validate: more is hours of work, not more evidence


def _out_arg(text: str) -> str:
    """An output path as argparse takes it: not empty, every name within the file system's
    255 bytes (refused as a usage error, before any work)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an output path, not an empty string")
    for part in Path(text).parts:
        if len(os.fsencode(part)) > 255:
            raise argparse.ArgumentTypeError(
                f"names of at most 255 bytes ({part[:20]}... has {len(os.fsencode(part))})"
            )
    return text


def _inputs(config_file, config) -> list[str]:
    """The files a run reads: its --config and the springs' designs and curves."""
    from ..config.build import input_files

    return ([str(config_file)] if config_file else []) + input_files(config)


@contextlib.contextmanager
def _warning_lines():
    """sea-arm's warnings as ``warning: ...`` lines on stderr as they come."""
    import warnings

    from ..errors import SeaArmWarning

    with warnings.catch_warnings():
        shown = warnings.showwarning
        said = set()

        def show(message, category, filename, lineno, file=None, line=None):
            if issubclass(category, SeaArmWarning):
                if str(message) not in said:  # once: every world of a run would say it again
                    said.add(str(message))
                    print(f"warning: {message}", file=sys.stderr)
            else:
                shown(message, category, filename, lineno, file, line)

        warnings.showwarning = show
        yield


def _print_warnings(caught, skip=()) -> None:
    """sea-arm's warnings as ``warning: ...`` lines on stderr (one a warning)."""
    from ..errors import SeaArmWarning

    for item in caught:
        if issubclass(item.category, SeaArmWarning) and not issubclass(item.category, skip):
            print(f"warning: {item.message}", file=sys.stderr)
        elif not issubclass(item.category, SeaArmWarning):
            import warnings

            warnings.warn_explicit(item.message, item.category, item.filename, item.lineno)


def _positive(key: str, value: float, high: float) -> None:
    """A finite CLI number in (0, high], or a one-line error."""
    if not (math.isfinite(value) and 0 < value <= high):
        raise ConfigError(key, value, f"a finite number in (0, {high:g}]")


class _Parser(argparse.ArgumentParser):
    """argparse with sea-arm's one-line errors (the usage is one --help away)."""

    def error(self, message: str):
        self.exit(2, f"error: {message} (see {self.prog} --help)\n")


def _terminate(signum, frame):
    """SIGTERM stops sea-arm the way Ctrl-C does: workers stopped, finished results kept."""
    raise KeyboardInterrupt


def command_seconds() -> float:
    """How long this command has taken so far [s]: since the process started (its interpreter
    and imports included, on Linux), else since the package was imported."""
    import time

    try:
        ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])
        uptime = float(Path("/proc/uptime").read_text().split()[0])
        return max(0.0, uptime - ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError):
        return time.monotonic() - _IMPORTED_S


_IMPORTED_S = __import__("time").monotonic()
