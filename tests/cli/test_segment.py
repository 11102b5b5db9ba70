"""`labyrinth segment` / `segment-stats`: output contracts, the Figure-3 picture, the agreement
measure and its label translation, the overlay data for the 3D view, user mistakes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from labyrinth_core import BoardState, Game, GameRules
from labyrinth_core.cli.main import main
from labyrinth_core.demos.gamefile import GameMeta, IntentSpan, StartState, load_game
from labyrinth_core.demos.store import DemoStore
from labyrinth_core.segmentation import KINDS, segment_game
from labyrinth_core.segmentation.primitives import SYMBOLS, PrimitiveType
from labyrinth_core.segmentation.stats import reference_kinds
from labyrinth_core.viz.overlay import overlay_data, overlay_for_game
from tests.helpers import BOX, ON_WALL, R

CREATED = "2025-01-31T12:00:00+00:00"
CONTRACT = {"instances_per_type", "coverage", "agreement", "ms_per_game"}


def scripted(start, script, labels=None):
    game = Game(BOX, rules=GameRules(max_game_seconds=120))
    game.reset(BoardState(position=start))
    for steps, cmd in script:
        for _ in range(steps):
            game.step(*cmd)
    intent = None
    if labels is not None:
        intent = [IntentSpan(start=a, end=b, label=lab) for a, b, lab in labels(game.steps)]
    meta = GameMeta.for_game(game, "teacher:1", created=CREATED, start=StartState(position=start), intent=intent)
    return game, meta


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    root = tmp_path_factory.mktemp("seg")
    maze_file = root / "box.json"
    maze_file.write_text(BOX.to_json())
    store = DemoStore(root / "demos")
    guide, meta = scripted((0.10, 0.04), [(40, (-0.015, 0.0)), (40, (0.02, 0.008))], lambda n: [(0, n, "guide")])
    store.save(guide, meta, "free")
    off, meta = scripted((0.10, ON_WALL), [(20, (0.0, -0.02)), (25, (0.0, 0.04))], lambda n: [(0, n, "off_wall")])
    store.save(off, meta, "off")
    tour, meta = scripted(
        (0.10, 0.11),
        [(30, (0.0, -0.04)), (40, (0.04, -0.02)), (70, (0.04, -0.04)), (50, (0.006, -0.006)), (40, (-0.01, 0.05))],
    )
    store.save(tour, meta, "tour")
    return root, maze_file, store


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(code: int, err: str, text: str) -> None:
    assert code == 2 and err.count("\n") == 1 and err.startswith("labyrinth: error: ") and text in err, err


def test_segment_json_and_figure(demos, capsys, tmp_path):
    root, maze_file, _ = demos
    png = tmp_path / "fig" / "tour.png"
    code, out, _ = run(
        capsys, "segment", "tour", "--demos-dir", root / "demos", "--maze", maze_file, "--json", "--png", png
    )
    assert code == 0
    data = json.loads(out)
    assert [i["kind"] for i in data["instances"]] == [
        "guide",
        "roll_off_wall",
        "guide",
        "roll_to_corner",
        "corner",
        "roll_from_wall",
        "guide",
    ]
    assert data["coverage"] == 1.0 and set(data["instances_per_type"]) == {k.value for k in KINDS}
    assert all(len(i["state"]) == 6 and len(i["subgoal"]) == 6 for i in data["instances"])
    assert data["contacts"] and all(c["end"] > c["start"] for c in data["contacts"])
    raw = png.read_bytes()
    assert raw[:8] == b"\x89PNG\r\n\x1a\n" and len(raw) > 20_000


def test_segment_text_by_path(demos, capsys):
    root, maze_file, _ = demos
    code, out, _ = run(capsys, "segment", root / "demos" / "test-box" / "tour.npz", "--maze", maze_file)
    assert code == 0
    assert "Roll Off Wall" in out and "Corner" in out and "covering 100.0% of the game" in out


def test_segment_stats_contract_and_agreement(demos, capsys):
    root, maze_file, store = demos
    code, out, _ = run(capsys, "segment-stats", "--maze", maze_file, "--demos-dir", root / "demos", "--json")
    assert code == 0
    data = json.loads(out)
    assert CONTRACT <= set(data)
    assert set(data["instances_per_type"]) == {k.value for k in KINDS}
    assert data["games"] == 3 and data["labelled_games"] == 2
    # "free" is one Guide labelled guide throughout; "off" is a Roll From Wall and then a Guide,
    # all labelled off_wall: the agreeing steps are the free game and the Roll From Wall.
    free, off = store.load("free"), store.load("off")
    segs = {g.id: segment_game(g, BOX) for g in (free, off)}
    rfw = sum(i.duration_steps for i in segs["off"].instances if i.kind is PrimitiveType.ROLL_FROM_WALL)
    assert 0 < rfw < off.steps
    assert data["agreement"] == pytest.approx((free.steps + rfw) / (free.steps + off.steps), abs=1e-4)
    assert 0 <= data["coverage"] <= 1 and data["ms_per_game"] > 0
    code, out, _ = run(
        capsys,
        "segment-stats",
        "--maze",
        maze_file,
        "--demos-dir",
        root / "demos",
        "--json",
        "--noise-mm",
        "0.5",
        "--seed",
        "3",
    )
    noisy = json.loads(out)
    assert code == 0 and noisy["noise_mm"] == 0.5 and abs(noisy["coverage"] - data["coverage"]) < 0.1


def test_user_mistakes_are_one_line(demos, capsys, tmp_path):
    root, maze_file, _ = demos
    code, _, err = run(capsys, "segment", "nosuch", "--demos-dir", root / "demos")
    one_line_error(code, err, "no demonstration 'nosuch'")
    code, _, err = run(
        capsys, "segment", "tour", "--demos-dir", root / "demos", "--maze", maze_file, "--noise-mm", "-1"
    )
    one_line_error(code, err, "--noise-mm")
    code, _, err = run(
        capsys, "segment", "tour", "--demos-dir", root / "demos", "--maze", maze_file, "--noise-mm", "1", "--seed", "-1"
    )
    one_line_error(code, err, "--seed must be 0 or more")
    code, _, err = run(capsys, "segment-stats", "--maze", maze_file, "--demos-dir", root / "demos", "--seed", "-1")
    one_line_error(code, err, "--seed must be 0 or more")
    code, _, err = run(capsys, "segment-stats", "--maze", "brio-medium", "--demos-dir", tmp_path / "empty")
    one_line_error(code, err, "no games for maze 'brio-medium'")
    code, _, err = run(capsys, "segment", "tour", "--demos-dir", root / "demos", "--maze", "brio-medium")
    one_line_error(code, err, "no demonstration 'tour' for maze 'brio-medium'")
    code, _, err = run(capsys, "segment", root / "demos" / "test-box" / "tour.npz", "--maze", "brio-medium")
    one_line_error(code, err, "geometry")


def test_reference_kinds_translate_label_runs():
    labels = np.array(
        ["guide"] * 3
        + ["wall_roll"] * 2
        + ["into_corner"] * 2
        + ["off_wall"]
        + ["wall_roll"] * 2
        + ["off_wall_end"]
        + ["wall_roll"] * 2
        + ["guide"]
        + ["wall_roll"],
        dtype=object,
    )
    names = [KINDS[i].value for i in reference_kinds(labels)]
    assert names == (
        ["guide"] * 3
        + ["roll_to_corner"] * 2
        + ["corner"] * 2
        + ["roll_from_wall"]
        + ["roll_off_wall"] * 3
        + ["roll_from_wall"] * 2
        + ["guide"]
        + ["roll_to_corner"]
    )
    assert list(reference_kinds(np.array(["", "guide", "mystery"], dtype=object))) == [
        -1,
        KINDS.index(PrimitiveType.GUIDE),
        -1,
    ]


def test_overlay_data_for_the_3d_view(demos):
    _, _, store = demos
    game = store.load("tour")
    data = overlay_for_game(game, BOX)
    json.dumps(data)  # plain JSON
    seg = segment_game(game, BOX)
    assert data == overlay_data(seg) | {}
    assert [p["kind"] for p in data["primitives"]] == [i.kind.value for i in seg.instances]
    for p, inst in zip(data["primitives"], seg.instances):
        assert p["symbol"] == SYMBOLS[PrimitiveType(p["kind"])]
        assert p["position"] == pytest.approx(list(inst.state[:2]), abs=1e-5)
        assert p["subgoal"] == pytest.approx(list(inst.subgoal[:2]), abs=1e-5)
    assert len(data["contacts"]) == len(seg.contacts)
    for c, interval in zip(data["contacts"], seg.contacts):
        assert len(c["points"]) == max(interval.end - interval.start, 1)
    corner = next(p for p in data["primitives"] if p["kind"] == "corner")
    assert corner["subgoal"] == pytest.approx([0.2 - R, R], abs=0.0015)
    assert sum(len(t) for t in data["trajectory"]) == game.steps
    assert set(data["legend"]) == {k.value for k in KINDS}


def test_segment_game_takes_a_game_file_or_arrays(demos):
    _, _, store = demos
    game = store.load("tour")
    a, b = segment_game(game, BOX), segment_game(load_game(game.path).arrays, BOX)
    assert [(i.kind, i.start, i.end) for i in a.instances] == [(i.kind, i.start, i.end) for i in b.instances]
    with pytest.raises(ValueError):
        segment_game({"time": game.time}, BOX)


def test_a_bad_png_path_is_one_line(demos, capsys, tmp_path):
    root, maze_file, _ = demos
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    base = ("segment", "tour", "--demos-dir", root / "demos", "--maze", maze_file, "--png")
    code, _, err = run(capsys, *base, a_file / "x.png")
    one_line_error(code, err, "is a file, not a folder")
    code, _, err = run(capsys, *base, tmp_path)
    one_line_error(code, err, "is a folder")
    code, _, err = run(capsys, *base, tmp_path / "x.nosuchformat")
    one_line_error(code, err, "not supported")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]  # no temporary file left behind
