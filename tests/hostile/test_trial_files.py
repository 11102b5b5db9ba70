"""A results folder resumes only what it can trust (finding 8): a damaged trial file is run again,
a damaged settings file or other inputs refuse the resume, and every file it writes is standard JSON."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from pydantic import BaseModel, ConfigDict

from labyrinth_core.experiments.errors import ExperimentError
from labyrinth_core.experiments.trials import ResumeRefused, TrialFolder

from .bad_files import DEEP_JSON, make_fifo, one_line, returns_within

INPUTS = {"brio-medium/a": "11", "brio-medium/b": "22", "brio-medium/c": "33"}


class Record(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)

    trial: int
    time: float


def folder(out: Path, inputs=INPUTS, fresh: bool = False) -> TrialFolder:
    return TrialFolder(out, "settings-1", {"n": 1}, fresh, inputs=inputs, record=Record)


@pytest.mark.parametrize(
    "damage",
    [
        "empty object",
        "truncated",
        "list",
        "wrong field",
        "nan",
        "deep",
        "fifo",
        "folder",
        "link to /dev/zero",
        "binary",
    ],
)
def test_a_damaged_trial_file_counts_as_not_finished_and_is_written_again(tmp_path, damage):
    out = tmp_path / "exp"
    f = folder(out)
    f.save("t0", {"trial": 0, "time": 1.5})
    path = out / "trials" / "t0.json"
    path.unlink()
    if damage == "fifo":
        make_fifo(path)
    elif damage == "folder":
        path.mkdir()
    elif damage == "link to /dev/zero":
        path.symlink_to("/dev/zero")
    else:
        path.write_bytes(
            {
                "empty object": b"{}",
                "truncated": b'{"trial": 0, "ti',
                "list": b"[1, 2]",
                "wrong field": b'{"trial": "0", "time": 1.5}',
                "nan": b'{"trial": 0, "time": NaN}',
                "deep": DEEP_JSON.encode(),
                "binary": b"\x89PNG\x00\xff",
            }[damage]
        )
    again = returns_within(30, lambda: folder(out), fifos=(path,) if damage == "fifo" else ())
    assert returns_within(30, lambda: again.load("t0"), fifos=(path,) if damage == "fifo" else ()) is None
    if damage == "folder":  # not the folder's to remove: saving says so in one line
        with pytest.raises(ExperimentError) as info:
            again.save("t0", {"trial": 0, "time": 2.5})
        assert str(path) in one_line(str(info.value))
        return
    again.save("t0", {"trial": 0, "time": 2.5})  # the re-run's record replaces the damaged entry
    assert path.is_file() and not path.is_symlink() and again.load("t0") == {"trial": 0, "time": 2.5}


def test_other_inputs_refuse_the_resume_and_say_what_changed(tmp_path):
    out = tmp_path / "exp"
    folder(out).save("t0", {"trial": 0, "time": 1.5})
    changed = {"brio-medium/a": "11", "brio-medium/b": "99", "brio-medium/d": "44"}
    with pytest.raises(ResumeRefused) as info:
        folder(out, changed)
    text = one_line(str(info.value))
    assert "1 added (brio-medium/d)" in text and "1 removed (brio-medium/c)" in text
    assert "1 changed (brio-medium/b)" in text and text.endswith("use another folder, or fresh=True to discard it")
    assert info.value.out == out and "fresh" not in info.value.problem  # the CLI words the remedy itself
    assert folder(out).load("t0") == {"trial": 0, "time": 1.5}  # the same inputs resume
    assert folder(out, changed, fresh=True).load("t0") is None
    assert folder(out, changed).load("t0") is None  # the fresh start now holds the new inputs


def test_a_folder_whose_inputs_were_not_recorded_is_not_resumed(tmp_path):
    out = tmp_path / "exp"
    out.mkdir()
    (out / "config.json").write_text(json.dumps({"fingerprint": "settings-1", "config": {"n": 1}}))  # older format
    with pytest.raises(ResumeRefused, match="inputs were not recorded"):
        folder(out)
    (out / "config.json").unlink()
    (out / "trials").mkdir()
    (out / "trials" / "t0.json").write_text('{"trial": 0, "time": 1.5}')
    with pytest.raises(ResumeRefused, match="no config.json"):
        folder(out)


@pytest.mark.parametrize("damage", ["fifo", "deep", "empty object", "link to /dev/zero"])
def test_a_damaged_settings_file_refuses_the_resume_in_one_line(tmp_path, damage):
    out = tmp_path / "exp"
    folder(out)
    state = out / "config.json"
    state.unlink()
    if damage == "fifo":
        make_fifo(state)
    elif damage == "link to /dev/zero":
        state.symlink_to("/dev/zero")
    else:
        state.write_text({"deep": DEEP_JSON, "empty object": "{}"}[damage])
    with pytest.raises(ResumeRefused) as info:
        returns_within(30, lambda: folder(out), fifos=(state,) if damage == "fifo" else ())
    assert str(state) in one_line(str(info.value))
    folder(out, fresh=True)  # starting again replaces it
    assert state.is_file() and not state.is_symlink() and folder(out).load("t0") is None


def test_every_file_the_folder_writes_is_standard_json(tmp_path):
    out = tmp_path / "exp"
    f = TrialFolder(out, "settings-1", {"cap": float("inf")}, inputs=INPUTS)
    f.save("t0", {"trial": 0, "time": float("nan")})

    def refuse(name: str):
        raise AssertionError(f"non-standard JSON constant {name}")

    for path in (out / "config.json", out / "trials" / "t0.json"):
        json.loads(path.read_text(), parse_constant=refuse)
    assert json.loads((out / "trials" / "t0.json").read_text()) == {"trial": 0, "time": None}
