"""Demonstration pose sources: the demonstrated tool pose X_WT as a Drake system, from any of four sources.

A guided demonstration needs the pose of the hand-held tool's TCP in the world at every instant, wherever it
comes from. `DemoPoseSource` (`base`) is the one LeafSystem type that provides it; it is built through one
factory per source, each source in its own module:

- `DemoPoseSource.replay(demo)` (`replay_pose_source`): a recorded `Demonstration` (CSV/NPZ path or object)
  sampled at the context time (linear position, slerp orientation).
- `DemoPoseSource.sawyer(path)` (`sawyer_pose_source`): a Sawyer joint trajectory CSV (`t,q0,...,q6`,
  `sawyer_trajectory_csv`) through the Sawyer MultibodyPlant's forward kinematics (`glfd_drake.sawyer_model`)
  to the `tcp` frame of the weld tool held in its `right_hand` (kinaesthetic teaching on the demonstration
  robot, as in the paper's validation experiment).
- `DemoPoseSource.teleop(meshcat)` (`teleop_pose_source`): interactive pose from Drake's Meshcat: sliders,
  keyboard, gamepad.
- `DemoPoseSource.udp(port)` (`udp_pose_source`): a live tracker stream (VICON/OptiTrack bridge) of datagrams
  on a UDP socket, in the wire format of `udp_datagrams`; `UdpPoseSender` (`udp_pose_sender`) sends them.

Output ports (every source):

- ``X_WT`` (abstract `RigidTransform`): pose of the tool TCP T in the world W. When there is no valid sample
  it holds the last valid pose (or the first/initial pose before any), so visualisers never jump to identity.
- ``valid`` (1-vector, 1.0 = valid, 0.0 = not): a vector rather than an abstract bool so it can be logged with
  `LogVectorOutput` and read with ``port.Eval(context)[0]``.
- ``t_sample`` (1-vector): the source's timestamp of the sample on ``X_WT`` in seconds: demonstration time for
  ``replay``/``sawyer``, the simulator time of the last slider read for ``teleop``, the tracker's own timestamp
  for ``udp``. `DemoRecorder` (`demo_recorder`) uses it to record each sample once, with the source's clock.

Source-specific output ports: ``sawyer_positions`` (7-vector, Sawyer joint angles, so a diagram can draw the
Sawyer) on the ``sawyer`` source; ``packet_counters`` (6-vector, see `UdpPacketCounters`) on the ``udp`` source.

Time and pacing: the ``replay`` and ``sawyer`` sources are pure functions of the context time (simulated time).
To play a demonstration in real time, run the Simulator with ``simulator.set_target_realtime_rate(1.0)``;
any other rate replays faster or slower with identical samples. The ``teleop`` and ``udp`` sources read the
outside world in periodic events, so they should run with a realtime rate of 1.
"""

from glfd_drake.systems.pose_sources.base import DemoPoseSource, PoseSample
from glfd_drake.systems.pose_sources.demo_recorder import AddDemoRecorder, DemoRecorder
from glfd_drake.systems.pose_sources.replay_pose_source import ReplayPoseSource
from glfd_drake.systems.pose_sources.sawyer_pose_source import SawyerPoseSource
from glfd_drake.systems.pose_sources.sawyer_trajectory_csv import (
    SawyerTrajectory,
    read_sawyer_trajectory_csv,
    read_sawyer_trajectory_file,
    write_sawyer_trajectory_csv,
)
from glfd_drake.systems.pose_sources.teleop_pose_source import TeleopPoseSource
from glfd_drake.systems.pose_sources.udp_datagrams import (
    UDP_BINARY_MAGIC,
    encode_udp_ascii,
    encode_udp_binary,
    parse_udp_datagram,
)
from glfd_drake.systems.pose_sources.udp_pose_sender import UdpPoseSender
from glfd_drake.systems.pose_sources.udp_pose_source import UdpPacketCounters, UdpPoseSource

__all__ = [
    "PoseSample",
    "DemoPoseSource",
    "ReplayPoseSource",
    "SawyerPoseSource",
    "TeleopPoseSource",
    "UdpPoseSource",
    "UdpPacketCounters",
    "UdpPoseSender",
    "UDP_BINARY_MAGIC",
    "encode_udp_ascii",
    "encode_udp_binary",
    "parse_udp_datagram",
    "SawyerTrajectory",
    "read_sawyer_trajectory_csv",
    "read_sawyer_trajectory_file",
    "write_sawyer_trajectory_csv",
    "DemoRecorder",
    "AddDemoRecorder",
]
