# signlocd onboard configuration (installed as /usr/share/signloc/onboard.yaml; the systemd unit
# reads /etc/signloc/onboard.yaml). Every key is optional unless marked; unknown keys are errors.
camera:
  backend: v4l2            # v4l2 | libcamera | none
  device: /dev/video0      # V4L2 node, or libcamera camera id ("" = first camera)
  width: 640               # pixels; must not exceed the build's SIGNLOC_MAX_IMAGE_WIDTH/HEIGHT
  height: 480
  fps: 30                  # requested; the driver may clamp it (see the start-up line)
  buffers: 4               # MMAP buffers in flight
  format: auto             # auto (GREY first) | GREY | YUYV | UYVY | NV12 | YU12 | RGB3 | BGR3
  frame_pool: 4            # gray frame slots between the capture thread and the localization loop
  reopen_interval_ms: 200  # after an unplug, how often to look for the camera again
  thread: {fifo_priority: 0, cpu: -1}   # SCHED_FIFO 1..99 when permitted; -1 = any CPU
encoders:                  # one thread each; quadrature = 4 ticks per cycle
  - name: left
    backend: gpiod         # gpiod | none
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
recording:
  enabled: false
  path: /var/lib/signloc/recording.mcap
  frame_decimation: 5      # record every 5th frame (0 = no frames)
