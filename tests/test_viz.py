"""meshcat inspection: scene contents, the loopback-only viewer, replays in a real browser, and
results that survive a viewer failure."""

from __future__ import annotations

import os
import shutil
import subprocess

import numpy as np
import pytest

from sea_arm.cli import main
from sea_arm.model import RobotModel
from sea_arm.presets import ROBOTS
from sea_arm.runner import build_config, run_scenario
from sea_arm.viz.scene import ARROW_M_PER_N, SHELL_SHOWN, RunScene, urdf_visuals

CHROMIUM = shutil.which("chromium")


@pytest.fixture(scope="module")
def hold_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("wave-hold")
    run_scenario("wave-hold", build_config("wave-hold"), out)
    return out, dict(np.load(out / "log.npz"))


def _scene(log):
    scene = RunScene(RobotModel(ROBOTS["arm"].urdf), log)
    scene.build()
    return scene, scene.animation()


def test_one_node_per_link(hold_run):
    _, log = hold_run
    scene, _ = _scene(log)
    links = scene.window.tree["meshcat"]["sea_arm"]["links"]
    expected = {v.link for v in urdf_visuals(ROBOTS["arm"].urdf)}
    assert set(links) == expected
    assert "forearm_link" in expected and "torso" in expected


def test_colours_follow_the_mode_log(hold_run):
    _, log = hold_run
    scene, animation = _scene(log)
    clip = next(c for p, c in animation.clips.items() if p.lower().endswith("compensation_8"))
    track = clip.tracks["scale"]
    shown = np.array([v == SHELL_SHOWN for v in track.values])
    mode = log["elbow.mode"][:: scene.stride][: len(shown)] > 0
    np.testing.assert_array_equal(shown, mode)
    assert shown.any() and not shown.all()


def test_arrow_follows_the_force_log(hold_run):
    _, log = hold_run
    scene, animation = _scene(log)
    clip = next(c for p, c in animation.clips.items() if p.lower().endswith("person/force"))
    lengths = np.array([v[1] for v in clip.tracks["scale"].values])
    force = np.stack([log[f"human.force_{a}"] for a in "xyz"], axis=1)[:: scene.stride]
    touching = log["human.touching"][:: scene.stride] > 0
    expected = np.where(touching, np.linalg.norm(force, axis=1), 0.0) * ARROW_M_PER_N
    np.testing.assert_allclose(lengths, np.maximum(expected, 1e-6), rtol=1e-9)
    assert lengths.max() > 0.05  # the person pulled


def test_run_writes_replay_and_report(hold_run):
    out, _ = hold_run
    replay = (out / "replay.html").read_text()
    assert "MeshCat.Viewer" in replay and "handle_command_bytearray" in replay
    report = (out / "report.html").read_text()
    assert 'href="replay.html"' in report and "iso15066.margin" in report
    assert 'class="ok"' in report  # the ISO margins are coloured
    size = (out / "replay.html").stat().st_size
    assert size < 3_000_000  # sub-sampled to 25 fps


def test_a_run_without_viz_starts_no_server(tmp_path, monkeypatch):
    calls = []
    real = subprocess.Popen

    def spy(args, *a, **k):
        calls.append(args)
        return real(args, *a, **k)

    monkeypatch.setattr(subprocess, "Popen", spy)
    assert main(["run", "wave", "--quiet", "--out", str(tmp_path / "w")]) == 0
    assert not any("sea_arm.viz.server" in " ".join(map(str, c)) for c in calls)


def test_viewer_listens_on_loopback_only_and_stops():
    import psutil

    from sea_arm.viz.live import LiveWindow

    window = LiveWindow()
    try:
        assert window.web_url.startswith("http://127.0.0.1:")
        process = psutil.Process(window.process.pid)
        listening = [c for c in process.net_connections(kind="inet") if c.status == "LISTEN"]
        assert len(listening) >= 2  # websocket/web and ZMQ
        for connection in listening:
            assert connection.laddr.ip in ("127.0.0.1", "::1"), connection
    finally:
        window.close()
    assert window.process.poll() is not None  # the server is gone


def test_viewer_failure_keeps_the_results(tmp_path, capsys, monkeypatch):
    from sea_arm.viz import live

    def broken(self, host="127.0.0.1"):
        raise live.ViewerError("port 7000 taken")

    monkeypatch.setattr(live.LiveWindow, "__init__", broken)
    out = tmp_path / "run"
    status = main(["run", "wave", "--quiet", "--viz", "meshcat", "--out", str(out)])
    err = capsys.readouterr().err
    assert status == 3 and "meshcat viewer failed: port 7000 taken" in err
    assert (out / "metrics.json").exists() and (out / "replay.html").exists()


def test_server_that_dies_is_reported():
    from sea_arm.viz import live

    window = live.LiveWindow()
    try:
        window.socket.setsockopt(live.zmq.RCVTIMEO, 500)
        window.process.kill()
        window.process.wait()
        import meshcat.geometry as g
        from meshcat.commands import SetObject

        with pytest.raises(live.ViewerError, match="stopped answering"):
            window.send(SetObject(g.Box([0.1, 0.1, 0.1]), path=live_path()))
    finally:
        window.close()


def live_path():
    from meshcat.path import Path

    return Path(("meshcat", "probe"))


def _screenshot(page, png, budget_ms, profile):
    subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--enable-unsafe-swiftshader",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            f"--user-data-dir={profile}",
            "--window-size=640,480",
            f"--virtual-time-budget={budget_ms}",
            f"--screenshot={png}",
            f"file://{page}",
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )
    from PIL import Image

    return np.asarray(Image.open(png).convert("RGB")).astype(int)


def test_replay_in_a_real_browser(hold_run, tmp_path):
    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is missing in CI: .ci/run installs it")
        pytest.skip("chromium is not installed (apt-get install chromium)")
    out, _ = hold_run
    early = _screenshot(out / "replay.html", tmp_path / "early.png", 400, tmp_path / "p1")
    late = _screenshot(out / "replay.html", tmp_path / "late.png", 2500, tmp_path / "p2")
    # meshcat's background is a blue gradient: the robot is the grey (printed) and dark pixels
    robot = lambda img: (np.abs(img[:, :, 0] - img[:, :, 2]) < 40) & (img[:, :, 1] > 60)  # noqa: E731
    assert robot(early).sum() > 2000 and robot(late).sum() > 2000  # the arm and torso are drawn
    moved = np.abs(early - late).sum(axis=2) > 60
    assert moved.sum() > 1500  # the arm moved between the two instants


def test_server_dying_during_playback_keeps_the_results(tmp_path, capsys, monkeypatch):
    """A real loopback server, killed after the scene is sent: the CLI says what failed (exit 3)
    and the run's files are all there."""
    from sea_arm.viz import live

    real_send = live.LiveWindow.send
    sent = {"n": 0}

    def send_then_die(self, command):
        sent["n"] += 1
        if sent["n"] == 40:  # mid-playback
            self.socket.setsockopt(live.zmq.RCVTIMEO, 500)
            self.process.kill()
            self.process.wait()
        return real_send(self, command)

    monkeypatch.setattr(live.LiveWindow, "send", send_then_die)
    out = tmp_path / "run"
    status = main(
        ["run", "wave", "--quiet", "--viz", "meshcat", "--viz-speed", "50", "--out", str(out)]
    )
    err = capsys.readouterr().err
    assert status == 3
    assert "meshcat viewer failed" in err and "stopped answering" in err and str(out) in err
    for name in ("config.toml", "metrics.json", "log.npz", "replay.html", "report.html"):
        assert (out / name).exists(), name
