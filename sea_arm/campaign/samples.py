"""A campaign's samples: who each person is and which variations apply, drawn from the seed and the
index alone, and one sample's run in a reused PyBullet world into one row."""

from __future__ import annotations

import time
import traceback
from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..config.build import merge
from ..config.schema import CONTROLLER_MODES, Config
from ..errors import ConfigError
from ..runner.run import _jsonable
from ..safety.criteria import peak_servo_load, verdict
from ..world.population import RANGES, Person

SCENARIOS = ("handshake",)  # campaigns draw people for these scenarios
# How exactly each sample is simulated (``--fidelity``), as settings laid under ``--set``:
# - exact: the reference model, physics at 1 kHz;
# - fast: physics at 500 Hz (five steps per 100 Hz controller period; the explicit servo model
#   stays stable there because every servo joint carries its reflected rotor inertia), and the
#   run ends once the arm has settled in the rest for 0.3 s (SettleStop: longer than half a
#   period of the arm's ~2 Hz ringing on its springs, so a later extreme of either sign is
#   smaller than one already seen, but for a holding servo's encoder flipping a count: a rigid
#   servo's peak torque can be a count or two of its P loop lower). Validated against exact
#   over 200 seeded people of the default population on the ideal servo, tugs included
#   (tests/test_fidelity.py; with the published friction a fast campaign checks a handful first):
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
    # the servos beyond the ideal (plant.*, issue 30): realistic to worst case
    "friction_scale": (0.0, 2.0),  # x the published friction (or a servo's own): none to twice
    "backlash_deg": (0.0, 1.0),  # + backlash: the MX datasheets' 0.33 deg to a worn 1 deg
    "latency_ms": (0.0, 20.0),  # + the readings' age: a tuned bus to FTDI's 16 ms default
    "supply_drop_v": (0.0, 2.0),  # supply sag at a servo's stall current
}
PLANT_VARIATIONS = ("friction_scale", "backlash_deg", "latency_ms", "supply_drop_v")
# variations that change the arm's effective masses or the limit a rigid run is judged in: their
# rows' PFL is computed on their own states (the others' along the base arm's nominal run)
INERTIA_VARIATIONS = {"plant_mass_scale", "plant_payload_kg", "controller_mode"}
ROW_METRICS = (
    "pfl",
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
    "power and force limiting",
)
PFL_FAILURES = ("permissible speed", "no transient contact allowed", "contact over its ISO/TS")


def is_criterion(criterion: str, failure: str) -> bool:
    """Whether a verdict's ``failure`` sentence is of ``criterion``."""
    if criterion == "spring beyond its design deflection":
        return failure.startswith(criterion) or "spring beyond" in failure
    if criterion == "power and force limiting":
        return any(text in failure for text in PFL_FAILURES)
    return failure.startswith(criterion)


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
        if vary.count(name) > 1:
            raise ConfigError("--vary", name, "each variation once")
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
    plant.update({name: value for name, value in v.items() if name in PLANT_VARIATIONS})
    if "friction_scale" in v:  # around the published friction where a servo has none set
        plant["published_friction"] = True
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

    def __init__(self, scenario: str, sets: tuple[str, ...], pfl: bool = True):
        from ..runner.run import build_config
        from ..scenarios.social import handshake_pose, handshake_trajectory
        from ..world.simulation import Simulation

        self.base = build_config(scenario, sets=list(sets))
        self.pfl = pfl  # every row's PFL table (sea_arm.safety.pfl.rows)
        self.sim = Simulation(self.base)
        self.pose = handshake_pose(self.sim, self.base.scenario)  # the IK, once
        # and the speed check, once: samples vary the people and the springs, not the moves
        self.speed_fractions = handshake_trajectory(
            self.sim, self.base.scenario, self.pose
        ).speed_fractions
        self._prefix: tuple[Config, int, object] | None = None  # (arm config, steps, snapshot)
        self._pfl: list = []  # per arm configuration: its rows' PFL (config, RowPfl, spec)

    def run(self, sample: Sample) -> dict:
        config = sample_config(self.base, sample)
        metrics, recorder = self._simulate(config, bool(sample.variation))
        if self.pfl:
            metrics["pfl"] = self._row_pfl(config, sample, recorder, metrics)
        return metrics

    def _simulate(self, config: Config, varied: bool):
        """One handshake of ``config`` (its metrics and its log's recorder)."""
        from ..scenarios.social import (
            _hand_person,
            finish,
            gesture_steps,
            handshake_trajectory,
            settle_stop,
            start,
        )

        sim = self.sim
        # the gesture holds for this person's grip: rebuilt per sample (the IK pose is reused)
        trajectory = handshake_trajectory(sim, config.scenario, self.pose, self.speed_fractions)
        if varied:  # another arm every sample: no prefix to share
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
        return finish(sim, trajectory, recorder, "hand", "grip").metrics, recorder

    def _row_pfl(self, config: Config, sample: Sample, recorder, metrics: dict) -> dict:
        """The row's PFL table (:mod:`sea_arm.safety.pfl.rows`): along the base arm's nominal run
        (the base person's, simulated once) when the sample's arm has the base's masses and runs
        in its limit, on the run's own states otherwise (``--vary`` of the masses or the
        controller mode)."""
        from ..safety.pfl.rows import RowPfl
        from ..scenarios.social_params import HANDSHAKE_PFL, pfl_spec

        # a variation that leaves the arm's masses and the limit it runs in as the base's (the
        # springs, the friction, the bus...) is judged along the base arm's nominal run too
        along_base = not (set(sample.variation) & INERTIA_VARIATIONS)
        arm = replace(self.base if along_base else config, scenario=self.base.scenario)
        found = next((kept for kept in self._pfl if kept[0] == arm), None)
        if found is None:
            if len(self._pfl) > 8:  # another arm every sample (--vary): keep a few
                self._pfl.clear()
            spec = pfl_spec(HANDSHAKE_PFL, self.sim.description)
            as_run = "locked" if arm.controller.mode == "rigid" else "sea"
            rows = RowPfl(self.sim.model, arm, as_run, spec.edge_radius_m)
            if along_base:
                nominal, log = self._simulate(arm, False)
                rows.set_nominal(log.controller_arrays(), nominal["gesture_marks_s"])
            found = (arm, rows, spec)
            self._pfl.append(found)
        _, rows, spec = found
        marks = metrics["gesture_marks_s"] if along_base else None
        return rows.table(recorder.controller_arrays(), spec, metrics["peak_contact_force_n"],
                          marks)  # fmt: skip

    def _continue_prefix(self, config: Config, trajectory):
        """The world restored to the end of the shared prefix (simulated first if this arm
        configuration has none yet); returns the log so far and its physics steps."""
        from ..scenarios.social import _hand_person, start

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


def _inputs_stamp(sets: tuple[str, ...]) -> tuple:
    """(path, mtime, size) of the files a robot description in ``sets`` reads: the
    robot.toml, its .sea.toml and its springs' design and curve files. Part of a world's key, so
    a description rewritten between two campaigns of one process (``design arm``'s rounds) is
    built again, not reused stale."""
    from ..model.description import is_description_path, load

    paths = []
    for assignment in sets:
        key, _, value = assignment.partition("=")
        if key.strip() != "robot" or not is_description_path(value.strip().strip("'\"")):
            continue
        value = value.strip().strip("'\"")
        description = load(value)
        paths += [Path(value), description.sea_toml]
        for table in description.spring_tables.values():
            paths += [Path(str(table[k])) for k in ("design", "curve_csv") if table.get(k)]
    stamp = []
    for path in paths:
        if path is None:
            continue
        try:
            info = path.stat()
        except OSError:
            continue
        stamp.append((str(path), info.st_mtime_ns, info.st_size))
    return tuple(stamp)


def run_sample(scenario: str, sets: tuple[str, ...], sample: Sample, pfl: bool = True) -> dict:
    """One campaign row (never raises: a failing run is a row with its error); ``pfl``: with
    its PFL table."""
    started = time.perf_counter()
    row = {"index": sample.index, "params": sample.params()}
    try:
        key = (scenario, tuple(sets), _inputs_stamp(tuple(sets)), pfl)
        if key not in _WORLDS:
            _WORLDS[key] = World(scenario, tuple(sets), pfl)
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


def handshake_config(mode: str, person: Person, base=None):
    """The handshake configuration of ``person`` under controller ``mode``."""
    from ..config.build import merge
    from ..runner.run import build_config

    base = base if base is not None else build_config("handshake")
    overrides = person.scenario_overrides(base.population.tug_kind)
    return merge(base, {"controller": {"mode": mode}, "scenario": overrides})
