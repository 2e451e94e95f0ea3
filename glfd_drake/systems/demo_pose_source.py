"""The demonstration pose sources under their first name: a re-export of `glfd_drake.systems.pose_sources`.

The sources, the recorder, the UDP wire format and sender and the Sawyer joint CSV live in the package
`glfd_drake.systems.pose_sources` (one module each); the Sawyer model builder lives in
`glfd_drake.sawyer_model`. This module keeps ``from glfd_drake.systems.demo_pose_source import ...`` working
for scripts and notebooks written against it; new code imports from the new homes.
"""

from glfd_drake import sawyer_model
from glfd_drake.sawyer_model import *  # noqa: F403 (re-export: every public name of the new homes)
from glfd_drake.systems import pose_sources
from glfd_drake.systems.pose_sources import *  # noqa: F403

__all__ = [*pose_sources.__all__, *sawyer_model.__all__]
