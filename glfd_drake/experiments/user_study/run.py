"""Runs the simulated study: the participants one by one, unguided then guided, into a `StudyResult`.

The task: a box (default 0.3 x 0.15 x 0.1 m) whose marked seam is the top edge of its -y face
(`DEFAULT_SEAM`, object frame at the bottom-face centre as in `glfd guide --object`).
"""

from __future__ import annotations

import os
import time

import numpy as np
from pydrake.geometry import Box

from glfd_drake.errors import GlfdInputError
from glfd_drake.experiments.placement import Seam
from glfd_drake.experiments.user_study.attempt import _Study
from glfd_drake.experiments.user_study.guided import GuidedEyes
from glfd_drake.experiments.user_study.habits import draw_participant
from glfd_drake.experiments.user_study.hand_motion import TRACKER_RATE_HZ
from glfd_drake.experiments.user_study.records import _summarise
from glfd_drake.experiments.user_study.report import StudyResult
from glfd_drake.experiments.user_study.search import run_condition
from glfd_drake.experiments.user_study.unguided import UnguidedEyes
from glfd_drake.gha.region import GhaMap

DEFAULT_OBJECT_SIZE = (0.3, 0.15, 0.1)
#: The marked edge: the top edge of the box's -y face, in the object frame (bottom-face centre).
DEFAULT_SEAM = Seam((-0.15, -0.075, 0.1), (0.15, -0.075, 0.1))


def _resolve_map(gha_map_or_scenario, progress):
    """The map itself, loaded from a .npz path, or built for a scenario (see `run_user_study`)."""
    if isinstance(gha_map_or_scenario, GhaMap):
        return gha_map_or_scenario
    if isinstance(gha_map_or_scenario, (str, os.PathLike)) and str(gha_map_or_scenario).endswith(".npz"):
        return GhaMap.load(gha_map_or_scenario)
    return GhaMap.build(gha_map_or_scenario, progress=progress)


def run_user_study(
    gha_map_or_scenario,
    participants: int = 9,
    seed: int = 0,
    out_dir=None,
    *,
    attempts: int = 3,
    object_size=DEFAULT_OBJECT_SIZE,
    seam: Seam = DEFAULT_SEAM,
    kernels: int = 50,
    require_inside_region: bool = False,
    reproduction_dt: float = 0.02,
    smoothing_hz: float = 5.0,
    progress: bool = False,
) -> StudyResult:
    """Runs the simulated mock-weld study, unguided then guided, for `participants` synthetic people.

    Args:
        gha_map_or_scenario: a `GhaMap` (with its scenario), a map .npz path, or a Scenario / scenario
            YAML path / None (the default scene) whose map is built first.
        participants: number of synthetic participants.
        seed: seed of everything random (participant i draws from Generator((seed, i, condition))).
        out_dir: when given, study.json and the plots are written there.
        attempts: attempts per condition.
        object_size: the box (LX, LY, LZ), m.
        seam: the marked edge in the object frame.
        kernels: CDMP kernels per channel.
        require_inside_region: count samples outside R* as failures (default False: judge the motion).
        reproduction_dt: sample period (s) of the CDMP rollout that is reproduced (50 Hz: a weld moves
            at most 6 cm/s, so samples stay about 1 mm apart).
        smoothing_hz: cutoff of the zero-phase low-pass applied to the tracker data before the CDMP fit
            (removes tremor and tracker noise, keeps the hand's motion).
        progress: print a line per participant.

    Returns:
        The `StudyResult` (its `files` name what was written).
    """
    if participants < 1:
        raise GlfdInputError(f"--participants must be at least 1, got {participants}")
    if attempts < 1:
        raise GlfdInputError(f"attempts must be at least 1, got {attempts}")
    start = time.perf_counter()
    gha_map = _resolve_map(gha_map_or_scenario, progress)
    if gha_map.scenario is None:
        raise GlfdInputError("the user study needs the map's scenario (load the map with its scenario)")
    shape = Box(*[float(v) for v in object_size])
    study = _Study(gha_map, shape, seam, attempts, kernels, require_inside_region, reproduction_dt, seed, smoothing_hz)
    people, unguided, guided = [], [], []
    for index in range(participants):
        participant = draw_participant(
            np.random.default_rng([int(seed), index]), index, study.workbench, study.tool_axis_O
        )
        people.append(participant)
        unguided_records = run_condition(study, participant, UnguidedEyes())
        success = next((r for r in unguided_records if r.reproducible), None)
        guided_records = run_condition(
            study, participant, GuidedEyes(), avoid=None if success is None else (success.x, success.y)
        )
        unguided.append(unguided_records)
        guided.append(guided_records)
        if progress:
            print(
                f"participant {index}: unguided {[r.reason or 'ok' for r in unguided_records]}, guided "
                f"{[r.reason or 'ok' for r in guided_records]} ({time.perf_counter() - start:.1f} s, "
                f"{study.maps.num_updates} object updates)",
                flush=True,
            )
    settings = dict(
        attempts=attempts,
        object_size=[float(v) for v in object_size],
        seam=[seam.p_OS_start.tolist(), seam.p_OS_end.tolist()],
        kernels=kernels,
        reproduction_dt=float(reproduction_dt),
        smoothing_hz=float(smoothing_hz),
        require_inside_region=require_inside_region,
        tracker_rate_hz=TRACKER_RATE_HZ,
        map_scenario=gha_map.metadata.get("scenario_path"),
        map_scenario_hash=gha_map.metadata.get("scenario_hash"),
        map_grid_resolution=gha_map.grid_resolution,
        map_poses=int(gha_map.num_poses),
    )
    result = StudyResult(
        participants=participants,
        seed=int(seed),
        conditions={
            "unguided": _summarise("unguided", unguided, attempts),
            "guided": _summarise("guided", guided, attempts),
        },
        participant_traits=people,
        settings=settings,
    )
    result.object_updates = study.maps.num_updates
    result.object_update_seconds = study.maps.update_seconds
    if out_dir is not None:
        result.write(out_dir)
    result.seconds = time.perf_counter() - start
    return result
