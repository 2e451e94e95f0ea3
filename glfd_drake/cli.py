"""The `glfd` command line: each subcommand parses its arguments and calls library functions.

Each subcommand is a pair `_add_<name>_parser(subparsers)` / `_run_<name>(args) -> int`, registered in
`_SUBCOMMANDS`. Exit codes: 0 success, 2 bad input (a `GlfdInputError` or argparse error), 3 a
well-formed request whose answer is "no" (e.g. a motion that is not reproducible).
"""

from __future__ import annotations

import argparse
import sys

from glfd_drake.errors import GlfdInputError


def _add_demo_parser(subparsers):
    parser = subparsers.add_parser(
        "demo", help="run the main job on the embedded default scene")
    parser.add_argument("--scenario", default=None,
                        help="scenario YAML (default: the embedded workbench_wall scene)")
    return parser


def _run_demo(args) -> int:
    from glfd_drake.experiments.main_job import run_main_job
    return run_main_job(scenario_path=args.scenario)


def _add_map_parser(subparsers):
    parser = subparsers.add_parser(
        "map", help="build the epsilon-GHA map (R*) of a scenario and save it as .npz")
    parser.add_argument("scenario", help="scenario YAML (e.g. models/scenes/workbench_wall.yaml)")
    parser.add_argument("-o", "--output", required=True, help="map file to write (.npz)")
    parser.add_argument("--seed", type=int, default=None, help="root-draw seed (default: the scenario's map.seed)")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    return parser


def _run_map(args) -> int:
    from glfd_drake.gha.region import GhaMap
    gha_map = GhaMap.build(args.scenario, progress=not args.quiet, seed=args.seed)
    path = gha_map.save(args.output)
    print(gha_map.summary())
    print(f"wrote {path}")
    return 0


def _add_inspect_parser(subparsers):
    parser = subparsers.add_parser("inspect", help="print the summary of a saved map")
    parser.add_argument("map", help="map file (.npz) written by `glfd map`")
    return parser


def _run_inspect(args) -> int:
    from pathlib import Path

    from glfd_drake.gha.region import GhaMap, StaleMapError
    if not Path(args.map).exists():
        raise GlfdInputError(f"{args.map}: no such map file")
    try:
        gha_map = GhaMap.load(args.map)
        note = None
    except StaleMapError as error:
        # Still show what the file holds, but say plainly that it no longer fits its scenario.
        gha_map = GhaMap.load(args.map, check_scenario=False)
        note = f"warning: {error}"
    print(gha_map.summary())
    if note:
        print(note)
    return 0


def _add_guide_parser(subparsers):
    parser = subparsers.add_parser(
        "guide", help="guided demonstration: live guidance voxels in Meshcat for a pose source",
        description="Shows, in a Meshcat page (URL printed, localhost only), the red voxels of the poses "
                    "outside R* for the current tool orientation, the tool arrow and the status, while a "
                    "demonstration source plays. Runs until the source ends or Ctrl-C.")
    parser.add_argument("map", help="map file (.npz) written by `glfd map`")
    parser.add_argument("--source", required=True,
                        help="replay:FILE (demonstration CSV/NPZ), sawyer:FILE (Sawyer joint CSV t,q0..q6), "
                             "teleop (Meshcat sliders/keys/gamepad) or udp:PORT (tracker datagrams)")
    parser.add_argument("--scenario", default=None,
                        help="scenario YAML (default: the one recorded in the map)")
    parser.add_argument("--record", metavar="OUT.csv", default=None,
                        help="save what the source produced as a demonstration CSV")
    parser.add_argument("--object", action="append", default=[], metavar="SPEC",
                        help="place an object and update R*: box:LX,LY,LZ@X,Y,Z,YAW, cylinder:R,L@X,Y,Z,YAW "
                             "or sphere:R@X,Y,Z (m, yaw in degrees; boxes/cylinders stand on X,Y,Z); "
                             "repeatable")
    parser.add_argument("--html", metavar="OUT.html", default=None,
                        help="write a self-contained replay page (opens with no server)")
    parser.add_argument("--realtime", type=float, default=1.0, metavar="R",
                        help="target realtime rate (default 1; replay/sawyer only: 0 = as fast as possible)")
    parser.add_argument("--duration", type=float, default=None,
                        help="stop after this many seconds of simulated time (default: the source's end, "
                             "or Ctrl-C for teleop/udp)")
    return parser


def _run_guide(args) -> int:
    from glfd_drake.experiments.guide import run_guide
    return run_guide(map_path=args.map, source_spec=args.source, scenario_path=args.scenario,
                     record_path=args.record, object_specs=args.object, html_path=args.html,
                     realtime_rate=args.realtime, duration=args.duration)


_SUBCOMMANDS = [
    (_add_demo_parser, _run_demo),
    (_add_map_parser, _run_map),
    (_add_inspect_parser, _run_inspect),
    (_add_guide_parser, _run_guide),
]


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="glfd", description="Guided learning from demonstration for a UR5 on Drake.")
    subparsers = parser.add_subparsers(dest="command", required=True)
    for add_parser, run in _SUBCOMMANDS:
        add_parser(subparsers).set_defaults(_run=run)
    return parser


def main(argv=None) -> int:
    args = make_parser().parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except GlfdInputError as error:
        print(f"glfd {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
