"""Safety campaigns: ``sea-arm campaign handshake --samples N --seed S --out DIR``.

Each sample is one person (:mod:`sea_arm.world.population`) and, with ``--vary``, parameter
variations from the distributions in :data:`~sea_arm.campaign.samples.VARIATIONS`, drawn from
``(seed, index)`` alone: the same seed gives the same samples and the same rows whatever the
backend and the worker count. Each finished run is appended at once to ``DIR/rows.jsonl`` (one
JSON object a line, flushed and synced): an interrupted campaign keeps every finished row, and
running the same command again computes only the missing samples. A run that raises is recorded as
a failure with its error.

Backends: ``local`` (a process pool over the cores; each worker process reuses one PyBullet world
between samples, restoring its state instead of reloading) and ``dask`` (the same function on a
Dask distributed cluster, ``--scheduler tcp://HOST:PORT``; ``pip install 'sea-arm[dask]'``).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterable
from pathlib import Path

from ..errors import ConfigError
from ..io.outputs import check_out_folder, first_names, refuse_link, write_atomic
from .backends import _run_dask, _run_local, _security
from .fidelity import _check_validated, check_fidelity
from .rows import (
    _PARENT_FDS,
    CAMPAIGN_FILES,
    _check_manifest,
    _lock,
    _previous_manifest,
    read_rows,
    repair_rows,
)
from .samples import FIDELITIES, SCENARIOS, draw_samples
from .summary import summarise

MAX_SAMPLES = 10_000_000  # people in one campaign (its rows.jsonl: about 10 GB)
MAX_WORKERS = 256  # processes of the local pool


def run_campaign(
    scenario: str,
    samples: int,
    seed: int,
    out: str | Path,
    workers: int | None = None,
    backend: str = "local",
    scheduler: str | None = None,
    vary: Iterable[str] = (),
    sets: Iterable[str] = (),
    progress: Callable[[int, int], None] | None = None,
    tls: dict | None = None,
    fidelity: str = "exact",
    pfl: bool = True,
) -> dict:
    """Run (or resume) a campaign; returns its summary (also written to ``DIR/summary.json``).
    ``tls``: ``ca_file``, ``cert``, ``key`` (PEM paths) for a ``tls://`` Dask scheduler;
    ``fidelity``: a key of :data:`FIDELITIES`."""
    if scenario not in SCENARIOS:
        raise ConfigError("scenario", scenario, f"a campaign scenario: {', '.join(SCENARIOS)}")
    if not 1 <= samples <= MAX_SAMPLES:
        raise ConfigError("--samples", samples, f"an integer in 1..{MAX_SAMPLES}")
    if seed < 0:
        raise ConfigError("--seed", seed, "an integer >= 0")
    if backend not in ("local", "dask"):
        raise ConfigError("--backend", backend, "local or dask")
    if backend == "local" and (scheduler or any(tls.values() if tls else ())):
        raise ConfigError("--scheduler" if scheduler else "--tls-*", scheduler or "given",
                          "only with --backend dask (the local pool has no scheduler)")  # fmt: skip
    if backend == "dask" and scheduler and scheduler.partition("://")[0] not in ("tcp", "tls"):
        raise ConfigError("--scheduler", scheduler, "a Dask scheduler address, tls://HOST:PORT "
                          "or tcp://HOST:PORT")  # fmt: skip
    if backend == "dask" and not scheduler:
        raise ConfigError(
            "--scheduler", scheduler, "a Dask scheduler address, tls://HOST:PORT or tcp://HOST:PORT"
        )
    if backend == "dask" and scheduler:
        _security(scheduler, tls)  # the certificates, checked before any work
    workers = workers if workers is not None else (os.cpu_count() or 1)
    if not 1 <= workers <= MAX_WORKERS:
        raise ConfigError("--workers", workers, f"an integer in 1..{MAX_WORKERS} (processes)")
    if fidelity not in FIDELITIES:
        raise ConfigError("--fidelity", fidelity, f"one of {', '.join(FIDELITIES)}")
    user_sets = tuple(sets)
    sets = FIDELITIES[fidelity] + user_sets  # the user's --set win
    from ..runner.run import build_config

    base = build_config(scenario, sets=list(sets))  # validate before any work
    if fidelity != "exact" and base.robot == "arm":
        _check_validated(scenario, fidelity, base, vary)
    all_samples = draw_samples(samples, seed, vary, base.population.ranges())
    out = Path(out)
    check_out_folder(out, replaced=False)  # a campaign grows in its folder (resumable)
    if out.is_dir() and not (out / "campaign.json").exists():
        others = sorted(set(os.listdir(out)) - CAMPAIGN_FILES)
        if others:
            raise ConfigError("--out", str(out), f"a new or empty folder, or a campaign's (it "
                              f"holds {first_names(others)} and no campaign.json)")  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    manifest = {
        "scenario": scenario,
        "samples": samples,
        "seed": seed,
        "vary": list(vary),
        "sets": list(user_sets),
        "fidelity": fidelity,
    }
    if not pfl:  # rows without their PFL table (a campaign's manifest says so)
        manifest["pfl"] = False
    rows_path = out / "rows.jsonl"
    for path in (rows_path, out / "campaign.json", out / "summary.json", out / "envelope.png"):
        refuse_link(path, "--out")
    with _lock(out):
        _check_manifest(out, manifest, rows_path)
        previous = _previous_manifest(out)
        if "fidelity_check" in previous:  # a resumed campaign keeps the fidelity it chose
            manifest["fidelity_check"] = previous["fidelity_check"]
        else:
            manifest["fidelity_check"] = check_fidelity(scenario, fidelity, user_sets,
                                                        all_samples, base)  # fmt: skip
        used = manifest["fidelity_check"]["used"]
        if used != fidelity:
            import warnings

            from ..errors import FidelityWarning

            gaps = manifest["fidelity_check"]["differences"]
            first = next(iter(gaps.items()))
            warnings.warn(
                f"--fidelity {fidelity} disagrees with exact on this robot ({len(gaps)} of "
                f"{manifest['fidelity_check']['samples']} seeded samples; #{first[0]}: "
                f"{'; '.join(first[1])}): the campaign runs at exact",
                FidelityWarning,
                stacklevel=2,
            )
            sets = FIDELITIES[used] + user_sets
        from ..io.provenance import provenance, read_files

        made = provenance(read_files(base))
        # what made this campaign (not compared on a resume: the last start's)
        write_atomic(out / "campaign.json",
                     json.dumps({**manifest, "provenance": made}, indent=2) + "\n")  # fmt: skip
        repair_rows(rows_path)
        done = read_rows(rows_path)
        todo = [s for s in all_samples if s.index not in done]
        started = time.perf_counter()
        if progress:
            progress(len(done), samples)
        fd = os.open(rows_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        _PARENT_FDS.add(fd)
        try:
            if backend == "local":
                _run_local(scenario, sets, todo, workers, fd, progress, len(done), samples, pfl)
            else:
                _run_dask(scenario, sets, todo, scheduler, tls, fd, progress, len(done), samples,
                          pfl)  # fmt: skip
        finally:
            _PARENT_FDS.discard(fd)
            os.close(fd)
        elapsed = time.perf_counter() - started
        rows = read_rows(rows_path)
        summary = summarise(rows, scenario, sets, out, seed, samples)
        summary.update(
            {
                "computed_now": len(todo),
                "wall_time_s": round(elapsed, 2),
                "runs_per_minute": round(60 * len(todo) / elapsed, 1) if todo else None,
                "backend": backend,
                "workers": workers,
                "fidelity": used,
                "fidelity_requested": fidelity,
                "provenance": made,
            }
        )
        write_atomic(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary
