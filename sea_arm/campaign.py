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

import contextlib
import fcntl
import json
import math
import os
import shlex
import signal
import time
import traceback
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .config import CONTROLLER_MODES, Config, merge
from .errors import ConfigError, SeaArmError
from .outputs import check_out_folder, first_names, refuse_link, write_atomic
from .population import RANGES, Person, peak_servo_load, verdict
from .runner import _jsonable

MAX_SAMPLES = 10_000_000  # people in one campaign (its rows.jsonl: about 10 GB)
MAX_WORKERS = 256  # processes of the local pool
# what a campaign writes in its folder (anything else there is someone else's)
CAMPAIGN_FILES = {"campaign.json", "rows.jsonl", "summary.json", "envelope.png", "worst", ".lock"}
SCENARIOS = ("handshake",)  # campaigns draw people for these scenarios
# How exactly each sample is simulated (``--fidelity``), as settings laid under ``--set``:
# - exact: the reference model, physics at 1 kHz;
# - fast: physics at 500 Hz (five steps per 100 Hz controller period; the explicit servo model
#   stays stable there because every servo joint carries its reflected rotor inertia), and the
#   run ends once the arm has settled in the rest for 0.3 s (SettleStop: longer than half a
#   period of the arm's ~2 Hz ringing on its springs, so a later extreme of either sign is
#   smaller than one already seen, but for a holding servo's encoder flipping a count: a rigid
#   servo's peak torque can be a count or two of its P loop lower). Validated against exact
#   over 200 seeded people of the default population, tugs included (tests/test_fidelity.py):
#   identical verdicts; each servo's peak torque within 3 % of its cap, each spring's peak
#   deflection within 3 %, the peak contact force within 3 % or 0.2 N. (400 Hz misses these:
#   deflections 3.4 % off, contact force 8.8 %; 300 Hz more.) Outside the default population
#   and arm a fast campaign warns.
FIDELITIES: dict[str, tuple[str, ...]] = {
    "exact": (),
    "fast": ("physics.rate_hz=500", "scenario.settle_stop_s=0.3"),
}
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
    "servo_at_cap_s",
    "peak_spring_deflection_deg",
    "false_switches",
    "switch_count",
    "recovery_time_s",
    "observed_after_release_s",
    "time_in_compensation_s",
    "hand_position_error_m",
    "any_nan",
    "simulated_s",
)
CRITERIA = (
    "servo overload",
    "spring beyond its design deflection",
    "contact force over the ISO/TS 15066 limit",
    "no return to the gesture",
    "false switches",
    "NaN in the log",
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
    """One worker's PyBullet world and gesture, reused between samples.

    Every sample's run starts with the same reach and pre-contact hold (the people differ from
    the grip on; the arm, controller and plant only with ``--vary``): that prefix is simulated
    once per arm configuration and each sample continues from a snapshot of it
    (:meth:`Simulation.save`), bit for bit the run it would have been from the start
    (tests/test_fidelity.py)."""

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
        self._prefix: tuple[Config, int, object] | None = None  # (arm config, steps, snapshot)

    def run(self, sample: Sample) -> dict:
        from .scenarios.social import (
            _hand_person,
            finish,
            gesture_steps,
            handshake_trajectory,
            settle_stop,
            start,
        )

        config = sample_config(self.base, sample)
        sim = self.sim
        # the gesture holds for this person's grip: rebuilt per sample (the IK pose is reused)
        trajectory = handshake_trajectory(sim, config.scenario, self.pose, self.speed_fractions)
        if sample.variation:  # another arm every sample: no prefix to share
            sim.reconfigure(config)
            recorder, done = start(sim, trajectory, _hand_person), 0
        else:
            recorder, done = self._continue_prefix(config, trajectory)
        sim.config = sim.robot.config = config
        sim.loads = [_hand_person(sim, config.scenario, trajectory)]
        sim.run_steps(
            gesture_steps(sim, trajectory) - done,
            trajectory,
            recorder,
            settle_stop(sim, trajectory),
        )
        return finish(sim, trajectory, recorder, "hand", "grip").metrics

    def _continue_prefix(self, config: Config, trajectory):
        """The world restored to the end of the shared prefix (simulated first if this arm
        configuration has none yet); returns the log so far and its physics steps."""
        from .scenarios.social import _hand_person, start

        sim = self.sim
        arm = replace(config, scenario=self.base.scenario)  # everything but the person
        if self._prefix is None or self._prefix[0] != arm:
            if self._prefix is not None:
                sim.forget(self._prefix[2])
                self._prefix = None
            sim.reconfigure(config)
            recorder = start(sim, trajectory, _hand_person)
            period = sim.robot.control_period_steps
            # whole controller periods that end a period before the grip
            steps = period * (int(trajectory.marks["grip"] / sim.robot.dt_control) - 1)
            sim.run_steps(steps, trajectory, recorder)
            self._prefix = (arm, steps, sim.save(recorder))
        _, steps, snapshot = self._prefix
        return sim.restore(snapshot), steps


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
    from .runner import build_config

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
    out.mkdir(exist_ok=True)
    manifest = {
        "scenario": scenario,
        "samples": samples,
        "seed": seed,
        "vary": list(vary),
        "sets": list(user_sets),
        "fidelity": fidelity,
    }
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

            from .errors import FidelityWarning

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
        write_atomic(out / "campaign.json", json.dumps(manifest, indent=2) + "\n")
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
                _run_local(scenario, sets, todo, workers, fd, progress, len(done), samples)
            else:
                _run_dask(scenario, sets, todo, scheduler, tls, fd, progress, len(done), samples)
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
            }
        )
        write_atomic(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


# the fast-vs-exact tolerances of tests/test_fidelity.py, applied to another robot's handful
FIDELITY_SERVO_TOL = 0.03  # of the servo's cap
FIDELITY_DEFLECTION_TOL = 0.03  # relative
FIDELITY_FORCE_TOL, FIDELITY_FORCE_FLOOR_N = 0.03, 0.2  # relative, or 0.2 N
FIDELITY_CHECK_SAMPLES = 6  # people of the campaign's own seed and population


def fidelity_differences(exact: dict, fast: dict, caps: dict[str, float]) -> list[str]:
    """Where a fast row leaves an exact row's tolerances (empty: it agrees): the verdict, each
    servo's peak torque (of its cap), each spring's peak deflection, the peak contact force."""
    out = []
    if exact["failures"] != fast["failures"]:
        out.append(f"verdict {exact['failures']} vs {fast['failures']}")
    if exact["metrics"] is None or fast["metrics"] is None:
        return out + ([] if exact["metrics"] is fast["metrics"] else ["an error"])
    e, f = exact["metrics"], fast["metrics"]
    for joint, torque in e["peak_servo_torque_nm"].items():
        gap = abs(f["peak_servo_torque_nm"][joint] - torque) / caps[joint]
        if gap > FIDELITY_SERVO_TOL:
            out.append(f"{joint} servo peak {gap:.1%} of its cap apart")
    for joint, peak in e["peak_spring_deflection_deg"].items():
        other = f["peak_spring_deflection_deg"][joint]
        if abs(other - peak) > FIDELITY_DEFLECTION_TOL * abs(peak):
            out.append(f"{joint} deflection {other:.2f} vs {peak:.2f} deg")
    force, other = e["peak_contact_force_n"], f["peak_contact_force_n"]
    if abs(other - force) > max(FIDELITY_FORCE_TOL * force, FIDELITY_FORCE_FLOOR_N):
        out.append(f"contact force {other:.2f} vs {force:.2f} N")
    return out


def check_fidelity(scenario, fidelity, user_sets, samples_drawn, base: Config) -> dict:
    """On a robot the fast fidelity was not validated on (any but the built-in arm): run a
    seeded handful of the campaign's own samples at both fidelities and keep ``fidelity`` only
    where every pair agrees within the tolerances of tests/test_fidelity.py. Returns the
    outcome for the manifest (``used``: the fidelity the campaign runs at)."""
    if fidelity == "exact" or base.robot == "arm":
        return {"requested": fidelity, "used": fidelity, "checked": False}
    caps = {name: servo.max_torque_nm for name, servo in base.servos.items()}
    handful = samples_drawn[:FIDELITY_CHECK_SAMPLES]
    exact_sets = tuple(user_sets)
    fast_sets = FIDELITIES[fidelity] + tuple(user_sets)
    differences = {}
    for sample in handful:
        found = fidelity_differences(run_sample(scenario, exact_sets, sample),
                                     run_sample(scenario, fast_sets, sample), caps)  # fmt: skip
        if found:
            differences[str(sample.index)] = found
    used = "exact" if differences else fidelity
    return {"requested": fidelity, "used": used, "checked": True, "samples": len(handful),
            "differences": differences}  # fmt: skip


def _check_validated(scenario: str, fidelity: str, base: Config, vary) -> None:
    """A warning when a campaign at ``fidelity`` leaves what tests/test_fidelity.py validated it
    on: the default population and arm (``--vary`` and ``--set`` change them)."""
    import dataclasses
    import warnings

    from .errors import FidelityWarning
    from .runner import build_config

    validated = build_config(scenario, sets=list(FIDELITIES[fidelity]))
    changed = [
        f.name
        for f in dataclasses.fields(base)
        if getattr(base, f.name) != getattr(validated, f.name)
    ]
    changed += [f"--vary {name}" for name in vary]
    if changed:
        warnings.warn(
            f"--fidelity {fidelity} was validated against exact on the default population and "
            f"arm; this campaign changes {', '.join(changed)}: its verdicts and peaks are not "
            "validated (with tugs to 12 N the verdicts matched, but one servo peak in 200 came "
            "out 37 % of its cap below exact, near the deflection guard): quote --fidelity "
            "exact numbers",
            FidelityWarning,
            stacklevel=3,
        )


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


CRASH_RETRIES = 2  # a sample whose worker process dies is run again alone this many times
DASK_CONNECT_TIMEOUT_S = 20.0  # a scheduler that does not answer this soon is unreachable [s]


_PARENT_FDS: set[int] = set()  # the campaign's lock and rows files, closed in forked workers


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


def _pool_sample(marks: str, scenario: str, sets: tuple[str, ...], sample: Sample) -> dict:
    """:func:`run_sample` in a pool worker, leaving a mark while it runs: if the worker dies,
    the marks left say which samples were running."""
    mark = Path(marks) / str(sample.index)
    mark.touch()
    row = run_sample(scenario, sets, sample)
    mark.unlink()
    return row


def _run_local(scenario, sets, todo, workers, fd, progress, already, total):
    def record(row):
        nonlocal already
        _append(fd, row)
        already += 1
        if progress:
            progress(already, total)

    if workers == 1:
        for sample in todo:
            record(run_sample(scenario, sets, sample))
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
                futures = {pool.submit(_pool_sample, marks, scenario, sets, s): s for s in batch}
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

    from .errors import DaskWorkerWarning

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


def _run_dask(scenario, sets, todo, scheduler, tls, fd, progress, already, total):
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
            run_sample, [scenario] * len(todo), [sets] * len(todo), todo, pure=False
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
    by_joint = {}  # the population's extremes per joint, named as the robot names them
    from .runner import build_config

    base = build_config(scenario, sets=list(sets))  # the nominal caps and design deflections
    caps = {name: servo.max_torque_nm for name, servo in base.servos.items()}
    designs = {name: spring.design_deflection_deg for name, spring in base.springs.items()}
    worst_cases, failing_count = _worst_cases(finished, scenario, sets, out, designs)
    for row in finished:
        m = row["metrics"]
        for joint, torque in m["peak_servo_torque_nm"].items():
            entry = by_joint.setdefault(joint, {"peak_servo_load": 0.0, "overloads": 0})
            if caps.get(joint):
                entry["peak_servo_load"] = max(entry["peak_servo_load"], torque / caps[joint])
            entry["overloads"] += bool(m["servo_overload"].get(joint))
        for joint, deflection in m["peak_spring_deflection_deg"].items():
            entry = by_joint.setdefault(joint, {"peak_servo_load": 0.0, "overloads": 0})
            design = designs.get(joint)
            entry["peak_deflection_deg"] = max(entry.get("peak_deflection_deg", 0.0), deflection)
            entry["design_deflection_deg"] = design
            entry["past_design"] = entry.get("past_design", 0) + bool(
                design is not None and deflection > design
            )
    summary = {
        "scenario": scenario,
        "seed": seed,
        "samples": samples,
        "rows": n,
        "by_joint": by_joint,
        "errors": sum(1 for r in ordered if r.get("error") is not None),
        "safe": sum(1 for r in finished if r["ok"]),
        "pass_rate": pass_rate,
        "failing": failing_count,
        # every failing run first (up to LISTED_FAILURES, by criterion, then margin), then the
        # closest calls to each criterion's bound (CLOSEST_CALLS each); each with its replay
        "worst_cases": worst_cases,
    }
    if finished:
        _envelope_figure(finished, out / "envelope.png")
    return summary


LISTED_FAILURES = 50  # failing runs listed (and given a replay file) in a summary
CLOSEST_CALLS = 3  # passing runs listed per criterion, closest to its bound first


def margins(row: dict, designs: dict[str, float]) -> dict[str, float]:
    """A row's margin to each criterion's bound with a measure, as a share of the bound (1: far
    inside, 0: at it, < 0: past it): the servos' time at the cap against the overload rule's
    OVERLOAD_MIN_S (a row without it: its peak load), each spring's peak against its design
    deflection (``designs``, by SEA name), the peak contact force against the hand's ISO/TS 15066
    quasi-static limit."""
    from .safety import ISO_QUASI_STATIC_N, OVERLOAD_MIN_S

    m = row["metrics"]
    out = {}
    at_cap = m.get("servo_at_cap_s")
    if at_cap:
        out["servo overload"] = 1.0 - max(at_cap.values()) / OVERLOAD_MIN_S
    else:
        overload = any(m["servo_overload"].values())
        out["servo overload"] = -1.0 if overload else 1.0 - row["peak_servo_load"]
    peaks = m["peak_spring_deflection_deg"]
    if peaks:
        shares = [peak / designs[name] for name, peak in peaks.items()]
        out["spring beyond its design deflection"] = 1.0 - max(shares)
    out["contact force over the ISO/TS 15066 limit"] = (
        1.0 - m["peak_contact_force_n"] / ISO_QUASI_STATIC_N["hand"]
    )
    return out


def _criterion_of(failure: str) -> str:
    for criterion in CRITERIA:
        if failure.startswith(criterion) or (
            criterion == "spring beyond its design deflection" and "spring beyond" in failure
        ):
            return criterion
    return failure


def _worst_cases(finished: list[dict], scenario, sets, out: Path, designs) -> tuple[list, int]:
    """Every failing run first, by criterion (CRITERIA's order) and then margin (furthest past
    the bound first); then, per criterion with a measure, the CLOSEST_CALLS passing runs nearest
    its bound. Each entry: index, kind, criterion, margin, failures, peak load, replay."""
    order = {c: k for k, c in enumerate(CRITERIA)}
    failing, passing = [], []
    for row in finished:
        row_margins = margins(row, designs)
        if row["failures"]:
            criterion = min((_criterion_of(f) for f in row["failures"]),
                            key=lambda c: order.get(c, len(order)))  # fmt: skip
            failing.append((order.get(criterion, len(order)), row_margins.get(criterion, -1.0),
                            criterion, row, row_margins))  # fmt: skip
        else:
            passing.append((row, row_margins))
    failing.sort(key=lambda item: (item[0], item[1], item[3]["index"]))
    cases = []

    def case(kind, criterion, margin, row):
        cases.append({
            "index": row["index"], "kind": kind, "criterion": criterion,
            "margin": None if margin is None else round(float(margin), 4),
            "failures": row["failures"], "peak_servo_load": row["peak_servo_load"],
            "replay": _replay_command(scenario, sets, row, out),
        })  # fmt: skip

    for _, margin, criterion, row, _ in failing[:LISTED_FAILURES]:
        case("failure", criterion, margin, row)
    for criterion in CRITERIA:
        ranked = sorted((m[criterion], row["index"], row) for row, m in passing
                        if criterion in m)  # fmt: skip
        for margin, _, row in ranked[:CLOSEST_CALLS]:
            case("closest call", criterion, margin, row)
    return cases, len(failing)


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
    refuse_link(path.parent, "--out")
    path.parent.mkdir(exist_ok=True)
    write_atomic(path, tomli_w.dumps(to_dict(config)))
    return shlex.join(
        ["sea-arm", "run", scenario, "--config", str(path), "--out", str(out / "worst" / stem)]
    )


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
    failing = [r for r in rows if r["failures"]]
    touched = [r for r in rows if not r["failures"] and r["peak_servo_load"] >= 0.999]
    for ax, value in ((ax1, lambda r: r["peak_servo_load"]),
                      (ax2, lambda r: r["metrics"]["peak_contact_force_n"])):  # fmt: skip
        if touched:
            ax.scatter([r["params"]["tug_magnitude_n"] for r in touched],
                       [value(r) for r in touched], s=40, facecolors="none",
                       edgecolors="tab:orange", lw=1.0,
                       label=f"touched the cap < 20 ms ({len(touched)})")  # fmt: skip
        if failing:
            ax.scatter([r["params"]["tug_magnitude_n"] for r in failing],
                       [value(r) for r in failing], s=55, marker="x", color="tab:red", lw=1.6,
                       label=f"failing ({len(failing)}): listed first in summary.json")  # fmt: skip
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
