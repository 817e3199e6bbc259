# signloc robot description (see docs/recording.md). Metres, radians, seconds.
wheels:                      # differential drive, cumulative encoder ticks
  radius_left_m: 0.1075
  radius_right_m: 0.1075
  track_width_m: 0.51
  ticks_per_revolution: 2048
odometry:                    # wheel odometry noise, 1 sigma
  v_sigma_mps: 0.02
  omega_sigma_radps: 0.03
visual_odometry:             # visual odometry noise, 1 sigma (immune to slip)
  v_sigma_mps: 0.02
  omega_sigma_radps: 0.02
camera_extrinsics:           # camera body (x fwd, y left, z up) in the robot frame;
                             # optical frame = ROS camera_link -> optical; +pitch = down
  x_m: 0.2
  y_m: 0
  z_m: 0.45
  roll_rad: 0
  pitch_rad: -0.0872664625997
  yaw_rad: 0
initial_pose:                # where the run starts, in the map
  x_m: 10
  y_m: 5
  yaw_rad: 1.57079632679
