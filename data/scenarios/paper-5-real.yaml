# The paper's section 5 experiment (paper-5.yaml) seen through a cheap camera in a real place:
#   signloc simulate data/scenarios/paper-5-real.yaml -o run
# The route, robot, slip, odometry and signs are paper-5.yaml's; this file adds the camera
# defects and the scene (docs/camera-defects.md describes every field and its unit). The values
# are those of a Raspberry Pi Camera v1 (OmniVision OV5647, 1.4 um pixels, f = 3.6 mm f/2.9) or a
# similar USB (UVC) webcam, streaming 640 x 480 under the V4L2 driver's auto-exposure.
extends: paper-5.yaml
name: paper-5-real

camera_defects:
  exposure:
    auto: true
    max_exposure_s: 0.033    # one frame time at 30 fps: the longest exposure the sensor allows
    max_gain: 8.0            # OV5647 analog gain range 1..8 (beyond that the ISP gives up)
    target_gray: 110         # the usual AE target: mean a little under mid-gray
    time_constant_s: 0.5     # UVC / libcamera AE settle in ~1 s after a light change
    delay_frames: 2          # a new exposure takes effect two frames later (sensor registers)
  sensor:
    full_well_e: 4500        # 1.4 um pixels hold ~4.5 ke-
    read_noise_e: 6          # typical of small CMOS sensors at gain 1
    white_exposure_s: 0.012  # overcast daylight: mid-gray surroundings need ~10 ms at gain 1
    vignetting_corner: 0.35  # cheap wide lens: 35 % less light in the corners
    line_readout_s: 50e-6    # 640 x 480 read out in 24 ms (30 fps mode): rolling shutter
  optics:
    aperture_mm: 1.24        # 3.6 mm at f/2.9
    focus_distance_m: 1.0    # fixed-focus module set at ~1 m (0.6 px blur disc at infinity)
  timing:
    latency_s: 0.045         # driver stamp = start of exposure + readout (24 ms) + USB/ISP transfer
    jitter_s: 0.003          # USB scheduling and the driver's wake-up
    drop_probability: 0.02   # 2 % of buffers lost (bus contention)

scene:
  illumination:
    dusk_start_s: 120        # the light fades to half over the second part of the run
    dusk_duration_s: 120
    dusk_factor: 0.5
    horizontal_gradient: 0.3 # low sun from the right: the frame is 30 % brighter at the right
    shade_regions:
      - {x_m: 19.0, y_m: 5.0, radius_m: 2.5, factor: 0.35}   # the east sign stands in a building's shade
      - {x_m: 10.5, y_m: 13.0, radius_m: 3.0, factor: 0.4}   # a shadow edge across the north sign
      - {x_m: 2.5, y_m: 0.0, radius_m: 2.5, factor: 0.4}     # a tree over the route near I-J
  occluders:
    - {x_m: -1.0, y_m: 7.0, width_m: 0.12, height_m: 2.5, gray: 90}    # lamp post before the west sign
    - {x_m: 16.5, y_m: 5.8, width_m: 0.5, height_m: 1.75, gray: 50}    # a person standing by the east sign
    - {x_m: 4.0, y_m: -2.0, width_m: 0.5, height_m: 1.75, gray: 70, vx_mps: 1.2, vy_mps: 0.0, start_s: 0, end_s: 10}
  distractors:
    - {kind: no_parking, x_m: -3.0, y_m: 2.5, z_m: 0.9, yaw_deg: 0}     # R-6a beside the west sign
    - {kind: no_stopping, x_m: 12.5, y_m: 13.0, z_m: 0.9, yaw_deg: -90} # beside the north sign
    - {kind: text_e, x_m: 18.0, y_m: 9.0, z_m: 1.2, yaw_deg: 180}       # an EXIT plate on the east wall
