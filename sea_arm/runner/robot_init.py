"""``sea-arm robot init URDF --hand LINK --out ROBOT.toml``: scaffold a robot description.

What it infers, and how (each written to the file's ``[sources]``):

- **the chain** from the base to the hand link (Pinocchio's joint tree); the **gesture joints**
  are the SEAs on it (every other joint is held: a servo joint by its servo, a joint without a
  servo stiff, as the user's own);
- **the rest pose**: every joint at 0, moved inside its limits by :data:`LIMIT_MARGIN` of its
  range where 0 is not;
- **the handshake target**: of :data:`CANDIDATES` seeded poses of the gesture joints (within
  their limits, within reach of the rest pose in the handshake's 0.92 s at
  :data:`SPEED_SHARE` of each servo's no-load speed, each SEA's gravity load plus the torque of
  the return's peak minimum-jerk acceleration within :data:`LOAD_SHARE` of its cap, its spring
  within :data:`DEFLECTION_SHARE` of its design deflection), the palm furthest out from the
  base horizontally (at ``--height`` if given, within :data:`HEIGHT_TOLERANCE_M`); the person
  stands :data:`PERSON_DISTANCE_M` beyond it, facing the robot;
- **the wave**: of the same poses, the highest palm whose two sides (the wave's default
  ``side_m`` across the person's line of sight) placo reaches; the whole gesture is then built by
  the scenario code (IK and speed check) before the file is written, trying the next candidate
  when it fails;
- **the forearm grip point**: on the link of the last chain joint at least
  :data:`FOREARM_MIN_M` from the palm, :data:`FOREARM_GRIP_SHARE` of the way to the palm.

It refuses in one line what cannot work (a hand link that is no link, no SEA on the chain, no
reachable handshake at ``--height``) and warns with the fix for what the model checks find
(:mod:`sea_arm.model.checks`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..config.build import from_dict, load_toml, read_sea_toml
from ..config.schema import SpringConfig
from ..errors import ConfigError, ModelError
from ..model.dynamics import RobotModel

CANDIDATES = 400  # seeded poses of the gesture joints
LIMIT_MARGIN = 0.1  # a rest angle moved inside a limit by this share of the range
SPEED_SHARE = 0.6  # of a servo's no-load speed, for the reach from rest (the gestures use 0.8)
LOAD_SHARE = 0.6  # of a servo's torque cap, for the gravity load of a gesture pose
DEFLECTION_SHARE = 0.6  # of a spring's design deflection, for the gravity deflection
HEIGHT_TOLERANCE_M = 0.02
PERSON_DISTANCE_M = 0.45  # from the handshake target to the person's body (a handshake's reach)
FOREARM_MIN_M = 0.10
FOREARM_GRIP_SHARE = 0.6
# the handshake's reach and return, the wave's raise (sea_arm.scenarios.social's defaults)
REACH_S, RETURN_S, RAISE_S = 0.92, 0.75, 1.2
MIN_JERK_PEAK = 1.875  # peak speed of a minimum-jerk move / mean speed
MIN_JERK_PEAK_ACCEL = 5.7735  # peak acceleration of a minimum-jerk move / (distance / T^2)
LATERAL_SHARE = 0.5  # a wave swings sideways where the joints reach that much of it sideways
HEADER = (
    "# sea-arm robot description, written by `sea-arm robot init`: every inferred value says how "
    "in [sources]; edit freely.\n"
)
TRIES = 12  # candidates tried for a gesture the scenario code accepts


def _chain(model: RobotModel, link: str) -> list[str]:
    """The movable joints from the base to ``link``, base first."""
    pin_model = model.model
    if not pin_model.existFrame(link):
        links = sorted(f.name for f in pin_model.frames if f.type.name == "BODY")
        more = ", ..." if len(links) > 8 else ""
        expected = f"a link of {model.urdf_path.name} ({', '.join(links[:8])}{more})"
        raise ConfigError("--hand", link, expected)
    joint = pin_model.frames[pin_model.getFrameId(link)].parentJoint
    chain = []
    while joint > 0:
        chain.append(pin_model.names[joint])
        joint = pin_model.parents[joint]
    return chain[::-1]


def _rest(model: RobotModel) -> dict[str, float]:
    """Every dof at 0, or inside its limits by LIMIT_MARGIN of the range [rad]."""
    out = {}
    for name, (lower, upper) in model.position_limits.items():
        if name.endswith("_spring"):
            continue
        margin = LIMIT_MARGIN * (upper - lower) if upper - lower < 1e5 else 0.0
        out[name] = float(np.clip(0.0, lower + margin, upper - margin))
    return out


def _servo_speed(table: dict) -> float:
    from ..catalogue.dynamixel import DYNAMIXEL
    from ..config.schema import ServoConfig

    servo = from_dict(ServoConfig, table, "servos")
    return DYNAMIXEL[servo.model].at_supply(servo.supply_v)[1]


def _candidates(model, sea_names, servos, springs, rest, rng):
    """(pose {dof: rad}, palm [m]) of seeded poses of the SEA motors holdable and reachable."""
    seas = {s.name: s for s in model.seas}
    out = []
    for _ in range(CANDIDATES):
        pose = dict(rest)
        for name in sea_names:
            motor = seas[name].motor
            lower, upper = model.position_limits[motor]
            reach = SPEED_SHARE * _servo_speed(servos[name]) * REACH_S / MIN_JERK_PEAK
            low, high = max(lower, rest[motor] - reach), min(upper, rest[motor] + reach)
            pose[motor] = float(rng.uniform(low, high))
        q = model.q_from_dict(pose)
        gravity = model.gravity(q)
        inertia = np.maximum(model.mass_matrix(q).diagonal(), model.mass_matrix(
            model.q_from_dict(rest)).diagonal())  # fmt: skip
        ok = True
        for name in sea_names:
            sea = seas[name]
            spring = from_dict(SpringConfig, springs[name], f"springs.{name}")
            v = model.v_index[sea.motor]
            # gravity, plus the torque of the move's peak acceleration (the return, the faster)
            accel = MIN_JERK_PEAK_ACCEL * abs(pose[sea.motor] - rest[sea.motor]) / RETURN_S**2
            load = abs(float(gravity[v])) + float(inertia[v]) * accel
            cap = _servo_cap(servos[name])
            deflection_deg = load / spring.ks_nm_per_deg  # Ks is per degree
            ok &= load <= LOAD_SHARE * cap
            ok &= deflection_deg <= DEFLECTION_SHARE * spring.design_deflection_deg
        if ok:
            out.append((pose, model.frame_position(q, model.hand_frame)))
    return out


def _servo_cap(table: dict) -> float:
    from ..config.schema import ServoConfig

    return from_dict(ServoConfig, table, "servos").max_torque_nm


def _forearm(model: RobotModel, chain: list[str], rest: dict[str, float]):
    """(link, grip point in its frame [m]) on the last chain joint FOREARM_MIN_M from the palm."""
    import pinocchio as pin

    q = model.q_from_dict(rest)
    pin.forwardKinematics(model.model, model.data, q)
    pin.updateFramePlacements(model.model, model.data)
    palm = model.frame_position(q, model.hand_frame)
    for joint in reversed(chain):
        if joint.endswith("_motor"):
            continue  # an SEA's hub: its spring joint carries the link
        jid = model.model.getJointId(joint)
        origin = model.data.oMi[jid]
        if float(np.linalg.norm(palm - origin.translation)) < FOREARM_MIN_M:
            continue
        bodies = [f for f in model.model.frames if f.parentJoint == jid and f.type.name == "BODY"]
        if not bodies:
            continue
        frame_id = model.model.getFrameId(bodies[0].name)
        placement = model.data.oMf[frame_id]
        point = origin.translation + FOREARM_GRIP_SHARE * (palm - origin.translation)
        local = placement.actInv(point)
        return bodies[0].name, [round(float(v), 4) for v in local]
    raise ModelError(
        f"no joint of the chain is {FOREARM_MIN_M} m from the palm: there is no forearm to grip"
    )


def init_robot(
    urdf: str | Path,
    hand: str,
    out: str | Path,
    sea_toml: str | Path | None = None,
    palm_m=(0.0, 0.0, 0.0),
    height_m: float | None = None,
    seed: int = 0,
    progress=None,
) -> dict:
    """Write the robot description ``out`` of the seaified ``urdf`` with hand link ``hand``;
    returns what was inferred (``{"description": ..., "warnings": [...]}``)."""
    from ..model.checks import model_problems

    urdf, out = Path(urdf).resolve(), Path(out)
    if not urdf.is_file():
        raise ConfigError("URDF", str(urdf), "an existing URDF file (no such file)")
    if not str(out).endswith(".toml"):
        raise ConfigError("--out", str(out), "a .toml file (e.g. my_robot.robot.toml)")
    if not out.parent.is_dir():
        raise ConfigError("--out", str(out), "a file in an existing folder")
    sea = Path(sea_toml).resolve() if sea_toml else urdf.with_suffix(".sea.toml")
    if not sea.is_file():
        raise ConfigError("--sea", str(sea), "the .sea.toml seaify wrote beside the URDF")
    read_sea_toml(sea, "--sea")
    raw = load_toml(sea, "--sea")
    servos, springs = raw.get("servos", {}), raw.get("springs", {})
    if height_m is not None and not (0.0 < height_m < 3.0):
        raise ConfigError("--height", height_m, "a handshake height in (0, 3) m")
    warnings = model_problems(urdf)
    model = RobotModel(urdf)
    chain = _chain(model, hand)
    model.add_point_frame("sea_palm", hand, palm_m)
    model.hand_frame, model.hand_link, model.palm_m = "sea_palm", hand, tuple(palm_m)
    sea_names = [s.name for s in model.seas if s.motor in chain and s.name in servos]
    if not sea_names:
        seas = [j for j in chain if not j.endswith(("_motor", "_spring"))]
        raise ConfigError("--hand", hand, "a hand on a chain with an SEA: seaify one of its "
                          f"joints ({', '.join(seas) or 'none'})")  # fmt: skip
    rest = _rest(model)
    rng = np.random.default_rng(seed)
    if progress:
        progress("sampling poses")
    candidates = _candidates(model, sea_names, servos, springs, rest, rng)
    base = np.zeros(3)  # the fixed base's origin: gestures are planned in the world frame
    if height_m is not None:
        candidates = [c for c in candidates if abs(c[1][2] - height_m) <= HEIGHT_TOLERANCE_M]
        if not candidates:
            raise ConfigError("--height", height_m, "a handshake height the hand reaches from "
                              "rest within the servos' speed and torque (none of "
                              f"{CANDIDATES} poses does)")  # fmt: skip
    if not candidates:
        raise ConfigError(
            "--hand",
            hand,
            f"a hand the SEAs can hold somewhere: none of {CANDIDATES} poses is within their "
            "torque and spring limits",
        )
    horizontal = [float(np.hypot(*(palm - base)[:2])) for _, palm in candidates]
    by_reach = [candidates[k] for k in np.argsort(horizontal)[::-1]]
    by_height = [candidates[k] for k in np.argsort([c[1][2] for c in candidates])[::-1]]
    servo_names = list(servos)
    rest_servo = {}
    for name in servo_names:
        joint = next((s.motor for s in model.seas if s.name == name), name)
        rest_servo[name] = rest[joint]
    rest_table = dict(rest_servo)
    rest_table.update({j: v for j, v in rest.items()
                       if not j.endswith("_motor") and j not in rest_table})  # fmt: skip
    forearm_link, grip = _forearm(model, chain, rest)

    def seed_of(pose):
        return {s.name: round(pose[s.motor], 6) for s in model.seas if s.name in servos}

    def vec(v):
        return [round(float(x), 4) for x in v]

    dofs = [model.v_index[s.motor] for s in model.seas if s.name in sea_names]

    def side_axis(pose, facing):
        """Across the person's line of sight, as far as the gesture joints move the palm (the
        lateral direction projected on their reach); where they barely move it sideways (their
        axes parallel, say), the palm's easiest direction (J's first singular vector)."""
        lateral = np.cross([0.0, 0.0, 1.0], facing)
        lateral = lateral / (np.linalg.norm(lateral) or 1.0)
        jac = model.frame_jacobian_translation(model.q_from_dict(pose), model.hand_frame)[:, dofs]
        projected = jac @ np.linalg.pinv(jac) @ lateral
        norm = float(np.linalg.norm(projected))
        if norm >= LATERAL_SHARE:
            return projected / norm
        easiest = np.linalg.svd(jac)[0][:, 0]
        return easiest if easiest @ lateral >= 0 else -easiest

    def write(hs, wave, facing, side):
        target = np.asarray(hs[1])
        person = target - facing * PERSON_DISTANCE_M
        person[2] = 0.0
        data = {
            "name": out.name.removesuffix(".toml").removesuffix(".robot"),
            "urdf": _relative(urdf, out.parent),
            "sea_toml": _relative(sea, out.parent),
            "hand": {"link": hand, "point_m": vec(palm_m), "frame": "sea_palm"},
            "forearm": {"link": forearm_link, "grip_m": grip},
            "gestures": {"base_frame": model.model.frames[1].name, "joints": sea_names,
                         "rest_rad": {k: round(v, 6) for k, v in rest_table.items()}},
            "handshake": {"target_m": vec(target), "seed_rad": seed_of(hs[0])},
            "wave": {"center_m": vec(wave[1]), "seed_rad": seed_of(wave[0]),
                     "side_axis": vec(side)},
            "person": {"position_m": vec(person), "facing": vec(facing),
                       "handshake_height_m": round(float(target[2]), 4)},
            "regions": {"handshake": ["hand", "lower_arm"],
                        "wave": ["hand", "lower_arm", "upper_arm", "chest"]},
            "sources": {
                "gestures.joints": "inferred: the SEAs on the chain from the base to the hand",
                "gestures.rest_rad": f"inferred: every joint at 0, or {LIMIT_MARGIN:.0%} of its "
                                     "range inside its limits",
                "handshake.target_m": f"inferred: of {CANDIDATES} seeded poses (seed {seed}) "
                                      "within speed, torque and spring limits, the palm furthest "
                                      "out from the base" + ("" if height_m is None else
                                                             f" at {height_m} m"),
                "wave.center_m": "inferred: the highest such palm whose wave placo reaches",
                "wave.side_axis": "inferred: across the person's line of sight as far as the "
                                  "gesture joints reach it, else their easiest direction",
                "person": f"inferred: {PERSON_DISTANCE_M} m beyond the handshake target, facing "
                          "the robot",
                "forearm": f"inferred: {FOREARM_GRIP_SHARE:.0%} of the way from the last joint "
                           f"{FOREARM_MIN_M} m from the palm to the palm",
                "regions": "modelling choice: as the built-in arm's",
                "servos, springs": f"{sea.name} (seaify)",
            },
        }  # fmt: skip
        return data

    import tomli_w

    from ..io.outputs import write_atomic

    last_error = None
    for hs in by_reach[:TRIES]:
        outward = np.asarray(hs[1]) - base
        outward[2] = 0.0
        norm = float(np.linalg.norm(outward))
        facing = -outward / norm if norm > 1e-6 else np.array([-1.0, 0.0, 0.0])
        waves = [(w, side_axis(w[0], facing)) for w in by_height]
        waves = [(w, side) for w, side in waves if side is not None]
        for wave, side in waves[:TRIES]:
            data = write(hs, wave, facing, side)
            write_atomic(out, HEADER + _inline_arrays(tomli_w.dumps(data)))
            if progress:
                progress("checking the gestures")
            try:
                _check_gestures(out)
            except ConfigError as err:
                last_error = err
                continue
            if progress:
                progress("choosing the physics rate")
            rate, agreement = physics_rate(out)
            if rate != 1000.0:
                data["config"] = {"physics": {"rate_hz": rate}}
                data["sources"]["config.physics.rate_hz"] = agreement
                write_atomic(out, HEADER + _inline_arrays(tomli_w.dumps(data)))
            return {"description": str(out), "warnings": warnings, "joints": sea_names,
                    "handshake_target_m": data["handshake"]["target_m"],
                    "wave_center_m": data["wave"]["center_m"], "physics_rate_hz": rate,
                    "physics_rate_source": agreement}  # fmt: skip
    out.unlink(missing_ok=True)
    raise ConfigError("--hand", hand, f"a hand whose handshake and wave the scenarios can plan "
                      f"(the last try: {last_error})")  # fmt: skip


RATES_HZ = (1000.0, 2000.0, 4000.0, 8000.0)
RATE_AGREEMENT = 0.03  # peaks within 3 % of the cap (the fast-fidelity test's tolerance)


def _untouched_peaks(path: Path, rate: float) -> dict:
    from .. import scenarios
    from .run import build_config

    config = build_config("handshake-nominal", sets=[f'robot="{path.resolve()}"',
                                                     f"physics.rate_hz={rate}"])  # fmt: skip
    metrics = scenarios.get("handshake-nominal").run(config).metrics
    caps = metrics["servo_max_torque_nm"]
    return {
        "load": {n: v / caps[n] for n, v in metrics["peak_servo_torque_nm"].items()},
        "overload": dict(metrics["servo_overload"]),
        "deflection": {
            n: v / metrics["design_deflection_deg"][n]
            for n, v in metrics["peak_spring_deflection_deg"].items()
        },  # fmt: skip
        "false": dict(metrics["false_switches"]),
    }


def physics_rate(path: Path) -> tuple[float, str]:
    """The lowest of :data:`RATES_HZ` whose untouched handshake (``handshake-nominal``) agrees
    with the next rate's: every servo's peak load and spring's peak deflection within
    :data:`RATE_AGREEMENT` of its bound, the same overloads, false switches on the same
    joints. A stiff servo
    on a heavy link (a P series on a big arm) is unstable at 1 kHz, the package's default."""
    previous = _untouched_peaks(path, RATES_HZ[0])
    for rate, higher in zip(RATES_HZ, RATES_HZ[1:], strict=False):
        current = _untouched_peaks(path, higher)
        same = (
            all(
                abs(previous[k][n] - current[k][n]) <= RATE_AGREEMENT
                for k in ("load", "deflection")
                for n in current[k]
            )
            and previous["overload"] == current["overload"]
            and all(
                bool(previous["false"][n]) == bool(current["false"][n]) for n in current["false"]
            )
        )  # a count of false switches is chaotic; whether there are any is not
        if same:
            return rate, (f"inferred: the untouched handshake at {rate:g} Hz agrees with "
                          f"{higher:g} Hz within {RATE_AGREEMENT:.0%} of each bound")  # fmt: skip
        previous = current
    return RATES_HZ[-1], (f"inferred: no rate up to {RATES_HZ[-1]:g} Hz agreed with the next; "
                          "the highest tried")  # fmt: skip


def _inline_arrays(text: str) -> str:
    """tomli_w's one-item-a-line arrays of numbers and names on one line each."""
    import re

    def join(match) -> str:
        items = [line.strip().rstrip(",") for line in match.group(1).splitlines()]
        return "[" + ", ".join(items) + "]"

    return re.sub(r"\[\n((?:[ ]+[^\n\[\]]+,\n)+)\]", join, text)


def _relative(path: Path, folder: Path) -> str:
    import os

    try:
        return os.path.relpath(path, folder.resolve())
    except ValueError:  # another drive
        return str(path)


def _check_gestures(path: Path) -> None:
    """Build the handshake and the wave of the description at ``path`` as the scenarios do
    (IK, speeds); raises :class:`ConfigError` where one cannot be planned."""
    from ..scenarios.social import handshake_trajectory, wave_trajectory
    from ..world.simulation import Simulation
    from .run import build_config

    for scenario, build in (("handshake", handshake_trajectory), ("wave", wave_trajectory)):
        config = build_config(scenario, sets=[f'robot="{path.resolve()}"'])
        with Simulation(config) as sim:
            build(sim, config.scenario)
