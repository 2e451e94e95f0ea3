"""A simulated version of the paper's user study: the mock weld, with and without guidance.

The paper (Sec. V-B) had nine people place a weld object on the workbench and weld along one marked edge
with a hand-held tool tracked by VICON, three attempts each, first without the GUI, then with it; each
attempt was checked by reproducing it on a simulated UR5. This package replaces the people by seeded
synthetic demonstrators and runs the same pipeline on every attempt: tool poses at 100 Hz ->
`Demonstration` -> `CartesianDmp.fit` -> rollout -> `reproduce` on the map with the object added (R*
updated with `GhaMap.update_for_object`, the reproduction's collision checker holding the object too) ->
success, or the failure's reason.

The task: a box (default 0.3 x 0.15 x 0.1 m) whose marked seam is the top edge of its -y face
(`DEFAULT_SEAM`, object frame at the bottom-face centre as in `glfd guide --object`). The demonstrator
stands at the far end of the workbench (world +x, facing the robot), so "in front of me" means large x.

Each module holds one part of the behaviour model, its numbers in its docstring (all drawn per
participant from a `numpy.random.Generator` seeded with (seed, participant index), so a participant does
the same in any study size):

* `habits`: who the participants are -- placement style, tool habits, hand and eye (`draw_participant`).
* `hand_motion`: the weld motion a person means to make and what the 100 Hz tracker records of it.
* `placed_object_maps`: the map updated for the object at each placement, once per placement.
* `attempt`: the study's setting and one attempt (fit, reproduce, verdict and reason).
* `unguided`, `guided` (with `guided_screen`, what the GUI shows): the two behaviours, attempt by attempt.
* `records`, `report`: what is recorded per attempt and condition; study.json, the table and the plots.
* `run`: `run_user_study`, the participants one by one, unguided then guided.

What the model shows beyond the paper: guided failures come from (a) running out of patience with red
still on the path, and (b) a clear screen that is wrong for the tool actually held -- a pitch adjusted
until the voxels clear can stop near the edge of the GUI's 25-degree orientation cone, where the class of
the nearest grid orientation does not hold for the tool (the paper's remark that poses must stay close
to the nominal orientations for the guidance to be unambiguous).
"""

from glfd_drake.experiments.user_study.attempt import _Study as _Study
from glfd_drake.experiments.user_study.habits import Participant, draw_participant
from glfd_drake.experiments.user_study.habits import _Technique as _Technique
from glfd_drake.experiments.user_study.hand_motion import TRACKER_RATE_HZ
from glfd_drake.experiments.user_study.hand_motion import _demonstrate as _demonstrate
from glfd_drake.experiments.user_study.hand_motion import _planned_motion as _planned_motion
from glfd_drake.experiments.user_study.records import AttemptRecord, ConditionResult
from glfd_drake.experiments.user_study.report import CONDITIONS, StudyResult
from glfd_drake.experiments.user_study.run import DEFAULT_OBJECT_SIZE, DEFAULT_SEAM, run_user_study

__all__ = [
    "AttemptRecord",
    "CONDITIONS",
    "ConditionResult",
    "DEFAULT_OBJECT_SIZE",
    "DEFAULT_SEAM",
    "Participant",
    "StudyResult",
    "TRACKER_RATE_HZ",
    "draw_participant",
    "run_user_study",
]
