"""Turn revolute joints of any URDF into SEAs: ``sea-arm seaify IN.urdf --joint NAME[=PRESET]``.

Each named joint ``J`` becomes ``J_motor`` (the original joint: same parent, origin, axis and
limits) -> the hub link ``J_hub`` (servo horn and the spring's inner ring: a small disc; the servo's
reflected rotor inertia is armature, added at run time by :mod:`sea_arm.armature`)
-> ``J_spring`` (the TPU spring, limited at its hard stop) -> the original child. Every other
element of the file is kept as it is. The spring and servo parameters come from a preset or a
TOML file; they are written next to the output as ``OUT.sea.toml`` for
:func:`sea_arm.attach.attach`.

A TOML preset file has one table per joint (or ``[default]``) with the keys of
:class:`~sea_arm.config.ServoConfig` under ``servo`` and of :class:`~sea_arm.config.SpringConfig`
under ``spring``, plus ``hub_mass_kg``::

    [default]
    hub_mass_kg = 0.02
    servo = { model = "MX-28" }
    spring = { ks_nm_per_deg = 0.066, tau0_nm = 0.2 }
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .config import ServoConfig, SpringConfig, from_dict, load_toml, to_dict
from .errors import ConfigError, ModelError
from .outputs import refuse_link, write_atomic
from .presets import (
    PAPER_KS_NM_PER_DEG,
    TPU_RETARDATION_TIME_S,
    eq1_stiffness_nm_per_deg,
    servo_max_torque_nm,
)

HUB_MASS_KG = 0.02  # servo horn + spring inner ring (as in our own URDFs)


@dataclass(frozen=True)
class SeaPreset:
    servo: ServoConfig
    spring: SpringConfig
    hub_mass_kg: float = HUB_MASS_KG


def _eq1_preset(model: str, supply_v: float = 12.0, torque_limit: int | None = None) -> SeaPreset:
    servo = ServoConfig(model=model, supply_v=supply_v) if torque_limit is None else ServoConfig(
        model=model, supply_v=supply_v, torque_limit=torque_limit)  # fmt: skip
    ks = round(eq1_stiffness_nm_per_deg(servo.max_torque_nm), 4)
    damping = round(ks * 180.0 / math.pi * TPU_RETARDATION_TIME_S, 4)
    tau0 = round(0.25 * 0.7 * servo.max_torque_nm, 3)  # a quarter of the spring's design torque
    return SeaPreset(servo, SpringConfig(ks_nm_per_deg=ks, damping_nm_s_per_rad=damping,
                                         tau0_nm=tau0))  # fmt: skip


PRESETS = {
    # the paper's actuator: MX-28 (Torque Limit calibrated to T_max = 0.914 N m) + TPU spring
    "mx28-tpu": SeaPreset(ServoConfig(model="MX-28"), SpringConfig(
        ks_nm_per_deg=PAPER_KS_NM_PER_DEG, damping_nm_s_per_rad=0.0303, tau0_nm=0.2)),
    "mx64-eq1": _eq1_preset("MX-64"),
    "mx106-eq1": _eq1_preset("MX-106"),
    # an MX-106 at 14.8 V with the full Torque Limit (10 N m) and its eq. 1 spring
    "mx106-full": _eq1_preset("MX-106", 14.8, 1023),
}  # fmt: skip
DEFAULT_PRESET = "mx28-tpu"


def load_presets(path: str | Path) -> dict[str, SeaPreset]:
    """Presets from a TOML file: ``{table name: SeaPreset}`` (see the module docstring)."""
    data = load_toml(path, "--presets")
    out = {}
    for name, table in data.items():
        if not isinstance(table, dict):
            raise ConfigError(name, table, "a table with servo, spring and hub_mass_kg")
        unknown = set(table) - {"servo", "spring", "hub_mass_kg"}
        if unknown:
            raise ConfigError(f"{name}.{sorted(unknown)[0]}", "?", "servo, spring or hub_mass_kg")
        servo = from_dict(ServoConfig, table.get("servo", {}), f"{name}.servo")
        spring = from_dict(SpringConfig, table.get("spring", {}), f"{name}.spring")
        hub = table.get("hub_mass_kg", HUB_MASS_KG)
        if not (isinstance(hub, (int, float)) and hub > 0):
            raise ConfigError(f"{name}.hub_mass_kg", hub, "a number > 0")
        out[name] = SeaPreset(servo, spring, float(hub))
    return out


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
) -> dict[str, SeaPreset]:
    """Write ``urdf_out``: ``urdf_in`` with each joint of ``joints`` ({name: preset name or
    SeaPreset}) split into an SEA, and ``urdf_out`` with suffix ``.sea.toml`` holding the springs
    and servos for :func:`sea_arm.attach.attach`. Returns the presets used, by SEA name.

    Raises:
        ModelError: ``urdf_in`` is not a valid URDF, a name is not one of its joints, or the
            joint is not revolute.
        ConfigError: an unknown preset name or a bad presets file.
    """
    out = Path(urdf_out)
    _check_outputs(out, [Path(urdf_in)] + ([Path(presets_file)] if presets_file else []))
    available = dict(PRESETS)
    if presets_file is not None:
        available.update(load_presets(presets_file))
    try:
        tree = ET.parse(
            str(urdf_in), parser=ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
        )
    except (ET.ParseError, OSError) as err:
        raise ModelError(f"{urdf_in} is not a valid URDF: {err}") from None
    robot = tree.getroot()
    if robot.tag != "robot":
        raise ModelError(f"{urdf_in} is not a valid URDF: its root is <{robot.tag}>, not <robot>")
    by_name = {j.get("name"): j for j in robot.findall("joint")}
    links = {link.get("name") for link in robot.findall("link")}
    used: dict[str, SeaPreset] = {}
    for name, preset in joints.items():
        if name not in by_name:
            raise ModelError(f"joint '{name}' is not in {Path(urdf_in).name}: one of "
                             f"{', '.join(sorted(by_name))}")  # fmt: skip
        joint = by_name[name]
        if joint.get("type") != "revolute":
            raise ModelError(f"joint '{name}' is {joint.get('type')}, not revolute: only a "
                             "revolute joint can become an SEA")  # fmt: skip
        if isinstance(preset, str):
            if preset not in available:
                raise ConfigError(f"--joint {name}", preset, f"a preset: {', '.join(available)}")
            preset = available[preset]
        for new in (f"{name}_motor", f"{name}_spring"):
            if new in by_name:
                raise ModelError(f"{Path(urdf_in).name} already has a joint '{new}'")
        if f"{name}_hub" in links:
            raise ModelError(f"{Path(urdf_in).name} already has a link '{name}_hub'")
        _split(robot, joint, preset)
        used[name] = preset
    _absolute_meshes(robot, Path(urdf_in).resolve().parent, out.resolve().parent)
    ET.indent(tree, "  ")
    write_atomic(out, '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(robot, "unicode"))
    sidecar = {
        "servos": {n: to_dict(p.servo) for n, p in used.items()},
        "springs": {n: to_dict(p.spring) for n, p in used.items()},
    }
    import tomli_w

    write_atomic(
        out.with_suffix(".sea.toml"),
        f"# springs and servos of the SEAs in {out.name}, written by sea-arm seaify\n"
        + tomli_w.dumps(sidecar),
    )
    return used


def _check_outputs(out: Path, inputs: list[Path]) -> None:
    """``--out`` and its ``.sea.toml`` sidecar: never one of the inputs, never through a
    symlink, in a folder that exists."""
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


def _absolute_meshes(robot: ET.Element, source_dir: Path, out_dir: Path) -> None:
    """Relative mesh paths resolve against the input's folder; make them absolute when the
    output goes elsewhere, so that it loads from anywhere (``package://`` paths are kept)."""
    if source_dir == out_dir:
        return
    for mesh in robot.iter("mesh"):
        filename = mesh.get("filename", "")
        if filename and "://" not in filename and not Path(filename).is_absolute():
            mesh.set("filename", str(source_dir / filename))


def _split(robot: ET.Element, joint: ET.Element, preset: SeaPreset) -> None:
    name = joint.get("name")
    axis_el = joint.find("axis")
    axis = np.array(
        [float(v) for v in (axis_el.get("xyz") if axis_el is not None else "1 0 0").split()]
    )
    axis = axis / np.linalg.norm(axis)
    child = joint.find("child").get("link")
    hub = f"{name}_hub"
    joint.set("name", f"{name}_motor")
    joint.find("child").set("link", hub)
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
    stall = servo_max_torque_nm(preset.servo.model, preset.servo.supply_v, 1023)
    ET.SubElement(spring, "limit", {"lower": _f(-stop), "upper": _f(stop), "effort": _f(stall),
                                    "velocity": "100"})  # fmt: skip
    ET.SubElement(spring, "dynamics", {"damping": "0", "friction": "0"})
    index = list(robot).index(joint)
    robot.insert(index + 1, link)
    robot.insert(index + 2, spring)
