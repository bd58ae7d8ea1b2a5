"""meshcat's ZMQ/websocket bridge bound to one host (127.0.0.1 by default).

meshcat's own server binds its web port on every interface (tornado's ``listen(port)``) although
it prints 127.0.0.1; here both the ZMQ socket and the web server listen on ``--host`` only.
Run as ``python -m sea_arm.viz.server [--host H]``; prints ``zmq_url=...`` and ``web_url=...``.
"""

from __future__ import annotations

import argparse
import sys

from meshcat.servers.zmqserver import ZMQWebSocketBridge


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

    # bind, not probe: meshcat's bridge tries each port with the real bind (a probe socket
    # closes asynchronously, and the port it freed was often still taken a moment later)
    bridge = LoopbackBridge(zmq_url=None, host=args.host, port=None)
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    sys.stdout.flush()
    bridge.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
