# Camera intrinsics, ROS camera_info YAML (camera_calibration_parsers format).
image_width: 80
image_height: 60
camera_name: signloc_sim
camera_matrix:
  rows: 3
  cols: 3
  data: [65, 0, 39.5, 0, 65, 29.5, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.12, 0.05, 0.0005, -0.0003, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [65, 0, 39.5, 0, 0, 65, 29.5, 0, 0, 0, 1, 0]
