# IMU preset `tactical`: a tactical-grade MEMS IMU, Honeywell HG4930 class
# (the IMU seed 000 recommends for long-range drones).
#
# Datasheet units, converted to SI once by src/config/units.rs at the IMU rate
# of the run (white noise: SDF stddev = density * sqrt(rate)).
# *_bias_*: constant turn-on bias (SDF bias_mean), sign drawn per seed as in
# Gazebo. arw / vrw: white noise. See consumer.yaml for the full key list.
name: tactical
bias_model: constant_plus_gm  # turn-on biases are random constants (see consumer.yaml)
description: Tactical-grade MEMS IMU (HG4930 class)
sources:
  - "accelerometer: seed 000 section 3 (accel bias ~0.05 mg, VRW 0.02 m/s/sqrt(h))"
  - "gyro bias: chosen by us at the low end of the tactical range 1-10 deg/h, El-Sheimy & Youssef 2020, Satellite Navigation 1:2, Table 1"
  - "gyro ARW: HG4930-class datasheet figure about 0.04 deg/sqrt(h), rounded to 0.05"
gyro:
  bias_deg_per_h: 1.0
  arw_deg_per_sqrt_h: 0.05
accel:
  bias_mg: 0.05                  # seed 000
  vrw_m_per_s_per_sqrt_h: 0.02   # seed 000 (= 34 ug/sqrt(Hz))
