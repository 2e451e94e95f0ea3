# Soundness benchmark scene (benchmarks/bench_soundness.py): the default workbench with the wall turned
# by 30 degrees and moved (centre of its bottom face at (0.52, 0.08) m), and another orientation set: tool
# down plus 35-degree tilts toward six azimuths (7 orientations), so the guidance is checked on a set that
# is neither five layers nor 45-degree tilts.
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
  # The wall (0.02 x 0.4 x 0.3 m) stands on the table turned by 30 degrees about z, its bottom-face centre
  # at (0.52, 0.08) m.
  - add_model:
      name: wall
      file: package://glfd_drake/objects/wall.sdf
  - add_weld:
      parent: world
      child: wall::wall
      X_PC:
        translation: [0.52, 0.08, 0.0]
        rotation: !Rpy { deg: [0.0, 0.0, 30.0] }
  # TCP positions over the workbench in front of the robot, 5 cm grid, 13 x 17 x 10 positions x 7 tool
  # orientations (down, and 35 degrees toward six azimuths 60 degrees apart) = 15,470 poses.
  task_space:
    lower: [0.25, -0.40, 0.05]
    upper: [0.85, 0.40, 0.50]
    step: 0.05
    nominal_axes: [[0.0, 0.0, -1.0]]
    tilt_angles_deg: [35.0]
    tilt_azimuths_deg: [0.0, 60.0, 120.0, 180.0, 240.0, 300.0]
    include_nominal: true
  # ball_radius 0.08 m > step * sqrt(2) = 0.0707 m: a pose's neighbours are the 18 positions of its
  # 3 x 3 x 3 block that share a face or an edge with it (not the 8 corners at step * sqrt(3) = 0.087 m),
  # each in all 7 orientations.
  map:
    epsilon: 1.0
    ball_radius: 0.08
    max_subspaces: 5
    num_roots: 5
    c_max: 5.0
    zeta: 6.0
    edge_step: 0.1
    seed: 0
