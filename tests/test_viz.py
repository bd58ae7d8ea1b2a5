"""meshcat inspection: scene contents, the loopback-only viewer, replays in a real browser, and
results that survive a viewer failure."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import sea_arm
from sea_arm.cli import main
from sea_arm.model import ROBOTS, RobotModel
from sea_arm.runner import build_config, run_scenario
from sea_arm.viz.scene import ARROW_M_PER_N, ARROW_MIN_M, SHELL_SHOWN, RunScene, urdf_visuals
from tests.conftest import chromium_screenshot

# meshcat's servers take the first free ports from 6000 and 7000: two viewers in two workers at
# once would answer on each other's ports and fail the "nothing left listening" checks, so every
# viewer test runs in one worker (make test's --dist loadgroup)
pytestmark = pytest.mark.xdist_group("meshcat_ports")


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
    magnitude = np.where(touching, np.linalg.norm(force, axis=1), 0.0)
    # 2 cm per newton, never shorter than ARROW_MIN_M while a force acts (visible at any scale)
    expected = np.where(magnitude > 1e-9, np.maximum(magnitude * ARROW_M_PER_N, ARROW_MIN_M), 1e-6)
    np.testing.assert_allclose(lengths, expected, rtol=1e-9)
    assert lengths.max() > 0.05  # the person pulled


def test_run_writes_replay_and_report(hold_run):
    out, _ = hold_run
    replay = (out / "replay.html").read_text()
    assert "MeshCat.Viewer" in replay and "handle_command_bytearray" in replay
    report = (out / "report.html").read_text()
    assert 'src="./replay.html"' in report and "iso15066.margin" in report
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


def test_a_viewer_that_cannot_start_stops_before_the_run(tmp_path, capsys):
    """The server's own reason (here: an address of no interface of this machine) reaches the
    user as one line, and nothing is simulated or written."""
    out = tmp_path / "run"
    status = main(["run", "wave", "--quiet", "--viz", "meshcat", "--viz-host", "203.0.113.7",
                   "--out", str(out)])  # fmt: skip
    errors = [line for line in capsys.readouterr().err.splitlines() if line.startswith("error:")]
    assert status == 3 and len(errors) == 1, errors
    assert "203.0.113.7" in errors[0] and "Cannot assign requested address" in errors[0]
    assert not out.exists()


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        (["--viz", "meshcat", "--viz-hold-s", "-1"], "--viz-hold-s=-1.0: a finite number"),
        (["--viz", "meshcat", "--viz-hold-s", "nan"], "--viz-hold-s=nan: a finite number"),
        (["--viz", "meshcat", "--viz-hold-s", "inf"], "--viz-hold-s=inf: a finite number"),
        (["--viz-hold-s", "2"], "--viz-hold-s=2.0: only with --viz meshcat"),
    ],
)
def test_viz_hold_s_is_checked_first(tmp_path, capsys, extra, expected):
    out = tmp_path / "run"
    status = main(["run", "wave", "--quiet", "--out", str(out), *extra])
    err = capsys.readouterr().err
    assert status == 2 and err.startswith(f"error: {expected}") and err.count("\n") == 1, err
    assert not out.exists()


def test_viewers_start_every_time():
    """Eight viewers in a row, each on the ports the one before just freed, then six started at
    the same moment: every one starts, on ports of its own (probing a port, then binding it,
    failed up to a third of the starts with EADDRINUSE; 5 of 30 simultaneous starts)."""
    from concurrent.futures import ThreadPoolExecutor

    from sea_arm.viz.live import LiveWindow

    for _ in range(8):
        with LiveWindow() as window:
            assert window.web_url.startswith("http://127.0.0.1:")
    with ThreadPoolExecutor(6) as pool:
        starts = [pool.submit(LiveWindow) for _ in range(6)]
    windows = [start.result() for start in starts if start.exception() is None]
    try:
        assert [start.exception() for start in starts] == [None] * 6
        assert len({w.web_url for w in windows}) == len({w.zmq_url for w in windows}) == 6
    finally:
        for window in windows:
            window.close()


def test_a_window_opened_in_a_thread_outlives_the_thread():
    """The kernel's parent-death signal follows the starting thread: not armed from a worker."""
    import threading
    import time

    from sea_arm.viz.live import LiveWindow

    windows = []
    worker = threading.Thread(target=lambda: windows.append(LiveWindow()))
    worker.start()
    worker.join()
    try:
        time.sleep(0.5)
        assert windows[0].running
    finally:
        windows[0].close()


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


def test_replay_in_a_real_browser(hold_run, tmp_path):
    out, _ = hold_run
    # two instants of the run by the page's #t= (paused there): what is drawn does not depend on
    # how fast a busy host renders
    early = chromium_screenshot(f"{out / 'replay.html'}#t=0.4", tmp_path / "early.png",
                                tmp_path / "p1", budget_ms=1500)  # fmt: skip
    late = chromium_screenshot(f"{out / 'replay.html'}#t=2.5", tmp_path / "late.png",
                               tmp_path / "p2", budget_ms=1500)  # fmt: skip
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
    status = main(["run", "wave", "--quiet", "--viz", "meshcat", "--viz-speed", "50",
                   "--viz-hold-s", "0", "--out", str(out)])  # fmt: skip
    err = capsys.readouterr().err
    assert status == 3
    assert "meshcat viewer failed" in err and "stopped answering" in err and str(out) in err
    for name in ("config.toml", "metrics.json", "log.npz", "replay.html", "report.html"):
        assert (out / name).exists(), name


# --- the viewer's lifecycle in `sea-arm run --viz meshcat` ------------------------------------

ROOT = Path(sea_arm.__file__).resolve().parent.parent
SILENCE_S = 3.0  # a killed run's server must stop listening within this [s]


def _cli(*args: str) -> subprocess.Popen:
    """``sea-arm ARGS`` of this checkout in its own session (a signal to it reaches it only)."""
    return subprocess.Popen(
        [sys.executable, "-m", "sea_arm.cli", *args],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
    )


def _end(process: subprocess.Popen) -> None:
    if process.poll() is None:
        process.kill()
    process.wait()
    process.stdout.close()


def _wait_for_line(process: subprocess.Popen, prefix: str) -> str:
    for line in process.stdout:
        if line.startswith(prefix):
            return line
    raise AssertionError(f"no line starting with {prefix!r}; exit status {process.wait()}")


def _listening_ports(process: subprocess.Popen) -> tuple[list, list[int]]:
    import psutil

    servers = psutil.Process(process.pid).children(recursive=True)
    ports = [c.laddr.port for s in servers for c in s.net_connections("inet")
             if c.status == psutil.CONN_LISTEN]  # fmt: skip
    return servers, ports


def _answering(ports: list[int]) -> list[int]:
    answering = []
    for port in ports:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
            answering.append(port)
        except OSError:
            pass
    return answering


def _wait_until_silent(servers, ports: list[int], timeout_s: float) -> float:
    import psutil

    start = time.monotonic()
    while time.monotonic() - start < timeout_s:
        alive = [s for s in servers if s.is_running() and s.status() != psutil.STATUS_ZOMBIE]
        if not alive and not _answering(ports):
            return time.monotonic() - start
        time.sleep(0.02)
    raise AssertionError(f"still listening after {timeout_s} s: {_answering(ports)}")


def test_sigkill_of_a_viewing_run_leaves_nothing_listening(tmp_path):
    """The URL comes before the simulation; SIGKILL then (no handler, no atexit) takes the
    server down too, within SILENCE_S."""
    out = tmp_path / "run"
    process = _cli("run", "wave", "--quiet", "--viz", "meshcat", "--out", str(out))
    try:
        line = _wait_for_line(process, "meshcat viewer: http://127.0.0.1:")
        assert not (out / "metrics.json").exists()  # printed before the simulation's results
        servers, ports = _listening_ports(process)
        web_port = int(line.split()[2].split(":")[2].split("/")[0])
        assert len(servers) == 1 and len(ports) >= 2 and web_port in ports  # web and ZMQ
        assert sorted(_answering(ports)) == sorted(ports)
        os.kill(process.pid, signal.SIGKILL)
        assert process.wait(timeout=10) == -signal.SIGKILL
        _wait_until_silent(servers, ports, SILENCE_S)
    finally:
        _end(process)


def test_the_page_stays_until_ctrl_c(tmp_path):
    import urllib.request

    out = tmp_path / "run"
    process = _cli("run", "wave", "--quiet", "--viz", "meshcat", "--viz-speed", "50", "--out",
                   str(out))  # fmt: skip
    try:
        url = _wait_for_line(process, "meshcat viewer: http").split()[2]
        _wait_for_line(process, "meshcat viewer: played")
        servers, ports = _listening_ports(process)
        time.sleep(1.0)
        assert process.poll() is None  # still up after the playback
        with urllib.request.urlopen(url, timeout=5) as page:
            assert page.status == 200 and b"meshcat" in page.read().lower()
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=5) == 0  # Ctrl-C ends the viewing, not an error
        _wait_until_silent(servers, ports, SILENCE_S)
    finally:
        _end(process)


def test_viz_hold_s_keeps_the_page_that_long(tmp_path, capsys, monkeypatch):
    """In process: the page answers before the simulation starts, and the run returns
    ``--viz-hold-s`` after the playback with the server ended."""
    import urllib.request

    from sea_arm.cli import run as cli_run
    from sea_arm.viz import live

    seen = {}
    real_run_one, real_play = cli_run.run_one, live.play_live

    def run_one_after_the_url(*args, **kwargs):
        url = capsys.readouterr().out.split("meshcat viewer: ", 1)[1].split()[0]
        with urllib.request.urlopen(url, timeout=5) as page:
            seen["page_before_run"] = page.status
        return real_run_one(*args, **kwargs)

    def play(model, log, window, speed):
        real_play(model, log, window, speed)
        seen["played_s"], seen["window"] = time.monotonic(), window

    monkeypatch.setattr(cli_run, "run_one", run_one_after_the_url)
    monkeypatch.setattr(live, "play_live", play)
    hold_s = 1.5
    status = main(["run", "wave", "--quiet", "--viz", "meshcat", "--viz-speed", "50",
                   "--viz-hold-s", str(hold_s), "--out", str(tmp_path / "run")])  # fmt: skip
    held_s = time.monotonic() - seen["played_s"]
    assert status == 0 and seen["page_before_run"] == 200
    assert hold_s <= held_s < hold_s + 2.0
    assert not seen["window"].running


def test_the_watchdog_alone_ends_an_orphaned_server():
    """Without the kernel's signal (other systems, windows opened in a thread) the server still
    ends with its parent, within a few watchdog periods."""
    from sea_arm.viz.server import WATCHDOG_PERIOD_S

    parent = subprocess.Popen(
        ["bash", "-c", f'"{sys.executable}" -m sea_arm.viz.server --parent-pid $$ & wait'],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
    )
    try:
        _wait_for_line(parent, "web_url=")
        servers, ports = _listening_ports(parent)
        assert len(servers) == 1 and len(ports) >= 2
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(timeout=10)
        _wait_until_silent(servers, ports, 4 * WATCHDOG_PERIOD_S + 1.0)
    finally:
        _end(parent)
