"""The guidance GUI in a real headless Chromium: what the browser shows is what the filter says.

A fixed camera looks at the task space; three.js itself (in the page) projects world points to pixels, so the
check does not depend on our idea of Meshcat's camera. Voxels are drawn opaque here (opacity 1) so their
colour is unambiguous; the scene (with its red wall) is hidden so only guidance geometry can be red.
"""

import json
import os
import time
from pathlib import Path

import numpy as np
import pytest
from chromium_cdp import CHROMIUM, HeadlessChromium
from guidance_testing import cached_reference_map, map_cache_directory
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.systems.analysis import Simulator
from scipy.spatial.transform import Rotation

from glfd_drake.cli import main
from glfd_drake.demo import Demonstration
from glfd_drake.diagrams import build_guidance_diagram
from glfd_drake.guidance import visible_voxels
from glfd_drake.systems.pose_sources import DemoPoseSource
from glfd_drake.visualization.guidance_meshcat import GuidanceMeshcat, parse_object_spec, place_object

pytestmark = [
    pytest.mark.browser,
    pytest.mark.slow,
    pytest.mark.skipif(
        not os.path.exists(CHROMIUM),
        reason="needs Debian's Chromium at /usr/bin/chromium (install it: apt-get install -y chromium)",
    ),
]

CAMERA_IN_WORLD = [1.45, -1.15, 1.15]
CAMERA_TARGET = [0.55, 0.0, 0.25]
HUD_BOTTOM = 0.30  # fraction of the height: the head-up text lives above this line


def _node_js(path: str) -> str:
    """JavaScript for the scene-tree node of a Drake Meshcat path (null if absent; never creates it)."""
    parts = json.dumps([p for p in path.split("/") if p])
    return (
        f"(() => {{ let n = viewer.scene_tree; for (const p of {parts}) "
        f"{{ n = n.children[p]; if (!n) return null; }} return n; }})()"
    )


def _mesh_count_js(path: str) -> str:
    """Vertex count of the mesh at `path` as the browser has it, or -1."""
    return (
        f"(() => {{ const n = {_node_js(path + '/<object>')}; if (!n || !n.object.geometry) return -1; "
        f"return n.object.geometry.attributes.position.count; }})()"
    )


def _project(browser, points) -> np.ndarray:
    """(N, 3) world points -> (N, 2) pixel (u, v) via the page's own camera."""
    script = (
        "(() => { const cam = viewer.camera; cam.updateWorldMatrix(true, false); const V = cam.position.constructor;"
        " const rect = viewer.renderer.domElement.getBoundingClientRect();"
        # Drake's world is the frame of the scene tree's root (three.js is y-up; Meshcat rotates the root).
        " const root = viewer.scene_tree.object; root.updateWorldMatrix(true, false);"
        " const rootMatrix = root.matrixWorld;"
        f" return {json.dumps(np.asarray(points, float).tolist())}.map(p => {{"
        " const v = new V(p[0], p[1], p[2]).applyMatrix4(rootMatrix).project(cam);"
        " return [rect.left + (v.x + 1) / 2 * rect.width, rect.top + (1 - v.y) / 2 * rect.height]; }); })()"
    )
    return np.asarray(browser.evaluate(script), dtype=float).reshape(-1, 2)


def _reddish(rgb: np.ndarray) -> np.ndarray:
    """The voxel colours (red, orange, purple-red, lit and shaded): a saturated hue in the red family,
    from purple (290 deg) through red (0) to orange (40 deg); greys (background, grid) are unsaturated."""
    top, bottom = rgb.max(axis=-1), rgb.min(axis=-1)
    chroma = top - bottom
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        hue = np.where(
            top == r,
            60.0 * ((g - b) / chroma % 6.0),
            np.where(top == g, 60.0 * ((b - r) / chroma + 2.0), 60.0 * ((r - g) / chroma + 4.0)),
        )
        saturation = np.where(top > 0, chroma / top, 0.0)
    return (top > 0.15) & (saturation > 0.45) & ((hue <= 40.0) | (hue >= 290.0))


def _patch(image, uv, radius=1):
    u, v = int(round(uv[0])), int(round(uv[1]))
    return image[max(v - radius, 0) : v + radius + 1, max(u - radius, 0) : u + radius + 1].reshape(-1, 3)


@pytest.fixture(scope="module")
def browser():
    chromium = HeadlessChromium(width=960, height=720)
    yield chromium
    chromium.close()


@pytest.fixture(scope="module")
def map_directory(request):
    return map_cache_directory(request)


@pytest.fixture(scope="module")
def guided(map_directory, browser):
    """A running guidance diagram (opaque voxels) whose replay holds a nominal, then a tilted orientation."""
    gha_map = cached_reference_map(map_directory)
    meshcat = Meshcat(MeshcatParams(host="localhost"))
    p_WT = np.array([0.45, 0.05, 0.25])
    down = Rotation.from_euler("x", np.pi)
    tilted = Rotation.from_rotvec(np.radians(45) * np.array([0.0, 1.0, 0.0])) * down  # toward +x
    t = np.array([0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.01, 1.2, 1.4, 1.6, 1.8, 2.0])
    X = np.tile(np.eye(4), (len(t), 1, 1))
    X[:, :3, 3] = p_WT
    X[:6, :3, :3] = down.as_matrix()
    X[6:, :3, :3] = tilted.as_matrix()
    source = DemoPoseSource.replay(Demonstration.from_poses(t, X))
    diagram = build_guidance_diagram(
        gha_map.scenario,
        gha_map,
        source,
        meshcat,
        filter_options=dict(far_opacity=1.0, near_opacity=1.0),
        gui_options=dict(opacity_levels=(1.0,)),
    )
    simulator = Simulator(diagram)
    simulator.Initialize()
    for path in ("/drake/scene", "/Grid", "/Axes"):
        meshcat.SetProperty(path, "visible", False)
    meshcat.SetCameraPose(CAMERA_IN_WORLD, CAMERA_TARGET)
    browser.navigate(meshcat.web_url())
    browser.wait_for("typeof viewer !== 'undefined' && viewer.scene_tree !== undefined")
    return dict(
        gha_map=gha_map,
        meshcat=meshcat,
        diagram=diagram,
        simulator=simulator,
        gui=diagram.GetSubsystemByName("guidance_meshcat"),
    )


def _wait_for_drawn_voxels(browser, gui):
    """Blocks until the browser holds exactly the meshes the GUI last sent (vertex counts match)."""
    meshes = gui.drawn_voxel_meshes()
    checks = " && ".join(
        f"({_mesh_count_js(path)} === {24 * len(indices)}) && {_node_js(path)}.object.visible"
        for path, indices in meshes.items()
    )
    browser.wait_for(checks or "true", timeout=30)
    return meshes


def _check_pixels(browser, guided, expected):
    """Screenshot; every shown voxel's centre pixel is reddish, every empty grid position's is not."""
    gha_map = guided["gha_map"]
    meshcat = guided["meshcat"]
    meshcat.Flush()
    image = browser.screenshot()
    height, width = image.shape[:2]
    X_WT = guided["diagram"].GetOutputPort("X_WT").Eval(guided["simulator"].get_context()).GetAsMatrix4()
    tool_pixels = _project(browser, [X_WT[:3, 3] - s * X_WT[:3, 2] for s in np.linspace(0, 0.15, 8)])

    def usable(uv):
        inside = (uv[:, 0] > 3) & (uv[:, 0] < width - 3) & (uv[:, 1] > HUD_BOTTOM * height) & (uv[:, 1] < height - 3)
        near_tool = np.min(np.linalg.norm(uv[:, None, :] - tool_pixels[None], axis=2), axis=1) < 14
        return inside & ~near_tool

    shown_uv = _project(browser, expected.positions)
    keep = usable(shown_uv)
    red_shown = [np.median(_reddish(_patch(image, uv))) > 0.5 for uv in shown_uv[keep]]
    assert keep.sum() >= 10, "too few voxels in view to mean anything"
    assert np.mean(red_shown) >= 0.97, f"{np.sum(~np.array(red_shown))} shown voxels not red"

    # Empty grid positions: far (in the image) from every shown voxel's projected cube.
    positions = np.unique(np.round(gha_map.positions, 9), axis=0)
    shown_keys = {tuple(np.round(p, 9)) for p in expected.positions}
    hidden_keys = {tuple(np.round(p, 9)) for p in gha_map.positions[expected.hidden_indices]}
    empty = np.array([p for p in positions if tuple(p) not in shown_keys])
    half = 0.5 * 0.88 * expected.voxel_size
    corners = np.array([[x, y, z] for x in (-half, half) for y in (-half, half) for z in (-half, half)])
    cube_uv = _project(browser, (expected.positions[:, None, :] + corners[None]).reshape(-1, 3))
    cube_uv = cube_uv.reshape(len(expected.positions), 8, 2)
    lower, upper = cube_uv.min(axis=1) - 4, cube_uv.max(axis=1) + 4
    empty_uv = _project(browser, empty)
    covered = np.any(
        np.all((empty_uv[:, None, :] >= lower[None]) & (empty_uv[:, None, :] <= upper[None]), axis=2), axis=1
    )
    check = usable(empty_uv) & ~covered
    assert check.sum() >= 10, "too few empty positions in view to mean anything"
    red_empty = [np.mean(_reddish(_patch(image, uv))) > 0.5 for uv in empty_uv[check]]
    assert not any(red_empty), f"{sum(red_empty)} empty positions drawn red"
    checked_hidden = sum(tuple(p) in hidden_keys for p in empty[check])
    return image, int(keep.sum()), int(check.sum()), checked_hidden


def _expected(guided):
    gha_map = guided["gha_map"]
    X_WT = guided["diagram"].GetOutputPort("X_WT").Eval(guided["simulator"].get_context()).GetAsMatrix4()
    return visible_voxels(
        X_WT, gha_map.poses, gha_map.pose_class, voxel_size=gha_map.grid_resolution, far_opacity=1.0, near_opacity=1.0
    )


def test_browser_shows_red_voxels_exactly_where_the_filter_says_for_two_orientations(browser, guided):
    guided["simulator"].AdvanceTo(0.5)
    nominal = _expected(guided)
    assert nominal.same_voxels_as(guided["diagram"].GetOutputPort("voxels").Eval(guided["simulator"].get_context()))
    _wait_for_drawn_voxels(browser, guided["gui"])
    _, shown, empty, _ = _check_pixels(browser, guided, nominal)

    guided["simulator"].AdvanceTo(1.5)
    tilted = _expected(guided)
    assert not tilted.same_voxels_as(nominal)  # the layer changed with the orientation
    _wait_for_drawn_voxels(browser, guided["gui"])
    _check_pixels(browser, guided, tilted)
    # The status line is in the page: the head-up text for the current status is visible, no other is.
    gui = guided["gui"]
    status_path = gui.status_path(tilted.status_text)
    browser.wait_for(f"{_node_js(status_path)}.object.visible")
    for status, path in gui._status_paths.items():
        if status != tilted.status_text:
            assert browser.evaluate(f"{_node_js(path)}.object.visible") is False


def test_placing_an_object_refreshes_the_voxels_in_the_browser(browser, guided):
    guided["simulator"].AdvanceTo(1.6)
    before = _expected(guided)
    gha_map = guided["gha_map"]
    root_context = guided["simulator"].get_mutable_context()
    # A box under a reproducible pose of the layer now shown, away from the tool.
    X_WT = guided["diagram"].GetOutputPort("X_WT").Eval(root_context).GetAsMatrix4()
    layer = np.flatnonzero((gha_map.tool_axes @ X_WT[:3, 2] > 0.99) & (gha_map.pose_class == 0))
    target = layer[np.argmin(np.linalg.norm(gha_map.positions[layer] - [0.4, -0.25, 0.25], axis=1))]
    x, y, z = gha_map.positions[target]
    update = place_object(
        gha_map,
        guided["diagram"].GetSubsystemByName("guidance_voxel_filter"),
        root_context,
        guided["meshcat"],
        parse_object_spec(f"box:0.16,0.16,{z + 0.02:.3f}@{x:.3f},{y:.3f},0.0,0"),
    )
    guided["meshcat"].SetProperty("/guidance/objects", "visible", False)  # keep only voxels coloured
    assert len(update.removed) > 0
    guided["simulator"].AdvanceTo(1.7)
    after = _expected(guided)
    newly_red = set(after.indices.tolist()) - set(before.indices.tolist())
    assert newly_red, "the object removed no poses of this orientation layer from R*"
    _wait_for_drawn_voxels(browser, guided["gui"])
    _check_pixels(browser, guided, after)


def test_html_replay_page_renders_without_a_server(browser, map_directory, tmp_path):
    cached_reference_map(map_directory)  # (re)builds the map file if it is missing or stale
    map_path = Path(map_directory) / "hap_reference_wall.npz"
    t = np.linspace(0.0, 1.0, 11)
    X = np.tile(np.eye(4), (len(t), 1, 1))
    X[:, :3, :3] = Rotation.from_euler("x", np.pi).as_matrix()
    X[:, :3, 3] = np.linspace([0.35, -0.3, 0.25], [0.75, 0.3, 0.25], len(t))
    demo_path = tmp_path / "demo.csv"
    Demonstration.from_poses(t, X).to_csv(demo_path)
    html_path = tmp_path / "replay.html"
    record_path = tmp_path / "recorded.csv"
    assert (
        main(
            [
                "guide",
                str(map_path),
                "--source",
                f"replay:{demo_path}",
                "--html",
                str(html_path),
                "--record",
                str(record_path),
                "--realtime",
                "0",
            ]
        )
        == 0
    )
    recorded = Demonstration.from_csv(record_path)
    np.testing.assert_allclose(recorded.p[-1], X[-1, :3, 3], atol=1e-9)
    browser.navigate(html_path.as_uri())
    browser.wait_for("typeof viewer !== 'undefined' && document.getElementById('glfd-legend') !== null")
    # The recorded voxel sets, the tool and the head-up status arrived with the page (no server).
    browser.wait_for(f"{_mesh_count_js('/guidance/tool/shaft')} > 0")
    count = browser.wait_for(
        f"(() => {{ const n = {_node_js('/guidance/recorded')}; return n ? Object.keys(n.children).length : 0; }})()"
    )
    assert count >= 2  # the line crosses several voxel sets
    # Paused at a moment of the replay, the page shows exactly the voxels the filter gave at that moment.
    gha_map = cached_reference_map(map_directory)

    def ids_of(X_WT):
        return visible_voxels(X_WT, gha_map.poses, gha_map.pose_class, voxel_size=gha_map.grid_resolution)

    grouping = GuidanceMeshcat(Meshcat(MeshcatParams(host="localhost")), show_hud=False)

    def pose_at(moment):  # the demo is a straight line at a constant orientation
        pose = X[0].copy()
        pose[:3, 3] = [np.interp(moment, t, X[:, k, 3]) for k in range(3)]
        return pose

    checked = 0
    for moment in (0.27, 0.52, 0.77):
        around = [ids_of(pose_at(moment + dt)) for dt in (-0.04, 0.0, 0.04)]
        if not all(v.same_voxels_as(around[1]) for v in around):
            continue  # a switch happens near this moment; the frame quantisation could show either
        expected_vertices = 24 * sum(len(rows) for rows in grouping.GroupVoxels(around[1]).values())
        browser.evaluate(f"viewer.animator.pause(); viewer.animator.seek({moment}); true")
        visible_vertices = browser.wait_for(
            "(() => { const root = " + _node_js("/guidance/recorded") + "; let total = 0;"
            " for (const k in root.children) { const group = root.children[k]; if (!group.object.visible) continue;"
            " for (const c in group.children) { const o = group.children[c].children['<object>'];"
            " if (o && o.object.geometry) total += o.object.geometry.attributes.position.count; } }"
            f" return total === {expected_vertices} ? total : 0; }})()",
            timeout=10,
        )
        assert visible_vertices == expected_vertices
        checked += 1
    assert checked >= 1
    browser.call(
        "Runtime.evaluate",
        expression="viewer.set_property(['Cameras','default','rotated','<object>'],'position', [1.9, 1.45, 1.5])",
    )  # three.js y-up camera coordinates
    time.sleep(0.5)
    image = browser.screenshot()
    assert np.mean(_reddish(image)) > 0.002, "no voxel colour in the rendered replay page"


def _click_meshcat_button(browser, name: str):
    """Clicks a Meshcat control-panel button the way a user does (dat.gui's click handler)."""
    script = (
        "(() => { const names = [...document.querySelectorAll('.dg li.function .property-name')];"
        f" const label = names.find(e => e.textContent === {json.dumps(name)});"
        " if (!label) return false;"
        " label.click(); return true; })()"
    )
    assert browser.wait_for(script, timeout=10)


def test_object_placement_buttons_update_r_star_from_the_browser(browser, guided):
    from glfd_drake.visualization.guidance_meshcat import ObjectPlacementControls

    gha_map, meshcat = guided["gha_map"], guided["meshcat"]
    simulator, diagram = guided["simulator"], guided["diagram"]
    root_context = simulator.get_mutable_context()
    guidance_filter = diagram.GetSubsystemByName("guidance_voxel_filter")
    controls = ObjectPlacementControls(meshcat, gha_map.positions.min(axis=0), gha_map.positions.max(axis=0))
    browser.navigate(meshcat.web_url())  # (another test may have opened a replay file)
    browser.wait_for("typeof viewer !== 'undefined' && viewer.scene_tree !== undefined")
    try:
        X_WT = diagram.GetOutputPort("X_WT").Eval(root_context).GetAsMatrix4()
        layer = np.flatnonzero((gha_map.tool_axes @ X_WT[:3, 2] > 0.99) & (gha_map.pose_class == 0))
        target = layer[np.argmin(np.linalg.norm(gha_map.positions[layer] - [0.35, 0.3, 0.25], axis=1))]
        x, y, z = gha_map.positions[target]
        for name, value in (("Box x [m]", x), ("Box y [m]", y), ("Box height [m]", z + 0.02)):
            meshcat.SetSliderValue(name, value)
        before = diagram.GetOutputPort("voxels").Eval(root_context)
        _click_meshcat_button(browser, "Place box (update R*)")
        deadline = time.monotonic() + 10
        messages = []
        while not messages and time.monotonic() < deadline:
            time.sleep(0.1)
            messages = controls.Poll(gha_map, guidance_filter, root_context)
        assert messages and messages[0].startswith("placed placed_box_0")
        placed = diagram.GetOutputPort("voxels").Eval(root_context)
        assert target in placed.indices and not placed.same_voxels_as(before)
        _click_meshcat_button(browser, "Remove last object")
        messages = []
        deadline = time.monotonic() + 10
        while not messages and time.monotonic() < deadline:
            time.sleep(0.1)
            messages = controls.Poll(gha_map, guidance_filter, root_context)
        assert messages == ["removed placed_box_0_1"]
        assert diagram.GetOutputPort("voxels").Eval(root_context).same_voxels_as(before)
    finally:
        controls.Delete()
