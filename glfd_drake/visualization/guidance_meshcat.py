"""The guidance GUI in Drake's Meshcat: red voxels by reason, the tool arrow, a status line, placed objects.

What a demonstrator sees (the paper's Interactive Visual Guidance, with the user study's additions): the poses
outside R* similar to the current tool orientation drawn as voxels, shaded by the reason they fail (the
study's users asked for the source of failure), more opaque near the tool, hidden above it; an arrow at the
tool pose along its forward (z) axis, coloured by status; a status line ("inside R*", "outside R*:
collision", ...) and a legend; objects placed in the scene, with R* updated through `update_for_object`.

Drawing cost is what keeps a 100 Hz tracker stream responsive, so the voxels are drawn in few Meshcat
objects: per class one mesh of all its shown voxels at the faintest opacity plus one small overlay per
higher opacity level for the voxels near the tool, each re-sent only when the set of voxels in it changes;
moving the tool inside a voxel only moves the arrow (one `SetTransform`).

Meshcat has no text object, and its control panel starts collapsed; so the status line and the legend are
drawn as text meshes attached to the camera (`meshcat_text`, a head-up display in the top-left corner), one
mesh per status switched by its ``visible`` property, which a recording animates, so the self-contained
replay page (`StaticHtml`) shows the status of each moment too. The arrow colour repeats the status.

Paths (under ``/<prefix>``, default ``/guidance``): ``voxels/<reason>/<level>`` the live voxel meshes,
``recorded/<k>/<reason>`` the meshes of a recording (each distinct mesh once, shown in the time spans
it was shown), ``tool`` the arrow, ``objects/<name>`` placed objects.
"""

from __future__ import annotations

import dataclasses
import html

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Box, Cylinder, MeshcatCone, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import EventStatus, LeafSystem

from glfd_drake.gha.pose_class import PoseClass
from glfd_drake.guidance import NO_VOXEL, GuidanceVoxels
from glfd_drake.guidance_verdict import GuiVerdict
from glfd_drake.reproduction.preview import PreviewVerdict
from glfd_drake.size_limits import MAX_ABS_POSITION
from glfd_drake.tool_status import ToolStatus, status_words
from glfd_drake.visualization.meshcat_text import SetHudText

# Shades of red, one per failure reason (the paper's figure uses red/green/blue for the same three; red
# tones keep "red = do not go there" while telling the reasons apart).
CLASS_RGB = {
    PoseClass.COLLISION: (0.86, 0.08, 0.08),
    PoseClass.LARGE_CONFIGURATION_CHANGE: (1.0, 0.40, 0.0),
    PoseClass.UNREACHABLE: (0.60, 0.0, 0.35),
}
CLASS_COLOUR_NAMES = {
    PoseClass.COLLISION: "red",
    PoseClass.LARGE_CONFIGURATION_CHANGE: "orange",
    PoseClass.UNREACHABLE: "purple",
}
# Tool arrow colours by status.
TOOL_RGBA_INSIDE_REGION = (0.10, 0.75, 0.20, 1.0)
TOOL_RGBA_INSIDE_RED = (0.95, 0.05, 0.05, 1.0)
TOOL_RGBA_NO_VOXEL = (0.45, 0.45, 0.50, 1.0)
TOOL_RGBA_INVALID = (0.80, 0.80, 0.80, 0.5)
#: The marker where the reproduction preview failed first (magenta: not a voxel class).
PREVIEW_FAILURE_RGBA = (0.85, 0.0, 0.85, 0.9)
PREVIEW_FAILURE_RADIUS = 0.015

DEFAULT_OPACITY_LEVELS = (0.15, 0.4, 0.65, 0.9)  # the filter's far..near opacities, in 4 steps

# A unit cube as 6 faces x 4 vertices (flat normals per face), 12 outward counter-clockwise triangles.
_CUBE_FACE_CORNERS = (
    np.array(
        [
            [[1, -1, -1], [1, 1, -1], [1, 1, 1], [1, -1, 1]],  # +x
            [[-1, 1, -1], [-1, -1, -1], [-1, -1, 1], [-1, 1, 1]],  # -x
            [[1, 1, -1], [-1, 1, -1], [-1, 1, 1], [1, 1, 1]],  # +y
            [[-1, -1, -1], [1, -1, -1], [1, -1, 1], [-1, -1, 1]],  # -y
            [[-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]],  # +z
            [[-1, 1, -1], [1, 1, -1], [1, -1, -1], [-1, -1, -1]],  # -z
        ],
        dtype=float,
    ).reshape(24, 3)
    * 0.5
)
_CUBE_TRIANGLES = np.concatenate(
    [[[4 * f, 4 * f + 1, 4 * f + 2], [4 * f, 4 * f + 2, 4 * f + 3]] for f in range(6)]
).astype(np.int32)
# Per-vertex brightness by face: tops lighter, bottoms darker, so stacked transparent voxels read as 3D.
_CUBE_FACE_SHADE = np.repeat([0.85, 0.85, 0.75, 0.75, 1.0, 0.55], 4)


def voxel_mesh_arrays(centres: np.ndarray, size: float, rgb) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices (3, 24M), faces (3, 12M) and per-vertex colours (3, 24M) of M axis-aligned cubes.

    Args:
        centres: (M, 3) cube centres.
        size: cube side (m).
        rgb: the base colour; faces are shaded by direction.
    """
    centres = np.asarray(centres, dtype=float)
    count = len(centres)
    vertices = (centres[:, None, :] + size * _CUBE_FACE_CORNERS[None, :, :]).reshape(-1, 3)
    faces = (_CUBE_TRIANGLES[None, :, :] + 24 * np.arange(count, dtype=np.int32)[:, None, None]).reshape(-1, 3)
    colours = np.tile(_CUBE_FACE_SHADE[:, None] * np.asarray(rgb, dtype=float)[None, :], (count, 1))
    return (np.asfortranarray(vertices.T), np.asfortranarray(faces.T), np.asfortranarray(colours.T))


def status_text(voxels: GuidanceVoxels, valid: bool = True, tool: ToolStatus | None = None) -> str:
    """The status line: "inside R*", "outside R*: collision", ..., or "no tool pose" when invalid.

    With the tool's exact status (`tool_status`) the line is that status, else the status of the tool's
    voxel."""
    if not valid:
        return "no valid tool pose"
    return status_words(int(tool.code[0])) if tool is not None else voxels.status_text


def tool_rgba(
    voxels: GuidanceVoxels, valid: bool = True, tool: ToolStatus | None = None, preview: PreviewVerdict | None = None
) -> tuple[float, float, float, float]:
    """The arrow colour: green when the robot can do it, red when it cannot, grey outside the task space.

    With the tool's exact status (and the preview), the arrow shows the GUI's verdict (`GuiVerdict`): green
    only when the tool's pose is inside R* and the reproduction so far has not failed. Without them it
    shows the tool's voxel: red inside a red voxel."""
    if not valid:
        return TOOL_RGBA_INVALID
    if tool is not None:
        verdict = GuiVerdict(int(tool.code[0]), preview if preview is not None else PreviewVerdict())
        if verdict.green:
            return TOOL_RGBA_INSIDE_REGION
        if verdict.tool_code == NO_VOXEL and verdict.preview.ok:
            return TOOL_RGBA_NO_VOXEL
        return TOOL_RGBA_INSIDE_RED
    if voxels.tool_inside_red:
        return TOOL_RGBA_INSIDE_RED
    if voxels.tool_class == NO_VOXEL:
        return TOOL_RGBA_NO_VOXEL
    return TOOL_RGBA_INSIDE_REGION


def legend_lines_and_colours(verdict: bool = False) -> list[tuple[str, tuple]]:
    """Legend entries with their colours, one per voxel class, and the arrow's.

    Args:
        verdict: the arrow shows the GUI's verdict (tool status and preview) rather than the voxel's.
    """
    lines = [(f"{CLASS_COLOUR_NAMES[c]}: {c.reason.replace('_', ' ')}", CLASS_RGB[c]) for c in CLASS_RGB]
    if verdict:
        lines.append(("arrow: green = the UR5 can do it so far, red = it cannot", (0.2, 0.2, 0.2)))
        lines.append(("magenta ball: where the reproduction failed first", PREVIEW_FAILURE_RGBA[:3]))
    else:
        lines.append(("arrow: green inside R*, red in a red voxel", (0.2, 0.2, 0.2)))
    return lines


def legend_lines() -> list[str]:
    """Legend entries, one per voxel class and the arrow colours."""
    return [line for line, _ in legend_lines_and_colours()]


def AddToolArrow(meshcat, path: str, length: float = 0.15, radius: float = 0.008, rgba=TOOL_RGBA_NO_VOXEL) -> str:
    """Draws an arrow whose tip is the origin of `path`'s frame and which points along its +z axis.

    The tool frame T is the TCP with z the forward tool axis, so setting `path`'s transform to X_WT puts the
    tip at the TCP, pointing where the tool points. Returns `path`.
    """
    head_length = 0.3 * length
    shaft_length = length - head_length
    colour = Rgba(*rgba)
    meshcat.SetObject(f"{path}/shaft", Cylinder(radius, shaft_length), colour)
    meshcat.SetTransform(f"{path}/shaft", RigidTransform([0.0, 0.0, -head_length - 0.5 * shaft_length]))
    meshcat.SetObject(f"{path}/head", MeshcatCone(head_length, 2.5 * radius, 2.5 * radius), colour)
    # The cone's apex is at its origin and it opens toward +z: flip it so it opens backward from the tip.
    meshcat.SetTransform(f"{path}/head", RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0, 0, 0]))
    return path


class GuidanceMeshcat(LeafSystem):
    """Draws the guidance voxels, the tool arrow and the status in Meshcat (a publish-only system).

    Input ports: ``voxels`` (abstract `GuidanceVoxels`, from `GuidanceVoxelFilter`), ``X_WT`` (abstract
    RigidTransform, the tool pose) and the optional ``valid`` (1-vector from `DemoPoseSource`; when connected
    and 0 the arrow is drawn greyed out and the status says so), ``tool_status`` (abstract `ToolStatus`, the
    filter's exact status of the tool) and ``preview_verdict`` (abstract `PreviewVerdict`, the
    `GhaIkController`'s reproduction so far). With the last two connected the GUI shows its verdict
    (`guidance_verdict.GuiVerdict`): the arrow is green only when both are, the first status line is the
    tool's exact status, the second the reproduction so far (when and where it failed, and why), and a
    magenta ball marks where it failed.

    What this system has sent to the browser (meshes, status label) is remembered on the system, like
    Drake's `MeshcatVisualizer` does: it is the outside world's state, not the diagram's, and never feeds
    back into a computation.
    """

    def __init__(
        self,
        meshcat,
        prefix: str = "guidance",
        publish_period: float = 1.0 / 60.0,
        opacity_levels=DEFAULT_OPACITY_LEVELS,
        voxel_fill: float = 0.88,
        tool_length: float = 0.15,
        show_hud: bool = True,
        show_verdict: bool = False,
    ):
        """
        Args:
            meshcat: the `pydrake.geometry.Meshcat` to draw in.
            prefix: the Meshcat path everything is drawn under.
            publish_period: seconds between draws (the GUI's frame rate).
            opacity_levels: the opacities voxels are drawn with; each voxel uses the level nearest its
                filter opacity (per class a base mesh at the lowest level plus one overlay per higher level,
                see `GroupVoxels`). One level (e.g. ``(1.0,)``) draws every voxel the same.
            voxel_fill: drawn cube side as a fraction of the grid step (small gaps separate the voxels).
            tool_length: arrow length (m).
            show_hud: draw the status line and the legend in the view (head-up text).
            show_verdict: a second status line for the reproduction preview, and the legend of the
                verdict (set it when ``tool_status`` and ``preview_verdict`` are connected).
        """
        super().__init__()
        self._meshcat = meshcat
        self._prefix = "/" + prefix.strip("/")
        self._opacity_levels = np.asarray(sorted(opacity_levels), dtype=float)
        self._voxel_fill = float(voxel_fill)
        self._show_hud = bool(show_hud)
        self._voxels_port = self.DeclareAbstractInputPort(
            "voxels",
            AbstractValue.Make(
                GuidanceVoxels(
                    np.zeros(0, int),
                    np.zeros((0, 3)),
                    np.zeros(0, np.int8),
                    np.zeros(0),
                    np.zeros(0, int),
                    False,
                    NO_VOXEL,
                    NO_VOXEL,
                    1.0,
                )
            ),
        )
        self._X_WT_port = self.DeclareAbstractInputPort("X_WT", AbstractValue.Make(RigidTransform()))
        self._valid_port = self.DeclareVectorInputPort("valid", 1)
        self._tool_status_port = self.DeclareAbstractInputPort(
            "tool_status",
            AbstractValue.Make(
                ToolStatus(
                    np.array([NO_VOXEL]), np.full((1, 6), np.nan), np.array([np.inf]), np.zeros(1), np.zeros(1), 1.0
                )
            ),
        )
        self._preview_port = self.DeclareAbstractInputPort("preview_verdict", AbstractValue.Make(PreviewVerdict()))
        self._show_verdict = bool(show_verdict)
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._Publish)
        self.DeclareForcedPublishEvent(self._Publish)
        self.DeclareInitializationPublishEvent(self._Publish)
        self.set_name("guidance_meshcat")

        # What the browser shows (see the class docstring).
        self._sent_indices: dict[tuple[int, int], np.ndarray] = {}
        self._sent_centres: dict[tuple[int, int], tuple[np.ndarray, float]] = {}
        self._sent_X_WT: np.ndarray | None = None
        self._sent_tool_rgba = None
        self._sent_status: str | None = None
        self._status_paths: dict[str, str] = {}
        self._sent_preview: str | None = None
        self._preview_paths: dict[str, str] = {}
        self._sent_marker: tuple | None = None  # where the failure marker is shown, or None (hidden)
        self._recording = False
        self._recorded_frames: set[bytes] = set()
        self._recorded_meshes: dict[bytes, str] = {}
        self._recorded_shown: set[str] = set()
        self.num_mesh_sends = 0  # meshes sent since construction (the benchmark reports it)

        AddToolArrow(meshcat, self.tool_path, length=tool_length)
        meshcat.SetObject(self.preview_marker_path, Sphere(PREVIEW_FAILURE_RADIUS), Rgba(*PREVIEW_FAILURE_RGBA))
        meshcat.SetProperty(self.preview_marker_path, "visible", False)
        self._legend_first_line = 2 if self._show_verdict else 1
        if self._show_hud:
            for number, (line, rgb) in enumerate(legend_lines_and_colours(self._show_verdict)):
                SetHudText(
                    meshcat,
                    f"{prefix.strip('/')}_legend_{number}",
                    line,
                    line=number + self._legend_first_line,
                    rgb=rgb,
                )

    # ---- ports and paths -----------------------------------------------------------------------------
    def get_voxels_input_port(self):
        return self._voxels_port

    def get_X_WT_input_port(self):
        return self._X_WT_port

    def get_valid_input_port(self):
        return self._valid_port

    def get_tool_status_input_port(self):
        return self._tool_status_port

    def get_preview_verdict_input_port(self):
        return self._preview_port

    @property
    def preview_marker_path(self) -> str:
        """Meshcat path of the ball marking where the reproduction preview failed first."""
        return f"{self._prefix}/preview_failure"

    @property
    def preview_status(self) -> str | None:
        """The preview's status line currently shown (None before one was drawn)."""
        return self._sent_preview

    @property
    def preview_marker(self) -> tuple | None:
        """Where the failure marker is shown (x, y, z), or None while it is hidden."""
        return self._sent_marker

    @property
    def prefix(self) -> str:
        return self._prefix

    @property
    def tool_path(self) -> str:
        return f"{self._prefix}/tool"

    @property
    def status(self) -> str | None:
        """The status line currently shown (None before the first draw)."""
        return self._sent_status

    def status_path(self, status: str) -> str | None:
        """Meshcat path of the head-up text of `status`, once it has been shown."""
        return self._status_paths.get(status)

    def drawn_voxel_meshes(self) -> dict[str, np.ndarray]:
        """{Meshcat path: map indices of the voxels in that mesh} for the live meshes now shown."""
        return {
            self.voxel_path(pose_class, level): indices
            for (pose_class, level), indices in self._sent_indices.items()
            if len(indices)
        }

    def voxel_path(self, pose_class, level: int) -> str:
        return f"{self._prefix}/voxels/{PoseClass(pose_class).reason}/{level}"

    # ---- recording -----------------------------------------------------------------------------------
    def StartRecording(self):
        """Records what is drawn for a replay page: call together with `MeshcatVisualizer.StartRecording`
        (or `Meshcat.StartRecording`). Each distinct voxel mesh is sent once, under ``recorded/``, and the
        animation switches its ``visible`` property at the times it was shown; the arrow's pose and colour
        and the status line are animated too. The live meshes are hidden meanwhile (the recorded ones are
        drawn live as well)."""
        self._recording = True
        self._sent_X_WT = None  # key the arrow's pose and colour at the recording's first draw
        self._sent_tool_rgba = None
        for path in list(self._status_paths.values()) + list(self._preview_paths.values()):
            self._meshcat.SetProperty(path, "visible", False, 0.0)  # each keyed again when first shown
        self._sent_status = None
        self._sent_preview = None
        self._meshcat.SetProperty(self.preview_marker_path, "visible", False, 0.0)
        self._sent_marker = None
        self._meshcat.SetProperty(f"{self._prefix}/voxels", "visible", False)

    def StopRecording(self):
        """Stops recording voxel sets; the live meshes are shown again from the next draw on."""
        self._recording = False
        for path in self._recorded_shown:
            self._meshcat.SetProperty(path, "visible", False)
        self._recorded_shown = set()
        self._meshcat.SetProperty(f"{self._prefix}/voxels", "visible", True)

    @property
    def num_recorded_voxel_sets(self) -> int:
        """Distinct voxel sets shown while recording."""
        return len(self._recorded_frames)

    @property
    def num_recorded_meshes(self) -> int:
        """Distinct meshes stored for the recording (shared between voxel sets)."""
        return len(self._recorded_meshes)

    # ---- drawing -------------------------------------------------------------------------------------
    def _Publish(self, context):
        voxels = self._voxels_port.Eval(context)
        X_WT = self._X_WT_port.Eval(context)
        valid = (not self._valid_port.HasValue(context)) or self._valid_port.Eval(context)[0] > 0.5
        tool = self._tool_status_port.Eval(context) if self._tool_status_port.HasValue(context) else None
        preview = self._preview_port.Eval(context) if self._preview_port.HasValue(context) else None
        time = context.get_time() if self._recording else None
        self.Draw(voxels, X_WT, valid, time, tool=tool, preview=preview)
        return EventStatus.Succeeded()

    def Draw(
        self,
        voxels: GuidanceVoxels,
        X_WT: RigidTransform,
        valid: bool = True,
        time_in_recording: float | None = None,
        tool: ToolStatus | None = None,
        preview: PreviewVerdict | None = None,
    ):
        """Draws one update (also usable without a diagram, e.g. by the simulated user study).

        Args:
            voxels: the filter's voxels.
            X_WT: the tool pose.
            valid: whether the pose is a trustworthy sample.
            time_in_recording: the time to key a recording's animation at (None: live).
            tool: the tool's exact status (`ToolStatus` of one pose), or None to show the voxel's status.
            preview: the reproduction so far (`PreviewVerdict`), or None.
        """
        meshcat = self._meshcat
        X = X_WT.GetAsMatrix4()
        if self._sent_X_WT is None or not np.array_equal(X, self._sent_X_WT):
            meshcat.SetTransform(self.tool_path, X_WT, time_in_recording)
            self._sent_X_WT = X
        rgba = tool_rgba(voxels, valid, tool, preview)
        if rgba != self._sent_tool_rgba:
            # On the parts, not the group: a browser that connects later (or a saved page) receives a
            # node's properties before its children's objects, so a group's colour would be lost.
            for part in ("shaft", "head"):
                meshcat.SetProperty(f"{self.tool_path}/{part}", "color", list(rgba), time_in_recording)
            self._sent_tool_rgba = rgba
        groups = self.GroupVoxels(voxels)
        if self._recording:
            self._DrawRecordedVoxels(voxels, groups, time_in_recording or 0.0)
        else:
            self._DrawLiveVoxels(voxels, groups)
        status = status_text(voxels, valid, tool)
        if status != self._sent_status:
            self._ShowStatus(status, rgba, time_in_recording)
        if preview is not None:
            self._ShowPreview(preview, time_in_recording)

    def _ShowPreview(self, preview: PreviewVerdict, time_in_recording):
        """The preview's status line and the marker where it failed first."""
        words = preview.words()
        if words != self._sent_preview:
            rgb = (0.10, 0.55, 0.15) if preview.ok else PREVIEW_FAILURE_RGBA[:3]
            if self._show_hud:
                path = self._preview_paths.get(words)
                if path is None:
                    name = f"{self._prefix.strip('/')}_preview_{len(self._preview_paths)}"
                    path = SetHudText(self._meshcat, name, words, line=1, rgb=rgb)
                    self._preview_paths[words] = path
                    if time_in_recording:
                        self._meshcat.SetProperty(path, "visible", False, 0.0)
                previous = self._preview_paths.get(self._sent_preview)
                if previous is not None:
                    self._meshcat.SetProperty(previous, "visible", False, time_in_recording)
                self._meshcat.SetProperty(path, "visible", True, time_in_recording)
            self._sent_preview = words
        marker = None if preview.ok else tuple(float(v) for v in preview.p_WT)
        if marker != self._sent_marker:
            if marker is not None:
                self._meshcat.SetTransform(self.preview_marker_path, RigidTransform(list(marker)), time_in_recording)
            self._meshcat.SetProperty(self.preview_marker_path, "visible", marker is not None, time_in_recording)
            self._sent_marker = marker

    def _ShowStatus(self, status: str, rgba, time_in_recording):
        if self._show_hud:
            path = self._status_paths.get(status)
            if path is None:
                name = f"{self._prefix.strip('/')}_status_{len(self._status_paths)}"
                path = SetHudText(
                    self._meshcat, name, f"status: {status}", line=0, rgb=tuple(min(1.0, 1.3 * c) for c in rgba[:3])
                )
                self._status_paths[status] = path
                if time_in_recording:
                    self._meshcat.SetProperty(path, "visible", False, 0.0)
            previous = self._status_paths.get(self._sent_status)
            if previous is not None:
                self._meshcat.SetProperty(previous, "visible", False, time_in_recording)
            self._meshcat.SetProperty(path, "visible", True, time_in_recording)
        self._sent_status = status

    def GroupVoxels(self, voxels: GuidanceVoxels) -> dict[tuple[int, int], np.ndarray]:
        """{(class, level): row indices into `voxels`} for the non-empty groups.

        Level 0 of a class holds *all* its shown voxels at the lowest opacity; level k >= 1 holds the voxels
        whose opacity is nearest `opacity_levels[k]`, drawn as a slightly larger overlay on top of level 0
        (see `overlay_opacity`). So the big level-0 mesh changes only when the set of shown voxels changes,
        not whenever a voxel's distance to the tool crosses an opacity step: moving the tool re-sends only
        the small near-tool overlays.
        """
        if len(voxels) == 0:
            return {}
        num_levels = len(self._opacity_levels)
        levels = np.argmin(np.abs(voxels.opacity[:, None] - self._opacity_levels[None, :]), axis=1)
        classes = voxels.classes.astype(np.int64)
        keys = np.concatenate([classes * num_levels, (classes * num_levels + levels)[levels > 0]])
        rows = np.concatenate([np.arange(len(voxels)), np.flatnonzero(levels > 0)])
        order = np.argsort(keys, kind="stable")
        sorted_keys = keys[order]
        starts = np.flatnonzero(np.r_[True, sorted_keys[1:] != sorted_keys[:-1]])
        ends = np.r_[starts[1:], len(order)]
        groups = {}
        for start, end in zip(starts, ends):  # at most classes x levels groups
            key = int(sorted_keys[start])
            groups[(key // num_levels, key % num_levels)] = rows[order[start:end]]
        return groups

    def overlay_opacity(self, level: int) -> float:
        """Material opacity of a level's mesh: level 0 as given; an overlay drawn over level 0 such that the
        two together have `opacity_levels[level]` (1 - (1 - a0)(1 - a) = a_level)."""
        base = float(self._opacity_levels[0])
        if level == 0 or base >= 1.0:
            return base
        return float(1.0 - (1.0 - self._opacity_levels[level]) / (1.0 - base))

    def _SendMesh(self, path: str, centres: np.ndarray, voxel_size: float, pose_class: int, level: int):
        fill = self._voxel_fill * (1.0 if level == 0 else 1.03)  # overlays enclose the base cubes
        vertices, faces, colours = voxel_mesh_arrays(centres, fill * voxel_size, CLASS_RGB[PoseClass(pose_class)])
        self._meshcat.SetTriangleColorMesh(path, vertices, faces, colours)
        self._meshcat.SetProperty(path, "opacity", self.overlay_opacity(level))
        self.num_mesh_sends += 1

    def _DrawLiveVoxels(self, voxels: GuidanceVoxels, groups):
        # A mesh is re-sent only when its voxels change: the same map indices at the same centres (a map
        # swapped in with other poses under the same indices is caught by the centres).
        for key in set(self._sent_indices) | set(groups):
            pose_class, level = key
            path = self.voxel_path(pose_class, level)
            rows = groups.get(key)
            previous = self._sent_indices.get(key)
            if rows is None:
                if previous is not None and len(previous):
                    self._meshcat.SetProperty(path, "visible", False)
                    self._sent_indices[key] = previous[:0]
                continue
            indices = voxels.indices[rows]
            centres = voxels.positions[rows]
            sent_centres, sent_size = self._sent_centres.get(key, (None, None))
            if (
                previous is not None
                and np.array_equal(indices, previous)
                and np.array_equal(centres, sent_centres)
                and voxels.voxel_size == sent_size
            ):
                continue
            self._SendMesh(path, centres, voxels.voxel_size, pose_class, level)
            self._sent_centres[key] = (centres, voxels.voxel_size)
            if previous is not None and len(previous) == 0:
                self._meshcat.SetProperty(path, "visible", True)
            self._sent_indices[key] = indices

    def _DrawRecordedVoxels(self, voxels: GuidanceVoxels, groups, time: float):
        # Each distinct mesh (class, level, voxels) is sent once and switched on and off by the animation,
        # so a mesh shared by many moments of the recording (e.g. the faint far voxels) is stored once.
        shown = set()
        frame_signature = b""
        for (pose_class, level), rows in sorted(groups.items()):
            signature = np.int64([pose_class, level]).tobytes() + voxels.indices[rows].tobytes()
            frame_signature += np.int64([len(rows)]).tobytes() + signature
            path = self._recorded_meshes.get(signature)
            if path is None:
                path = f"{self._prefix}/recorded/{len(self._recorded_meshes)}"
                self._recorded_meshes[signature] = path
                self._SendMesh(
                    f"{path}/{PoseClass(pose_class).reason}",
                    voxels.positions[rows],
                    voxels.voxel_size,
                    pose_class,
                    level,
                )
                if time > 0.0:
                    self._meshcat.SetProperty(path, "visible", False, 0.0)
            shown.add(path)
        self._recorded_frames.add(frame_signature)
        for path in self._recorded_shown - shown:
            self._meshcat.SetProperty(path, "visible", False, time)
        for path in shown - self._recorded_shown:
            self._meshcat.SetProperty(path, "visible", True, time)
        self._recorded_shown = shown


# ---- placed objects --------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class PlacedObject:
    """An object placed in the scene for the guidance: its name, Drake shape and pose X_WO.

    Box sizes are full lengths (m); a box or cylinder stands on its bottom face at the given position
    (X_WO's origin is the centre of the bottom face), a sphere's position is its centre.
    """

    name: str
    shape: object
    X_WO: RigidTransform

    @property
    def X_W_ShapeCentre(self) -> RigidTransform:
        """Pose of the shape's own frame (its centre, as Drake shapes are defined) in the world."""
        if isinstance(self.shape, Box):
            return self.X_WO @ RigidTransform([0.0, 0.0, 0.5 * self.shape.height()])
        if isinstance(self.shape, Cylinder):
            return self.X_WO @ RigidTransform([0.0, 0.0, 0.5 * self.shape.length()])
        return self.X_WO


MAX_OBJECT_SIZE = 100.0
"""Largest size of a placed object, m: far beyond any workcell (a 1e308 box would overflow the geometry)."""


def parse_object_spec(spec: str, index: int = 0) -> PlacedObject:
    """Parses ``box:LX,LY,LZ@X,Y,Z,YAW``, ``cylinder:R,L@X,Y,Z,YAW`` or ``sphere:R@X,Y,Z``.

    Lengths in metres, YAW in degrees about world z; X, Y, Z is the centre of the bottom face of a box or
    cylinder (it stands on the table at Z = 0) and the centre of a sphere. YAW may be omitted (0).

    Raises:
        GlfdInputError: naming the argument and the field that is wrong.
    """
    from glfd_drake.errors import GlfdInputError

    where = f"--object {spec!r}"
    kind, colon, rest = spec.partition(":")
    kind = kind.strip().lower()
    sizes_needed = {"box": 3, "cylinder": 2, "sphere": 1}
    if kind not in sizes_needed or not colon:
        raise GlfdInputError(
            f"{where}: expected box:LX,LY,LZ@X,Y,Z,YAW, cylinder:R,L@X,Y,Z,YAW or "
            f"sphere:R@X,Y,Z (unknown shape {kind!r})"
            if colon
            else f"{where}: expected SHAPE:SIZES@X,Y,Z[,YAW], e.g. box:0.1,0.1,0.2@0.6,0,0,0"
        )
    sizes_text, at, pose_text = rest.partition("@")
    if not at:
        raise GlfdInputError(f"{where}: missing '@X,Y,Z[,YAW]' after the sizes")

    def numbers(text, what):
        try:
            values = [float(v) for v in text.split(",")]
        except ValueError:
            raise GlfdInputError(f"{where}: {what} {text!r} are not comma-separated numbers") from None
        if not np.all(np.isfinite(values)):
            raise GlfdInputError(f"{where}: {what} {text!r} must be finite")
        return values

    sizes = numbers(sizes_text, "sizes")
    if len(sizes) != sizes_needed[kind]:
        raise GlfdInputError(f"{where}: a {kind} needs {sizes_needed[kind]} size(s), got {len(sizes)}")
    if min(sizes) <= 0 or max(sizes) > MAX_OBJECT_SIZE:
        raise GlfdInputError(f"{where}: sizes must be positive and at most {MAX_OBJECT_SIZE:g} m, got {sizes_text!r}")
    pose = numbers(pose_text, "pose")
    if len(pose) not in (3, 4):
        raise GlfdInputError(f"{where}: the pose needs X,Y,Z or X,Y,Z,YAW, got {len(pose)} numbers")
    if max(abs(value) for value in pose[:3]) > MAX_ABS_POSITION:
        raise GlfdInputError(f"{where}: the position must be within {MAX_ABS_POSITION:g} m, got {pose_text!r}")
    yaw = np.radians(pose[3]) if len(pose) == 4 else 0.0
    shape = Box(*sizes) if kind == "box" else Cylinder(*sizes) if kind == "cylinder" else Sphere(sizes[0])
    X_WO = RigidTransform(RotationMatrix.MakeZRotation(yaw), pose[:3])
    return PlacedObject(name=f"{kind}_{index}", shape=shape, X_WO=X_WO)


OBJECT_RGBA = Rgba(0.35, 0.55, 0.85, 1.0)


def draw_placed_object(meshcat, placed: PlacedObject, prefix: str = "guidance") -> str:
    """Draws a placed object (blue, opaque) at ``/<prefix>/objects/<name>``; returns the path."""
    path = f"/{prefix.strip('/')}/objects/{placed.name}"
    meshcat.SetObject(path, placed.shape, OBJECT_RGBA)
    meshcat.SetTransform(path, placed.X_W_ShapeCentre)
    return path


def place_object(gha_map, guidance_filter, root_context, meshcat, placed: PlacedObject, prefix: str = "guidance"):
    """Adds an object to the scene: updates R* (`GhaMap.update_for_object`), swaps the updated map into the
    filter (invalidating its cached voxels in `root_context`) and draws the object.

    Returns:
        The map's `ObjectUpdate` (its ``removed`` poses left R*).
    """
    update = gha_map.update_for_object(placed.shape, placed.X_W_ShapeCentre, name=placed.name)
    guidance_filter.SetGhaMap(root_context, gha_map)
    if meshcat is not None:
        draw_placed_object(meshcat, placed, prefix)
    return update


class ObjectPlacementControls:
    """Meshcat controls to place a box in the scene and update R* live, as the study's users did.

    Sliders set the box's size and its position on the table (x, y, yaw); the button ``Place box (update
    R*)`` adds it through `place_object` (R* updated by `GhaMap.update_for_object`, the filter's map
    swapped, the voxels redrawn at the next publish); ``Remove last object`` undoes the latest one with
    `GhaMap.remove_object`. The buttons are read with `Poll`, between simulation steps (a map update changes
    the context's parameters, which a system event may not do).
    """

    _PLACE = "Place box (update R*)"
    _REMOVE = "Remove last object"

    def __init__(self, meshcat, position_lower, position_upper, prefix: str = "guidance"):
        self._meshcat = meshcat
        self._prefix = prefix
        lower, upper = np.asarray(position_lower, float), np.asarray(position_upper, float)
        centre = 0.5 * (lower + upper)
        self._sliders = (
            ("Box x [m]", lower[0], upper[0], 0.01, centre[0]),
            ("Box y [m]", lower[1], upper[1], 0.01, centre[1]),
            ("Box yaw [deg]", -180.0, 180.0, 1.0, 0.0),
            ("Box size x [m]", 0.02, 0.5, 0.01, 0.1),
            ("Box size y [m]", 0.02, 0.5, 0.01, 0.1),
            ("Box height [m]", 0.02, 0.6, 0.01, 0.2),
        )
        for name, low, high, step, value in self._sliders:
            meshcat.AddSlider(name, low, high, step, value)
        meshcat.AddButton(self._PLACE)
        meshcat.AddButton(self._REMOVE)
        self._clicks = {self._PLACE: 0, self._REMOVE: 0}
        self._placed: list[PlacedObject] = []

    def Poll(self, gha_map, guidance_filter, root_context) -> list[str]:
        """Applies the clicks since the last poll; returns one message per change made."""
        messages = []
        for _ in range(self._NewClicks(self._PLACE)):
            x, y, yaw, size_x, size_y, height = (self._meshcat.GetSliderValue(s[0]) for s in self._sliders)
            placed = PlacedObject(
                name=f"placed_box_{len(self._placed)}_{len(gha_map.objects)}",
                shape=Box(size_x, size_y, height),
                X_WO=RigidTransform(RotationMatrix.MakeZRotation(np.radians(yaw)), [x, y, 0.0]),
            )
            update = place_object(gha_map, guidance_filter, root_context, self._meshcat, placed, self._prefix)
            self._placed.append(placed)
            messages.append(f"placed {placed.name}: {len(update.removed)} poses left R*")
        for _ in range(self._NewClicks(self._REMOVE)):
            if not self._placed:
                continue
            placed = self._placed.pop()
            gha_map.remove_object(placed.name)
            guidance_filter.SetGhaMap(root_context, gha_map)
            self._meshcat.Delete(f"/{self._prefix.strip('/')}/objects/{placed.name}")
            messages.append(f"removed {placed.name}")
        return messages

    def _NewClicks(self, button: str) -> int:
        clicks = self._meshcat.GetButtonClicks(button)
        new = clicks - self._clicks[button]
        self._clicks[button] = clicks
        return max(new, 0)

    def Delete(self):
        """Removes the controls from Meshcat."""
        for name, *_ in self._sliders:
            self._meshcat.DeleteSlider(name)
        self._meshcat.DeleteButton(self._PLACE)
        self._meshcat.DeleteButton(self._REMOVE)


def static_html(meshcat, title: str = "glfd guidance replay") -> str:
    """Meshcat's self-contained page (`StaticHtml`) with the legend added as a fixed overlay.

    The replay page has no control panel, so the legend that the live page shows as labels is written
    into the page itself.
    """
    page = meshcat.StaticHtml()
    items = "".join(f"<div>{html.escape(line)}</div>" for line in legend_lines())
    overlay = (
        f'<div id="glfd-legend" style="position:fixed;left:8px;bottom:8px;z-index:10;'
        f"background:rgba(255,255,255,0.85);font:13px sans-serif;padding:6px 8px;"
        f'border-radius:4px"><b>{html.escape(title)}</b>{items}</div>'
    )
    marker = "</body>"
    position = page.rfind(marker)
    return page[:position] + overlay + page[position:] if position >= 0 else page + overlay
