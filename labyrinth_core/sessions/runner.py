"""Running a practice session: queue it (checked first), play its games, checkpoint, obey requests.

A session runs in whichever process claims it (a worker of the service, or the CLI in the
foreground); everything it does goes through the store, so any other process sees its games as
they finish. A run starts from the newest checkpoint and replays the games played after it (the
same seeds, so the same numbers: their rows are overwritten with equal ones), so a crash loses at
most the games since the last checkpoint and a resumed session ends as an uninterrupted one.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Callable
from pathlib import Path
from typing import Literal

import numpy as np

from ..demos.store import DemoEntry, DemoStore
from ..errors import LabyrinthError, interruption_reason, one_line
from ..experiments.trials import trial_seeds
from ..learning.agent import PrimitiveAgent
from ..settings_history import SettingsBefore, fill_before
from ..sim.game import Policy
from ..sim.maze import Maze, load_maze
from .config import SessionConfig, SessionConfigError
from .errors import SessionDatabaseError
from .learners import PrimitiveSessionLearner, SessionLearner, make_learner
from .store import GameRow, SessionRow, SessionStore


def default_owner() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


# --- queueing --------------------------------------------------------------------------------------


def _entries(store: DemoStore, maze: Maze, player: str | None, failed_games: bool = True) -> list[DemoEntry]:
    """The maze's completed demonstrations (without `failed_games`, only those with no failure; [] when there
    are none)."""
    from ..learning.build import (  # lazy: the learning stack (numba kernels) loads only when a session plays
        LearningError,
        database,
    )

    try:
        return database(store, maze, player, failed_games)
    except LearningError:
        return []


def pick_demo_ids(config: SessionConfig, maze: Maze) -> list[str]:
    """The session's demonstrations: every id of `demo_ids` checked, or k at random (seeded: the
    picks of trial 0 of `experiment practice` with k demonstrations and the same seed)."""
    from ..learning.build import pick_demos  # lazy: the learning stack (numba kernels) loads only when a session plays

    store = DemoStore(config.demos_dir)
    entries = _entries(store, maze, config.player, config.observation.learn_from_failed_games)
    who = f" by {config.player!r}" if config.player else ""
    # the paper preset's database holds only games without a failure: say so when a pick is refused for it
    what = "completed" if config.observation.learn_from_failed_games else "failure-free completed"
    if config.demo_ids is not None:
        known = {e.id for e in entries}
        missing = [i for i in config.demo_ids if i not in known]
        if missing:
            raise SessionConfigError(
                f"no {what} demonstration {missing[0]!r}{who} for maze {maze.name!r} in {store.root}"
            )
        return list(config.demo_ids)
    k = config.demos or 0
    if len(entries) < k:
        raise SessionConfigError(
            f"asked for {k} demonstrations but {store.root} has {len(entries)} {what} ones{who} for maze {maze.name!r}"
        )
    rng, _ = trial_seeds(config.seed, (k, 0), 0)
    return [e.id for e in pick_demos(entries, k, rng)]


def teacher_mean(config: SessionConfig, maze: Maze) -> float | None:
    """The scripted teacher's mean game time on the maze (its completed games), None if it has none."""
    games = _entries(DemoStore(config.demos_dir), maze, "teacher")
    return float(np.mean([e.meta.result.time for e in games])) if games else None


def new_session(store: SessionStore, config: SessionConfig) -> int:
    """Queue a session after checking that its maze loads and its demonstrations exist; its id."""
    try:
        maze = load_maze(config.maze)
    except LabyrinthError as exc:
        raise SessionConfigError(f"the maze does not load: {one_line(exc)}") from None
    ids = pick_demo_ids(config, maze)
    return store.create(config, ids, teacher_mean(config, maze))


# --- running ---------------------------------------------------------------------------------------


def _claim(store: SessionStore, sid: int, owner: str) -> SessionRow:
    row = store.get(sid)
    if row.state == "done":
        raise SessionDatabaseError(f"session {sid} is done")
    if not store.claim(sid, owner):
        row = store.get(sid)
        who = f" by {row.owner}" if row.owner else ""
        raise SessionDatabaseError(f"session {sid} is {row.state}{who}: it cannot be run here")
    return row


# The settings a checkpoint's learner state depends on: the state is refused for a session whose row now says
# otherwise (a tampered or hand-edited database). Games and checkpoint_every only say how long to go on.
_MADE_FOR = ("maze", "learner", "q", "seed", "demos_dir", "player", "observation", "practice", "direct")
# settings added since checkpoints were made, at the value that behaves as the code did before them
MADE_FOR_BEFORE: SettingsBefore = {
    ("observation", "learn_from_failed_games"): True,
    ("practice", "reward", "corner_stall_is_failure"): True,
    ("practice", "reward", "direct_corner_restart"): True,
}


def made_for(row: SessionRow) -> dict:
    """What a checkpoint of this session is made for, as plain JSON: its learner's settings and demonstrations."""
    return {**row.config.model_dump(mode="json", include=set(_MADE_FOR)), "demo_ids": list(row.demo_ids)}


def _checkpoint(store: SessionStore, row: SessionRow, games: int, learner: SessionLearner) -> None:
    arrays, meta = learner.state()
    store.save_checkpoint(row.id, games, arrays, {**meta, "made_for": made_for(row)})


def _load_newest(store: SessionStore, row: SessionRow, learner: SessionLearner) -> int:
    """Load the newest checkpoint into `learner`; the games it had finished (0 without one). A checkpoint
    made for other settings, or claiming more games than the session asks or has recorded, is refused."""
    ck = store.checkpoint(row.id)
    if ck is None:
        return 0
    where = f"session {row.id}'s checkpoint"
    if ck.games > min(row.config.games, row.games_done):
        raise SessionDatabaseError(
            f"{where} claims {ck.games} games, but the session asks for {row.config.games} and has recorded "
            f"{row.games_done}: start a new session with these settings"
        )
    saved_for = ck.meta.get("made_for")  # absent in checkpoints written before it was recorded
    if isinstance(saved_for, dict):
        fill_before(saved_for, MADE_FOR_BEFORE)
        now = made_for(row)
        changed = [key for key in now if key in saved_for and saved_for[key] != now[key]]
        if changed:
            raise SessionDatabaseError(
                f"{where} was made for other settings than the session's ({', '.join(changed)} changed): "
                "start a new session with these settings"
            )
    learner.load(ck.arrays, ck.meta)
    return ck.games


def _between_games(
    store: SessionStore, sid: int, owner: str, should_pause: Callable[[], bool] | None
) -> Literal["pause", "stop", "lost"] | None:
    """What to do before the next game: a request, `should_pause()`, or "lost" when the session is no
    longer ours (another process marked it failed, e.g. after a missed heartbeat, and may run it)."""
    row = store.get(sid)
    if row.state != "running" or row.owner != owner:
        return "lost"
    if row.request is not None:
        return row.request
    return "pause" if should_pause is not None and should_pause() else None


def run_session(
    store: SessionStore,
    sid: int,
    owner: str | None = None,
    should_pause: Callable[[], bool] | None = None,
    on_game: Callable[[GameRow], None] | None = None,
) -> SessionRow:
    """Claim session `sid` and play its games until the end, a pause or a stop; its row after.

    Between games it obeys the store's request (pause or stop) and `should_pause()`. An exception
    (a Ctrl-C too) leaves the session failed (paused for Ctrl-C or SIGTERM) with the reason, the finished
    games kept, and is raised again; the learner is not checkpointed mid-game. Every change of
    state is made only while the session is still ours."""
    owner = owner or default_owner()
    row = _claim(store, sid, owner)
    config = row.config
    try:
        learner = make_learner(config, row.demo_ids)
        game = saved = _load_newest(store, row, learner)
        asked = None
        while game < config.games:
            asked = _between_games(store, sid, owner, should_pause)
            if asked:
                break
            played, path = learner.play(game)
            store.record_game(sid, played, path)
            game += 1
            if on_game is not None:
                on_game(played)
            if game % config.checkpoint_every == 0 or game == config.games:
                _checkpoint(store, row, game, learner)
                saved = game
        if game > saved and asked != "lost":
            _checkpoint(store, row, game, learner)
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM through the command line
        store.set_state(sid, "paused", interruption_reason(exc), if_owner=owner)
        raise
    except BaseException as exc:
        store.set_state(sid, "failed", f"{type(exc).__name__}: {one_line(exc)}", if_owner=owner)
        raise
    if asked == "pause":
        store.set_state(sid, "paused", if_owner=owner)
    elif asked != "lost":
        store.set_state(sid, "done", "stopped" if asked == "stop" else None, if_owner=owner)
    return store.get(sid)


def run_session_job(spec: tuple[str, int]) -> str:
    """A worker's job: run session `sid` of the database at `path` (its own connection); the final state."""
    path, sid = spec
    store = SessionStore(Path(path))
    try:
        return run_session(store, sid).state
    finally:
        store.close()


# --- the practised learner -------------------------------------------------------------------------


def practised_agent(store: SessionStore, sid: int) -> PrimitiveAgent | Policy:
    """The session's player at its newest checkpoint (before any: as it starts), learning frozen."""
    row = store.get(sid)
    learner = make_learner(row.config, row.demo_ids)
    _load_newest(store, row, learner)
    return learner.practised()


def experience_scales(store: SessionStore, sid: int) -> tuple[np.ndarray, np.ndarray] | None:
    """A primitive session's memory positions (n, 2) and practice's distance factor of each experience
    at its own stored state (<1 nearer, >1 farther; 1 untouched) at the newest checkpoint; None for
    the direct learners (no memory)."""
    row = store.get(sid)
    if not row.config.is_primitive:
        return None
    learner = PrimitiveSessionLearner(row.config, row.demo_ids)
    _load_newest(store, row, learner)
    return learner.experience_scales()
