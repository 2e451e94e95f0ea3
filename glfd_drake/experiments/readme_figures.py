"""Every figure of the README, regenerated from scratch (`scripts/make_figures.py` calls this).

- `gui.png`: a screenshot of the live Meshcat guidance page, taken with headless Chromium, at the moment of
  validation (a) where the Sawyer's tool enters the red voxel behind the wall, with the ghost UR5 showing the
  configuration the reproduction needs there;
- `validation_paths.png`, `validation_joints.png`: the validation figures (`validation_figures`);
- `voxel_classes.png`: the paper's analysis of the poses outside R* (`voxel_classes`);
- `study_*.png` and `study_table.txt`: the simulated user study (`user_study.run_user_study`) of the first seed;
- `soundness.png`: the soundness benchmark (`soundness`: false green, recall, false alarms, blind directions per
  scene);

and the README's generated blocks (`readme_results`): ``soundness`` (the benchmark's tables) and ``study`` (the
study over several seeds: mean, range and every seed's table).
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from glfd_drake.errors import GlfdInputError

#: Chromium flags for a headless screenshot with software WebGL (no GPU, no sandbox, no network chatter).
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
    "--hide-scrollbars",
)
#: Camera of the GUI screenshot: from the +y side of the workbench, level with the wall's top, so the wall is
#: seen edge-on with the voxels in front of and behind it and both robots in view.
SCREENSHOT_CAMERA = (np.array([0.35, 1.15, 0.55]), np.array([0.50, 0.0, 0.15]))


def chromium_executable() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    raise GlfdInputError("the GUI screenshot needs Chromium (chromium, chromium-browser or google-chrome on PATH)")


def screenshot_url(url: str, path, size=(1280, 800), wait_ms: int = 10_000) -> Path:
    """Loads `url` in headless Chromium and writes a PNG screenshot after `wait_ms` of page time."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as profile:
        command = [
            chromium_executable(),
            *CHROMIUM_FLAGS,
            f"--user-data-dir={profile}",
            f"--window-size={size[0]},{size[1]}",
            f"--virtual-time-budget={wait_ms}",
            f"--screenshot={path}",
            url,
        ]
        completed = subprocess.run(command, capture_output=True, text=True, timeout=180)
    if completed.returncode != 0 or not path.is_file():
        raise RuntimeError(f"chromium screenshot failed ({completed.returncode}): {completed.stderr[-500:]}")
    return path


def guidance_screenshot(
    scenario, gha_map, case, path, sample_index: int | None = None, camera=SCREENSHOT_CAMERA, size=(1280, 800)
) -> Path:
    """The live guidance page at one sample of a validation case, captured with Chromium.

    Args:
        scenario: the map's `Scenario`.
        gha_map: the `GhaMap`.
        case: a `validation.ValidationCase`.
        path: the PNG to write.
        sample_index: the moment to show (default: the case's jump, else its first red sample, else the end).
        camera: (camera position, target) in the world (m).
        size: window size in pixels.

    Returns:
        The path written.
    """
    from pydrake.geometry import Meshcat, MeshcatParams
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from glfd_drake.diagrams import build_guidance_diagram
    from glfd_drake.systems.pose_sources import DemoPoseSource

    if sample_index is None:
        jump = case.jump()
        sample_index = (
            jump[0]
            if jump is not None
            else case.guidance.first_red_index
            if case.guidance.first_red_index is not None
            else len(case.sawyer.t) - 1
        )
    meshcat = Meshcat(MeshcatParams(host="localhost", show_stats_plot=False))
    source = DemoPoseSource.sawyer((case.sawyer.t, case.sawyer.q), X_W_SawyerBase=case.sawyer.X_W_SawyerBase)
    guidance = build_guidance_diagram(scenario, gha_map, source, meshcat, ghost=True)
    builder = DiagramBuilder()
    builder.AddSystem(guidance)
    ghost_q = builder.AddSystem(ConstantVectorSource(np.asarray(case.joints.q[sample_index], dtype=float)))
    builder.Connect(ghost_q.get_output_port(), guidance.GetInputPort("ghost_q"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.Initialize()
    simulator.AdvanceTo(float(case.sawyer.t[sample_index]))
    diagram.ForcedPublish(simulator.get_context())
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetCameraPose(np.asarray(camera[0], dtype=float), np.asarray(camera[1], dtype=float))
    return screenshot_url(meshcat.web_url(), path, size=size)


def make_readme_figures(
    out_dir="docs/figures",
    cache_dir=None,
    participants: int = 9,
    seed: int = 0,
    screenshot: bool = True,
    progress: bool = True,
    out=None,
    study_seeds=None,
    soundness_scenes=None,
    soundness_demos: int = 200,
    soundness_json=None,
    readme=None,
) -> dict:
    """Regenerates every README figure into `out_dir`, and the README's generated blocks.

    Args:
        out_dir: where the PNGs (and the study table) go.
        cache_dir: the map cache (default the user cache).
        participants, seed: the user study run whose plots are shown (the first of `study_seeds`).
        screenshot: take the GUI screenshot (needs Chromium).
        progress: progress bars.
        out: text stream for progress lines (default stdout).
        study_seeds: the seeds of the study table in the README (default just `seed`; empty: no study).
        soundness_scenes: scene YAMLs of the soundness benchmark (None: skip it).
        soundness_demos: demonstrations per scene.
        soundness_json: reuse the results `bench_soundness.py --json` wrote instead of running it (it must
            be for the same scenes, by hash, and demonstration count).
        readme: the README to rewrite the generated blocks of (None: leave it).

    Returns:
        {name: path} of the files written.
    """
    import sys

    from glfd_drake.experiments import soundness
    from glfd_drake.experiments.map_cache import cached_map
    from glfd_drake.experiments.readme_results import update_readme
    from glfd_drake.experiments.user_study import run_user_study
    from glfd_drake.experiments.user_study.report import seeds_markdown
    from glfd_drake.experiments.validation import run_validation
    from glfd_drake.experiments.voxel_classes import plot_voxel_classes
    from glfd_drake.scenario import load_scenario

    out = sys.stdout if out is None else out
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {}
    blocks = {}
    gha_map = cached_map(load_scenario(None), cache_dir, progress=progress).gha_map
    with tempfile.TemporaryDirectory() as scratch:
        result = run_validation(gha_map, scratch, html=False, progress=progress)
        for key in ("figure_paths", "figure_joints"):
            target = out_dir / Path(result.files[key]).name
            shutil.copyfile(result.files[key], target)
            files[key] = target
    print(result.describe(), file=out)
    files["voxel_classes"] = plot_voxel_classes(gha_map, out_dir / "voxel_classes.png", wall=result.wall)
    if screenshot:
        files["gui"] = guidance_screenshot(gha_map.scenario, gha_map, result.cases["a"], out_dir / "gui.png")
    seeds = [seed] if study_seeds is None else list(study_seeds)
    studies = []
    for study_seed in seeds:
        with tempfile.TemporaryDirectory() as scratch:
            study = run_user_study(
                gha_map, participants=participants, seed=study_seed, out_dir=scratch, progress=progress
            )
            if study_seed == seeds[0]:
                for key, path in study.files.items():
                    if str(path).endswith(".png"):
                        target = out_dir / Path(path).name
                        shutil.copyfile(path, target)
                        files[f"study_{key}"] = target
        studies.append(study)
        print(f"study seed {study_seed}:\n{study.summary_table()}", file=out, flush=True)
    if studies:
        from glfd_drake.atomic_files import write_text_atomically

        files["study_table"] = write_text_atomically(
            out_dir / "study_table.txt",
            f"# glfd study --participants {participants} --seed {seeds[0]}\n{studies[0].summary_table()}\n",
        )
        blocks["study"] = seeds_markdown(studies)
    if soundness_scenes:
        results, settings = _soundness_results(soundness_scenes, soundness_demos, cache_dir, soundness_json, out)
        files["soundness"] = soundness.plot_soundness(results, settings, out_dir / "soundness.png")
        blocks["soundness"] = soundness.results_markdown(results, settings)
        for judge in settings["judges"]:
            print(soundness.scene_table(results, judge), file=out)
    if readme is not None:
        files["readme"] = update_readme(readme, blocks)
    for key, path in files.items():
        print(f"  {key:<22} {path}", file=out)
    return files


def _soundness_results(scenes, demos, cache_dir, json_path, out):
    """(results, settings) of the soundness benchmark: run now, or read from `json_path` after checking
    that it is for the same scenes (content hashes) and demonstration count."""
    import json

    from glfd_drake.experiments import soundness
    from glfd_drake.experiments.map_cache import cached_map
    from glfd_drake.scenario import load_scenario

    scenarios = [load_scenario(path) for path in scenes]
    if json_path is not None:
        data = json.loads(Path(json_path).read_text())
        hashes = [scene["scenario_hash"] for scene in data["scenes"]]
        if hashes != [s.content_hash for s in scenarios] or data["settings"]["demos"] != demos:
            raise GlfdInputError(
                f"{json_path}: its scenes or demonstration count are not those asked for (run bench_soundness "
                "again, or drop --soundness-json)"
            )
        return soundness.results_from_json(data), data["settings"]
    results = []
    for scenario in scenarios:
        gha_map = cached_map(scenario, cache_dir, progress=False).gha_map
        print(f"soundness: {scenario.path}", file=out, flush=True)
        results.append(soundness.evaluate_scene(gha_map, demos, judges=soundness.JUDGES))
    settings = dict(demos=demos, seed=0, judges=list(soundness.JUDGES), directions=2000)
    return results, settings
