"""Issue 28's ablation: what each departure of the `default` preset from the paper buys.

Per departure (a switch of learning.presets, docs/paper-preset.md), two variants: the `default`
preset with that one switch flipped, and the `paper` preset with it flipped; and the two presets
themselves. Every variant is one practice experiment (experiments.practice: observation alone and
practice, the same seeded picks and games) in its own sub-folder `<preset>/` or
`<preset>--<departure>/`, so an interrupted ablation resumes variant by variant, unit by unit.

A switch is flipped from the value its preset runs with to the other preset's. Within-game failure
memory (`failure_scale`) is off in every experiment whatever the preset says (as `experiment
practice` runs it), so for that switch both variants turn it on, at the default preset's value.

Outputs in the folder: `ablation.csv` and `ablation.md` (per variant: observation and practice,
mean ± standard error over the trials' means, × the teacher's mean, and the difference against
its preset) and `summary.json`.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal, NamedTuple

from pydantic import Field, field_validator
from tqdm import tqdm

from ..demos.atomic import atomic_write_text
from ..learning.presets import PRESETS, Preset, PresetName, preset
from ..strict_json import dumps_json
from .config import PRACTICE_DUMP_ORDER, ExperimentConfig
from .errors import ExperimentError
from .executors import Executor
from .observe import open_experiment
from .practice import Learner, PracticeConfig, PracticeRecord, run_practice

SUMMARY_FORMAT = 1


class Departure(NamedTuple):
    name: str  # what --departures takes
    section: Literal["learner", "practice"]  # which of a preset's configs holds the switch
    path: tuple[str, ...]  # the field within it


# The switches of docs/paper-preset.md that are fields and change a bar. Not here: Figure 4's panel
# (`figure_scale`, in no bar) and wall geometry while playing (not a switch yet).
DEPARTURES: tuple[Departure, ...] = (
    Departure("pieces.split", "learner", ("pieces", "split")),
    Departure("pieces.continuation_every", "learner", ("pieces", "continuation_every")),
    Departure("subgoal.progress_window", "learner", ("subgoal", "progress_window")),
    Departure("command_noise", "learner", ("command_noise",)),
    Departure("failure_scale", "learner", ("failure_scale",)),
    Departure("learn_from_failed_games", "learner", ("learn_from_failed_games",)),
    Departure("candidates", "practice", ("candidates",)),
    Departure("reward.corner_stall_is_failure", "practice", ("reward", "corner_stall_is_failure")),
    Departure("reward.direct_corner_restart", "practice", ("reward", "direct_corner_restart")),
)
DEPARTURE_NAMES: tuple[str, ...] = tuple(d.name for d in DEPARTURES)


def _get(data: dict, path: tuple[str, ...]) -> Any:
    for key in path:
        data = data[key]
    return data


def _set(data: dict, path: tuple[str, ...], value: Any) -> None:
    for key in path[:-1]:
        data = data[key]
    data[path[-1]] = value


class Variant(NamedTuple):
    folder: str  # its sub-folder of the ablation's
    preset: PresetName
    departure: str | None  # None: the preset itself
    value: Any  # the flipped switch's value (None for a preset)
    practice: PracticeConfig


class AblationConfig(ExperimentConfig):
    dump_order = PRACTICE_DUMP_ORDER

    trials: int = Field(10, ge=1, description="trials per variant")
    demos: int = Field(5, ge=1, description="observed games per trial (k)")
    practice_games: int = Field(300, ge=1, description="practice games per trial")
    test_games: int = Field(10, ge=1, description="test games per trial, of observation alone and after practice")
    q: Learner = Field("tables", description="the practised learner")
    scale: Literal["v1", "v2"] = Field("v2", description="the practice learner's version of the scale")
    reward: Literal["paper", "direct"] = Field("paper", description="the practice learner's reward terms")
    departures: list[str] = Field(default_factory=lambda: list(DEPARTURE_NAMES), min_length=1)

    @field_validator("departures")
    @classmethod
    def _known(cls, names: list[str]) -> list[str]:
        for name in names:
            if name not in DEPARTURE_NAMES:
                raise ValueError(f"unknown departure {name!r}: choose from {', '.join(DEPARTURE_NAMES)}")
        if len(set(names)) != len(names):
            raise ValueError(f"departures lists one twice: {names}")
        return names

    def as_run(self, name: PresetName) -> Preset:
        """The preset as the experiments run it: within-game failure memory off, this run's q, scale and reward."""
        p = preset(name)
        practice = PracticeConfig.from_options(q=self.q, scale=self.scale, reward=self.reward, practice=p.practice)
        return p.model_copy(
            update={"learner": p.learner.model_copy(update={"failure_scale": None}), "practice": practice.practice}
        )

    def practice_config(self, name: PresetName, learner: dict, practice: dict) -> PracticeConfig:
        return PracticeConfig(
            maze=self.maze,
            demos=[self.demos],
            trials=self.trials,
            practice_games=self.practice_games,
            test_games=self.test_games,
            q=[self.q],
            seed=self.seed,
            player=self.player,
            demos_dir=self.demos_dir,
            max_game_seconds=self.max_game_seconds,
            figure_after=self.practice_games,  # no Figure-4 games here
            preset=name,
            learner=learner,
            practice=practice,
        )

    def variants(self) -> list[Variant]:
        """The two presets, then per departure the default and the paper preset with that switch flipped."""
        run = {name: self.as_run(name) for name in PRESETS}
        nominal = {name: preset(name) for name in PRESETS}
        out = [
            Variant(name, name, None, None, self.practice_config(name, run[name].learner, run[name].practice))
            for name in PRESETS
        ]
        for d in DEPARTURES:
            if d.name not in self.departures:
                continue
            on = _get(getattr(nominal["default"], d.section).model_dump(), d.path)
            off = _get(getattr(nominal["paper"], d.section).model_dump(), d.path)
            for name in PRESETS:
                configs = {s: getattr(run[name], s).model_dump() for s in ("learner", "practice")}
                value = off if _get(configs[d.section], d.path) == on else on
                _set(configs[d.section], d.path, value)
                cfg = self.practice_config(name, configs["learner"], configs["practice"])
                out.append(Variant(f"{name}--{d.name}", name, d.name, value, cfg))
        return out


def standard_error(part: dict) -> float | None:
    """The standard error of a part's mean over its trials' means (None with one trial): the practice
    summary's std_time is their population standard deviation."""
    n = part["trials"]
    return None if n < 2 else part["std_time"] / math.sqrt(n - 1)


def run_ablation(
    cfg: AblationConfig,
    out: str | Path,
    jobs: int = 2,
    progress: bool = True,
    fresh: bool = False,
    log: Callable[[str], None] = print,
    executor: Executor | None = None,
) -> dict:
    """Run (or resume) every variant into its sub-folder of `out`; write ablation.csv, ablation.md and
    summary.json; returns the summary."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ExperimentError(f"the results folder {out} exists and is not a folder")
    variants = cfg.variants()
    if not fresh:  # a variant's folder made with other settings refuses the resume before any variant runs
        for v in variants:
            open_experiment(v.practice, out / v.folder, jobs, False, PracticeRecord)
    results: dict[str, dict] = {}
    bar = tqdm(total=len(variants), desc="ablation variants", unit="variant", disable=not progress)
    try:
        for v in variants:
            log(f"ablation: {v.folder}")
            results[v.folder] = run_practice(
                v.practice, out / v.folder, jobs=jobs, progress=progress, fresh=fresh, log=log, executor=executor
            )
            bar.update(1)
    finally:
        bar.close()
    rows = [_row(cfg, v, results[v.folder], results[v.preset]) for v in variants]
    first = results[variants[0].folder]
    summary = {
        "format": SUMMARY_FORMAT,
        "experiment": "ablation",
        "maze": cfg.maze,
        "teacher_mean_time": first["teacher_mean_time"],
        "rows": rows,
        "capped_games": int(sum(s["capped_games"] for s in results.values())),
        "config": cfg.model_dump(mode="json"),
        "skipped_files": first["skipped_files"],  # every variant reads the same database
        "notes": "per variant: observe (learning from observation alone) and practice (after practice_games "
        "games), mean_time over all test games and se, the standard error of the mean over the trials' mean "
        "times (null with one trial); x_teacher: mean_time over the teacher's mean; diff: mean_time minus that "
        "of the variant's preset (what turning the switch to value changes); each variant's own summary.json "
        "is in its folder",
    }
    atomic_write_text(out / "ablation.csv", ablation_csv(rows))
    atomic_write_text(out / "ablation.md", ablation_markdown(summary))
    atomic_write_text(out / "summary.json", dumps_json(summary, indent=1) + "\n")
    return summary


def _row(cfg: AblationConfig, v: Variant, s: dict, base: dict) -> dict:
    teacher = s["teacher_mean_time"]
    row: dict[str, Any] = {
        "departure": v.departure,
        "preset": v.preset,
        "value": v.value,
        "folder": v.folder,
    }
    for label, part in (("observe", "observe"), ("practice", cfg.q)):
        mine, theirs = s["by_demos"][str(cfg.demos)][part], base["by_demos"][str(cfg.demos)][part]
        row[label] = {
            "mean_time": mine["mean_time"],
            "se": standard_error(mine),
            "x_teacher": mine["mean_time"] / teacher,
            "diff": mine["mean_time"] - theirs["mean_time"],
            "hole_falls": mine["hole_falls"],
        }
    return row


CSV_FIELDS = [
    "departure",
    "preset",
    "value",
    "folder",
    "observe_mean",
    "observe_se",
    "observe_x_teacher",
    "observe_diff",
    "practice_mean",
    "practice_se",
    "practice_x_teacher",
    "practice_diff",
]


def ablation_csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        flat = {k: r[k] if k != "value" else dumps_json(r[k]) for k in ("departure", "preset", "value", "folder")}
        if r["departure"] is None:
            flat["departure"], flat["value"] = "", ""
        for part in ("observe", "practice"):
            p = r[part]
            flat |= {
                f"{part}_mean": f"{p['mean_time']:.3f}",
                f"{part}_se": "" if p["se"] is None else f"{p['se']:.3f}",
                f"{part}_x_teacher": f"{p['x_teacher']:.3f}",
                f"{part}_diff": f"{p['diff']:.3f}",
            }
        w.writerow(flat)
    return buf.getvalue()


def _diff(d: float) -> str:
    return f"{round(d, 1) or 0.0:+.1f}"  # a difference that rounds to zero is +0.0, not -0.0


def _mean_se(p: dict) -> str:
    return f"{p['mean_time']:.1f}" + ("" if p["se"] is None else f" ± {p['se']:.1f}")


def _variant(r: dict) -> str:
    return r["preset"] if r["departure"] is None else f"{r['preset']}, {r['departure']} = {dumps_json(r['value'])}"


def ablation_markdown(summary: dict) -> str:
    cfg = summary["config"]
    lines = [
        f"# Ablation on {summary['maze']}",
        "",
        (
            f"k = {cfg['demos']} observed games, {cfg['trials']} trials, {cfg['test_games']} test games per trial; "
            f"practice: {cfg['practice_games']} games, {cfg['q']}, scale {cfg['scale']}, reward {cfg['reward']}. "
            f"Game time with penalties (s), mean ± standard error over the trials' means; × teacher: over the "
            f"teacher's mean ({summary['teacher_mean_time']:.1f} s); Δ: against the variant's preset."
        ),
        "",
        "| departure | variant | observation | × teacher | Δ | practice | × teacher | Δ |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in summary["rows"]:
        o, p = r["observe"], r["practice"]
        lines.append(
            f"| {r['departure'] or '(preset)'} | {_variant(r)} | {_mean_se(o)} | {o['x_teacher']:.2f} | "
            f"{_diff(o['diff'])} | {_mean_se(p)} | {p['x_teacher']:.2f} | {_diff(p['diff'])} |"
        )
    return "\n".join(lines) + "\n"


def format_ablation(summary: dict) -> str:
    """The table for the terminal."""
    lines = [
        (
            f"ablation on {summary['maze']}: test game time with penalties (mean ± s.e. over trial means), "
            f"× teacher ({summary['teacher_mean_time']:.1f} s), Δ against the preset"
        )
    ]
    for r in summary["rows"]:
        o, p = r["observe"], r["practice"]
        lines.append(
            f"{_variant(r):<52} observe {_mean_se(o):>13} ×{o['x_teacher']:5.2f} {_diff(o['diff']):>7}   "
            f"practice {_mean_se(p):>13} ×{p['x_teacher']:5.2f} {_diff(p['diff']):>7}"
        )
    lines.append(f"games that reached the cap: {summary['capped_games']}")
    return "\n".join(lines)
