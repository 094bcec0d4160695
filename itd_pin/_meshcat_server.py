"""The meshcat server, with every listening socket on 127.0.0.1.

meshcat's own server (``meshcat.servers.zmqserver``) binds its ZMQ socket to ``127.0.0.1`` but
starts its tornado web server with ``app.listen(port)``, which listens on every interface
(``0.0.0.0`` and ``[::]``). This module runs the same bridge with the web server's ``listen``
given ``address=host``. Run as ``python -m itd_pin._meshcat_server``; it prints ``zmq_url=...``
and ``web_url=...`` as meshcat's server does, then serves until killed; with
``--exit-with-parent`` also until its standard input closes (the viewer holds a pipe to it,
so the server ends with the process that started it, however that one ends: a kill -9
left it serving on 127.0.0.1:6000/7000).
"""

from __future__ import annotations

import os
import sys
import threading
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

HOST = "127.0.0.1"


def make_bridge(host: str = HOST) -> ZMQWebSocketBridge:
    """A ``ZMQWebSocketBridge`` whose ZMQ and web sockets both listen on ``host`` only."""
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LoopbackBridge(ZMQWebSocketBridge):
        def make_app(self):
            app = super().make_app()
            listen = app.listen

            def listen_on_host(port, **kwargs):
                return listen(port, address=self.host, **kwargs)

            app.listen = listen_on_host
            return app

    return LoopbackBridge(host=host)


def exit_at_eof(stream=None) -> threading.Thread:
    """End this process when ``stream`` (default: standard input) reaches its end: a
    daemon thread that reads it to the end, then ``os._exit(0)`` (the server's loop is
    not ours to stop from another thread)."""
    stream = sys.stdin.buffer if stream is None else stream

    def watch() -> None:
        while stream.read(4096):
            pass
        os._exit(0)

    thread = threading.Thread(target=watch, name="exit-with-parent", daemon=True)
    thread.start()
    return thread


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if "--exit-with-parent" in argv:
        exit_at_eof()
    bridge = make_bridge()
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    # nobody reads our output from here on: a full pipe must not block the server
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    sys.exit(main())
