"""Motion reproduction on the UR5: tool poses -> joint configurations, a verdict, and the reasons.

The paper's motion generator (Sec. III-D) maps each tool pose of a task-model rollout to an arm
configuration "close to the epsilon-GHA mapping": compute every IK solution of the pose and keep the one
nearest (Euclidean, in joint space) to any of the k mapped configurations of the k nearest R* poses.
`reproduce` implements that among the collision-free solutions, plus a small continuity term so that
when two IK branches are equally close to the map (near a singularity, or outside R*) the arm stays on
the branch it is already on (see `select_solutions`). Collision checks are lazy: the winners of all
samples are checked in one parallel batch and only samples whose winner collides are decided again,
about one check per sample instead of eight.

Two baselines answer the same question without the map, for the comparisons and unguided experiments:

- `reproduce_naive`: what a user does without a map. Start from the IK solution nearest the home
  configuration, then always take the (collision-free) solution nearest the previous configuration.
- `reproduce_optimal`: a Descartes-style ladder graph. Every admissible IK solution of every sample and
  every one of its 2pi equivalents inside the joint limits is a node; consecutive samples are fully
  connected; the path minimising the *summed L-infinity joint motion* is found with a vectorised
  dynamic-programming sweep over the DAG. Colliding solutions are excluded (they are only used, with a
  large penalty, for a sample where every solution collides, so the path stays defined and the report
  says `collision` there).

All three return a `JointTrajectory` and a `ReproductionReport` produced by one verification
(`evaluate_joint_trajectory`): joint steps against epsilon (checked along interpolated poses between
sparse samples, never relaxed), joint speeds against the UR5 limits, FK tracking error against the
targets, every sample and every straight joint motion between samples certified collision-free with the
scenario's collision checker (`glfd_drake.collision`), and whether each pose lies inside R*.

The per-step decision of `reproduce` lives in two pure functions shared with the `GhaIkController`
LeafSystem (`select_solutions` and `lift_near`), so the controller, stepping through the same samples,
produces the same joint trajectory.

This package is a numerical core: plain numpy plus Drake geometry queries; no LeafSystems, no Meshcat.
One module per concept, each importing only those above it in this list (no cycles):

- `report`: status codes and their words, `ReproductionFailure`, `ReproductionReport` and its JSON.
- `joint_trajectory`: `JointTrajectory` and its `t,q0,...,q5` CSV.
- `robot`: `ReproductionRobot`, the UR5 with its limits, map numbers and collision checker.
- `thresholds`: `ReproductionThresholds` and the numbers they resolve to.
- `selection`: the paper's selection rule, per step and along a trajectory, and the 2pi lifts.
- `collision_aware_choice`: that rule among collision-free solutions, checked lazily.
- `targets`: a trajectory as timed TCP poses, and their admissible IK solutions.
- `densification`: sparse steps checked along the configurations of poses interpolated between samples.
- `verification`: `evaluate_joint_trajectory` (every method's report) and `step_failures` (one step).
- `gha_method`, `naive_method`, `optimal_method`: the three methods (`reproduce`, `reproduce_naive`,
  `reproduce_optimal`); `gha_method` also holds `choose_configuration` for `GhaIkController`.

Every name callers use is re-exported here, so `from glfd_drake.reproduction import reproduce` (and
`reproduction.ReproductionRobot`) keep working.
"""

from glfd_drake.reproduction.gha_method import choose_configuration, reproduce
from glfd_drake.reproduction.joint_trajectory import JointTrajectory
from glfd_drake.reproduction.naive_method import reproduce_naive
from glfd_drake.reproduction.optimal_method import _equivalent_nodes as _equivalent_nodes
from glfd_drake.reproduction.optimal_method import reproduce_optimal
from glfd_drake.reproduction.report import (
    JOINT_NAMES,
    STATUS_PRIORITY,
    ReproductionFailure,
    ReproductionReport,
    ReproductionStatus,
    per_sample_status,
    primary_status,
)
from glfd_drake.reproduction.robot import ReproductionRobot
from glfd_drake.reproduction.selection import (
    DEFAULT_CONTINUITY_WEIGHT,
    TWO_PI,
    admissible_solutions,
    lift_near,
    map_distances,
    select_solutions,
    wrapped_difference,
)
from glfd_drake.reproduction.selection import _follow_choices as _follow_choices
from glfd_drake.reproduction.selection import _lift_sequence as _lift_sequence
from glfd_drake.reproduction.targets import _ik_candidates as _ik_candidates
from glfd_drake.reproduction.thresholds import ReproductionThresholds, resolved_thresholds
from glfd_drake.reproduction.verification import (
    evaluate_joint_trajectory,
    inside_region,
    step_failures,
)

# The private names above (`name as name`) are re-exported for the tests and benchmarks that import them
# from `glfd_drake.reproduction`.

__all__ = [
    "DEFAULT_CONTINUITY_WEIGHT",
    "JOINT_NAMES",
    "STATUS_PRIORITY",
    "TWO_PI",
    "JointTrajectory",
    "ReproductionFailure",
    "ReproductionReport",
    "ReproductionRobot",
    "ReproductionStatus",
    "ReproductionThresholds",
    "admissible_solutions",
    "choose_configuration",
    "evaluate_joint_trajectory",
    "inside_region",
    "lift_near",
    "map_distances",
    "per_sample_status",
    "primary_status",
    "reproduce",
    "reproduce_naive",
    "reproduce_optimal",
    "resolved_thresholds",
    "select_solutions",
    "step_failures",
    "wrapped_difference",
]
