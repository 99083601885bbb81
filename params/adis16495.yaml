# IMU preset `adis16495`: the Analog Devices ADIS16495 of seed 001, Table 1.
#
# Datasheet units, converted to SI once by src/config/units.rs at the IMU rate
# of the run.
#
# Table 1 (seed 001)                 gyroscope              accelerometer
#   Bias                             0.8 deg/h              3.2 ug
#   Scale factor error               +-0.2 %                +-0.01 %
#   Misalignment error               +-0.05 deg             +-0.035 deg
#   G-sensitivity                    0.006-0.015 deg/s (/g) -
#   ARW / VRW                        0.09 deg/sqrt(h)       0.008 m/s/sqrt(h)
#   Noise density                    0.002 deg/s/sqrt(Hz)   17 ug/sqrt(Hz)
#
# Choices made here (the table is silent or ambiguous):
# - "Bias" 0.8 deg/h and 3.2 ug are the ADIS16495's in-run bias stability
#   figures: they become a first-order Gauss-Markov bias whose steady-state
#   spread is that figure (src/config/units.rs explains the mapping), with a
#   correlation time of 100 s (our choice; the table gives none). It starts in
#   its stationary distribution (SDF bias_stddev = the figure).
# - White noise uses ARW / VRW, which is what an Allan deviation at 1 s shows.
#   The noise densities of the table (0.002 deg/s/sqrt(Hz) = 0.12 deg/sqrt(h);
#   17 ug/sqrt(Hz) = 0.010 m/s/sqrt(h)) are band figures and slightly larger;
#   they are not used.
# - G-sensitivity: deg/s per g is the physical unit; we take the low end,
#   0.006 deg/s/g, as the typical value, on all 9 elements of G (the datasheet
#   figure applies to any axis).
# - Scale factor, misalignment and g-sensitivity are +- figures: each element
#   gets that magnitude with a sign drawn once per seed. Give lists instead
#   (scale_factor_percent: [0.2, -0.1, 0.15], misalignment_deg: six values
#   xy xz yx yz zx zy, g_sensitivity_deg_per_s_per_g: nine values row-major)
#   to describe one particular unit.
name: adis16495
# Gazebo's model: the in-run bias starts stationary (see consumer.yaml).
bias_model: gz_exact
description: Analog Devices ADIS16495 tactical MEMS IMU (seed 001, Table 1)
sources:
  - "seed 001 (Analysis of MEMS IMU Errors Impact on UAV Positioning Accuracy), Table 1; Analog Devices ADIS16495 datasheet"
gyro:
  arw_deg_per_sqrt_h: 0.09
  bias_instability_deg_per_h: 0.8
  bias_correlation_time_s: 100.0
  scale_factor_percent: 0.2
  misalignment_deg: 0.05
  g_sensitivity_deg_per_s_per_g: 0.006
accel:
  vrw_m_per_s_per_sqrt_h: 0.008
  bias_instability_ug: 3.2
  bias_correlation_time_s: 100.0
  scale_factor_percent: 0.01
  misalignment_deg: 0.035
