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
* `attempt`: the study's setting, one attempt (fit, reproduce, verdict and reason) and one rehearsal (what
  the GUI's verdict shows along a tracked motion, `guidance_verdict.judge_demonstration`).
* `search`: the one search procedure both conditions follow (try a plan, read what you see, change the grip
  or move the box by one rule, up to the person's patience).
* `unguided`, `guided` (with `guided_screen`, the voxels the GUI shows): what each condition sees -- the
  only difference between them.
* `records`, `report`: what is recorded per attempt and condition; study.json, the table, the plots, and
  the summary over several seeds.
* `run`: `run_user_study`, the participants one by one, unguided then guided.

Both conditions start from the same placement draw and the same grip; a guided person's information is
exactly what the GUI shows (the voxels, the tool's exact status, the live reproduction preview), read with
their perception error; the unguided person only learns the reproduction's failure reason after welding.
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
