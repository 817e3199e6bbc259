# The scenario signlocd's replay tests play (CI): tests/data/localize/tiny.yaml shortened to the
# route G -> C (14 s) with the camera at 1 Hz, so that the live loop (detector ~0.3-0.4 s per
# frame under ASan) keeps up with the recording played at twice its pace. Seconds, not minutes.
# With the ground camera of paper-5-ground.yaml: signlocd runs both cameras, the visual odometry
# computed from the ground frames.
name: signlocd-replay
seed: 1
groundtruth_rate_hz: 50

control_points:
  - {name: A, x_m: 0.0, y_m: 10.0}
  - {name: B, x_m: 5.0, y_m: 10.0}
  - {name: C, x_m: 10.0, y_m: 10.0}
  - {name: D, x_m: 15.0, y_m: 10.0}
  - {name: E, x_m: 0.0, y_m: 5.0}
  - {name: F, x_m: 5.0, y_m: 5.0}
  - {name: G, x_m: 10.0, y_m: 5.0}
  - {name: H, x_m: 15.0, y_m: 5.0}
  - {name: I, x_m: 0.0, y_m: 0.0}
  - {name: J, x_m: 5.0, y_m: 0.0}
  - {name: K, x_m: 10.0, y_m: 0.0}
  - {name: L, x_m: 15.0, y_m: 0.0}

path: [G, C]

# Sign {E} origins (centre of the E) and the direction each face looks (yaw, counter-clockwise
# from east). Heights are of the sign centre above the ground.
signs:
  - {x_m: -3.0, y_m: 7.5, z_m: 0.9, yaw_deg: 0}      # west of the area, facing east
  - {x_m: 18.0, y_m: 5.0, z_m: 0.9, yaw_deg: 180}    # east, facing west
  - {x_m: 7.5, y_m: 13.0, z_m: 0.9, yaw_deg: -90}    # north, facing south
  - {x_m: 7.5, y_m: -3.0, z_m: 0.9, yaw_deg: 90}     # south, facing north
  - {x_m: 17.0, y_m: 12.0, z_m: 0.9, yaw_deg: -135}  # north-east corner, facing south-west

motion:
  max_speed_mps: 0.6          # the paper: "linear velocities that varied from 0 to 0.6 m/s"
  min_cruise_speed_mps: 0.3   # each straight segment cruises at a speed drawn in [0.3, 0.6]
  speed_wobble_mps: 0.05      # plus a slow sinusoidal variation (joystick driving)
  speed_wobble_period_s: 7
  accel_mps2: 0.3
  turn_rate_radps: 0.6        # turns in place
  turn_accel_radps2: 1.0
  dwell_s: 1.5                # stop over each control point; the button is pressed mid-stop
  start_dwell_s: 2.0
  sample_rate_hz: 200         # ground-truth integration rate

robot:
  # True geometry (what the simulated wheels do) ...
  wheel_radius_left_m: 0.1080
  wheel_radius_right_m: 0.1071
  track_width_m: 0.520        # effective track of a skid-steer P3-AT
  # ... and the calibrated values written to robot.yaml for localize: close, not exact.
  nominal_wheel_radius_m: 0.1075
  nominal_track_width_m: 0.510
  ticks_per_revolution: 2048
  ticks_rate_hz: 50
  odometry_v_sigma_mps: 0.02        # for the filter's prediction noise (robot.yaml)
  odometry_omega_sigma_radps: 0.03

slip:
  episodes:
    - {start_s: 5.0, duration_s: 1.0, left: 0.3, right: 0.0}
  random_rate_per_min: 0.0
  random_min_duration_s: 0.5
  random_max_duration_s: 2.0
  random_max_slip: 0.3

visual_odometry:
  rate_hz: 10
  v_sigma_mps: 0.02
  omega_sigma_radps: 0.02
  bump_fraction: 0.05         # speed error from the robot's vertical motion (correlated)
  bump_tau_s: 0.5

camera:
  width: 640
  height: 480
  rate_hz: 1
  fx: 520.0
  fy: 520.0
  cx: 319.5
  cy: 239.5
  distortion: [-0.12, 0.05, 0.0005, -0.0003, 0.0]   # plumb_bob k1 k2 p1 p2 k3
  max_range_m: 15.0
  extrinsics:                 # camera body (x fwd, y left, z up) in the robot frame
    x_m: 0.20
    y_m: 0.0
    z_m: 0.45
    roll_deg: 0.0
    pitch_deg: -5.0           # negative = tilted up, toward the signs
    yaw_deg: 0.0

ground_camera:              # paper-5-ground.yaml's (docs/visual-odometry.md)
  width: 160
  height: 120
  rate_hz: 30
  x_m: 0.25
  height_m: 0.20
  surface: asphalt
