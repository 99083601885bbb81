# IMU preset `navigation`: a navigation-grade IMU (ring-laser or fibre-optic
# gyros, servo accelerometers; seed 000's "cruise missile grade FOG").
#
# Datasheet units, converted to SI once by src/config/units.rs at the IMU rate
# of the run (white noise: SDF stddev = density * sqrt(rate)).
# *_bias_*: constant turn-on bias (SDF bias_mean), sign drawn per seed as in
# Gazebo. arw / vrw: white noise. See consumer.yaml for the full key list.
name: navigation
bias_model: constant_plus_gm  # turn-on biases are random constants (see consumer.yaml)
description: Navigation-grade IMU (FOG / RLG class)
sources:
  - "accelerometer: seed 000 section 3 (accel bias ~0.005 mg, VRW 0.005 m/s/sqrt(h))"
  - "gyro: chosen by us from El-Sheimy & Youssef 2020, Satellite Navigation 1:2, Table 1 (navigation grade gyro drift < 0.01 deg/h, ARW about 0.002 deg/sqrt(h)); Groves 2013, 2nd ed., section 4.4"
gyro:
  bias_deg_per_h: 0.01
  arw_deg_per_sqrt_h: 0.002
accel:
  bias_mg: 0.005                 # seed 000 (= 5 ug)
  vrw_m_per_s_per_sqrt_h: 0.005  # seed 000 (= 8.5 ug/sqrt(Hz))
