"""Where a campaign's samples run: a local process pool (a crashed worker's sample is run again
alone) or a Dask distributed cluster (its security, its workers' settings)."""

from __future__ import annotations

import contextlib
import math
import os
import signal
from pathlib import Path

from ..errors import ConfigError
from ..runner.run import _jsonable
from .rows import _PARENT_FDS, CampaignStoppedError, _append
from .samples import Sample, run_sample

CRASH_RETRIES = 2  # a sample whose worker process dies is run again alone this many times
DASK_CONNECT_TIMEOUT_S = 20.0  # a scheduler that does not answer this soon is unreachable [s]


def _worker_init() -> None:
    """In each pool worker: the parent's lock and rows files are closed (the lock is the parent's
    alone), Ctrl-C is the parent's to handle (it stops the pool), and the worker dies with its
    parent however the parent dies (Linux ``PR_SET_PDEATHSIG``)."""
    for fd in _PARENT_FDS:
        with contextlib.suppress(OSError):
            os.close(fd)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    with contextlib.suppress(Exception):
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        if os.getppid() == 1:  # the parent died before prctl took effect
            os._exit(1)


def _crash_row(sample: Sample, attempts: int) -> dict:
    return _jsonable(
        {
            "index": sample.index,
            "params": sample.params(),
            "ok": False,
            "failures": ["error"],
            "metrics": None,
            "error": f"worker process died running this sample ({attempts} attempts)",
            "wall_s": 0.0,
        }
    )


def _stop_pool(pool) -> None:
    """Stop a process pool now: cancel what is queued, kill the workers."""
    processes = list(getattr(pool, "_processes", {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        with contextlib.suppress(Exception):
            process.kill()
    for process in processes:
        with contextlib.suppress(Exception):
            process.join(timeout=1.0)


def _pool_sample(marks: str, scenario: str, sets: tuple[str, ...], sample: Sample,
                 pfl: bool = True) -> dict:  # fmt: skip
    """:func:`run_sample` in a pool worker, leaving a mark while it runs: if the worker dies,
    the marks left say which samples were running."""
    mark = Path(marks) / str(sample.index)
    mark.touch()
    row = run_sample(scenario, sets, sample, pfl)
    mark.unlink()
    return row


def _run_local(scenario, sets, todo, workers, fd, progress, already, total, pfl=True):
    def record(row):
        nonlocal already
        _append(fd, row)
        already += 1
        if progress:
            progress(already, total)

    if workers == 1:
        for sample in todo:
            record(run_sample(scenario, sets, sample, pfl))
        return
    import multiprocessing
    import tempfile
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    context = multiprocessing.get_context("fork")
    pending = {s.index: s for s in todo}
    crashes: dict[int, int] = {}
    broken_pools = 0
    with tempfile.TemporaryDirectory(prefix="sea-arm-running-") as marks:
        while pending:
            # a sample that was running when a worker died goes alone, until it passes or has
            # crashed its worker CRASH_RETRIES + 1 times (then it is an error row)
            suspects = [s for s in pending.values() if crashes.get(s.index)]
            batch = suspects[:1] if suspects else list(pending.values())
            pool = ProcessPoolExecutor(
                1 if suspects else workers, mp_context=context, initializer=_worker_init
            )
            try:
                futures = {pool.submit(_pool_sample, marks, scenario, sets, s, pfl): s
                           for s in batch}  # fmt: skip
                for future in as_completed(futures):
                    row = future.result()
                    del pending[futures[future].index]
                    record(row)
            except BrokenProcessPool:
                running = list(Path(marks).iterdir())
                if not running:  # died outside any sample (start-up, memory): not a sample's
                    broken_pools += 1
                    if broken_pools > CRASH_RETRIES:
                        raise CampaignStoppedError(
                            "the worker processes keep dying outside any sample; every finished "
                            "row is kept: try --workers 1, then run the same command to resume"
                        ) from None
                for mark in running:
                    index = int(mark.name)
                    mark.unlink()
                    if index not in pending:
                        continue
                    crashes[index] = crashes.get(index, 0) + 1
                    if crashes[index] > CRASH_RETRIES:
                        record(_crash_row(pending.pop(index), crashes[index]))
            except BaseException:  # Ctrl-C, SIGTERM, a full disk: stop now, keep the rows
                _stop_pool(pool)
                raise
            finally:
                pool.shutdown(wait=False, cancel_futures=True)


def _security(scheduler: str, tls: dict | None) -> dict:
    """``Client`` keyword arguments: a ``tls://`` scheduler needs the CA and this client's
    certificate and key (distributed's :class:`~distributed.security.Security`)."""
    tls = {k: v for k, v in (tls or {}).items() if v}
    if not scheduler.startswith("tls://"):
        if tls:
            raise ConfigError("--scheduler", scheduler, "a tls://HOST:PORT address with --tls-*")
        return {}
    missing = [k for k in ("ca_file", "cert", "key") if k not in tls]
    if missing:
        raise ConfigError(
            "--scheduler", scheduler, "with --tls-ca-file, --tls-cert and --tls-key "
            f"(missing: {', '.join('--tls-' + m.replace('_', '-') for m in missing)})"
        )  # fmt: skip
    for name, path in tls.items():
        if not Path(path).is_file():
            raise ConfigError(f"--tls-{name.replace('_', '-')}", path, "an existing PEM file")
    from distributed.security import Security

    security = Security(
        tls_ca_file=tls["ca_file"],
        tls_client_cert=tls["cert"],
        tls_client_key=tls["key"],
        require_encryption=True,
    )
    return {"security": security}


# Dask worker settings for a CPU-bound campaign: a worker samples a statistical profile of its
# tasks every 10 ms and checks its event loop every 20 ms by default, and those callbacks take the
# GIL from the sample: 15-25 % slower samples on the 2-core development VM (a plain Python loop
# too). Once a second costs nothing measurable. As environment variables of the workers:
DASK_WORKER_SETTINGS = {
    "distributed.worker.profile.interval": "1s",
    "distributed.worker.profile.cycle": "10s",
    "distributed.admin.tick.interval": "1s",
}
DASK_WORKER_ENV = " ".join(
    f"DASK_{key.upper().replace('.', '__').replace('-', '_')}={value}"
    for key, value in DASK_WORKER_SETTINGS.items()
)
BUSY_PROFILE_MS = 100.0  # a worker profiling more often than this gets the warning


def _profile_interval_ms(dask_worker) -> float:
    callback = dask_worker.periodic_callbacks.get("profile")
    return float(callback.callback_time) if callback is not None else math.inf


def _check_workers(client) -> None:
    """A warning when the cluster's workers profile their tasks often (DASK_WORKER_SETTINGS)."""
    import warnings

    from ..errors import DaskWorkerWarning

    try:
        intervals = client.run(_profile_interval_ms)
    except Exception:  # an old or restricted cluster: nothing to say
        return
    busy = [w for w, ms in intervals.items() if ms < BUSY_PROFILE_MS]
    if busy:
        warnings.warn(
            f"{len(busy)} of the {len(intervals)} Dask workers profile their tasks every "
            f"{min(intervals[w] for w in busy):g} ms, which slows this campaign by 15-25 %: "
            f"start them with {DASK_WORKER_ENV}",
            DaskWorkerWarning,
            stacklevel=3,
        )


def _run_dask(scenario, sets, todo, scheduler, tls, fd, progress, already, total, pfl=True):
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise ConfigError("--backend", "dask", "pip install 'sea-arm[dask]' first") from None
    try:
        client = Client(scheduler, timeout=DASK_CONNECT_TIMEOUT_S, **_security(scheduler, tls))
    except (OSError, TimeoutError) as err:
        raise CampaignStoppedError(
            f"cannot reach the Dask scheduler at {scheduler} ({type(err).__name__}); every "
            "finished row is kept: start the scheduler and run the same command again"
        ) from None
    try:
        futures = client.map(
            run_sample,
            [scenario] * len(todo),
            [sets] * len(todo),
            todo,
            [pfl] * len(todo),
            pure=False,
        )
        checked = False
        for future in as_completed(futures):
            _append(fd, future.result())
            if not checked:  # once a worker has done a sample (they join when they can)
                _check_workers(client)
                checked = True
            already += 1
            if progress:
                progress(already, total)
    except CampaignStoppedError:
        raise
    except Exception as err:  # scheduler lost, futures cancelled, worker gone for good
        raise CampaignStoppedError(
            f"the Dask scheduler at {scheduler} was lost ({type(err).__name__}); every finished "
            "row is kept: run the same command again to resume"
        ) from None
    finally:
        with contextlib.suppress(Exception):
            client.close(timeout=2)
