"""The wall-clock pacer shared by the play session and the watch view."""

from __future__ import annotations

from app.pacing import MAX_CATCH_UP_STEPS, WallClockPacer

DT = 1 / 60


def test_steps_follow_the_clock_times_the_speed_and_stalls_are_skipped():
    p = WallClockPacer()
    assert p.due(5.0, 0, DT) == 0  # not started
    p.anchor(10.0, 0)
    assert p.due(10.0 + 3 * DT + 1e-9, 0, DT) == 3
    assert p.due(10.0 + 3 * DT + 1e-9, 3, DT) == 0  # caught up
    assert p.due(10.0 + 2 * DT + 1e-9, 3, DT, speed=4.0) == 5  # 4x the wall time, minus the 3 played
    # a 1 s stall: only the cap is due, and the anchor moves on so the next frame owes one step
    assert p.behind(11.0, 3, DT) > MAX_CATCH_UP_STEPS
    assert p.due(11.0, 3, DT) == MAX_CATCH_UP_STEPS
    assert p.due(11.0 + DT + 1e-9, 3 + MAX_CATCH_UP_STEPS, DT) == 1
    assert p.due(20.0, 0, DT, speed=2.0) == 2 * MAX_CATCH_UP_STEPS
    p.clear()
    assert p.time is None and p.due(30.0, 0, DT) == 0
