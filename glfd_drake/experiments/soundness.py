"""Does the guidance's verdict predict the UR5's reproduction? The soundness benchmark as library code.

For each scene: seeded random demonstrations (`random_demonstrations`), each

1. *judged* by the guidance exactly as the GUI judges it (the judges below call the very functions the
   GUI's systems call; a demonstration is *flagged* when, at some sample, the GUI did not show green);
2. *reproduced* with `reproduce` (the paper's method; ``require_inside_region=False``: the motion is judged,
   not the map's membership test) and *verified independently* (`independent_verification`: Drake FK of
   the TCP, a fresh collision checker with the tool at 0.005 rad, the UR5's speed and joint limits);
   it *reproduces* when the report says so and Drake agrees;
3. when it does not, tried with `reproduce_naive` and the ladder-graph optimum `reproduce_optimal` (the
   feasibility oracle), each verified the same way: *reproducible by some method* or by none.

The numbers (per scene, and over all scenes):

- **false green**: green demonstrations that do not reproduce, over the green ones;
- **recall**: demonstrations no method reproduces that were flagged, over those no method reproduces;
- **false alarms**: flagged demonstrations that reproduce, over the flagged ones;
- **blind directions**: tool axes in the task space's orientation range (uniform by solid angle, each at
  a random task-space position) for which the guidance gives no answer, over all such axes.

Two judges are measured in the same run: ``gui``, the GUI's verdict (`guidance_verdict`: the exact tool
status and the live reproduction preview), and ``voxels``, the voxel of the tool's orientation layer alone
(what the GUI judged by before issue 12: the tool inside a shown voxel, or outside every orientation cone).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time

import numpy as np

from glfd_drake.experiments.independent_verification import IndependentVerifier
from glfd_drake.experiments.random_demonstrations import (
    orientations_in_range,
    random_demonstrations,
)
from glfd_drake.guidance import NO_VOXEL
from glfd_drake.reproduction import (
    ReproductionRobot,
    ReproductionThresholds,
    reproduce,
    reproduce_naive,
    reproduce_optimal,
)

JUDGES = ("gui", "layers", "voxels")
#: Goals of issue 12 (printed next to the numbers).
GOALS = dict(false_green=0.01, recall=0.98, false_alarms=0.10, blind_directions=0.0)


@dataclasses.dataclass
class DemonstrationOutcome:
    """One demonstration: what the guidance said and what the UR5 does.

    Attributes:
        index, family, tilt_deg, nearest_mapped_deg, length_m: the drawn demonstration.
        flagged: {judge: whether the GUI showed anything but green at some sample}.
        first_flag: {judge: (sample index, reason word)} of the first such sample, or None.
        warning_lead_s: {judge: how long (s) before the live preview failed the GUI turned red; None when
            the preview did not fail (or the judge has no preview)}.
        gha_report_ok: `reproduce`'s report says reproducible.
        gha_verified_ok: Drake agrees (independent verification of reproduce's joints).
        gha_reasons: the report's failure reasons and the independent check's failures (prefixed "drake:").
        other_method: "naive" or "optimal" when another method reproduces it (report and Drake), else None.
    """

    index: int
    family: str
    tilt_deg: float
    nearest_mapped_deg: float
    length_m: float
    flagged: dict
    first_flag: dict
    warning_lead_s: dict
    gha_report_ok: bool
    gha_verified_ok: bool
    gha_reasons: list
    other_method: str | None

    @property
    def reproduces(self) -> bool:
        return self.gha_report_ok and self.gha_verified_ok

    @property
    def reproducible_by_some_method(self) -> bool:
        return self.reproduces or self.other_method is not None

    @property
    def truth(self) -> str:
        """ "reproduces", "other_method_only" or "no_method"."""
        if self.reproduces:
            return "reproduces"
        return "other_method_only" if self.other_method is not None else "no_method"


def metrics(outcomes, judge: str) -> dict:
    """The confusion matrix and the four rates of issue 12 for one judge (see the module docstring)."""
    flagged = np.array([o.flagged[judge] for o in outcomes], dtype=bool)
    reproduces = np.array([o.reproduces for o in outcomes], dtype=bool)
    some = np.array([o.reproducible_by_some_method for o in outcomes], dtype=bool)
    green = ~flagged
    leads = [o.warning_lead_s.get(judge) for o in outcomes]
    leads = [v for v in leads if v is not None]
    ahead = [v for v in leads if v > 0]

    def ratio(numerator, denominator):
        return float(numerator) / float(denominator) if denominator else float("nan")

    confusion = {
        row: {
            "reproduces": int((mask & reproduces).sum()),
            "other_method_only": int((mask & ~reproduces & some).sum()),
            "no_method": int((mask & ~some).sum()),
        }
        for row, mask in (("green", green), ("flagged", flagged))
    }
    return dict(
        demonstrations=len(outcomes),
        green=int(green.sum()),
        flagged=int(flagged.sum()),
        confusion=confusion,
        false_green=ratio((green & ~reproduces).sum(), green.sum()),
        recall=ratio((flagged & ~some).sum(), (~some).sum()),
        false_alarms=ratio((flagged & reproduces).sum(), flagged.sum()),
        warned_ahead=ratio(len(ahead), len(leads)),
        median_warning_lead_s=float(np.median(ahead)) if ahead else float("nan"),
        false_green_count=int((green & ~reproduces).sum()),
        false_alarm_count=int((flagged & reproduces).sum()),
        missed_count=int((green & ~some).sum()),
    )


class VoxelJudge:
    """Flagged when the tool is in a shown voxel or outside every orientation cone (the tool's voxel alone).

    Evaluates the `GuidanceVoxelFilter` system itself on each sample: with its default cone (derived from the
    map's orientation set: judge ``layers``) or with the 25-degree cone of the GUI before issue 12 (judge
    ``voxels``).
    """

    def __init__(self, gha_map, name: str = "layers"):
        from pydrake.math import RigidTransform

        from glfd_drake.guidance import DEFAULT_AXIS_SIMILARITY_THRESHOLD
        from glfd_drake.systems.guidance_voxel_filter import GuidanceVoxelFilter

        self.name = name
        self._RigidTransform = RigidTransform
        threshold = DEFAULT_AXIS_SIMILARITY_THRESHOLD if name == "voxels" else None
        self._filter = GuidanceVoxelFilter(gha_map, axis_similarity_threshold=threshold)
        self._context = self._filter.CreateDefaultContext()

    def tool_class(self, X_WT) -> int:
        self._filter.get_X_WT_input_port().FixValue(self._context, self._RigidTransform(np.asarray(X_WT)))
        return int(self._filter.EvalVoxels(self._context).tool_class)

    def judge(self, t, X_WT):
        """(flagged, (index, reason) of the first flagged sample or None, warning lead: None)."""
        from glfd_drake.gha.pose_class import PoseClass

        for index, X in enumerate(X_WT):
            code = self.tool_class(X)
            if code != 0:
                reason = "outside_mapped_orientations" if code == NO_VOXEL else PoseClass(code).reason
                return True, (index, reason), None
        return False, None, None

    def blind(self, X_WT) -> bool:
        return self.tool_class(X_WT) == NO_VOXEL


class GuiJudge:
    """The GUI's verdict (`guidance_verdict.judge_demonstration`: exact tool status + live preview)."""

    name = "gui"

    def __init__(self, gha_map, robot):
        from glfd_drake.tool_status import task_space_bounds

        self._map = gha_map
        self._robot = robot
        self._bounds = task_space_bounds(gha_map)

    def judge(self, t, X_WT):
        from glfd_drake.guidance_verdict import judge_demonstration, warning_lead

        judgement = judge_demonstration(
            t, X_WT, self._robot, self._map, bounds=self._bounds, until_preview_failure=True
        )
        return judgement.flagged, judgement.first_flag, warning_lead(judgement, t)

    def blind(self, X_WT) -> bool:
        from glfd_drake.tool_status import tool_status

        return int(tool_status(X_WT, self._robot, self._map, bounds=self._bounds).code[0]) == NO_VOXEL


def _judges(gha_map, scenario, robot, names):
    judges = {}
    for name in names:
        if name in ("voxels", "layers"):
            judges[name] = VoxelJudge(gha_map, name)
        elif name == "gui":
            judges[name] = GuiJudge(gha_map, robot)
        else:
            raise ValueError(f"unknown judge {name!r}; expected one of {JUDGES}")
    return judges


def _verified(verifier, joints, report, X_WT):
    drake = verifier.check(joints.t, joints.q, X_WT)
    reasons = sorted({f.reason for f in report.failures if f.reason != "outside_region"})
    return report.reproducible, drake.ok, reasons + [f"drake:{r}" for r in drake.reasons]


def evaluate_scene(
    gha_map,
    count: int,
    seed: int = 0,
    judges=JUDGES,
    num_directions: int = 2000,
    progress=None,
) -> dict:
    """Runs the benchmark on one scene's map (see the module docstring).

    Args:
        gha_map: the scene's `GhaMap`, with its scenario.
        count: demonstrations to draw.
        seed: the demonstrations' sequence seed.
        judges: which judges to measure ("gui", "voxels").
        num_directions: tool axes sampled for the blind-direction count.
        progress: callable(str) for progress lines, or None.

    Returns:
        {"scene", "scenario_hash", "outcomes" (list of DemonstrationOutcome), "metrics" {judge: ...},
         "blind_directions" {judge: fraction}, "seconds" {...}}.
    """
    scenario = gha_map.scenario
    started = time.perf_counter()
    robot = ReproductionRobot.from_scenario(scenario)
    verifier = IndependentVerifier(scenario)
    judge_systems = _judges(gha_map, scenario, robot, judges)
    thresholds = ReproductionThresholds(require_inside_region=False)
    demonstrations = random_demonstrations(scenario.task_space, count, seed)
    seconds = {"judge": 0.0, "reproduce": 0.0, "verify": 0.0, "oracle": 0.0}
    outcomes = []
    for demo in demonstrations:
        flagged, first, lead = {}, {}, {}
        for name, judge in judge_systems.items():
            start = time.perf_counter()
            flagged[name], first[name], lead[name] = judge.judge(demo.t, demo.X_WT)
            seconds["judge"] += time.perf_counter() - start
        start = time.perf_counter()
        joints, report = reproduce(gha_map, (demo.t, demo.X_WT), robot=robot, thresholds=thresholds)
        seconds["reproduce"] += time.perf_counter() - start
        start = time.perf_counter()
        report_ok, drake_ok, reasons = _verified(verifier, joints, report, demo.X_WT)
        seconds["verify"] += time.perf_counter() - start
        other = None
        if not (report_ok and drake_ok):
            start = time.perf_counter()
            for method, run in (("naive", reproduce_naive), ("optimal", reproduce_optimal)):
                other_joints, other_report = run(
                    scenario, (demo.t, demo.X_WT), thresholds, gha_map=gha_map, robot=robot
                )
                if other_report.reproducible and verifier.check(other_joints.t, other_joints.q, demo.X_WT).ok:
                    other = method
                    break
            seconds["oracle"] += time.perf_counter() - start
        outcomes.append(
            DemonstrationOutcome(
                index=demo.index,
                family=demo.family,
                tilt_deg=demo.tilt_deg,
                nearest_mapped_deg=demo.nearest_mapped_deg,
                length_m=demo.length_m,
                flagged=flagged,
                first_flag=first,
                warning_lead_s=lead,
                gha_report_ok=report_ok,
                gha_verified_ok=drake_ok,
                gha_reasons=reasons,
                other_method=other,
            )
        )
        if progress is not None and (demo.index + 1) % max(1, count // 10) == 0:
            progress(f"  {demo.index + 1}/{count} demonstrations ({time.perf_counter() - started:.0f} s)")
    blind = blind_directions(gha_map, judge_systems, num_directions, seed)
    seconds["total"] = time.perf_counter() - started
    return dict(
        scene=str(getattr(scenario, "path", "")),
        scenario_hash=scenario.content_hash,
        outcomes=outcomes,
        metrics={name: metrics(outcomes, name) for name in judge_systems},
        blind_directions=blind,
        seconds=seconds,
    )


def blind_directions(gha_map, judge_systems, count: int, seed: int = 0) -> dict:
    """{judge: fraction of tool axes in the orientation range for which it has no answer}.

    Each axis is put at a random grid position of the task space (the guidance must answer anywhere in
    it), with the roll of the task space's convention.
    """
    rotations = orientations_in_range(gha_map.scenario.task_space, count, seed)
    rng = np.random.default_rng((int(seed), 104729))
    positions = gha_map.positions[rng.integers(len(gha_map.positions), size=count)]
    result = {}
    for name, judge in judge_systems.items():
        blind = 0
        for R, position in zip(rotations, positions):
            X = np.eye(4)
            X[:3, :3] = R
            X[:3, 3] = position
            blind += bool(judge.blind(X))
        result[name] = blind / max(count, 1)
    return result


# ---- reports ------------------------------------------------------------------------------------------


def _seconds(value) -> str:
    return "  n/a" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:5.2f}s"


def _percent(value) -> str:
    return "  n/a" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{100 * value:5.1f}%"


def scene_table(results, judge: str) -> str:
    """A text table: per scene the confusion matrix and the four rates of one judge, with the goals."""
    header = (
        f"{'scene':<28} {'demos':>5} {'green':>5} {'flag':>5} | {'G:ok':>5} {'G:oth':>5} {'G:none':>6} | "
        f"{'F:ok':>5} {'F:oth':>5} {'F:none':>6} | {'false green':>11} {'recall':>7} {'false alarm':>11} {'blind':>7}"
        f" | {'ahead':>6} {'lead':>6}"
    )
    lines = [header, "-" * len(header)]
    for result in results:
        m = result["metrics"][judge]
        c = m["confusion"]
        name = result["scene"].split("/")[-1] or "default"
        lines.append(
            f"{name:<28} {m['demonstrations']:>5} {m['green']:>5} {m['flagged']:>5} | "
            f"{c['green']['reproduces']:>5} {c['green']['other_method_only']:>5} {c['green']['no_method']:>6} | "
            f"{c['flagged']['reproduces']:>5} {c['flagged']['other_method_only']:>5} {c['flagged']['no_method']:>6} | "
            f"{_percent(m['false_green']):>11} {_percent(m['recall']):>7} {_percent(m['false_alarms']):>11} "
            f"{_percent(result['blind_directions'][judge]):>7}"
            f" | {_percent(m.get('warned_ahead')):>6} {_seconds(m.get('median_warning_lead_s')):>6}"
        )
    lines.append(
        f"goals: false green <= {100 * GOALS['false_green']:.0f}%, recall >= {100 * GOALS['recall']:.0f}%, "
        f"false alarms <= {100 * GOALS['false_alarms']:.0f}%, blind directions {GOALS['blind_directions']:.0f}"
    )
    lines.append(
        "G = green, F = flagged; ok = reproduce() reproduces it (report and Drake), oth = only naive or the "
        "ladder-graph optimum does, none = no method does; ahead = of the demonstrations whose live preview "
        "failed, those the GUI flagged before it failed, lead = their median time between."
    )
    return "\n".join(lines)


def results_from_json(data: dict) -> list:
    """The per-scene results of a `to_json` document, with the metrics recomputed from its outcomes (so a
    report always uses this module's definitions)."""
    results = []
    for scene in data["scenes"]:
        outcomes = [DemonstrationOutcome(**outcome) for outcome in scene["outcomes"]]
        judges = list(scene["metrics"])
        results.append(dict(scene, outcomes=outcomes, metrics={judge: metrics(outcomes, judge) for judge in judges}))
    return results


def to_json(results, settings: dict) -> str:
    """The benchmark's results as JSON (per scene: metrics, blind directions, timings, every outcome)."""
    scenes = []
    for result in results:
        scenes.append(
            dict(
                scene=result["scene"],
                scenario_hash=result["scenario_hash"],
                metrics=result["metrics"],
                blind_directions=result["blind_directions"],
                seconds=result["seconds"],
                outcomes=[dataclasses.asdict(o) for o in result["outcomes"]],
            )
        )
    return json.dumps(dict(settings=settings, scenes=scenes), indent=1, allow_nan=True, default=str)


JUDGE_TITLES = {
    "gui": "the GUI's verdict (exact tool status + live reproduction preview)",
    "layers": "the tool's voxel alone, with the cone derived from the orientation set (what the filter shows now)",
    "voxels": "the tool's voxel alone with the 25-degree cone (the GUI before issue 12)",
}


def _scene_name(result) -> str:
    return str(result["scene"]).replace("\\", "/").split("/")[-1] or "default"


def results_markdown(results, settings: dict) -> str:
    """The README's soundness tables: per judge and scene the confusion matrix and the four rates."""
    lines = [
        f"{settings['demos']} random demonstrations per scene (seed {settings['seed']}), "
        f"{settings['directions']} tool axes for the blind directions; "
        "`python benchmarks/bench_soundness.py` prints the same numbers.",
        "",
    ]
    for judge in settings["judges"]:
        lines += [
            f"Judged by {JUDGE_TITLES.get(judge, judge)}:",
            "",
            "| scene | green: reproduces / other method only / none | flagged: reproduces / other only / none "
            "| false green | recall | false alarms | blind directions | flagged before the preview failed "
            "(their median lead) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for result in results:
            m = result["metrics"][judge]
            g, f = m["confusion"]["green"], m["confusion"]["flagged"]
            lines.append(
                f"| {_scene_name(result)} | {g['reproduces']} / {g['other_method_only']} / {g['no_method']} "
                f"| {f['reproduces']} / {f['other_method_only']} / {f['no_method']} "
                f"| {_percent(m['false_green']).strip()} | {_percent(m['recall']).strip()} "
                f"| {_percent(m['false_alarms']).strip()} | {_percent(result['blind_directions'][judge]).strip()} "
                f"| {_lead_cell(m)} |"
            )
        lines.append("")
    lines.append(
        f"Goals: false green <= {100 * GOALS['false_green']:.0f} %, recall >= {100 * GOALS['recall']:.0f} %, "
        f"false alarms <= {100 * GOALS['false_alarms']:.0f} %, no blind direction, on every scene."
    )
    return "\n".join(lines)


def _lead_cell(m) -> str:
    ahead = m.get("warned_ahead")
    if ahead is None or (isinstance(ahead, float) and math.isnan(ahead)):
        return "-"
    return f"{_percent(ahead).strip()} ({_seconds(m.get('median_warning_lead_s')).strip()})"


def plot_soundness(results, settings: dict, path):
    """Bar charts of the four rates per scene, one colour per judge; returns the path written."""
    # matplotlib loads only when the figure is drawn (start-up time; the backend must be chosen first).
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from glfd_drake.atomic_files import save_figure_atomically

    rates = (
        ("false_green", "false green", GOALS["false_green"]),
        ("recall", "recall", GOALS["recall"]),
        ("false_alarms", "false alarms", GOALS["false_alarms"]),
        ("blind_directions", "blind directions", GOALS["blind_directions"]),
    )
    judges = list(settings["judges"])
    colours = {"gui": "#2e86c1", "layers": "#e67e22", "voxels": "#c0392b"}
    figure, axes = plt.subplots(1, len(rates), figsize=(12, 3.4), sharey=False)
    names = [_scene_name(r).replace(".yaml", "") for r in results]
    width = 0.8 / max(len(judges), 1)
    for axis, (key, title, goal) in zip(axes, rates):
        for j, judge in enumerate(judges):
            values = [
                100 * (r["blind_directions"][judge] if key == "blind_directions" else r["metrics"][judge][key])
                for r in results
            ]
            axis.bar(
                np.arange(len(results)) + (j - 0.5 * (len(judges) - 1)) * width,
                values,
                width,
                color=colours.get(judge, None),
                label=judge,
            )
        axis.axhline(100 * goal, color="k", linestyle="--", linewidth=1)
        axis.set_title(f"{title} (goal {'>=' if key == 'recall' else '<='} {100 * goal:.0f} %)", fontsize=10)
        axis.set_xticks(np.arange(len(results)), names, rotation=20, fontsize=7, ha="right")
        axis.set_ylabel("%")
    axes[0].legend(fontsize=8)
    figure.suptitle(
        f"Guidance soundness: {settings['demos']} random demonstrations per scene (gui: the GUI's verdict; "
        "layers / voxels: the tool's voxel alone, derived / 25-degree cone)",
        fontsize=10,
    )
    figure.tight_layout()
    written = save_figure_atomically(figure, path, dpi=110)
    plt.close(figure)
    return written
