# The rig of Appendix A on a Raspberry Pi Zero 2 W (docs/hardware.md: wiring, buses, first calibration).
# Relative paths are taken from the current directory.
version: 1                     # of this file's format (README "Configuration version")
site:
  latitude_deg: 35.26          # Yokosuka, the paper's site; required (never guessed)
procedure:
  method: kalman               # ours; `paper` selects the reference paper's pipeline (with schedule: paper)
  schedule: ordered            # 0, 180, 90, 270, 45, 225, 135, 315 deg; dwell from the Allan corner (docs/estimator.md)
  schedule_noise:              # MPU-9250 data-sheet figures; replace with this unit's, from `north-finder allan`
    white_noise_dps_rthz: 0.01
    bias_instability_dps: 2.22e-3
  laps: 60                     # at most
  target_sigma_deg: 1.0        # stop rule: stop once the reported 1-sigma is below this
  time_limit_s: 14400          # ... or after 4 h
  settle_s: 1.0
  release_coils_when_dwelling: true
  yaw_approach_steps: 32       # overshoot before a positive approach: more than the gear's backlash (a 28BYJ-48 has 1-3 deg, 6-17 steps)
pipeline: {}                   # the paper pipeline's constants (see docs/architecture.md to override)
accel_calibration: /var/lib/north-finder/accel-calibration.yaml   # written by `north-finder calibrate`
recordings_dir: /var/lib/north-finder/runs
hardware: pi
pi:                            # the rig of Appendix A (docs/hardware.md has the wiring)
  sample_rate_hz: 100.0
  gyro_g_sensitivity_dps_per_g: 0.1   # MPU-9250 data sheet, linear acceleration sensitivity (typ.)
  gyro: {i2c_bus: 1, address: 0x68, dlpf_cfg: 3, sample_rate_divider: 9, axes: [x, -y, -z]}
  accel: {transport: spi, spi_bus: 0, spi_device: 0, spi_speed_hz: 5000000, odr_lpf: 5, hpf_corner: 0, axes: [x, -y, -z]}
  steppers:
    roll: {chip: /dev/gpiochip0, lines: [17, 18, 27, 22], mode: full, steps_per_rev: 512}
    pitch: {chip: /dev/gpiochip0, lines: [23, 24, 25, 12], mode: full, steps_per_rev: 512}
    # gear_ratio: many 28BYJ-48s are 63.684:1, not the nominal 64 (0.85 deg of heading): `north-finder home --measure-turn`
    yaw: {chip: /dev/gpiochip0, lines: [5, 6, 13, 19], mode: full, steps_per_rev: 2048, gear_ratio: 64.0}
    # with a home switch on the yaw stage (docs/hardware.md "Home switch"): measure offset_steps once, and put
    # the switch's repeatability here instead of service.stage_uncertainty's eye-on-the-mark figure:
    # yaw: {chip: /dev/gpiochip0, lines: [5, 6, 13, 19], mode: full, steps_per_rev: 2048, home_switch: {line: 26, active_low: true, bias: pull_up, offset_steps: 0, repeatability_sd_deg: 0.05}}
service:
  link: /dev/serial0           # the autopilot's TELEM port on the Pi UART (or udpin:0.0.0.0:14550 from BlueOS/mavlink-router)
  baud: 921600
  component_id: 191
  allowed_systems: [255]
  signing_key: null
  autopilot: ardupilot
  mount_yaw_offset_deg: 0.0    # measure it: turntable home x axis from the vehicle x axis, clockwise
  inject_degraded: false       # true: also inject a heading the model check calls degraded, with its inflated sigma
  inject_below_sigma_deg: null # deg: after each lap inject the run's ok estimate once its sigma is below this (provisional); null = final only
  stage_uncertainty:           # adds to the estimator's sigma for the vehicle heading (docs/service.md)
    backlash_residual_sd_deg: 0.09 # half a yaw step: what varies of the 28BYJ-48's backlash from stop to stop (assumed; measure it)
    home_repeatability_sd_deg: 0.5 # the operator's eye on the yaw-0 mark (no home switch)
    mount_offset_sd_deg: 0.2       # how well the turntable-to-vehicle offset was measured
  auto_align:
    enabled: true
    stationary_s: 60.0
    fresh_heading_s: 3600.0
    on_disturbance: abort
  carry:                       # the MPU-9250's Allan figures (data sheet; replace with `north-finder allan` of this unit)
    bias_instability_dps: 2.22e-3
    white_noise_deg_rts: 0.01
    rate_random_walk_dps_rts: 7.42e-5
  params_file: /var/lib/north-finder/params.yaml
  web:                         # the status page (docs/service.md "The status page"); on BlueOS: config/blueos.yaml
    enabled: false             # true: serve it; for a laptop on the vehicle's network bind 0.0.0.0 and set a token
    bind: 127.0.0.1
    port: 8099
    control_token: null        # >= 16 characters, or env:NAME; null: read-only
  # nmea:                      # NMEA 0183 heading out for a sonar or survey PC (docs/service.md "NMEA 0183 heading out")
  #   talker: HE
  #   rate_hz: 5               # ArduPilot drops an NMEA yaw 0.3 s after the last sentence
  #   serial: {port: /dev/ttyUSB0, baud: 4800}
  #   udp: 192.168.2.255:10110
