# A small scene for the map tests: the default workbench + wall + weld tool, with a coarse task space
# (5 x 7 x 3 positions at 0.1 m x 5 orientations = 525 poses) so that a map builds in a few seconds.
scenario:
  robot_model_instance: ur5
  tcp_frame: tcp
  home_configuration: [0.0, -1.5707963267948966, -1.5707963267948966, -1.5707963267948966, 1.5707963267948966, 0.0]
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
  - add_model:
      name: workbench
      file: package://glfd_drake/objects/workbench.sdf
  - add_weld:
      parent: world
      child: workbench::top
      X_PC:
        translation: [0.45, 0.0, 0.0]
  - add_model:
      name: wall
      file: package://glfd_drake/objects/wall.sdf
  - add_weld:
      parent: world
      child: wall::wall
      X_PC:
        translation: [0.55, 0.0, 0.0]
  # Part of the small scene's bounds at half its step (7 x 9 x 5 positions x 5 orientations = 1,575 poses),
  # built as a multi-resolution map: the small scene's own 0.1 m grid first, refined where it matters
  # and inside the box below (tests/test_multires_map.py).
  task_space:
    lower: [0.3, -0.2, 0.1]
    upper: [0.6, 0.2, 0.3]
    step: 0.05
    nominal_axes: [[0.0, 0.0, -1.0]]
    tilt_angles_deg: [45.0]
    tilt_azimuths_deg: [0.0, 90.0, 180.0, 270.0]
    include_nominal: true
  map:
    epsilon: 1.0
    ball_radius: 0.08
    max_subspaces: 5
    num_roots: 5
    c_max: 5.0
    zeta: 6.0
    edge_step: 0.1
    seed: 0
    multires:
      coarse_step_factor: 2
      refine_boxes: [[[0.3, 0.1, 0.1], [0.4, 0.2, 0.2]]]
