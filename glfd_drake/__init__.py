"""glfd_drake: guided learning from demonstration for robust transfer onto a 6-DOF UR5, on Drake."""

from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _version

try:
    __version__ = _version("glfd_drake")
except PackageNotFoundError:  # running from a checkout that was never installed
    __version__ = "0.1.0"
