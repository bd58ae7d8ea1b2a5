"""Robot descriptions: a robot is data (``robot.toml``), not code.

A description names a URDF whose SEAs are ``J_motor`` / ``J_spring`` pairs (as
:func:`sea_arm.robot.seaify.seaify` writes them), the servos and springs of its SEAs (inline
``[servos.NAME]`` / ``[springs.NAME]`` tables, or a ``sea_toml`` sidecar, the inline tables
winning), and what the social scenarios need to know about it:

- ``[hand]``: the link a person's hand grips, the palm point on it (in the link's URDF frame) and
  the name of the grasp frame the metrics use (``frame``; added to the Pinocchio model where the
  URDF has no such frame);
- ``[forearm]``: the link a person grabs in ``wave-hold`` and meets in ``wave-bump``, and the grip
  point on it;
- ``[gestures]``: the frame the gestures are planned in (``base_frame``), the joints they may
  move (``joints``: every other servo joint is held at rest by its servo, every joint without a
  servo is held stiff at rest, as the user's own), and the rest pose (``rest_deg`` or
  ``rest_rad``, every movable joint by servo or URDF joint name; missing ones at 0);
- ``[handshake]``: the palm target (world, m) and the IK seed; ``[wave]``: the raised palm, the IK
  seed and the side axis the palm swings along;
- ``[person]``: where the person stands (world, m), the direction they face and the handshake
  height;
- ``[regions]``: the ISO/TS 15066 body regions each gesture can meet (a modelling choice);
- ``[config]``: configuration defaults of this robot (``config.toml``'s keys: a stiff servo on a
  heavy link may need ``physics.rate_hz`` above 1 kHz), under a scenario's own;
- ``[sources]``: where each value comes from (shown by ``sea-arm robot show``).

The built-in ``arm``, ``bench`` and ``rig`` are three such files under ``urdf/``; ``robot =
"PATH/robot.toml"`` names any other. Paths inside a description are relative to its file.
Everything here is SI (angles in rad) but for the ``*_deg`` keys of the file.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomllib

from ..errors import ConfigError

# The built-in robots' folder: the checkout's urdf/, or in an installed wheel the copy setup.py
# puts in the package (sea_arm/urdf/)
_CHECKOUT_URDF = Path(__file__).resolve().parents[2] / "urdf"
URDF_DIR = (
    _CHECKOUT_URDF
    if (_CHECKOUT_URDF / "arm.robot.toml").is_file()
    else Path(__file__).resolve().parents[1] / "urdf"
)
BUILT_IN = ("arm", "bench", "rig")
SUFFIX = ".robot.toml"
ADDED_FRAME = "sea_palm"  # the palm frame added to a model whose URDF has none at the palm point
SECTIONS = ("name", "urdf", "sea_toml", "servos", "springs", "hand", "forearm", "gestures",
            "handshake", "wave", "person", "regions", "surfaces", "payload_link", "view",
            "config", "sources")  # fmt: skip
# ISO/TS 15066's body regions (sea_arm/safety/pfl/body_model.py; a test keeps them equal)
REGION_NAMES = ("skull", "face", "neck", "back", "chest", "abdomen", "pelvis", "upper_arm",
                "lower_arm", "hand", "thigh", "lower_leg")  # fmt: skip


def _err(key: str, value: Any, expected: str, path: Path) -> ConfigError:
    return ConfigError(f"{path.name}: {key}", value, expected)


def _vector(data: dict, key: str, path: Path, default=None, length: int = 3):
    value = data.get(key.rsplit(".", 1)[-1], default)
    if value is None:
        return None
    ok = (
        isinstance(value, list)
        and len(value) == length
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        and all(math.isfinite(v) for v in value)
    )
    if not ok:
        raise _err(key, value, f"a list of {length} finite numbers", path)
    return tuple(float(v) for v in value)


def _angles(data: dict, stem: str, key: str, path: Path) -> dict[str, float]:
    """``stem_deg`` (converted) or ``stem_rad`` (as given) of ``data``: {name: rad}."""
    deg, rad = data.get(f"{stem}_deg"), data.get(f"{stem}_rad")
    if deg is not None and rad is not None:
        raise _err(f"{key}.{stem}_deg", deg, f"either {stem}_deg or {stem}_rad, not both", path)
    table, unit = (deg, "deg") if deg is not None else (rad, "rad")
    if table is None:
        return {}
    if not isinstance(table, dict):
        raise _err(f"{key}.{stem}_{unit}", table, "a table of angles by joint name", path)
    out = {}
    for name, value in table.items():
        if (
            not isinstance(value, (int, float))
            or isinstance(value, bool)
            or not math.isfinite(value)
        ):
            raise _err(f"{key}.{stem}_{unit}.{name}", value, f"a finite angle [{unit}]", path)
        out[name] = math.radians(value) if unit == "deg" else float(value)
    return out


@dataclass(frozen=True)
class RobotDescription:
    """One robot, as its ``robot.toml`` describes it (see the module docstring)."""

    name: str
    path: Path | None  # the robot.toml (None: built in code, e.g. by ``robot init``)
    urdf: Path
    servo_tables: dict[str, dict]  # [servos.NAME] tables, as read (ServoConfig keys)
    spring_tables: dict[str, dict]  # [springs.NAME] tables, as read (SpringConfig keys)
    sea_toml: Path | None = None  # the sidecar the tables came from, if any
    hand_link: str = ""
    palm_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    hand_frame: str = ""  # the grasp frame of the metrics ("" = no hand: a bench)
    forearm_link: str = ""
    forearm_grip_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    base_frame: str = ""
    gesture_joints: tuple[str, ...] = ()
    rest_rad: dict[str, float] = field(default_factory=dict)
    handshake_target_m: tuple[float, float, float] | None = None
    handshake_seed_rad: dict[str, float] = field(default_factory=dict)
    wave_center_m: tuple[float, float, float] | None = None
    wave_seed_rad: dict[str, float] = field(default_factory=dict)
    wave_side_axis: tuple[float, float, float] = (0.0, 1.0, 0.0)
    person_position_m: tuple[float, float, float] | None = None
    person_facing: tuple[float, float, float] = (-1.0, 0.0, 0.0)
    handshake_height_m: float | None = None
    regions: dict[str, tuple[str, ...]] = field(default_factory=dict)
    # the fillet of its shapes' edges [m] ([surfaces] edge_radius_mm; None: the package's 1 mm)
    edge_radius_m: float | None = None
    payload_link: str = ""
    # arm-hold's poses: the palm at least this high [m] and outside these boxes (the torso:
    # [[x, y, z] low corner, [x, y, z] high corner], world) [m]
    min_palm_height_m: float = -math.inf
    keep_out_m: tuple = ()
    view_target_m: tuple[float, float, float] | None = None  # a camera's look-at point [m]
    view_distance_m: float | None = None
    # configuration defaults of this robot (config.toml's keys, e.g. {"physics": {"rate_hz":
    # 4000.0}}), laid over the package's before a scenario's own
    config: dict[str, Any] = field(default_factory=dict)
    sources: dict[str, str] = field(default_factory=dict)

    @property
    def view(self) -> tuple[tuple[float, float, float], float]:
        """A camera's look-at point [m] and distance [m]: the description's ``[view]``, else
        at the handshake target's height half-way out to it, from 3 x its reach (at least
        0.8 m), or a bench's view."""
        if self.view_target_m is not None:
            return self.view_target_m, self.view_distance_m or 1.0
        if self.handshake_target_m is not None:  # between the base's axis and the hand
            x, y, z = self.handshake_target_m
            return (0.5 * x, 0.5 * y, z), max(0.8, 3.0 * math.hypot(x, y))
        return (0.0, -0.1, 0.3), self.view_distance_m or 0.7

    # --- what the configuration reads (the shape of the former presets) ------------------------

    @property
    def servo_models(self) -> dict[str, str]:
        return {name: table.get("model", "MX-28") for name, table in self.servo_tables.items()}

    @property
    def default_ks_nm_per_deg(self) -> dict[str, float]:
        return {n: t.get("ks_nm_per_deg", 0.066) for n, t in self.spring_tables.items()}

    @property
    def default_tau0_nm(self) -> dict[str, float]:
        return {n: t.get("tau0_nm", 0.2) for n, t in self.spring_tables.items()}

    @property
    def guard_fraction(self) -> dict[str, float]:
        return {n: t["guard_fraction"] for n, t in self.spring_tables.items()
                if "guard_fraction" in t}  # fmt: skip

    @property
    def has_hand(self) -> bool:
        return bool(self.hand_frame)

    @property
    def key(self) -> str:
        """What ``robot =`` holds for it: a built-in name, or the description's absolute path."""
        if self.path is None or self.name in BUILT_IN and self.path.parent == URDF_DIR:
            return self.name
        return str(self.path)

    def hand_clear(self, palm) -> bool:
        """Whether a palm position [m] is above ``min_palm_height_m`` and outside every
        ``keep_out_m`` box."""
        if not palm[2] > self.min_palm_height_m:
            return False
        for low, high in self.keep_out_m:
            if all(lo <= p <= hi for p, lo, hi in zip(palm, low, high, strict=True)):
                return False
        return True

    def rest_positions(self, servo_joints: dict[str, str]) -> dict[str, float]:
        """The rest pose [rad] by URDF joint name (servo names mapped through ``servo_joints``)."""
        return {servo_joints.get(name, name): value for name, value in self.rest_rad.items()}

    def model(self):
        """A :class:`~sea_arm.model.RobotModel` of the URDF, with the grasp frame added where the
        URDF has none (a frame at the palm point of the hand link)."""
        from .dynamics import RobotModel

        model = RobotModel(self.urdf)
        if self.hand_frame and not model.model.existFrame(self.hand_frame):
            model.add_point_frame(self.hand_frame, self.hand_link, self.palm_m)
        if self.hand_frame:
            model.hand_frame, model.hand_link, model.palm_m = (
                self.hand_frame, self.hand_link, self.palm_m)  # fmt: skip
        return model

    def require_hand(self, what: str) -> None:
        if not self.has_hand:
            raise ConfigError(
                "robot", self.key, f"a robot description with a [hand] table ({what} needs one)"
            )


def _tables(data: dict, section: str, path: Path) -> dict[str, dict]:
    tables = data.get(section, {})
    if not isinstance(tables, dict) or not all(isinstance(t, dict) for t in tables.values()):
        raise _err(section, tables, "a table of tables by SEA name", path)
    return {name: dict(table) for name, table in tables.items()}


def _boxes(gestures: dict, path: Path) -> tuple:
    boxes = gestures.get("keep_out_m", [])
    ok = isinstance(boxes, list) and all(
        isinstance(box, list) and len(box) == 2 and all(
            isinstance(c, list) and len(c) == 3 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in c) for c in box)
        for box in boxes)  # fmt: skip
    if not ok:
        raise _err("gestures.keep_out_m", boxes, "a list of [[x, y, z], [x, y, z]] boxes [m]", path)
    return tuple((tuple(map(float, low)), tuple(map(float, high))) for low, high in boxes)


def _text(data: dict, key: str, path: Path, default: str = "") -> str:
    value = data.get(key.rsplit(".", 1)[-1], default)
    if not isinstance(value, str):
        raise _err(key, value, "a string", path)
    return value


def _table(data: dict, key: str, path: Path) -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise _err(key, value, "a table", path)
    return value


def parse(data: dict, path: Path) -> RobotDescription:
    """A :class:`RobotDescription` from the TOML ``data`` of the file at ``path``."""
    unknown = sorted(set(data) - set(SECTIONS))
    if unknown:
        raise _err(unknown[0], data[unknown[0]], f"one of {', '.join(SECTIONS)}", path)
    base = path.parent
    urdf_text = _text(data, "urdf", path)
    if not urdf_text:
        raise _err("urdf", None, "the URDF of the robot (a path relative to this file)", path)
    urdf = (base / urdf_text).resolve()
    if not urdf.is_file():
        raise _err("urdf", urdf_text, f"an existing URDF file ({urdf} does not exist)", path)
    servos, springs = {}, {}
    sea_text = _text(data, "sea_toml", path)
    sea = None
    if sea_text:
        sea = (base / sea_text).resolve()
        try:
            with sea.open("rb") as handle:
                sidecar = tomllib.load(handle)
        except (OSError, tomllib.TOMLDecodeError) as err:
            raise _err("sea_toml", sea_text, f"a readable .sea.toml ({err})", path) from None
        servos, springs = _tables(sidecar, "servos", sea), _tables(sidecar, "springs", sea)
    servos.update(_tables(data, "servos", path))
    springs.update(_tables(data, "springs", path))
    hand, forearm = _table(data, "hand", path), _table(data, "forearm", path)
    gestures, person = _table(data, "gestures", path), _table(data, "person", path)
    handshake, wave = _table(data, "handshake", path), _table(data, "wave", path)
    view = _table(data, "view", path)
    hand_link = _text(hand, "hand.link", path)
    palm = _vector(hand, "hand.point_m", path, [0.0, 0.0, 0.0])
    frame = _text(hand, "hand.frame", path, ADDED_FRAME if hand_link else "")
    joints = gestures.get("joints", [])
    if not isinstance(joints, list) or not all(isinstance(j, str) for j in joints):
        raise _err("gestures.joints", joints, "a list of servo joint names", path)
    regions_data = _table(data, "regions", path)
    regions = {}
    for gesture, names in regions_data.items():
        if not isinstance(names, list) or not all(n in REGION_NAMES for n in names):
            raise _err(f"regions.{gesture}", names, f"a list of {', '.join(REGION_NAMES)}", path)
        regions[gesture] = tuple(names)
    height = person.get("handshake_height_m")
    if height is not None and (isinstance(height, bool) or not isinstance(height, (int, float))):
        raise _err("person.handshake_height_m", height, "a height [m]", path)
    surfaces = _table(data, "surfaces", path)
    unknown = set(surfaces) - {"edge_radius_mm"}
    if unknown:
        raise _err(f"surfaces.{sorted(unknown)[0]}", surfaces[sorted(unknown)[0]],
                   "only edge_radius_mm", path)  # fmt: skip
    edge = surfaces.get("edge_radius_mm")
    if edge is not None and (isinstance(edge, bool) or not isinstance(edge, (int, float))
                             or not 0.0 < edge <= 100.0):  # fmt: skip
        raise _err("surfaces.edge_radius_mm", edge, "an edge fillet radius in (0, 100] mm", path)
    sources = _table(data, "sources", path)
    name = _text(data, "name", path, path.name.removesuffix(SUFFIX).removesuffix(".toml"))
    return RobotDescription(
        name=name,
        path=path,
        urdf=urdf,
        servo_tables=servos,
        spring_tables=springs,
        sea_toml=sea,
        hand_link=hand_link,
        palm_m=palm,
        hand_frame=frame,
        forearm_link=_text(forearm, "forearm.link", path),
        forearm_grip_m=_vector(forearm, "forearm.grip_m", path, [0.0, 0.0, 0.0]),
        base_frame=_text(gestures, "gestures.base_frame", path),
        gesture_joints=tuple(joints),
        rest_rad=_angles(gestures, "rest", "gestures", path),
        handshake_target_m=_vector(handshake, "handshake.target_m", path),
        handshake_seed_rad=_angles(handshake, "seed", "handshake", path),
        wave_center_m=_vector(wave, "wave.center_m", path),
        wave_seed_rad=_angles(wave, "seed", "wave", path),
        wave_side_axis=_vector(wave, "wave.side_axis", path, [0.0, 1.0, 0.0]),
        person_position_m=_vector(person, "person.position_m", path),
        person_facing=_vector(person, "person.facing", path, [-1.0, 0.0, 0.0]),
        handshake_height_m=None if height is None else float(height),
        regions=regions,
        edge_radius_m=None if edge is None else float(edge) * 1e-3,
        payload_link=_text(data, "payload_link", path, hand_link),
        view_target_m=_vector(view, "view.target_m", path),
        view_distance_m=view.get("distance_m"),
        config=_table(data, "config", path),
        min_palm_height_m=float(gestures.get("min_palm_height_m", -math.inf)),
        keep_out_m=_boxes(gestures, path),
        sources={str(k): str(v) for k, v in sources.items()},
    )


_CACHE: dict[tuple, RobotDescription] = {}
_LOCK = threading.Lock()


def is_description_path(value: object) -> bool:
    return isinstance(value, str) and value.endswith(".toml")


def load(value: str | Path) -> RobotDescription:
    """The description named by ``value``: a built-in name (``arm``, ``bench``, ``rig``) or the
    path of a ``robot.toml``. Cached by file (path, modification time, size)."""
    text = str(value)
    if text in BUILT_IN:
        path = URDF_DIR / f"{text}{SUFFIX}"
    elif is_description_path(text):
        path = Path(text).expanduser().resolve()
    else:
        raise ConfigError(
            "robot", text, f"one of {', '.join(BUILT_IN)}, or the path of a robot.toml"
        )
    try:
        stat = path.stat()
    except OSError:
        raise ConfigError("robot", text, "an existing robot.toml file") from None
    key = (str(path), stat.st_mtime_ns, stat.st_size)
    with _LOCK:
        found = _CACHE.get(key)
    if found is not None:
        return found
    try:
        with path.open("rb") as handle:
            data = tomllib.load(handle)
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError("robot", text, f"a readable robot.toml ({err})") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError("robot", text, f"valid TOML ({err})") from None
    description = parse(data, path)
    with _LOCK:
        _CACHE[key] = description
    return description


class _BuiltIn(Mapping):
    """``ROBOTS``: the built-in descriptions by name, read from ``urdf/`` when first asked."""

    def __init__(self):
        self._loaded: dict[str, RobotDescription] = {}

    def _all(self) -> dict[str, RobotDescription]:
        if not self._loaded:
            self._loaded = {name: load(name) for name in BUILT_IN}
        return self._loaded

    def __getitem__(self, key):
        return self._all()[key]

    def __iter__(self):
        return iter(self._all())

    def __len__(self):
        return len(self._all())


ROBOTS: Mapping[str, RobotDescription] = _BuiltIn()
