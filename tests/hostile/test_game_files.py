"""Hostile game files: whatever a file holds, load_game fails with one GameFileError line naming it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from labyrinth_core.demos.gamefile import MAX_META_BYTES, load_game, save_game
from labyrinth_core.errors import GameFileError

from .bad_files import (
    DEEP_JSON,
    LONG_NUMBER,
    json_with,
    make_char_device,
    make_fifo,
    npy_bytes,
    one_line,
    returns_within,
    with_result,
    write_game,
)


def refused(path: Path, *words: str) -> str:
    with pytest.raises(GameFileError) as info:
        load_game(path)
    msg = one_line(str(info.value))
    assert str(path) in msg, msg
    for w in words:
        assert w in msg, msg
    return msg


# -- finding 3: any failure is a GameFileError ------------------------------------------------
def test_deeply_nested_metadata(tmp_path, arrays):
    refused(
        write_game(tmp_path / "deep.npz", arrays, DEEP_JSON), "'meta' record is not valid JSON", "nested too deeply"
    )


def test_a_5001_digit_number_in_the_metadata(tmp_path, arrays, meta_dict):
    text = json_with(meta_dict, ("format_version",), LONG_NUMBER)
    refused(write_game(tmp_path / "long.npz", arrays, text), "'meta' record is not valid JSON", "too long")


def test_random_bytes_and_an_npy_header_that_lies(tmp_path, arrays, meta_dict):
    noise = tmp_path / "noise.npz"
    noise.write_bytes(os.urandom(4096))
    refused(noise, "truncated or corrupted")
    # A well-formed header whose shape claims far more data than the member holds.
    lying = npy_bytes(arrays["time"]).replace(f"'shape': ({len(arrays['time'])},)".encode(), b"'shape': (99999999999,)")
    rest = {k: v for k, v in arrays.items() if k != "time"}
    refused(
        write_game(tmp_path / "lying.npz", rest, meta_dict, extra=[("time.npy", lying)]), "not a readable game file"
    )


# -- finding 4: only regular files, and only so much of them -----------------------------------
def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path):
    fifo = make_fifo(tmp_path / "x.npz")
    with pytest.raises(GameFileError) as info:
        returns_within(10, lambda: load_game(fifo), fifos=(fifo,))
    assert "is a FIFO (named pipe), not a game file" in one_line(str(info.value))


def test_a_link_to_a_device_is_refused_before_reading(tmp_path):
    link = tmp_path / "null.npz"
    link.symlink_to("/dev/null")
    refused(link, "is a character device, not a game file")


def test_a_link_to_dev_zero_reads_nothing(tmp_path):
    """In a child process under a 1 GiB address-space limit: the old reader ran out of memory."""
    link = tmp_path / "zero.npz"
    link.symlink_to("/dev/zero")
    code = (
        "import resource, sys\n"
        "resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))\n"
        "from labyrinth_core.demos.gamefile import load_game\n"
        "from labyrinth_core.errors import GameFileError\n"
        "try:\n"
        f"    load_game({str(link)!r})\n"
        "except GameFileError as exc:\n"
        "    print(exc)\n"
    )
    root = Path(__file__).resolve().parents[2]
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=root,
        env={**os.environ, "PYTHONPATH": str(root)},
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "is a character device, not a game file" in one_line(out.stdout.strip())


def test_a_device_node_named_like_a_game(tmp_path):
    refused(make_char_device(tmp_path / "dev.npz", 1, 5), "is a character device")


def test_a_file_over_the_size_limit_is_not_read(tmp_path):
    path = tmp_path / "huge.npz"
    with open(path, "wb") as fh:
        fh.truncate(300 << 20)  # sparse: nothing is written
    refused(path, "over the 256 MiB limit for a game file")


def test_metadata_over_its_limit(tmp_path, arrays, meta_dict):
    meta_dict["notes"] = {"padding": "x" * (MAX_META_BYTES + 1)}
    refused(write_game(tmp_path / "fat.npz", arrays, meta_dict), "'meta' record is over the 1 MiB limit")


# -- finding 7: metadata that contradicts its arrays --------------------------------------------
@pytest.mark.parametrize("clock", ["NaN", "-1.0", "1e308", "Infinity"])
def test_a_clock_that_is_not_play_time_plus_penalties(tmp_path, arrays, meta_dict, clock):
    text = json_with(meta_dict, ("result", "time"), clock)
    msg = refused(write_game(tmp_path / "clock.npz", arrays, text))
    assert "on the clock" in msg or "bad metadata at result.time" in msg, msg


def test_penalties_must_match_the_events(tmp_path, arrays, meta_dict):
    r = meta_dict["result"]
    fake = with_result(
        meta_dict,
        hole_falls=r["hole_falls"] + 1,
        penalties=r["penalties"] + 1,
        time=r["time"] + meta_dict["rules"]["penalty_seconds"],
    )
    refused(write_game(tmp_path / "falls.npz", arrays, fake), "hole falls, events show")


def test_positions_far_off_the_board(tmp_path, arrays, meta_dict, maze):
    arrays["position"][7] = (1e300, 0.1)
    path = write_game(tmp_path / "far.npz", arrays, meta_dict)
    refused(path, "position at step 7", "off any board")
    with pytest.raises(GameFileError, match=r"off the 0.276 x 0.231 m field"):
        load_game(path, maze)


def test_a_position_just_off_this_maze_but_on_a_larger_board(tmp_path, arrays, meta_dict, maze):
    arrays["position"][3] = (0.5, 0.1)
    path = write_game(tmp_path / "off.npz", arrays, meta_dict)
    assert load_game(path).steps == len(arrays["time"])  # no maze given: any board up to the limit
    with pytest.raises(GameFileError, match="position at step 3"):
        load_game(path, maze)


def test_a_start_off_the_board(tmp_path, arrays, meta_dict):
    meta_dict["start"]["position"] = [-5.0, 0.1]
    refused(write_game(tmp_path / "start.npz", arrays, meta_dict), "the start position")


def test_a_tilt_beyond_the_board_limit(tmp_path, arrays, meta_dict):
    arrays["tilt"][2] = (0.9, 0.0)
    refused(write_game(tmp_path / "tilt.npz", arrays, meta_dict), "tilt at step 2", "beyond the board's limit")


def test_save_refuses_what_load_would_refuse(tmp_path, arrays, meta):
    arrays["position"][0] = (1e300, 0.0)
    with pytest.raises(GameFileError, match="off any board"):
        save_game(tmp_path / "x.npz", arrays, meta)
    assert not (tmp_path / "x.npz").exists()


# -- finding 9: ambiguous zips, and player ids -------------------------------------------------
def test_duplicate_zip_members_are_refused(tmp_path, arrays, meta_dict):
    other = np.array(arrays["position"]) + 0.01
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # zipfile warns about the duplicate name it is asked to write
        path = write_game(tmp_path / "twice.npz", arrays, meta_dict, extra=[("position.npy", npy_bytes(other))])
    refused(path, "holds member 'position.npy' more than once")


@pytest.mark.parametrize(
    "player",
    [
        'policy:<iframe srcdoc="<script>alert(1)</script>">',
        "policy:random\n",
        "teacher:\u0661\u0662",  # Arabic-Indic digits: \\d would take them
        "policy:Random:1",
    ],
)
def test_players_the_software_never_writes(tmp_path, arrays, meta_dict, player):
    meta_dict["player"] = player
    refused(write_game(tmp_path / "who.npz", arrays, meta_dict), "bad metadata at player")


@pytest.mark.parametrize(
    "player", ["policy:random:3", "policy:constant:0.01,-0.02:0", "policy:agent:k=5,seed=0,dir=/tmp/d b:1"]
)
def test_players_the_software_writes(tmp_path, game, player):
    from labyrinth_core.demos.gamefile import GameMeta

    path = save_game(tmp_path / "ok.npz", game, GameMeta.for_game(game, player))
    assert load_game(path).meta.player == player


def test_valid_files_load_and_carry_their_content_hash(tmp_path, game, meta):
    import hashlib

    path = save_game(tmp_path / "good.npz", game, meta)
    loaded = load_game(path)
    assert loaded.content_hash == hashlib.sha256(path.read_bytes()).hexdigest()
    np.testing.assert_array_equal(loaded.position, game.recording.arrays()["position"])
