"""seaify + attach on arms no one here wrote: pybullet_data's Franka Panda and xArm6, two SEAs each,
the outputs written into another folder than the inputs (issue 16).

Each arm holds for 5 s under gravity, then a 5 N push at the hand ramps up, holds and ramps down:
the rest estimate stays within one spring-encoder count, the quasi-static push estimate within
one count + 5 % of J^T F (Pinocchio's Jacobian at the point the force acts on), and the default
controller does not switch after the push. The issue's heavy wrist (an MX-106 on the Panda's
0.74 kg m^2 wrist, tau0 0.537 N m) gets the design check's warning, yields to a push over its
threshold and does not switch again once the push is gone.
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import pybullet as pb
import pybullet_data
import pytest

from sea_arm.config import EstimatorConfig
from sea_arm.errors import EstimatorWarning, ModelCheckWarning, SizingWarning
from sea_arm.robot import attach, seaify

# attach() repeats the model checks on the seaified xArm6: its two zeroed tensors (asserted once,
# in the seaified fixture)
pytestmark = pytest.mark.filterwarnings(
    r"ignore:xarm6_sea\.urdf. link 'link[23]'.*:sea_arm.errors.ModelCheckWarning"
)

DATA = pybullet_data.getDataPath()
PUSH_N = (5.0, 0.0, 0.0)  # [N] at the hand, world axes
DT = 1e-3  # [s]
HOLD_S = 5.0  # the hold before the push [s]
SETTLE_S = 1.0  # left out of the rest estimate: the arm settles from reset [s]
RISE_S, PUSH_S, RELEASE_S = 1.5, 1.5, 0.5  # the push's ramp up, hold and ramp down [s]
MEASURE_S = 1.0  # the quasi-static window: the end of the push's hold [s]
AFTER_S = 3.0  # watched for switches after the push [s]
JTF_SHARE = 0.05  # quasi-static push estimate: within one count + 5 % of J^T F


@dataclass(frozen=True)
class Arm:
    name: str
    urdf: str
    seas: dict[str, str]  # SEA name -> preset
    pose: dict[str, float]  # [rad] the user's joints (the rest at 0) and the SEAs' arm angles
    hand: str  # the link the push acts on


PANDA = Arm(
    "panda",
    os.path.join(DATA, "franka_panda", "panda.urdf"),
    {"panda_joint4": "ph54-200-eq1", "panda_joint6": "xm430-eq1"},
    {"panda_joint2": 0.3, "panda_joint4": -1.8, "panda_joint6": 1.9},
    "panda_hand",
)
XARM = Arm(
    "xarm6",
    os.path.join(DATA, "xarm", "xarm6_robot.urdf"),
    {"joint3": "ph54-100-eq1", "joint5": "xm540-eq1"},
    {"joint2": 0.2, "joint3": -0.6, "joint5": 0.4},
    "link6",
)


def _world(urdf):
    client = pb.connect(pb.DIRECT)
    pb.setGravity(0, 0, -9.81, physicsClientId=client)
    pb.setTimeStep(DT, physicsClientId=client)
    body = pb.loadURDF(
        str(urdf), useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client
    )
    return client, body


class Run:
    """An arm with its SEAs attached and the user's own joints under PyBullet position control."""

    def __init__(self, arm: Arm, urdf, **attach_args):
        self.arm = arm
        self.client, self.body = _world(urdf)
        c = self.client
        index = {
            pb.getJointInfo(self.body, j, physicsClientId=c)[1].decode(): j
            for j in range(pb.getNumJoints(self.body, physicsClientId=c))
        }
        self.user = [
            n
            for n, j in index.items()
            if pb.getJointInfo(self.body, j, physicsClientId=c)[2] != pb.JOINT_FIXED
            and not any(n.startswith(f"{s}_") for s in arm.seas)
        ]
        self.user_indices = [index[n] for n in self.user]
        self.user_targets = [arm.pose.get(n, 0.0) for n in self.user]
        for j, target in zip(self.user_indices, self.user_targets, strict=True):
            pb.resetJointState(self.body, j, target, physicsClientId=c)
        self.robot = attach(c, self.body, urdf, **attach_args)
        self.references = {s: arm.pose[s] for s in arm.seas}
        self.robot.reset(self.references)
        self.hand = self.robot.joint_map.link_index[arm.hand]
        self.switches: list[tuple[float, str, bool]] = []  # (t [s], SEA, compensating after)
        self._mode = dict.fromkeys(arm.seas, False)
        self.t = 0.0

    def step(self, force_n=None) -> bool:
        c = self.client
        pb.setJointMotorControlArray(
            self.body,
            self.user_indices,
            pb.POSITION_CONTROL,
            targetPositions=self.user_targets,
            forces=[500.0] * len(self.user),
            physicsClientId=c,
        )
        if force_n is not None:
            at = pb.getLinkState(self.body, self.hand, physicsClientId=c)[4]  # link frame
            pb.applyExternalForce(self.body, self.hand, force_n, at, pb.WORLD_FRAME,
                                  physicsClientId=c)  # fmt: skip
        tick = self.robot.step(self.references)
        pb.stepSimulation(physicsClientId=c)
        self.t += DT
        if tick:
            for name, command in self.robot.last_commands.items():
                if command.compensating != self._mode[name]:
                    self._mode[name] = command.compensating
                    self.switches.append((self.t, name, command.compensating))
        return tick

    def jtf(self, force_n) -> dict[str, float]:
        """J^T F on each SEA's spring coordinate at the true configuration [N m]."""
        model = self.robot.model
        q = self.robot.q_true()
        tau = model.frame_jacobian_translation(q, self.arm.hand).T @ np.asarray(force_n)
        return {s: float(tau[model.v_index[f"{s}_spring"]]) for s in self.arm.seas}

    def count(self, sea: str) -> float:
        """One spring-encoder count of ``sea`` as torque [N m]."""
        config = self.robot.config
        return config.springs[sea].ks_nm_per_deg * config.sensors.encoder_resolution_deg

    def close(self):
        pb.disconnect(self.client)


def _push_profile(t_push: float, rise: float, hold: float, release: float) -> float:
    """The push's share of its full force at ``t_push`` [s] after it starts."""
    if t_push < 0 or t_push >= rise + hold + release:
        return 0.0
    return min(1.0, t_push / rise, (rise + hold + release - t_push) / release)


@pytest.fixture(scope="module")
def seaified(tmp_path_factory):
    """Each arm seaified into a folder of its own (not the input's)."""
    out = {}
    for arm in (PANDA, XARM):
        folder = tmp_path_factory.mktemp(f"{arm.name}_out")
        urdf = folder / f"{arm.name}_sea.urdf"
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")  # these presets hold: no warning but the model's
            result = seaify(arm.urdf, arm.seas, urdf)
        messages = [str(w.message) for w in caught]
        if arm is XARM:  # PyBullet zeroes two of its inertia tensors (the model checks say so)
            assert len(messages) == 2 and all(issubclass(w.category, ModelCheckWarning)
                                              for w in caught), messages  # fmt: skip
            assert "link 'link2'" in messages[0] and "link 'link3'" in messages[1]
            assert "triangle inequality is zeroed" in messages[0]
        else:
            assert messages == []
        out[arm.name] = (urdf, result)
    return out


@pytest.mark.parametrize("arm", [PANDA, XARM], ids=lambda a: a.name)
def test_output_loads_from_another_folder(arm, seaified, tmp_path, monkeypatch):
    """PyBullet, Pinocchio (urdfdom) and its mesh loader take the output from any folder."""
    urdf, result = seaified[arm.name]
    assert pin.WITH_URDFDOM  # Pinocchio parses URDF with urdfdom
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert not result.missing_meshes
    text = urdf.read_text()
    assert "package://" not in text
    client, body = _world(urdf)
    try:
        assert pb.getNumJoints(body, physicsClientId=client) > 0
    finally:
        pb.disconnect(client)
    model, collision, visual = pin.buildModelsFromUrdf(str(urdf))
    assert collision.ngeoms > 0 and visual.ngeoms > 0
    assert all(os.path.isabs(g.meshPath) for g in visual.geometryObjects if g.meshPath)
    assert {f"{s}_motor" for s in arm.seas} <= set(model.names)


def test_renamed_joint_references_follow(seaified):
    """xArm6's <transmission> of each seaified joint names the SEA's motor joint, reported."""
    urdf, result = seaified["xarm6"]
    text = urdf.read_text()
    for sea in XARM.seas:
        assert f'<joint name="{sea}_motor">' in text  # the transmission's
        assert f'<joint name="{sea}">' not in text
        assert any(f"joint '{sea}' is now '{sea}_motor'" in note for note in result.notes)


@pytest.mark.parametrize("arm", [PANDA, XARM], ids=lambda a: a.name)
def test_holds_then_a_push_reads_jtf_and_no_switch_follows(arm, seaified):
    urdf, _ = seaified[arm.name]
    run = Run(arm, urdf)
    try:
        rest_peak = dict.fromkeys(arm.seas, 0.0)
        while run.t < HOLD_S:
            if run.step() and run.t > SETTLE_S:
                for s in arm.seas:
                    rest_peak[s] = max(rest_peak[s], abs(run.robot.last_tau_interaction[s]))
        estimates, jtf = {s: [] for s in arm.seas}, {s: [] for s in arm.seas}
        end = RISE_S + PUSH_S + RELEASE_S
        while run.t < HOLD_S + end + AFTER_S:
            share = _push_profile(run.t - HOLD_S, RISE_S, PUSH_S, RELEASE_S)
            force = [share * f for f in PUSH_N] if share > 0 else None
            tick = run.step(force)
            in_window = RISE_S + PUSH_S - MEASURE_S <= run.t - HOLD_S < RISE_S + PUSH_S
            if tick and in_window:
                for s, value in run.jtf(PUSH_N).items():
                    jtf[s].append(value)
                    estimates[s].append(run.robot.last_tau_interaction[s])
        arm_angles = run.robot.arm_angles()
        for s in arm.seas:
            count = run.count(s)
            assert rest_peak[s] <= count, (s, rest_peak[s], count)
            expected, got = float(np.mean(jtf[s])), float(np.mean(estimates[s]))
            assert abs(got - expected) <= count + JTF_SHARE * abs(expected), (s, got, expected)
            assert abs(arm_angles[s] - arm.pose[s]) < math.radians(2.0), s
        assert run.switches == []  # a 5 N push stays under these thresholds: no switch at all
    finally:
        run.close()


def test_heavy_wrist_warns_yields_and_settles_without_false_switches(tmp_path):
    """The issue's case: an MX-106 (eq. 1 spring, tau0 0.537 N m) on the Panda's 0.74 kg m^2
    wrist. The design check warns (past the design torque and deflection); a push over the
    threshold makes it yield; once the push is gone the controller never switches again (load-
    aware damping and recovery)."""
    arm = Arm(PANDA.name, PANDA.urdf, {"panda_joint4": "ph54-200-eq1",
              "panda_joint6": "mx106-eq1"}, PANDA.pose, PANDA.hand)  # fmt: skip
    urdf = tmp_path / "panda_wrist.urdf"
    with pytest.warns(SizingWarning, match=r"panda_joint6: warning \(past the design torque"):
        result = seaify(arm.urdf, arm.seas, urdf)
    check = result.checks["panda_joint6"]
    assert check.load_max_nm > check.design_torque_nm and check.verdict == "warning"
    with pytest.warns(SizingWarning, match="panda_joint6"):
        run = Run(arm, urdf)
    try:
        rise = release = 0.2  # a quick push and a quick let-go [s]
        end = rise + PUSH_S + release
        while run.t < HOLD_S + end + AFTER_S:
            share = _push_profile(run.t - HOLD_S, rise, PUSH_S, release)
            run.step([share * f for f in PUSH_N] if share > 0 else None)
        during = [t for t, name, _ in run.switches if name == "panda_joint6" and t < HOLD_S + end]
        # once the push is gone: back to nominal at most, never into compensation again
        false = [(t, name) for t, name, on in run.switches if t >= HOLD_S + end and on]
        assert during, "the push over the threshold makes the wrist yield"
        assert false == []
        assert abs(
            run.robot.arm_angles()["panda_joint6"] - arm.pose["panda_joint6"]
        ) < math.radians(2.0)
    finally:
        run.close()


def test_inertial_estimate_stays_quiet_untouched_on_heavy_links(seaified):
    """estimator.inertial on the Panda (0.74 and 1.76 kg m^2 on a 0.3 deg encoder): the estimator
    lowers its velocity filter or drops the term where quantisation would read as a push, and
    the arm holds 5 s untouched without a single switch."""
    urdf, _ = seaified["panda"]
    with pytest.warns(EstimatorWarning) as said:
        run = Run(PANDA, urdf, estimator=EstimatorConfig(inertial=True))
    try:
        estimator = run.robot.estimator
        assert "panda_joint6" not in estimator.inertial_seas  # 0.74 kg m^2 on a 0.717 N m tau0
        assert estimator.velocity_filter_hz < EstimatorConfig().velocity_filter_hz
        assert any("no inertial term on panda_joint6" in str(w.message) for w in said)
        while run.t < HOLD_S:
            run.step()
        assert run.switches == []
    finally:
        run.close()
