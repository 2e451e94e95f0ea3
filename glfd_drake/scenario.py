"""Scenarios: the robot's world (Drake model directives), its task space and its map parameters, from YAML.

A scenario file has one top-level mapping ``scenario:`` with the fields of `Scenario`::

    scenario:
      robot_model_instance: ur5          # the model instance whose 6 joints the map is about
      tcp_frame: tcp                     # the TCP frame; "tool0" means the bare flange
      robot: ur5                         # the UR model (kinematics.ur.UR_MODELS), default ur5
      home_configuration: [0, -1.57, ...]  # collision-free (checked at load)
      package_paths: [../my_cell]        # optional: package directories (with package.xml), relative to this file
      directives:                        # Drake ModelDirectives
      - add_model: {name: ur5, file: package://glfd_drake/ur5/ur5.urdf}
      - add_weld: {parent: world, child: ur5::base_link}
      task_space: {lower: [...], upper: [...], step: 0.05, ...}
      map: {epsilon: 1.0, ball_radius: 0.08, ...}
      workbench: workbench               # optional: the model instance whose top is the work surface
      sawyer_base: {translation: [...], rotation: !Rpy {deg: [...]}}   # optional, default beside the bench
      validation: {wall: wall}           # optional: the body the validation experiment goes around

Model files (``file:`` of ``add_model`` and ``add_directives``) are

* ``package://glfd_drake/...``: the ``models/`` directory of this package (`glfd_package_map`; the
  checkout's ``models/`` or, in an installed wheel, ``glfd_drake/models``);
* ``package://NAME/...`` for a package directory named in ``package_paths:`` (relative to the scene
  file) or given to `load_scenario` (``glfd ... --package-path DIR``): a directory holding a ROS-style
  ``package.xml`` whose ``<name>`` is NAME (Drake's `PackageMap`);
* a path without a scheme (``fixtures/clamp.sdf``, ``../parts/jig.urdf``): relative to the scene file's
  directory, so a scene and its models move together (nested ``add_directives`` files name their own
  models by ``package://`` or absolute ``file://`` URLs, as Drake resolves those itself);
* an absolute ``file:///...`` URL.

Nothing but the map-relevant part of the scene enters its content hash (`scenario_hash`): the directives
as written (so relative paths keep the hash when the scene moves), the robot, TCP, home, task space and
map parameters, and the bytes of every model file; ``workbench``, ``sawyer_base``, ``validation`` and
``package_paths`` do not change what a map holds.

Task-space convention (what `TaskSpaceParams` means; `glfd_drake.taskspace.TaskSpace` builds it):

* Positions: the world positions p_WT of the TCP on the grid ``lower + step * k`` per axis, for every
  integer k >= 0 with ``lower + step * k <= upper + 1e-9 * step`` (the upper bound is included when it
  lies on the grid).
* Orientations: for every nominal axis n (a world direction of the tool's z axis, normalised on load):

  - the nominal orientation R_WT0 has z = n and x = the unit projection of world +x onto the plane
    normal to n (world +y instead when n is parallel to world x), y = z cross x.  For "down",
    n = [0, 0, -1], this is x = world +x, y = world -y, z = world -z;
  - a tilt by angle theta toward azimuth phi rotates that whole frame about the axis n x u by theta,
    where u = cos(phi) e1 + sin(phi) e2 with e1 = the nominal x axis and e2 = e1 x n, so that the tool
    z axis becomes cos(theta) n + sin(theta) u.  For "down", azimuths 0, 90, 180, 270 tilt the tool z
    axis toward world +x, +y, -x, -y respectively.
  - the orientation list is: the nominal one (if ``include_nominal``), then for each tilt angle (in
    order) each azimuth (in order); nominal axes follow one another in the order given.

Collision checking (`make_collision_checker`) uses the exact model geometry (no padding: the capsule
and cylinder models already enclose the real links). Straight joint motions are certified free
(``map.edge_check: certified``, `glfd_drake.collision`), or, with ``edge_check: sampled``, checked by
Drake at ``map.edge_step`` in the Euclidean joint-space norm (the checker's edge step either way).
"""

import copy
import dataclasses
import hashlib
import math
import types
import typing
from pathlib import Path

import numpy as np
from pydrake.common.schema import Transform
from pydrake.multibody.parsing import ModelDirective

from glfd_drake.errors import GlfdInputError
from glfd_drake.input_files import read_text_input

_SCENARIO_KEY = "scenario"
_GLFD_PACKAGE = "glfd_drake"
_DEFAULT_SCENARIO_NAME = "workbench_wall.yaml"
# A task space larger than this is almost certainly a typo in its bounds or step.
_MAX_TASK_SPACE_POSES = 5_000_000
#: The values of `MapParams.edge_check`.
EDGE_CHECKS = ("certified", "sampled")
#: The values of `MapParams.region_guarantee` and `MapParams.neighbor_orientations`.
REGION_GUARANTEES = ("neighbours", "tree")
NEIGHBOR_ORIENTATIONS = ("nearby", "all")


@dataclasses.dataclass
class TaskSpaceParams:
    """The task space: a grid of TCP positions in the world times a set of tool orientations.

    See the module docstring for the exact orientation convention.

    Attributes:
        lower: World xyz (m) of the lowest grid corner of TCP positions.
        upper: World xyz (m) of the highest grid corner (included when on the grid).
        step: Grid step (m), the same along x, y and z.
        nominal_axes: World directions of the tool z axis that the tilts are taken around.
        tilt_angles_deg: Tilt angles (degrees) away from each nominal axis.
        tilt_azimuths_deg: Directions of the tilts (degrees, 0 = toward the nominal frame's x axis).
        include_nominal: Whether the untilted nominal orientation itself is part of the set.
    """

    lower: list[float] = dataclasses.field(default_factory=lambda: [0.25, -0.40, 0.05])
    upper: list[float] = dataclasses.field(default_factory=lambda: [0.85, 0.40, 0.50])
    step: float = 0.05
    nominal_axes: list[list[float]] = dataclasses.field(default_factory=lambda: [[0.0, 0.0, -1.0]])
    tilt_angles_deg: list[float] = dataclasses.field(default_factory=lambda: [45.0])
    tilt_azimuths_deg: list[float] = dataclasses.field(default_factory=lambda: [0.0, 90.0, 180.0, 270.0])
    include_nominal: bool = True

    def grid_axes(self) -> list[np.ndarray]:
        """The grid coordinates along x, y and z (three 1-D arrays), per the module's convention."""
        axes = []
        for low, high in zip(self.lower, self.upper):
            count = int(math.floor((high - low) / self.step + 1e-9)) + 1
            axes.append(low + self.step * np.arange(count))
        return axes

    def num_positions(self) -> int:
        """Number of grid positions."""
        return int(np.prod([len(axis) for axis in self.grid_axes()]))

    def num_orientations(self) -> int:
        """Number of tool orientations per position."""
        per_axis = int(self.include_nominal) + len(self.tilt_angles_deg) * len(self.tilt_azimuths_deg)
        return len(self.nominal_axes) * per_axis

    def num_poses(self) -> int:
        """Number of task-space poses (positions x orientations)."""
        return self.num_positions() * self.num_orientations()


@dataclasses.dataclass
class MultiresParams:
    """How a multi-resolution map (`glfd_drake.gha.multires`) coarsens the scene's task space first.

    The scene's own task space is the fine one; the coarse map has `coarse_step_factor` times its step
    and the subset of its orientations named here, and is refined to the fine resolution only where it
    matters (R*'s boundary, near obstacles, inside `refine_boxes`).

    Attributes:
        coarse_step_factor: Integer ratio of the coarse grid step to the fine one (>= 1).
        coarse_tilt_angles_deg: The coarse set's tilt angles, a subset of the task space's (None: all).
        coarse_tilt_azimuths_deg: The coarse set's tilt azimuths, a subset of the task space's (None: all).
        refine_boxes: World boxes [[x, y, z lower], [x, y, z upper]] whose fine poses are always refined.
        clearance: Coarse poses whose mapped configurations come closer than this (m) to the environment
            are refined (None: none for clearance alone -- every inherited fine pose is checked, and a coarse
            pose with one that collides, or whose motion to its neighbour does, is refined anyway).
        margin_cells: How many coarse cells around every coarse pose refined for R*'s boundary or clearance
            are refined too (in the same orientation).
    """

    coarse_step_factor: int = 2
    coarse_tilt_angles_deg: list[float] | None = None
    coarse_tilt_azimuths_deg: list[float] | None = None
    refine_boxes: list[list[list[float]]] = dataclasses.field(default_factory=list)
    clearance: float | None = None
    margin_cells: int = 0


@dataclasses.dataclass
class MapParams:
    """Parameters of the epsilon-GHA map (HAP planner), see the map issue for their meaning.

    Attributes:
        epsilon: Largest L-infinity joint distance (rad) allowed between neighbouring mapped poses.
        ball_radius: Poses whose positions are within this distance (m) are neighbours.
        max_subspaces: How many subspaces (wavefront regions) to grow at most.
        num_roots: How many root poses to try per subspace.
        c_max: Cost charged for a pose that a wavefront does not reach.
        zeta: Largest Euclidean distance (rad) of a root candidate from the first subspace's mean
            configuration (as in HAP-py; under L-infinity zeta = 6 would never skip anything).
        edge_check: How the map's straight joint motions (its edges) are called collision-free:
            "certified" (default) -- every configuration along the motion is free, proved by adaptive
            dynamic collision checking (`glfd_drake.collision`); "sampled" -- Drake's discrete edge check
            at `edge_step`, which can miss obstacles thinner than a step's sweep (kept for comparisons).
        edge_step: Interpolation step (rad, Euclidean) of the "sampled" edge check; unused when certified.
        seed: Seed of the root draws.
        region_guarantee: What R* promises about neighbouring poses: "neighbours" -- every two poses of a
            subspace that are neighbours in the task space have mapped configurations within epsilon and a
            stored certified edge between them (`glfd_drake.gha.region_consistency` removes the poses where
            wavefront branches meet); "tree" (default, the reference's semantics) -- only the planner's
            paths: neighbours may sit on different IK branches.
        neighbor_orientations: Which orientations neighbour each other: "nearby" -- those within
            `neighbor_rotation_deg` (the SE(3) neighbourhood, meant for dense orientation sets); "all"
            (default, the reference's rule) -- any two.
        neighbor_rotation_deg: Largest rotation angle (degrees) between neighbouring orientations with
            "nearby"; 0 (default) derives it from the orientation set: 10 % over the largest step that
            connects the set (`glfd_drake.taskspace.neighbor_rotation_rad`).
        multires: Optional: build a multi-resolution map (`MultiresParams`; `glfd map --multires` uses
            the defaults when the scene names none).
    """

    epsilon: float = 1.0
    ball_radius: float = 0.08
    max_subspaces: int = 5
    num_roots: int = 5
    c_max: float = 5.0
    zeta: float = 6.0
    edge_check: str = "certified"
    edge_step: float = 0.1
    seed: int = 0
    region_guarantee: str = "tree"
    neighbor_orientations: str = "all"
    neighbor_rotation_deg: float = 0.0
    multires: MultiresParams | None = None


@dataclasses.dataclass
class ValidationSettings:
    """What the validation experiment (`glfd validate`) goes around.

    Attributes:
        wall: the body with one box collision geometry the tool path goes over: a body name unique in
            the plant, "model::body", or a model instance with a single body.
    """

    wall: str = "wall"


@dataclasses.dataclass
class Scenario:
    """A robot world plus the task space and map parameters that the map of it is built from.

    Attributes:
        directives: Drake model directives that build the plant (robot, tool, workbench, obstacles).
        robot_model_instance: Name of the model instance of the 6-joint UR arm.
        robot: The UR model of that arm (a key of `glfd_drake.kinematics.ur.UR_MODELS`, e.g. "ur10e"):
            its DH parameters are the analytic IK's, and the plant's kinematics must match them.
        tcp_frame: Name of the TCP frame, unique in the plant or scoped ("weld_tool::tcp"); "tool0"
            makes the bare flange the TCP.
        home_configuration: A collision-free configuration (rad) of the robot's 6 joints.
        task_space: The task space.
        map: The map parameters.
        package_paths: Package directories (each with a package.xml), relative to the scene file.
        workbench: The model instance whose highest horizontal faces are the work surface (placement,
            the study, the Sawyer's default place).
        sawyer_base: Pose of the demonstration Sawyer's base in the world; None: beside the workbench
            (`glfd_drake.sawyer_model.sawyer_base_pose`).
        validation: What the validation experiment goes around.

    `load_scenario` also sets ``path`` (the file it was read from, or None), ``content_hash`` (see
    `scenario_hash`), ``extra_package_paths`` (package directories given by the caller) and
    ``base_directory`` (where relative paths resolve; default the scene file's directory); they are not
    YAML fields.
    """

    directives: list[ModelDirective] = dataclasses.field(default_factory=list)
    robot_model_instance: str = "ur5"
    robot: str = "ur5"
    tcp_frame: str = "tcp"
    home_configuration: list[float] = dataclasses.field(
        default_factory=lambda: [0.0, -math.pi / 2, -math.pi / 2, -math.pi / 2, math.pi / 2, 0.0]
    )
    task_space: TaskSpaceParams = dataclasses.field(default_factory=TaskSpaceParams)
    map: MapParams = dataclasses.field(default_factory=MapParams)
    package_paths: list[str] = dataclasses.field(default_factory=list)
    workbench: str = "workbench"
    sawyer_base: Transform | None = None
    validation: ValidationSettings = dataclasses.field(default_factory=ValidationSettings)

    # Not YAML fields (ClassVar is invisible to dataclasses and hence to yaml_load_typed); load_scenario
    # sets them on the instance.
    path: typing.ClassVar[Path | None] = None
    content_hash: typing.ClassVar[str | None] = None
    extra_package_paths: typing.ClassVar[tuple] = ()
    base_directory: typing.ClassVar[Path | None] = None


# Fields that do not change what a map of the scenario holds: left out of its content hash.
_SETTINGS_OUTSIDE_THE_HASH = ("package_paths", "workbench", "sawyer_base", "validation")


# --------------------------------------------------------------------------------------------------
# Models directory and package map
# --------------------------------------------------------------------------------------------------


def models_directory() -> Path:
    """The directory that package://glfd_drake/ resolves to.

    An installed wheel carries the models as ``glfd_drake/models``; a checkout (editable install) has
    them at the top of the repository next to the ``glfd_drake`` package.
    """
    package_dir = Path(__file__).resolve().parent
    for candidate in (package_dir / "models", package_dir.parent / "models"):
        if (candidate / "ur5" / "ur5.urdf").is_file():
            return candidate
    raise GlfdInputError(
        f"cannot find the glfd_drake models directory (looked in {package_dir / 'models'} and "
        f"{package_dir.parent / 'models'})"
    )


def glfd_package_map():
    """A Drake PackageMap with exactly the package ``glfd_drake`` -> `models_directory()`."""
    from pydrake.multibody.parsing import PackageMap

    package_map = PackageMap.MakeEmpty()
    package_map.Add(_GLFD_PACKAGE, str(models_directory()))
    return package_map


def scene_directory(scenario: Scenario) -> Path | None:
    """Where the scene's relative paths (model files, package_paths) resolve: its file's directory."""
    if scenario.base_directory is not None:
        return Path(scenario.base_directory)
    return Path(scenario.path).parent if scenario.path is not None else None


def _package_directories(scenario: Scenario, file_name: str) -> list[tuple[str, Path]]:
    """(how to name it in a message, directory) of every package the scene and the caller add."""
    directory = scene_directory(scenario)
    named = []
    for index, text in enumerate(scenario.package_paths):
        where = f"scenario.package_paths[{index}]"
        if directory is None and not Path(text).is_absolute():
            _fail(file_name, f"{where} '{text}' is relative, but the scenario has no file to be relative to")
        named.append((f"{where} '{text}'", (directory / text if directory is not None else Path(text)).resolve()))
    for text in scenario.extra_package_paths:
        named.append((f"--package-path '{text}'", Path(text).resolve()))
    return named


def scenario_package_map(scenario: Scenario, file_name: str | None = None):
    """The Drake PackageMap of a scenario: ``glfd_drake`` plus every package directory it names.

    Raises:
        GlfdInputError: a package directory that is missing, has no package.xml, or whose package name
            is already taken (by ``glfd_drake`` or another directory).
    """
    file_name = file_name or _file_label(scenario)
    package_map = glfd_package_map()
    for where, directory in _package_directories(scenario, file_name):
        package_xml = directory / "package.xml"
        if not directory.is_dir():
            _fail(file_name, f"{where}: no such package directory ({directory})")
        if not package_xml.is_file():
            _fail(file_name, f"{where}: {directory} has no package.xml (a Drake/ROS package needs one)")
        try:
            package_map.AddPackageXml(str(package_xml))
        except Exception as error:  # Drake: a malformed package.xml or a name that is already taken
            _fail(file_name, f"{where}: {package_xml}: {error}")
    return package_map


def _has_scheme(url: str) -> bool:
    return "://" in url


def resolve_model_file(scenario: Scenario, url: str, file_name: str | None = None) -> str:
    """A directive's model file as Drake resolves it: URLs unchanged, a relative path as the absolute
    ``file://`` URL of the file next to the scene."""
    if _has_scheme(url):
        return url
    directory = scene_directory(scenario)
    path = Path(url)
    if not path.is_absolute():
        if directory is None:
            _fail(file_name or _file_label(scenario), f"model file '{url}' is relative, but the scenario has no file")
        path = directory / path
    return "file://" + str(path.resolve())


def resolved_directives(scenario: Scenario, directives=None) -> list:
    """Copies of `directives` (default the scenario's) with relative model paths resolved
    (`resolve_model_file`); the scenario's own directives stay as written (they are what is hashed)."""
    resolved = []
    for directive in scenario.directives if directives is None else directives:
        if (directive.add_model is not None and not _has_scheme(directive.add_model.file)) or (
            directive.add_directives is not None and not _has_scheme(directive.add_directives.file)
        ):
            directive = copy.deepcopy(directive)
            if directive.add_model is not None:
                directive.add_model.file = resolve_model_file(scenario, directive.add_model.file)
            if directive.add_directives is not None:
                directive.add_directives.file = resolve_model_file(scenario, directive.add_directives.file)
        resolved.append(directive)
    return resolved


def process_scenario_directives(scenario: Scenario, plant, parser, directives=None) -> None:
    """Adds `directives` (default the scenario's) to an unfinalized plant through `parser`, with the
    scenario's packages and relative model paths: the one way every plant of a scene is built.

    Raises:
        GlfdInputError: naming the scenario file and Drake's message (unknown model, frame or file).
    """
    from pydrake.multibody.parsing import ModelDirectives, ProcessModelDirectives

    parser.package_map().AddMap(scenario_package_map(scenario))
    try:
        ProcessModelDirectives(ModelDirectives(directives=resolved_directives(scenario, directives)), plant, parser)
    except Exception as error:  # Drake names the model, frame or file
        raise GlfdInputError(f"{_file_label(scenario)}: scenario.directives: {error}") from None


def default_scenario_path() -> Path:
    """Path of the embedded default scenario (the workbench with the wall)."""
    return models_directory() / "scenes" / _DEFAULT_SCENARIO_NAME


# --------------------------------------------------------------------------------------------------
# Loading and validation
# --------------------------------------------------------------------------------------------------


def _schema_fields(schema) -> dict | None:
    """Field name -> type of a dataclass or a pydrake serializable class, else None."""
    if isinstance(schema, type) and dataclasses.is_dataclass(schema):
        return {field.name: field.type for field in dataclasses.fields(schema)}
    fields = getattr(schema, "__fields__", None)
    if isinstance(schema, type) and fields is not None and not isinstance(fields, dict):
        return {field.name: field.type for field in fields}
    return None


_SCALAR_KINDS = {
    float: ((int, float), "a number"),
    int: ((int,), "an integer"),
    bool: ((bool,), "true or false"),
    str: ((str,), "a string"),
}


def _check_yaml_against_schema(value, schema, where: str, file_name: str) -> None:
    """Raises GlfdInputError naming the dotted path of the first unknown key or mistyped scalar.

    pydrake's own messages name neither where an unknown key sits nor which field failed to convert;
    this walks dataclasses, pydrake structs, lists and Optionals, and stops at tagged variants (e.g.
    !Rpy) that Drake checks itself.
    """
    if value is None:
        return
    origin = typing.get_origin(schema)
    if origin is typing.Union or origin is types.UnionType:
        arguments = [a for a in typing.get_args(schema) if a is not type(None)]
        if len(arguments) == 1:
            _check_yaml_against_schema(value, arguments[0], where, file_name)
        return
    if origin is list:
        if not isinstance(value, list):
            raise GlfdInputError(f"{file_name}: '{where}' must be a list, got {value!r}")
        (element_schema,) = typing.get_args(schema)
        for index, element in enumerate(value):
            _check_yaml_against_schema(element, element_schema, f"{where}[{index}]", file_name)
        return
    if schema in _SCALAR_KINDS:
        kinds, description = _SCALAR_KINDS[schema]
        if not isinstance(value, kinds) or (schema is not bool and isinstance(value, bool)):
            raise GlfdInputError(f"{file_name}: '{where}' must be {description}, got {value!r}")
        return
    fields = _schema_fields(schema)
    if fields is None or not isinstance(value, dict) or "_tag" in value:
        return
    for key, sub_value in value.items():
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise GlfdInputError(f"{file_name}: unknown key '{where}.{key}' (known keys of {where}: {known})")
        _check_yaml_against_schema(sub_value, fields[key], f"{where}.{key}", file_name)


def _fail(file_name: str, message: str):
    raise GlfdInputError(f"{file_name}: {message}")


def _validate_multires(multires: MultiresParams, task_space: TaskSpaceParams, file_name: str) -> None:
    """Checks `map.multires`: a positive integer factor, coarse orientations that are fine ones, boxes."""
    where = "scenario.map.multires"
    if multires.coarse_step_factor < 1:
        _fail(file_name, f"{where}.coarse_step_factor must be at least 1, got {multires.coarse_step_factor}")
    if multires.margin_cells < 0:
        _fail(file_name, f"{where}.margin_cells must be non-negative, got {multires.margin_cells}")
    if multires.clearance is not None and not (math.isfinite(multires.clearance) and multires.clearance > 0):
        _fail(file_name, f"{where}.clearance must be positive, got {multires.clearance}")
    for name, fine in (
        ("tilt_angles_deg", task_space.tilt_angles_deg),
        ("tilt_azimuths_deg", task_space.tilt_azimuths_deg),
    ):
        coarse = getattr(multires, f"coarse_{name}")
        extra = [v for v in (coarse or []) if not any(abs(v - f) < 1e-9 for f in fine)]
        if extra:
            _fail(file_name, f"{where}.coarse_{name} {extra} are not in scenario.task_space.{name} {list(fine)}")
    for index, box in enumerate(multires.refine_boxes):
        if len(box) != 2 or any(len(corner) != 3 or not all(math.isfinite(v) for v in corner) for corner in box):
            _fail(file_name, f"{where}.refine_boxes[{index}] must be [[x, y, z], [x, y, z]], got {box}")
        if any(low > high for low, high in zip(*box)):
            _fail(file_name, f"{where}.refine_boxes[{index}]: lower {box[0]} exceeds upper {box[1]}")


def _validate_fields(scenario: Scenario, file_name: str) -> None:
    """Checks the values that need no plant: shapes, signs and a sane task-space size."""
    task_space = scenario.task_space
    for name in ("lower", "upper"):
        values = getattr(task_space, name)
        if len(values) != 3 or not all(math.isfinite(v) for v in values):
            _fail(file_name, f"scenario.task_space.{name} must be 3 finite numbers (x, y, z), got {values}")
    if not (math.isfinite(task_space.step) and task_space.step > 0):
        _fail(file_name, f"scenario.task_space.step must be positive, got {task_space.step}")
    for axis, (low, high) in zip("xyz", zip(task_space.lower, task_space.upper)):
        if low > high:
            _fail(file_name, f"scenario.task_space: lower {axis} = {low} exceeds upper {axis} = {high}")
    if not task_space.nominal_axes:
        _fail(file_name, "scenario.task_space.nominal_axes must name at least one tool axis")
    normalized_axes = []
    for index, axis in enumerate(task_space.nominal_axes):
        norm = float(np.linalg.norm(axis)) if len(axis) == 3 else 0.0
        if len(axis) != 3 or not math.isfinite(norm) or norm < 1e-9:
            _fail(file_name, f"scenario.task_space.nominal_axes[{index}] must be a non-zero 3-vector, got {axis}")
        normalized_axes.append([float(v) / norm for v in axis])
    task_space.nominal_axes = normalized_axes
    for index, angle in enumerate(task_space.tilt_angles_deg):
        if not (0.0 < angle < 180.0):
            _fail(file_name, f"scenario.task_space.tilt_angles_deg[{index}] must be in (0, 180), got {angle}")
    for name, values, period in (
        ("tilt_angles_deg", task_space.tilt_angles_deg, None),
        ("tilt_azimuths_deg", task_space.tilt_azimuths_deg, 360.0),
    ):
        keys = [round(v % period if period else v, 9) for v in values]
        if len(set(keys)) != len(keys):
            _fail(
                file_name, f"scenario.task_space.{name} repeats a value ({values}); every orientation must be distinct"
            )
    if len({tuple(round(v, 9) for v in axis) for axis in normalized_axes}) != len(normalized_axes):
        _fail(file_name, "scenario.task_space.nominal_axes repeats a direction")
    if task_space.tilt_angles_deg and not task_space.tilt_azimuths_deg:
        _fail(file_name, "scenario.task_space.tilt_azimuths_deg is empty but tilt angles are given")
    if task_space.num_orientations() == 0:
        _fail(file_name, "scenario.task_space has no orientation (include_nominal is false and no tilts)")
    if task_space.num_poses() > _MAX_TASK_SPACE_POSES:
        _fail(
            file_name,
            f"scenario.task_space has {task_space.num_poses():,} poses (more than "
            f"{_MAX_TASK_SPACE_POSES:,}); check its bounds and step",
        )

    parameters = scenario.map
    for name in ("epsilon", "ball_radius", "c_max", "zeta", "edge_step"):
        value = getattr(parameters, name)
        if not (math.isfinite(value) and value > 0):
            _fail(file_name, f"scenario.map.{name} must be positive, got {value}")
    for name in ("max_subspaces", "num_roots"):
        if getattr(parameters, name) < 1:
            _fail(file_name, f"scenario.map.{name} must be at least 1, got {getattr(parameters, name)}")
    if parameters.seed < 0:
        _fail(file_name, f"scenario.map.seed must be non-negative, got {parameters.seed}")
    if parameters.edge_check not in EDGE_CHECKS:
        _fail(file_name, f"scenario.map.edge_check must be one of {list(EDGE_CHECKS)}, got {parameters.edge_check!r}")
    for name, values in (("region_guarantee", REGION_GUARANTEES), ("neighbor_orientations", NEIGHBOR_ORIENTATIONS)):
        if getattr(parameters, name) not in values:
            _fail(file_name, f"scenario.map.{name} must be one of {list(values)}, got {getattr(parameters, name)!r}")
    if not (math.isfinite(parameters.neighbor_rotation_deg) and 0.0 <= parameters.neighbor_rotation_deg <= 180.0):
        _fail(
            file_name,
            "scenario.map.neighbor_rotation_deg must be in [0, 180] (0: derived), "
            f"got {parameters.neighbor_rotation_deg}",
        )
    if parameters.ball_radius < task_space.step:
        _fail(
            file_name,
            f"scenario.map.ball_radius {parameters.ball_radius} is smaller than the grid step "
            f"{task_space.step}: no pose would have a neighbour at another position",
        )

    if parameters.multires is not None:
        _validate_multires(parameters.multires, task_space, file_name)

    if len(scenario.home_configuration) != 6 or not all(math.isfinite(v) for v in scenario.home_configuration):
        _fail(
            file_name, f"scenario.home_configuration must be 6 finite joint angles, got {scenario.home_configuration}"
        )
    if not scenario.robot_model_instance:
        _fail(file_name, "scenario.robot_model_instance must not be empty")
    if not scenario.tcp_frame:
        _fail(file_name, "scenario.tcp_frame must not be empty")
    if not scenario.directives:
        _fail(file_name, "scenario.directives is empty")
    robot_parameters(scenario)
    for name, value in (("workbench", scenario.workbench), ("validation.wall", scenario.validation.wall)):
        if not value:
            _fail(file_name, f"scenario.{name} must not be empty")
    if scenario.sawyer_base is not None:
        if scenario.sawyer_base.base_frame not in (None, "world"):
            _fail(file_name, f"scenario.sawyer_base.base_frame must be world, got '{scenario.sawyer_base.base_frame}'")
        try:
            scenario.sawyer_base.GetDeterministicValue()
        except Exception as error:  # a random distribution, or a malformed rotation
            _fail(file_name, f"scenario.sawyer_base must be a fixed pose: {error}")


def _resolve_model_url(url: str, package_map, file_name: str, where: str) -> Path:
    try:
        resolved = Path(package_map.ResolveUrl(url))
    except Exception as error:  # Drake raises RuntimeError naming the URL
        hint = ""
        if url.startswith("package://"):
            hint = " (name its package directory in scenario.package_paths or with --package-path)"
        raise GlfdInputError(f"{file_name}: {where}: cannot resolve model file '{url}': {error}{hint}") from None
    if not resolved.is_file():
        raise GlfdInputError(f"{file_name}: {where}: model file '{url}' does not exist ({resolved})")
    return resolved


def _referenced_model_files(
    scenario, directives, package_map, file_name: str, where: str = "scenario.directives", _depth: int = 0
) -> list[tuple[str, Path]]:
    """(url as written, path) of every model and nested directives file the directives use, in order.

    Top-level relative paths resolve next to the scene file (`resolve_model_file`); nested directives
    files are Drake's to resolve (package:// or file:// URLs).
    """
    from pydrake.multibody.parsing import LoadModelDirectives

    if _depth > 16:
        raise GlfdInputError(f"{file_name}: {where}: add_directives nest deeper than 16 levels")

    def resolve(url, here):
        if _depth > 0 or _has_scheme(url):
            return _resolve_model_url(url, package_map, file_name, here)
        path = Path(resolve_model_file(scenario, url, file_name).removeprefix("file://"))
        if not path.is_file():
            raise GlfdInputError(f"{file_name}: {here}: model file '{url}' does not exist ({path})")
        return path

    files = []
    for index, directive in enumerate(directives):
        here = f"{where}[{index}]"
        if directive.add_model is not None:
            files.append((directive.add_model.file, resolve(directive.add_model.file, f"{here}.add_model")))
        if directive.add_directives is not None:
            url = directive.add_directives.file
            path = resolve(url, f"{here}.add_directives")
            files.append((url, path))
            try:
                nested = LoadModelDirectives(str(path)).directives
            except Exception as error:
                raise GlfdInputError(f"{file_name}: {here}.add_directives: {url}: {error}") from None
            files.extend(
                _referenced_model_files(scenario, nested, package_map, str(path), f"{url}:directives", _depth + 1)
            )
    return files


def load_scenario(path=None, package_paths=(), base_directory=None) -> Scenario:
    """Reads, validates and returns a scenario; `default_scenario_path()` when path is None.

    Validation covers unknown keys (named with their dotted path), types, task-space bounds, map
    parameters, the robot model, that every package directory and referenced model file exists, and --
    by building the plant once -- that the directives, the robot model instance, its kinematics (the
    `robot:` model's DH parameters), the TCP frame and the home configuration fit together, the home
    configuration inside the joint limits and free of collisions.

    Args:
        path: A scenario YAML file.
        package_paths: More package directories (each with a package.xml) for ``package://NAME/...``
            model URLs, e.g. from ``--package-path``; relative to the current directory.
        base_directory: Where the scene's relative paths resolve instead of the file's directory (a
            map-build worker loading a copy of the scene).

    Returns:
        The Scenario, with ``path`` and ``content_hash`` set.

    Raises:
        GlfdInputError: naming the file and the offending key, value or model file.
    """
    from pydrake.common.yaml import yaml_load, yaml_load_typed

    path = default_scenario_path() if path is None else Path(path)
    file_name = str(path)
    if not path.exists():
        raise GlfdInputError(f"scenario file '{file_name}' does not exist")
    text = read_text_input(path, "scenario")
    try:
        document = yaml_load(data=text)
    except Exception as error:
        raise GlfdInputError(f"{file_name}: not valid YAML: {error}") from None
    if not isinstance(document, dict) or _SCENARIO_KEY not in document:
        raise GlfdInputError(f"{file_name}: expected a top-level '{_SCENARIO_KEY}:' mapping")
    unknown_top = [key for key in document if key != _SCENARIO_KEY]
    if unknown_top:
        raise GlfdInputError(f"{file_name}: unknown top-level key(s) {unknown_top}; only '{_SCENARIO_KEY}:' is allowed")
    if not isinstance(document[_SCENARIO_KEY], dict):
        raise GlfdInputError(f"{file_name}: '{_SCENARIO_KEY}:' must be a mapping")
    _check_yaml_against_schema(document[_SCENARIO_KEY], Scenario, _SCENARIO_KEY, file_name)
    try:
        scenario = yaml_load_typed(schema=Scenario, data=text, child_name=_SCENARIO_KEY)
    except Exception as error:  # pydrake raises RuntimeError/ValueError/TypeError naming the field
        raise GlfdInputError(f"{file_name}: {error}") from None
    scenario.path = path.resolve()
    scenario.extra_package_paths = tuple(str(Path(p).resolve()) for p in package_paths)
    scenario.base_directory = None if base_directory is None else Path(base_directory).resolve()
    _validate_fields(scenario, file_name)
    _referenced_model_files(scenario, scenario.directives, scenario_package_map(scenario, file_name), file_name)
    _validate_with_plant(scenario, file_name)
    scenario.content_hash = scenario_hash(scenario)
    return scenario


def with_task_space(scenario: Scenario, task_space: TaskSpaceParams) -> Scenario:
    """A copy of a loaded scenario with another task space (same file, packages and model resolution; its
    own content hash), e.g. the validation's task space with the orientations it needs added."""
    copy_ = dataclasses.replace(scenario, task_space=task_space)
    for name in ("path", "extra_package_paths", "base_directory"):
        setattr(copy_, name, getattr(scenario, name))
    file_name = _file_label(scenario)
    _validate_fields(copy_, file_name)
    copy_.content_hash = scenario_hash(copy_)
    return copy_


def scenario_hash(scenario: Scenario) -> str:
    """A stable SHA-256 (hex) of what a map of this scenario depends on.

    It hashes the scenario's canonical YAML (so edits that change nothing, e.g. comments, keep the hash,
    and scenarios changed in code do change it) without the settings no map depends on
    (``package_paths``, ``workbench``, ``sawyer_base``, ``validation``), together with the model URLs as
    written and the bytes of every model file the directives reference (so editing a URDF/SDF, e.g. the
    wall's size, invalidates maps, while moving a scene with its relative model files does not).
    """
    from pydrake.common.yaml import yaml_dump_typed

    digest = hashlib.sha256()
    defaults = Scenario()
    map_relevant = dataclasses.replace(
        scenario, **{name: getattr(defaults, name) for name in _SETTINGS_OUTSIDE_THE_HASH}
    )
    digest.update(yaml_dump_typed(map_relevant, child_name=_SCENARIO_KEY).encode())
    file_name = _file_label(scenario)
    package_map = scenario_package_map(scenario, file_name)
    for url, model_path in _referenced_model_files(scenario, scenario.directives, package_map, file_name):
        digest.update(b"\0" + url.encode() + b"\0")
        digest.update(model_path.read_bytes())
    return digest.hexdigest()


# --------------------------------------------------------------------------------------------------
# Plants, diagrams, collision checker, analytic arm
# --------------------------------------------------------------------------------------------------


def _file_label(scenario: Scenario) -> str:
    return str(scenario.path) if scenario.path is not None else "<scenario>"


def _process_directives(scenario: Scenario, plant, parser, extra_directives=None) -> None:
    process_scenario_directives(scenario, plant, parser, list(scenario.directives) + list(extra_directives or []))


def robot_model_instance_index(scenario: Scenario, plant):
    """The ModelInstanceIndex of the scenario's robot in `plant` (GlfdInputError if absent)."""
    name = scenario.robot_model_instance
    if not plant.HasModelInstanceNamed(name):
        instances = _model_instance_names(plant)
        raise GlfdInputError(
            f"{_file_label(scenario)}: scenario.robot_model_instance '{name}' is not a "
            f"model instance of the plant (instances: {instances})"
        )
    return plant.GetModelInstanceByName(name)


def _model_instance_names(plant) -> list[str]:
    from pydrake.multibody.tree import ModelInstanceIndex

    return [plant.GetModelInstanceName(ModelInstanceIndex(i)) for i in range(plant.num_model_instances())]


def tcp_frame(scenario: Scenario, plant):
    """The plant frame named by ``scenario.tcp_frame``: scoped "instance::frame", or unique by name."""
    name = scenario.tcp_frame
    if "::" in name:
        instance_name, frame_name = name.rsplit("::", 1)
        if plant.HasModelInstanceNamed(instance_name):
            instance = plant.GetModelInstanceByName(instance_name)
            if plant.HasFrameNamed(frame_name, instance):
                return plant.GetFrameByName(frame_name, instance)
        raise GlfdInputError(f"{_file_label(scenario)}: scenario.tcp_frame '{name}' is not a frame of the plant")
    from pydrake.multibody.tree import ModelInstanceIndex

    owners = [
        ModelInstanceIndex(i)
        for i in range(plant.num_model_instances())
        if plant.HasFrameNamed(name, ModelInstanceIndex(i))
    ]
    if len(owners) != 1:
        problem = (
            "is not a frame of the plant"
            if not owners
            else (
                "is ambiguous (in "
                + ", ".join(plant.GetModelInstanceName(i) for i in owners)
                + "); scope it as 'instance::frame'"
            )
        )
        raise GlfdInputError(f"{_file_label(scenario)}: scenario.tcp_frame '{name}' {problem}")
    return plant.GetFrameByName(name, owners[0])


def make_plant(scenario: Scenario, extra_directives=None):
    """A finalized MultibodyPlant (no SceneGraph) of the scenario, for kinematics only.

    Returns:
        (plant, robot ModelInstanceIndex).
    """
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(time_step=0.0)
    parser = Parser(plant)
    _process_directives(scenario, plant, parser, extra_directives)
    plant.Finalize()
    return plant, robot_model_instance_index(scenario, plant)


def _validate_with_plant(scenario: Scenario, file_name: str) -> None:
    robot_diagram = make_robot_diagram(scenario)
    plant, robot = robot_diagram.plant(), robot_diagram.robot_model_instance
    if plant.num_positions(robot) != 6:
        _fail(
            file_name,
            f"scenario.robot_model_instance '{scenario.robot_model_instance}' has "
            f"{plant.num_positions(robot)} joint positions; a UR arm has 6",
        )
    tcp_frame(scenario, plant)
    for frame_name in ("base_link", "tool0"):
        if not plant.HasFrameNamed(frame_name, robot):
            _fail(file_name, f"the robot model '{scenario.robot_model_instance}' has no frame '{frame_name}'")
    lower, upper, _ = robot_joint_limits(plant, robot)
    home = np.asarray(scenario.home_configuration)
    outside = np.flatnonzero((home < lower) | (home > upper))
    if outside.size:
        _fail(file_name, f"scenario.home_configuration joint(s) {outside.tolist()} outside the joint limits")
    _ur_arm_of_plant(scenario, plant, robot)  # the plant's kinematics must be the `robot:` model's
    if plant.num_positions() == plant.num_positions(robot):
        collisions = _home_collisions(robot_diagram, home)
        if collisions:
            _fail(
                file_name,
                "scenario.home_configuration collides: "
                + "; ".join(collisions)
                + " (a map grows from collision-free configurations; choose a free home)",
            )


def _home_collisions(robot_diagram, q) -> list[str]:
    """'A with B (depth d mm)' for every penetrating geometry pair involving the robot or its tool at q."""
    plant, robot = robot_diagram.plant(), robot_diagram.robot_model_instance
    context = robot_diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, robot, np.asarray(q, dtype=float))
    scene_graph = robot_diagram.scene_graph()
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    inspector = query.inspector()
    carried = set(carried_model_instances(plant, robot))

    def body_of(geometry_id):
        return plant.GetBodyFromFrameId(inspector.GetFrameId(geometry_id))

    def name_of(body):
        return f"{plant.GetModelInstanceName(body.model_instance())}::{body.name()}"

    deepest = {}
    for pair in query.ComputePointPairPenetration():
        body_a, body_b = body_of(pair.id_A), body_of(pair.id_B)
        if body_a.model_instance() in carried or body_b.model_instance() in carried:
            key = (name_of(body_a), name_of(body_b))
            deepest[key] = max(deepest.get(key, 0.0), pair.depth)
    return [f"{a} with {b} (depth {1e3 * depth:.1f} mm)" for (a, b), depth in sorted(deepest.items())]


def _robot_position_indices(plant, robot) -> np.ndarray:
    """Indices into the plant's position vector of the robot's joints, in joint order."""
    indices = []
    for joint_index in plant.GetJointIndices(robot):
        joint = plant.get_joint(joint_index)
        indices.extend(range(joint.position_start(), joint.position_start() + joint.num_positions()))
    return np.asarray(indices, dtype=int)


def make_robot_diagram(scenario: Scenario, extra_directives=None, time_step: float = 0.0):
    """Builds the scenario's RobotDiagram (MultibodyPlant + SceneGraph).

    Args:
        scenario: The scenario.
        extra_directives: More ModelDirective objects to process after the scenario's (e.g. an object).
        time_step: The plant's time step (0 = continuous; kinematics and collision checks need no more).

    Returns:
        The built RobotDiagram; its attribute ``robot_model_instance`` holds the robot's
        ModelInstanceIndex.
    """
    from pydrake.planning import RobotDiagramBuilder

    builder = RobotDiagramBuilder(time_step=time_step)
    _process_directives(scenario, builder.plant(), builder.parser(), extra_directives)
    robot = robot_model_instance_index(scenario, builder.plant())
    robot_diagram = builder.Build()
    robot_diagram.robot_model_instance = robot
    return robot_diagram


def carried_model_instances(plant, robot) -> list:
    """The robot's model instance followed by every other instance welded to one of its moving bodies.

    A tool welded to tool0 lives in its own model instance; the collision checker must count it as
    part of the robot (otherwise it is "environment" and its pairs with the workbench and obstacles are
    filtered out).

    Args:
        plant: A finalized MultibodyPlant.
        robot: The robot's ModelInstanceIndex.

    Returns:
        A list of ModelInstanceIndex, the robot's first.
    """
    world_welded = {body.index() for body in plant.GetBodiesWeldedTo(plant.world_body())}
    instances = [robot]
    for body_index in plant.GetBodyIndices(robot):
        if body_index in world_welded:
            continue
        for body in plant.GetBodiesWeldedTo(plant.get_body(body_index)):
            if body.model_instance() not in instances:
                instances.append(body.model_instance())
    return instances


def make_collision_checker(scenario: Scenario, parallelize: bool = True, extra_directives=None):
    """A SceneGraphCollisionChecker for the scenario's robot against itself and everything else.

    Model instances welded to the robot's moving bodies (the tool) are part of the checker's robot
    (`carried_model_instances`), so they are checked against the environment too; Drake filters
    parent/child and weld-connected pairs.

    Args:
        scenario: The scenario.
        parallelize: Give the checker one context per core so batched queries can run in parallel.
        extra_directives: More ModelDirective objects (e.g. an obstacle) added to the environment.

    Returns:
        The checker; configurations are the robot's 6 joint angles (the plant has no other dofs).
    """
    from pydrake.common import Parallelism
    from pydrake.planning import LinearDistanceAndInterpolationProvider, SceneGraphCollisionChecker

    robot_diagram = make_robot_diagram(scenario, extra_directives)
    plant = robot_diagram.plant()
    robot = robot_diagram.robot_model_instance
    if plant.num_positions() != plant.num_positions(robot):
        raise GlfdInputError(
            f"{_file_label(scenario)}: the plant has degrees of freedom outside the robot "
            f"'{scenario.robot_model_instance}'; weld every other model"
        )
    provider = LinearDistanceAndInterpolationProvider(plant)
    return SceneGraphCollisionChecker(
        model=robot_diagram,
        robot_model_instances=carried_model_instances(plant, robot),
        distance_and_interpolation_provider=provider,
        edge_step_size=scenario.map.edge_step,
        env_collision_padding=0.0,
        self_collision_padding=0.0,
        implicit_context_parallelism=Parallelism(bool(parallelize)),
    )


def make_ur_arm(scenario: Scenario, params=None):
    """The analytic UR arm of the scenario, with X_WB and X_FT read from its plant.

    X_WB is the pose of the robot's base_link in the world and X_FT the pose of the TCP frame in tool0,
    both evaluated at the zero configuration.  The TCP must be rigidly attached to tool0, and the
    plant's kinematics must match `params` (checked at a few configurations to 1e-9), so that the
    analytic IK and the plant never disagree.

    Args:
        scenario: The scenario.
        params: UrParameters of the arm (default: the scenario's ``robot:`` model); its joint limits are
            replaced by the plant's.

    Returns:
        A glfd_drake.kinematics.ur.UrArm.
    """
    plant, robot = make_plant(scenario)
    return _ur_arm_of_plant(scenario, plant, robot, params)


def robot_parameters(scenario: Scenario):
    """The `UrParameters` of the scenario's ``robot:`` model (GlfdInputError naming the known ones)."""
    from glfd_drake.kinematics import ur

    try:
        return ur.ur_model(scenario.robot)
    except KeyError:
        raise GlfdInputError(
            f"{_file_label(scenario)}: scenario.robot '{scenario.robot}' is not a UR model this package knows "
            f"(known: {', '.join(ur.UR_MODELS)})"
        ) from None


def _ur_arm_of_plant(scenario: Scenario, plant, robot, params=None):
    from glfd_drake.kinematics import ur

    params = robot_parameters(scenario) if params is None else params
    context = plant.CreateDefaultContext()
    base_frame = plant.GetFrameByName("base_link", robot)
    flange_frame = plant.GetFrameByName("tool0", robot)
    tcp = tcp_frame(scenario, plant)

    plant.SetPositions(context, robot, np.zeros(6))
    X_WB = base_frame.CalcPoseInWorld(context).GetAsMatrix4()
    X_FT = plant.CalcRelativeTransform(context, flange_frame, tcp).GetAsMatrix4()

    lower, upper, velocity = robot_joint_limits(plant, robot)
    params = dataclasses.replace(params, lower=lower, upper=upper, velocity=velocity)
    arm = ur.UrArm(params, X_WB=X_WB, X_FT=X_FT)

    # The analytic model must be the plant's kinematics, and the TCP must not move relative to tool0.
    rng = np.random.default_rng(0)
    for q in rng.uniform(-math.pi, math.pi, size=(3, 6)):
        plant.SetPositions(context, robot, q)
        X_WT_plant = tcp.CalcPoseInWorld(context).GetAsMatrix4()
        X_FT_here = plant.CalcRelativeTransform(context, flange_frame, tcp).GetAsMatrix4()
        if not np.allclose(X_FT_here, X_FT, atol=1e-9):
            raise GlfdInputError(
                f"{_file_label(scenario)}: scenario.tcp_frame '{scenario.tcp_frame}' is not "
                f"rigidly attached to the robot's tool0"
            )
        if not np.allclose(arm.fk_world(q), X_WT_plant, atol=1e-9):
            raise GlfdInputError(
                f"{_file_label(scenario)}: the plant's kinematics of "
                f"'{scenario.robot_model_instance}' do not match the {params.name} DH model "
                f"(scenario.robot: {scenario.robot}; is the URDF the {params.name}'s?)"
            )
    return arm


def robot_joint_limits(plant, robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lower, upper, velocity) limits (6,) of the robot's joints as the plant has them."""
    indices = _robot_position_indices(plant, robot)
    return (
        plant.GetPositionLowerLimits()[indices],
        plant.GetPositionUpperLimits()[indices],
        plant.GetVelocityUpperLimits()[indices],
    )
