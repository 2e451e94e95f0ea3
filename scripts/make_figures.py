#!/usr/bin/env python3
"""Regenerates every figure in the README (docs/figures/) and the README's generated result blocks: the GUI
screenshot, the validation figures, the voxel classes, the user study over seeds 0-4 and the soundness benchmark.

    python scripts/make_figures.py [--out docs/figures] [--participants 9] [--seeds 0,1,2,3,4] [--no-screenshot]
        [--soundness-json benchmarks/out/soundness.json | --no-soundness] [--no-study] [--no-readme]

The maps come from the user cache (built on first use, 20-35 s each on two cores). The study takes about
1 min per seed and the soundness benchmark about 10 min (3 scenes x 200 demonstrations) on this 2-core
machine; `--soundness-json` reuses what `python benchmarks/bench_soundness.py --json FILE` wrote (checked to
be for the same scenes and demonstration count). README.md's blocks between ``<!-- generated:NAME begin -->``
and ``<!-- generated:NAME end -->`` are rewritten (never typed in).
"""

import argparse
import sys
from pathlib import Path

from glfd_drake.experiments.readme_figures import make_readme_figures

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_soundness import default_scenes  # noqa: E402  (the benchmark's scene list, one definition)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/figures", help="output directory (default docs/figures)")
    parser.add_argument("--cache-dir", default=None, help="map cache directory (default: the user cache)")
    parser.add_argument("--participants", type=int, default=9, help="synthetic study participants (default 9)")
    parser.add_argument("--seeds", default="0,1,2,3,4", help="study seeds (default 0-4; the first is plotted)")
    parser.add_argument("--no-screenshot", action="store_true", help="skip the Chromium GUI screenshot")
    parser.add_argument("--soundness-json", default=None, help="reuse bench_soundness.py --json results")
    parser.add_argument("--soundness-demos", type=int, default=200, help="demonstrations per scene (200)")
    parser.add_argument("--no-soundness", action="store_true", help="skip the soundness benchmark")
    parser.add_argument("--no-study", action="store_true", help="skip the user study (and its README block)")
    parser.add_argument("--no-readme", action="store_true", help="do not rewrite README.md's generated blocks")
    args = parser.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    make_readme_figures(
        args.out,
        cache_dir=args.cache_dir,
        participants=args.participants,
        seed=seeds[0],
        study_seeds=[] if args.no_study else seeds,
        screenshot=not args.no_screenshot,
        soundness_scenes=None if args.no_soundness else default_scenes(),
        soundness_demos=args.soundness_demos,
        soundness_json=args.soundness_json,
        readme=None if args.no_readme else ROOT / "README.md",
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
