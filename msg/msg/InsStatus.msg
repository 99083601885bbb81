# Health of the ins_gps_sim onboard INS/GPS filter, published on ins/status
# at the odometry rate. Frames: NED / FRD (the filter's own), SI units.
# DDS type ins_gps_sim_msgs::msg::dds_::InsStatus_.

std_msgs/Header header

# Filter mode
uint8 MODE_ALIGNING = 0          # collecting IMU data for levelling
uint8 MODE_WAITING_FOR_GPS = 1   # levelled, no good fix yet
uint8 MODE_AIDED = 2             # GPS fused recently
uint8 MODE_DEAD_RECKONING = 3    # no GPS fused for longer than the dead-reckoning timeout
uint8 mode

bool initialised
bool dead_reckoning              # inertial-only navigation
bool horizontal_position_valid   # false once dead reckoning lasted longer than the no-aiding timeout

# Jamming as reported by the receiver on the last fix
uint8 JAM_NONE = 0
uint8 JAM_DENIED = 1
uint8 JAM_DEGRADED = 2
uint8 jamming_state

uint8 reset_counter              # increments once per position/velocity reset (wraps at 256)
float64 time_since_gps_fused     # [s]; NaN if never fused

# The last GPS epoch, per component: position N, E, D [m] then velocity N, E, D [m/s]
float64 gps_stamp                # [s] scenario time of that fix
float64[6] innovation            # z - h(x), a priori
float64[6] innovation_variance   # H P H^T + R
float64[6] test_ratio            # innovation^2 / (gate^2 * innovation_variance); > 1 fails the gate
bool[6] fused
string[6] reject_reason          # empty when fused; e.g. "gate", "no_fix", "quality:eph", "not_yet_healthy"
string fix_reject_reason         # why the whole fix was not used; empty when it was
float64 nis_position             # 3-dof normalised innovation squared; NaN when not fused
float64 nis_velocity

# 1-sigma uncertainty of the solution
float64[3] position_std          # [m] N, E, D
float64[3] velocity_std          # [m/s] N, E, D
float64[3] attitude_std          # [rad] about N, E, D

# Estimated sensor errors
float64[3] gyro_bias             # [rad/s] body FRD
float64[3] accel_bias            # [m/s^2] body FRD

# Counters (monotonic since start)
uint64 imu_samples
uint64 imu_rejected              # non-finite, out of range or out of order
uint64 gps_fused
uint64 gps_rejected              # gate, quality, non-finite, out of range, time
uint64 updates_skipped           # numerical reasons (singular innovation variance)

# IMU gaps and heading (appended; see README "IMU gaps and heading")
uint64 imu_gaps                  # intervals longer than max_imu_dt_s (bridged, or restarting the filter)
uint64 imu_bridged               # intervals that lost samples, bridged with their error in the covariance
uint64 long_gaps                 # bridged gaps at least realign.gap_s long (each arms the heading check)
uint64 heading_realigns          # heading turned to the estimate from GPS velocity changes
float64 last_imu_gap             # [s] length of the last bridged interval; 0 if none
bool heading_check_armed         # a long gap or a reset made the heading suspect; the next manoeuvre decides
