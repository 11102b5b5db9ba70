"""What a person watching a game must be told as it happens: a penalty, the goal, the end of time.

One place turns a step's `Event`s into `Notice`s, for a person's game and the agent's alike;
only the wording differs (`PLAYER`, `AGENT`). The app shows them as notifications.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from .game import Event, Game, GameResult

NoticeKind = Literal["hole", "reset", "goal", "gave_up", "failed"]


@dataclass(frozen=True)
class Notice:
    kind: NoticeKind
    clock: float
    message: str
    where: tuple[float, float] | None = None  # the ball's place when it happened (board frame, m)


@dataclass(frozen=True)
class Wording:
    """How the notices name who plays; `{result}` is `describe_result` of the finished game."""

    hole: str
    goal: str
    gave_up: str


PLAYER = Wording(hole="Fell into a hole", goal="Goal! {result}", gave_up="Time is up. {result}")
AGENT = Wording(hole="The agent fell into a hole", goal="The agent {result}.", gave_up="The agent {result}.")


def describe_result(res: GameResult) -> str:
    how = "reached the goal" if res.completed else "gave up"
    falls = f"{res.hole_falls} hole fall{'s' * (res.hole_falls != 1)}"
    pens = f"{falls}, {res.resets} no-progress reset{'s' * (res.resets != 1)}"
    return f"{how} in {res.time:.1f} s ({res.play_time:.1f} s play, {pens})"


def game_notices(game: Game, events: Event, wording: Wording) -> list[Notice]:
    """The notices of the step that just returned `events`."""
    notices: list[Notice] = []
    if events & (Event.HOLE | Event.RESET):
        where = game.recording.position[-1]  # where it failed: the ball has been moved on since
        pen = game.rules.penalty_seconds
        if events & Event.HOLE:
            notices.append(Notice("hole", game.clock, f"{wording.hole}: +{pen:g} s", where))
        if events & Event.RESET:
            quiet = game.rules.no_progress_seconds
            notices.append(Notice("reset", game.clock, f"No progress for {quiet:g} s: moved on, +{pen:g} s", where))
    if game.done:
        res = game.result()
        kind, text = ("goal", wording.goal) if res.completed else ("gave_up", wording.gave_up)
        notices.append(Notice(kind, game.clock, text.format(result=describe_result(res))))
    return notices
