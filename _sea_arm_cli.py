"""sea-arm's command-line entry point (``sea-arm``), outside the package: a Ctrl-C while the
package loads its engines (PyBullet, Pinocchio, NumPy: a second or two) ends the command quietly
with status 130 once they are loaded, not with a traceback (an interrupted C-extension import
reads as an ImportError, so the Ctrl-C is held until the import is done)."""

from __future__ import annotations

import signal
import sys


def main() -> int:
    held: list[bool] = []
    previous = signal.signal(signal.SIGINT, lambda *_: held.append(True))
    try:
        from sea_arm.cli import main as run
    finally:
        signal.signal(signal.SIGINT, previous)
    if held:
        print("interrupted", file=sys.stderr)
        return 130
    return run()
