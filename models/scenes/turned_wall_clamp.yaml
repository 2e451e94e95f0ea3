# Example scene "turned wall and clamp": the default cell with its wall moved and turned 35 degrees about z,
# and a toggle clamp fixture on the table.  A variation of the default scene for trying the tools on a
# cell they were not written for (tests/test_example_scenes.py builds a map of it).
#
# World frame: origin at the UR5's base_link (the DH base frame) on the table-top surface, z up, x pointing
# away from the robot over the workbench.  The table top (1.2 m x 0.8 m) spans x -0.15..1.05, y -0.4..0.4
# and lies below z = 0.
#
# Thin obstacles near the reachable region: the wall is 0.02 m thick, the clamp arm a 0.015 m plate and
# its spindle a 0.016 m rod (package://glfd_drake/objects/clamp.sdf).
scenario:
  robot_model_instance: ur5
  tcp_frame: tcp
  # The default scene's home: elbow up, tool pointing straight down at the TCP position
  # (0.35, -0.10915, 0.40) m, above the wall's top (z = 0.30) and clear of the clamp (load_scenario checks).
  home_configuration: [0.0, -1.348107221728406, -1.3206501123958243, -2.04363164626046, 1.5707963267948966, -1.5707963267948966]
  directives:
  - add_model:
      name: ur5
      file: package://glfd_drake/ur5/ur5.urdf
  - add_weld:
      parent: world
      child: ur5::base_link
  - add_model:
      name: weld_tool
      file: package://glfd_drake/tools/weld_tool.sdf
  - add_weld:
      parent: ur5::tool0
      child: weld_tool::body
      X_PC:
        translation: [0.0, 0.0, 0.0]
        rotation: !Rpy { deg: [0.0, 0.0, 0.0] }
  - add_model:
      name: workbench
      file: package://glfd_drake/objects/workbench.sdf
  - add_weld:
      parent: world
      child: workbench::top
      X_PC:
        translation: [0.45, 0.0, 0.0]
  # The wall (0.02 m x 0.4 m x 0.3 m) stands at (0.50, 0.05) on the table, turned 35 degrees about z: its
  # face normal (wall x) points along (cos 35, sin 35, 0) = (0.819, 0.574, 0) and its ends are at
  # (0.385, 0.214) and (0.615, -0.114).
  - add_model:
      name: wall
      file: package://glfd_drake/objects/wall.sdf
  - add_weld:
      parent: world
      child: wall::wall
      X_PC:
        translation: [0.50, 0.05, 0.0]
        rotation: !Rpy { deg: [0.0, 0.0, 35.0] }
  # The clamp's base block stands at (0.66, -0.26) on the table, its arm (top at z = 0.205) reaching
  # toward the robot's side along world (-cos 30, sin 30): the pad hangs at about (0.565, -0.205, 0.09).
  - add_model:
      name: clamp
      file: package://glfd_drake/objects/clamp.sdf
  - add_weld:
      parent: world
      child: clamp::clamp
      X_PC:
        translation: [0.66, -0.26, 0.0]
        rotation: !Rpy { deg: [0.0, 0.0, 150.0] }
  # The demonstration Sawyer stands beside the table's +y edge, facing across it (-y): from the default place
  # beside the -y edge the wall, turned toward it, would stand between the Sawyer and the validation path's
  # far side (and the clamp in front of it).
  sawyer_base:
    translation: [0.45, 0.55, 0.0]
    rotation: !Rpy { deg: [0.0, 0.0, -90.0] }
  # TCP positions over the workbench in front of the robot, 5 cm grid, 13 x 17 x 10 positions x 5 tool
  # orientations (down, and 45 degrees toward +x, +y, -x, -y) = 11,050 poses.
  task_space:
    lower: [0.25, -0.40, 0.05]
    upper: [0.85, 0.40, 0.50]
    step: 0.05
    nominal_axes: [[0.0, 0.0, -1.0]]
    tilt_angles_deg: [45.0]
    tilt_azimuths_deg: [0.0, 90.0, 180.0, 270.0]
    include_nominal: true
  # ball_radius 0.08 m > step * sqrt(2) = 0.0707 m: a pose's neighbours are the 18 positions of its
  # 3 x 3 x 3 block that share a face or an edge with it (not the 8 corners at step * sqrt(3) = 0.087 m),
  # each in all 5 orientations.
  map:
    epsilon: 1.0
    ball_radius: 0.08
    max_subspaces: 5
    num_roots: 5
    c_max: 5.0
    zeta: 6.0
    edge_step: 0.1
    seed: 0
