# tiny.yaml with a kidnap (the ctest tool_localize checks the recovery): after the stop at C the
# robot is carried 2.8 m to (12.0, 8.0) and put down facing east; it then drives on to D, seeing
# the north-east sign. Every other field is tiny.yaml's.
extends: tiny.yaml
name: tiny-kidnapped

kidnap:
  after_path_index: 1   # after the stop at C (path: G C D)
  x_m: 12.0
  y_m: 8.0
  yaw_deg: 0
  put_down_s: 2.0
