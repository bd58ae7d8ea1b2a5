"""The live meshcat viewer of ``sea-arm run --viz meshcat``: our loopback server in a child
process, a ZMQ client window, real-time playback of a run's scene.

The server never outlives us: :meth:`LiveWindow.close` ends it (also from a ``with`` block and
``atexit``), and when this process dies without closing it (SIGKILL included) the server dies too
(:func:`sea_arm.viz.server.die_with_parent`: at once on Linux for a window opened in the main
thread, within 0.25 s otherwise). Its output is drained by a thread, so that it never blocks on
a full pipe, and its last lines explain a failure.
"""

from __future__ import annotations

import atexit
import collections
import os
import queue
import subprocess
import sys
import threading
import time

import numpy as np
import umsgpack
import zmq

from ..errors import SeaArmError

START_TIMEOUT_S = 20.0  # the server imports meshcat and tornado, then binds: ~0.6 s when idle
REPLY_TIMEOUT_MS = 5000
STOP_TIMEOUT_S = 5.0  # SIGTERM, then SIGKILL after this long [s]
KEPT_LINES = 20  # the server's last output lines kept for error messages


class ViewerError(SeaArmError):
    """The meshcat viewer could not start or stopped answering."""


class LiveWindow:
    """A meshcat window talking to our server: ``send(command)`` like meshcat's ViewerWindow.

    Args:
        host: the address both server ports bind to (127.0.0.1: this machine only).

    Raises:
        ViewerError: the server could not start; the message is its reason (e.g. ``cannot
            listen on 10.0.0.9 port 6000 (ZMQ): Cannot assign requested address``).
    """

    def __init__(self, host: str = "127.0.0.1"):
        self.socket = None
        self.zmq_url = self.web_url = None
        self.output = collections.deque(maxlen=KEPT_LINES)  # the server's last lines
        command = [sys.executable, "-m", "sea_arm.viz.server", "--host", host,
                   "--parent-pid", str(os.getpid())]  # fmt: skip
        if threading.current_thread() is threading.main_thread():
            # the kernel's parent-death signal follows the starting thread: from a worker thread
            # the server would die with it, so there the watchdog alone (within 0.25 s)
            command.append("--kernel-signal")
        try:
            self.process = subprocess.Popen(
                command, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT, text=True,
            )  # fmt: skip
        except OSError as err:
            raise ViewerError(f"cannot start the meshcat server ({err})") from None
        atexit.register(self.close)
        started: queue.Queue[str | None] = queue.Queue()
        self._reader = threading.Thread(
            target=self._read_output, args=(started,), name="meshcat-server-output", daemon=True
        )
        self._reader.start()
        try:
            self._wait_for_urls(started)
        except ViewerError:
            self.close()
            raise
        self.socket = zmq.Context.instance().socket(zmq.REQ)
        self.socket.setsockopt(zmq.RCVTIMEO, REPLY_TIMEOUT_MS)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.connect(self.zmq_url)

    def _read_output(self, started: queue.Queue) -> None:
        """Until the server's output ends: keep its last lines, pass on the start-up ones."""
        for line in self.process.stdout:
            line = line.rstrip("\n")
            self.output.append(line)
            if self.web_url is None:
                started.put(line)
        started.put(None)  # end of output: the server has exited

    def _wait_for_urls(self, started: queue.Queue) -> None:
        deadline = time.monotonic() + START_TIMEOUT_S
        while self.web_url is None:
            try:
                line = started.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise ViewerError(
                    f"the meshcat server did not start within {START_TIMEOUT_S:g} s"
                ) from None
            if line is None:
                status = self.process.wait()
                raise ViewerError(
                    f"the meshcat server exited (status {status}) before listening: "
                    f"{self._last_words()}"
                )
            if line.startswith("error="):
                raise ViewerError(line.split("=", 1)[1])
            if line.startswith("zmq_url="):
                self.zmq_url = line.split("=", 1)[1]
            elif line.startswith("web_url="):
                self.web_url = line.split("=", 1)[1]

    def _last_words(self) -> str:
        """The server's last non-empty output line (a traceback's last line is its error)."""
        lines = [line.strip() for line in self.output if line.strip()]
        return lines[-1] if lines else "no output"

    @property
    def running(self) -> bool:
        """Whether the server process is still alive."""
        return self.process.poll() is None

    def send(self, command) -> None:
        data = command.lower()
        status = self.process.poll()
        if status is not None:  # dead: never talk to whatever server took its port since
            raise ViewerError(f"the meshcat server stopped answering (exited with status {status})")
        try:
            self.socket.send_multipart([data["type"].encode(), data["path"].encode(),
                                        umsgpack.packb(data)])  # fmt: skip
            self.socket.recv()
        except zmq.error.ZMQError as err:
            status = self.process.poll()
            detail = f"exited with status {status}" if status is not None else str(err)
            raise ViewerError(f"the meshcat server stopped answering ({detail})") from None

    def close(self) -> None:
        """End the server (SIGTERM, then SIGKILL) and the client socket; idempotent."""
        atexit.unregister(self.close)
        process = getattr(self, "process", None)
        if process is not None:
            if process.poll() is None:
                process.terminate()
                try:
                    process.wait(timeout=STOP_TIMEOUT_S)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()
            reader = getattr(self, "_reader", None)
            if reader is not None:
                reader.join(timeout=1.0)  # the pipe ends with the process
            if process.stdout is not None and (reader is None or not reader.is_alive()):
                process.stdout.close()
        if self.socket is not None:
            self.socket.close(linger=0)
            self.socket = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def play_live(model, log, live: LiveWindow, speed: float = 1.0) -> None:
    """Show a run in an open live viewer in real time (x ``speed``); the page stays as the run
    ends (the caller closes the viewer)."""
    import meshcat

    from .scene import ROOT, RecordingWindow, RunScene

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
