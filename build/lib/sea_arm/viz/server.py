"""meshcat's ZMQ/websocket bridge bound to one host (127.0.0.1 by default), ended with its parent.

meshcat's own server binds its web port on every interface (tornado's ``listen(port)``) although
it prints 127.0.0.1, and takes any bind error for a busy port (an unknown address made it try a
thousand ports, then say none was free). Here both the ZMQ socket and the web server listen on
``--host`` only, each with a real bind from meshcat's usual first port upwards, the next port
only when one is in use (``EADDRINUSE``); any other error ends the server with one line.

Run as ``python -m sea_arm.viz.server [--host H] [--parent-pid PID [--kernel-signal]]``; prints
``zmq_url=...`` and ``web_url=...``, or ``error=...`` and exits with status 1. With
``--parent-pid`` the server dies with that process, however it ends (SIGKILL included): a
watchdog thread checks the parent's pid every ``WATCHDOG_PERIOD_S``, and with ``--kernel-signal``
(Linux) the kernel also sends SIGKILL the moment the parent goes (``prctl(PR_SET_PDEATHSIG)``).
The kernel's "parent" is the *thread* that started this process: only a parent's main thread
may ask for it, or the server would die with a worker thread.
"""

from __future__ import annotations

import argparse
import ctypes
import errno
import os
import signal
import socket
import sys
import threading
import time

import tornado.ioloop
import zmq
from meshcat.servers.tree import SceneTree
from meshcat.servers.zmqserver import DEFAULT_FILESERVER_PORT, DEFAULT_ZMQ_PORT, ZMQWebSocketBridge
from zmq.eventloop.zmqstream import ZMQStream

PORT_ATTEMPTS = 1000  # ports tried upwards from meshcat's defaults (6000 ZMQ, 7000 web)
WATCHDOG_PERIOD_S = 0.25  # how often the fallback watchdog checks the parent [s]
PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>


class ServerError(Exception):
    """The server cannot listen: the message is the line the parent shows."""


def _url_host(host: str) -> str:
    return f"[{host}]" if ":" in host else host


def _address(host: str) -> str:
    """The IP address ``host`` names (ZMQ binds to addresses or interface names, not hosts)."""
    try:
        return socket.getaddrinfo(host, None, type=socket.SOCK_STREAM)[0][4][0]
    except (socket.gaierror, UnicodeError) as err:
        raise ServerError(f"cannot listen on {host}: {getattr(err, 'strerror', err)}") from None


def _first_free_port(bind, host: str, first_port: int, what: str) -> int:
    """``bind(port)`` from ``first_port`` upwards; the next port only if this one is in use."""
    for port in range(first_port, first_port + PORT_ATTEMPTS):
        try:
            bind(port)
        except (OSError, zmq.ZMQError) as err:
            if err.errno == errno.EADDRINUSE:
                continue
            reason = os.strerror(err.errno) if err.errno else str(err)
            raise ServerError(f"cannot listen on {host} port {port} ({what}): {reason}") from None
        return port
    raise ServerError(
        f"cannot listen on {host} ({what}): ports {first_port}-{first_port + PORT_ATTEMPTS - 1} "
        "are all in use"
    )


class LoopbackBridge(ZMQWebSocketBridge):
    """meshcat's bridge with its ZMQ socket and web server bound to ``host`` only."""

    def __init__(self, host: str = "127.0.0.1"):  # noqa: D107 (meshcat's __init__ replaced)
        self.host = host
        self.websocket_pool = set()
        self.tree = SceneTree()
        self.app = self.make_app()
        self.ioloop = tornado.ioloop.IOLoop.current()
        address = _address(host)

        def bind_zmq(port: int) -> None:
            zmq_socket = self.context.socket(zmq.REP)
            zmq_socket.setsockopt(zmq.IPV6, 1 if ":" in address else 0)
            try:
                zmq_socket.bind(f"tcp://{_url_host(address)}:{port}")
            except zmq.ZMQError:
                zmq_socket.close(linger=0)
                raise
            self.zmq_socket = zmq_socket

        zmq_port = _first_free_port(bind_zmq, host, DEFAULT_ZMQ_PORT, "ZMQ")
        self.zmq_url = f"tcp://{_url_host(address)}:{zmq_port}"
        self.zmq_stream = ZMQStream(self.zmq_socket)
        self.zmq_stream.on_recv(self.handle_zmq)

        def listen_web(port: int) -> None:
            self.app.listen(port, address=address)

        self.fileserver_port = _first_free_port(listen_web, host, DEFAULT_FILESERVER_PORT, "web")
        self.web_url = f"http://{_url_host(host)}:{self.fileserver_port}/static/"


def die_with_parent(parent_pid: int, kernel_signal: bool = True) -> None:
    """End this process when ``parent_pid`` ends: a watchdog thread (anywhere; it also covers a
    parent gone before the signal below was armed) and, with ``kernel_signal``, the kernel's
    parent-death signal (Linux; it fires when the thread that started us ends)."""
    if kernel_signal and sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass  # no prctl: the watchdog alone
    if os.getppid() != parent_pid:  # the parent died before the signal was armed
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(WATCHDOG_PERIOD_S)
        os._exit(1)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--parent-pid", type=int, help="end when this process ends")
    parser.add_argument(
        "--kernel-signal",
        action="store_true",
        help="also have the kernel kill us when the parent's starting thread ends (Linux)",
    )
    args = parser.parse_args(argv)
    if args.parent_pid is not None:
        # the parent decides when we stop (a Ctrl-C in its terminal reaches both of us)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        die_with_parent(args.parent_pid, args.kernel_signal)
    try:
        bridge = LoopbackBridge(args.host)
    except ServerError as err:
        print(f"error={err}", flush=True)
        return 1
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
