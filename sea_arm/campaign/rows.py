"""A campaign's folder: its rows (appended, synced, repaired after a torn line), its manifest and
its lock."""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
from pathlib import Path

from ..errors import ConfigError, SeaArmError
from ..io.outputs import refuse_link, write_atomic

# what a campaign writes in its folder (anything else there is someone else's)
CAMPAIGN_FILES = {
    "campaign.json",
    "rows.jsonl",
    "summary.json",
    "envelope.png",
    "worst",
    ".lock",
    "report.html",
    "rows.rejected.jsonl",
}


def _valid_row(row, samples: int | None = None) -> bool:
    """A row as :func:`run_sample` writes it, for a sample of this campaign."""
    return (
        isinstance(row, dict)
        and isinstance(row.get("index"), int)
        and row["index"] >= 0
        and (samples is None or row["index"] < samples)
        and isinstance(row.get("params"), dict)
        and isinstance(row.get("failures"), list)
        and "ok" in row
        and (row.get("error") is not None or isinstance(row.get("metrics"), dict))
    )


def read_rows(path: Path) -> dict[int, dict]:
    """Finished rows by sample index; a line that is not a whole, valid row (cut by a kill or a
    full disk) is ignored, so that sample reruns."""
    rows = {}
    if path.exists():
        for line in path.read_bytes().split(b"\n"):
            try:
                row = json.loads(line)
            except (json.JSONDecodeError, UnicodeDecodeError):
                continue
            if _valid_row(row):
                rows[row["index"]] = row
    return rows


def repair_rows(path: Path) -> list[bytes]:
    """Make ``path`` hold whole, valid, distinct rows only, each ending in a newline: torn or
    invalid lines (a kill mid-write, a full disk, a concurrent writer) and duplicates are moved
    to ``rows.rejected.jsonl`` beside it, and the file is rewritten atomically. Returns the
    lines set aside."""
    if not path.exists():
        return []
    raw = path.read_bytes()
    kept, rejected, seen = [], [], set()
    lines = raw.split(b"\n")
    for number, line in enumerate(lines):
        if not line.strip():
            continue
        last = number == len(lines) - 1  # no newline after it: cut, even if it parses
        try:
            row = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError):
            row = None
        if last or not _valid_row(row) or row["index"] in seen:
            rejected.append(line)
            continue
        seen.add(row["index"])
        kept.append(line)
    if rejected:
        aside = path.with_name("rows.rejected.jsonl")
        refuse_link(aside, "--out")
        with open(aside, "ab") as handle:
            handle.write(b"".join(line + b"\n" for line in rejected))
        write_atomic(path, b"".join(line + b"\n" for line in kept))
    return rejected


class CampaignStoppedError(SeaArmError):
    """The campaign cannot go on (disk full, scheduler lost); every finished row is kept."""


def _append(fd: int, row: dict) -> None:
    """Append one row whole or not at all (a failed write is cut back to the last whole row)."""
    data = (json.dumps(row, sort_keys=True) + "\n").encode()
    size = os.lseek(fd, 0, os.SEEK_END)
    try:
        written = os.write(fd, data)
        while written < len(data):
            written += os.write(fd, data[written:])
        os.fsync(fd)
    except OSError as err:
        with contextlib.suppress(OSError):
            os.ftruncate(fd, size)
        raise CampaignStoppedError(
            f"cannot write rows.jsonl ({err.strerror}); every finished row is kept: free space "
            "and run the same command again to resume"
        ) from None


@contextlib.contextmanager
def _lock(out: Path):
    """One writer per campaign folder: an exclusive ``flock`` on ``DIR/.lock`` (released by the
    kernel however the holder ends), holding the holder's PID."""
    path = out / ".lock"
    refuse_link(path, "--out")
    fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "another process"
            raise ConfigError(
                "--out", str(out), f"a folder no other campaign is writing (held by PID {holder})"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        _PARENT_FDS.add(fd)
        yield
    finally:
        _PARENT_FDS.discard(fd)
        os.close(fd)


def _previous_manifest(out: Path) -> dict:
    try:
        return json.loads((out / "campaign.json").read_text())
    except (OSError, ValueError):
        return {}


def _check_manifest(out: Path, manifest: dict, rows_path: Path) -> None:
    """Refuse to mix campaigns: the folder's ``campaign.json`` must name the same population
    (scenario, seed, --vary, --set); more samples extend it, fewer are refused; rows without a
    manifest are refused."""
    path = out / "campaign.json"
    if not path.exists():
        if rows_path.exists() and rows_path.stat().st_size > 0:
            raise ConfigError(
                "--out", str(out), "a new folder, or a campaign's (rows.jsonl is there but "
                "campaign.json is not: whose rows are these?)"
            )  # fmt: skip
        return
    try:
        previous = json.loads(path.read_text())
        if not isinstance(previous, dict):
            raise ValueError("not a table")
    except (ValueError, UnicodeDecodeError) as err:
        raise ConfigError(
            "--out", str(out), f"a campaign folder with a readable campaign.json ({err})"
        ) from None
    keys = ("scenario", "seed", "vary", "sets", "fidelity")
    previous.setdefault("fidelity", "exact")  # campaigns from before --fidelity
    if {k: previous.get(k) for k in keys} != {k: manifest[k] for k in keys}:
        was = ", ".join(f"{k}={previous.get(k)!r}" for k in keys)
        raise ConfigError(
            "--out",
            str(out),
            f"a new folder, or the same campaign's ({was}; scenario, seed, --vary, --set and "
            "--fidelity must match to resume)",
        )
    had = previous.get("samples")
    if isinstance(had, int) and manifest["samples"] < had:
        raise ConfigError(
            "--samples",
            manifest["samples"],
            f">= {had}, the size of the campaign in {out} (extending is fine, shrinking is not)",
        )


_PARENT_FDS: set[int] = set()  # the campaign's lock and rows files, closed in forked workers
