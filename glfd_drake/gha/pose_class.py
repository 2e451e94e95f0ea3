"""Why a task-space pose is or is not in R*: the class codes stored in maps and shown in the GUI."""

from enum import IntEnum


class PoseClass(IntEnum):
    """Class of a task-space pose; the integer values are the `pose_class` codes of the map file."""

    REPRODUCIBLE = 0  # in R*
    UNREACHABLE = 1  # no IK solution at all
    COLLISION = 2  # IK solutions exist, every one collides
    LARGE_CONFIGURATION_CHANGE = 3  # collision-free IK exists, but not connected to R* within epsilon

    @property
    def reason(self) -> str:
        """Words for the GUI, the CLI and reports (snake_case, as in reproduction reports)."""
        return self.name.lower()
