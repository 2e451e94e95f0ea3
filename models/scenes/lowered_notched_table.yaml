# Example scene "lowered robot, notched table": the UR5 stands on a mounting plate 0.10 m below the work
# surface, in a notch cut out of the table's back edge, with the default scene's wall on the table.  A
# variation of the default scene for trying the tools on a cell they were not written for
# (tests/test_example_scenes.py builds a map of it).
#
# World frame: origin on the floor below the robot, z up, x pointing away from the robot over the table.
# The work surface is at z = 0.76 (package://glfd_drake/objects/notched_table.sdf, 1.2 m x 0.8 m, spanning
# x -0.22..0.98, y -0.4..0.4, with a 0.44 m x 0.44 m notch around the robot); the robot's base_link (the
# DH base frame) is at (0, 0, 0.66), 0.10 m lower, on the plate at the bottom of the notch.
scenario:
  robot_model_instance: ur5
  tcp_frame: tcp
  # The default scene's home relative to the base: elbow up, tool pointing straight down at the TCP
  # position (0.35, -0.10915, 1.06) m, 0.30 m above the work surface (load_scenario checks it is free).
  home_configuration: [0.0, -1.348107221728406, -1.3206501123958243, -2.04363164626046, 1.5707963267948966, -1.5707963267948966]
  directives:
  - add_model:
      name: ur5
      file: package://glfd_drake/ur5/ur5.urdf
  - add_weld:
      parent: world
      child: ur5::base_link
      X_PC:
        translation: [0.0, 0.0, 0.66]
  - add_model:
      name: weld_tool
      file: package://glfd_drake/tools/weld_tool.sdf
  - add_weld:
      parent: ur5::tool0
      child: weld_tool::body
  - add_model:
      name: workbench
      file: package://glfd_drake/objects/notched_table.sdf
  - add_weld:
      parent: world
      child: workbench::top
      X_PC:
        translation: [0.38, 0.0, 0.76]
  # The default scene's wall, 0.45 m in front of the robot on the work surface (x 0.44..0.46,
  # y -0.2..0.2, z 0.76..1.06).
  - add_model:
      name: wall
      file: package://glfd_drake/objects/wall.sdf
  - add_weld:
      parent: world
      child: wall::wall
      X_PC:
        translation: [0.45, 0.0, 0.76]
  # TCP positions over the work surface in front of the robot (0.05..0.50 m above it), 5 cm grid,
  # 13 x 17 x 10 positions x 5 tool orientations (down, and 45 degrees toward +x, +y, -x, -y) = 11,050 poses.
  task_space:
    lower: [0.25, -0.40, 0.81]
    upper: [0.85, 0.40, 1.26]
    step: 0.05
    nominal_axes: [[0.0, 0.0, -1.0]]
    tilt_angles_deg: [45.0]
    tilt_azimuths_deg: [0.0, 90.0, 180.0, 270.0]
    include_nominal: true
  # The default scene's map parameters (ball_radius between step * sqrt(2) and step * sqrt(3)).
  map:
    epsilon: 1.0
    ball_radius: 0.08
    max_subspaces: 5
    num_roots: 5
    c_max: 5.0
    zeta: 6.0
    edge_step: 0.1
    seed: 0
