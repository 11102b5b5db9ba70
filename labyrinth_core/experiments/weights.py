"""The paper's Figure 6: the distance weight on position, velocity and tilt each varied with the
others at their defaults; per setting, observation vs practice with tables vs LWPR.

Each distinct weight setting is one practice experiment (experiments.practice) in its own
sub-folder `p<position>-v<velocity>-t<tilt>/`, so every setting resumes on its own and the
default weights, which appear in all three panels, run once.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from pydantic import Field

from ..demos.atomic import atomic_write_text
from ..learning.config import LearnerConfig, MetricConfig
from ..learning.practice.config import PracticeLearnerConfig
from ..learning.presets import DEFAULT_PRESET, PresetName
from ..strict_json import dumps_json
from .config import PRACTICE_DUMP_ORDER, ExperimentConfig
from .errors import ExperimentError
from .executors import Executor
from .practice import Learner, PracticeConfig, run_practice

DIMENSIONS = ("position", "velocity", "tilt")


class WeightsConfig(ExperimentConfig):
    dump_order = PRACTICE_DUMP_ORDER

    demos: int = Field(5, ge=1, description="observed games per trial")
    practice_games: int = Field(300, ge=1)
    test_games: int = Field(10, ge=1)
    q: list[Learner] = Field(default_factory=lambda: ["tables", "lwpr"], min_length=1)
    position: list[float] = Field(default_factory=lambda: [1.0, 10.0, 100.0, 1000.0], min_length=1)
    velocity: list[float] = Field(default_factory=lambda: [0.1, 1.0, 10.0, 100.0], min_length=1)
    tilt: list[float] = Field(default_factory=lambda: [0.1, 1.0, 10.0, 100.0], min_length=1)
    preset: PresetName = Field(
        DEFAULT_PRESET, description="the preset `learner` and `practice` started from (learning.presets)"
    )
    learner: LearnerConfig = Field(default_factory=lambda: LearnerConfig(failure_scale=None))
    practice: PracticeLearnerConfig = Field(default_factory=PracticeLearnerConfig)

    def settings(self) -> list[tuple[str, float, MetricConfig]]:
        """(dimension varied, its value, the whole metric) for every bar group of the figure."""
        out = []
        for dim in DIMENSIONS:
            for v in getattr(self, dim):
                out.append((dim, v, self.learner.metric.model_copy(update={dim: float(v)})))
        return out

    def practice_config(self, metric: MetricConfig) -> PracticeConfig:
        return PracticeConfig(
            maze=self.maze,
            demos=[self.demos],
            trials=self.trials,
            practice_games=self.practice_games,
            test_games=self.test_games,
            q=self.q,
            seed=self.seed,
            player=self.player,
            demos_dir=self.demos_dir,
            max_game_seconds=self.max_game_seconds,
            figure_after=self.practice_games,  # no Figure-4 games here
            preset=self.preset,
            learner=self.learner.model_copy(update={"metric": metric}),
            practice=self.practice,
        )


def setting_folder(out: Path, metric: MetricConfig) -> Path:
    return out / f"p{metric.position:g}-v{metric.velocity:g}-t{metric.tilt:g}"


DrawWeights = Callable[[dict, Path], None]
"""draw(summary, out folder): the caller's picture."""


def run_weights(
    cfg: WeightsConfig,
    out: str | Path,
    jobs: int = 2,
    progress: bool = True,
    fresh: bool = False,
    log: Callable[[str], None] = print,
    draw: DrawWeights | None = None,
    executor: Executor | None = None,
) -> dict:
    """Run (or resume) every weight setting into `out`, then `draw` Figure 6; returns the summary.
    Every setting's units run on `executor` (default: `jobs` local processes)."""
    out = Path(out)
    if any(v < 0 for dim in DIMENSIONS for v in getattr(cfg, dim)):
        raise ExperimentError("distance weights must be 0 or more")
    by: dict[str, dict[str, dict]] = {dim: {} for dim in DIMENSIONS}
    done: dict[Path, dict] = {}
    teacher = None
    for dim, value, metric in cfg.settings():
        folder = setting_folder(out, metric)
        if folder not in done:
            log(f"weights: {dim} = {value:g} ({folder.name})")
            done[folder] = run_practice(
                cfg.practice_config(metric),
                folder,
                jobs=jobs,
                progress=progress,
                fresh=fresh,
                log=log,
                executor=executor,
            )
        s = done[folder]
        teacher = s["teacher_mean_time"]
        by[dim][f"{value:g}"] = s["by_demos"][str(cfg.demos)]
    summary = {
        "format": 1,
        "experiment": "weights",
        "maze": cfg.maze,
        "by_weight": by,
        "teacher_mean_time": teacher,
        "capped_games": int(sum(s["capped_games"] for s in done.values())),
        "config": cfg.model_dump(mode="json"),
        "settings": {p.name: str(p.relative_to(out)) for p in done},
        "skipped_files": next(iter(done.values()))["skipped_files"],  # every setting reads the same database
        "notes": "by_weight[dimension][value] holds the observe / tables / lwpr statistics of that setting, the "
        "other weights at their defaults; std_time is over the trials' mean times",
    }
    atomic_write_text(out / "summary.json", dumps_json(summary, indent=1) + "\n")
    if draw is not None:
        draw(summary, out)
    return summary


def format_weights_summary(summary: dict) -> str:
    lines = [f"distance weights on {summary['maze']}: test game time with penalties (mean ± std over trial means)"]
    for dim, by_value in summary["by_weight"].items():
        for value, row in by_value.items():
            lines.append(
                f"{dim:>8} {value:>6}  "
                + "  ".join(f"{part} {s['mean_time']:6.1f} ± {s['std_time']:4.1f}" for part, s in row.items())
            )
    lines.append(
        f"teacher mean {summary['teacher_mean_time']:.1f} s; games that reached the cap: {summary['capped_games']}"
    )
    return "\n".join(lines)
