"""``sea-arm bench``: the cost of the closed loop against PyBullet's own step, side by side.

The three loops (raw, floor and full; the first two on one world) run on the arm URDF at the
configured physics rate (1 kHz by default), in one process, interleaved repeat by repeat so that
machine noise hits them alike; the figures are medians.

- ``raw_step_us``: ``stepSimulation`` alone (springs and servos off, default motors disabled);
- ``floor_step_us``: ``stepSimulation`` plus the two calls every closed loop makes each step
  (the actuated joints' states read, their torques written), with no model between them;
- ``full_step_us``: sensors, springs, servos, estimator and controllers (at their own rate) plus
  ``stepSimulation``: what every scenario pays per physics step;
- ``env_steps_per_s``: ``sea_arm/Handshake-v0`` steps (one controller period, 10 physics steps,
  each) per second of wall time, zero actions, median of the repeats;
- the campaign figures are medians of ``campaign_rounds`` interleaved rounds (each round runs
  every campaign once; each ratio is the median of the rounds' ratios; ``campaign_by_round``
  holds every round's figures);
- ``campaign_runs_per_min_1_worker`` / ``_2_workers``: handshake campaign throughput at the
  campaign fidelity named in ``campaign_fidelity`` (``fast``) and ``campaign_settings`` (what it
  sets), a campaign of ``campaign_samples`` people from the start of the workers (their world
  builds included) to the last row; ``campaign_exact_*`` the same at the exact fidelity (1 kHz,
  the reference), ``campaign_scaling_2_workers`` / ``campaign_exact_scaling_2_workers`` =
  2 workers / 1 worker;
- ``campaign_runs_per_min_1_worker_no_pfl``: the fast 1-worker campaign with its rows' PFL
  tables off (``campaign --no-pfl``), run next to it; ``campaign_pfl_cost`` = its rate over the
  one with them, less 1 (the share the tables cost: the target is <= 0.10);
- ``campaign_runs_per_min_2_workers_dask``: the fast campaign on a local Dask cluster of two
  one-thread worker processes with :data:`sea_arm.campaign.DASK_WORKER_SETTINGS`
  (``dask_vs_local`` = Dask / local pool, measured one after the other; the workers import
  sea-arm before the clock starts, as the pool's forked workers have it from their parent;
  absent when Dask is not installed);
- ``sample_cost_ms``: where one fast campaign sample's time goes (one worker, timers around
  each part, ``campaign_samples`` / 4 people): PyBullet's step, the actuator models and their
  peaks, the controller periods, the person's coupling, the log, the settle check, the
  snapshot restore, the metrics, and the loop and gesture (``other``);
- ``overhead_ratio`` = full / raw;
- ``realtime_factor`` = simulated time / wall time of the full loop (``realtime_factor_fast``:
  the same loop at the fast fidelity's physics rate; ``realtime_factor_ceiling``: the floor's,
  what a Python loop on this PyBullet world reaches at best);
- ``targets``: each of :data:`TARGETS` with its measured value and whether it is met (printed
  first).
"""

from __future__ import annotations

import importlib
import math
import statistics
import time
from collections.abc import Callable

import pybullet as pb

from .config.build import default_config
from .world.simulation import Simulation

# the fidelity the campaign figures are measured at (the exact one is measured beside it): the
# one a safety campaign of thousands of people runs at, validated against exact
# (tests/test_fidelity.py)
CAMPAIGN_FIDELITY = "fast"

POSE = {
    "shoulder_pitch": math.radians(40),
    "shoulder_roll": math.radians(20),
    "upper_arm_yaw": math.radians(10),
    "elbow": math.radians(60),
}


def _time_raw(sim: Simulation, steps: int) -> float:
    cid = sim.client_id
    step = pb.stepSimulation
    start = time.perf_counter()
    for _ in range(steps):
        step(physicsClientId=cid)
    return (time.perf_counter() - start) / steps * 1e6


def _time_floor(sim: Simulation, steps: int) -> float:
    """``stepSimulation`` with the two calls any closed loop on it makes each step, and nothing
    else: the actuated joints' states read, torques written (zero: no model computes them)."""
    cid, body = sim.client_id, sim.body_id
    indices = sim.robot.joint_map.indices(sim.robot.torque_joints)
    zeros = [0.0] * len(indices)
    step, read, write, mode = (
        pb.stepSimulation, pb.getJointStates, pb.setJointMotorControlArray, pb.TORQUE_CONTROL
    )  # fmt: skip
    start = time.perf_counter()
    for _ in range(steps):
        read(body, indices, physicsClientId=cid)
        write(body, indices, mode, forces=zeros, physicsClientId=cid)
        step(physicsClientId=cid)
    return (time.perf_counter() - start) / steps * 1e6


def _time_full(sim: Simulation, steps: int) -> float:
    cid = sim.client_id
    robot_step = sim.robot.step
    step = pb.stepSimulation
    refs: dict[str, float] = dict(POSE)
    start = time.perf_counter()
    for _ in range(steps):
        robot_step(refs)
        step(physicsClientId=cid)
    return (time.perf_counter() - start) / steps * 1e6


def run_benchmark(
    seconds: float = 2.0,
    repeats: int = 7,
    campaign_samples: int = 96,
    progress: Callable[[str], None] | None = None,
    campaign_rounds: int = 3,
) -> dict:
    say = progress or (lambda text: None)
    config = default_config("arm")
    raw_runs, floor_runs, full_runs = [], [], []
    say("the closed loop against PyBullet's step")
    with Simulation(config) as raw_sim, Simulation(config) as full_sim:
        raw_sim.reset(POSE)
        full_sim.reset(POSE)
        steps = round(seconds * config.physics.rate_hz)
        _time_raw(raw_sim, 200)  # warm-up
        _time_floor(raw_sim, 200)
        _time_full(full_sim, 200)
        for _ in range(repeats):
            raw_runs.append(_time_raw(raw_sim, steps))
            floor_runs.append(_time_floor(raw_sim, steps))
            full_runs.append(_time_full(full_sim, steps))
    raw, full = statistics.median(raw_runs), statistics.median(full_runs)
    floor = statistics.median(floor_runs)
    fast_config = _fast_config()
    with Simulation(fast_config) as fast_sim:
        fast_sim.reset(POSE)
        fast_steps = round(seconds * fast_config.physics.rate_hz)
        _time_full(fast_sim, 200)
        fast = statistics.median(_time_full(fast_sim, fast_steps) for _ in range(repeats))
    say("Gym env steps")
    env_rate = statistics.median(_env_steps_per_s(seconds) for _ in range(max(1, repeats // 2)))
    figures = {
        "physics_rate_hz": config.physics.rate_hz,
        "controller_rate_hz": config.controller.rate_hz,
        "repeats": repeats,
        "steps_per_repeat": steps,
        "raw_step_us": round(raw, 2),
        "full_step_us": round(full, 2),
        "floor_step_us": round(floor, 2),
        "overhead_ratio": round(full / raw, 3),
        "realtime_factor": round(1e6 / (full * config.physics.rate_hz), 1),
        "realtime_factor_ceiling": round(1e6 / (floor * config.physics.rate_hz), 1),
        "realtime_factor_fast": round(1e6 / (fast * fast_config.physics.rate_hz), 1),
        "env_steps_per_s": round(env_rate, 0),
        **_campaign_rates(campaign_samples, say, campaign_rounds),
        "sample_cost_ms": sample_cost_split(max(4, campaign_samples // 4)),
    }
    return {"targets": judge_targets(figures), **figures}


# What the loop and the campaigns are asked for (the throughput targets): key, bound, sense
TARGETS = (
    ("overhead_ratio", 2.0, "<="),
    ("realtime_factor", 50.0, ">="),
    ("campaign_runs_per_min_2_workers", 1000.0, ">="),
    ("campaign_scaling_2_workers", 1.8, ">="),
    ("dask_vs_local", 0.9, ">="),
    ("campaign_pfl_cost", 0.10, "<="),
)


def judge_targets(figures: dict) -> dict[str, dict]:
    """Each target's measured value, bound and whether it is met (``None``: not measured, e.g.
    the Dask ratio without Dask installed)."""
    out = {}
    for key, bound, sense in TARGETS:
        value = figures.get(key)
        met = None if value is None else (value <= bound if sense == "<=" else value >= bound)
        out[key] = {"value": value, "target": f"{sense} {bound:g}", "met": met}
    return out


def format_targets(targets: dict[str, dict], figures: dict) -> list[str]:
    """The targets first, one line each, with the configuration a campaign figure used."""
    lines = ["targets:"]
    for key, row in targets.items():
        verdict = {True: "met", False: "NOT met", None: "not measured"}[row["met"]]
        note = ""
        if key.startswith("campaign_") or key == "dask_vs_local":
            note = f"  ({figures.get('campaign_fidelity')}: {figures.get('campaign_settings')})"
        elif key == "realtime_factor":
            note = f"  (exact, {figures.get('physics_rate_hz'):g} Hz)"
        value = "-" if row["value"] is None else str(row["value"])
        lines.append(f"  {key:34s} {value:>8s}  {row['target']:8s} {verdict}{note}")
    return lines


def _fast_config():
    from .campaign.run import FIDELITIES
    from .config.build import merge, parse_set

    config = default_config("arm")
    for item in FIDELITIES["fast"]:
        if item.startswith("physics."):  # the loop's rate (the settle stop is a scenario's)
            config = merge(config, parse_set(item))
    return config


def _campaign_rates(samples: int, say: Callable[[str], None], rounds: int = 1) -> dict:
    """Handshake campaign runs per minute with 1 and 2 local workers (worlds built included),
    at both fidelities, and on a local Dask cluster: ``rounds`` interleaved rounds, each figure
    the median of its rounds and each ratio the median of its rounds' ratios (this VM's speed
    drifts within minutes: a ratio is only fair between campaigns run one after the other)."""
    from .campaign.run import FIDELITIES

    by_round = []
    for k in range(rounds):
        tag = f"round {k + 1} of {rounds}: " if rounds > 1 else ""
        one = {}
        # the exact campaigns first: the fast 2-worker one is then next to both its 1-worker
        # and its Dask counterparts
        for fidelity, prefix in (("exact", "campaign_exact"), (CAMPAIGN_FIDELITY, "campaign")):
            for workers in (1, 2):
                say(f"{tag}a {samples}-person campaign, {fidelity}, {workers} worker(s)")
                key = f"{prefix}_runs_per_min_{workers}_worker{'s' if workers > 1 else ''}"
                one[key] = _campaign_rate(samples, fidelity, workers=workers)
            one[f"{prefix}_scaling_2_workers"] = round(
                one[f"{prefix}_runs_per_min_2_workers"] / one[f"{prefix}_runs_per_min_1_worker"], 2
            )
        # the same fast campaign without the rows' PFL tables, next to the one with them
        say(f"{tag}a {samples}-person campaign, {CAMPAIGN_FIDELITY}, 1 worker, rows without PFL")
        one["campaign_runs_per_min_1_worker_no_pfl"] = _campaign_rate(
            samples, CAMPAIGN_FIDELITY, workers=1, pfl=False
        )
        one["campaign_pfl_cost"] = round(
            one["campaign_runs_per_min_1_worker_no_pfl"] / one["campaign_runs_per_min_1_worker"]
            - 1.0,
            3,
        )
        dask_rate = _dask_rate(samples, lambda text, tag=tag: say(tag + text))
        if dask_rate is not None:
            one["campaign_runs_per_min_2_workers_dask"] = dask_rate
            one["dask_vs_local"] = round(dask_rate / one["campaign_runs_per_min_2_workers"], 2)
        fast_first = sorted(one, key=lambda key: key.startswith("campaign_exact"))  # stable
        by_round.append({key: one[key] for key in fast_first})
    out: dict = {
        "campaign_samples": samples,
        "campaign_rounds": rounds,
        "campaign_fidelity": CAMPAIGN_FIDELITY,
        "campaign_settings": " ".join(FIDELITIES[CAMPAIGN_FIDELITY]),
    }
    for key in by_round[0]:
        out[key] = round(statistics.median(one[key] for one in by_round), 2)
    out["campaign_by_round"] = by_round
    return out


def _campaign_rate(samples: int, fidelity: str, **backend) -> float:
    """Runs per minute of one handshake campaign of ``samples`` people in a scratch folder."""
    import tempfile

    from .campaign.run import run_campaign

    with tempfile.TemporaryDirectory() as folder:
        summary = run_campaign("handshake", samples, 0, folder, fidelity=fidelity, **backend)
    return summary["runs_per_minute"]


def _dask_rate(samples: int, say: Callable[[str], None]) -> float | None:
    """Runs per minute of the fast campaign on a new local two-worker Dask cluster (127.0.0.1
    only); None without Dask."""
    try:
        import dask
        from dask.distributed import Client, LocalCluster
    except ImportError:
        return None
    from .campaign.backends import DASK_WORKER_SETTINGS

    say(f"a {samples}-person campaign, {CAMPAIGN_FIDELITY}, on a local 2-worker Dask cluster")
    with (
        dask.config.set(DASK_WORKER_SETTINGS),  # the workers' settings the README gives
        LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster,  # fmt: skip
    ):
        # the workers' one-time imports, as the pool's forked workers inherit the parent's
        with Client(cluster) as client:
            client.run(importlib.import_module, "sea_arm.campaign")
        return _campaign_rate(
            samples, CAMPAIGN_FIDELITY, backend="dask", scheduler=cluster.scheduler_address
        )


def sample_cost_split(samples: int = 12) -> dict[str, float]:
    """Milliseconds per fast campaign sample spent in each part (see the module docstring),
    measured with timers wrapped around each part for ``samples`` people in one worker."""
    from .campaign.run import FIDELITIES, draw_samples
    from .campaign.samples import World
    from .robot.sea_robot import SeaRobot
    from .scenarios import social
    from .world.human import HandCoupling
    from .world.simulation import Recorder

    parts = {
        "actuators": (SeaRobot, "apply_actuators"),
        "controller": (SeaRobot, "control"),
        "person": (HandCoupling, "apply"),
        "log": (Recorder, "record"),
        "settle_check": (social.SettleStop, "__call__"),
        "restore": (Simulation, "restore"),
    }
    spent = dict.fromkeys(["physics_step", *parts, "metrics", "other"], 0.0)
    clock = time.perf_counter

    def timed(name, fn):
        def wrapper(*args, **kwargs):
            start = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[name] += clock() - start

        return wrapper

    originals = {name: getattr(owner, attr) for name, (owner, attr) in parts.items()}
    step, finish = pb.stepSimulation, social.finish
    world = World("handshake", FIDELITIES["fast"])
    people = draw_samples(samples + 1, 0)
    world.run(people[0])  # the shared prefix, once
    try:
        for name, (owner, attr) in parts.items():
            setattr(owner, attr, timed(name, originals[name]))
        pb.stepSimulation = timed("physics_step", step)
        social.finish = timed("metrics", finish)
        start = clock()
        for person in people[1:]:
            world.run(person)
        total = clock() - start
    finally:
        for name, (owner, attr) in parts.items():
            setattr(owner, attr, originals[name])
        pb.stepSimulation, social.finish = step, finish
        world.sim.close()
    spent["other"] = total - sum(spent.values())
    out = {name: round(value / samples * 1e3, 1) for name, value in spent.items()}
    out["total"] = round(total / samples * 1e3, 1)
    return out


def _env_steps_per_s(seconds: float) -> float:
    import gymnasium as gym
    import numpy as np

    import sea_arm.envs  # noqa: F401  (registers the environments)

    env = gym.make("sea_arm/Handshake-v0")
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, np.float32)
    steps = int(seconds * 100)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    rate = steps / (time.perf_counter() - start)
    env.close()
    return rate
