"""The study's report: the result of both conditions as study.json, a summary table and two plots."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from glfd_drake.atomic_files import save_figure_atomically, write_text_atomically
from glfd_drake.experiments.user_study.records import ConditionResult

CONDITIONS = ("unguided", "guided")


@dataclasses.dataclass
class StudyResult:
    """The simulated study: both conditions, the participants, and where the outputs went."""

    participants: int
    seed: int
    conditions: dict
    participant_traits: list
    settings: dict
    seconds: float = 0.0
    files: dict = dataclasses.field(default_factory=dict)

    @property
    def guided(self) -> ConditionResult:
        return self.conditions["guided"]

    @property
    def unguided(self) -> ConditionResult:
        return self.conditions["unguided"]

    def to_dict(self) -> dict:
        """The study.json content (no timings, so the same seed gives identical JSON)."""
        data = {name: self.conditions[name].to_dict() for name in ("guided", "unguided")}
        data.update(
            participants=self.participants,
            seed=self.seed,
            settings=self.settings,
            participant_traits=[p.to_dict() for p in self.participant_traits],
        )
        return data

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, sort_keys=False, allow_nan=False)

    def summary_table(self) -> str:
        """A few lines: per condition success rate, attempts-needed counts and failure reasons."""
        attempts_allowed = self.settings["attempts"]
        header = (
            f"{'condition':<10} {'success':>8} "
            + " ".join(f"{f'{k} att.':>7}" for k in range(1, attempts_allowed + 1))
            + f" {'failed':>7}  failure reasons (attempts)"
        )
        lines = [header]
        for name in ("unguided", "guided"):
            result = self.conditions[name]
            counts = [sum(1 for a in result.attempts if a == k) for k in range(1, attempts_allowed + 1)]
            failed = sum(1 for a in result.attempts if a == "failed")
            reasons = ", ".join(f"{k} {v}" for k, v in sorted(result.failures.items())) or "-"
            lines.append(
                f"{name:<10} {100 * result.success_rate:7.0f}% "
                + " ".join(f"{c:>7}" for c in counts)
                + f" {failed:>7}  {reasons}"
            )
        return "\n".join(lines)

    def write(self, out_dir) -> dict:
        """Writes study.json and the plots into `out_dir` (atomically); returns {name: path}."""
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        files = {"json": write_text_atomically(out_dir / "study.json", self.to_json() + "\n")}
        files.update(_write_plots(self, out_dir))
        self.files = {k: str(v) for k, v in files.items()}
        return self.files


def _write_plots(study: StudyResult, out_dir: Path) -> dict:
    """Draws the attempts-needed and failure-reason bar charts into `out_dir`; returns {name: path}."""
    # matplotlib loads only when plots are written (about 0.5 s, and its backend must be chosen before
    # pyplot is first imported: a library module should not do that on import).
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"unguided": "#c0392b", "guided": "#2e86c1"}
    attempts_allowed = study.settings["attempts"]
    labels = [str(k) for k in range(1, attempts_allowed + 1)] + ["failed"]
    figure, axes = plt.subplots(figsize=(6, 3.6))
    width = 0.38
    for offset, name in zip((-0.5, 0.5), ("unguided", "guided")):
        result = study.conditions[name]
        counts = [sum(1 for a in result.attempts if str(a) == label) for label in labels]
        axes.bar(
            np.arange(len(labels)) + offset * width,
            counts,
            width,
            color=colours[name],
            label=f"{name} ({100 * result.success_rate:.0f}% success)",
        )
    axes.set_xticks(np.arange(len(labels)), [f"{label}" for label in labels])
    axes.set_xlabel("attempts needed to succeed")
    axes.set_ylabel("participants")
    axes.set_title(f"Simulated mock-weld study ({study.participants} participants, seed {study.seed})", fontsize=11)
    axes.yaxis.get_major_locator().set_params(integer=True)
    axes.legend()
    figure.tight_layout()
    files = {"attempts_plot": save_figure_atomically(figure, out_dir / "study_attempts.png", dpi=120)}
    plt.close(figure)

    reasons = sorted(set().union(*(study.conditions[n].failures for n in CONDITIONS))) or ["none"]
    figure, axes = plt.subplots(figsize=(6, 3.6))
    for offset, name in zip((-0.5, 0.5), ("unguided", "guided")):
        failures = study.conditions[name].failures
        axes.barh(
            np.arange(len(reasons)) + offset * width,
            [failures.get(r, 0) for r in reasons],
            width,
            color=colours[name],
            label=name,
        )
    axes.set_yticks(np.arange(len(reasons)), [r.replace("_", " ") for r in reasons])
    axes.set_xlabel("failed attempts")
    axes.set_title("Why attempts failed (UR5 reproduction)", fontsize=11)
    axes.xaxis.get_major_locator().set_params(integer=True)
    axes.legend()
    figure.tight_layout()
    files["failures_plot"] = save_figure_atomically(figure, out_dir / "study_failures.png", dpi=120)
    plt.close(figure)
    return files


def seeds_markdown(results) -> str:
    """The README's study results over several seeds: mean and range per condition, then each seed's table.

    Args:
        results: `StudyResult`s of the same study settings, one per seed.
    """
    participants = sorted({r.participants for r in results})
    seeds = [r.seed for r in results]
    lines = [
        f"Seeds {', '.join(str(s) for s in seeds)}; {' or '.join(str(p) for p in participants)} participants per "
        f"seed (`glfd study --participants {participants[0]} --seed N`):",
        "",
        "| condition | mean success | range over seeds | per seed |",
        "| --- | --- | --- | --- |",
    ]
    for name in ("unguided", "guided"):
        rates = np.array([r.conditions[name].success_rate for r in results])
        lines.append(
            f"| {name} | {100 * rates.mean():.0f} % | {100 * rates.min():.0f}-{100 * rates.max():.0f} % | "
            + ", ".join(f"{100 * rate:.0f} %" for rate in rates)
            + " |"
        )
    for result in results:
        lines += ["", f"Seed {result.seed}:", "", "```", result.summary_table(), "```"]
    return "\n".join(lines)
