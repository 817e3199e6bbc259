# A far kidnap (the counter-case of paper-5-kidnapped's kidnap prior, docs/localize.md): the same
# run, but after its stop at I (path index 7) the robot is carried 16 m across the area, to
# (14.0, 8.0) facing west, and put down; the wheels and the visual odometry do not see it. It
# then drives on to A, B, H, G. Every other field is paper-5.yaml's (`extends`).
extends: paper-5.yaml
name: paper-5-kidnapped-far

kidnap:
  after_path_index: 7   # after the stop at I (path: G C D E J K L I A B H G)
  x_m: 14.0
  y_m: 8.0
  yaw_deg: 180
  put_down_s: 2.0
