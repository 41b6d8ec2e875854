"""Serving the 3D view: a viser server on 127.0.0.1, its URL printed, Ctrl+C (or the page's Stop) ends it.

The page is local only: the server binds the loopback address and nothing
else. :func:`check_view` runs before any work (the extra is installed, the
port is free), so a refused ``--view`` costs nothing.
"""

from __future__ import annotations

import errno
import logging
import socket
import threading
from collections.abc import Callable
from typing import Any

from plugins.checks import number_problem
from plugins.errors import ConfigError, InvalidValueError

log = logging.getLogger(__name__)

#: The only address the view serves on.
HOST = "127.0.0.1"


def check_view(port: int) -> None:
    """Refuse a missing ``[view]`` extra or a bad or busy ``--port`` (ConfigError / InvalidValueError)."""
    problem = number_problem(port, 1, 65535, integer=True)
    if problem is not None:
        raise InvalidValueError("--port", port, problem)
    try:
        import viser  # noqa: F401
    except ImportError:
        raise ConfigError(
            "--view",
            "needs the [view] extra: pip install -e '.[view]' (viser)",
        ) from None
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        try:
            probe.bind((HOST, int(port)))
        except OSError as exc:
            why = "in use" if exc.errno == errno.EADDRINUSE else (exc.strerror or "")
            raise InvalidValueError(
                "--port", port, f"a free port on {HOST} ({port} is {why})"
            ) from None


def open_view_server(port: int) -> Any:
    """A viser server on 127.0.0.1:``port`` (its banner off: the CLI prints the URL)."""
    import viser

    server = viser.ViserServer(host="127.0.0.1", port=int(port), verbose=False)
    server.scene.set_up_direction("+z")
    return server


def serve_until_stopped(
    build: Callable[[Any], Callable[[], None] | None],
    port: int,
    announce: Callable[[str], None],
) -> KeyboardInterrupt | None:
    """Start the server, ``build(server)`` the scene, ``announce`` the URL, wait for Ctrl+C or Stop.

    ``build`` may return a clean-up callable (a play-back thread to stop);
    ``announce`` gets one line of text (the CLI prints it). Returns the
    interrupt that stopped the server (None: the page's Stop button), so the
    caller can tell Ctrl+C, the documented way out, from a signal.
    """
    stopped_by: KeyboardInterrupt | None = None
    server = open_view_server(port)
    stop = threading.Event()
    try:
        button = server.gui.add_button("Stop the server", order=1000.0)
        button.on_click(lambda _: stop.set())
        cleanup = build(server)
        url = f"http://{HOST}:{server.get_port()}"
        try:  # from the URL on: a signal may come as soon as it is printed
            announce(f"view: {url}  (Ctrl+C or the page's 'Stop the server' ends it)")
            while not stop.wait(0.2):
                pass
        except KeyboardInterrupt as exc:
            stopped_by = exc
        if cleanup is not None:
            cleanup()
    finally:
        server.stop()
    announce("view: stopped")
    return stopped_by
