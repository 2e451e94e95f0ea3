"""The `glfd` command line: each subcommand parses its arguments and calls library functions.

Each subcommand is a pair `_add_<name>_parser(subparsers)` / `_run_<name>(args) -> int`, registered in
`_SUBCOMMANDS`. Each parser also declares its numeric ranges, input files and output paths
(`cli_checks.declare_checks`); `main` checks them all before the subcommand starts working. Exit codes: 0
success, 2 bad input (a `GlfdInputError`, an argparse error, an unusable input or output file), 3 a
well-formed request whose answer is "no" (e.g. a motion that is not reproducible), 128 + the signal number
when interrupted (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP) after saving what can be saved.
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from glfd_drake.cli_checks import at_least, check_arguments, declare_checks, non_negative, positive
from glfd_drake.errors import GlfdInputError
from glfd_drake.interrupts import signal_number_of, signals_raise_interrupted

# Upper bounds of the count options: far above any real use, far below what would exhaust the memory or run
# for days (the sizes that follow from periods and rates are checked where they are computed, size_limits.py).
MAX_KERNELS = 2000  # DMP kernels per channel (the fit solves a K x K system)
MAX_NEAREST_POSES = 1000  # -k: R* poses every sample's IK solutions are compared with
MAX_STUDY_PARTICIPANTS = 10_000  # 2-3 s each
MAX_STUDY_ATTEMPTS = 100
MAX_SUGGESTIONS = 1000


def _add_package_path_option(parser):
    """--package-path, for every subcommand that loads a scene."""
    parser.add_argument(
        "--package-path",
        action="append",
        default=[],
        metavar="DIR",
        help="a package directory (holding package.xml) for the scene's package://NAME/... model URLs; repeatable",
    )


def _add_demo_parser(subparsers):
    parser = subparsers.add_parser(
        "demo",
        help="run the main job on the embedded default scene",
        description="Map (cached per scenario hash under the user cache dir) -> validation (a)/(b) around the "
        "wall -> CDMP fit and UR5 reproduction -> voxel-classes figure -> a short simulated user "
        "study; prints a summary table and the paths of the figures and replay pages. Exit code "
        "0, or 3 when the validation effect does not hold.",
    )
    parser.add_argument("--scenario", default=None, help="scenario YAML (default: the embedded workbench_wall scene)")
    parser.add_argument("--out", default=None, metavar="DIR", help="output directory (default ./glfd_demo_output)")
    parser.add_argument(
        "--cache-dir",
        default=None,
        metavar="DIR",
        help="map cache (default $GLFD_CACHE_DIR, $XDG_CACHE_HOME/glfd_drake or ~/.cache/glfd_drake)",
    )
    parser.add_argument(
        "--participants",
        type=int,
        default=None,
        metavar="N",
        help="synthetic participants of the study run (default 9, as in the paper; about 2-3 s each; 0 skips it)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the study run (default 0)")
    parser.add_argument("--no-html", action="store_true", help="do not write the Meshcat replay pages")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    _add_package_path_option(parser)
    return declare_checks(
        parser,
        numbers={"--participants": at_least(0, MAX_STUDY_PARTICIPANTS), "--seed": non_negative()},
        inputs=["--scenario"],
        output_directories=["--out", "--cache-dir"],
    )


def _run_demo(args) -> int:
    from glfd_drake.experiments.main_job import DEFAULT_STUDY_PARTICIPANTS, run_main_job

    participants = DEFAULT_STUDY_PARTICIPANTS if args.participants is None else args.participants
    return run_main_job(
        scenario_path=args.scenario,
        out_dir=args.out,
        cache_dir=args.cache_dir,
        progress=not args.quiet,
        study_participants=participants,
        study_seed=args.seed,
        html=not args.no_html,
        package_paths=args.package_path,
    )


def _add_validate_parser(subparsers):
    parser = subparsers.add_parser(
        "validate",
        help="the validation experiment alone: around the wall, tool down vs pitched back",
        description="Sawyer demonstrations (Drake IK) around the wall with the tool down (a) and pitched back "
        "(b); guidance along each; reproduction on the UR5. Writes validation.json, figures and "
        "replay pages. Exit code 0 when (a) fails with a large configuration change and (b) "
        "reproduces, 3 when not.",
    )
    parser.add_argument("--out", default=None, metavar="DIR", help="output directory (default ./glfd_demo_output)")
    parser.add_argument("--scenario", default=None, help="scenario YAML (default: the embedded default scene)")
    parser.add_argument("--map", default=None, help="map .npz to use (default: the cached map of the scenario)")
    parser.add_argument("--cache-dir", default=None, metavar="DIR", help="map cache directory")
    parser.add_argument("--no-html", action="store_true", help="do not write the Meshcat replay pages")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    _add_package_path_option(parser)
    return declare_checks(parser, inputs=["--scenario", "--map"], output_directories=["--out", "--cache-dir"])


def _run_validate(args) -> int:
    from glfd_drake.experiments.main_job import run_validate

    return run_validate(
        scenario_path=args.scenario,
        map_path=args.map,
        out_dir=args.out,
        cache_dir=args.cache_dir,
        progress=not args.quiet,
        html=not args.no_html,
        package_paths=args.package_path,
    )


def _add_map_parser(subparsers):
    parser = subparsers.add_parser("map", help="build the epsilon-GHA map (R*) of a scenario and save it as .npz")
    parser.add_argument("scenario", help="scenario YAML (e.g. models/scenes/workbench_wall.yaml)")
    parser.add_argument("-o", "--output", required=True, help="map file to write (.npz)")
    parser.add_argument("--seed", type=int, default=None, help="root-draw seed (default: the scenario's map.seed)")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="run the IK + collision and edge-check chunks in N local worker processes",
    )
    where.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDR",
        help="run the chunks on a Dask cluster (scheduler address, e.g. tcp://HOST:8786)",
    )
    parser.add_argument(
        "--scheduler-timeout",
        type=float,
        default=30.0,
        metavar="S",
        help="with --scheduler: how long the scheduler may take to answer and the build waits for a worker "
        "when the cluster has none, before stopping with a message (default 30)",
    )
    parser.add_argument(
        "--resume",
        default=None,
        metavar="DIR",
        help="keep finished chunks in DIR; running the same command again after an "
        "interruption recomputes only the missing chunks",
    )
    parser.add_argument(
        "--chunk-poses",
        type=int,
        default=None,
        metavar="K",
        help="poses per IK + collision chunk (default 2048; part of the --resume key)",
    )
    parser.add_argument(
        "--chunk-edges",
        type=int,
        default=None,
        metavar="K",
        help="edges per edge-check chunk (default 4096; part of the --resume key)",
    )
    parser.add_argument(
        "--multires",
        action="store_true",
        help="multi-resolution map: a coarse map first, refined to the scene's grid only where it matters "
        "(the scene's map.multires, else the defaults; a scene naming map.multires is always built so)",
    )
    parser.add_argument(
        "--scratch",
        default=None,
        metavar="DIR",
        help="where the planner's chunks keep their files (candidate pairs, lifted graph blocks, runs): a "
        "directory every worker can read and write, e.g. on a shared file system for a multi-machine "
        "cluster (default: the system's temporary directory)",
    )
    _add_package_path_option(parser)
    return declare_checks(
        parser,
        numbers={
            "--seed": non_negative(),
            "--workers": at_least(1),
            "--chunk-poses": at_least(1),
            "--chunk-edges": at_least(1),
            "--scheduler-timeout": positive(),
        },
        inputs=["scenario"],
        outputs=[_map_output],
        output_directories=["--resume", "--scratch"],
    )


def _map_output(args):
    """The file `glfd map -o` writes (`.npz` appended to another suffix, as `write_map_file` does)."""
    from glfd_drake.gha.map_file import map_file_path

    # A directory is refused as itself (not silently turned into DIR.npz beside it).
    return [("-o", Path(args.output) if Path(args.output).is_dir() else map_file_path(args.output))]


def _run_map(args) -> int:
    try:
        gha_map = _build_map(args)
    except KeyboardInterrupt as interruption:  # whenever it comes: say what was kept
        interruption.add_note(_what_an_interrupted_build_kept(args.resume))
        raise
    path = gha_map.save(args.output)
    print(gha_map.summary())
    distributed = gha_map.metadata["statistics"].get("distributed")
    if distributed:
        print(
            f"chunks: {distributed['executor']}; computed {distributed['chunks_computed']}, "
            f"resumed {distributed['chunks_loaded']}"
        )
    print(f"wrote {path}")
    return 0


def _build_map(args):
    """The map `glfd map` asks for, built where its options say (in process, a pool, a Dask cluster)."""
    from glfd_drake.gha.region import GhaMap
    from glfd_drake.scenario import load_scenario

    executor = chunk_options = None
    if args.multires and (args.workers is not None or args.scheduler is not None or args.resume is not None):
        raise GlfdInputError("--multires builds serially: it takes no --workers, --scheduler or --resume")
    if args.chunk_poses is not None or args.chunk_edges is not None or args.scratch is not None:
        from glfd_drake.gha.map_chunks import ChunkOptions

        defaults = ChunkOptions()
        chunk_options = ChunkOptions(
            pose_chunk_size=args.chunk_poses if args.chunk_poses is not None else defaults.pose_chunk_size,
            edge_chunk_size=args.chunk_edges if args.chunk_edges is not None else defaults.edge_chunk_size,
            scratch_dir=args.scratch,
        )
    if args.workers is not None or args.scheduler is not None:
        from glfd_drake.gha.executors import as_map_executor

        executor = as_map_executor(workers=args.workers, scheduler=args.scheduler, dask_timeout=args.scheduler_timeout)
    elif chunk_options is not None and args.resume is None:
        raise GlfdInputError("--chunk-poses/--chunk-edges/--scratch need --workers, --scheduler or --resume")
    try:
        return GhaMap.build(
            load_scenario(args.scenario, package_paths=args.package_path),
            progress=not args.quiet,
            seed=args.seed,
            executor=executor,
            resume_dir=args.resume,
            chunk_options=chunk_options,
            multires=True if args.multires else None,
        )
    finally:
        if executor is not None:
            executor.close()


def _what_an_interrupted_build_kept(resume_dir) -> str:
    """Says where the finished chunks of an interrupted `glfd map` are, or that none were kept."""
    if resume_dir is None:
        return "no map was written and nothing was kept (with --resume DIR a build keeps its finished chunks)"
    chunks = sorted(Path(resume_dir).glob("*/*.npz"))
    return (
        f"no map was written; {len(chunks)} finished chunk file(s) are kept in {resume_dir}: "
        f"run the same command again to resume"
    )


def _add_inspect_parser(subparsers):
    parser = subparsers.add_parser("inspect", help="print the summary of a saved map")
    parser.add_argument("map", help="map file (.npz) written by `glfd map`")
    _add_package_path_option(parser)
    return declare_checks(parser, inputs=["map"])


def _run_inspect(args) -> int:
    from pathlib import Path

    from glfd_drake.gha.region import GhaMap, StaleMapError

    if not Path(args.map).exists():
        raise GlfdInputError(f"{args.map}: no such map file")
    try:
        gha_map = GhaMap.load(args.map, package_paths=args.package_path)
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
        "guide",
        help="guided demonstration: live guidance voxels in Meshcat for a pose source",
        description="Shows, in a Meshcat page (URL printed, localhost only), the red voxels of the poses "
        "outside R* for the current tool orientation, the tool arrow and the status, while a "
        "demonstration source plays. Runs until the source ends or Ctrl-C.",
    )
    parser.add_argument("map", help="map file (.npz) written by `glfd map`")
    parser.add_argument(
        "--source",
        required=True,
        help="replay:FILE (demonstration CSV/NPZ), sawyer:FILE (Sawyer joint CSV t,q0..q6), "
        "teleop (Meshcat sliders/keys/gamepad) or udp:PORT (tracker datagrams)",
    )
    parser.add_argument("--scenario", default=None, help="scenario YAML (default: the one recorded in the map)")
    parser.add_argument(
        "--record", metavar="OUT.csv", default=None, help="save what the source produced as a demonstration CSV"
    )
    parser.add_argument(
        "--object",
        action="append",
        default=[],
        metavar="SPEC",
        help="place an object and update R*: box:LX,LY,LZ@X,Y,Z,YAW, cylinder:R,L@X,Y,Z,YAW "
        "or sphere:R@X,Y,Z (m, yaw in degrees; boxes/cylinders stand on X,Y,Z); "
        "repeatable",
    )
    parser.add_argument(
        "--object-source",
        metavar="udp:PORT",
        default=None,
        help="move the --object objects live from UDP datagrams 'ID;t,x,y,z,qw,qx,qy,qz' (the tool tracker's "
        "format prefixed by the object's id: box_0, cylinder_1, ... in --object order); R* and the voxels follow",
    )
    parser.add_argument(
        "--html", metavar="OUT.html", default=None, help="write a self-contained replay page (opens with no server)"
    )
    parser.add_argument(
        "--realtime",
        type=float,
        default=1.0,
        metavar="R",
        help="target realtime rate (default 1; replay/sawyer only: 0 = as fast as possible)",
    )
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        help="stop after this many seconds of simulated time (default: the source's end, or Ctrl-C for teleop/udp)",
    )
    parser.add_argument(
        "--ghost", action="store_true", help="show a semi-transparent UR5 following the demonstrated pose live (GHA IK)"
    )
    parser.add_argument(
        "--reproduce",
        action="store_true",
        help="when the demonstration ends (the source ends, or the page's Learn button), learn a CDMP from it and "
        "show the ghost UR5 reproducing it, retimed to the robot's limits; exit code 3 when it is not reproducible",
    )
    _add_package_path_option(parser)
    return declare_checks(
        parser,
        numbers={"--realtime": non_negative(), "--duration": positive()},
        inputs=["map", "--scenario", _source_file],
        outputs=["--record", "--html"],
    )


def _source_file(args):
    """The file inside ``--source replay:FILE`` / ``sawyer:FILE`` (an input like any other)."""
    kind, _, argument = args.source.partition(":")
    return [("--source", Path(argument))] if kind.strip().lower() in ("replay", "sawyer") and argument else []


def _run_guide(args) -> int:
    from glfd_drake.experiments.guide import run_guide

    return run_guide(
        map_path=args.map,
        source_spec=args.source,
        scenario_path=args.scenario,
        record_path=args.record,
        object_specs=args.object,
        html_path=args.html,
        realtime_rate=args.realtime,
        duration=args.duration,
        ghost=args.ghost,
        package_paths=args.package_path,
        reproduce=args.reproduce,
        object_source_spec=args.object_source,
    )


def _parse_pose_argument(text: str, option: str):
    """Parses ``x,y,z,qw,qx,qy,qz`` (metres, unit quaternion) for --goal/--start."""
    from glfd_drake.cdmp import pose_to_position_quaternion
    from glfd_drake.size_limits import MAX_ABS_POSITION

    parts = [part.strip() for part in text.split(",")]
    try:
        values = [float(part) for part in parts]
    except ValueError:
        raise GlfdInputError(f"{option}: expected 7 numbers x,y,z,qw,qx,qy,qz, got {text!r}") from None
    if len(values) != 7:
        raise GlfdInputError(f"{option}: expected 7 numbers x,y,z,qw,qx,qy,qz, got {len(values)}")
    if not all(abs(value) <= MAX_ABS_POSITION for value in values[:3]):
        raise GlfdInputError(f"{option}: the position {values[:3]} must be finite and within {MAX_ABS_POSITION:g} m")
    try:
        p, q = pose_to_position_quaternion(values)
    except GlfdInputError as error:
        raise GlfdInputError(f"{option}: {error}") from None
    return [*p, *q]


def _add_learn_parser(subparsers):
    parser = subparsers.add_parser(
        "learn", help="fit a Cartesian DMP to a demonstration (CSV or NPZ) and save the model"
    )
    parser.add_argument("demo", help="demonstration .csv (t,x,y,z,qw,qx,qy,qz) or .npz (t, p, q)")
    parser.add_argument("-o", "--output", required=True, help="model .npz to write")
    parser.add_argument("--kernels", type=int, default=50, help="Gaussian kernels per channel (default 50)")
    parser.add_argument(
        "--resample",
        type=float,
        default=None,
        metavar="HZ",
        help="resample the demonstration to this uniform rate first",
    )
    parser.add_argument(
        "--smooth",
        type=float,
        default=None,
        metavar="HZ",
        help="zero-phase low-pass cutoff for noisy tracker data (applied after --resample)",
    )
    parser.add_argument("--phase", choices=["sigmoid", "exponential"], default="sigmoid")
    parser.add_argument("--weights", choices=["least_squares", "lwr"], default="least_squares")
    return declare_checks(
        parser,
        numbers={"--kernels": at_least(2, MAX_KERNELS), "--resample": positive(), "--smooth": positive()},
        inputs=["demo"],
        outputs=["--output"],
    )


def _run_learn(args) -> int:
    import numpy as np

    from glfd_drake.cdmp import CartesianDmp
    from glfd_drake.demo import Demonstration

    demo = Demonstration.load(args.demo)
    try:
        if args.resample is not None:
            demo = demo.resampled(rate_hz=args.resample)
    except GlfdInputError as error:
        raise GlfdInputError(f"--resample {args.resample:g}: {error}") from None
    try:
        if args.smooth is not None:
            demo = demo.smoothed(cutoff_hz=args.smooth)
    except GlfdInputError as error:
        raise GlfdInputError(f"--smooth {args.smooth:g}: {error}") from None
    model = CartesianDmp(args.kernels, phase=args.phase, weight_method=args.weights).fit(demo)
    model.save(args.output)
    steps = np.diff(demo.t)
    message = f"learnt {model.n_kernels} kernels from {demo.num_samples} samples over {model.tau:.3f} s"
    if np.ptp(steps) <= 1e-6 * steps.mean():  # uniform: report how well the model reproduces the demo
        reproduction = model.rollout(dt=float(steps.mean()))
        if len(reproduction.t) == demo.num_samples:
            position = np.linalg.norm(reproduction.p - demo.p, axis=1)
            dot = np.abs(np.einsum("ij,ij->i", reproduction.q, demo.q)).clip(max=1.0)
            message += (
                f"; reproduction RMSE {1e3 * np.sqrt(np.mean(position**2)):.3g} mm, "
                f"{np.degrees(np.sqrt(np.mean((2 * np.arccos(dot)) ** 2))):.3g} deg"
            )
    print(f"{message} -> {args.output}")
    return 0


def _add_rollout_parser(subparsers):
    parser = subparsers.add_parser(
        "rollout", help="generate a motion from a learnt DMP model and write it as a demonstration CSV"
    )
    parser.add_argument("model", help="model .npz written by `glfd learn`")
    parser.add_argument("-o", "--output", required=True, help="trajectory .csv (or .npz) to write")
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="duration of the motion (temporal scaling; default: demonstrated)",
    )
    parser.add_argument(
        "--goal",
        default=None,
        metavar="x,y,z,qw,qx,qy,qz",
        help="new goal pose of the tool in the world (default: demonstrated)",
    )
    parser.add_argument(
        "--start", default=None, metavar="x,y,z,qw,qx,qy,qz", help="new start pose (default: demonstrated)"
    )
    parser.add_argument("--dt", type=float, default=0.001, help="sample period, s (default 0.001)")
    parser.add_argument(
        "--settle",
        type=float,
        default=0.0,
        metavar="S",
        help="extra time after the motion while the DMP settles at the goal",
    )
    return declare_checks(
        parser,
        numbers={"--duration": positive(), "--dt": positive(), "--settle": non_negative()},
        inputs=["model"],
        outputs=["--output"],
    )


def _run_rollout(args) -> int:
    from glfd_drake.cdmp import CartesianDmp
    from glfd_drake.demo import Demonstration

    model = CartesianDmp.load(args.model)
    goal = None if args.goal is None else _parse_pose_argument(args.goal, "--goal")
    start = None if args.start is None else _parse_pose_argument(args.start, "--start")
    trajectory = model.rollout(dt=args.dt, duration=args.duration, start=start, goal=goal, settle_time=args.settle)
    result = Demonstration(trajectory.t, trajectory.p, trajectory.q)
    if str(args.output).lower().endswith(".npz"):
        result.to_npz(args.output)
    else:
        result.to_csv(args.output)
    print(f"wrote {result.num_samples} samples over {result.duration:.3f} s -> {args.output}")
    return 0


def _add_reproduce_parser(subparsers):
    parser = subparsers.add_parser(
        "reproduce",
        help="reproduce a demonstration (or its DMP rollout) on the UR5 and say whether it worked",
        description="Maps every tool pose to a UR5 configuration (gha: nearest the map's R* configurations; "
        "naive: nearest the previous configuration; optimal: ladder graph), then checks joint "
        "steps, speeds, tracking, collisions and R* membership. Exit code 0 when the motion is "
        "reproducible, 3 when it is not, 2 on bad input.",
    )
    parser.add_argument("map", help="map .npz written by `glfd map`")
    parser.add_argument("demo", help="demonstration .csv (t,x,y,z,qw,qx,qy,qz) or .npz (t, p, q)")
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--model", default=None, help="reproduce the rollout of this DMP model (.npz of `glfd learn`)")
    source.add_argument("--fit", action="store_true", help="fit a DMP to the demonstration and reproduce its rollout")
    parser.add_argument("--kernels", type=int, default=50, help="kernels per channel for --fit (default 50)")
    parser.add_argument("--dt", type=float, default=0.01, help="rollout sample period, s (default 0.01)")
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="rollout duration (temporal scaling; default: demonstrated)",
    )
    parser.add_argument("-o", "--output", default=None, help="joint trajectory .csv (t,q0,...,q5) to write")
    parser.add_argument("--report", default=None, help="reproduction report .json to write")
    parser.add_argument(
        "--method",
        choices=["gha", "naive", "optimal"],
        default="gha",
        help="gha (the map, default), naive (nearest previous IK) or optimal (ladder graph)",
    )
    parser.add_argument("-k", type=int, default=5, help="nearest R* poses compared with (gha, default 5)")
    parser.add_argument(
        "--scenario", default=None, help="scenario YAML of the map (default: the one recorded in the map)"
    )
    parser.add_argument("--meshcat", action="store_true", help="play the joint trajectory in Meshcat")
    _add_package_path_option(parser)
    _add_retiming_and_program_arguments(parser)
    return declare_checks(
        parser,
        numbers={
            "--kernels": at_least(2, MAX_KERNELS),
            "--dt": positive(),
            "--duration": positive(),
            "-k": at_least(1, MAX_NEAREST_POSES),
            "--tool-speed": positive(),
        },
        inputs=["map", "demo", "--model", "--scenario"],
        outputs=["--output", "--report", "--retimed", "--urscript", "--ros2"],
    )


def _add_retiming_and_program_arguments(parser):
    """`glfd reproduce`'s retiming (on by default) and robot-program outputs."""
    parser.add_argument(
        "--no-retime",
        action="store_true",
        help="keep the demonstrated timing: joint speeds above the limits are then velocity_limit failures",
    )
    parser.add_argument(
        "--tool-speed", type=float, default=None, metavar="M/S", help="also keep the TCP's speed below this (retiming)"
    )
    parser.add_argument(
        "--retimed",
        default=None,
        metavar="OUT.csv",
        help="write the retimed joint trajectory (t,q0..q5, every servo period) here",
    )
    parser.add_argument("--urscript", default=None, metavar="OUT.script", help="write a URScript program (servoj)")
    parser.add_argument("--ros2", default=None, metavar="OUT.yaml", help="write a ROS 2 JointTrajectory message")


def _retime_and_write_programs(args, robot, joints, report):
    """Retimes a reproduction (unless --no-retime) and writes --retimed/--urscript/--ros2.

    Returns:
        (the joint trajectory to play, the report: retimed unless --no-retime).
    """
    from glfd_drake.experiments.robot_program import limit_problems, retime_reproduction, write_robot_programs
    from glfd_drake.robot_programs import ServoSettings, servo_samples

    if args.no_retime and (args.retimed or args.tool_speed is not None):
        raise GlfdInputError("--retimed and --tool-speed need retiming (drop --no-retime)")
    period = robot.control_period
    programs = args.urscript is not None or args.ros2 is not None
    if args.no_retime:
        samples = servo_samples(joints, period) if programs else joints
    else:
        try:
            retiming, report = retime_reproduction(joints, report, robot, tool_speed=args.tool_speed)
        except GlfdInputError as error:  # the path has no timing within the limits: the verdict stands
            print(f"retiming failed: {error}")
            return joints, report
        print(retiming.describe())
        samples = joints = retiming.joints
        if args.retimed:
            samples.to_csv(args.retimed)
            print(f"retimed joint trajectory ({len(samples)} samples) -> {args.retimed}")
    if programs:
        problems = limit_problems(samples, robot.arm.params)
        if not report.reproducible or problems:
            print("robot programs not written: " + ("; ".join(problems) or "the motion is not reproducible"))
        else:
            settings = ServoSettings(period=period)
            for path in write_robot_programs(samples, settings, urscript_path=args.urscript, ros2_path=args.ros2):
                print(f"robot program -> {path}")
    return joints, report


def _run_reproduce(args) -> int:
    import sys
    from pathlib import Path

    from glfd_drake import reproduction
    from glfd_drake.demo import Demonstration
    from glfd_drake.gha.region import GhaMap

    if not Path(args.map).exists():
        raise GlfdInputError(f"{args.map}: no such map file")
    # The small files first: a bad demonstration or model is found before the map and its scenario load.
    demo = Demonstration.load(args.demo)
    trajectory = demo
    if args.model is not None or args.fit:
        from glfd_drake.cdmp import CartesianDmp

        if args.model is not None:
            if not Path(args.model).exists():
                raise GlfdInputError(f"{args.model}: no such model file")
            model = CartesianDmp.load(args.model)
        else:
            model = CartesianDmp(args.kernels).fit(demo)
        trajectory = model.rollout(dt=args.dt, duration=args.duration)
    gha_map = GhaMap.load(args.map, scenario=args.scenario, package_paths=args.package_path, require_scenario=True)
    scenario = gha_map.scenario
    robot = reproduction.ReproductionRobot.from_scenario(scenario)
    if args.method == "gha":
        joints, report = reproduction.reproduce(gha_map, trajectory, k=args.k, robot=robot)
    elif args.method == "naive":
        joints, report = reproduction.reproduce_naive(scenario, trajectory, gha_map=gha_map, k=args.k, robot=robot)
    else:
        joints, report = reproduction.reproduce_optimal(scenario, trajectory, gha_map=gha_map, k=args.k, robot=robot)
    print(report.describe())
    played, report = _retime_and_write_programs(args, robot, joints, report)
    if args.output:
        _write_reached_joints(joints, report, args.output)
    if args.report:
        report.to_json(args.report)
        print(f"report -> {args.report}")
    if args.meshcat:
        from pydrake.geometry import StartMeshcat

        from glfd_drake.diagrams import play_joint_trajectory

        meshcat = StartMeshcat()
        play_joint_trajectory(scenario, played, meshcat)
        print(f"Meshcat: {meshcat.web_url()} (the reproduction is published as an animation)")
        if sys.stdin.isatty():
            input("press Enter to quit ")
    return 0 if report.reproducible else 3


def _write_reached_joints(joints, report, path) -> None:
    """Writes the samples the UR5 reached (an unreachable sample only holds the previous configuration, which
    is no answer); writes nothing when no sample was reached. Says which either way."""
    import numpy as np

    from glfd_drake.reproduction.joint_trajectory import JointTrajectory

    unreachable = sorted({failure.index for failure in report.failures if failure.reason == "unreachable"})
    reached = np.setdiff1d(np.arange(len(joints)), unreachable)
    if not len(reached):
        print(f"no sample of the motion is reachable: {path} not written")
        return
    if unreachable:
        JointTrajectory(joints.t[reached], joints.q[reached]).to_csv(path)
        print(
            f"joint trajectory ({len(reached)} of {len(joints)} samples: the {len(unreachable)} unreachable "
            f"ones are left out) -> {path}"
        )
        return
    joints.to_csv(path)
    print(f"joint trajectory ({len(joints)} samples) -> {path}")


def _load_map_for_experiment(map_path, scenario_path, package_paths=(), progress=True):
    """The map of `map_path`, or (None) the scenario's map from the user cache (built on first use)."""
    from pathlib import Path

    from glfd_drake.gha.region import GhaMap

    if map_path is not None:
        if not Path(map_path).exists():
            raise GlfdInputError(f"{map_path}: no such map file")
        return GhaMap.load(map_path, scenario=scenario_path, package_paths=package_paths, require_scenario=True)
    from glfd_drake.experiments.map_cache import cached_map
    from glfd_drake.scenario import load_scenario

    cached = cached_map(load_scenario(scenario_path, package_paths=package_paths), progress=progress)
    print(f"map: {cached.path} ({'built' if cached.built else 'loaded'} in {cached.seconds:.1f} s)")
    return cached.gha_map


def _add_study_parser(subparsers):
    parser = subparsers.add_parser(
        "study",
        help="simulated user study: synthetic demonstrators weld with and without guidance",
        description="Runs the paper's mock-weld study with seeded synthetic participants (three attempts "
        "each, unguided then guided; every attempt is fitted with a CDMP and reproduced on the "
        "UR5 with the weld object in the scene) and writes DIR/study.json and the plots.",
    )
    parser.add_argument("--participants", type=int, default=9, help="synthetic participants (default 9)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the participants (default 0)")
    parser.add_argument("--out", required=True, metavar="DIR", help="directory for study.json and the plots")
    parser.add_argument("--map", default=None, help="map .npz (default: the scenario's map from the user cache)")
    parser.add_argument("--scenario", default=None, help="scenario YAML (default: the map's, or the default scene)")
    parser.add_argument("--attempts", type=int, default=3, help="attempts per condition (default 3)")
    _add_package_path_option(parser)
    return declare_checks(
        parser,
        numbers={
            "--participants": at_least(1, MAX_STUDY_PARTICIPANTS),
            "--seed": non_negative(),
            "--attempts": at_least(1, MAX_STUDY_ATTEMPTS),
        },
        inputs=["--map", "--scenario"],
        output_directories=["--out"],
    )


def _run_study(args) -> int:
    from glfd_drake.experiments.user_study import run_user_study

    gha_map = _load_map_for_experiment(args.map, args.scenario, args.package_path)
    result = run_user_study(
        gha_map, participants=args.participants, seed=args.seed, out_dir=args.out, attempts=args.attempts, progress=True
    )
    print(result.summary_table())
    print(
        f"{result.participants} participants in {result.seconds:.1f} s "
        f"({result.object_updates} object placements updated R*)"
    )
    for name, path in result.files.items():
        print(f"{name}: {path}")
    return 0


def _add_suggest_parser(subparsers):
    parser = subparsers.add_parser(
        "suggest",
        help="suggest where to place a weld object so that its seam lies inside R*",
        description="Ranks placements (x, y, yaw) of a box on the workbench by the fraction of its seam "
        "inside R* with margin, R* updated for the box itself. The seam's endpoints are in the "
        "object frame: origin at the centre of the box's bottom face, z up, x along LX (the "
        "frame of --object). The tool is expected to point at the seam along the bisector of "
        "the box faces the seam lies on.",
    )
    parser.add_argument("map", help="map .npz written by `glfd map`")
    parser.add_argument(
        "--object",
        required=True,
        metavar="box:LX,LY,LZ[@X,Y,Z,YAW]",
        help="the box (sizes in m); a pose, if given, is ignored (placements are searched)",
    )
    parser.add_argument(
        "--seam",
        required=True,
        metavar="x,y,z:x,y,z",
        help="seam endpoints in the object frame (m); write --seam=... when it starts with a minus, "
        "e.g. --seam=-0.15,-0.075,0.1:0.15,-0.075,0.1",
    )
    parser.add_argument("--count", type=int, default=5, help="how many placements to list (default 5)")
    parser.add_argument(
        "--yaw-step", type=float, default=90.0, metavar="DEG", help="candidate yaws every DEG degrees (default 90)"
    )
    parser.add_argument(
        "--step",
        type=float,
        default=None,
        metavar="M",
        help="x/y grid step of the candidates (default half the map's grid step)",
    )
    parser.add_argument(
        "--margin",
        type=float,
        default=None,
        metavar="M",
        help="clearance a seam sample needs (default a quarter of the map's grid step)",
    )
    parser.add_argument(
        "--standoff",
        type=float,
        default=0.015,
        metavar="M",
        help="TCP distance from the seam along the tool axis (default 0.015)",
    )
    parser.add_argument("--scenario", default=None, help="scenario YAML (default: the one recorded in the map)")
    parser.add_argument(
        "--html",
        metavar="OUT.html",
        default=None,
        help="write a self-contained Meshcat page of the scene with the ghost placements",
    )
    _add_package_path_option(parser)
    return declare_checks(
        parser,
        numbers={
            "--count": at_least(1, MAX_SUGGESTIONS),
            "--yaw-step": positive(360.0),
            "--step": positive(),
            "--margin": non_negative(),
            "--standoff": non_negative(),
        },
        inputs=["map", "--scenario"],
        outputs=["--html"],
    )


def _run_suggest(args) -> int:

    from glfd_drake.experiments.placement import candidate_yaws, parse_seam_spec, suggest_placements
    from glfd_drake.visualization.guidance_meshcat import parse_object_spec

    spec = args.object if "@" in args.object else args.object + "@0,0,0"
    placed = parse_object_spec(spec)
    seam = parse_seam_spec(args.seam)
    yaws = candidate_yaws(args.yaw_step)
    gha_map = _load_map_for_experiment(args.map, args.scenario, args.package_path)
    result = suggest_placements(
        gha_map,
        placed.shape,
        seam,
        count=args.count,
        yaws_deg=yaws,
        step=args.step,
        required_margin=args.margin,
        standoff=args.standoff,
    )
    print(result.describe())
    size = [placed.shape.width(), placed.shape.depth(), placed.shape.height()]
    for rank, suggestion in enumerate(result.suggestions, start=1):
        print(f"  {rank}. --object {suggestion.object_spec(size)}")
    if args.html:
        from pydrake.geometry import Meshcat, MeshcatParams

        from glfd_drake.diagrams import draw_guidance_scene
        from glfd_drake.visualization.placement_meshcat import write_suggestions_html

        meshcat = Meshcat(MeshcatParams(host="localhost"))
        draw_guidance_scene(gha_map.scenario, meshcat)
        print(f"wrote {write_suggestions_html(meshcat, result.suggestions, size, args.html)}")
    return 0 if result.suggestions and result.suggestions[0].score > 0 else 3


def _add_export_parser(subparsers):
    parser = subparsers.add_parser(
        "export",
        help="turn a joint trajectory CSV into a URScript program and/or a ROS 2 JointTrajectory message",
        description="Resamples the trajectory to the controller's servo period if needed, checks it against "
        "the robot model's joint position, speed and acceleration limits there, and writes a URScript "
        "program (movej to the first configuration, then servoj every period) and/or a "
        "trajectory_msgs/JointTrajectory YAML. Exit code 0 written, 3 when the trajectory breaks the "
        "limits (retime it with --retime), 2 on bad input.",
    )
    parser.add_argument("joints", help="joint trajectory .csv (t,q0,...,q5), e.g. from glfd reproduce --retimed")
    parser.add_argument("--urscript", default=None, metavar="OUT.script", help="URScript program to write")
    parser.add_argument("--ros2", default=None, metavar="OUT.yaml", help="ROS 2 JointTrajectory message to write")
    parser.add_argument("--model", default="ur5", help="robot model whose limits apply (default ur5)")
    parser.add_argument(
        "--period", type=float, default=None, metavar="S", help="servo period (default: the model's, 0.008 s on a UR5)"
    )
    parser.add_argument(
        "--lookahead", type=float, default=None, metavar="S", help="servoj lookahead_time, 0.03-0.2 (default 0.1)"
    )
    parser.add_argument("--gain", type=float, default=None, help="servoj gain, 100-2000 (default 300)")
    parser.add_argument("--joint-prefix", default="", help="prefix of the ROS joint names (the driver's tf_prefix)")
    parser.add_argument("--retime", action="store_true", help="retime to the model's joint limits before writing")
    return declare_checks(
        parser,
        numbers={"--period": positive(), "--lookahead": positive(), "--gain": positive()},
        inputs=["joints"],
        outputs=["--urscript", "--ros2"],
    )


def _run_export(args) -> int:
    from glfd_drake.experiments.robot_program import run_export

    return run_export(
        args.joints,
        urscript_path=args.urscript,
        ros2_path=args.ros2,
        model=args.model,
        period=args.period,
        lookahead_time=args.lookahead,
        gain=args.gain,
        joint_prefix=args.joint_prefix,
        retime_first=args.retime,
    )


def _add_execute_parser(subparsers):
    parser = subparsers.add_parser(
        "execute",
        help="send a URScript program to a UR controller (secondary interface, TCP 30002); dry run by default",
        description="Checks the program (one written by glfd export/reproduce) against the robot model's "
        "limits and prints what it would send. Only with --confirm does it connect to HOST and send it: "
        "the arm then first moves (movej) from wherever it is to the first configuration.",
    )
    parser.add_argument("script", help="URScript program written by glfd export --urscript")
    parser.add_argument("--robot", required=True, metavar="HOST", help="the controller's address")
    parser.add_argument("--port", type=int, default=30002, help="TCP port (default 30002, the secondary interface)")
    parser.add_argument("--model", default="ur5", help="robot model whose limits the program must keep (default ur5)")
    parser.add_argument("--confirm", action="store_true", help="really send it (without: dry run)")
    return declare_checks(parser, numbers={"--port": at_least(1, 65535)}, inputs=["script"])


def _run_execute(args) -> int:
    from glfd_drake.experiments.robot_program import run_execute

    return run_execute(args.script, args.robot, port=args.port, confirm=args.confirm, model=args.model)


_SUBCOMMANDS = [
    (_add_demo_parser, _run_demo),
    (_add_validate_parser, _run_validate),
    (_add_map_parser, _run_map),
    (_add_inspect_parser, _run_inspect),
    (_add_guide_parser, _run_guide),
    (_add_learn_parser, _run_learn),
    (_add_rollout_parser, _run_rollout),
    (_add_reproduce_parser, _run_reproduce),
    (_add_study_parser, _run_study),
    (_add_suggest_parser, _run_suggest),
    (_add_export_parser, _run_export),
    (_add_execute_parser, _run_execute),
]


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="glfd", description="Guided learning from demonstration for a UR5 on Drake.")
    subparsers = parser.add_subparsers(dest="command", required=True)
    for add_parser, run in _SUBCOMMANDS:
        add_parser(subparsers).set_defaults(_run=run)
    return parser


def main(argv=None) -> int:
    """Runs one `glfd` subcommand and returns its exit code (argparse errors exit 2 through SystemExit)."""
    with signals_raise_interrupted():
        try:
            args = make_parser().parse_args(argv)
        except KeyboardInterrupt as interruption:  # a signal before any command started: nothing to save
            name = signal.Signals(signal_number_of(interruption)).name
            print(f"glfd: interrupted by {name} before the command started; nothing was kept", file=sys.stderr)
            return 128 + signal_number_of(interruption)
        try:
            check_arguments(args)
            return int(args._run(args) or 0)
        except GlfdInputError as error:
            print(f"glfd {args.command}: error: {error}", file=sys.stderr)
            return 2
        except OSError as error:  # an output that became unwritable mid-way (disk full, folder removed)
            where = f"{error.filename}: " if error.filename else ""
            print(f"glfd {args.command}: error: {where}{error.strerror or error}", file=sys.stderr)
            return 2
        except KeyboardInterrupt as interruption:  # Ctrl-C, SIGTERM, SIGHUP (see glfd_drake.interrupts)
            number = signal_number_of(interruption)
            print(f"glfd {args.command}: interrupted by {signal.Signals(number).name}", file=sys.stderr)
            for note in getattr(interruption, "__notes__", ()):
                print(f"glfd {args.command}: {note}", file=sys.stderr)
            return 128 + number


if __name__ == "__main__":
    sys.exit(main())
