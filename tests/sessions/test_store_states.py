"""Session states and requests (design13.md): every transition the store allows, and every one it refuses."""

from __future__ import annotations

import pytest

from labyrinth_core.sessions.config import SessionConfig
from labyrinth_core.sessions.store import SessionDatabaseError, SessionStore

CONFIG = SessionConfig(games=3, demos=1)


@pytest.fixture
def store(tmp_path):
    with SessionStore(tmp_path / "sessions.sqlite") as s:
        yield s


def in_state(store: SessionStore, state: str, reason: str | None = None) -> int:
    """A new session brought to `state` the way the runner and the service would."""
    sid = store.create(CONFIG, ["d1"], None)
    if state != "queued":
        assert store.claim(sid, "host:1")
    if state not in ("queued", "running"):
        store.set_state(sid, state, reason)
    return sid


def look(store: SessionStore, sid: int) -> tuple:
    row = store.get(sid)
    return row.state, row.reason, row.request, row.owner


# -- claim ------------------------------------------------------------------------------------
@pytest.mark.parametrize("state", ["queued", "paused", "failed"])
def test_claim_makes_a_waiting_session_running_and_ours(store, state):
    sid = in_state(store, state, "ValueError: boom" if state == "failed" else None)
    assert store.claim(sid, "box:42")
    assert look(store, sid) == ("running", None, None, "box:42")
    assert store.get(sid).heartbeat is not None


@pytest.mark.parametrize("state", ["running", "done"])
def test_claim_refuses_a_running_or_done_session(store, state):
    sid = in_state(store, state)
    before = look(store, sid)
    assert not store.claim(sid, "box:42")
    assert look(store, sid) == before


def test_claim_clears_an_old_request(store):
    sid = in_state(store, "running")
    store.request(sid, "pause")
    store.set_state(sid, "paused")
    assert store.claim(sid, "box:2") and store.requested(sid) is None


# -- set_state --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "state,reason",
    [
        ("paused", None),
        ("done", None),
        ("done", "stopped"),
        ("failed", "RuntimeError: the worker stopped unexpectedly (exit code -9)"),
    ],
)
def test_leaving_running_clears_owner_and_request(store, state, reason):
    sid = in_state(store, "running")
    store.request(sid, "pause")
    store.set_state(sid, state, reason)
    assert look(store, sid) == (state, reason, None, None)


def test_set_state_running_keeps_the_owner(store):
    sid = in_state(store, "running")
    store.set_state(sid, "running")
    assert look(store, sid) == ("running", None, None, "host:1")


def test_set_state_if_owner_changes_only_that_owners_running_session(store):
    sid = in_state(store, "running")  # owner host:1
    assert not store.set_state(sid, "failed", "interrupted: process 1 is gone", if_owner="host:2")
    assert look(store, sid) == ("running", None, None, "host:1")
    assert store.set_state(sid, "failed", "interrupted: process 1 is gone", if_owner="host:1")
    assert look(store, sid) == ("failed", "interrupted: process 1 is gone", None, None)
    assert store.claim(sid, "host:3")  # resumed elsewhere: the old owner's late word changes nothing
    assert not store.set_state(sid, "done", if_owner="host:1")
    assert look(store, sid) == ("running", None, None, "host:3")


def test_set_state_refuses_an_unknown_state(store):
    sid = in_state(store, "queued")
    with pytest.raises(ValueError, match="unknown session state"):
        store.set_state(sid, "sleeping")  # type: ignore[arg-type]
    assert look(store, sid)[0] == "queued"


# -- request ----------------------------------------------------------------------------------
@pytest.mark.parametrize("what", ["pause", "stop"])
def test_a_running_session_is_asked_and_keeps_running(store, what):
    sid = in_state(store, "running")
    row = store.request(sid, what)
    assert (row.state, row.request, row.owner) == ("running", what, "host:1")
    assert store.requested(sid) == what


@pytest.mark.parametrize(
    "first,then,want", [("stop", "pause", "stop"), ("pause", "stop", "stop"), ("pause", "pause", "pause")]
)
def test_a_stop_is_never_weakened_into_a_pause(store, first, then, want):
    sid = in_state(store, "running")
    store.request(sid, first)
    assert store.request(sid, then).request == want


@pytest.mark.parametrize("state", ["queued", "paused", "failed"])
def test_stop_ends_a_session_that_is_not_running(store, state):
    sid = in_state(store, state, "OSError: disk" if state == "failed" else None)
    row = store.request(sid, "stop")
    assert (row.state, row.reason, row.request, row.owner) == ("done", "stopped", None, None)


def test_pause_of_a_queued_session_pauses_it(store):
    sid = in_state(store, "queued")
    assert look(store, sid) != ("paused", None, None, None)
    row = store.request(sid, "pause")
    assert (row.state, row.request) == ("paused", None)


@pytest.mark.parametrize("state,reason", [("paused", None), ("failed", "KeyError: 'x'")])
def test_pause_of_a_paused_or_failed_session_changes_nothing(store, state, reason):
    sid = in_state(store, state, reason)
    assert look(store, store.request(sid, "pause").id) == (state, reason, None, None)


@pytest.mark.parametrize("what", ["pause", "stop"])
def test_a_done_session_refuses_requests(store, what):
    sid = in_state(store, "done")
    with pytest.raises(SessionDatabaseError, match=f"^session {sid} is done$"):
        store.request(sid, what)
    assert look(store, sid) == ("done", None, None, None)


def test_an_unknown_request_is_refused(store):
    sid = in_state(store, "running")
    with pytest.raises(ValueError, match="pause or stop"):
        store.request(sid, "faster")  # type: ignore[arg-type]
    assert store.requested(sid) is None


# -- requeue ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "state,reason", [("paused", None), ("failed", "ValueError: boom"), ("paused", "interrupted: the server stopped")]
)
def test_requeue_puts_a_paused_or_failed_session_back_in_the_queue(store, state, reason):
    sid = in_state(store, state, reason)
    assert look(store, store.requeue(sid).id) == ("queued", None, None, None)
    assert store.claim(sid, "box:9")


def test_requeue_of_a_queued_session_leaves_it_queued(store):
    sid = in_state(store, "queued")
    assert store.requeue(sid).state == "queued"


@pytest.mark.parametrize("state", ["running", "done"])
def test_requeue_refuses_a_running_or_done_session(store, state):
    sid = in_state(store, state)
    before = look(store, sid)
    with pytest.raises(SessionDatabaseError, match=f"^session {sid} is {state}$"):
        store.requeue(sid)
    assert look(store, sid) == before
