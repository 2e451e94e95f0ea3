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


_SUBCOMMANDS = [
    (_add_demo_parser, _run_demo),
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
