"""Input-to-screen latency of the app, measured in a real (headless) browser.

    python -m tools.latency [--trials N] [--width W --height H]

Each trial: a fresh game (level board, ball at rest, nothing moving on screen), the board is
grabbed and held still, then the pointer jumps 60 px. The latency is from that pointer move
to the first animation frame in which the page's 3D canvas shows the board moved (a script
in the page compares every frame with a still picture; browser and server share the
machine's clock). It includes everything a player feels: the browser's input handling and
viser's input throttle, the websocket, the server's drag handler, the wait for the next
60 Hz simulation step, the pose message, and rendering (software WebGL here, no GPU).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np


@dataclass(frozen=True)
class LatencyResult:
    screen_ms: list[float]  # pointer move -> first changed frame, per trial
    server_ms: list[float]  # pointer move -> the server's drag handler ran, per trial
    frame_ms: list[float]  # time between animation frames while the board moves (the renderer's pace)

    @property
    def median_ms(self) -> float:
        return statistics.median(self.screen_ms)

    @property
    def server_median_ms(self) -> float:
        return statistics.median(self.server_ms)

    def summary(self) -> str:
        s = sorted(self.screen_ms)
        return (
            f"input-to-screen latency: median {self.median_ms:.0f} ms, min {s[0]:.0f} ms, max {s[-1]:.0f} ms "
            f"over {len(s)} drags (pointer to server: median {self.server_median_ms:.0f} ms; "
            f"the page drew a frame every {statistics.median(self.frame_ms):.0f} ms while the board moved)"
        )


# Runs in the page: every animation frame, copy the 3D canvas into a small 2D canvas and count
# the pixels that differ from a baseline picture; log (wall-clock ms, count) per frame.
_WATCH_JS = """([W, H]) => {
  const src = Array.from(document.querySelectorAll('canvas')).sort((a, b) => b.width * b.height - a.width * a.height)[0];
  const c = document.createElement('canvas'); c.width = W; c.height = H;
  const g = c.getContext('2d', {willReadFrequently: true});
  window.__latency = {log: [], base: null, grab: false};
  const st = window.__latency;
  function frame() {
    if (st.stopped) return;
    g.drawImage(src, 0, 0, W, H);
    const d = g.getImageData(0, 0, W, H).data;
    const t = performance.timeOrigin + performance.now();
    if (st.grab) { st.base = d.slice(); st.grab = false; }
    if (st.base) {
      const b = st.base; let n = 0;
      for (let i = 0; i < d.length; i += 4) {
        if (Math.abs(d[i] - b[i]) + Math.abs(d[i + 1] - b[i + 1]) + Math.abs(d[i + 2] - b[i + 2]) > 24) n++;
      }
      st.log.push([t, n]);
    }
    requestAnimationFrame(frame);
  }
  requestAnimationFrame(frame);
}"""


def measure(page: Any, tab: Any, trials: int = 5, jump_px: float = 60.0) -> LatencyResult:
    """Run the trials on an open page of the app (see `tools.browser.open_app`)."""
    from tools.browser import board_point

    page.evaluate(_WATCH_JS, [480, 300])
    handled: list[float] = []
    view = tab.view
    original = view._on_tilt

    def timed(tx: float, ty: float) -> None:
        handled.append(time.time())
        original(tx, ty)

    view._on_tilt = timed
    screen_ms, server_ms, frame_ms = [], [], []
    try:
        w, h = tab.maze.field_size
        for _ in range(trials):
            tab.play.reset()
            x0, y0 = board_point(tab, w * 0.5, h * 0.5)
            page.mouse.move(x0, y0)
            page.mouse.down()
            page.mouse.move(x0 + 8, y0)  # past the drag threshold: the game starts, nothing tilts yet
            page.mouse.move(x0, y0)  # back to the grab point: a level board
            time.sleep(0.6)  # let the picture settle
            page.evaluate("() => { const s = window.__latency; s.grab = true; s.log = []; }")
            time.sleep(0.3)
            t_in = time.time()
            page.mouse.move(x0 + jump_px, y0)
            time.sleep(0.6)
            page.mouse.up()
            log = page.evaluate("() => window.__latency.log")
            quiet = max((n for t, n in log if t < 1000 * t_in), default=0)  # noise of a still picture
            moved = [t for t, n in log if t >= 1000 * t_in and n > quiet + 25]
            if not moved:
                raise RuntimeError("the board did not change on screen after the drag")
            screen_ms.append(moved[0] - 1000 * t_in)
            times = [t for t, n in log if t >= moved[0]]
            frame_ms += list(np.diff(times))
            after = [t for t in handled if t >= t_in]
            server_ms.append(1000 * (after[0] - t_in) if after else float("nan"))
    finally:
        view._on_tilt = original
        page.evaluate("() => { window.__latency.stopped = true; }")
        tab.play.reset()
    return LatencyResult(screen_ms, server_ms, frame_ms)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tools.latency", description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=10, help="drags to time (default: %(default)s)")
    parser.add_argument("--width", type=int, default=1280, help="browser window width (default: %(default)s)")
    parser.add_argument("--height", type=int, default=800, help="browser window height (default: %(default)s)")
    args = parser.parse_args(argv)
    from app.config import AppConfig
    from app.server import LabyrinthApp
    from tools.browser import browser, chromium_path, open_app

    if chromium_path() is None:
        print("labyrinth: error: chromium is not installed (apt-get install -y chromium)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="labyrinth-latency-") as tmp:
        app = LabyrinthApp(
            AppConfig(
                port=0,
                demos_dir=Path(tmp) / "demos",
                replays_dir=Path(tmp) / "replays",
                sessions_db=Path(tmp) / "sessions.sqlite",
            )
        )
        try:
            with browser(args.width, args.height) as ctx:
                page, tab = open_app(ctx, app)
                result = measure(page, tab, trials=args.trials)
        finally:
            app.stop()
    print(f"{result.summary()}; browser window {args.width}x{args.height}, headless chromium, software WebGL")
    return 0


if __name__ == "__main__":
    sys.exit(main())
