"""Safety campaigns: ``sea-arm campaign handshake --samples N --seed S --out DIR``.

Each sample is one person (:mod:`sea_arm.population`) and, with ``--vary``, parameter variations
from the distributions in :data:`VARIATIONS`, drawn from ``(seed, index)`` alone: the same seed
gives the same samples and the same rows whatever the backend and the worker count. Each finished
run is appended at once to ``DIR/rows.jsonl`` (one JSON object a line, flushed and synced):
an interrupted campaign keeps every finished row, and running the same command again computes
only the missing samples. A run that raises is recorded as a failure with its error.

Backends: ``local`` (a process pool over the cores; each worker process reuses one PyBullet world
between samples, restoring its state instead of reloading) and ``dask`` (the same function on a
Dask distributed cluster, ``--scheduler tcp://HOST:PORT``; ``pip install 'sea-arm[dask]'``).
"""

from __future__ import annotations

import json
import os
import time
import traceback
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .config import CONTROLLER_MODES, Config, merge
from .errors import ConfigError
from .population import RANGES, Person, peak_servo_load, verdict
from .runner import _jsonable

SCENARIOS = ("handshake",)  # campaigns draw people for these scenarios
# documented variations (uniform unless a list of choices), drawn with --vary NAME
VARIATIONS = {
    "tau0_scale": (0.7, 1.4),  # x every SEA's threshold
    "ks_scale": (0.8, 1.25),  # x every spring's stiffness (printing tolerance and TPU batch)
    "damping_scale": (0.5, 2.0),  # x every spring's damping (the paper gives no value)
    "controller_mode": list(CONTROLLER_MODES),
    # the hardware differs from what the estimator and controller believe (plant.*)
    "plant_ks_scale": (0.8, 1.25),  # a printed spring 20 % soft to 25 % stiff
    "plant_damping_scale": (0.5, 2.0),
    "plant_servo_torque_scale": (0.85, 1.1),  # unit spread and supply sag of the torque cap
    "plant_mass_scale": (0.9, 1.1),  # printed parts' mass tolerance
    "plant_payload_kg": (0.0, 0.2),  # a light object in the hand
}
ROW_METRICS = (
    "peak_contact_force_n",
    "peak_servo_torque_nm",
    "servo_overload",
    "peak_spring_deflection_deg",
    "false_switches",
    "switch_count",
    "recovery_time_s",
    "time_in_compensation_s",
    "hand_position_error_m",
    "any_nan",
)
CRITERIA = (
    "servo overload",
    "spring beyond its design deflection",
    "contact force over the ISO/TS 15066 limit",
    "no return to the gesture",
    "false switches",
    "NaN",
)


@dataclass(frozen=True)
class Sample:
    index: int
    person: Person
    variation: dict

    def params(self) -> dict:
        return {**self.person.draws, "tug_force_n": list(self.person.tug_force_n), **self.variation}


def draw_samples(
    count: int,
    seed: int,
    vary: Iterable[str] = (),
    ranges: dict[str, tuple[float, float]] | None = None,
) -> list[Sample]:
    vary = list(vary)
    for name in vary:
        if name not in VARIATIONS:
            raise ConfigError("--vary", name, f"one of {', '.join(VARIATIONS)}")
    samples = []
    for k in range(count):
        rng = np.random.default_rng([seed, k])
        draws = {
            key: float(rng.uniform(low, high)) for key, (low, high) in (ranges or RANGES).items()
        }
        variation = {}
        for name in vary:  # drawn after the person: adding a variation keeps the people
            spec = VARIATIONS[name]
            variation[name] = (
                spec[int(rng.integers(len(spec)))]
                if isinstance(spec, list)
                else float(rng.uniform(*spec))
            )
        samples.append(Sample(k, Person(k, draws), variation))
    return samples


def sample_config(base: Config, sample: Sample) -> Config:
    """``base`` with the sample's person and variations."""
    layer: dict = {"scenario": sample.person.scenario_overrides(base.population.tug_kind)}
    v = sample.variation
    if "controller_mode" in v:
        layer["controller"] = {"mode": v["controller_mode"]}
    springs = {}
    for name, spring in base.springs.items():
        table = {}
        if "tau0_scale" in v:
            table["tau0_nm"] = spring.tau0_nm * v["tau0_scale"]
        if "ks_scale" in v:
            table["ks_nm_per_deg"] = spring.ks_nm_per_deg * v["ks_scale"]
        if "damping_scale" in v:
            table["damping_nm_s_per_rad"] = spring.damping_nm_s_per_rad * v["damping_scale"]
        if table:
            springs[name] = table
    if springs:
        layer["springs"] = springs
    plant = {name[len("plant_") :]: value for name, value in v.items() if name.startswith("plant_")}
    if plant:
        layer["plant"] = plant
    return merge(base, layer)


class World:
    """One worker's PyBullet world and gesture, reused between samples."""

    def __init__(self, scenario: str, sets: tuple[str, ...]):
        from .runner import build_config
        from .scenarios.social import handshake_pose, handshake_trajectory
        from .simulation import Simulation

        self.base = build_config(scenario, sets=list(sets))
        self.sim = Simulation(self.base)
        self.pose = handshake_pose(self.sim, self.base.scenario)  # the IK, once
        # and the speed check, once: samples vary the people and the springs, not the moves
        self.speed_fractions = handshake_trajectory(
            self.sim, self.base.scenario, self.pose
        ).speed_fractions

    def run(self, sample: Sample) -> dict:
        from .scenarios.social import _hand_person, handshake_trajectory, simulate

        config = sample_config(self.base, sample)
        self.sim.reconfigure(config)
        # the gesture holds for this person's grip: rebuilt per sample (the IK pose is reused)
        trajectory = handshake_trajectory(
            self.sim, config.scenario, self.pose, self.speed_fractions
        )
        result = simulate(self.sim, trajectory, _hand_person, "hand", "grip")
        return result.metrics


_WORLDS: dict[tuple, World] = {}  # per worker process: built on its first sample, then reused


def run_sample(scenario: str, sets: tuple[str, ...], sample: Sample) -> dict:
    """One campaign row (never raises: a failing run is a row with its error)."""
    started = time.perf_counter()
    row = {"index": sample.index, "params": sample.params()}
    try:
        key = (scenario, tuple(sets))
        if key not in _WORLDS:
            _WORLDS[key] = World(scenario, tuple(sets))
        metrics = _WORLDS[key].run(sample)
        failures = verdict(metrics)
        row.update(
            {
                "ok": not failures,
                "failures": failures,
                "metrics": {k: metrics[k] for k in ROW_METRICS if k in metrics},
                "peak_servo_load": peak_servo_load(metrics),
                "error": None,
            }
        )
    except Exception as err:  # recorded, not dropped
        row.update(
            {
                "ok": False,
                "failures": ["error"],
                "metrics": None,
                "error": f"{type(err).__name__}: {err}",
                "traceback": traceback.format_exc(limit=5),
            }
        )
    row["wall_s"] = round(time.perf_counter() - started, 4)
    return _jsonable(row)


def read_rows(path: Path) -> dict[int, dict]:
    """Finished rows by sample index; a line cut by a kill is ignored (that sample reruns)."""
    rows = {}
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            rows[row["index"]] = row
    return rows


def _append(handle, row: dict) -> None:
    handle.write(json.dumps(row, sort_keys=True) + "\n")
    handle.flush()
    os.fsync(handle.fileno())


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
) -> dict:
    """Run (or resume) a campaign; returns its summary (also written to ``DIR/summary.json``)."""
    if scenario not in SCENARIOS:
        raise ConfigError("scenario", scenario, f"a campaign scenario: {', '.join(SCENARIOS)}")
    if samples < 1:
        raise ConfigError("--samples", samples, "an integer >= 1")
    if seed < 0:
        raise ConfigError("--seed", seed, "an integer >= 0")
    if backend not in ("local", "dask"):
        raise ConfigError("--backend", backend, "local or dask")
    if backend == "dask" and not scheduler:
        raise ConfigError("--scheduler", scheduler, "a Dask scheduler address, tcp://HOST:PORT")
    workers = workers if workers is not None else (os.cpu_count() or 1)
    if workers < 1:
        raise ConfigError("--workers", workers, "an integer >= 1")
    sets = tuple(sets)
    from .runner import build_config

    base = build_config(scenario, sets=list(sets))  # validate before any work
    all_samples = draw_samples(samples, seed, vary, base.population.ranges())
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    manifest = {
        "scenario": scenario,
        "samples": samples,
        "seed": seed,
        "vary": list(vary),
        "sets": list(sets),
    }
    manifest_path = out / "campaign.json"
    if manifest_path.exists():
        previous = json.loads(manifest_path.read_text())
        if {k: previous.get(k) for k in ("scenario", "seed", "vary", "sets")} != {
            k: manifest[k] for k in ("scenario", "seed", "vary", "sets")
        }:
            raise ConfigError(
                "--out",
                str(out),
                "a new folder, or the same campaign's (seed, "
                "scenario, --vary and --set must match to resume)",
            )
    manifest_path.write_text(json.dumps(manifest, indent=2) + "\n")
    rows_path = out / "rows.jsonl"
    done = read_rows(rows_path)
    todo = [s for s in all_samples if s.index not in done]
    started = time.perf_counter()
    with rows_path.open("a") as handle:
        if backend == "local":
            _run_local(scenario, sets, todo, workers, handle, progress, len(done), samples)
        else:
            _run_dask(scenario, sets, todo, scheduler, handle, progress, len(done), samples)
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
        }
    )
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _run_local(scenario, sets, todo, workers, handle, progress, already, total):
    if workers == 1:
        for sample in todo:
            _append(handle, run_sample(scenario, sets, sample))
            already += 1
            if progress:
                progress(already, total)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    context = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(workers, mp_context=context) as pool:
        futures = [pool.submit(run_sample, scenario, sets, s) for s in todo]
        for future in as_completed(futures):
            _append(handle, future.result())
            already += 1
            if progress:
                progress(already, total)


def _run_dask(scenario, sets, todo, scheduler, handle, progress, already, total):
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise ConfigError("--backend", "dask", "pip install 'sea-arm[dask]' first") from None
    with Client(scheduler, timeout="20s") as client:
        futures = client.map(
            run_sample, [scenario] * len(todo), [sets] * len(todo), todo, pure=False
        )
        for future in as_completed(futures):
            _append(handle, future.result())
            already += 1
            if progress:
                progress(already, total)


def summarise(rows: dict[int, dict], scenario, sets, out: Path, seed, samples) -> dict:
    """Pass rates per criterion, the worst cases (with the command that replays each), and
    the safety-envelope figure."""
    ordered = [rows[k] for k in sorted(rows)]
    finished = [r for r in ordered if r.get("error") is None]
    n = len(ordered)
    pass_rate = {}  # over every row: a run that raised passes no criterion
    for criterion in CRITERIA:
        failing = sum(
            any(
                f.startswith(criterion)
                or (criterion == "spring beyond its design deflection" and "spring beyond" in f)
                for f in r["failures"]
            )
            for r in finished
        )
        pass_rate[criterion] = (len(finished) - failing) / n if n else None
    worst = sorted(finished, key=lambda r: -r["peak_servo_load"])[:5]
    worst_cases = []
    for row in worst:
        command = _replay_command(scenario, sets, row, out)
        worst_cases.append(
            {
                "index": row["index"],
                "peak_servo_load": row["peak_servo_load"],
                "failures": row["failures"],
                "replay": command,
            }
        )
    summary = {
        "scenario": scenario,
        "seed": seed,
        "samples": samples,
        "rows": n,
        "errors": sum(1 for r in ordered if r.get("error") is not None),
        "safe": sum(1 for r in finished if r["ok"]),
        "pass_rate": pass_rate,
        "worst_cases": worst_cases,
    }
    if finished:
        _envelope_figure(finished, out / "envelope.png")
    return summary


def _replay_command(scenario, sets, row, out: Path) -> str:
    """Write the sample's configuration as a TOML file and return the command that replays it
    alone (with its replay.html)."""
    import tomli_w

    from .runner import build_config

    p = row["params"]
    person = Person(row["index"], {k: p[k] for k in RANGES})
    sample = Sample(row["index"], person, {k: p[k] for k in VARIATIONS if k in p})
    config = sample_config(build_config(scenario, sets=list(sets)), sample)
    from .config import to_dict

    stem = f"sample_{row['index']}"
    path = out / "worst" / f"{stem}.toml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(tomli_w.dumps(to_dict(config)))
    return f"sea-arm run {scenario} --config {path} --out {out / 'worst' / stem}"


def _envelope_figure(rows, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    modes = sorted({r["params"].get("controller_mode", "sea-hybrid") for r in rows})
    for mode in modes:
        chosen = [r for r in rows if r["params"].get("controller_mode", "sea-hybrid") == mode]
        tug = [r["params"]["tug_magnitude_n"] for r in chosen]
        ax1.scatter(tug, [r["peak_servo_load"] for r in chosen], s=12, label=mode)
        ax2.scatter(tug, [r["metrics"]["peak_contact_force_n"] for r in chosen], s=12, label=mode)
    ax1.axhline(1.0, color="k", lw=0.8, ls="--", label="servo maximum torque")
    ax1.set_xlabel("tug force [N]")
    ax1.set_ylabel("peak servo torque / maximum [-]")
    ax2.set_xlabel("tug force [N]")
    ax2.set_ylabel("peak contact force [N]")
    ax2.set_title("ISO/TS 15066 hand limit: 140 N", fontsize=9)
    for ax in (ax1, ax2):
        ax.legend(fontsize=8)
    fig.suptitle(f"Safety envelope over {len(rows)} people")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
