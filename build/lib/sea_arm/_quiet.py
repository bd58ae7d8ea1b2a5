"""Keep library banners off the user's terminal: PyBullet prints its build time from C on import."""

from __future__ import annotations

import os
import sys


def import_pybullet_quietly() -> None:
    """Import :mod:`pybullet` once with the process's stdout and stderr pointed at /dev/null
    (the banner is written by C code, below Python's ``sys.stdout``)."""
    if "pybullet" in sys.modules:
        return
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:
            stream.flush()
    saved = []
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:  # no such descriptors (embedded interpreter): import as is
        import pybullet  # noqa: F401

        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        import pybullet  # noqa: F401
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)
