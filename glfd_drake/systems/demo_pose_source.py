"""DemoPoseSource: the demonstrated tool pose X_WT as a Drake system, from any of four sources.

A guided demonstration needs the pose of the hand-held tool's TCP in the world at every instant, wherever it
comes from. `DemoPoseSource` is the one LeafSystem type that provides it; it is built through one factory per
source:

- `DemoPoseSource.replay(demo)`: a recorded `Demonstration` (CSV/NPZ path or object) sampled at the context
  time (linear position, slerp orientation).
- `DemoPoseSource.sawyer(path)`: a Sawyer joint trajectory CSV (`t,q0,...,q6`) through the Sawyer
  MultibodyPlant's forward kinematics to the `tcp` frame of the weld tool held in its `right_hand`
  (kinaesthetic teaching on the demonstration robot, as in the paper's validation experiment).
- `DemoPoseSource.teleop(meshcat)`: interactive pose from Drake's Meshcat: sliders, keyboard, gamepad.
- `DemoPoseSource.udp(port)`: a live tracker stream (VICON/OptiTrack bridge) of datagrams on a UDP socket.

Output ports (every source):

- ``X_WT`` (abstract `RigidTransform`): pose of the tool TCP T in the world W. When there is no valid sample
  it holds the last valid pose (or the first/initial pose before any), so visualisers never jump to identity.
- ``valid`` (1-vector, 1.0 = valid, 0.0 = not): a vector rather than an abstract bool so it can be logged with
  `LogVectorOutput` and read with ``port.Eval(context)[0]``.
- ``t_sample`` (1-vector): the source's timestamp of the sample on ``X_WT`` in seconds: demonstration time for
  ``replay``/``sawyer``, the simulator time of the last slider read for ``teleop``, the tracker's own timestamp
  for ``udp``. `DemoRecorder` uses it to record each sample once, with the source's clock.

Source-specific output ports: ``sawyer_positions`` (7-vector, Sawyer joint angles, so a diagram can draw the
Sawyer) on the ``sawyer`` source; ``packet_counters`` (5-vector, see `UdpPacketCounters`) on the ``udp`` source.

Time and pacing: the ``replay`` and ``sawyer`` sources are pure functions of the context time (simulated time).
To play a demonstration in real time, run the Simulator with ``simulator.set_target_realtime_rate(1.0)``;
any other rate replays faster or slower with identical samples. The ``teleop`` and ``udp`` sources read the
outside world in periodic events, so they should run with a realtime rate of 1.

UDP datagram format (one datagram = one sample, little or no framing needed):

- ASCII: ``t,x,y,z,qw,qx,qy,qz`` with an optional trailing newline (``\\n`` or ``\\r\\n``); decimal floats.
  Example: ``12.3400,0.5,0.1,0.3,1,0,0,0\\n``.
- Binary: the 4-byte magic ``b"GLP1"`` followed by 8 little-endian float64 in the same order
  (``struct.pack("<4s8d", b"GLP1", t, x, y, z, qw, qx, qy, qz)``, 68 bytes).

``t`` is the tracker's timestamp in seconds (any epoch, strictly increasing), ``x,y,z`` the position in metres
and ``qw,qx,qy,qz`` the orientation as a unit quaternion, all of the tracked body B in the stream's frame S
(both default to the world frame and the tool TCP; pass ``X_WS`` and ``X_BT`` to calibrate). A quaternion whose
norm is off by more than 1e-3 is malformed (trackers send unit quaternions; a badly scaled one means a broken
bridge); a valid one is renormalised. Each datagram is classified, in arrival order, as accepted, malformed
(wrong size/magic, not 8 finite numbers, bad quaternion) or stale (timestamp not after the last accepted one); a
malformed or stale datagram makes ``valid`` false until the next accepted one, and so does silence for longer
than ``timeout`` seconds of wall-clock time. Nothing a sender does can raise inside the diagram.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import socket
import struct
import time
from pathlib import Path

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import EventStatus, LeafSystem, ValueProducer

from glfd_drake.atomic_files import write_text_atomically
from glfd_drake.errors import GlfdInputError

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
    "read_sawyer_trajectory_csv",
    "write_sawyer_trajectory_csv",
    "build_sawyer_plant",
    "AddSawyerWithTool",
    "SAWYER_BASE_BESIDE_WORKBENCH",
    "DemoRecorder",
    "AddDemoRecorder",
]

SAWYER_NUM_JOINTS = 7
UDP_BINARY_MAGIC = b"GLP1"
_UDP_BINARY_FORMAT = "<4s8d"
_UDP_BINARY_SIZE = struct.calcsize(_UDP_BINARY_FORMAT)  # 68 bytes
_UDP_MAX_DATAGRAM = 4096
_QUATERNION_NORM_TOLERANCE = 1e-3
_CLOCK_SLACK = 1e-9  # s


@dataclasses.dataclass(frozen=True)
class PoseSample:
    """One sample of the demonstrated tool pose, as every source produces it.

    Attributes:
        X_WT: pose of the tool TCP in the world (held at the last valid pose while invalid).
        valid: whether X_WT is a fresh, trustworthy sample at this instant.
        t_sample: the source's timestamp of X_WT in seconds.
    """

    X_WT: RigidTransform
    valid: bool
    t_sample: float


def _rigid_transform_from_pq(p, q_wxyz) -> RigidTransform:
    q = np.asarray(q_wxyz, dtype=float)
    q = q / np.linalg.norm(q)
    return RigidTransform(Quaternion(q[0], q[1], q[2], q[3]), np.asarray(p, dtype=float))


def _slerp_wxyz(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """Spherical linear interpolation of unit quaternions (w, x, y, z) along the shorter arc."""
    dot = float(np.dot(q0, q1))
    if dot < 0.0:  # q and -q are the same rotation: take the short way round
        q1 = -q1
        dot = -dot
    if dot > 0.9995:  # nearly parallel: normalised lerp is exact to ~1e-7 rad and avoids 0/0
        q = q0 + s * (q1 - q0)
        return q / np.linalg.norm(q)
    theta = math.acos(min(dot, 1.0))
    sin_theta = math.sin(theta)
    return (math.sin((1.0 - s) * theta) * q0 + math.sin(s * theta) * q1) / sin_theta


class DemoPoseSource(LeafSystem):
    """Base of the four demonstration pose sources; build one with a factory classmethod.

    Subclasses fill one cached `PoseSample` per context (``_CalcPoseSample``); the common output ports
    ``X_WT``, ``valid`` and ``t_sample`` read it, so each source computes its sample once per context change.
    """

    def __init__(self, sample_prerequisites):
        super().__init__()
        self._sample_cache = self.DeclareCacheEntry(
            "pose_sample",
            ValueProducer(allocate=lambda: AbstractValue.Make(
                PoseSample(RigidTransform(), False, 0.0)),
                calc=self._CalcPoseSampleValue),
            prerequisites_of_calc=set(sample_prerequisites))
        sample_ticket = {self._sample_cache.ticket()}
        self._X_WT_port = self.DeclareAbstractOutputPort(
            "X_WT", lambda: AbstractValue.Make(RigidTransform()), self._CalcX_WT,
            prerequisites_of_calc=sample_ticket)
        self._valid_port = self.DeclareVectorOutputPort(
            "valid", 1, self._CalcValid, prerequisites_of_calc=sample_ticket)
        self._t_sample_port = self.DeclareVectorOutputPort(
            "t_sample", 1, self._CalcTSample, prerequisites_of_calc=sample_ticket)

    # ---- factories -------------------------------------------------------------------------------------
    @classmethod
    def replay(cls, demo, start_time: float | None = None) -> "ReplayPoseSource":
        """A recorded demonstration sampled at the context time. See `ReplayPoseSource`."""
        return ReplayPoseSource(demo, start_time=start_time)

    @classmethod
    def sawyer(cls, trajectory, X_W_SawyerBase=None, start_time: float | None = None,
               **kwargs) -> "SawyerPoseSource":
        """A Sawyer joint trajectory CSV through the Sawyer's FK. See `SawyerPoseSource`."""
        return SawyerPoseSource(trajectory, X_W_SawyerBase=X_W_SawyerBase, start_time=start_time, **kwargs)

    @classmethod
    def teleop(cls, meshcat, X_WT_initial=None, **kwargs) -> "TeleopPoseSource":
        """An interactive pose from Meshcat sliders, keyboard and gamepad. See `TeleopPoseSource`."""
        return TeleopPoseSource(meshcat, X_WT_initial=X_WT_initial, **kwargs)

    @classmethod
    def udp(cls, port: int = 0, host: str = "127.0.0.1", **kwargs) -> "UdpPoseSource":
        """A live tracker stream on a UDP socket. See `UdpPoseSource`."""
        return UdpPoseSource(port=port, host=host, **kwargs)

    @classmethod
    def from_spec(cls, spec: str, meshcat=None, **kwargs) -> "DemoPoseSource":
        """Builds a source from a CLI string ``replay:FILE``, ``sawyer:FILE``, ``teleop`` or ``udp:PORT``.

        Args:
            spec: the source specification (``udp`` alone binds an ephemeral port).
            meshcat: the Meshcat instance, required by ``teleop``.
            **kwargs: passed to the factory.

        Returns:
            The source.

        Raises:
            GlfdInputError: on an unknown kind, a missing file or a bad port.
        """
        kind, _, argument = spec.partition(":")
        kind = kind.strip().lower()
        if kind in ("replay", "sawyer"):
            if not argument:
                raise GlfdInputError(f"--source {spec!r}: '{kind}' needs a file, e.g. {kind}:demo.csv")
            if not Path(argument).is_file():
                raise GlfdInputError(f"--source {spec!r}: file {argument!r} does not exist")
            return cls.replay(argument, **kwargs) if kind == "replay" else cls.sawyer(argument, **kwargs)
        if kind == "teleop":
            if meshcat is None:
                raise GlfdInputError(f"--source {spec!r}: teleop needs a Meshcat instance")
            return cls.teleop(meshcat, **kwargs)
        if kind == "udp":
            try:
                port = int(argument) if argument else 0
            except ValueError:
                raise GlfdInputError(f"--source {spec!r}: port {argument!r} is not an integer") from None
            if not 0 <= port <= 65535:
                raise GlfdInputError(f"--source {spec!r}: port {port} is outside 0..65535")
            return cls.udp(port=port, **kwargs)
        raise GlfdInputError(
            f"--source {spec!r}: unknown source {kind!r} (use replay:FILE, sawyer:FILE, teleop or udp:PORT)")

    # ---- common interface ------------------------------------------------------------------------------
    def get_X_WT_output_port(self):
        return self._X_WT_port

    def get_valid_output_port(self):
        return self._valid_port

    def get_t_sample_output_port(self):
        return self._t_sample_port

    def EvalPoseSample(self, context) -> PoseSample:
        """The current sample (pose, validity, timestamp) in this system's context."""
        return self._sample_cache.Eval(context)

    def end_time(self) -> float | None:
        """Simulator time after which the source has nothing more to say, or None for a live source."""
        return None

    def _CalcPoseSampleValue(self, context, abstract_value):
        abstract_value.set_value(self._CalcPoseSample(context))

    def _CalcPoseSample(self, context) -> PoseSample:
        raise NotImplementedError

    def _CalcX_WT(self, context, output):
        output.set_value(self.EvalPoseSample(context).X_WT)

    def _CalcValid(self, context, output):
        output.SetAtIndex(0, 1.0 if self.EvalPoseSample(context).valid else 0.0)

    def _CalcTSample(self, context, output):
        output.SetAtIndex(0, self.EvalPoseSample(context).t_sample)


def _load_demonstration(demo):
    from glfd_drake.demo import Demonstration

    if isinstance(demo, (str, os.PathLike)):
        path = Path(demo)
        if not path.is_file():
            raise GlfdInputError(f"demonstration file {str(path)!r} does not exist")
        return Demonstration.load(path)
    return demo


class _TimedSamples:
    """Samples on a strictly increasing time grid, located by the context time shifted by an offset.

    The shared clock of `ReplayPoseSource` and `SawyerPoseSource`: sample time tau = t - start_time + t0, so
    the first sample plays at simulator time `start_time` (default t0: the source's clock is the simulator's).
    """

    def __init__(self, t: np.ndarray, start_time: float | None):
        self.t = np.asarray(t, dtype=float)
        self.start_time = float(self.t[0]) if start_time is None else float(start_time)

    def locate(self, context_time: float):
        """Returns (tau, i, s, valid): sample time, segment index, fraction in [0,1], tau within [t0,tN]."""
        t = self.t
        tau = context_time - self.start_time + t[0]
        # A nanosecond of slack: event times such as 30 * 0.1 land an ulp past the sample time they mean.
        valid = bool(t[0] - _CLOCK_SLACK <= tau <= t[-1] + _CLOCK_SLACK)
        if len(t) == 1 or tau <= t[0]:
            return tau, 0, 0.0, valid
        if tau >= t[-1]:
            return tau, len(t) - 2, 1.0, valid
        i = int(np.searchsorted(t, tau, side="right")) - 1
        s = (tau - t[i]) / (t[i + 1] - t[i])
        return tau, i, float(s), valid

    def end_time(self) -> float:
        return self.start_time + float(self.t[-1] - self.t[0])


class ReplayPoseSource(DemoPoseSource):
    """Replays a recorded demonstration: X_WT at the context time, interpolated between samples.

    Position is interpolated linearly and orientation by slerp between the two samples around the sample time
    tau = t - start_time + t0. Before the first sample the first pose is held, after the last the last pose is
    held, and ``valid`` is false outside [t0, tN] (with 1 ns of slack for floating-point event times);
    ``t_sample`` is tau clamped to [t0, tN].
    """

    def __init__(self, demo, start_time: float | None = None):
        """
        Args:
            demo: a `glfd_drake.demo.Demonstration`, or the path of its CSV (``t,x,y,z,qw,qx,qy,qz``) or NPZ.
            start_time: simulator time at which the first sample plays (default: the demonstration's own
                first timestamp, so the demonstration clock is the simulator clock).
        """
        self._demo = _load_demonstration(demo)
        self._p = np.asarray(self._demo.p, dtype=float).reshape(-1, 3)
        q = np.asarray(self._demo.q, dtype=float).reshape(-1, 4)
        self._q = q / np.linalg.norm(q, axis=1, keepdims=True)
        self._clock = _TimedSamples(self._demo.t, start_time)
        super().__init__([self.time_ticket()])
        self.set_name("demo_pose_source_replay")

    @property
    def demonstration(self):
        """The demonstration being replayed."""
        return self._demo

    def end_time(self) -> float:
        return self._clock.end_time()

    def _CalcPoseSample(self, context) -> PoseSample:
        tau, i, s, valid = self._clock.locate(context.get_time())
        if len(self._clock.t) == 1:
            p, q = self._p[0], self._q[0]
        else:
            p = (1.0 - s) * self._p[i] + s * self._p[i + 1]
            q = _slerp_wxyz(self._q[i], self._q[i + 1], s)
        t = self._clock.t
        return PoseSample(_rigid_transform_from_pq(p, q), valid, float(min(max(tau, t[0]), t[-1])))


# ---- Sawyer ----------------------------------------------------------------------------------------------

def read_sawyer_trajectory_csv(path) -> tuple[np.ndarray, np.ndarray]:
    """Reads a Sawyer joint trajectory CSV with header ``t,q0,q1,q2,q3,q4,q5,q6`` (seconds, radians).

    Args:
        path: the CSV file.

    Returns:
        (t (N,), q (N, 7)), t strictly increasing.

    Raises:
        GlfdInputError: naming the file and line of a wrong header, a wrong number of fields, a value that is
            not a finite number, or a time that does not increase.
    """
    path = Path(path)
    expected = ["t"] + [f"q{j}" for j in range(SAWYER_NUM_JOINTS)]
    try:
        text = path.read_text()
    except OSError as error:
        raise GlfdInputError(f"{path}: cannot read Sawyer trajectory: {error.strerror}") from None
    rows = list(csv.reader(text.splitlines()))
    header_line = next((n for n, row in enumerate(rows) if any(f.strip() for f in row)), None)
    if header_line is None:
        raise GlfdInputError(f"{path}: empty file; expected header {','.join(expected)}")
    header = [f.strip() for f in rows[header_line]]
    if header != expected:
        raise GlfdInputError(
            f"{path}:{header_line + 1}: header is {','.join(header)!r}; expected {','.join(expected)!r}")
    times, positions = [], []
    for n in range(header_line + 1, len(rows)):
        row = rows[n]
        if not any(f.strip() for f in row):
            continue
        if len(row) != len(expected):
            raise GlfdInputError(
                f"{path}:{n + 1}: {len(row)} fields; expected {len(expected)} ({','.join(expected)})")
        values = []
        for name, field in zip(expected, row):
            try:
                value = float(field)
            except ValueError:
                raise GlfdInputError(f"{path}:{n + 1}: {name} = {field.strip()!r} is not a number") from None
            if not math.isfinite(value):
                raise GlfdInputError(f"{path}:{n + 1}: {name} = {field.strip()!r} is not finite")
            values.append(value)
        if times and not values[0] > times[-1]:
            raise GlfdInputError(
                f"{path}:{n + 1}: t = {values[0]!r} does not increase (previous t = {times[-1]!r})")
        times.append(values[0])
        positions.append(values[1:])
    if not times:
        raise GlfdInputError(f"{path}: no samples after the header")
    return np.asarray(times), np.asarray(positions).reshape(-1, SAWYER_NUM_JOINTS)


def write_sawyer_trajectory_csv(path, t, q) -> Path:
    """Writes a Sawyer joint trajectory CSV (header ``t,q0,...,q6``) atomically, readable by
    `read_sawyer_trajectory_csv` with the same values (17 significant digits).

    Args:
        path: destination file.
        t: (N,) strictly increasing times, s.
        q: (N, 7) joint angles, rad.

    Returns:
        The path written.
    """
    path = Path(path)
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float).reshape(len(t), SAWYER_NUM_JOINTS)
    lines = ["t," + ",".join(f"q{j}" for j in range(SAWYER_NUM_JOINTS))]
    lines += [",".join(f"{v:.17g}" for v in row) for row in np.column_stack([t, q])]
    return write_text_atomically(path, "\n".join(lines) + "\n")


def _models_dir() -> Path:
    """The directory package://glfd_drake/ resolves to (`glfd_drake.scenario.models_directory`)."""
    from glfd_drake.scenario import models_directory
    return models_directory()


def _make_package_map():
    from glfd_drake.scenario import glfd_package_map
    return glfd_package_map()


SAWYER_BASE_BESIDE_WORKBENCH = RigidTransform(RollPitchYaw(0.0, 0.0, math.pi / 2), [0.45, -0.55, 0.0])
"""A Sawyer base pose for the default workbench scene: beside the table's -y edge at table-top height,
facing across it (+y), like the paper's validation setup (the UR5 stands at the world origin). From here the
Sawyer reaches, tool pointing down, 14 of the 18 corner and mid-edge points of the default task space (checked
with Drake's InverseKinematics); the far (+y) edge is out of its reach at the top and far corners."""


def AddSawyerWithTool(plant, X_W_SawyerBase=None, sawyer_urdf=None, weld_tool_sdf=None, X_HandTool=None):
    """Adds the Sawyer, welded to the world, holding the weld tool at ``right_hand``, to an unfinalized plant.

    Use it on the plant of a diagram's SceneGraph to draw the Sawyer from the ``sawyer_positions`` output of
    a `SawyerPoseSource` built with the same arguments (e.g. through `MultibodyPositionToGeometryPose`).

    Args:
        plant: an unfinalized MultibodyPlant (it may already hold the UR5 scene and its own weld tool).
        X_W_SawyerBase: pose of the Sawyer's root link (``base``) in the world (RigidTransform or (4,4));
            identity if None. Lets the Sawyer stand beside the workbench (`SAWYER_BASE_BESIDE_WORKBENCH`).
        sawyer_urdf: the Sawyer URDF (default models/sawyer/sawyer.urdf, parsed with the package map of
            `glfd_drake.scenario`).
        weld_tool_sdf: the weld tool model (default models/tools/weld_tool.sdf).
        X_HandTool: pose of the tool's mounting frame ``body`` in the Sawyer's ``right_hand`` frame
            (identity if None: the mounting face on the flange, tool z along the hand's z).

    Returns:
        (sawyer_instance, tool_instance), named ``sawyer`` and ``sawyer_weld_tool``; the TCP is the tool
        instance's frame ``tcp``.
    """
    from pydrake.multibody.parsing import Parser

    sawyer_urdf = Path(sawyer_urdf) if sawyer_urdf is not None else _models_dir() / "sawyer" / "sawyer.urdf"
    weld_tool_sdf = (Path(weld_tool_sdf) if weld_tool_sdf is not None
                     else _models_dir() / "tools" / "weld_tool.sdf")
    for model_path in (sawyer_urdf, weld_tool_sdf):
        if not model_path.is_file():
            raise GlfdInputError(f"model file {str(model_path)!r} does not exist")
    parser = Parser(plant)
    parser.package_map().AddMap(_make_package_map())
    parser.SetAutoRenaming(True)  # the plant may already hold a `weld_tool` (the UR5's)
    (sawyer_instance,) = parser.AddModels(str(sawyer_urdf))
    if plant.GetModelInstanceName(sawyer_instance) != "sawyer":
        plant.RenameModelInstance(sawyer_instance, "sawyer")
    (tool_instance,) = parser.AddModels(str(weld_tool_sdf))
    plant.RenameModelInstance(tool_instance, "sawyer_weld_tool")
    base_body = (plant.GetBodyByName("base", sawyer_instance) if plant.HasBodyNamed("base", sawyer_instance)
                 else plant.get_body(plant.GetBodyIndices(sawyer_instance)[0]))
    plant.WeldFrames(plant.world_frame(), base_body.body_frame(), _as_rigid_transform(X_W_SawyerBase))
    plant.WeldFrames(plant.GetFrameByName("right_hand", sawyer_instance),
                     plant.GetFrameByName("body", tool_instance), _as_rigid_transform(X_HandTool))
    return sawyer_instance, tool_instance


def build_sawyer_plant(X_W_SawyerBase=None, sawyer_urdf=None, weld_tool_sdf=None, X_HandTool=None):
    """Builds a finalized MultibodyPlant of the Sawyer holding the weld tool (see `AddSawyerWithTool`).

    Returns:
        (plant, sawyer_instance, tool_instance, tcp_frame).

    Raises:
        GlfdInputError: when a model file is missing or the Sawyer does not have 7 joints.
    """
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(time_step=0.0)
    sawyer_instance, tool_instance = AddSawyerWithTool(plant, X_W_SawyerBase, sawyer_urdf, weld_tool_sdf,
                                                       X_HandTool)
    plant.Finalize()
    if plant.num_positions() != SAWYER_NUM_JOINTS:
        raise GlfdInputError(f"the Sawyer and tool have {plant.num_positions()} positions; expected "
                             f"{SAWYER_NUM_JOINTS} revolute joints")
    return plant, sawyer_instance, tool_instance, plant.GetFrameByName("tcp", tool_instance)


def _as_rigid_transform(X) -> RigidTransform:
    if X is None:
        return RigidTransform()
    if isinstance(X, RigidTransform):
        return X
    return RigidTransform(np.asarray(X, dtype=float))


class SawyerPoseSource(DemoPoseSource):
    """Kinaesthetic teaching on the Sawyer: a joint trajectory through the Sawyer's forward kinematics.

    The joint positions are interpolated linearly in joint space at the sample time (the same clock as
    `ReplayPoseSource`) and mapped through the Sawyer MultibodyPlant (models/sawyer/sawyer.urdf, the weld tool
    welded at ``right_hand``) to the pose of the tool's ``tcp`` frame in the world. The plant and its context
    are built once in the constructor. ``sawyer_positions`` outputs the interpolated joint angles.
    """

    def __init__(self, trajectory, X_W_SawyerBase=None, start_time: float | None = None,
                 sawyer_urdf=None, weld_tool_sdf=None, X_HandTool=None,
                 joint_limit_tolerance: float = 1e-6):
        """
        Args:
            trajectory: the CSV path (``t,q0,...,q6``) or a tuple (t (N,), q (N,7)).
            X_W_SawyerBase: pose of the Sawyer base in the world (RigidTransform or (4,4); identity if None).
            start_time: simulator time at which the first sample plays (default: the trajectory's t0).
            sawyer_urdf: Sawyer URDF override (default models/sawyer/sawyer.urdf).
            weld_tool_sdf: weld tool model override (default models/tools/weld_tool.sdf).
            X_HandTool: pose of the tool's mounting frame in ``right_hand`` (identity if None).
            joint_limit_tolerance: how far (rad) a sample may exceed the URDF's joint limits.

        Raises:
            GlfdInputError: on a malformed CSV (file and line) or a sample outside the joint limits.
        """
        source_name = "trajectory"
        if isinstance(trajectory, (str, os.PathLike)):
            source_name = str(trajectory)
            t, q = read_sawyer_trajectory_csv(trajectory)
            first_data_line = 2
        else:
            t, q = (np.asarray(a, dtype=float) for a in trajectory)
            q = q.reshape(-1, SAWYER_NUM_JOINTS)
            first_data_line = None
            if len(t) != len(q) or len(t) == 0 or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(q)):
                raise GlfdInputError("Sawyer trajectory: t must be strictly increasing, one per finite q row")
        self._plant, self._sawyer_instance, self._tool_instance, self._tcp_frame = build_sawyer_plant(
            X_W_SawyerBase, sawyer_urdf, weld_tool_sdf, X_HandTool)
        self._X_W_SawyerBase = _as_rigid_transform(X_W_SawyerBase)
        lower = self._plant.GetPositionLowerLimits()
        upper = self._plant.GetPositionUpperLimits()
        outside = (q < lower - joint_limit_tolerance) | (q > upper + joint_limit_tolerance)
        if np.any(outside):
            row, joint = map(int, np.argwhere(outside)[0])
            where = (f"{source_name}:{row + first_data_line}" if first_data_line is not None
                     else f"{source_name} sample {row}")
            raise GlfdInputError(
                f"{where}: q{joint} = {q[row, joint]:.6g} rad is outside the Sawyer's joint limits "
                f"[{lower[joint]:.6g}, {upper[joint]:.6g}]")
        self._q = q
        self._clock = _TimedSamples(t, start_time)
        self._plant_context = self._plant.CreateDefaultContext()
        super().__init__([self.time_ticket()])
        self._sawyer_positions_port = self.DeclareVectorOutputPort(
            "sawyer_positions", SAWYER_NUM_JOINTS, self._CalcSawyerPositions,
            prerequisites_of_calc={self.time_ticket()})
        self.set_name("demo_pose_source_sawyer")

    @property
    def plant(self):
        """The Sawyer + weld tool MultibodyPlant used for FK (finalized, not in any diagram)."""
        return self._plant

    @property
    def X_W_SawyerBase(self) -> RigidTransform:
        return self._X_W_SawyerBase

    @property
    def joint_trajectory(self) -> tuple[np.ndarray, np.ndarray]:
        """(t (N,), q (N, 7)) as read."""
        return self._clock.t, self._q

    def end_time(self) -> float:
        return self._clock.end_time()

    def get_sawyer_positions_output_port(self):
        return self._sawyer_positions_port

    def _InterpolatedPositions(self, context):
        tau, i, s, valid = self._clock.locate(context.get_time())
        if len(self._q) == 1:
            return tau, self._q[0], valid
        return tau, (1.0 - s) * self._q[i] + s * self._q[i + 1], valid

    def _CalcSawyerPositions(self, context, output):
        output.SetFromVector(self._InterpolatedPositions(context)[1])

    def _CalcPoseSample(self, context) -> PoseSample:
        tau, q, valid = self._InterpolatedPositions(context)
        self._plant.SetPositions(self._plant_context, self._sawyer_instance, q)
        X_WT = self._plant.CalcRelativeTransform(self._plant_context, self._plant.world_frame(),
                                                 self._tcp_frame)
        t = self._clock.t
        return PoseSample(X_WT, valid, float(min(max(tau, t[0]), t[-1])))


# ---- Meshcat teleop --------------------------------------------------------------------------------------

# Drake's MeshcatPoseSliders keyboard layout, so Drake users' fingers already know it:
# roll Q/E, pitch S/W, yaw A/D, x J/L, y K/I, z U/O (decrement/increment).
_TELEOP_AXES = ("x", "y", "z", "roll", "pitch", "yaw")
_TELEOP_DECREMENT_KEYS = ("KeyJ", "KeyK", "KeyU", "KeyQ", "KeyS", "KeyA")
_TELEOP_INCREMENT_KEYS = ("KeyL", "KeyI", "KeyO", "KeyE", "KeyW", "KeyD")


class TeleopPoseSource(DemoPoseSource):
    """Demonstrate without a tracker: the tool pose from Meshcat sliders, keyboard and gamepad.

    Six sliders (x, y, z in metres; roll, pitch, yaw in degrees, Drake's `RollPitchYaw`: R = Rz(yaw) Ry(pitch)
    Rx(roll)) set the pose. With ``keyboard=True`` each slider also steps with a key (Drake's
    `MeshcatPoseSliders` layout: x J/L, y K/I, z U/O, roll Q/E, pitch S/W, yaw A/D). A ``Reset tool pose``
    button (key H) returns to the initial pose. With ``gamepad=True`` a browser gamepad (Meshcat's
    `GetGamepad`, standard mapping) moves the tool at a rate: left stick x/y, right stick vertical z, right
    stick horizontal yaw, d-pad left/right roll, d-pad up/down pitch; the sliders follow.

    The pose lives in declared discrete state [x, y, z (m), roll, pitch, yaw (deg), the six slider values last
    seen, reset clicks, t_sample], updated in a periodic discrete update (and at initialization) that reads
    Meshcat. ``valid`` is always true.
    """

    def __init__(self, meshcat, X_WT_initial=None, period: float = 1.0 / 60.0,
                 position_lower=(-1.5, -1.5, -0.5), position_upper=(1.5, 1.5, 2.0),
                 position_step: float = 0.005, angle_step_deg: float = 1.0, keyboard: bool = True,
                 gamepad: bool = True, gamepad_linear_speed: float = 0.15,
                 gamepad_angular_speed_deg: float = 45.0, gamepad_deadzone: float = 0.15,
                 name_prefix: str = "Tool"):
        """
        Args:
            meshcat: the `pydrake.geometry.Meshcat` to add the controls to.
            X_WT_initial: initial tool pose (RigidTransform or (4,4); default 0.5 m above the origin, tool z
                down).
            period: slider/gamepad polling period in seconds.
            position_lower, position_upper: slider ranges of x, y, z (m).
            position_step, angle_step_deg: slider (and key) increments.
            keyboard: bind keys to the sliders.
            gamepad: integrate gamepad sticks as velocities.
            gamepad_linear_speed, gamepad_angular_speed_deg: full-stick rates (m/s, deg/s).
            gamepad_deadzone: stick values below this magnitude are ignored (sticks never rest at exactly 0).
            name_prefix: slider label prefix, so several controls can share one Meshcat.
        """
        self._meshcat = meshcat
        if X_WT_initial is None:
            X_WT_initial = RigidTransform(RotationMatrix.MakeXRotation(math.pi), [0.0, 0.0, 0.5])
        X_WT_initial = _as_rigid_transform(X_WT_initial)
        rpy = RollPitchYaw(X_WT_initial.rotation()).vector()
        self._initial = np.concatenate([X_WT_initial.translation(), rpy])
        self._lower = np.concatenate([np.asarray(position_lower, float), np.full(3, -180.0)])
        self._upper = np.concatenate([np.asarray(position_upper, float), np.full(3, 180.0)])
        self._steps = np.array([position_step] * 3 + [angle_step_deg] * 3, dtype=float)
        self._period = float(period)
        self._gamepad = bool(gamepad)
        self._gamepad_rates = np.array([gamepad_linear_speed] * 3 + [gamepad_angular_speed_deg] * 3)
        self._gamepad_deadzone = float(gamepad_deadzone)
        units = ("m", "m", "m", "deg", "deg", "deg")
        self._slider_names = tuple(f"{name_prefix} {axis} [{unit}]" for axis, unit in zip(_TELEOP_AXES, units))
        self._reset_button = f"Reset {name_prefix.lower()} pose"
        for k, name in enumerate(self._slider_names):
            keys = (_TELEOP_DECREMENT_KEYS[k], _TELEOP_INCREMENT_KEYS[k]) if keyboard else ("", "")
            meshcat.AddSlider(name, self._lower[k], self._upper[k], self._steps[k],
                              self._to_slider_units(self._initial)[k], keys[0], keys[1])
        meshcat.AddButton(self._reset_button, "KeyH" if keyboard else "")
        super().__init__([self.xd_ticket()])
        initial_sliders = np.array([meshcat.GetSliderValue(name) for name in self._slider_names])
        self._state_index = self.DeclareDiscreteState(np.concatenate(
            [self._to_slider_units(self._initial), initial_sliders, [0.0, 0.0]]))
        self.DeclareInitializationDiscreteUpdateEvent(self._ReadMeshcat)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._ReadMeshcat)
        self.set_name("demo_pose_source_teleop")

    @property
    def slider_names(self) -> tuple[str, ...]:
        """Slider labels in the order x, y, z, roll, pitch, yaw."""
        return self._slider_names

    @property
    def reset_button_name(self) -> str:
        return self._reset_button

    def DeleteControls(self):
        """Removes this source's sliders and button from Meshcat."""
        for name in self._slider_names:
            self._meshcat.DeleteSlider(name)
        self._meshcat.DeleteButton(self._reset_button)

    @staticmethod
    def _to_slider_units(pose6: np.ndarray) -> np.ndarray:
        return np.concatenate([pose6[:3], np.degrees(pose6[3:])])

    def _gamepad_velocity(self) -> np.ndarray:
        """Slider-unit velocity (m/s, deg/s) commanded by the gamepad (zero when none is connected)."""
        pad = self._meshcat.GetGamepad()
        if pad.index is None:
            return np.zeros(6)
        axes = np.zeros(4)
        axes[:min(4, len(pad.axes))] = np.asarray(pad.axes, dtype=float)[:4]
        axes[np.abs(axes) < self._gamepad_deadzone] = 0.0
        buttons = np.zeros(16)
        buttons[:min(16, len(pad.button_values))] = np.asarray(pad.button_values, dtype=float)[:16]
        # Standard mapping: axes 0/1 left stick x/y (y down positive), 2/3 right stick; buttons 12-15 d-pad
        # up, down, left, right.
        command = np.array([axes[0], -axes[1], -axes[3],
                            buttons[15] - buttons[14], buttons[12] - buttons[13], axes[2]])
        return command * self._gamepad_rates

    def _ReadMeshcat(self, context, discrete_state):
        # State: pose in slider units (6, not rounded to the slider step), the slider values last seen (6),
        # the reset button's click count and t_sample. A slider that differs from what was last seen was
        # moved by the user and wins; otherwise the unrounded pose is kept, so a slow gamepad rate is not
        # lost to the sliders' rounding.
        old = context.get_discrete_state(self._state_index).CopyToVector()
        pose, seen, old_clicks = old[:6].copy(), old[6:12], old[12]
        clicks = float(self._meshcat.GetButtonClicks(self._reset_button))
        sliders = np.array([self._meshcat.GetSliderValue(name) for name in self._slider_names])
        moved = sliders != seen
        pose[moved] = sliders[moved]
        if clicks != old_clicks:
            pose = self._to_slider_units(self._initial)
            sliders = self._SetSliders(pose)
        elif self._gamepad:
            velocity = self._gamepad_velocity()
            if np.any(velocity != 0.0):
                pose = pose + velocity * self._period
                pose[:3] = np.clip(pose[:3], self._lower[:3], self._upper[:3])
                # Angles wrap rather than clip: a tool pointing down sits at roll = 180 deg.
                pose[3:] = np.where(np.abs(pose[3:]) > 180.0, (pose[3:] + 180.0) % 360.0 - 180.0, pose[3:])
                sliders = self._SetSliders(pose)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(
            np.concatenate([pose, sliders, [clicks, context.get_time()]]))
        return EventStatus.Succeeded()

    def _SetSliders(self, values: np.ndarray) -> np.ndarray:
        """Moves the sliders to `values`; returns what they show (rounded to their steps)."""
        for name, value in zip(self._slider_names, values):
            self._meshcat.SetSliderValue(name, float(value))
        return np.array([self._meshcat.GetSliderValue(name) for name in self._slider_names])

    def _CalcPoseSample(self, context) -> PoseSample:
        x = context.get_discrete_state(self._state_index).CopyToVector()
        X_WT = RigidTransform(RollPitchYaw(np.radians(x[3:6])), x[:3])
        return PoseSample(X_WT, True, float(x[13]))


# ---- UDP tracker stream ----------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class UdpPacketCounters:
    """Counts of what arrived on the UDP source's socket (also the ``packet_counters`` port, in this order).

    Attributes:
        received: datagrams read from the socket.
        accepted: datagrams that became the current sample.
        malformed: datagrams rejected for their content (size, magic, numbers, quaternion).
        stale: well-formed datagrams rejected because their timestamp did not increase.
        timeouts: times the stream went silent for longer than the timeout (counted once per silence).
    """

    received: int = 0
    accepted: int = 0
    malformed: int = 0
    stale: int = 0
    timeouts: int = 0

    def as_vector(self) -> np.ndarray:
        return np.array([self.received, self.accepted, self.malformed, self.stale, self.timeouts], float)


def encode_udp_ascii(t: float, p, q_wxyz) -> bytes:
    """One ASCII datagram ``t,x,y,z,qw,qx,qy,qz\\n`` (repr precision: round-trips exactly)."""
    values = [t, *np.asarray(p, float).tolist(), *np.asarray(q_wxyz, float).tolist()]
    return (",".join(repr(float(v)) for v in values) + "\n").encode("ascii")


def encode_udp_binary(t: float, p, q_wxyz) -> bytes:
    """One binary datagram: magic ``GLP1`` + 8 little-endian float64 (t, x, y, z, qw, qx, qy, qz)."""
    return struct.pack(_UDP_BINARY_FORMAT, UDP_BINARY_MAGIC, float(t), *np.asarray(p, float).tolist(),
                       *np.asarray(q_wxyz, float).tolist())


def parse_udp_datagram(data: bytes) -> tuple[float, np.ndarray, np.ndarray] | None:
    """Parses one datagram (ASCII or binary, see the module docstring).

    Args:
        data: the datagram's bytes.

    Returns:
        (t, p (3,), q (4,) unit wxyz), or None when the datagram is malformed.
    """
    if data[:4] == UDP_BINARY_MAGIC:
        if len(data) != _UDP_BINARY_SIZE:
            return None
        values = np.array(struct.unpack(_UDP_BINARY_FORMAT, data)[1:], dtype=float)
    else:
        try:
            text = data.decode("ascii").strip()
        except UnicodeDecodeError:
            return None
        fields = text.split(",")
        if len(fields) != 8:
            return None
        try:
            values = np.array([float(f) for f in fields], dtype=float)
        except ValueError:
            return None
    if not np.all(np.isfinite(values)):
        return None
    q = values[4:8]
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > _QUATERNION_NORM_TOLERANCE:
        return None
    return float(values[0]), values[1:4], q / norm


class UdpPoseSender:
    """Sends tool poses as datagrams in the format `UdpPoseSource` reads: a tracker bridge's side, for
    testing a setup without a tracker or replaying a recorded demonstration as a live stream."""

    def __init__(self, address: tuple[str, int], binary: bool = False):
        """
        Args:
            address: (host, port) of the `UdpPoseSource` (its ``address``).
            binary: send the binary format instead of ASCII.
        """
        self._address = (address[0], int(address[1]))
        self._encode = encode_udp_binary if binary else encode_udp_ascii
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def Send(self, t: float, p, q_wxyz):
        """Sends one sample (time s, position (3,) m, quaternion (4,) w,x,y,z)."""
        self._socket.sendto(self._encode(t, p, q_wxyz), self._address)

    def SendDemonstration(self, demo, realtime: bool = True, time_offset: float = 0.0):
        """Sends every sample of a `Demonstration`, paced by its timestamps when ``realtime``.

        Args:
            demo: the demonstration (t, p, q).
            realtime: sleep so that sample k leaves at wall time t_k - t_0 after the first.
            time_offset: added to every timestamp sent.
        """
        start = time.monotonic()
        for t, p, q in zip(demo.t, demo.p, demo.q):
            if realtime:
                delay = start + (t - demo.t[0]) - time.monotonic()
                if delay > 0.0:
                    time.sleep(delay)
            self.Send(t + time_offset, p, q)

    def close(self):
        self._socket.close()


@dataclasses.dataclass(frozen=True)
class _UdpReceiverState:
    """The UDP source's abstract state: the latest accepted sample and what happened since."""

    X_WT: RigidTransform
    t_sample: float
    has_sample: bool
    valid: bool
    last_receive_monotonic: float  # time.monotonic() of the last datagram (any kind), -inf before any
    timed_out: bool
    counters: UdpPacketCounters


class UdpPoseSource(DemoPoseSource):
    """A live tracker stream: one UDP datagram per sample on a localhost socket (format: module docstring).

    A periodic unrestricted update drains the non-blocking socket (every datagram that has arrived, in order,
    at most ``max_datagrams_per_update``), classifies each and stores the latest accepted sample and the
    counters in declared abstract state; the outputs read only that state. Silence for longer than
    ``timeout`` seconds of wall-clock time (the tracker's clock is the real one) makes ``valid`` false and is
    counted once per silence. The socket is bound in the constructor; close it with `close()`.
    """

    def __init__(self, port: int = 0, host: str = "127.0.0.1", period: float = 0.005,
                 timeout: float = 0.1, X_WS=None, X_BT=None, X_WT_initial=None,
                 max_datagrams_per_update: int = 10000):
        """
        Args:
            port: UDP port to listen on (0: an ephemeral port, see `port`).
            host: interface to bind; the default accepts only this machine's datagrams ("0.0.0.0" accepts a
                tracker on the network).
            period: socket polling period in seconds (default 200 Hz, above a 100 Hz tracker).
            timeout: wall-clock silence (s) after which the sample is stale.
            X_WS: pose of the stream's frame S in the world (calibration; identity if None).
            X_BT: pose of the tool TCP T in the tracked body B (marker-to-TCP offset; identity if None).
            X_WT_initial: pose shown before the first sample (identity if None).
            max_datagrams_per_update: bound on the work of one update; the rest waits for the next one.
        """
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._socket.bind((host, int(port)))
        except OSError as error:
            self._socket.close()
            raise GlfdInputError(f"udp source: cannot bind {host}:{port}: {error.strerror}") from None
        self._socket.setblocking(False)
        self._host, self._port = self._socket.getsockname()[:2]
        self._timeout = float(timeout)
        self._period = float(period)
        self._X_WS = _as_rigid_transform(X_WS)
        self._X_BT = _as_rigid_transform(X_BT)
        self._max_datagrams = int(max_datagrams_per_update)
        initial = _UdpReceiverState(_as_rigid_transform(X_WT_initial), 0.0, False, False, -math.inf, False,
                                    UdpPacketCounters())
        super().__init__([self.all_state_ticket()])
        self._state_index = self.DeclareAbstractState(AbstractValue.Make(initial))
        self._counters_port = self.DeclareVectorOutputPort(
            "packet_counters", 5, self._CalcPacketCounters, prerequisites_of_calc={self.all_state_ticket()})
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._period, 0.0, self._ReadSocket)
        self.set_name("demo_pose_source_udp")

    @property
    def port(self) -> int:
        """The bound UDP port (useful when constructed with port 0)."""
        return self._port

    @property
    def address(self) -> tuple[str, int]:
        return self._host, self._port

    def close(self):
        """Closes the socket; later updates keep the last state (and read nothing)."""
        self._socket.close()

    def get_packet_counters_output_port(self):
        return self._counters_port

    def GetPacketCounters(self, context) -> UdpPacketCounters:
        """The counters in this system's context."""
        return context.get_abstract_state(self._state_index).get_value().counters

    def GetLastReceiveTime(self, context) -> float:
        """`time.monotonic()` when the last datagram arrived (for measuring lag), -inf before any."""
        return context.get_abstract_state(self._state_index).get_value().last_receive_monotonic

    def _ReadSocket(self, context, state):
        current: _UdpReceiverState = context.get_abstract_state(self._state_index).get_value()
        X_WT, t_sample, has_sample, valid = current.X_WT, current.t_sample, current.has_sample, current.valid
        last_receive, timed_out = current.last_receive_monotonic, current.timed_out
        received, accepted, malformed, stale, timeouts = (int(v) for v in current.counters.as_vector())
        for _ in range(self._max_datagrams):
            try:
                data = self._socket.recv(_UDP_MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # closed socket, or an ICMP error surfaced on the socket: nothing to read now
                break
            received += 1
            last_receive = time.monotonic()
            timed_out = False
            parsed = parse_udp_datagram(data)
            if parsed is None:
                malformed += 1
                valid = False
                continue
            t, p_SB, q_SB = parsed
            if has_sample and not t > t_sample:
                stale += 1
                valid = False
                continue
            accepted += 1
            X_WT = self._X_WS @ _rigid_transform_from_pq(p_SB, q_SB) @ self._X_BT
            t_sample, has_sample, valid = t, True, True
        if (not timed_out and math.isfinite(last_receive)
                and time.monotonic() - last_receive > self._timeout):
            timed_out, valid = True, False
            timeouts += 1
        state.get_mutable_abstract_state(self._state_index).set_value(_UdpReceiverState(
            X_WT, t_sample, has_sample, valid, last_receive, timed_out,
            UdpPacketCounters(received, accepted, malformed, stale, timeouts)))
        return EventStatus.Succeeded()

    def _CalcPoseSample(self, context) -> PoseSample:
        s: _UdpReceiverState = context.get_abstract_state(self._state_index).get_value()
        return PoseSample(s.X_WT, s.valid, s.t_sample)

    def _CalcPacketCounters(self, context, output):
        output.SetFromVector(self.GetPacketCounters(context).as_vector())


# ---- recording -------------------------------------------------------------------------------------------

class DemoRecorder(LeafSystem):
    """Records what a DemoPoseSource produced, for saving as a demonstration CSV.

    Inputs ``X_WT``, ``valid`` and ``t_sample`` (connect them with `AddDemoRecorder`). A periodic publish
    appends the current sample when it is valid and its ``t_sample`` is later than the last recorded one, so
    each sample is recorded once, with the source's own clock, however often the recorder looks. Like a file
    writer, the recording is the recorder's output to the outside world (kept on the system, not in the
    context): it never feeds back into the diagram.
    """

    def __init__(self, period: float = 0.01):
        """
        Args:
            period: how often to look at the source (s); use the source's sample period or faster.
        """
        super().__init__()
        self._X_WT_port = self.DeclareAbstractInputPort("X_WT", AbstractValue.Make(RigidTransform()))
        self._valid_port = self.DeclareVectorInputPort("valid", 1)
        self._t_sample_port = self.DeclareVectorInputPort("t_sample", 1)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._Record)
        self.DeclareForcedPublishEvent(self._Record)
        self._t: list[float] = []
        self._X: list[np.ndarray] = []
        self.set_name("demo_recorder")

    def get_X_WT_input_port(self):
        return self._X_WT_port

    def get_valid_input_port(self):
        return self._valid_port

    def get_t_sample_input_port(self):
        return self._t_sample_port

    def _Record(self, context):
        if self._valid_port.Eval(context)[0] < 0.5:
            return EventStatus.DidNothing()
        t = float(self._t_sample_port.Eval(context)[0])
        if self._t and not t > self._t[-1]:
            return EventStatus.DidNothing()
        self._t.append(t)
        self._X.append(self._X_WT_port.Eval(context).GetAsMatrix4())
        return EventStatus.Succeeded()

    @property
    def num_samples(self) -> int:
        return len(self._t)

    def Clear(self):
        """Forgets what was recorded (e.g. before a second take)."""
        self._t.clear()
        self._X.clear()

    def demonstration(self):
        """The recording as a `Demonstration` (t, p, q wxyz)."""
        from glfd_drake.demo import Demonstration

        if not self._t:
            raise GlfdInputError("the recorder has no valid samples to save")
        return Demonstration.from_poses(np.asarray(self._t), np.asarray(self._X))

    def Save(self, path) -> Path:
        """Writes the recording as a demonstration CSV (atomically, by Demonstration.to_csv).

        Args:
            path: destination ``.csv`` (``.npz`` writes the NPZ form).

        Returns:
            The path written.
        """
        path = Path(path)
        demo = self.demonstration()
        if path.suffix.lower() == ".npz":
            demo.to_npz(path)
        else:
            demo.to_csv(path)
        return path


def AddDemoRecorder(builder, source: DemoPoseSource, period: float = 0.01) -> DemoRecorder:
    """Adds a `DemoRecorder` to ``builder`` and connects it to ``source``'s three common outputs.

    Args:
        builder: the DiagramBuilder that holds ``source``.
        source: the DemoPoseSource to record.
        period: the recorder's sampling period (s).

    Returns:
        The recorder (call ``Save(path)`` after the simulation).
    """
    recorder = builder.AddSystem(DemoRecorder(period))
    builder.Connect(source.get_X_WT_output_port(), recorder.get_X_WT_input_port())
    builder.Connect(source.get_valid_output_port(), recorder.get_valid_input_port())
    builder.Connect(source.get_t_sample_output_port(), recorder.get_t_sample_input_port())
    return recorder
