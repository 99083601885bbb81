# IMU preset `consumer`: a low-cost consumer MEMS IMU (smartphone / toy-drone
# class, MPU-6000 / ICM-20602 family), calibrated at the factory only.
#
# Datasheet units, converted to SI once by src/config/units.rs at the IMU rate
# of the run (white noise: SDF stddev = density * sqrt(rate)).
#
# How each figure is used:
#   *_bias_*           constant turn-on bias (SDF bias_mean); as in Gazebo its
#                      sign is drawn at random per seed, its magnitude is this.
#   arw / vrw          white noise (SDF stddev at the IMU rate).
#   deterministic errors (scale factor, misalignment, g-sensitivity): a single
#                      number is a datasheet +- figure: every element gets that
#                      magnitude with a sign drawn once per seed; a list gives
#                      the actual errors of one unit, used as written.
#
# All keys a preset file may use (give at most one unit variant of each
# quantity; each takes one number, or a list of 3 per axis x y z, 6 for
# misalignment xy xz yx yz zx zy, 9 row-major for g-sensitivity):
#   gyro:
#     arw_deg_per_sqrt_h | noise_density_deg_per_s_per_sqrt_hz | noise_density_deg_per_h_per_sqrt_hz
#     bias_deg_per_h | bias_deg_per_s                          constant turn-on bias
#     bias_instability_deg_per_h | bias_instability_deg_per_s  Gauss-Markov steady-state spread
#     bias_correlation_time_s                                  needed with a bias instability
#     scale_factor_ppm | scale_factor_percent
#     misalignment_deg
#     g_sensitivity_deg_per_s_per_g | g_sensitivity_deg_per_h_per_g
#   accel:
#     vrw_m_per_s_per_sqrt_h | noise_density_ug_per_sqrt_hz | noise_density_mg_per_sqrt_hz
#     bias_mg | bias_ug
#     bias_instability_mg | bias_instability_ug
#     bias_correlation_time_s
#     scale_factor_ppm | scale_factor_percent
#     misalignment_deg
#   bias_model: gz_exact | constant_plus_gm   (top level; default gz_exact)
#     gz_exact: Gazebo's noise model, one Gauss-Markov state per axis; a turn-on
#       bias and a bias instability cannot both be given for one sensor (the
#       constant part would decay with the correlation time); an instability
#       starts in its stationary distribution.
#     constant_plus_gm: a real sensor's model (and KF-GINS's): the turn-on bias
#       is a random constant, an instability is a separate in-run Gauss-Markov
#       bias that starts at zero; both may be given.
name: consumer
# Turn-on biases only: both models simulate the same sensor; the filter that
# follows it (ins.imu_spec sim) keeps its bias estimates from decaying.
bias_model: constant_plus_gm
description: Low-cost consumer MEMS IMU (smartphone / toy drone)
sources:
  - "accelerometer: seed 000 section 3 (accel bias ~2 mg, VRW 0.1 m/s/sqrt(h))"
  - "gyro: chosen by us; El-Sheimy & Youssef 2020, Satellite Navigation 1:2, Table 1 (commercial grade gyro drift 0.1 deg/s)"
  - "gyro ARW: typical consumer MEMS noise density 0.005 deg/s/sqrt(Hz) (= 0.3 deg/sqrt(h)), e.g. InvenSense MPU-6000 / ICM-20602 class datasheets"
gyro:
  bias_deg_per_h: 360.0          # = 0.1 deg/s
  arw_deg_per_sqrt_h: 0.3        # = 0.005 deg/s/sqrt(Hz)
accel:
  bias_mg: 2.0                   # seed 000
  vrw_m_per_s_per_sqrt_h: 0.1    # seed 000 (= 170 ug/sqrt(Hz))
