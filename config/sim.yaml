# The embedded default of `north-finder run`: the whole procedure on the simulator, in virtual time.
# Relative paths are taken from the current directory.
version: 1                     # of this file's format (README "Configuration version")
site:
  latitude_deg: 35.26          # Yokosuka, the paper's site; required (never guessed)
procedure:
  method: kalman               # ours; `paper` selects the reference paper's pipeline (with schedule: paper)
  schedule: ordered            # 0, 180, 90, 270, 45, 225, 135, 315 deg; dwell from the Allan corner (docs/estimator.md)
  schedule_noise:              # the gyro's Allan figures, as `north-finder allan` reads them
    white_noise_dps_rthz: 0.0025
    bias_instability_dps: 2.78e-4
  laps: 60                     # at most
  target_sigma_deg: 1.0        # stop rule: stop once the reported 1-sigma is below this
  time_limit_s: 14400          # ... or after 4 h
  settle_s: 1.0
  release_coils_when_dwelling: true
pipeline: {}                   # the paper pipeline's constants (see docs/architecture.md to override)
accel_calibration: null        # null: the shipped Table 1 model (config/accel-table1.yaml)
recordings_dir: north-finder-runs
hardware: sim
simulation:
  profile: tactical-mems
  true_heading_deg: 101.25     # lap start 11.25 deg off a cardinal direction, as in the paper
  seed: 1
  sample_rate_hz: 100.0
  base_tilt_deg: [2.0, -1.5]   # the base is not level: leveling has work to do
  sensor_mount_tilt_deg: [0.1, -0.05]
  yaw_backlash_steps: 3
  # home_switches: {yaw: {offset_steps: 40, window_steps: 30, repeatability_sd_steps: 0.1}}   # a hall-effect home switch: the service homes by itself
  temperature:
    ambient_c: 22.0
    warmup_rise_c: 1.5
    warmup_tau_s: 900.0
    drift_c_per_h: 0.2
    coil_heating_c: 2.0
service:                       # the companion service (docs/service.md)
  link: sim                    # the in-process simulated autopilot on loopback UDP; or a pymavlink string (tcp:127.0.0.1:5760, udpin:0.0.0.0:14550, /dev/ttyAMA0)
  component_id: 191            # MAV_COMP_ID_ONBOARD_COMPUTER; the system id is the autopilot's
  allowed_systems: [255]       # ground stations allowed to command and set parameters
  signing_key: null            # 64 hex digits: MAVLink 2 signing on, unsigned traffic refused
  autopilot: ardupilot         # ardupilot (VISION_POSITION_ESTIMATE) or px4
  mount_yaw_offset_deg: 0.0    # turntable home x axis from the vehicle x axis, clockwise
  inject_degraded: false       # true: also inject a heading the model check calls degraded, with its inflated sigma
  inject_below_sigma_deg: null # deg: after each lap inject the run's ok estimate once its sigma is below this (provisional); null = final only
  stage_uncertainty:           # adds to the estimator's sigma for the vehicle heading (docs/service.md)
    backlash_residual_sd_deg: 0.0  # the simulated gear train's backlash is the same at every stop
    home_repeatability_sd_deg: 0.0 # the simulated stage starts, and is homed, exactly at its mark
    mount_offset_sd_deg: 0.0       # the simulated mount offset is exact
  auto_align:
    enabled: true              # start when disarmed and still for stationary_s and no fresh heading
    stationary_s: 10.0
    fresh_heading_s: 3600.0
    on_disturbance: abort      # armed mid-run: abort or pause
  carry:                       # our gyro's Allan figures: sigma growth of the carried heading (docs/service.md)
    bias_instability_dps: 2.78e-4
    white_noise_deg_rts: 2.5e-3
    rate_random_walk_dps_rts: 8.0e-6
  params_file: null            # where PARAM_SET values persist (null: not persisted)
  # nmea:                      # NMEA 0183 heading out, $--HDT and $--THS (docs/service.md); left out: off
  #   talker: HE               # two capital letters; HE: heading, north-seeking gyro
  #   rate_hz: 5               # 1..10, of the service's clock (ArduPilot drops an NMEA yaw 0.3 s after the last one)
  #   sentences: [HDT, THS]    # a heading only in mode A: HDT then only; THS always, empty heading in mode E and V
  #   send_estimated: false    # true: THS with mode E carries the heading (only for consumers that read the mode)
  #   serial: {port: /dev/ttyUSB0, baud: 4800}   # a device or a pyserial URL; or leave serial out
  #   udp: 192.168.2.255:10110 # HOST:PORT, one sentence per datagram (a broadcast address works); or leave udp out
  #   autonomous_sigma_deg: null   # THS says A while the sigma is within this (null: the target sigma, NF_TARGET_SD)
simulated_autopilot:
  params: configured           # configured (VISO_TYPE=1, EK3_SRC1_YAW=6) or factory (setup-autopilot has work to do)
  events: []                   # e.g. [{t_s: 600, action: arm}]
