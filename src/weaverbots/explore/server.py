"""Serving the explorer: a Panel (Bokeh) server on 127.0.0.1, for this machine only.

Everything the page loads (Bokeh's and Panel's scripts and style sheets) is
served by this server from the installed packages: no CDN, no request leaves
127.0.0.1 (the browser test checks it). The websocket accepts only pages
from this server's own address, so no other web page a browser has open can
drive it.
"""

from __future__ import annotations

import errno
import signal
import socket
import sys
from concurrent.futures import ThreadPoolExecutor
from typing import Callable

from ..errors import WeaverbotsError
from .settings import Form, read_form

#: The port when none is given (Bokeh's and Panel's own default).
DEFAULT_PORT = 5006
ADDRESS = "127.0.0.1"
INSTALL = "pip install 'weaverbots[explore]'"


class ExploreError(WeaverbotsError):
    """The explorer cannot start (its framework missing, its port taken)."""


def require_panel():
    """Panel, or an :class:`ExploreError` that says how to install it."""
    try:
        import panel
    except ImportError:
        raise ExploreError(f"explore: the app framework Panel is not installed; install it with: {INSTALL} "
                           "(or pip install panel)") from None
    return panel


def free_port() -> int:
    """A port of 127.0.0.1 that nothing listens on now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((ADDRESS, 0))
        return s.getsockname()[1]


def _warm(engine: str) -> None:
    """Compile (or load from the disk cache) the engine before the first page asks for it."""
    from ..experiments import Grid
    from . import work

    work.compute(Grid.make("s1", "rvb", [3]).points(), 1, 0, engine, 1)


def _quiet_closed_tabs(loop, context) -> None:
    """The event loop's error handler: a message to a tab that was closed meanwhile is no error."""
    from tornado.iostream import StreamClosedError
    from tornado.websocket import WebSocketClosedError

    if isinstance(context.get("exception"), (WebSocketClosedError, StreamClosedError)):
        return
    loop.default_exception_handler(context)


def serve(form: Form, *, port: int = DEFAULT_PORT, open_browser: bool = True, engine: str = "fast",
          workers: int | None = None, announce: Callable[[str], None] = print) -> None:
    """Serve the explorer until interrupted (Ctrl-C), starting from ``form``.

    Parameters
    ----------
    form : Form
        The inputs the page starts from; checked first (a bad one raises
        before anything is served).
    port : int
        Port on 127.0.0.1; 0 picks a free one.
    open_browser : bool
        Open the page in the user's web browser once the server listens.
    engine : str
        The engine that computes the points (``fast`` or ``reference``).
    workers : int or None
        Threads per computation (None: all cores).
    announce : callable
        Called with the line that gives the page's address, once it is served.

    Raises
    ------
    ExploreError
        Panel is not installed, or the port is taken.
    weaverbots.errors.WeaverbotsError
        A bad input in ``form`` (the command line's error text).
    """
    read_form(form)  # a bad input is said before the framework is even imported
    require_panel()
    from panel.io.server import get_server

    from .app import page

    if port == 0:
        port = free_port()
    executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="weaverbots-explore")
    previous = signal.getsignal(signal.SIGINT)
    try:
        try:
            server = get_server({"/": lambda: page(form, engine, workers, executor)}, port=port, address=ADDRESS,
                                websocket_origin=[f"{ADDRESS}:{port}", f"localhost:{port}"], show=False,
                                start=False, title="weaverbots explore", location=False)
        except OSError as exc:
            if exc.errno in (errno.EADDRINUSE, errno.EACCES):
                why = "is in use" if exc.errno == errno.EADDRINUSE else "may not be used by this user"
                raise ExploreError(f"port: {port} {why} on {ADDRESS}; allowed: a free port (--port N), "
                                   "or --port 0 for any free one") from None
            raise
        executor.submit(_warm, engine)  # the first page's numbers wait for it, not the page itself
        url = f"http://{ADDRESS}:{port}/"
        announce(f"weaverbots explore: {url} (Ctrl-C stops it)")
        sys.stdout.flush()
        if open_browser:
            import webbrowser

            server.io_loop.add_callback(webbrowser.open, url)
        server.io_loop.asyncio_loop.set_exception_handler(_quiet_closed_tabs)
        server.start()
        server.io_loop.start()  # until Ctrl-C: Panel's handler stops the loop
        server.stop()
    finally:
        signal.signal(signal.SIGINT, previous)
        executor.shutdown(wait=False, cancel_futures=True)
