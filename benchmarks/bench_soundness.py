"""Soundness of the guidance: does green mean the UR5 reproduces the motion? (issue 12, item 1)

Seeded random demonstrations (`glfd_drake.experiments.random_demonstrations`: seam-like strokes of
10-30 cm, 4 s from rest to rest at a person's speeds, the tool held on or between the map's orientations,
anywhere within the orientation range + 5 degrees), on the default scene and on the benchmark's other
scenes (benchmarks/scenes/*.yaml, and models/scenes/turned_wall_clamp.yaml / lowered_notched_table.yaml when
they exist), 200 per scene. Each is judged by the guidance exactly as the GUI judges it, reproduced with
`reproduce`, verified independently with Drake (FK of the `tcp`, a fresh collision checker with the weld
tool at 0.005 rad, the UR5's speed limits), and, when it fails, tried with the naive method and the
ladder-graph optimum (the feasibility oracle). Printed per scene and judge: the confusion matrix, false
green, recall, false alarms and blind directions (`glfd_drake.experiments.soundness` defines them), and the
machine's load.

Usage:

    python benchmarks/bench_soundness.py [--demos 200] [--seed 0] [--judges gui,layers,voxels] [--json OUT.json]
        [--scene SCENE.yaml ...] [--quick]

Maps are built once per scene into benchmarks/out/maps/ (keyed by the scenario's hash). `--quick` runs 6
demonstrations and 200 directions per scene (a smoke test; `tests/test_bench_soundness.py` runs it).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from glfd_drake.experiments import soundness
from glfd_drake.experiments.map_cache import cached_map
from glfd_drake.scenario import default_scenario_path, load_scenario

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
#: Scenes another engineer adds to models/scenes/; used as soon as they exist.
SHARED_SCENES = ("turned_wall_clamp.yaml", "lowered_notched_table.yaml")


def default_scenes() -> list[Path]:
    """The default scene, then models/scenes' benchmark scenes that exist, then benchmarks/scenes/*.yaml."""
    scenes = [default_scenario_path()]
    shared = [ROOT / "models" / "scenes" / name for name in SHARED_SCENES]
    scenes += [path for path in shared if path.exists()]
    scenes += sorted((HERE / "scenes").glob("*.yaml"))
    return scenes


def load_average() -> str:
    try:
        return "load average {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())
    except OSError:
        return "load average unknown"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=int, default=None, help="demonstrations per scene (default 200)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--judges", default="gui,layers,voxels", help="comma-separated: gui, layers, voxels")
    parser.add_argument("--directions", type=int, default=None, help="tool axes for blind directions (2000)")
    parser.add_argument("--scene", action="append", default=None, help="scene YAML (repeatable)")
    parser.add_argument("--cache-dir", default=str(HERE / "out" / "maps"), help="map cache directory")
    parser.add_argument("--json", default=None, help="write the results (with every outcome) here")
    parser.add_argument("--quick", action="store_true", help="6 demonstrations, 200 directions (smoke test)")
    args = parser.parse_args(argv)
    demos = args.demos if args.demos is not None else (6 if args.quick else 200)
    directions = args.directions if args.directions is not None else (200 if args.quick else 2000)
    judges = tuple(j.strip() for j in args.judges.split(",") if j.strip())
    scenes = [Path(s) for s in args.scene] if args.scene else default_scenes()
    print(f"bench_soundness: {demos} demonstrations per scene, seed {args.seed}, judges {judges}; {load_average()}")
    results = []
    started = time.perf_counter()
    for path in scenes:
        scenario = load_scenario(path)
        cached = cached_map(scenario, args.cache_dir, progress=False)
        gha_map = cached.gha_map
        print(
            f"\n{path}: map {'built' if cached.built else 'loaded'} in {cached.seconds:.1f} s "
            f"({gha_map.num_poses} poses, R* {int(gha_map.region.sum())}); {load_average()}",
            flush=True,
        )
        result = soundness.evaluate_scene(
            gha_map, demos, seed=args.seed, judges=judges, num_directions=directions, progress=print
        )
        seconds = result["seconds"]
        print(
            f"  {seconds['total']:.0f} s: judges {seconds['judge']:.1f}, reproduce {seconds['reproduce']:.1f}, "
            f"Drake verification {seconds['verify']:.1f}, other methods {seconds['oracle']:.1f} s; {load_average()}",
            flush=True,
        )
        results.append(result)
    for judge in judges:
        title = soundness.JUDGE_TITLES.get(judge, judge)
        print(f"\n== judge: {judge} -- {title}")
        print(soundness.scene_table(results, judge))
    print(f"\ntotal {time.perf_counter() - started:.0f} s; {load_average()}")
    if args.json:
        from glfd_drake.atomic_files import write_text_atomically

        settings = dict(demos=demos, seed=args.seed, judges=list(judges), directions=directions)
        write_text_atomically(args.json, soundness.to_json(results, settings) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
