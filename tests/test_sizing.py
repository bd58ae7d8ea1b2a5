"""The design check against a closed form (a point-mass pendulum), the spring's inverse law, the
load-aware damping, the estimator's quiet velocity filter and the smooth recovery."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sea_arm.actuator.spring import SpringModel
from sea_arm.config import EstimatorConfig, ServoConfig, SpringConfig
from sea_arm.control.hybrid import HybridInputs, HybridParams, HybridState, hybrid_step
from sea_arm.model import RobotModel
from sea_arm.robot import seaify
from sea_arm.robot.estimator import QUIET_SHARE, InteractionEstimator, _filter_gains
from sea_arm.robot.seaify import SeaPreset
from sea_arm.robot.sizing import TARGET_DAMPING_RATIO, check_design, damping_for_ratio

G = 9.81  # [m/s^2]
MASS, LENGTH, IYY = 0.8, 0.25, 2e-3  # the pendulum [kg, m, kg m^2]
CLOSED_FORM_TOL = 1e-9  # [N m], [N m/rad], [kg m^2]: Pinocchio vs the closed form


def _pendulum(tmp_path):
    urdf = tmp_path / "pendulum.urdf"
    urdf.write_text(
        "<robot name='p'><link name='base'/>"
        f"<link name='arm'><inertial><origin xyz='{LENGTH} 0 0'/><mass value='{MASS}'/>"
        f"<inertia ixx='{IYY}' iyy='{IYY}' izz='{IYY}' ixy='0' ixz='0' iyz='0'/></inertial></link>"
        "<joint name='j' type='revolute'><parent link='base'/><child link='arm'/>"
        "<axis xyz='0 1 0'/><limit lower='-1.5707963' upper='1.5707963' effort='5' "
        "velocity='1'/></joint></robot>"
    )
    return urdf


def test_check_matches_the_pendulums_closed_form(tmp_path):
    """g = -m g l cos q: the largest load m g l at q = 0, gravity's stiffness m g l sin q down to
    -m g l at the range's end, the load inertia I + m l^2."""
    servo = ServoConfig(model="XM430-W350")
    spring = SpringConfig(ks_nm_per_deg=0.287, tau0_nm=0.7)
    out = tmp_path / "p_sea.urdf"
    result = seaify(_pendulum(tmp_path), {"j": SeaPreset(servo, spring, damping_ratio=0.3)}, out)
    check = result.checks["j"]
    mgl = MASS * G * LENGTH
    assert check.load_max_nm == pytest.approx(mgl, abs=CLOSED_FORM_TOL)
    assert check.gravity_stiffness_nm_per_rad == pytest.approx(-mgl, abs=1e-6)
    assert check.load_inertia_kg_m2 == pytest.approx(IYY + MASS * LENGTH**2, abs=CLOSED_FORM_TOL)
    assert check.linear_deflection_deg == pytest.approx(mgl / 0.287, rel=1e-9)
    assert check.verdict == "ok"
    # the damping the sidecar got: 2 zeta sqrt(Ks I)
    damping = result["j"].spring.damping_nm_s_per_rad
    expected = 2 * 0.3 * math.sqrt(math.degrees(0.287) * (IYY + MASS * LENGTH**2))
    assert damping == pytest.approx(expected, rel=1e-3)
    assert damping_for_ratio(0.287, IYY + MASS * LENGTH**2, 0.3) == pytest.approx(expected)
    assert TARGET_DAMPING_RATIO == 0.3
    # too soft a spring for the load: past its stop, refused; too weak a servo: over the cap
    soft = check_design(RobotModel(out), {"j": servo}, {"j": SpringConfig(ks_nm_per_deg=0.1)})
    assert soft["j"].verdict == "refused" and soft["j"].past_stop_share > 0
    weak = ServoConfig(model="XM430-W350", torque_limit=200)  # 0.95 N m < m g l = 1.96 N m
    over = check_design(RobotModel(out), {"j": weak}, {"j": spring})
    assert over["j"].over_cap_share > 0 and "exceeds the cap" in over["j"].line()


@pytest.mark.parametrize("curve", [False, True])
def test_the_inverse_spring_law_includes_the_stop(tmp_path, curve):
    cfg = SpringConfig(ks_nm_per_deg=0.066)
    if curve:
        path = tmp_path / "curve.csv"
        rows = [(d, 0.066 * d * (1 + 0.002 * d * d)) for d in np.linspace(-15, 15, 31)]
        path.write_text("deflection_deg,torque_nm\n" + "".join(f"{d},{t}\n" for d, t in rows))
        cfg = SpringConfig(ks_nm_per_deg=0.066, curve_csv=str(path))
    spring = SpringModel.from_config(cfg)
    for torque in (-3.0, -0.5, 0.0, 0.3, spring.stop_torque_nm, 1.2, 5.0):
        deflection = spring.deflection_for_torque(torque)
        assert -spring.torque(deflection, 0.0) == pytest.approx(torque, abs=1e-9)
    assert spring.deflection_for_torque(5.0) > spring.hard_stop_rad


def test_quiet_filter_bounds_the_inertial_noise(tmp_path):
    """On the pendulum with a 0.3 deg spring encoder, the chosen cut-off keeps the l1 bound of
    the quantisation noise under QUIET_SHARE x tau0; a tiny tau0 drops the term."""
    out = tmp_path / "p_sea.urdf"
    seaify(_pendulum(tmp_path), {"j": "xm430-eq1"}, out)
    model = RobotModel(out)
    springs = {"j": SpringModel.from_config(SpringConfig(ks_nm_per_deg=0.287))}
    steps = [2 * math.pi / 4096, math.radians(0.3)]  # motor, spring (Pinocchio order)
    dt = 0.01
    cfg = EstimatorConfig(inertial=True, velocity_filter_hz=20.0)
    with pytest.warns(UserWarning, match=r"velocity filter \d"):
        quiet = InteractionEstimator(model, springs, cfg, dt, quiet=(steps, {"j": 0.5}))
    assert 2.0 <= quiet.velocity_filter_hz < 20.0 and quiet.inertial_seas == {"j"}
    inertia = model.largest_inertias()
    h_v, h_a = _filter_gains(quiet.velocity_filter_hz, dt)
    v = model.v_index["j_spring"]
    noise = h_a * float(inertia[v] @ (0.5 * np.asarray(steps))) + h_v * 0.03 * 0.5 * steps[1]
    assert noise <= QUIET_SHARE * 0.5 * 1.0001
    with pytest.warns(UserWarning, match="no inertial term on j"):
        dropped = InteractionEstimator(model, springs, cfg, dt, quiet=(steps, {"j": 0.02}))
    assert dropped.inertial_seas == set()
    q = np.array([0.1, math.radians(0.3)])
    g = model.gravity(q)[v]
    assert dropped.estimate(q)["j"] == pytest.approx(g - springs["j"].torque(q[v], 0.0))


def test_smooth_recovery_bounds_the_offsets_acceleration():
    accel = 0.5  # [rad/s^2]
    params = HybridParams(0.2, -3.0, 3.0, 5.0, recovery_acceleration_rad_s2=accel)
    state = HybridState(offset_rad=0.4, compensating=True, offset_rate_rad_s=1.0)
    inputs = HybridInputs(0.0, 0.0, 0.4, 0.0)  # untouched: back to nominal
    rates, offsets, dt = [], [], 0.01
    for _ in range(600):
        _, state = hybrid_step(params, state, inputs, dt)
        rates.append(state.offset_rate_rad_s)
        offsets.append(state.offset_rad)
    assert offsets[-1] < 1e-4 and min(offsets) >= 0.0  # home, without overshoot
    assert rates[0] == pytest.approx(-accel * dt)  # from rest, not from the yield's speed
    assert max(abs(b - a) for a, b in zip(rates, rates[1:], strict=False)) <= accel * dt + 1e-12
    # inf: the paper's exponential, unchanged
    plain = HybridParams(0.2, -3.0, 3.0, 5.0)
    _, state = hybrid_step(plain, HybridState(offset_rad=0.4), inputs, dt)
    assert state.offset_rad == pytest.approx(0.4 * math.exp(-dt / 0.5))
