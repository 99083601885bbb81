# Parameters of the ins_gps_sim node, in the ROS 2 params-file format.
#
#   ins_gps_sim --ros-args --params-file params/ins_gps_sim.yaml [-p NAME:=VALUE ...]
#   ins_gps_sim --params-file params/ins_gps_sim.yaml
#
# Every value below is the built-in default, so this file changes nothing until
# you edit it. Precedence: defaults < IMU source (imu_preset / imu_sdf) < params
# files in the order given < -p overrides. Units are SI. Nested keys flatten to
# dotted names (imu: gyro: x: stddev  ==  imu.gyro.x.stddev).
# Parameters marked [start-up] cannot change while the node runs; all others can
# (ROS 2 parameter services, e.g. launch_scripts' rclpy tool). Out-of-range, NaN
# or wrongly typed values are rejected with the valid range. An integer is
# accepted where a double is expected (5 means 5.0).
/ins_gps_sim:
  ros__parameters:
    # --- run ---------------------------------------------------------------
    scenario: drone_flight    # [start-up] stationary | straight_cruise | drone_flight | circle
    seed: 1                   # [start-up] integer >= 0; same seed + parameters = same samples, bit for bit
    imu_rate_hz: 250.0        # [1, 2000] Hz (the x500 IMU rate)
    gps_rate_hz: 10.0         # [0.1, 50] Hz

    # --- IMU error model ---------------------------------------------------
    # [start-up] x500 (default; params/x500_imu.sdf) | consumer | tactical |
    # navigation | adis16495, or the path of a preset YAML file (datasheet units,
    # see params/consumer.yaml). Datasheet presets are converted at imu_rate_hz;
    # the signs of their scale-factor / misalignment / g-sensitivity errors are
    # drawn from the seed.
    imu_preset: x500
    # [start-up] instead of a preset: an SDF file with a <sensor type="imu"> (a bare
    # block, a model.sdf or a world). It sets the imu.* noise, imu_rate_hz from
    # <update_rate>, and the GPS noise from a navsat sensor if present.
    imu_sdf: ""
    imu_sdf_sensor: ""        # [start-up] which IMU sensor, if the SDF holds several

    # Individual IMU values override the preset (they are applied after it).
    # Listing them here pins them whatever imu_preset says, so they are left
    # commented out. Gyro in rad/s, accelerometer in m/s^2, times in s; x500 values:
    # imu:
    #   gyro:
    #     x:                  # also y, z
    #       mean: 0.0
    #       stddev: 4.36e-5                     # per sample (SDF semantics)
    #       bias_mean: 0.0                      # turn-on bias, sign drawn per seed
    #       bias_stddev: 0.0
    #       dynamic_bias_stddev: 7.27e-6        # Gauss-Markov; steady state = this * sqrt(tau/2)
    #       dynamic_bias_correlation_time: 400.0
    #       precision: 0.0                      # quantization step, 0 = none
    #     scale_factor: {x: 0.0, y: 0.0, z: 0.0}                    # fraction
    #     misalignment: {xy: 0.0, xz: 0.0, yx: 0.0, yz: 0.0, zx: 0.0, zy: 0.0}   # rad
    #     g_sensitivity: {xx: 0.0, xy: 0.0, xz: 0.0, yx: 0.0, yy: 0.0, yz: 0.0, zx: 0.0, zy: 0.0, zz: 0.0}  # (rad/s)/(m/s^2)
    #   accel:
    #     x: {mean: 0.0, stddev: 0.000196, bias_mean: 0.0, bias_stddev: 0.0,
    #         dynamic_bias_stddev: 4.9e-5, dynamic_bias_correlation_time: 400.0, precision: 0.0}
    #     scale_factor: {x: 0.0, y: 0.0, z: 0.0}
    #     misalignment: {xy: 0.0, xz: 0.0, yx: 0.0, yz: 0.0, zx: 0.0, zy: 0.0}

    # --- GPS (PX4 SIM_GPS_* names) -------------------------------------------
    SIM_GPS_POS_STD: 0.2      # [0, 100] m, horizontal position noise per axis (north, east)
    SIM_GPS_ALT_STD: 0.5      # [0, 100] m, vertical position noise
    SIM_GPS_VXY_STD: 0.06     # [0, 100] m/s, horizontal velocity noise per axis
    SIM_GPS_VZ_STD: 0.158     # [0, 100] m/s, vertical velocity noise
    SIM_GPS_USED: 10          # [0, 50] satellites reported; fewer than 4 = no fix (as PX4)
    SIM_GPS_JAM: false        # jam the GPS now
    SIM_GPS_JAM_MODE: denied  # denied (no fix) | degraded (PX4 "garbage": eph 20-40 m, few satellites)

    # --- ROS frames ----------------------------------------------------------
    imu_frame_id: imu_link
    gps_frame_id: gps_link
    world_frame_id: map       # ENU world frame of truth/odometry and ins/odometry
    base_frame_id: base_link  # FLU body frame (child_frame_id)

    # --- pacing --------------------------------------------------------------
    publish_batch_ms: 4.0     # [0, 20] ms; wake at most once per this period, publish every sample due
                              # (stamps exact, a sample leaves at most this late); 0 = one wake-up per sample

    # --- onboard INS filter (ins.*) --------------------------------------------
    ins:
      states: 15              # [start-up] 15 | 21 (adds gyro and accel scale factors)
      imu_spec: sim           # [start-up] the IMU the filter believes it has: sim (the simulated one) |
                              # a preset (x500, consumer, tactical, navigation, adis16495, or a preset file) |
                              # custom (the ins.imu.* values below, same on every axis)
      cov_predict_period_s: 0.0   # [start-up] [0, 0.1] s, covariance propagation period; 0 = every sample
      # imu:                  # [start-up] used with imu_spec: custom (defaults: x500 at 250 Hz)
      #   gyro_noise_density: 2.7575e-6    # rad/s/sqrt(Hz)
      #   accel_noise_density: 1.2396e-5   # m/s^2/sqrt(Hz)
      #   gyro_bias_std: 1.0281e-4         # rad/s, switch-on and Gauss-Markov steady state
      #   accel_bias_std: 6.9296e-4        # m/s^2
      #   bias_tau_s: 400.0                # s, 0 = random constant
      gps:
        gate_sigma: 5.0       # [0.5, 100] innovation gate (EKF2_GPS_P_GATE / _V_GATE)
        fuse_velocity: true
        fuse_vertical: true
        req_eph_m: 3.0        # [0, 1000] m (EKF2_REQ_EPH); 0 = off
        req_epv_m: 5.0        # [0, 1000] m (EKF2_REQ_EPV)
        req_sacc_m_s: 0.5     # [0, 100] m/s (EKF2_REQ_SACC)
        req_nsats: 6          # [0, 50] (EKF2_REQ_NSATS)
        reject_jammed: true
        dead_reckoning_timeout_s: 1.0   # [0.05, 60] s without fused position -> dead reckoning
        noaid_timeout_s: 5.0            # [0.1, 3600] s -> horizontal position invalid (EKF2_NOAID_TOUT)
        gate_reset_timeout_s: 7.0       # [0.1, 3600] s of gate rejections -> reset to GPS
        outage_reset_timeout_s: 7.0     # [0.1, 3600] s without fused position, then GPS back -> one reset
