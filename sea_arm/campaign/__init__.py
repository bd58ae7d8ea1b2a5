"""Safety campaigns: a population of people, each a seeded run, resumable rows, a summary and its
worst cases, on a local pool or a Dask cluster."""

from .backends import DASK_WORKER_ENV, DASK_WORKER_SETTINGS
from .rows import CampaignStoppedError, read_rows
from .run import run_campaign
from .samples import (
    CRITERIA,
    FIDELITIES,
    VARIATIONS,
    Sample,
    World,
    draw_samples,
    handshake_config,
    run_sample,
    sample_config,
)
from .summary import summarise

__all__ = [
    "CRITERIA",
    "CampaignStoppedError",
    "DASK_WORKER_ENV",
    "DASK_WORKER_SETTINGS",
    "FIDELITIES",
    "Sample",
    "VARIATIONS",
    "World",
    "draw_samples",
    "handshake_config",
    "read_rows",
    "run_campaign",
    "run_sample",
    "sample_config",
    "summarise",
]
