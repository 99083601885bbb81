# Follow-mode tests (test_follow.py): a perfect IMU, so imu/data must equal the
# closed-form specific force and angular rate of the played truth. Every
# noise term of the Gazebo model is zero on every axis (white noise, white-noise
# mean, turn-on bias, Gauss-Markov bias, quantization), and the MEMS scale
# factors are zero (misalignment and g-sensitivity are zero by default).
# The truth.* values are set by the tests on the command line.
ins_gps_sim:
  ros__parameters:
    imu_rate_hz: 100.0
    gps_rate_hz: 10.0
    imu:
      gyro:
        x: {mean: 0.0, stddev: 0.0, bias_mean: 0.0, bias_stddev: 0.0, dynamic_bias_stddev: 0.0, dynamic_bias_correlation_time: 0.0, precision: 0.0}
        y: {mean: 0.0, stddev: 0.0, bias_mean: 0.0, bias_stddev: 0.0, dynamic_bias_stddev: 0.0, dynamic_bias_correlation_time: 0.0, precision: 0.0}
        z: {mean: 0.0, stddev: 0.0, bias_mean: 0.0, bias_stddev: 0.0, dynamic_bias_stddev: 0.0, dynamic_bias_correlation_time: 0.0, precision: 0.0}
        scale_factor: {x: 0.0, y: 0.0, z: 0.0}
      accel:
        x: {mean: 0.0, stddev: 0.0, bias_mean: 0.0, bias_stddev: 0.0, dynamic_bias_stddev: 0.0, dynamic_bias_correlation_time: 0.0, precision: 0.0}
        y: {mean: 0.0, stddev: 0.0, bias_mean: 0.0, bias_stddev: 0.0, dynamic_bias_stddev: 0.0, dynamic_bias_correlation_time: 0.0, precision: 0.0}
        z: {mean: 0.0, stddev: 0.0, bias_mean: 0.0, bias_stddev: 0.0, dynamic_bias_stddev: 0.0, dynamic_bias_correlation_time: 0.0, precision: 0.0}
        scale_factor: {x: 0.0, y: 0.0, z: 0.0}
