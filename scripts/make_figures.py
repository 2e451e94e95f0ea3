#!/usr/bin/env python3
"""Regenerates every figure in the README (docs/figures/): the GUI screenshot, the validation figures, the
voxel classes and the user-study plots and table.

    python scripts/make_figures.py [--out docs/figures] [--participants 9] [--seed 0] [--no-screenshot]

The map comes from the user cache (built on first use, 20-35 s on two cores); with it cached the run takes
about 40 s (validation, voxel classes, the Chromium screenshot and the 9-participant study).
"""

import argparse
import sys

from glfd_drake.experiments.readme_figures import make_readme_figures


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/figures", help="output directory (default docs/figures)")
    parser.add_argument("--cache-dir", default=None, help="map cache directory (default: the user cache)")
    parser.add_argument("--participants", type=int, default=9, help="synthetic study participants (default 9)")
    parser.add_argument("--seed", type=int, default=0, help="study seed (default 0)")
    parser.add_argument("--no-screenshot", action="store_true", help="skip the Chromium GUI screenshot")
    args = parser.parse_args(argv)
    make_readme_figures(
        args.out,
        cache_dir=args.cache_dir,
        participants=args.participants,
        seed=args.seed,
        screenshot=not args.no_screenshot,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
