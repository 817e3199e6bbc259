# signlocd onboard configuration. The .deb installs it as /etc/signloc/onboard.yaml (a dpkg
# conffile: your edits survive upgrades), which the systemd unit reads; the pristine example is
# /usr/share/signloc/onboard.yaml. Every key is optional unless marked; unknown keys are errors.
# Relative paths are resolved against this file's directory. `signlocd --config FILE --check`
# checks a configuration (and the localization files) without opening any device.
camera:
  backend: v4l2            # v4l2 | libcamera | none | replay (plays replay.path)
  device: /dev/video0      # V4L2 node, or libcamera camera id ("" = first camera)
  width: 640               # pixels; must not exceed the build's SIGNLOC_MAX_IMAGE_WIDTH/HEIGHT
  height: 480
  fps: 30                  # requested; the driver may clamp it (see the start-up line)
  buffers: 4               # MMAP buffers in flight
  format: auto             # auto (GREY first) | GREY | YUYV | UYVY | NV12 | YU12 | RGB3 | BGR3
  frame_pool: 4            # gray frame slots between the capture thread and the localization loop
  reopen_interval_ms: 200  # after an unplug, how often to look for the camera again
  exposure_us: 0           # 0 = automatic exposure; else manual exposure time, microseconds
  analogue_gain: 0         # 0 = automatic; else >= 1 (libcamera only)
  stall_timeout_ms: 2000   # libcamera: no frame for this long = camera lost (restart to reopen)
  max_unavailable_s: 0     # gone (unplugged / lost) this long: exit 3 so systemd restarts us; 0 = wait
  thread: {fifo_priority: 0, cpu: -1}   # SCHED_FIFO 1..99 when permitted; -1 = any CPU
# Several cameras: `cameras:` instead of `camera:`, a list of the keys above plus `role`
# (required: signs = the sign detector, calib.yaml; ground = visual odometry from a downward
# camera, robot.yaml's ground_camera, same width/height) and `name` (default: the role). One
# capture thread each; at most one ground camera; replay plays /camera/ground/image for it.
#cameras:
#  - {role: signs, backend: libcamera, width: 640, height: 480, fps: 30}
#  - {role: ground, backend: v4l2, device: /dev/video1, width: 160, height: 120, fps: 60, format: GREY}
encoders:                  # one thread each; quadrature = 4 ticks per cycle
  - name: left
    backend: gpiod         # gpiod | none | replay (encoders[0] = left wheel, [1] = right)
    chip: gpiochip0        # name, /dev path, label or number
    mode: quadrature       # quadrature | pulse_direction (line_b = direction level)
    line_a: 17             # required
    line_b: 18             # required
    invert: false
    ticks_per_metre: 0     # 0 = unknown (no distance in the status line)
  - name: right
    chip: gpiochip0
    line_a: 22
    line_b: 23
    invert: true
status_period_s: 1.0       # status line period
merge_hold_ms: 20          # how long a sample waits for silent sensors before it is released
lock_memory: true          # mlockall once started (the unit grants CAP_IPC_LOCK); a warning if not permitted
recording:
  enabled: false
  path: /var/lib/signloc/recording.mcap
  frame_decimation: 5      # record every 5th frame (0 = no frames)
# Live localization (detector -> P3P -> particle filter, the pipeline of `signloc localize`).
# Without this section signlocd records and reports its sensors only ("estimate: n/a").
# map / calib / robot / sign / weights are required; formats in docs/recording.md.
#localization:
#  mode: localize           # localize (read map) | slam (build the map online from robot.yaml's
#                           # start pose and write it to map, crash-safe; particles default 300)
#  map_period_s: 10         # slam: write the map every this many seconds (0 = only at the end)
#  map: /etc/signloc/map.yaml          # the signs' poses (`signloc map` or surveyed)
#  calib: /etc/signloc/calib.yaml      # camera intrinsics (ROS camera_info YAML)
#  robot: /etc/signloc/robot.yaml      # wheels, odometry noise, camera extrinsics, start pose
#  sign: /usr/share/signloc/signs/parking-e.yaml
#  weights: /usr/share/signloc/detector/perceptron.txt
#  particles: 1000
#  seed: 1
#  noise_scale: 2           # prediction noise = robot.yaml's odometry sigmas x this
#  odometry_calibration: true  # fit the wheel odometry online against visual odometry
#  alpha_slow: 0.05         # augmented MCL (kidnap recovery): 0 = off (docs/localize.md)
#  alpha_fast: 0.5
#  kidnap_sigma_m: 5        # injected poses weighted by distance to the last belief (0 = uniform)
#  inject_after_collapses: 3  # consecutive collapsed detections before injecting
#  init: pose               # pose (robot.yaml's initial_pose) | global (anywhere; docs/global-localization.md)
#  region: [-5, -5, 25, 20] # global start region x0, y0, x1, y1 [m] (default: where the signs can be seen)
#  wheel_period_ms: 10      # at most one wheel reading per this interval into the filter
#  frame_budget_ms: 0       # detector work bound per frame (0 = unbounded; docs/realtime.md)
#  frame_budget_reserve_ms: 0.1  # a verification step must end this long before the budget
#  max_frame_age_ms: 500    # older frames are not detected (counted stale): the loop catches up
# Foxglove live stream (docs/foxglove.md): a foxglove.websocket.v1 server on its own idle-priority
# thread, streaming the channels of `signloc localize --mcap`; needs the localization: section.
# Open it in Foxglove (Open connection -> Foxglove WebSocket, ws://ROBOT:8765) with the layout
# /usr/share/signloc/foxglove/signloc-layout.json. On loopback, reach it through `ssh -L 8765:localhost:8765`.
#live_stream:
#  address: 127.0.0.1       # loopback: this machine only; 0.0.0.0 = every interface
#  port: 8765               # 0 = any free port (printed at start)
#  rate_hz: 5               # snapshots per second at most (0.1..100; one per camera frame at most)
#  image_rate_hz: 2.5       # of which carry the camera image and its annotations (0.1..100)
#  image_downsample: 2      # the image at 1/N of its width and height (1..16)
#  max_particles: 200       # particles per cloud message
#  queue_slots: 2           # snapshots between the loop and the server thread; full = dropped (counted)
#  max_clients: 4
#  client_buffer_kib: 1024  # a client's unsent data above this: its new messages are dropped (counted)
#  wait_for_clients: 0      # the sensor threads (and a replay) start once this many clients subscribed
# Replay backends (no hardware): a recording (`signloc simulate`'s DIR/log.mcap, or one this
# daemon recorded) played through the same threads at its recorded pace, or `speed` x faster.
# Replay and live backends cannot be mixed.
#replay:
#  path: run/log.mcap
#  speed: 1.0
#  stop_at_end: true        # exit 0 once the whole recording was played
#visual_odometry:
#  backend: none            # none | replay (/odometry/visual of the recording)
