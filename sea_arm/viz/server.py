"""meshcat's ZMQ/websocket bridge bound to one host (127.0.0.1 by default).

meshcat's own server binds its web port on every interface (tornado's ``listen(port)``) although
it prints 127.0.0.1; here both the ZMQ socket and the web server listen on ``--host`` only.
Run as ``python -m sea_arm.viz.server [--host H]``; prints ``zmq_url=...`` and ``web_url=...``.
"""

from __future__ import annotations

import argparse
import sys

from meshcat.servers.zmqserver import (
    DEFAULT_FILESERVER_PORT,
    DEFAULT_ZMQ_PORT,
    ZMQWebSocketBridge,
    find_available_port,
)


class LoopbackBridge(ZMQWebSocketBridge):
    """The bridge with its web server bound to ``host`` (meshcat's binds to all interfaces)."""

    def make_app(self):
        app = super().make_app()
        listen = app.listen
        host = self.host

        def listen_on_host(port, **kwargs):
            return listen(port, address=host, **kwargs)

        app.listen = listen_on_host
        return app


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1")
    args = parser.parse_args(argv)

    # find free ports on the host, then build the bridge on them
    _, zmq_port = find_available_port(lambda port: _probe_zmq(args.host, port), DEFAULT_ZMQ_PORT)
    _, web_port = find_available_port(
        lambda port: _probe_tcp(args.host, port), DEFAULT_FILESERVER_PORT
    )
    bridge = LoopbackBridge(zmq_url=f"tcp://{args.host}:{zmq_port}", host=args.host, port=web_port)
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    sys.stdout.flush()
    bridge.run()
    return 0


def _probe_zmq(host: str, port: int):
    import zmq

    socket = zmq.Context.instance().socket(zmq.REP)
    try:
        socket.bind(f"tcp://{host}:{port}")
    finally:
        socket.close(linger=0)


def _probe_tcp(host: str, port: int):
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind((host, port))


if __name__ == "__main__":
    sys.exit(main())
