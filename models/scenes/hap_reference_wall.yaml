# HAP reference benchmark scene with the default scene's wall.
#
# The HAP reference example's task space (UTS-RI/HAP-py) for the map benchmark: no tool, the TCP is the
# flange tool0.  The UR5 stands at the world origin on the workbench of the default scene (table top
# below z = 0), so table and self-collisions are checked as in the reference measurement.
scenario:
  robot_model_instance: ur5
  tcp_frame: tool0
  # Elbow up, flange pointing straight down at (0.35, -0.10915, 0.60) m (the default scene's home).
  home_configuration: [0.0, -1.348107221728406, -1.3206501123958243, -2.04363164626046, 1.5707963267948966, -1.5707963267948966]
  directives:
  - add_model:
      name: ur5
      file: package://glfd_drake/ur5/ur5.urdf
  - add_weld:
      parent: world
      child: ur5::base_link
  - add_model:
      name: workbench
      file: package://glfd_drake/objects/workbench.sdf
  - add_weld:
      parent: world
      child: workbench::top
      X_PC:
        translation: [0.45, 0.0, 0.0]
  # The default scene's wall (same model and pose as in workbench_wall.yaml).
  - add_model:
      name: wall
      file: package://glfd_drake/objects/wall.sdf
  - add_weld:
      parent: world
      child: wall::wall
      X_PC:
        translation: [0.45, 0.0, 0.0]
        rotation: !Rpy { deg: [0.0, 0.0, 0.0] }
  # Flange (tool0) positions in the UR5 base frame (= world), 0.1 m grid: 7 x 10 x 4 = 280 positions x
  # 5 orientations (down, and 45 degrees toward +x, +y, -x, -y) = 1,400 poses.
  task_space:
    lower: [0.25, -0.45, 0.15]
    upper: [0.85, 0.45, 0.45]
    step: 0.1
    nominal_axes: [[0.0, 0.0, -1.0]]
    tilt_angles_deg: [45.0]
    tilt_azimuths_deg: [0.0, 90.0, 180.0, 270.0]
    include_nominal: true
  map:
    epsilon: 1.0
    ball_radius: 0.16
    max_subspaces: 5
    num_roots: 5
    c_max: 5.0
    zeta: 6.0
    edge_step: 0.1
    seed: 0
