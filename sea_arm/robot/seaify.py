"""Turn revolute joints of any URDF into SEAs: ``sea-arm seaify IN.urdf --joint NAME[=PRESET]``.

Each named joint ``J`` becomes ``J_motor`` (the original joint: same parent, origin, axis and
limits) -> the hub link ``J_hub`` (servo horn and the spring's inner ring: a small disc; the servo's
reflected rotor inertia is armature, added at run time by :mod:`sea_arm.actuator.armature`)
-> ``J_spring`` (the TPU spring, limited at its hard stop) -> the original child. Every other
element of the file is kept, with two rewrites (:mod:`sea_arm.model.urdf_refs`): mesh and texture
paths become absolute (``package://``, relative and ``file://`` paths resolved through a search
path), so the output loads from any folder; references to ``J`` (transmissions, ros2_control,
mimic, gazebo) follow it to ``J_motor`` and are reported. The spring and servo parameters come
from a preset or a TOML file; they are written next to the output as ``OUT.sea.toml`` for
:func:`sea_arm.robot.attach.attach`, after the SEAs the input already had (from ``IN.sea.toml``):
seaifying in two passes keeps the first pass's SEAs.

Before writing, the design check (:mod:`sea_arm.robot.sizing`) runs on every SEA: a joint whose
servo or spring cannot hold its link somewhere in the arm's range is refused unless ``force``; one
line a joint near a limit is a :class:`~sea_arm.errors.SizingWarning`. A preset's spring damping
is, unless the preset gives one, :data:`sea_arm.robot.sizing.TARGET_DAMPING_RATIO` of critical on
the joint's largest load inertia (the sidecar states both).

Refused, in one line: a missing input ("no such file"), an output folder that does not exist (it
is not created), an output that would overwrite an input, a joint that is not revolute, mimics
another, or already belongs to an SEA (``J_motor``, ``J_spring``, a seaified ``J``).

A TOML preset file has one table per joint (or ``[default]``) with the keys of
:class:`~sea_arm.config.ServoConfig` under ``servo`` and of :class:`~sea_arm.config.SpringConfig`
under ``spring``, plus ``hub_mass_kg`` and ``damping_ratio`` (used when ``spring`` gives no
``damping_nm_s_per_rad``)::

    [default]
    hub_mass_kg = 0.02
    servo = { model = "XM430-W350" }
    spring = { ks_nm_per_deg = 0.066, tau0_nm = 0.2 }
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..catalogue.dynamixel import DYNAMIXEL
from ..catalogue.paper import PAPER_KS_NM_PER_DEG, eq1_stiffness_nm_per_deg
from ..config.build import from_dict, load_toml, read_sea_toml, to_dict
from ..config.schema import ServoConfig, SpringConfig
from ..errors import ConfigError, MeshWarning, ModelError, SeaArmWarning
from ..io.outputs import refuse_link, write_atomic
from ..model.urdf_refs import absolute_meshes, rename_joint_references, search_text
from .sizing import TARGET_DAMPING_RATIO, JointCheck, check_design, damping_for_ratio, enforce

HUB_MASS_KG = 0.02  # servo horn + spring inner ring (as in our own URDFs)
MOTOR, SPRING = "_motor", "_spring"


@dataclass(frozen=True)
class SeaPreset:
    """A servo, a spring and the hub between them. ``damping_ratio``: give the spring this
    damping ratio on the joint's load inertia at seaify time (``None``: keep the spring's own
    ``damping_nm_s_per_rad``)."""

    servo: ServoConfig
    spring: SpringConfig
    hub_mass_kg: float = HUB_MASS_KG
    damping_ratio: float | None = None


def _eq1_preset(model: str, supply_v: float | None = None, torque_limit: int | None = None):
    """The servo at its defaults (or the given supply [V] and torque-cap register), the paper's
    eq. 1 spring for it, tau0 a quarter of the spring's design torque, load-aware damping."""
    servo = ServoConfig(model=model, supply_v=supply_v, torque_limit=torque_limit)
    ks = round(eq1_stiffness_nm_per_deg(servo.max_torque_nm), 4)
    tau0 = round(0.25 * 0.7 * servo.max_torque_nm, 3)  # a quarter of the spring's design torque
    spring = SpringConfig(ks_nm_per_deg=ks, damping_nm_s_per_rad=0.0, tau0_nm=tau0)
    return SeaPreset(servo, spring, damping_ratio=TARGET_DAMPING_RATIO)


PRESETS = {
    # the paper's actuator: MX-28 (Torque Limit calibrated to T_max = 0.914 N m) + TPU spring
    "mx28-tpu": SeaPreset(ServoConfig(model="MX-28"), SpringConfig(
        ks_nm_per_deg=PAPER_KS_NM_PER_DEG, tau0_nm=0.2), damping_ratio=TARGET_DAMPING_RATIO),
    "mx64-eq1": _eq1_preset("MX-64"),
    "mx106-eq1": _eq1_preset("MX-106"),
    # an MX-106 at 14.8 V with the full Torque Limit (10 N m) and its eq. 1 spring
    "mx106-full": _eq1_preset("MX-106", 14.8, 1023),
    # X series (protocol 2.0) at 12 V (XH540-V270: 24 V), full Current Limit: 4.1, 10.6, 9.2 N m
    "xm430-eq1": _eq1_preset("XM430-W350"),
    "xm540-eq1": _eq1_preset("XM540-W270"),
    "xh540-eq1": _eq1_preset("XH540-V270"),
    # P series at 24 V, Current Limit at the continuous current: 25.3 and 44.7 N m
    "ph54-100-eq1": _eq1_preset("PH54-100-S500-R"),
    "ph54-200-eq1": _eq1_preset("PH54-200-S500-R"),
}  # fmt: skip
DEFAULT_PRESET = "mx28-tpu"
PRESET_KEYS = ("servo", "spring", "hub_mass_kg", "damping_ratio")


def load_presets(path: str | Path) -> dict[str, SeaPreset]:
    """Presets from a TOML file: ``{table name: SeaPreset}`` (see the module docstring)."""
    data = load_toml(path, "--presets")
    out = {}
    for name, table in data.items():
        if not isinstance(table, dict):
            raise ConfigError(name, table, "a table with servo, spring and hub_mass_kg")
        unknown = set(table) - set(PRESET_KEYS)
        if unknown:
            raise ConfigError(f"{name}.{sorted(unknown)[0]}", "?", ", ".join(PRESET_KEYS))
        servo = from_dict(ServoConfig, table.get("servo", {}), f"{name}.servo")
        spring_table = table.get("spring", {})
        spring = from_dict(SpringConfig, spring_table, f"{name}.spring")
        hub = table.get("hub_mass_kg", HUB_MASS_KG)
        if not (isinstance(hub, (int, float)) and hub > 0):
            raise ConfigError(f"{name}.hub_mass_kg", hub, "a number > 0")
        ratio = table.get("damping_ratio")
        explicit = isinstance(spring_table, dict) and "damping_nm_s_per_rad" in spring_table
        if ratio is not None and explicit:
            raise ConfigError(f"{name}.damping_ratio", ratio,
                              "left out when spring.damping_nm_s_per_rad is given")  # fmt: skip
        if ratio is None and not explicit:
            ratio = TARGET_DAMPING_RATIO
        if ratio is not None and not (isinstance(ratio, (int, float)) and 0 < ratio <= 2):
            raise ConfigError(f"{name}.damping_ratio", ratio, "a number in (0, 2]")
        out[name] = SeaPreset(servo, spring, float(hub), ratio)
    return out


class SeaifyResult(dict):
    """The presets used, by new SEA name (a dict, as seaify always returned), with what seaify
    found: ``checks`` (every SEA's design check, by name), ``notes`` (renamed references, SEAs
    kept from the input, the damping chosen) and ``missing_meshes`` (file names found nowhere)."""

    def __init__(
        self,
        presets: dict[str, SeaPreset],
        checks: dict[str, JointCheck],
        notes: list[str],
        missing_meshes: list[str],
    ):
        super().__init__(presets)
        self.checks, self.notes, self.missing_meshes = checks, notes, missing_meshes


def _f(value: float) -> str:
    return f"{value:.9g}"


HUB_RADIUS_M, HUB_LENGTH_M = 0.0125, 0.012  # the spring's 25 mm inner ring (urdf/generate.py)


def hub_inertia(mass_kg: float, axis: np.ndarray) -> np.ndarray:
    """Inertia of the hub, a solid disc of ``mass_kg`` about the unit ``axis`` [kg m^2]."""
    axial = 0.5 * mass_kg * HUB_RADIUS_M**2
    radial = mass_kg * (3.0 * HUB_RADIUS_M**2 + HUB_LENGTH_M**2) / 12.0
    return radial * np.eye(3) + (axial - radial) * np.outer(axis, axis)


def seaify(
    urdf_in: str | Path,
    joints: dict[str, str | SeaPreset],
    urdf_out: str | Path,
    presets_file: str | Path | None = None,
    *,
    force: bool = False,
    package_dirs: list[str | Path] | tuple[str | Path, ...] = (),
) -> SeaifyResult:
    """Write ``urdf_out``: ``urdf_in`` with each joint of ``joints`` ({name: preset name or
    SeaPreset}) split into an SEA, and ``urdf_out`` with suffix ``.sea.toml`` holding the springs
    and servos of every SEA (the input's, from ``urdf_in``'s ``.sea.toml``, and the new ones)
    for :func:`sea_arm.robot.attach.attach`. Returns the presets used, by new SEA name, with the
    design checks and notes (:class:`SeaifyResult`).

    Args:
        force: write the output although the design check finds a joint that cannot hold.
        package_dirs: folders searched first for ``package://`` meshes
            (:mod:`sea_arm.model.urdf_refs`).

    Raises:
        ModelError: ``urdf_in`` is missing or not a valid URDF, a name is not one of its joints,
            or the joint cannot become an SEA.
        ConfigError: an unknown preset name, a bad presets file or a bad output path.
        SizingError: a joint cannot hold its link (the design check), without ``force``.
    """
    source = Path(urdf_in)
    if not source.exists():
        raise ModelError(f"{urdf_in}: no such file")
    if source.is_dir():
        raise ModelError(f"{urdf_in}: a folder, not a URDF file")
    out = Path(urdf_out)
    sidecar_in = source.with_suffix(".sea.toml")
    _check_outputs(out, [source, sidecar_in] + ([Path(presets_file)] if presets_file else []))
    available = dict(PRESETS)
    if presets_file is not None:
        available.update(load_presets(presets_file))
    try:
        tree = ET.parse(
            str(source), parser=ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
        )
    except (ET.ParseError, OSError) as err:
        raise ModelError(f"{urdf_in} is not a valid URDF: {err}") from None
    robot = tree.getroot()
    if robot.tag != "robot":
        raise ModelError(f"{urdf_in} is not a valid URDF: its root is <{robot.tag}>, not <robot>")
    check_urdf_tree(robot, source.name)
    by_name = {j.get("name", ""): j for j in robot.findall("joint")}
    links = {link.get("name") for link in robot.findall("link")}
    existing = [n[: -len(MOTOR)] for n in by_name if n.endswith(MOTOR) and
                n[: -len(MOTOR)] + SPRING in by_name]  # fmt: skip
    used: dict[str, SeaPreset] = {}
    notes: list[str] = []
    for name, preset in joints.items():
        _refuse_joint(name, by_name, existing, source.name)
        if isinstance(preset, str):
            if preset not in available:
                raise ConfigError(f"--joint {name}", preset, f"a preset: {', '.join(available)}")
            preset = available[preset]
        for new in (f"{name}{MOTOR}", f"{name}{SPRING}"):
            if new in by_name:
                raise ModelError(f"{source.name} already has a joint '{new}'")
        if f"{name}_hub" in links:
            raise ModelError(f"{source.name} already has a link '{name}_hub'")
        _split(robot, by_name[name], preset)
        notes += rename_joint_references(robot, name, f"{name}{MOTOR}")
        used[name] = preset
    from ..model.checks import warn_model_problems

    warn_model_problems(source)
    missing = absolute_meshes(robot, source.resolve().parent, [Path(d) for d in package_dirs])
    if missing:
        import warnings

        warnings.warn(
            f"{len(missing)} mesh file(s) of {source.name} found nowhere (first: {missing[0]}); "
            f"searched {search_text(source.resolve().parent, package_dirs)}: give the package's "
            "folder with --package-path DIR (package_dirs=) or the output will not load in "
            "PyBullet",
            MeshWarning,
            stacklevel=2,
        )
    ET.indent(tree, "  ")
    text = '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(robot, "unicode")
    servos, springs = _kept_seas(existing, sidecar_in, notes)
    servos.update({n: p.servo for n, p in used.items()})
    springs.update({n: p.spring for n, p in used.items()})
    from ..model.dynamics import RobotModel

    model = RobotModel(out, xml=text)
    checks = check_design(model, servos, springs)
    comments = []
    for name, preset in used.items():
        if preset.damping_ratio is None:
            continue
        check = checks[name]
        exact = damping_for_ratio(
            preset.spring.ks_nm_per_deg, check.load_inertia_kg_m2, preset.damping_ratio
        )
        damping = float(f"{exact:.4g}")
        springs[name] = dataclasses.replace(springs[name], damping_nm_s_per_rad=damping)
        used[name] = dataclasses.replace(preset, spring=springs[name])
        comments.append(
            f"{name}: damping {damping:.4g} N m s/rad = 2 x {preset.damping_ratio} x "
            f"sqrt(Ks {math.degrees(preset.spring.ks_nm_per_deg):.4g} N m/rad x load inertia "
            f"{check.load_inertia_kg_m2:.4g} kg m^2, the largest over {check.samples} poses)"
        )
    notes += comments
    enforce(checks, force, "--force, force=True")
    write_atomic(out, text)
    import tomli_w

    header = [f"springs and servos of the SEAs in {out.name}, written by sea-arm seaify"]
    header += comments + [f"check {c.line()}" for c in checks.values()]
    write_atomic(
        out.with_suffix(".sea.toml"),
        "".join(f"# {line}\n" for line in header)
        + tomli_w.dumps({"servos": {n: to_dict(c) for n, c in servos.items()},
                         "springs": {n: to_dict(c) for n, c in springs.items()}}),
    )  # fmt: skip
    return SeaifyResult(used, checks, notes, missing)


def _numbers(text: str | None, count: int) -> list[float] | None:
    """``count`` finite numbers from a URDF attribute, or None."""
    try:
        values = [float(v) for v in (text or "").split()]
    except ValueError:
        return None
    return values if len(values) == count and all(map(math.isfinite, values)) else None


def check_urdf_file(path: Path) -> None:
    """:func:`check_urdf_tree` of a URDF file (one line if it is not XML)."""
    try:
        robot = ET.parse(str(path)).getroot()
    except (ET.ParseError, OSError) as err:
        raise ModelError(f"{path} is not a valid URDF: {err}") from None
    check_urdf_tree(robot, Path(path).name)


def check_urdf_tree(robot: ET.Element, file: str) -> None:
    """One line for what would make the model meaningless: a joint or link name used twice, a
    joint axis that is not a direction, limits with lower above upper, a negative or non-finite
    mass or inertia (urdfdom and Pinocchio would accept some of these and fail later)."""
    for tag in ("joint", "link"):
        seen: set[str | None] = set()
        for element in robot.findall(tag):
            name = element.get("name")
            if name in seen:
                raise ModelError(f"{file}: two {tag}s are named '{name}' (each name once)")
            seen.add(name)
    links = {link.get("name") for link in robot.findall("link")}
    parent_of: dict[str | None, str | None] = {}
    for joint in robot.findall("joint"):
        ends = [(el.get("link") if (el := joint.find(end)) is not None else None)
                for end in ("parent", "child")]  # fmt: skip
        for end, end_link in zip(("parent", "child"), ends, strict=True):
            if end_link not in links:
                raise ModelError(f"{file}: joint '{joint.get('name')}' has {end} link "
                                 f"{end_link!r}, which is not a link of the file")  # fmt: skip
        if ends[1] in parent_of:
            raise ModelError(f"{file}: link '{ends[1]}' is the child of two joints (a URDF is a "
                             "tree)")  # fmt: skip
        parent_of[ends[1]] = ends[0]
    roots = sorted(str(link) for link in links - set(parent_of))
    if len(roots) != 1:
        raise ModelError(f"{file}: {len(roots)} root links ({', '.join(roots) or 'a loop'}): a "
                         "URDF is a tree with one root")  # fmt: skip
    for joint in robot.findall("joint"):
        name, kind = joint.get("name"), joint.get("type")
        if kind in ("fixed", "floating"):
            continue
        axis_el = joint.find("axis")
        if axis_el is not None:
            axis = _numbers(axis_el.get("xyz"), 3)
            if axis is None or math.hypot(*axis) < 1e-12:
                raise ModelError(f"{file}: joint '{name}' has axis xyz={axis_el.get('xyz')!r}: "
                                 "expected three finite numbers, not all zero")  # fmt: skip
        limit = joint.find("limit")
        if limit is not None and kind in ("revolute", "prismatic"):
            lower, upper = (_numbers(limit.get(k, "0"), 1) for k in ("lower", "upper"))
            if lower is None or upper is None or lower[0] > upper[0]:
                raise ModelError(f"{file}: joint '{name}' has limits lower={limit.get('lower')} "
                                 f"upper={limit.get('upper')}: expected finite numbers with "
                                 "lower <= upper")  # fmt: skip
    for link in robot.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass_el = inertial.find("mass")
        mass = _numbers(mass_el.get("value") if mass_el is not None else "0", 1)
        if mass is None or mass[0] < 0:
            raise ModelError(f"{file}: link '{link.get('name')}' has mass "
                             f"{mass_el.get('value') if mass_el is not None else None}: expected a "
                             "finite number >= 0 [kg]")  # fmt: skip
        inertia = inertial.find("inertia")
        if inertia is not None:
            diagonal = [_numbers(inertia.get(k, "0"), 1) for k in ("ixx", "iyy", "izz")]
            if any(d is None or d[0] < 0 for d in diagonal):
                raise ModelError(f"{file}: link '{link.get('name')}' has inertia ixx/iyy/izz "
                                 f"{[inertia.get(k) for k in ('ixx', 'iyy', 'izz')]}: expected "
                                 "finite numbers >= 0 [kg m^2]")  # fmt: skip


def _refuse_joint(name: str, by_name: dict, existing: list[str], file: str) -> None:
    """A one-line :class:`ModelError` unless joint ``name`` can become an SEA."""
    for suffix in (MOTOR, SPRING):
        if name.endswith(suffix) and name[: -len(suffix)] in existing:
            raise ModelError(f"joint '{name}' already belongs to the SEA "
                             f"'{name[: -len(suffix)]}' of {file}: an SEA's joint cannot become "
                             "an SEA again")  # fmt: skip
    if name in existing:
        raise ModelError(f"joint '{name}' of {file} is already an SEA ('{name}{MOTOR}' -> "
                         f"'{name}{SPRING}')")  # fmt: skip
    if name not in by_name:
        raise ModelError(f"joint '{name}' is not in {file}: one of "
                         f"{', '.join(sorted(by_name))}")  # fmt: skip
    joint = by_name[name]
    if joint.get("type") != "revolute":
        raise ModelError(f"joint '{name}' is {joint.get('type')}, not revolute: only a "
                         "revolute joint can become an SEA")  # fmt: skip
    if joint.find("mimic") is not None:
        raise ModelError(f"joint '{name}' mimics '{joint.find('mimic').get('joint')}': a mimic "
                         "joint follows another and cannot become an SEA")  # fmt: skip


def _kept_seas(existing: list[str], sidecar: Path, notes: list[str]) -> tuple[dict, dict]:
    """The servos and springs of the SEAs the input already has, from its ``.sea.toml``."""
    if not existing:
        return {}, {}
    if not sidecar.is_file():
        import warnings

        warnings.warn(
            f"the input's SEAs {', '.join(existing)} have no {sidecar.name}: the output's "
            ".sea.toml lists the new SEAs only (attach needs servos= and springs= for these)",
            SeaArmWarning,
            stacklevel=3,
        )
        return {}, {}
    servos, springs = read_sea_toml(sidecar, str(sidecar))
    kept = [n for n in existing if n in servos and n in springs]
    servos = {n: servos[n] for n in kept}
    springs = {n: springs[n] for n in kept}
    if kept:
        notes.append(f"kept the SEAs {', '.join(kept)} of {sidecar.name}")
    return servos, springs


def _check_outputs(out: Path, inputs: list[Path]) -> None:
    """``--out`` and its ``.sea.toml`` sidecar: never one of the inputs, never through a
    symlink, in a folder that exists (it is not created)."""
    if out.suffix.lower() != ".urdf":
        raise ConfigError("--out", str(out), "a path ending in .urdf")
    if not out.parent.is_dir():
        raise ConfigError("--out", str(out), f"a path in an existing folder ({out.parent} is not)")
    for target in (out, out.with_suffix(".sea.toml")):
        refuse_link(target, "--out")
        for source in inputs:
            if target.exists() and source.exists() and target.samefile(source):
                raise ConfigError(
                    "--out", str(out), f"a path that does not overwrite the input {source}"
                )
    if out.exists() and not out.with_suffix(".sea.toml").exists():
        raise ConfigError("--out", str(out), "a new path, or a URDF seaify wrote (with its "
                          ".sea.toml beside it): this file would be replaced")  # fmt: skip


def _split(robot: ET.Element, joint: ET.Element, preset: SeaPreset) -> None:
    name = joint.get("name", "")
    axis_el = joint.find("axis")
    axis = np.array(
        [
            float(v)
            for v in (axis_el.get("xyz", "1 0 0") if axis_el is not None else "1 0 0").split()
        ]
    )
    axis = axis / np.linalg.norm(axis)
    child_el = joint.find("child")
    assert child_el is not None  # check_urdf_tree: every joint has a child link
    child = child_el.get("link", "")
    hub = f"{name}_hub"
    joint.set("name", f"{name}_motor")
    child_el.set("link", hub)
    inertia = hub_inertia(preset.hub_mass_kg, axis)
    link = ET.Element("link", {"name": hub})
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", {"xyz": "0 0 0", "rpy": "0 0 0"})
    ET.SubElement(inertial, "mass", {"value": _f(preset.hub_mass_kg)})
    ET.SubElement(inertial, "inertia", {
        "ixx": _f(inertia[0, 0]), "ixy": _f(inertia[0, 1]), "ixz": _f(inertia[0, 2]),
        "iyy": _f(inertia[1, 1]), "iyz": _f(inertia[1, 2]), "izz": _f(inertia[2, 2]),
    })  # fmt: skip
    spring = ET.Element("joint", {"name": f"{name}_spring", "type": "revolute"})
    ET.SubElement(spring, "parent", {"link": hub})
    ET.SubElement(spring, "child", {"link": child})
    ET.SubElement(spring, "origin", {"xyz": "0 0 0", "rpy": "0 0 0"})
    ET.SubElement(spring, "axis", {"xyz": " ".join(_f(v) for v in axis)})
    stop = math.radians(preset.spring.hard_stop_deg)
    sheet = DYNAMIXEL[preset.servo.model]  # the URDF's effort: the servo's largest cap
    assert preset.servo.supply_v is not None  # ServoConfig fills it from the datasheet
    stall = sheet.torque_cap_nm(preset.servo.supply_v, sheet.limit_register_max)
    ET.SubElement(spring, "limit", {"lower": _f(-stop), "upper": _f(stop), "effort": _f(stall),
                                    "velocity": "100"})  # fmt: skip
    ET.SubElement(spring, "dynamics", {"damping": "0", "friction": "0"})
    index = list(robot).index(joint)
    robot.insert(index + 1, link)
    robot.insert(index + 2, spring)
