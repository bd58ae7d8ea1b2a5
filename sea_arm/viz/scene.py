"""meshcat scenes of a run: the arm's visual geometry from its URDF, link poses from the log
(Pinocchio forward kinematics of the logged joint angles), each SEA's output link coloured by
its controller's mode, the person's force as an arrow at its point of application and the
person's hand or arm as a shape.

:class:`RecordingWindow` stands in for meshcat's ZMQ window: it keeps the scene tree as the meshcat
server does (so :meth:`RecordingWindow.static_html` writes the same standalone page as meshcat's
``static_html()``, without a server), and forwards every command to a live viewer if one is
attached.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import meshcat
import meshcat.geometry as g
import numpy as np
import pinocchio as pin
import umsgpack
from meshcat.animation import Animation
from meshcat.servers.tree import SceneTree, find_node, walk
from meshcat.servers.zmqserver import VIEWER_ROOT, create_command

from ..model.dynamics import RobotModel

ROOT = "sea_arm"
COLOR_COMPENSATION = 0xE62619  # red: the SEA is in torque compensation
SHELL_SHOWN, SHELL_HIDDEN = [1.1, 1.1, 1.1], [1e-3, 1e-3, 1e-3]  # the red shell's scales
COLOR_ARROW = 0xE6A020
COLOR_PERSON = 0xE8B896
ARROW_M_PER_N = 0.02  # arrow length per newton of force [m/N]
ARROW_MIN_M = 0.03  # an acting force's arrow is at least this long, to be seen at any scale [m]
ARROW_RADIUS_M = 0.006
DISPLAY_FPS = 25  # replay frame rate: the 100 Hz log sub-sampled
CAMERA_TARGET_M = {
    "social_arm": (0.05, -0.2, 0.85),
    "sea_bench": (0.0, -0.1, 0.3),
    "sea_rig": (0.0, -0.1, 0.3),
}
CAMERA_OFFSET = [0.75, 0.2, -0.75]  # from the target, in meshcat's y-up camera frame [m]
# the bench and rig: their arm swings on the -y side of the stand, 0.15 m long: look at it from
# there, close (camera frame (x, y, z) = world (x, z, -y))
CAMERA_OFFSETS = {"sea_bench": [0.12, 0.08, 0.5], "sea_rig": [0.12, 0.08, 0.5]}


class RecordingWindow:
    """A meshcat window that records the scene tree (and optionally forwards to a live one)."""

    def __init__(self, live=None):
        self.tree = SceneTree()
        self.live = live  # a meshcat ViewerWindow-like object with send(command)
        self.commands = 0

    def send(self, command) -> None:
        data = command.lower()
        path = [p for p in data["path"].split("/") if p]
        packed = umsgpack.packb(data)
        node = find_node(self.tree, path)
        kind = data["type"]
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        self.commands += 1
        if self.live is not None:
            self.live.send(command)

    def static_html(self, overlay: str = "") -> str:
        """A standalone page with the scene and its animation (meshcat's own template), and
        ``overlay`` (HTML drawn over the scene, with scripts that may use ``viewer``)."""
        commands = ""
        for node in walk(self.tree):
            if node.object is not None:
                commands += create_command(node.object)
            for prop in node.properties:
                commands += create_command(prop)
            if node.transform is not None:
                commands += create_command(node.transform)
            if node.animation is not None:
                commands += create_command(node.animation)
        with open(f"{VIEWER_ROOT}/main.min.js") as handle:
            viewer_js = handle.read()
        return (
            "<!DOCTYPE html>\n<html><head><meta charset=utf-8><title>sea-arm replay</title></head>"
            '<body><div id="meshcat-pane"></div><script>'
            + viewer_js
            + "</script><script>var viewer = new MeshCat.Viewer("
            + 'document.getElementById("meshcat-pane"));'
            + commands
            + "</script>"
            + overlay
            + "<style>body {margin: 0;} #meshcat-pane {width: 100vw; height: 100vh;"
            " overflow: hidden;}</style></body></html>\n"
        )


@dataclass(frozen=True)
class Visual:
    link: str
    geometry: object
    origin: np.ndarray  # 4x4 in the link frame
    color: int


def _origin(element) -> np.ndarray:
    xyz = [float(v) for v in (element.get("xyz") or "0 0 0").split()]
    rpy = [float(v) for v in (element.get("rpy") or "0 0 0").split()]
    transform = pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz)).homogeneous
    return transform


def urdf_visuals(urdf_path) -> list[Visual]:
    """The primitive visuals (box, cylinder, sphere) and STL meshes of every link, with their
    materials."""
    root = ET.parse(str(urdf_path)).getroot()
    colors = {}
    for material in root.findall("material"):
        rgba = material.find("color")
        if rgba is not None:
            r, gr, b, _ = (float(v) for v in rgba.get("rgba").split())
            colors[material.get("name")] = int(r * 255) << 16 | int(gr * 255) << 8 | int(b * 255)
    visuals = []
    for link in root.findall("link"):
        for visual in link.findall("visual"):
            shape = visual.find("geometry")[0]
            origin = (
                _origin(visual.find("origin")) if visual.find("origin") is not None else np.eye(4)
            )
            if shape.tag == "box":
                geometry = g.Box([float(v) for v in shape.get("size").split()])
            elif shape.tag == "cylinder":
                # meshcat cylinders are along y, URDF ones along z
                geometry = g.Cylinder(float(shape.get("length")), float(shape.get("radius")))
                origin = origin @ _rot_x(math.pi / 2)
            elif shape.tag == "sphere":
                geometry = g.Sphere(float(shape.get("radius")))
            elif shape.tag == "mesh" and shape.get("filename", "").lower().endswith(".stl"):
                path = Path(urdf_path).parent / shape.get("filename")
                if "://" in shape.get("filename") or not path.is_file():
                    continue  # package:// and missing meshes are not drawn in the replay
                geometry = g.StlMeshGeometry.from_file(str(path))
                scale = [float(v) for v in shape.get("scale", "1 1 1").split()]
                origin = origin @ np.diag([*scale, 1.0])
            else:
                continue  # other meshes are not drawn in the replay
            material = visual.find("material")
            color = colors.get(material.get("name"), 0xAAAAAA) if material is not None else 0xAAAAAA
            visuals.append(Visual(link.get("name"), geometry, origin, color))
    return visuals


def _rot_x(angle: float) -> np.ndarray:
    out = np.eye(4)
    out[1:3, 1:3] = [[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]]
    return out


def sea_output_links(model: RobotModel) -> dict[str, str]:
    """{link name: SEA name}: the link each SEA's spring drives, coloured by its mode."""
    out = {}
    for sea in model.seas:
        joint_id = model.model.getJointId(sea.spring)
        for frame in model.model.frames:
            if frame.parentJoint == joint_id and frame.type == pin.FrameType.BODY:
                out[frame.name] = sea.name
    return out


def configurations(log: dict, model: RobotModel, stride: int) -> tuple[np.ndarray, np.ndarray]:
    """Sub-sampled sample indices and Pinocchio configurations of the logged joint angles."""
    indices = np.arange(0, len(log["time_s"]), stride)
    qs = np.zeros((len(indices), model.model.nq))
    for row, k in enumerate(indices):
        positions = {}
        for sea in model.seas:
            positions[sea.motor] = log[f"{sea.name}.motor_rad"][k]
            positions[sea.spring] = log[f"{sea.name}.spring_rad"][k]
        for name in model.rigid:
            if f"{name}.arm_rad" in log:
                positions[name] = log[f"{name}.arm_rad"][k]
        qs[row] = model.q_from_dict(positions)
    return indices, qs


def arrow_transform(point, force) -> tuple[np.ndarray, float]:
    """Pose (rotation and position) and length [m] of the force's arrow at ``point``: a unit
    cylinder along y, to be scaled by the length along y."""
    force = np.asarray(force, dtype=float)
    magnitude = float(np.linalg.norm(force))
    transform = np.eye(4)
    length = max(magnitude * ARROW_M_PER_N, ARROW_MIN_M) if magnitude > 1e-9 else 1e-6
    if magnitude > 1e-9:
        y = force / magnitude
        helper = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
        x = np.cross(y, helper)
        x /= np.linalg.norm(x)
        z = np.cross(x, y)
        transform[:3, :3] = np.column_stack([x, y, z])
    # the arrow ends at the point (it pushes on it): centre half a length back along the force
    transform[:3, 3] = np.asarray(point) - transform[:3, 1] * length / 2
    return transform, length


class RunScene:
    """Builds the scene of one run and its animation."""

    def __init__(
        self, model: RobotModel, log: dict | None = None, window: RecordingWindow | None = None
    ):
        """``log``: a run's log (None: a scene shown pose by pose with :meth:`show`)."""
        self.model = model
        self.log = log if log is not None else {"time_s": np.zeros(2)}
        self.window = window if window is not None else RecordingWindow()
        self.vis = meshcat.Visualizer(window=self.window)
        self.visuals = urdf_visuals(model.urdf_path)
        self.coloured = sea_output_links(model)
        self.frame_ids = {v.link: model.model.getFrameId(v.link) for v in self.visuals}
        self.has_person = "human.force_x" in self.log
        times = self.log["time_s"]
        dt = float(times[1] - times[0]) if len(times) > 1 and times[1] > times[0] else 0.01
        self.stride = max(1, round(1.0 / (DISPLAY_FPS * dt)))
        self.frame_dt = self.stride * dt

    def link_paths(self) -> list[str]:
        return sorted({v.link for v in self.visuals})

    def build(self) -> None:
        """Objects: one node per link with its visuals; the arrow and the person; the camera
        aimed at the robot from the front right."""
        self.vis[ROOT].delete()
        # the viewer orbits the world origin: shift the robot so that its centre is there
        shift = np.eye(4)
        shift[:3, 3] = -np.asarray(CAMERA_TARGET_M.get(self.model.model.name, (0.0, 0.0, 0.5)))
        self.vis[ROOT].set_transform(shift)
        # the camera object lives in a y-up frame: (x, y, z) here is (x, z, -y) in the world
        offset = CAMERA_OFFSETS.get(self.model.model.name, CAMERA_OFFSET)
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", offset)
        self.vis["/Grid"].set_property("visible", False)
        self.vis["/Axes"].set_property("visible", False)
        for k, visual in enumerate(self.visuals):
            node = self.vis[ROOT]["links"][visual.link][f"visual_{k}"]
            node.set_object(visual.geometry, g.MeshLambertMaterial(color=visual.color))
            node.set_transform(visual.origin)
            if visual.link in self.coloured:
                # a red shell shown while the link's SEA is in torque compensation
                # (meshcat animates the scale of a node that holds an object and has no static
                # transform or scale: the shell's placement and scale are both animated)
                shell = self.vis[ROOT]["links"][visual.link][f"compensation_{k}"]
                shell.set_object(visual.geometry, g.MeshLambertMaterial(color=COLOR_COMPENSATION))
        if self.has_person:
            arrow = self.vis[ROOT]["person"]["force"]
            arrow.set_object(
                g.Cylinder(1.0, ARROW_RADIUS_M), g.MeshLambertMaterial(color=COLOR_ARROW)
            )
            body = self.vis[ROOT]["person"]["body"]
            body.set_object(g.Sphere(0.035), g.MeshLambertMaterial(color=COLOR_PERSON, opacity=0.8))

    def frames(self):
        """Per display frame: time, link transforms, SEA modes, arrow and person transforms."""
        indices, qs = configurations(self.log, self.model, self.stride)
        data = self.model.data
        for row, k in enumerate(indices):
            pin.framesForwardKinematics(self.model.model, data, qs[row])
            links = {link: data.oMf[fid].homogeneous.copy() for link, fid in self.frame_ids.items()}
            modes = {sea: bool(self.log[f"{sea}.mode"][k]) for sea in self.coloured.values()}
            person = None
            if self.has_person:
                force = [self.log[f"human.force_{a}"][k] for a in "xyz"]
                point = [self.log[f"human.point_{a}"][k] for a in "xyz"]
                body = np.eye(4)
                body[:3, 3] = [self.log[f"human.body_{a}"][k] for a in "xyz"]
                touching = bool(self.log["human.touching"][k])
                person = (arrow_transform(point, force if touching else (0, 0, 0)), body)
            yield float(self.log["time_s"][k]), links, modes, person

    def show(self, q: np.ndarray, modes: dict[str, bool]) -> None:
        """Put the links at configuration ``q`` now (live), SEA links coloured by ``modes``."""
        data = self.model.data
        pin.framesForwardKinematics(self.model.model, data, q)
        for link, fid in self.frame_ids.items():
            self.vis[ROOT]["links"][link].set_transform(data.oMf[fid].homogeneous)
        for link, sea in self.coloured.items():
            for k, visual in enumerate(self.visuals):
                if visual.link == link:
                    shell = self.vis[ROOT]["links"][link][f"compensation_{k}"]
                    shell.set_property("visible", bool(modes.get(sea, False)))

    def animation(self) -> Animation:
        """The whole run as a meshcat animation at ``DISPLAY_FPS``."""
        animation = Animation(default_framerate=DISPLAY_FPS)
        root = self.vis[ROOT]
        for frame, (_, links, modes, person) in enumerate(self.frames()):
            with animation.at_frame(root, frame) as at:
                for link, transform in links.items():
                    at["links"][link].set_transform(transform)
                for link, sea in self.coloured.items():
                    for k, visual in enumerate(self.visuals):
                        if visual.link == link:
                            # shown slightly larger than the link, or shrunk away
                            shell = at["links"][link][f"compensation_{k}"]
                            shell.set_transform(visual.origin)
                            shell.set_property(
                                "scale", "vector3", SHELL_SHOWN if modes[sea] else SHELL_HIDDEN
                            )
                if person is not None:
                    pose, length = person[0]
                    at["person"]["force"].set_transform(pose)
                    at["person"]["force"].set_property("scale", "vector3", [1.0, length, 1.0])
                    at["person"]["body"].set_transform(person[1])
        return animation

    def overlay(self) -> str:
        """The replay's legend and time readout (the animation's clock, in run seconds). A page
        opened as ``replay.html#t=1.5`` stands paused at that instant of the run."""
        duration = float(self.log["time_s"][-1])
        items = [f'<span style="color:#{COLOR_COMPENSATION:06x}">&#9632;</span> a link turns red '
                 "while its SEA is in torque compensation"]  # fmt: skip
        if self.has_person:
            items.append(
                f'<span style="color:#{COLOR_ARROW:06x}">&#9632;</span> arrow: the person\'s force '
                f"on the arm, ending where it acts ({ARROW_M_PER_N * 100:g} cm per N, at least "
                f"{ARROW_MIN_M * 100:g} cm)"
            )
            items.append(f'<span style="color:#{COLOR_PERSON:06x}">&#9679;</span> the person')
        rows = "".join(f"<div>{item}</div>" for item in items)
        return (
            '<div id="sea-arm-overlay" style="position:absolute;left:10px;top:10px;'
            "background:rgba(255,255,255,0.85);padding:6px 10px;font:13px sans-serif;"
            'border-radius:4px;max-width:420px"><div id="sea-arm-time" '
            f'style="font-weight:bold">t = 0.00 s of {duration:.2f} s</div>{rows}</div>'
            "<script>(function(){var m=/t=([0-9.]+)/.exec(location.hash);"
            "var at=m?parseFloat(m[1]):null;"
            "(function tick(){var a=viewer.animator;var ready=a&&a.actions&&a.actions.length;"
            "if(at!==null&&ready){a.pause();a.seek(at);at=null;}"
            "var t=a&&a.mixer?a.mixer.time:0;if(ready&&!a.playing){t=a.actions[0].time;}"
            f"t=Math.min(t,{duration:.3f});document.getElementById('sea-arm-time').textContent="
            f"'t = '+t.toFixed(2)+' s of {duration:.2f} s';requestAnimationFrame(tick);}})();}})();"
            "</script>"
        )

    def write_replay(self, path) -> int:
        """Write the standalone replay page; returns its size [bytes]."""
        self.build()
        self.vis.set_animation(self.animation(), play=True, repetitions=1)
        html = self.window.static_html(self.overlay())
        with open(path, "w") as handle:
            handle.write(html)
        return len(html.encode())
