#!/usr/bin/env python3
"""Writes the URDFs of the UR family (models/<model>/<model>.urdf) from Universal Robots' published DH
parameters and link dimensions.

    python scripts/make_ur_models.py [--models-dir models] [--check]

Kinematics: the DH parameters of `glfd_drake.kinematics.ur` (UR's published table), written the way
models/ur5/ur5.urdf is (link frames are DH frames, joint i turns about z of DH frame i-1, base_link is DH
frame 0, tool0 DH frame 6), so the analytic IK and the plant agree exactly (`scenario.make_ur_arm` checks
it). Joint limits: +-2 pi, the elbow +-pi, as Universal Robots' ROS description; speed limits from each
model's data sheet (`UrParameters.velocity`).

Collision geometry (= visual), cylinders only, laid out like the hand-written UR5 (models/ur5/ur5.urdf,
which this script does not touch): the upper arm runs along x of upper_arm_link at the shoulder offset
along the joint axis, the forearm at shoulder offset - elbow offset, the wrist-1 housing up to the
joint-5 axis at d4. Offsets are those of Universal Robots' ROS description; radii are sized from each
model's published base diameter and joint sizes (`_GEOMETRY`). Two rules keep the links as clear of each
other as on the real arm, and the script checks them: the upper arm's shoulder housing starts outside the
base cylinder, and the forearm tube stays below the wrist-2 housing when wrist 1 folds back.

Inertials: the published link masses where known (`_GEOMETRY`), at the tube centres, with solid-cylinder
inertias (only kinematics and collisions use the plant).

`--check` compares the files with what the script would write (tests/test_ur_family.py does too).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

from glfd_drake.kinematics import ur

_HALF_PI = math.pi / 2


@dataclasses.dataclass(frozen=True)
class _Geometry:
    """A model's link layout (m) and masses (kg) beyond its DH parameters.

    shoulder_offset: the upper arm's plane along the joint-2 axis; elbow_offset: the forearm's plane that
    much back toward the base; the radii of the base, the shoulder and elbow housings, the two tubes and the
    wrists; masses of shoulder, upper arm, forearm, wrist 1, 2, 3 links and of the base.
    """

    shoulder_offset: float
    elbow_offset: float
    base_radius: float
    shoulder_radius: float
    upper_tube_radius: float
    elbow_radius: float
    forearm_tube_radius: float
    wrist_radius: float
    masses: tuple
    base_mass: float


# Offsets: ur_description's shoulder_offset / elbow_offset. Radii: half the published base diameters
# (UR3/UR3e 128 mm, UR5/UR5e 149 mm, UR10/UR10e/UR16e 190 mm, UR20/UR30 245 mm) and of the joint housings.
_GEOMETRY = {
    "ur3": _Geometry(0.1198, 0.0925, 0.064, 0.045, 0.035, 0.04, 0.032, 0.032, (2.0, 3.42, 1.26, 0.8, 0.8, 0.35), 2.0),
    "ur10": _Geometry(
        0.220941, 0.1719, 0.095, 0.075, 0.055, 0.06, 0.045, 0.045, (7.1, 12.7, 4.27, 2.0, 2.0, 0.365), 4.0
    ),
    "ur3e": _Geometry(
        0.12, 0.093, 0.064, 0.045, 0.035, 0.04, 0.032, 0.032, (1.98, 3.4445, 1.437, 0.871, 0.805, 0.261), 2.0
    ),
    "ur5e": _Geometry(
        0.138, 0.131, 0.075, 0.06, 0.05, 0.05, 0.045, 0.045, (3.761, 8.058, 2.846, 1.37, 1.3, 0.365), 4.0
    ),
    "ur10e": _Geometry(
        0.176, 0.137, 0.095, 0.075, 0.055, 0.06, 0.045, 0.045, (7.369, 13.051, 3.989, 2.1, 1.98, 0.615), 4.0
    ),
    "ur16e": _Geometry(
        0.176, 0.137, 0.095, 0.075, 0.06, 0.06, 0.05, 0.045, (7.369, 10.45, 4.321, 2.18, 2.033, 0.907), 4.0
    ),
    "ur20": _Geometry(
        0.26, 0.2134, 0.1225, 0.1, 0.08, 0.075, 0.06, 0.06, (16.343, 29.632, 7.879, 3.054, 3.126, 0.846), 8.0
    ),
    "ur30": _Geometry(
        0.26, 0.2134, 0.1225, 0.1, 0.085, 0.075, 0.065, 0.06, (16.343, 29.632, 7.879, 3.054, 3.126, 0.846), 8.0
    ),
}
GENERATED_MODELS = tuple(_GEOMETRY)
# The URDF's effort limits (N m; nothing in this package uses them): the data sheets' joint size classes.
_NOMINAL_TORQUES = {
    "ur3": (56, 56, 28, 12, 12, 12),
    "ur3e": (56, 56, 28, 12, 12, 12),
    "ur5e": (150, 150, 150, 28, 28, 28),
    "ur10": (330, 330, 150, 56, 56, 56),
    "ur10e": (330, 330, 150, 56, 56, 56),
    "ur16e": (330, 330, 150, 56, 56, 56),
    "ur20": (738, 738, 433, 150, 150, 150),
    "ur30": (738, 738, 433, 150, 150, 150),
}

_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
_LINKS = (
    "base_link",
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
)
_MATERIAL = {"base_link": "ur_dark", "upper_arm_link": "ur_grey", "forearm_link": "ur_grey"}


def _f(value: float) -> str:
    """The shortest text that reads back as the same double (so the plant's kinematics are exactly DH)."""
    text = repr(float(value) + 0.0)  # + 0.0: no "-0.0"
    return text[:-2] if text.endswith(".0") else text


def _xyz(values) -> str:
    return " ".join(_f(v) for v in values)


def _cylinder(name, xyz, rpy, radius, length, material):
    origin = f'<origin xyz="{_xyz(xyz)}" rpy="{_xyz(rpy)}"/>'
    geometry = f'<geometry><cylinder radius="{_f(radius)}" length="{_f(length)}"/></geometry>'
    return (
        f'    <visual name="{name}">\n      {origin}\n      {geometry}\n'
        f'      <material name="{material}"/>\n    </visual>\n'
        f'    <collision name="{name}">\n      {origin}\n      {geometry}\n    </collision>\n'
    )


def _inertial(mass, xyz, radius, length, along_x=False):
    """A solid cylinder's inertia about its centre (axis z, or x when along_x)."""
    axial = 0.5 * mass * radius**2
    transverse = mass * (3 * radius**2 + length**2) / 12.0
    ixx, iyy, izz = (axial, transverse, transverse) if along_x else (transverse, transverse, axial)
    return (
        f'    <inertial>\n      <origin xyz="{_xyz(xyz)}" rpy="0 0 0"/>\n      <mass value="{_f(mass)}"/>\n'
        f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0" izz="{_f(izz)}"/>\n    </inertial>\n'
    )


def _check_layout(params: ur.UrParameters, g: _Geometry) -> None:
    forearm_plane = g.shoulder_offset - g.elbow_offset
    problems = []
    if not 0.0 < forearm_plane < params.d4:
        problems.append(f"forearm plane {forearm_plane:.4f} m is not between 0 and d4 = {params.d4}")
    if g.shoulder_offset - g.shoulder_radius <= g.base_radius:
        problems.append("the upper arm's shoulder housing reaches into the base cylinder")
    if forearm_plane + g.forearm_tube_radius >= params.d4 - g.wrist_radius - 1e-3:
        problems.append("the forearm tube would touch the wrist-2 housing when wrist 1 folds back")
    if problems:
        raise ValueError(f"{params.name}: " + "; ".join(problems))


def urdf_text(name: str) -> str:
    """The URDF of one model of `GENERATED_MODELS`."""
    params, g = ur.ur_model(name), _GEOMETRY[name]
    _check_layout(params, g)
    d1, a2, a3, d4, d5, d6 = params.d1, params.a2, params.a3, params.d4, params.d5, params.d6
    s, forearm = g.shoulder_offset, g.shoulder_offset - g.elbow_offset
    base_height = max(0.5 * d1, d1 - g.shoulder_radius - 0.01)
    housing_bottom = base_height - 0.03
    links = {}
    links["base_link"] = _inertial(g.base_mass, (0, 0, base_height / 2), g.base_radius, base_height) + _cylinder(
        "base_link_base", (0, 0, base_height / 2), (0, 0, 0), g.base_radius, base_height, "ur_dark"
    )
    joint1_length = d1 + g.shoulder_radius - housing_bottom
    links["shoulder_link"] = (
        _inertial(g.masses[0], (0, 0, d1), g.shoulder_radius, joint1_length)
        + _cylinder(
            "shoulder_link_joint1_housing",
            (0, 0, housing_bottom + joint1_length / 2),
            (0, 0, 0),
            g.shoulder_radius,
            joint1_length,
            "ur_blue",
        )
        + _cylinder(
            "shoulder_link_joint2_housing",
            (0, -(s - g.shoulder_radius) / 2, d1),
            (_HALF_PI, 0, 0),
            g.shoulder_radius,
            s - g.shoulder_radius,
            "ur_blue",
        )
    )
    links["upper_arm_link"] = (
        _inertial(g.masses[1], (a2 / 2, 0, s), g.upper_tube_radius, abs(a2), along_x=True)
        + _cylinder(
            "upper_arm_link_shoulder_housing", (0, 0, s), (0, 0, 0), g.shoulder_radius, 2 * g.shoulder_radius, "ur_blue"
        )
        + _cylinder("upper_arm_link_tube", (a2 / 2, 0, s), (0, _HALF_PI, 0), g.upper_tube_radius, abs(a2), "ur_grey")
        + _cylinder(
            "upper_arm_link_elbow_housing", (a2, 0, s), (0, 0, 0), g.shoulder_radius, 2 * g.shoulder_radius, "ur_blue"
        )
    )
    links["forearm_link"] = (
        _inertial(g.masses[2], (a3 / 2, 0, forearm), g.forearm_tube_radius, abs(a3), along_x=True)
        + _cylinder(
            "forearm_link_elbow_housing", (0, 0, forearm), (0, 0, 0), g.elbow_radius, 2 * g.wrist_radius, "ur_blue"
        )
        + _cylinder(
            "forearm_link_tube", (a3 / 2, 0, forearm), (0, _HALF_PI, 0), g.forearm_tube_radius, abs(a3), "ur_grey"
        )
        + _cylinder(
            "forearm_link_wrist1_housing", (a3, 0, forearm), (0, 0, 0), g.wrist_radius, 2 * g.wrist_radius, "ur_blue"
        )
    )
    wrist1_length = 2.2 * g.wrist_radius
    links["wrist_1_link"] = _inertial(g.masses[3], (0, 0, d4), g.wrist_radius, wrist1_length) + _cylinder(
        "wrist_1_link_housing", (0, 0, d4), (0, 0, 0), g.wrist_radius, wrist1_length, "ur_blue"
    )
    wrist2_length = d5 + g.wrist_radius
    links["wrist_2_link"] = _inertial(g.masses[4], (0, 0, d5), g.wrist_radius, wrist2_length) + _cylinder(
        "wrist_2_link_housing", (0, 0, wrist2_length / 2), (0, 0, 0), g.wrist_radius, wrist2_length, "ur_blue"
    )
    wrist3_length = min(1.05 * g.wrist_radius, d6 - 0.02)
    flange_radius = 0.7 * g.wrist_radius
    links["wrist_3_link"] = (
        _inertial(g.masses[5], (0, 0, d6 - wrist3_length / 2), g.wrist_radius, wrist3_length)
        + _cylinder(
            "wrist_3_link_housing",
            (0, 0, d6 - 0.01 - wrist3_length / 2),
            (0, 0, 0),
            g.wrist_radius,
            wrist3_length,
            "ur_blue",
        )
        + _cylinder("wrist_3_link_flange", (0, 0, d6 - 0.005), (0, 0, 0), flange_radius, 0.01, "ur_dark")
    )

    # Joint i+1's origin is the constant part Tz(d_i) Tx(a_i) Rx(alpha_i) of link i (see models/ur5/ur5.urdf).
    origins = [((0, 0, 0), (0, 0, 0))] + [
        ((a, 0, d), (alpha, 0, 0)) for a, d, alpha in zip(params.a[:5], params.d[:5], params.alpha[:5])
    ]
    lower, upper, velocity = params.lower, params.upper, params.velocity
    efforts = _NOMINAL_TORQUES[name]
    joints = ""
    for index, joint in enumerate(_JOINTS):
        xyz, rpy = origins[index]
        joints += (
            f'  <joint name="{joint}" type="revolute">\n'
            f'    <parent link="{_LINKS[index]}"/>\n    <child link="{_LINKS[index + 1]}"/>\n'
            f'    <origin xyz="{_xyz(xyz)}" rpy="{_xyz(rpy)}"/>\n    <axis xyz="0 0 1"/>\n'
            f'    <limit lower="{_f(lower[index])}" upper="{_f(upper[index])}" effort="{efforts[index]}" '
            f'velocity="{float(velocity[index])!r}"/>\n    <dynamics damping="0" friction="0"/>\n  </joint>\n'
        )
    body = "".join(f'  <link name="{link}">\n{links[link]}  </link>\n' for link in _LINKS)
    d_text, a_text = (", ".join(_f(v) for v in values) for values in (params.d, params.a))
    speeds = ", ".join(f"{math.degrees(v):.0f}" for v in velocity)
    header = (
        '<?xml version="1.0"?>\n<!--\n'
        f"  {name.upper()} written by scripts/make_ur_models.py (do not edit: regenerate) from\n"
        f"  Universal Robots' published DH parameters d = [{d_text}],\n"
        f"  a = [{a_text}], alpha = [pi/2, 0, 0, pi/2, -pi/2, 0]\n"
        f"  (link frames are DH frames, as in models/ur5/ur5.urdf); joint limits +-2 pi (elbow +-pi); joint speeds\n"
        f"  [{speeds}] deg/s; cylinder collision geometry with the upper arm {_f(s)} m and the forearm\n"
        f"  {_f(forearm)} m along the joint axes from the DH frames (radii: see the script).\n-->\n"
    )
    materials = (
        '  <material name="ur_grey"><color rgba="0.75 0.76 0.78 1"/></material>\n'
        '  <material name="ur_blue"><color rgba="0.36 0.62 0.86 1"/></material>\n'
        '  <material name="ur_dark"><color rgba="0.2 0.2 0.22 1"/></material>\n'
    )
    tool0 = (
        '  <link name="tool0"/>\n  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">\n'
        f'    <parent link="wrist_3_link"/>\n    <child link="tool0"/>\n    <origin xyz="0 0 {_f(d6)}" rpy="0 0 0"/>\n'
        "  </joint>\n"
    )
    return header + f'<robot name="{name}">\n' + materials + body + joints + tool0 + "</robot>\n"


def model_path(models_dir, name: str) -> Path:
    return Path(models_dir) / name / f"{name}.urdf"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models-dir", default=str(Path(__file__).resolve().parent.parent / "models"))
    parser.add_argument("--check", action="store_true", help="only compare the files with what would be written")
    args = parser.parse_args(argv)
    stale = []
    for name in GENERATED_MODELS:
        path, text = model_path(args.models_dir, name), urdf_text(name)
        if args.check:
            if not path.is_file() or path.read_text() != text:
                stale.append(str(path))
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(f"wrote {path}")
    if stale:
        print("out of date (run scripts/make_ur_models.py): " + ", ".join(stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
