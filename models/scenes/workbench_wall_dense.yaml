# The default scene (workbench_wall.yaml: a UR5 on a workbench holding the mock weld tool, a wall on the
# table in front of it) with the dense orientation set of issue 12 and R*'s neighbour guarantee: the tool
# down and tilted by 15, 30 and 45 degrees along 8 azimuths (25 orientations, 55,250 poses), the 6 face
# neighbours (ball radius 0.06 m) in orientations within 16.5 degrees, and every two neighbouring R* poses
# within epsilon with a certified motion between them (region_guarantee: neighbours). Everything else is
# the default scene's; README "The epsilon-GHA map" gives what it costs and what it buys.
#
# World frame: origin at the UR5's base_link (the DH base frame) on the table-top surface, z up, x pointing
# away from the robot over the workbench.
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
  # TCP positions over the workbench in front of the robot, 5 cm grid, 13 x 17 x 10 positions x 25 tool
  # orientations = 55,250 poses.
  task_space:
    lower: [0.25, -0.40, 0.05]
    upper: [0.85, 0.40, 0.50]
    step: 0.05
    nominal_axes: [[0.0, 0.0, -1.0]]
    tilt_angles_deg: [15.0, 30.0, 45.0]
    tilt_azimuths_deg: [0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0]
    include_nominal: true
  # ball_radius 0.06 m < step * sqrt(2): a pose's neighbours are its 6 face neighbours, in the orientations
  # within neighbor_rotation_deg (default: 10 % over the 15-degree step that connects the set).
  map:
    epsilon: 1.0
    ball_radius: 0.06
    neighbor_orientations: nearby
    region_guarantee: neighbours
    max_subspaces: 5
    num_roots: 5
    c_max: 5.0
    zeta: 6.0
    edge_step: 0.1
    seed: 0
