"""A bench recording, read from a sea-arm run folder or from a CSV file.

What ``identify`` needs is what a real bench gives, per sample: the time, the servo's goal (what
was written to Goal Position), the servo's Present Position, the spring encoder and, where known,
the torque hung on the output (masses on a pulley). Angles are radians inside; the CSV format,
a file a person writes, is in degrees:

.. code-block:: text

    # sea-arm bench recording: '#' lines are comments; one row per bus read
    time_s,goal_deg,servo_deg,spring_deg,applied_torque_nm
    0.000,90.000,89.912,0.000,0.0
    0.002,90.000,89.912,0.300,0.0

Columns ``time_s``, ``goal_deg``, ``servo_deg`` (the servo's Present Position) and
``spring_deg`` (the spring encoder: arm minus motor, paper eq. 2) are required; the applied
torque is optional, as ``applied_torque_nm`` or as ``mass_g`` (grams hung at ``lever_m``).
The sign convention is the joint's: a positive torque turns the output in the positive
direction and deflects the spring positively.

A run folder (``log.npz`` and ``config.toml``, from ``sea-arm run`` or ``sea-arm hw run``) gives
the same columns: the readings ``J.servo_reading_rad`` and ``J.spring_reading_rad`` where the
run logged them (``bench-identify``, hardware runs), else the simulator's true angles (flagged).
From ``config.toml`` only what a person knows of their bench is read (the servo model, supply
and registers, the spring's design deflection and hard stop, the believed Ks and damping, for
comparison); never the ``plant`` table, which describes hidden hardware a real bench does not
tell.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tomllib

from ..errors import ConfigError

G_M_PER_S2 = 9.81  # a hung mass's weight per kg [N/kg]
CSV_REQUIRED = ("time_s", "goal_deg", "servo_deg", "spring_deg")
MIN_SAMPLES = 50


@dataclass(frozen=True)
class BenchFacts:
    """What the experimenter knows of the bench (SI), and the model's belief for comparison."""

    joint: str = "bench"
    servo_model: str = "MX-28"
    supply_v: float = 12.0  # [V]
    p_gain: int = 32  # the registers written to the servo during the recording
    torque_limit: int = 374
    design_deflection_rad: float = math.radians(10.0)
    hard_stop_rad: float = math.radians(12.0)
    hard_stop_stiffness_ratio: float = 30.0
    believed_ks_nm_per_rad: float | None = None
    believed_damping_nm_s_per_rad: float | None = None


@dataclass(frozen=True)
class Recording:
    """Samples of one bench recording [s, rad, N m]; ``applied_torque_nm`` None: unknown."""

    time_s: np.ndarray
    goal_rad: np.ndarray
    servo_rad: np.ndarray
    spring_rad: np.ndarray
    applied_torque_nm: np.ndarray | None
    facts: BenchFacts
    source: str
    true_angles: bool = False  # the log holds the simulator's true angles, not readings
    # a sea-arm simulation run: its plant is integrated by semi-implicit Euler in steps of this
    # [s] (the physics rate); None: a real, continuous plant
    integrator_step_s: float | None = None

    @property
    def rate_hz(self) -> float:
        """The median sampling rate [Hz]."""
        return float(1.0 / np.median(np.diff(self.time_s)))

    @property
    def arm_rad(self) -> np.ndarray:
        return self.servo_rad + self.spring_rad


def _checked(source: str, time_s, goal, servo, spring, torque) -> tuple:
    arrays = [np.asarray(a, dtype=float) for a in (time_s, goal, servo, spring)]
    if torque is not None:
        arrays.append(np.asarray(torque, dtype=float))
    keep = np.all([np.isfinite(a) for a in arrays], axis=0)  # e.g. rows before the first goal
    arrays = [a[keep] for a in arrays]
    if len(arrays[0]) < MIN_SAMPLES:
        raise ConfigError(
            "LOG",
            source,
            f"a recording of at least {MIN_SAMPLES} complete rows ({len(arrays[0])} found)",
        )
    if not np.all(np.diff(arrays[0]) > 0):
        raise ConfigError("LOG", source, "rows in increasing time_s")
    return tuple(arrays) if torque is not None else (*arrays, None)


def read_csv(
    path: str | Path, facts: BenchFacts = BenchFacts(), lever_m: float = 0.05
) -> Recording:
    """A CSV recording in the documented format (degrees, seconds, N m or grams)."""
    path = Path(path)
    if path.suffix == ".npz":
        raise ConfigError("LOG", str(path), "a run folder (the folder that holds log.npz and "
                          f"config.toml: {path.parent}) or a CSV text file")  # fmt: skip
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError("LOG", str(path), f"a readable CSV file ({err.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError(
            "LOG", str(path), "a CSV text file (this one is binary), or a run folder"
        ) from None
    rows = [
        line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")
    ]
    reader = csv.DictReader(rows)
    header = [h.strip() for h in (reader.fieldnames or [])]
    missing = [c for c in CSV_REQUIRED if c not in header]
    if missing:
        raise ConfigError(
            "LOG",
            str(path),
            f"a CSV with columns {', '.join(CSV_REQUIRED)} "
            f"(missing {', '.join(missing)}); see sea_arm/identify/recording.py",
        )
    columns: dict[str, list[float]] = {h: [] for h in header}
    for k, row in enumerate(reader, start=2):
        for name in header:
            raw = (row.get(name) or "").strip()
            try:
                columns[name].append(float(raw) if raw else math.nan)
            except ValueError:
                raise ConfigError(f"LOG row {k} column {name}", raw, "a number") from None
    torque = None
    if "applied_torque_nm" in columns:
        torque = np.array(columns["applied_torque_nm"])
    elif "mass_g" in columns:
        masses = np.array(columns["mass_g"])
        bad = np.flatnonzero(~(masses >= 0.0))
        if len(bad):
            raise ConfigError(f"LOG row {bad[0] + 2} column mass_g", masses[bad[0]],
                              "grams hung, >= 0 (a load the other way: an applied_torque_nm "
                              "column, signed)")  # fmt: skip
        torque = masses / 1000.0 * G_M_PER_S2 * lever_m
    rad = math.pi / 180.0
    t, goal, servo, spring, torque = _checked(
        str(path),
        columns["time_s"],
        np.array(columns["goal_deg"]) * rad,
        np.array(columns["servo_deg"]) * rad,
        np.array(columns["spring_deg"]) * rad,
        torque,
    )
    return Recording(t, goal, servo, spring, torque, facts, str(path))


def _joint_of(config: dict, joint: str | None, source: str) -> str:
    if joint:
        return joint
    single = config.get("arm", {}).get("single_joint", "")
    if single:
        return single
    robot = config.get("robot", "")
    if robot in ("bench", "rig"):
        return robot
    raise ConfigError(
        "--joint",
        None,
        f"the SEA joint to identify ({source} is a run of '{robot}', which has several)",
    )


def facts_from_config(config: dict, joint: str) -> BenchFacts:
    """The bench facts of ``joint`` from a run's ``config.toml`` (never its plant table)."""
    servo = config.get("servos", {}).get(joint, {})
    spring = config.get("springs", {}).get(joint, {})
    defaults = BenchFacts()
    ks = spring.get("ks_nm_per_deg")
    return BenchFacts(
        joint=joint,
        servo_model=servo.get("model", defaults.servo_model),
        supply_v=float(servo.get("supply_v", defaults.supply_v)),
        p_gain=int(servo.get("p_gain", defaults.p_gain)),
        torque_limit=int(servo.get("torque_limit", defaults.torque_limit)),
        design_deflection_rad=math.radians(spring.get("design_deflection_deg", 10.0)),
        hard_stop_rad=math.radians(spring.get("hard_stop_deg", 12.0)),
        hard_stop_stiffness_ratio=float(spring.get("hard_stop_stiffness_ratio", 30.0)),
        believed_ks_nm_per_rad=None if ks is None else ks * 180.0 / math.pi,
        believed_damping_nm_s_per_rad=spring.get("damping_nm_s_per_rad"),
    )


def read_run(folder: str | Path, joint: str | None = None) -> Recording:
    """The recording of a sea-arm run folder (``log.npz`` + ``config.toml``)."""
    folder = Path(folder)
    log_path, config_path = folder / "log.npz", folder / "config.toml"
    for needed in (log_path, config_path):
        if not needed.is_file():
            raise ConfigError("LOG", str(folder), f"a run folder with {needed.name}, or a CSV file")
    try:
        config = tomllib.loads(config_path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise ConfigError("LOG", str(config_path), f"valid TOML ({err})") from None
    j = _joint_of(config, joint, str(folder))
    with np.load(log_path) as data:
        log = {k: data[k] for k in data.files}
    true_angles = f"{j}.servo_reading_rad" not in log
    servo_key = f"{j}.motor_rad" if true_angles else f"{j}.servo_reading_rad"
    spring_key = f"{j}.spring_rad" if true_angles else f"{j}.spring_reading_rad"
    for key in ("time_s", f"{j}.goal_rad", servo_key, spring_key):
        if key not in log:
            raise ConfigError(
                "LOG", str(folder), f"a log with column {key} (joint {j!r}; --joint names another)"
            )
    t, goal, servo, spring, torque = _checked(
        str(folder),
        log["time_s"],
        log[f"{j}.goal_rad"],
        log[servo_key],
        log[spring_key],
        log.get("applied_torque_nm"),
    )
    step = None
    if _backend(folder) == "simulation":
        step = 1.0 / float(config.get("physics", {}).get("rate_hz", 1000.0))
    return Recording(
        t, goal, servo, spring, torque, facts_from_config(config, j), str(folder), true_angles, step
    )


def _backend(folder: Path) -> str:
    """``simulation`` (a sea-arm run) or ``hardware`` (``sea-arm hw run``: its metrics.json
    says ``"backend": "hardware ..."``)."""
    import json

    try:
        metrics = json.loads((folder / "metrics.json").read_text())
    except (OSError, json.JSONDecodeError):
        return "simulation"
    backend = str(metrics.get("backend", "simulation"))
    return "hardware" if backend.startswith("hardware") else "simulation"


def read_recording(
    path: str | Path,
    joint: str | None = None,
    facts: BenchFacts | None = None,
    lever_m: float = 0.05,
) -> Recording:
    """A run folder or a CSV file (``facts`` describe a CSV's bench; a run folder has its own)."""
    path = Path(path)
    if path.is_dir():
        return read_run(path, joint)
    if not path.is_file():
        raise ConfigError("LOG", str(path), "an existing run folder or CSV file")
    facts = facts or BenchFacts()
    if joint:
        facts = BenchFacts(**{**facts.__dict__, "joint": joint})
    return read_csv(path, facts, lever_m)
