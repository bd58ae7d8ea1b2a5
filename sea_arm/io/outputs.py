"""Results folders that are written whole, never through a planted link, and never mixed.

- :func:`staged_folder`: a run writes into a fresh temporary folder beside ``--out``; the old
  results are replaced only when the new ones are complete, so a refused or failed run leaves
  the folder exactly as it was and nothing of an earlier run lingers. Only a folder that is
  new, empty or sea-arm's (:data:`MARKER`) is replaced; not the current folder or one above it,
  nor one that holds the run's inputs (:func:`check_out_folder`, before any work).
- :func:`write_atomic`: a file written to a temporary name and renamed over the old one (a
  reader never sees half a file; a symlink in its place is replaced, its target untouched).
- :func:`read_inside`: a file read only if it is a regular file inside its folder (a symlink to
  ``/etc/passwd`` planted among a run's figures is refused, not embedded).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from ..errors import ConfigError

# Every folder :func:`staged_folder` writes holds this file: the next run into the folder may
# replace it whole. A folder without it (and without the results of an earlier release, see
# :data:`EARLIER_RESULTS`) is someone else's and is never replaced.
MARKER = ".sea-arm"
WRITTEN_HEADER = "written:"  # the marker's list of what the run wrote follows this line
EARLIER_RESULTS = ("metrics.json", "compare.json", "identification.json", "spring.toml")


def check_out_folder(
    out: Path, key: str = "--out", inputs: Iterable[str | Path] = (), replaced: bool = True
) -> None:
    """Refuse, in one line, an output folder that cannot hold results: a symlink, an existing
    file, or a path whose parent cannot be created. With ``replaced`` (the results replace the
    folder whole, :func:`staged_folder`) also one that is the current folder or above it, one
    that holds any of ``inputs`` (files the run reads), and one that holds files sea-arm did
    not write."""
    if out.is_symlink():
        raise ConfigError(key, str(out), "a folder, not a symlink (results are never written "
                          "through a link)")  # fmt: skip
    if out.exists() and not out.is_dir():
        raise ConfigError(key, str(out), "a folder (an existing file has this name)")
    # nothing is created here (a refused run leaves no folder behind): the nearest existing
    # folder on the way must let the rest be made
    parent = out.absolute().parent
    existing = next(d for d in (parent, *parent.parents) if d.exists())
    if not existing.is_dir():
        raise ConfigError(key, str(out), f"a folder that can be created ({existing} is a file)")
    if not os.access(existing, os.W_OK | os.X_OK) or not can_create_in(existing):
        raise ConfigError(key, str(out), f"a folder in a writable place ({existing} is not)")
    if replaced:
        _check_replaceable(out, key, inputs)


def _check_replaceable(out: Path, key: str, inputs: Iterable[str | Path]) -> None:
    """The checks of a folder the results will replace whole (:func:`check_out_folder`)."""
    where = out.resolve()
    here = Path.cwd().resolve()
    if where == here or where in here.parents:
        raise ConfigError(key, str(out), "a folder other than the current one or one above it "
                          "(the results replace their folder whole)")  # fmt: skip
    for path in inputs:
        if path and (Path(path).resolve() == where or where in Path(path).resolve().parents):
            raise ConfigError(key, str(out), f"a folder that does not hold this run's input "
                              f"{path} (the results replace their folder whole)")  # fmt: skip
    if not out.is_dir():
        return
    entries = sorted(os.listdir(out))
    ours = (out / MARKER).is_file() or any((out / name).is_file() for name in EARLIER_RESULTS)
    if entries and not ours:
        raise ConfigError(key, str(out), f"a new or empty folder, or results sea-arm wrote: it "
                          f"holds {first_names(entries)}, which the results would replace "
                          "(another --out, or empty it first)")  # fmt: skip
    written = _written(out)
    if written is not None:
        foreign = [name for name in entries if name != MARKER and name not in written]
        if foreign:
            raise ConfigError(key, str(out), f"results sea-arm wrote, and only those: "
                              f"{first_names(foreign)} {'is' if len(foreign) == 1 else 'are'} "
                              "not sea-arm's and would be deleted with the old results (move "
                              "it out, or another --out)")  # fmt: skip


def _written(out: Path) -> set[str] | None:
    """The names a finished run wrote into ``out`` (its marker's list; None: a marker of an
    earlier release, which lists nothing)."""
    try:
        lines = (out / MARKER).read_text().splitlines()
    except (OSError, UnicodeDecodeError):
        return None
    if WRITTEN_HEADER not in lines:
        return None
    return set(lines[lines.index(WRITTEN_HEADER) + 1 :])


def note_written(folder: Path, name: str) -> None:
    """Add ``name`` to the list of what sea-arm wrote in ``folder`` (a results folder written
    whole earlier, to which a later command adds a file: ``pfl.json``, ``report.html``)."""
    written = _written(folder)
    if written is None or name in written or name == MARKER:
        return
    with contextlib.suppress(OSError):
        with open(folder / MARKER, "a") as handle:
            handle.write(f"{name}\n")


def _remove_stale_stages(out: Path) -> None:
    """Remove the staging folders of earlier runs into ``out`` that were killed (their marker
    names a process that is gone), and only those."""
    for stage in out.parent.glob(f".{out.name}.new-*"):
        try:
            lines = (stage / MARKER).read_text().splitlines()
            pid = int(next(line for line in lines if line.startswith("pid "))[4:])
        except (OSError, ValueError, StopIteration, UnicodeDecodeError):
            continue  # not one of ours: left alone
        try:
            os.kill(pid, 0)
            continue  # still running
        except ProcessLookupError:
            shutil.rmtree(stage, ignore_errors=True)
        except PermissionError:
            continue


def first_names(names: list[str], count: int = 3) -> str:
    """The first ``count`` of ``names`` for a one-line error, "..." when there are more."""
    return ", ".join(names[:count]) + (", ..." if len(names) > count else "")


def umask() -> int:
    """The process's umask (read from /proc where it can be, so that it is never changed)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """The mode of a file the user writes (0644 under umask 022), not mkstemp's 0600."""
    return 0o666 & ~umask()


def folder_mode() -> int:
    """The mode of a folder the user makes (0755 under umask 022), not mkdtemp's 0700."""
    return 0o777 & ~umask()


def can_create_in(parent: Path) -> bool:
    """Whether a folder can be made in ``parent`` (``os.access`` says yes for root in /proc)."""
    try:
        probe = tempfile.mkdtemp(prefix=".sea-arm-probe-", dir=parent)
    except OSError:
        return False
    os.rmdir(probe)
    return True


@contextlib.contextmanager
def staged_folder(out: Path, key: str = "--out") -> Iterator[Path]:
    """Yield a fresh, empty folder beside ``out``; on success it replaces ``out`` (the old
    results are removed only then), on any error it is removed and ``out`` is untouched."""
    out = Path(out)
    # the folders made on the way (runs/ of a first run): a failed run leaves none behind
    created = [d for d in out.absolute().parents if not d.exists()]
    check_out_folder(out, key)
    if out.parent.is_dir():
        _remove_stale_stages(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.new-", dir=out.parent))
        os.chmod(stage, folder_mode())  # the results folder, as mkdir would make it
    except OSError as err:
        raise ConfigError(key, str(out), f"a folder that can be written ({err.strerror})") from None
    try:
        (stage / MARKER).write_text(
            f"sea-arm results: the next run into this folder replaces it whole\npid {os.getpid()}\n"
        )
        yield stage
        # what this run wrote: the next run replaces these, and refuses to delete anything else
        names = sorted(n for n in os.listdir(stage) if n != MARKER)
        (stage / MARKER).write_text(
            "sea-arm results: the next run into this folder replaces what it lists\n"
            + WRITTEN_HEADER
            + "\n"
            + "".join(f"{n}\n" for n in names)
        )
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        for folder in created:  # deepest first; one that now holds something stays
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    old = None
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
        os.rmdir(old)
        os.rename(out, old)
    os.rename(stage, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    note_written(out.parent, out.name)  # a run inside another's results folder (pfl's scaled/)


def write_atomic(path: Path, data: str | bytes) -> None:
    """Write ``data`` to ``path`` whole: a temporary file in the same folder, synced, renamed;
    its mode honours the umask."""
    path = Path(path)
    raw = data.encode() if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        os.fchmod(fd, file_mode())  # as open() would create it, not mkstemp's 0600
        with os.fdopen(fd, "wb") as handle:
            handle.write(raw)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    note_written(path.parent, path.name)


def refuse_link(path: Path, key: str) -> None:
    """One-line refusal of a symlink where sea-arm writes or reads its own files."""
    if Path(path).is_symlink():
        raise ConfigError(key, str(path), "a regular file or folder, not a symlink")


def read_inside(path: Path, folder: Path, key: str = "report") -> bytes:
    """The bytes of ``path`` if it is a regular file inside ``folder`` (no symlink on the way)."""
    path, folder = Path(path), Path(folder)
    refuse_link(path, key)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError as err:
        raise ConfigError(key, str(path), f"a readable file ({err.strerror})") from None
    with os.fdopen(fd, "rb") as handle:
        if not stat.S_ISREG(os.fstat(handle.fileno()).st_mode):
            raise ConfigError(key, str(path), "a regular file")
        if folder.resolve() not in path.resolve().parents:
            raise ConfigError(key, str(path), f"a file inside {folder}")
        return handle.read()
