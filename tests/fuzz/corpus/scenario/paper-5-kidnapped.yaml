# The kidnapped-robot variant of paper-5 (scripts/eval-e2e measures the recovery): the same run,
# but after its stop at I (path index 7) the robot is lifted and put down 3.2 m away, at
# (3.0, 1.0) facing east, turned 180 deg from how it stood; the wheels and the visual odometry
# do not see it. It then drives on to A, B, H, G, seeing the west sign on the way to A.
# Every other field is paper-5.yaml's (`extends`, docs/recording.md).
extends: paper-5.yaml
name: paper-5-kidnapped

kidnap:
  after_path_index: 7   # after the stop at I (path: G C D E J K L I A B H G)
  x_m: 3.0
  y_m: 1.0
  yaw_deg: 0
  put_down_s: 2.0
