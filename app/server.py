"""The web app: a viser server where every browser tab plays, records and replays its own games.

Started by `labyrinth serve` (`serve(config_from_args(args))`, see `app.config`).
"""

from __future__ import annotations

import contextlib
import io
import logging
import signal
import threading
from pathlib import Path

import viser

from app import origin
from app.board.view import app_camera
from app.config import AppConfig
from app.mazes import MazeCatalog
from app.quiet_logs import quiet_failed_handshakes
from app.recording import DemoLibrary
from app.sessions import SessionHub
from app.tab import Tab
from labyrinth_core.demos.store import DemoStore, default_demos_dir
from labyrinth_core.errors import LabyrinthError
from labyrinth_core.sessions.store import default_sessions_db
from labyrinth_core.viz.replay import default_replays_dir

log = logging.getLogger(__name__)


class LabyrinthApp:
    """Owns the viser server, the shared demonstration library, the practice sessions and one `Tab` per client."""

    def __init__(self, config: AppConfig) -> None:
        self.config = config
        maze_is_file = config.maze not in MazeCatalog().choices()
        self.catalog = MazeCatalog(config.mazes_dir, extra=[config.maze] if maze_is_file else None)
        self.maze_label = str(Path(config.maze)) if maze_is_file else config.maze
        self.maze = self.catalog.load(self.maze_label)  # a bad --maze stops here, before the server starts
        self.library = DemoLibrary(DemoStore(config.demos_dir or default_demos_dir()))
        self.replays_dir = config.replays_dir or default_replays_dir()
        self.tabs: dict[int, Tab] = {}
        self._lock = threading.Lock()
        self._stopped = threading.Event()
        # The sessions first: a database that is locked, corrupt, newer or another server's stops us here.
        executor = "ray" if config.ray_address else "local"
        self.sessions = SessionHub(
            config.sessions_db or default_sessions_db(),
            max_running=config.max_sessions,
            executor=executor,
            ray_address=config.ray_address,
        )
        self.sessions.start()
        origin.install()  # before the server starts: only the app's own page may use it
        quiet_failed_handshakes()
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # viser prints a banner; we print our own line
                self.server = viser.ViserServer(host=config.host, port=config.port, label="Labyrinth", verbose=False)
        except BaseException:
            self.sessions.stop()
            raise
        origin.allow_origins(self.port, config.allow_origins)
        self.initial_camera = app_camera(self.maze)  # each tab frames its own page; this is the first picture
        position, look_at, fov = self.initial_camera
        self.server.initial_camera.position = position
        self.server.initial_camera.look_at = look_at
        self.server.initial_camera.fov = fov
        self.server.gui.configure_theme(control_width="large", dark_mode=False, show_share_button=False)
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        self._poller = threading.Thread(target=self._poll, name="demo-poll", daemon=True)
        self._poller.start()

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        host = self.config.host
        shown = "127.0.0.1" if host in ("0.0.0.0", "") else f"[{host}]" if ":" in host else host
        return f"http://{shown}:{self.port}/"

    def _connect(self, client: viser.ClientHandle) -> None:
        maze = self.maze
        tab = Tab(
            client,
            self.maze_label,
            maze,
            self.catalog,
            self.library,
            self.replays_dir,
            self.sessions,
            initial_camera=self.initial_camera,
        )
        with self._lock:
            self.tabs[client.client_id] = tab
        if client.client_id not in self.server.get_clients():  # the tab closed while it was being set up
            self._disconnect(client)

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            tab = self.tabs.pop(client.client_id, None)
        if tab is not None:
            tab.close()

    def _poll(self) -> None:
        while not self._stopped.wait(self.config.poll_seconds):
            try:
                self.library.poll()
            except Exception:  # never let a bad file stop the watcher
                log.exception("polling the demonstrations failed")

    def stop(self) -> None:
        if self._stopped.is_set():
            return
        self._stopped.set()
        # Running sessions pause first (the next server on this database resumes them): closing the
        # tabs and viser's server takes seconds, in which a fast learner would play on to its end.
        self.sessions.stop()
        with self._lock:
            tabs = list(self.tabs.values())
            self.tabs.clear()
        for tab in tabs:
            tab.close()
        port = self.port
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()
        origin.forget_port(port)
        self._poller.join(2.0)


def serve(config: AppConfig, ready: threading.Event | None = None) -> int:
    """Run the app until Ctrl-C or SIGTERM; prints the URL. Returns the exit code."""
    try:
        app = LabyrinthApp(config)
    except OSError as exc:  # the port is taken, the host is not ours, ...
        raise LabyrinthError(f"cannot listen on {config.host}:{config.port}: {exc.strerror or exc}") from None
    stop = threading.Event()
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, lambda *_: stop.set())
    if config.port and app.port != config.port:
        print(f"port {config.port} is busy: using {app.port} instead", flush=True)
    print(
        f"Labyrinth is running at {app.url}  (maze {app.maze_label}, demonstrations in {app.library.store.root}, "
        f"practice sessions in {app.sessions.db_path}; Ctrl-C to stop)",
        flush=True,
    )
    if ready is not None:
        ready.set()
    try:
        while not stop.wait(0.5):
            pass
    finally:
        app.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        print("Labyrinth stopped.", flush=True)
    return 0
