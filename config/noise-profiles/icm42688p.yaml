# TDK InvenSense ICM-42688-P per its data sheet (DS-000347), Table 1 (gyroscope specifications), at
# GYRO_FS_SEL +-250 deg/s (131 LSB/(deg/s)): rate noise spectral density 0.0028 deg/s/sqrt(Hz), a one-sided
# density, so the angle random walk is 0.0028 / sqrt(2) = 1.98e-3 deg/sqrt(s) (sim/noise_profile.py says why), initial
# zero-rate output tolerance +-0.5 deg/s (board level), ZRO variation over temperature +-0.005 deg/s/degC,
# sensitivity tolerance +-0.5 %, cross-axis sensitivity +-1.25 %. The data sheet gives no bias instability,
# rate random walk or linear-acceleration sensitivity; ours are assumptions, stated as such:
# bias instability 5 deg/h = 1.39e-3 deg/s (a consumer MEMS gyro of this class), drift onset 2000 s
# (K = 1.39e-3 * sqrt(3/2000) = 5.4e-5 deg/s/sqrt(s)), g-sensitivity 1-sigma 0.05 deg/s/g
# (half the MPU-9250's data-sheet 0.1; max = sigma * sqrt(3)). The stage's vibration while the yaw stepper
# turns is modelled from its physics (sim/stage_vibration.py, docs/carousel.md "The stage's vibration"): tones
# at the harmonics of the 28BYJ-48's electrical frequency (full-step rate / 4) through this chip's signal
# chain, plus a broadband density; the amplitudes are OUR ASSUMPTIONS until measured on the rig
# (`north-finder allan` of a turning recording, docs/carousel.md says how). The old white figure
# (vibration_noise_dps 0.05 per sample, copied from the MPU-9250 profile) is 0 here; the benchmark shows both.
# Temperature behaviour: the per-axis coefficients below are within the +-0.005 deg/s/degC limit (a
# typical unit, our assumption); the rig's temperature profile is the scenario's. Accelerometer: the
# turntable's ADXL355 (docs/hardware.md says why the ICM-42688-P's own is not used).
name: icm42688p
description: ICM-42688-P data-sheet white noise (0.0028 deg/s/sqrt(Hz) one-sided, ARW 1.98e-3 deg/sqrt(s)) with an assumed 5 deg/h bias instability
sources:
  - TDK InvenSense ICM-42688-P data sheet DS-000347, Table 1 (gyroscope noise, ZRO, ZRO over temperature, sensitivity, cross-axis)
  - Analog Devices ADXL354/ADXL355 data sheet rev C (noise density, 256000 LSB/g)
  - bias instability, rate random walk and g-sensitivity are our assumptions (the data sheet gives none)
gyro:
  lsb_per_dps: 131
  range_dps: 250
  initial_bias_max_dps: 0.5
  white_noise_dps_rthz: [1.98e-3, 1.98e-3, 1.98e-3]   # ARW = data-sheet density 2.8e-3 / sqrt(2)
  bias_instability_dps: [1.39e-3, 1.39e-3, 1.39e-3]
  rate_random_walk_dps_rts: [5.4e-5, 5.4e-5, 5.4e-5]
  temp_coefficient_dps_per_c: [0.004, -0.003, 0.002]
  scale_factor_error_max: 0.005
  misalignment_max_rad: 0.0125
  g_sensitivity_max_dps_per_g: 0.0866
  outlier_probability: 0.0
  outlier_magnitude_dps: 0.0
  vibration_noise_dps: 0.0   # the legacy white term (was 0.05, an unmeasured assumption); the stage's shaking is below
  stage_vibration:           # ASSUMPTIONS of the rig (amplitudes at the gyro's input, S-frame x, y, z, deg/s)
    electrical_harmonics_dps:
      - [0.02, 0.02, 0.10]   # f_e = step rate / 4 (84.9 Hz at 10 rpm)
      - [0.02, 0.02, 0.10]   # 2 f_e
      - [0.0, 0.0, 0.0]      # 3 f_e
      - [0.05, 0.05, 0.30]   # 4 f_e = the step frequency (339.6 Hz at 10 rpm)
    broadband_dps_rthz: 1.0e-3   # ASSUMPTION: half the chip's own white density, to be measured
  signal_chain:              # the ICM-42688-P driver's defaults (companion/hardware/icm42688p.py Icm42688pSettings)
    odr_hz: 1000             # gyro_odr 6
    aaf_bandwidth_hz: 213    # aaf_delt 5 (data sheet section 5.3 table)
    aaf_order: 2             # our reading (the data sheet gives the bandwidth table, not the order)
    ui_bandwidth_hz: 250     # ui_filter_bw 1: max(400, ODR) / 4
    ui_order: 2              # ui_filter_order 1 = 2nd order
    fifo_mean: true          # read_mode fifo: the mean of the ODR samples since the last read
accel:
  lsb_per_g: 256000
  range_g: 2.0
  white_noise_mps2_rthz: [2.45e-4, 2.45e-4, 2.45e-4]
  bias_instability_mps2: [8.35e-5, 8.35e-5, 8.35e-5]
  random_walk_mps2_rts: [2.35e-6, 2.35e-6, 2.35e-6]
  vibration_noise_mps2: 2.0e-3
  unit_calibration:            # the simulated unit's own Eq. 3 model (its truth): class +- uniform per-axis spread
    class_calibration: accel-table1      # the paper's ADXL355 (Table 1) as the class of values
    offset_spread_g: 0.025               # ADXL355 0 g offset, typical +-25 mg
    offset_slope_spread_g_per_c: 1.5e-4  # ADXL355 0 g offset vs temperature, typical +-0.15 mg/degC
    scale_spread: 0.02                   # our assumption: Table 1's own radii sit within 2 % of 1 (the data sheet's +-8 % is a limit)
    scale_slope_spread_per_c: 1.0e-4     # ADXL355 sensitivity change due to temperature, +-0.01 %/degC
temperature_sensor_noise_c: 0.05
