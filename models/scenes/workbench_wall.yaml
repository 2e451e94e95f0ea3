# The default scene (the paper's validation setting): a UR5 on a workbench holding the mock weld tool,
# with a wall standing on the table in front of it.
#
# World frame: origin at the UR5's base_link (the DH base frame) on the table-top surface, z up, x pointing
# away from the robot over the workbench.  The table top (1.2 m x 0.8 m) spans x -0.15..1.05, y -0.4..0.4
# and lies below z = 0.
#
# The wall is the model named `wall` (size in package://glfd_drake/objects/wall.sdf, frame at the centre
# of its bottom face): its place on the table is the one add_weld pose below.
scenario:
  robot_model_instance: ur5
  tcp_frame: tcp
  # Elbow up, forearm over the workbench, tool pointing straight down (tool x = world +x) at the TCP
  # position (0.35, -0.10915, 0.40) m, clear of the wall (checked in tests/test_scenario.py).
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
  # The wall stands across the workbench 0.45 m in front of the robot (x 0.44..0.46, y -0.2..0.2, z 0..0.3).
  # Just behind it, low over the table, a tool pointing straight down needs a large wrist change (the
  # natural wrist would hit the wall) while the tool tilted toward -x does not: the validation experiment.
  - add_model:
      name: wall
      file: package://glfd_drake/objects/wall.sdf
  - add_weld:
      parent: world
      child: wall::wall
      X_PC:
        translation: [0.45, 0.0, 0.0]
        rotation: !Rpy { deg: [0.0, 0.0, 0.0] }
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
  #
  # The denser set of issue 12 (tilt steps of 15 degrees, 8 azimuths: 55,250 poses) with R*'s neighbour
  # guarantee is the scene models/scenes/workbench_wall_dense.yaml; README "The epsilon-GHA map" says why it
  # is not the default yet.
  map:
    epsilon: 1.0
    ball_radius: 0.08
    max_subspaces: 5
    num_roots: 5
    c_max: 5.0
    zeta: 6.0
    edge_step: 0.1
    seed: 0
