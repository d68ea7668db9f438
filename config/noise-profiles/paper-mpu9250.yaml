# The Allan figures printed in Hayashi & Terada 2026, Appendix A.2 (docs/method.md "Hardware"), for the
# MPU9250 gyro and ADXL355 accelerometer of the paper's turntable.
# "Random walk" figures are read as the Allan deviation at tau = 1 s, i.e. the white-noise density N.
# Bias instability = the Allan floor. Rate random walk K from the printed drift onset tau_d:
# K sqrt(tau_d / 3) = floor  =>  K = floor * sqrt(3 / tau_d).
#   gyro x: 2.22e-3 * sqrt(3/2685) = 7.42e-5 ; gyro y: 6.14e-3 * sqrt(3/73) = 1.245e-3
#   accel x: 8.35e-5 * sqrt(3/3801) = 2.35e-6 ; accel y: 6.51e-5 * sqrt(3/3385) = 1.94e-6
# The paper gives no z figures: z copies x. Per-unit constants as in datasheet-mpu9250.yaml.
name: paper-mpu9250
description: Allan figures printed in the paper (gyro y drifts from 73 s; only gyro x is usable)
sources:
  - Hayashi & Terada 2026 preprint, Appendix A.2 (Figures A2, A3)
  - TDK MPU-9250 Product Specification rev 1.1 (131 LSB/(deg/s), 0.1 deg/s/g linear acceleration sensitivity)
  - Analog Devices ADXL354/ADXL355 data sheet rev C (256000 LSB/g at +-2 g)
gyro:
  lsb_per_dps: 131
  range_dps: 250
  initial_bias_max_dps: 5.0
  white_noise_dps_rthz: [2.42e-2, 2.92e-2, 2.42e-2]
  bias_instability_dps: [2.22e-3, 6.14e-3, 2.22e-3]
  rate_random_walk_dps_rts: [7.42e-5, 1.245e-3, 7.42e-5]
  temp_coefficient_dps_per_c: [0.010, -0.008, 0.006]
  scale_factor_error_max: 0.03
  misalignment_max_rad: 0.005
  g_sensitivity_max_dps_per_g: 0.1
  outlier_probability: 2.0e-4
  outlier_magnitude_dps: 2.0
  vibration_noise_dps: 0.05
accel:
  lsb_per_g: 256000
  range_g: 2.0
  white_noise_mps2_rthz: [3.53e-4, 6.25e-4, 3.53e-4]
  bias_instability_mps2: [8.35e-5, 6.51e-5, 8.35e-5]
  random_walk_mps2_rts: [2.35e-6, 1.94e-6, 2.35e-6]
  vibration_noise_mps2: 2.0e-3
  unit_calibration:            # the simulated unit's own Eq. 3 model (its truth): class +- uniform per-axis spread
    class_calibration: accel-table1      # the paper's ADXL355 (Table 1) as the class of values
    offset_spread_g: 0.025               # ADXL355 0 g offset, typical +-25 mg
    offset_slope_spread_g_per_c: 1.5e-4  # ADXL355 0 g offset vs temperature, typical +-0.15 mg/degC
    scale_spread: 0.02                   # our assumption: Table 1's own radii sit within 2 % of 1 (the data sheet's +-8 % is a limit)
    scale_slope_spread_per_c: 1.0e-4     # ADXL355 sensitivity change due to temperature, +-0.01 %/degC
temperature_sensor_noise_c: 0.05
