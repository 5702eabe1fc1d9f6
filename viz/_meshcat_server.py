"""Meshcat's ZMQ/WebSocket bridge with every listening socket on the loopback interface.

meshcat 0.3.2's own server (``python -m meshcat.servers.zmqserver``, started by a bare
``meshcat.Visualizer()``) binds its ZMQ socket to ``tcp://127.0.0.1`` but its web server
with Tornado's ``app.listen(port)``, which listens on *all* interfaces (``0.0.0.0`` and
``[::]``) although the URL it prints says ``127.0.0.1``. This launcher runs the same bridge
with the web server bound to ``127.0.0.1`` too. :mod:`viz.meshcat_view` starts it as a
subprocess (``python -u -m viz._meshcat_server``) and reads the two lines it prints::

    zmq_url=tcp://127.0.0.1:6000
    web_url=http://127.0.0.1:7000/static/

The server exits when its standard input reaches end of file, i.e. when the parent closes
the pipe or dies, so a crashed parent does not leave it running.
"""

from __future__ import annotations

import os
import sys
import threading

#: The only interface the server listens on.
HOST = "127.0.0.1"


def _loopback_bridge_class():
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LoopbackBridge(ZMQWebSocketBridge):
        """The meshcat bridge whose Tornado app can only listen on :data:`HOST`."""

        def make_app(self):
            app = super().make_app()
            listen = app.listen

            def listen_loopback(port, address=HOST, **kwargs):
                # meshcat calls app.listen(port) (address "" = every interface): force loopback.
                return listen(port, address=HOST, **kwargs)

            app.listen = listen_loopback
            return app

    return LoopbackBridge


def _exit_on_stdin_eof() -> None:
    try:
        while sys.stdin.buffer.read(4096):
            pass
    finally:
        os._exit(0)


def main() -> None:
    bridge = _loopback_bridge_class()(host=HOST)
    threading.Thread(target=_exit_on_stdin_eof, name="stdin-watch", daemon=True).start()
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
