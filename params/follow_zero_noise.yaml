# Follow mode with a perfect IMU (truth.source:=topic): imu/data equals the
# closed-form specific force and angular rate of the followed truth.
# `imu_preset: ideal` sets every IMU error term to zero on every axis (white
# noise, its mean, turn-on bias, Gauss-Markov bias, quantization, scale
# factor, misalignment, g-sensitivity). The GPS keeps its noise; add
# `gps_ideal: true` for fixes equal to the truth as well.
# Used by tests/integration/test_follow.py; the truth.* values there are set
# on the command line.
ins_gps_sim:
  ros__parameters:
    imu_preset: ideal
    imu_rate_hz: 100.0
    gps_rate_hz: 10.0
