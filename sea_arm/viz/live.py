"""The live meshcat viewer of ``sea-arm run --viz meshcat``: our loopback server in a child
process, a ZMQ client window, real-time playback of a run's scene.

The server is ended when the viewer is closed, also on Ctrl-C or an error (``with`` block and
``atexit``).
"""

from __future__ import annotations

import atexit
import subprocess
import sys
import time

import numpy as np
import umsgpack
import zmq

from ..errors import SeaArmError

START_TIMEOUT_S = 20.0
REPLY_TIMEOUT_MS = 5000


class ViewerError(SeaArmError):
    """The meshcat viewer could not start or stopped answering."""


class LiveWindow:
    """A meshcat window talking to our server: ``send(command)`` like meshcat's ViewerWindow."""

    def __init__(self, host: str = "127.0.0.1"):
        self.process = subprocess.Popen(
            [sys.executable, "-m", "sea_arm.viz.server", "--host", host],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        )  # fmt: skip
        atexit.register(self.close)
        self.zmq_url = self.web_url = None
        deadline = time.monotonic() + START_TIMEOUT_S
        while self.web_url is None:
            line = self.process.stdout.readline()
            if not line:
                if self.process.poll() is not None or time.monotonic() > deadline:
                    self.close()
                    raise ViewerError("the meshcat server did not start")
                continue
            if line.startswith("zmq_url="):
                self.zmq_url = line.strip().split("=", 1)[1]
            elif line.startswith("web_url="):
                self.web_url = line.strip().split("=", 1)[1]
        self.socket = zmq.Context.instance().socket(zmq.REQ)
        self.socket.setsockopt(zmq.RCVTIMEO, REPLY_TIMEOUT_MS)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.connect(self.zmq_url)

    def send(self, command) -> None:
        data = command.lower()
        try:
            self.socket.send_multipart([data["type"].encode(), data["path"].encode(),
                                        umsgpack.packb(data)])  # fmt: skip
            self.socket.recv()
        except zmq.error.ZMQError as err:
            raise ViewerError(f"the meshcat server stopped answering ({err})") from None

    def close(self) -> None:
        process = getattr(self, "process", None)
        if process is not None and process.poll() is None:
            process.terminate()
            try:
                process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                process.kill()
        if getattr(self, "socket", None) is not None:
            self.socket.close(linger=0)
            self.socket = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def play_live(model, log, host: str = "127.0.0.1", speed: float = 1.0, announce=print) -> None:
    """Show a run in a live meshcat viewer in real time (x ``speed``), then close it."""
    import meshcat

    from .scene import ROOT, RecordingWindow, RunScene

    with LiveWindow(host) as live:
        announce(f"meshcat viewer: {live.web_url}  (playing at {speed:g}x real time)")
        scene = RunScene(model, log, RecordingWindow(live=live))
        scene.build()
        vis = meshcat.Visualizer(window=scene.window)
        start = time.monotonic()
        for t, links, modes, person in scene.frames():
            for link, transform in links.items():
                vis[ROOT]["links"][link].set_transform(transform)
            for link, sea in scene.coloured.items():
                for k, visual in enumerate(scene.visuals):
                    if visual.link == link:
                        shell = vis[ROOT]["links"][link][f"compensation_{k}"]
                        shell.set_property("visible", bool(modes[sea]))
            if person is not None:
                pose, length = person[0]
                vis[ROOT]["person"]["force"].set_transform(pose @ np.diag([1.0, length, 1.0, 1.0]))
                vis[ROOT]["person"]["body"].set_transform(person[1])
            delay = (t / speed) - (time.monotonic() - start)
            if delay > 0:
                time.sleep(delay)
