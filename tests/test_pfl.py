"""ISO/TS 15066 power and force limiting (``sea_arm.safety.pfl``, ``sea-arm pfl``).

Effective masses are checked against a closed form (a single link: I / r^2 along the tangent),
against MuJoCo's own mass matrix and Jacobians, and against the theorem that holding coordinates
never lowers an effective mass; the gesture analysis and the command through the CLI."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from sea_arm.catalogue import DYNAMIXEL
from sea_arm.config import default_config
from sea_arm.model import ROBOTS, RobotModel
from sea_arm.safety.pfl import REGIONS, ContactInertia, gesture_speeds, permissible_speed_m_s
from sea_arm.safety.pfl.body_model import reduced_mass_kg, transferred_energy_j
from sea_arm.safety.pfl.contact import Surface
from sea_arm.safety.pfl.effective_mass import LIMITS, reflected_inertias
from sea_arm.safety.pfl.gesture import contact_summary, moving_links
from sea_arm.safety.pfl.surface import outer_points
from sea_arm.safety.verdict import judge, pfl_failures

ROOT = Path(__file__).resolve().parents[1]
CLOSED_FORM_REL = 1e-9  # effective mass vs closed form / MuJoCo, relative [-]
MUJOCO_REL = 1e-6
ORDER_REL = 1e-9  # "held coordinates never lower a mass" up to round-off, relative [-]
MOTOR_SIDE_REL = 1e-4  # the SEA mass with the motor joints free vs locked / J_m x10 [-]
FINITE_DIFFERENCE_M_S = 1e-6  # Jacobian speed vs central difference of positions [m/s]
POSES = 40  # seeded random arm poses per property


def _arm() -> tuple[RobotModel, ContactInertia]:
    model = RobotModel(ROBOTS["arm"].urdf)
    return model, ContactInertia.from_config(model, default_config("arm"))


def _random_q(model: RobotModel, rng) -> np.ndarray:
    pose = {}
    for name in model.dof_names:
        low, high = model.position_limits[name]
        pose[name] = float(rng.uniform(low, high))
    return model.q_from_dict(pose)


def _unit(rng) -> np.ndarray:
    u = rng.normal(size=3)
    return u / np.linalg.norm(u)


# --- effective mass -------------------------------------------------------------------------


def _link_inertial(robot: ET.Element, name: str):
    inertial = next(link for link in robot.iter("link") if link.get("name") == name).find(
        "inertial"
    )
    mass = float(inertial.find("mass").get("value"))
    com = np.array([float(v) for v in inertial.find("origin").get("xyz").split()])
    iyy = float(inertial.find("inertia").get("iyy"))
    return mass, com, iyy


def test_single_link_effective_mass_is_its_inertia_over_r_squared():
    """The bench (one SEA in the vertical x-z plane, axis -y): at the tip, r = 0.15 m from the
    axis, along the tangent, m = I / r^2 with I the link's inertia about the axis from the URDF's
    numbers; obliquely at phi from the tangent, m / cos^2(phi); radially the tip cannot move."""
    path = ROBOTS["bench"].urdf
    robot = ET.parse(path).getroot()
    inertia_out = 0.0  # bench_arm + bench_tip about the spring axis (through the link origin)
    for name, offset in (("bench_arm", np.zeros(3)), ("bench_tip", np.array([0, 0, -0.15]))):
        mass, com, iyy = _link_inertial(robot, name)
        lever = com + offset
        inertia_out += iyy + mass * (lever[0] ** 2 + lever[2] ** 2)
    inertia_hub = _link_inertial(robot, "bench_hub")[2]
    rotor = DYNAMIXEL["MX-28"].armature_kg_m2
    model = RobotModel(path)
    contact = ContactInertia(model, {"bench_motor": rotor})
    radius = 0.15
    expected = {
        "sea": inertia_out / radius**2,
        "locked": (inertia_out + inertia_hub + rotor) / radius**2,
        "rigid_sim": (inertia_out + inertia_hub + rotor) / radius**2,  # no joint upstream
    }
    for motor_deg, spring_deg in ((0.0, 0.0), (60.0, 5.0), (135.0, -8.0)):
        q = model.q_from_dict(
            {"bench_motor": math.radians(motor_deg), "bench_spring": math.radians(spring_deg)}
        )
        tip = model.frame_position(q, "bench_tip") - model.frame_position(q, "bench_arm")
        radial = tip / np.linalg.norm(tip)
        tangent = np.cross(np.array([0.0, -1.0, 0.0]), radial)
        for limit, mass in expected.items():
            along = contact.effective_mass(q, "bench_tip", (0, 0, 0), tangent, limit)
            assert along == pytest.approx(mass, rel=CLOSED_FORM_REL), limit
            phi = math.radians(50.0)
            oblique = math.cos(phi) * tangent + math.sin(phi) * radial
            assert contact.effective_mass(q, "bench_tip", (0, 0, 0), oblique, limit) == (
                pytest.approx(mass / math.cos(phi) ** 2, rel=CLOSED_FORM_REL)
            )
            assert math.isinf(contact.effective_mass(q, "bench_tip", (0, 0, 0), radial, limit))
        # the hardware's masses: links x 1.5 and a 0.1 kg payload at the tip add s I / r^2 + m
        heavier = ContactInertia(model, {"bench_motor": rotor}, 1.5, 0.1, "bench_tip")
        assert heavier.effective_mass(q, "bench_tip", (0, 0, 0), tangent, "sea") == (
            pytest.approx(1.5 * expected["sea"] + 0.1, rel=CLOSED_FORM_REL)
        )


def test_effective_mass_matches_mujoco():
    """The same URDF compiled by MuJoCo (armature as dof_armature): its mass matrix and point
    Jacobians give the same effective masses, all joints free (sea) and springs held (locked),
    at seeded poses, at the palm and on the forearm, in random directions."""
    pytest.importorskip("mujoco")
    import mujoco

    from sea_arm.validation.mujoco_model import MujocoArm

    model, contact = _arm()
    reference = MujocoArm(ROBOTS["arm"].urdf)
    for joint, value in reflected_inertias(model, default_config("arm")).items():
        reference.set_armature(joint, value)
    names = model.dof_names
    dofs = [reference.dof(n) for n in names]
    springs = {s.spring for s in model.seas}
    free = {"sea": names, "locked": [n for n in names if n not in springs]}
    rng = np.random.default_rng(19)
    for _ in range(10):
        q = _random_q(model, rng)
        reference.set_state({n: q[model.v_index[n]] for n in names})
        full = reference.mass_matrix(names)
        for link, point in (("palm", (0.0, 0.0, 0.0)), ("forearm_link", (0.01, 0.0, -0.12))):
            body = reference.body(link)
            world = reference.data.xpos[body] + reference.data.xmat[body].reshape(3, 3) @ point
            jacp = np.zeros((3, reference.model.nv))
            mujoco.mj_jac(reference.model, reference.data, jacp, None, world, body)
            jac = jacp[:, dofs]
            u = _unit(rng)
            for limit, joints in free.items():
                idx = [names.index(n) for n in joints]
                mobility = jac[:, idx] @ np.linalg.solve(full[np.ix_(idx, idx)], jac[:, idx].T)
                theirs = 1.0 / (u @ mobility @ u)
                ours = contact.effective_mass(q, link, point, u, limit)
                assert ours == pytest.approx(theirs, rel=MUJOCO_REL), (link, limit)


def test_sea_decoupled_effective_mass_is_never_above_rigid():
    """At every outer point and reference point of seeded random poses, in random directions,
    the SEA-decoupled effective mass is at most the springs-locked one (a theorem: holding
    coordinates never lowers an effective mass) and at most the simulated rigid baseline's."""
    model, contact = _arm()
    groups = outer_points(model.urdf_path, moving_links(model))
    groups = [(g.link, g.points_m) for g in groups] + [("palm", np.zeros((1, 3)))]
    rng = np.random.default_rng(7)
    tested = 0
    for _ in range(POSES):
        contact.update(_random_q(model, rng))
        for link, points in groups:
            _, jacobians = contact.point_jacobians(link, points)
            directions = rng.normal(size=(len(points), 3))
            directions /= np.linalg.norm(directions, axis=1, keepdims=True)
            from sea_arm.safety.pfl.effective_mass import effective_mass_along

            mass = {
                lim: effective_mass_along(contact.mobility(jacobians, lim), directions)
                for lim in LIMITS
            }
            assert np.all(mass["sea"] <= mass["locked"] * (1 + ORDER_REL))
            assert np.all(mass["sea"] <= mass["rigid_sim"] * (1 + ORDER_REL))
            tested += len(points)
    assert tested >= POSES * 50


def test_the_motor_side_does_not_take_part():
    """With the springs free the SEA motors' rotors are out of the contact's path: locking the
    SEA motor joints instead (Pinocchio's M and palm Jacobian, restricted by hand) gives the same
    mass, and ten times the SEA motors' J_m changes nothing; with the springs locked it does."""
    model = RobotModel(ROBOTS["arm"].urdf)
    armature = reflected_inertias(model, default_config("arm"))
    heavy = dict(armature)
    for sea in model.seas:
        heavy[sea.motor] *= 10.0
    nominal, heavier = ContactInertia(model, armature), ContactInertia(model, heavy)
    model.set_armature(armature)
    motors = {model.v_index[s.motor] for s in model.seas}
    free = [v for v in range(model.model.nv) if v not in motors]
    rng = np.random.default_rng(3)
    for _ in range(POSES):
        q = _random_q(model, rng)
        u = _unit(rng)
        jac = model.frame_jacobian_translation(q, "palm")[:, free]
        block = model.mass_matrix(q)[np.ix_(free, free)]
        motors_locked = 1.0 / (u @ jac @ np.linalg.solve(block, jac.T) @ u)
        sea = nominal.effective_mass(q, "palm", (0, 0, 0), u, "sea")
        assert sea == pytest.approx(motors_locked, rel=MOTOR_SIDE_REL)
        assert heavier.effective_mass(q, "palm", (0, 0, 0), u, "sea") == pytest.approx(
            sea, rel=MOTOR_SIDE_REL
        )
        locked = nominal.effective_mass(q, "palm", (0, 0, 0), u, "locked")
        assert heavier.effective_mass(q, "palm", (0, 0, 0), u, "locked") > locked * 1.01


def test_point_jacobians_match_finite_differences():
    """The outer points' velocities J_p qd equal the central difference of their positions."""
    model, contact = _arm()
    group = next(g for g in outer_points(model.urdf_path, moving_links(model))
                 if g.link == "forearm_link")  # fmt: skip
    rng = np.random.default_rng(5)
    step = 1e-6
    for _ in range(5):
        q, rate = _random_q(model, rng), rng.normal(size=model.model.nv)
        contact.update(q)
        _, jacobians = contact.point_jacobians(group.link, group.points_m)
        ahead = contact.point_jacobians  # positions after moving along the rate
        contact.update(pin.integrate(contact.model, q, rate * step))
        forward = ahead(group.link, group.points_m)[0]
        contact.update(pin.integrate(contact.model, q, -rate * step))
        backward = ahead(group.link, group.points_m)[0]
        np.testing.assert_allclose(jacobians @ rate, (forward - backward) / (2 * step),
                                   atol=FINITE_DIFFERENCE_M_S)  # fmt: skip


# --- body model and contacts ----------------------------------------------------------------


def test_permissible_speed_and_energy_follow_iso_annex_a():
    hand = REGIONS["hand"]
    mu = 1.0 / (1.0 / 0.6 + 1.0 / 0.3)
    assert reduced_mass_kg(0.6, 0.3) == pytest.approx(mu)
    assert permissible_speed_m_s(hand, 0.3) == pytest.approx(280.0 / math.sqrt(mu * 75e3))
    # an immovable direction: the body's own mass alone
    assert permissible_speed_m_s(REGIONS["chest"], math.inf) == pytest.approx(
        280.0 / math.sqrt(40.0 * 25e3)
    )
    # a sharp surface: the force at which it reaches the pressure limit sets the force
    assert hand.permissible_transient_force_n(200.0) == 200.0
    assert hand.permissible_transient_force_n() == 280.0
    assert REGIONS["face"].transient_force_n == 0.0
    assert permissible_speed_m_s(REGIONS["face"], 0.2) == 0.0
    assert transferred_energy_j(280.0, hand) == pytest.approx(280.0**2 / (2 * 75e3))
    tube = [Surface("forearm_link", "line", 0.022, 0.2, "cylinder side")]
    bump = contact_summary(51.0, REGIONS["lower_arm"], True, tube)
    assert bump["energy_j"] == pytest.approx(51.0**2 / 80e3)
    assert bump["energy_limit_j"] == pytest.approx(320.0**2 / 80e3)
    # the forearm's three areas judged; muscle and nerve (180) have the lowest limit
    assert len(bump["pressure_by_area"]) == 3
    assert bump["pressure_limit_n_per_cm2"] == 360.0 and bump["pass"]
    grip = contact_summary(150.0, REGIONS["hand"], False, tube)
    assert not grip["pass"] and grip["force_limit_n"] == 140.0


def test_verdict_judges_the_declared_regions_and_the_face_never_passes():
    face = {"transient_contact_allowed": False, "pass": False, "min_margin_m_s": -1.0}
    pfl = {"regions_judged": ["hand", "face"], "contact": None,
           "by_region": {"hand": {"pass": True}, "face": face}}  # fmt: skip
    failures = pfl_failures(pfl)
    assert len(failures) == 1 and "face: no transient contact allowed" in failures[0]
    pfl["regions_judged"] = ["hand"]
    assert pfl_failures(pfl) == []


# --- along gestures, through the CLI -------------------------------------------------------


def _cli(*argv, cwd: Path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}  # this checkout's package, not another
    return subprocess.run([sys.executable, "-m", "sea_arm.cli", *argv], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)  # fmt: skip


@pytest.fixture(scope="module")
def wave_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("pfl") / "wave"
    done = _cli("pfl", "wave", "--json", "--out", str(out), cwd=out.parent)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout), out


def test_pfl_wave_json_gives_each_region_a_minimum_margin_and_its_instant(wave_run):
    result, out = wave_run
    assert set(result["regions"]) == set(REGIONS)
    duration = json.loads((out / "metrics.json").read_text())["gesture_duration_s"]
    for name, row in result["regions"].items():
        assert isinstance(row["min_margin_m_s"], float), name
        assert 0.0 <= row["time_s"] <= duration and row["link"], name
        assert row["speed_m_s"] > 0.0
        assert row["min_margin_m_s"] == pytest.approx(
            row["permissible_speed_m_s"] - row["speed_m_s"]
        )
        masses = row["effective_mass_kg"]
        assert masses["sea"] <= masses["locked"]
        speeds = row["permissible_speed_by_limit_m_s"]
        assert speeds["sea"] >= speeds["locked"]  # the spring buys permissible speed
        if REGIONS[name].transient_allowed:
            assert row["speed_use_by_limit"]["sea"] <= row["speed_use_by_limit"]["locked"]
            assert row["speed_use"] == pytest.approx(row["speed_use_by_limit"]["sea"])
    for name in result["regions_judged"]:
        assert result["regions"][name]["pass"], name
    assert result["pass"] is True  # the exit status was 0
    assert json.loads((out / "pfl.json").read_text())["pass"] is True
    assert (out / "pfl.png").stat().st_size > 10_000 and (out / "pfl.json").is_file()
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["pfl"]["by_region"]["hand"] == result["regions"]["hand"]
    assert "pfl" in judge(metrics, {}).checked and pfl_failures(metrics["pfl"]) == []


def test_sea_mass_never_above_rigid_along_the_wave(wave_run):
    """At every logged instant and outer point of the simulated wave."""
    _, out = wave_run
    model, contact = _arm()
    log = dict(np.load(out / "log.npz"))
    speeds = gesture_speeds(log, contact)
    for lim in ("locked", "rigid_sim"):
        assert np.all(speeds.mass_kg["sea"] <= speeds.mass_kg[lim] * (1 + ORDER_REL)), lim
    assert speeds.mass_kg["sea"].size >= 700 * 40


def test_pfl_wave_face_is_never_a_silent_pass(tmp_path):
    out = tmp_path / "face"
    done = _cli("pfl", "wave", "--region", "face", "--out", str(out), cwd=tmp_path)
    # the face is not among the wave's judged regions: shown failing, and the verdict (every
    # declared region, whatever --region shows) says why it does not count (exit 0)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[0] == (
        "pfl wave: pass (hand, lower_arm, upper_arm, chest); shown, not judged for wave: face"
    )
    row = next(line for line in done.stdout.splitlines() if line.startswith("face"))
    assert float(row.split()[1]) < 0.0
    assert "FAIL: no transient contact allowed" in row
    result = json.loads((out / "pfl.json").read_text())
    assert list(result["regions"]) == ["face"]
    face = result["regions"]["face"]
    assert face["min_margin_m_s"] < 0.0 and face["pass"] is False
    assert face["permissible_speed_m_s"] == 0.0 and "no transient contact" in face["rule"]


def test_a_too_fast_wave_fails_and_runs_compliant_at_its_speed_scale(tmp_path):
    """A wave raised and lowered in 0.7 s passes the hand's permissible speed; the command gives
    the scale, runs the gesture at it, and the slowed run complies; the verdict says so."""
    out = tmp_path / "fast"
    fast = ["--set", "scenario.raise_s=0.7", "--set", "scenario.lower_s=0.7"]
    done = _cli("pfl", "wave", "--region", "hand", "--run-scaled", "--json", "--out", str(out),
                *fast, cwd=tmp_path)  # fmt: skip
    assert done.returncode == 1, done.stderr  # the gesture as configured fails
    result = json.loads(done.stdout)
    assert result["pass"] is False and result["scaled"]["pass"] is True
    assert result["judged_pass"] == {
        "hand": False,
        "lower_arm": True,
        "upper_arm": True,
        "chest": True,
    }  # all declared, though one is shown
    hand = result["regions"]["hand"]
    assert hand["min_margin_m_s"] < 0.0 and not hand["pass"]
    assert 0.5 < result["speed_scale"] < 1.0
    assert hand["speed_scale"] == pytest.approx(hand["permissible_speed_m_s"] / hand["speed_m_s"])
    scaled = result["scaled"]
    assert scaled["ran"] and scaled["keys"]["raise_s"] == pytest.approx(0.7 / result["speed_scale"])
    assert scaled["regions"]["hand"]["pass"]
    fast = judge(json.loads((out / "metrics.json").read_text()), {})
    assert any(f.startswith("hand: faster than") for f in fast.failures)
    slowed = judge(json.loads((out / "scaled" / "metrics.json").read_text()), {})
    assert not any("faster than" in f for f in slowed.failures)


def test_pfl_refuses_bad_input_in_one_line_before_any_work(tmp_path):
    for argv, key in (
        (["pfl", "bench-sine"], "bench-sine"),
        (["pfl", "wave", "--region", "elbow"], "elbow"),
        (["pfl", "wave", "--set", "scenario.frequency_hz=99"], "frequency_hz"),
        (["pfl", "handshake", "--out", str(tmp_path / "afile")], "--out"),
    ):
        (tmp_path / "afile").write_text("not a folder")
        done = _cli(*argv, cwd=tmp_path)
        lines = done.stderr.strip().splitlines()
        assert done.returncode == 2 and len(lines) == 1, done.stderr
        assert lines[0].startswith("error:") and key in lines[0]
        assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_the_bump_and_the_grip_carry_their_energy_and_pressure():
    """wave-bump (transient, lower arm) and handshake (quasi-static grip, hand): energy F^2/2K
    and pressure over the stated area against the region's limits; the bump's impact against the
    two-body model (the SEA's lower effective mass predicts a lower peak force)."""
    from sea_arm import scenarios
    from sea_arm.runner import build_config

    contacts = {}
    for name, region, kind in (("wave-bump", "lower_arm", "transient"),
                               ("handshake", "hand", "quasi-static")):  # fmt: skip
        metrics = scenarios.get(name).run(build_config(name)).metrics
        contact = contacts[name] = metrics["pfl"]["contact"]
        body = REGIONS[region]
        force = metrics["peak_contact_force_n"]
        assert (contact["region"], contact["kind"], contact["peak_force_n"]) == (
            region,
            kind,
            force,
        )
        assert contact["energy_j"] == pytest.approx(force**2 / (2 * body.spring_constant_n_per_m))
        # a Hertz peak: 4/pi (a line contact) to 3/2 (a point) of the mean over its area
        mean = force / contact["contact_area_cm2"]
        assert 4 / math.pi * mean * (1 - 1e-9) <= contact["pressure_n_per_cm2"] <= 1.5 * mean
        assert contact["pass"]
    impact = contacts["wave-bump"]["impact"]
    assert impact["link"] == "forearm_link" and impact["closing_speed_m_s"] > 0.1
    predicted = impact["predicted_peak_force_n"]
    assert predicted["sea"] < predicted["locked"]
    assert impact["simulated_peak_force_n"] == contacts["wave-bump"]["peak_force_n"]
    assert "impact" not in contacts["handshake"]
