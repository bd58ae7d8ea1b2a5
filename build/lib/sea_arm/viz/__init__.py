"""meshcat inspection of runs: scenes and standalone replays (``scene``), the loopback server
(``server``) and the live viewer that runs it as a child process (``live``).

meshcat 0.3.2 imports pyzmq's deprecated tornado shim (``zmq.eventloop.ioloop``), which warns
once, at the first import, about nothing a user can change: the import happens here, quietly.
"""

from __future__ import annotations

import warnings

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", "zmq.eventloop.ioloop is deprecated", DeprecationWarning)
    import meshcat.servers.zmqserver  # noqa: F401
