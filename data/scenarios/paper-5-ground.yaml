# paper-5 with the paper's second camera: a ground-facing camera for visual odometry (Fig. 6,
# item 3). The same run (the motion, slip and sign camera draw from their own random streams);
# `signloc localize` computes /odometry/visual from /camera/ground/image with the core's ground
# visual odometry (docs/visual-odometry.md). Every other field is paper-5.yaml's (`extends`).
extends: paper-5.yaml
name: paper-5-ground

ground_camera:
  width: 160                # mono8, the core's frame size (limits.hpp)
  height: 120
  rate_hz: 30
  fx: 120.0                 # pinhole, pixels: 67 deg across, 1.7 mm per pixel at 0.2 m
  fy: 120.0
  cx: 79.5
  cy: 59.5
  x_m: 0.25                 # optical centre in the robot frame: ahead of the wheel axle
  y_m: 0.0
  height_m: 0.20            # nominal height above the ground
  yaw_deg: 0                # image up = robot forward
  surface: asphalt          # asphalt | concrete | paving | grass (procedural textures)
  bump_sigma_m: 0.004       # height bumps, Gauss-Markov (2 % of the height)
  bump_tau_s: 0.3
  exposure_s: 0.004         # shutter time: motion blur of up to 2.4 mm at 0.6 m/s
  gain_sigma: 0.15          # lighting changes: albedo gain 1 + Gauss-Markov
  gain_tau_s: 5.0
  noise_sigma: 2.0          # sensor noise, gray levels
