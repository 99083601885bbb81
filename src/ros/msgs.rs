//! ROS 2 message types as serde structs, for ros2-client's CDR serializer.
//!
//! CDR is positional: every struct lists its fields in exactly the order of
//! the `.msg` definition it mirrors (ROS 2 Kilted, `common_interfaces` 5.5),
//! and fixed-size arrays serialize without a length prefix. Constants of the
//! `.msg` files are associated constants here.
//!
//! Only the adapter uses these; the core never sees ENU/FLU.

use ros2_client::MessageTypeName;
use serde::{de, ser::SerializeTuple, Deserialize, Deserializer, Serialize, Serializer};

pub use ros2_client::builtin_interfaces::Time;

/// A message type with its ROS 2 package and name (for topic creation).
pub trait RosMessage {
    const PACKAGE: &'static str;
    const NAME: &'static str;
    fn type_name() -> MessageTypeName {
        MessageTypeName::new(Self::PACKAGE, Self::NAME)
    }
}

macro_rules! ros_message {
    ($t:ty, $pkg:literal, $name:literal) => {
        impl RosMessage for $t {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = $name;
        }
    };
}

/// `std_msgs/Header`: `builtin_interfaces/Time stamp`, `string frame_id`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

/// `geometry_msgs/Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/Point`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/Quaternion` (note the x, y, z, w order of the `.msg`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Quaternion {
    pub const IDENTITY: Quaternion = Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 };
}

/// `geometry_msgs/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}

/// `geometry_msgs/Twist`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}

/// A row-major 6x6 covariance, `float64[36]` in the `.msg` files
/// (order x, y, z, rotation about x, y, z). serde's built-in array support
/// stops at 32 elements, so this newtype serializes the 36 values as a tuple,
/// which CDR writes exactly like a fixed-size array.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Covariance6(pub [f64; 36]);

impl Default for Covariance6 {
    fn default() -> Self {
        Covariance6([0.0; 36])
    }
}

impl Covariance6 {
    /// A diagonal covariance with the given variances.
    pub fn diagonal(var: [f64; 6]) -> Self {
        let mut c = [0.0; 36];
        for (i, v) in var.iter().enumerate() {
            c[i * 7] = *v;
        }
        Covariance6(c)
    }
    /// Element (row, col).
    pub fn at(&self, row: usize, col: usize) -> f64 {
        self.0[row * 6 + col]
    }
}

impl Serialize for Covariance6 {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(36)?;
        for v in &self.0 {
            t.serialize_element(v)?;
        }
        t.end()
    }
}

impl<'de> Deserialize<'de> for Covariance6 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> de::Visitor<'de> for V {
            type Value = Covariance6;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("36 float64 values")
            }
            fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<Covariance6, A::Error> {
                let mut c = [0.0; 36];
                for (i, slot) in c.iter_mut().enumerate() {
                    *slot = seq.next_element()?.ok_or_else(|| de::Error::invalid_length(i, &self))?;
                }
                Ok(Covariance6(c))
            }
        }
        d.deserialize_tuple(36, V)
    }
}

/// `geometry_msgs/PoseWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    pub pose: Pose,
    pub covariance: Covariance6,
}

/// `geometry_msgs/TwistWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    pub twist: Twist,
    pub covariance: Covariance6,
}

/// `geometry_msgs/TwistWithCovarianceStamped`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovarianceStamped {
    pub header: Header,
    pub twist: TwistWithCovariance,
}
ros_message!(TwistWithCovarianceStamped, "geometry_msgs", "TwistWithCovarianceStamped");

/// `sensor_msgs/Imu`. Covariances are row-major 3x3; `orientation_covariance[0]
/// = -1` means "no orientation estimate" (REP-145 / the `.msg` comment).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Imu {
    pub header: Header,
    pub orientation: Quaternion,
    pub orientation_covariance: [f64; 9],
    pub angular_velocity: Vector3,
    pub angular_velocity_covariance: [f64; 9],
    pub linear_acceleration: Vector3,
    pub linear_acceleration_covariance: [f64; 9],
}
ros_message!(Imu, "sensor_msgs", "Imu");

/// `sensor_msgs/NavSatStatus`: `int8 status`, `uint16 service`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct NavSatStatus {
    pub status: i8,
    pub service: u16,
}

impl NavSatStatus {
    pub const STATUS_UNKNOWN: i8 = -2;
    pub const STATUS_NO_FIX: i8 = -1;
    pub const STATUS_FIX: i8 = 0;
    pub const STATUS_SBAS_FIX: i8 = 1;
    pub const STATUS_GBAS_FIX: i8 = 2;
    pub const SERVICE_GPS: u16 = 1;
    pub const SERVICE_GLONASS: u16 = 2;
    pub const SERVICE_COMPASS: u16 = 4;
    pub const SERVICE_GALILEO: u16 = 8;
}

/// `sensor_msgs/NavSatFix`. Latitude/longitude in degrees, altitude in metres
/// above the WGS-84 ellipsoid, `position_covariance` row-major ENU [m^2].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NavSatFix {
    pub header: Header,
    pub status: NavSatStatus,
    pub latitude: f64,
    pub longitude: f64,
    pub altitude: f64,
    pub position_covariance: [f64; 9],
    pub position_covariance_type: u8,
}
ros_message!(NavSatFix, "sensor_msgs", "NavSatFix");

impl NavSatFix {
    pub const COVARIANCE_TYPE_UNKNOWN: u8 = 0;
    pub const COVARIANCE_TYPE_APPROXIMATED: u8 = 1;
    pub const COVARIANCE_TYPE_DIAGONAL_KNOWN: u8 = 2;
    pub const COVARIANCE_TYPE_KNOWN: u8 = 3;
}

/// `nav_msgs/Odometry`: pose in `header.frame_id`, twist in `child_frame_id`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    pub header: Header,
    pub child_frame_id: String,
    pub pose: PoseWithCovariance,
    pub twist: TwistWithCovariance,
}
ros_message!(Odometry, "nav_msgs", "Odometry");

/// `px4_msgs/msg/VehicleOdometry` (PX4 v1.14-v1.16; see `msg/VehicleOdometry.msg`).
/// DDS type `px4_msgs::msg::dds_::VehicleOdometry_`. All floats are float32.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VehicleOdometry {
    /// \[us\]
    pub timestamp: u64,
    /// \[us\]
    pub timestamp_sample: u64,
    pub pose_frame: u8,
    pub position: [f32; 3],
    pub q: [f32; 4],
    pub velocity_frame: u8,
    pub velocity: [f32; 3],
    pub angular_velocity: [f32; 3],
    pub position_variance: [f32; 3],
    pub orientation_variance: [f32; 3],
    pub velocity_variance: [f32; 3],
    pub reset_counter: u8,
    pub quality: i8,
}
ros_message!(VehicleOdometry, "px4_msgs", "VehicleOdometry");

impl VehicleOdometry {
    pub const POSE_FRAME_UNKNOWN: u8 = 0;
    pub const POSE_FRAME_NED: u8 = 1;
    pub const POSE_FRAME_FRD: u8 = 2;
    pub const VELOCITY_FRAME_UNKNOWN: u8 = 0;
    pub const VELOCITY_FRAME_NED: u8 = 1;
    pub const VELOCITY_FRAME_FRD: u8 = 2;
    pub const VELOCITY_FRAME_BODY_FRD: u8 = 3;
}

/// `px4_msgs/msg/VehicleLocalPosition` (PX4 v1.15, `msg/px4/VehicleLocalPosition.msg`):
/// what PX4 SIH publishes as `/fmu/out/vehicle_local_position_groundtruth`.
/// DDS type `px4_msgs::msg::dds_::VehicleLocalPosition_`; floats are float32
/// except `ref_lat` / `ref_lon`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VehicleLocalPosition {
    /// \[us\] (agent clock over DDS)
    pub timestamp: u64,
    /// \[us\]
    pub timestamp_sample: u64,
    pub xy_valid: bool,
    pub z_valid: bool,
    pub v_xy_valid: bool,
    pub v_z_valid: bool,
    /// NED position \[m\]
    pub x: f32,
    pub y: f32,
    pub z: f32,
    pub delta_xy: [f32; 2],
    pub xy_reset_counter: u8,
    pub delta_z: f32,
    pub z_reset_counter: u8,
    /// NED velocity \[m/s\]
    pub vx: f32,
    pub vy: f32,
    pub vz: f32,
    pub z_deriv: f32,
    pub delta_vxy: [f32; 2],
    pub vxy_reset_counter: u8,
    pub delta_vz: f32,
    pub vz_reset_counter: u8,
    pub ax: f32,
    pub ay: f32,
    pub az: f32,
    pub heading: f32,
    pub heading_var: f32,
    pub unaided_heading: f32,
    pub delta_heading: f32,
    pub heading_reset_counter: u8,
    pub heading_good_for_control: bool,
    pub tilt_var: f32,
    pub xy_global: bool,
    pub z_global: bool,
    /// \[us\] (PX4 time, not mapped by the bridge)
    pub ref_timestamp: u64,
    /// Origin of the local frame \[deg\], \[deg\], \[m AMSL\]
    pub ref_lat: f64,
    pub ref_lon: f64,
    pub ref_alt: f32,
    pub dist_bottom: f32,
    pub dist_bottom_valid: bool,
    pub dist_bottom_sensor_bitfield: u8,
    pub eph: f32,
    pub epv: f32,
    pub evh: f32,
    pub evv: f32,
    pub dead_reckoning: bool,
    pub vxy_max: f32,
    pub vz_max: f32,
    pub hagl_min: f32,
    pub hagl_max: f32,
}
ros_message!(VehicleLocalPosition, "px4_msgs", "VehicleLocalPosition");

/// `px4_msgs/msg/VehicleAttitude` (PX4 v1.15): `q` = \[w, x, y, z\], body FRD -> NED.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VehicleAttitude {
    /// \[us\]
    pub timestamp: u64,
    /// \[us\]
    pub timestamp_sample: u64,
    pub q: [f32; 4],
    pub delta_q_reset: [f32; 4],
    pub quat_reset_counter: u8,
}
ros_message!(VehicleAttitude, "px4_msgs", "VehicleAttitude");

/// `px4_msgs/msg/VehicleAngularVelocity` (PX4 v1.15): body FRD rate \[rad/s\].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VehicleAngularVelocity {
    /// \[us\]
    pub timestamp: u64,
    /// \[us\]
    pub timestamp_sample: u64,
    pub xyz: [f32; 3],
    pub xyz_derivative: [f32; 3],
}
ros_message!(VehicleAngularVelocity, "px4_msgs", "VehicleAngularVelocity");

/// `px4_msgs/msg/VehicleGlobalPosition` (PX4 v1.15).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VehicleGlobalPosition {
    /// \[us\]
    pub timestamp: u64,
    /// \[us\]
    pub timestamp_sample: u64,
    /// \[deg\]
    pub lat: f64,
    pub lon: f64,
    /// AMSL \[m\]
    pub alt: f32,
    pub alt_ellipsoid: f32,
    pub delta_alt: f32,
    pub lat_lon_reset_counter: u8,
    pub alt_reset_counter: u8,
    pub eph: f32,
    pub epv: f32,
    pub terrain_alt: f32,
    pub terrain_alt_valid: bool,
    pub dead_reckoning: bool,
}
ros_message!(VehicleGlobalPosition, "px4_msgs", "VehicleGlobalPosition");

/// `ins_gps_sim_msgs/msg/InsStatus` (`msg/msg/InsStatus.msg`), DDS type
/// `ins_gps_sim_msgs::msg::dds_::InsStatus_`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InsStatus {
    pub header: Header,
    pub mode: u8,
    pub initialised: bool,
    pub dead_reckoning: bool,
    pub horizontal_position_valid: bool,
    pub jamming_state: u8,
    pub reset_counter: u8,
    pub time_since_gps_fused: f64,
    pub gps_stamp: f64,
    pub innovation: [f64; 6],
    pub innovation_variance: [f64; 6],
    pub test_ratio: [f64; 6],
    pub fused: [bool; 6],
    pub reject_reason: [String; 6],
    pub fix_reject_reason: String,
    pub nis_position: f64,
    pub nis_velocity: f64,
    pub position_std: [f64; 3],
    pub velocity_std: [f64; 3],
    pub attitude_std: [f64; 3],
    pub gyro_bias: [f64; 3],
    pub accel_bias: [f64; 3],
    pub imu_samples: u64,
    pub imu_rejected: u64,
    pub gps_fused: u64,
    pub gps_rejected: u64,
    pub updates_skipped: u64,
    pub imu_gaps: u64,
    pub imu_bridged: u64,
    pub long_gaps: u64,
    pub heading_realigns: u64,
    pub last_imu_gap: f64,
    pub heading_check_armed: bool,
}
ros_message!(InsStatus, "ins_gps_sim_msgs", "InsStatus");

impl InsStatus {
    pub const MODE_ALIGNING: u8 = 0;
    pub const MODE_WAITING_FOR_GPS: u8 = 1;
    pub const MODE_AIDED: u8 = 2;
    pub const MODE_DEAD_RECKONING: u8 = 3;
    pub const JAM_NONE: u8 = 0;
    pub const JAM_DENIED: u8 = 1;
    pub const JAM_DEGRADED: u8 = 2;
}

/// `rosgraph_msgs/Clock`: `builtin_interfaces/Time clock` (the `/clock`
/// topic of simulated time). ros2-client's spinner reads `/clock` as a bare
/// `builtin_interfaces/Time`, which has the same CDR layout but another DDS
/// type name, so it never matches a ROS 2 `/clock` writer; the node reads it
/// with this type instead ([`super::clock`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Clock {
    pub clock: Time,
}
ros_message!(Clock, "rosgraph_msgs", "Clock");

/// `diagnostic_msgs/KeyValue`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}

/// `diagnostic_msgs/DiagnosticStatus` (`byte level`: an octet in Kilted).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
    pub const ERROR: u8 = 2;
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/DiagnosticArray`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}
ros_message!(DiagnosticArray, "diagnostic_msgs", "DiagnosticArray");

#[cfg(test)]
mod tests {
    use super::*;
    use ros2_client::dds::rustdds::cdr_encoding::to_vec;

    // The CDR body (without the 4-byte encapsulation header) of a message,
    // little endian, as RustDDS writes it.
    fn cdr<T: Serialize>(m: &T) -> Vec<u8> {
        to_vec::<T, byteorder::LittleEndian>(m).expect("serializes")
    }

    #[test]
    fn covariance6_is_36_plain_doubles() {
        let c = Covariance6::diagonal([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let b = cdr(&c);
        assert_eq!(b.len(), 36 * 8);
        assert_eq!(f64::from_le_bytes(b[7 * 8..8 * 8].try_into().unwrap()), 2.0);
        assert_eq!(c.at(5, 5), 6.0);
    }

    #[test]
    fn navsatstatus_layout() {
        // int8 then uint16 aligned to 2: 1 + 1 pad + 2 bytes.
        let b = cdr(&NavSatStatus { status: -1, service: NavSatStatus::SERVICE_GPS });
        assert_eq!(b, vec![0xff, 0, 1, 0]);
    }

    #[test]
    fn imu_size_matches_msg_layout() {
        let m = Imu {
            header: Header { stamp: Time::new(1, 2), frame_id: "imu_link".into() },
            orientation: Quaternion::IDENTITY,
            orientation_covariance: [-1.0, 0., 0., 0., 0., 0., 0., 0., 0.],
            angular_velocity: Vector3::default(),
            angular_velocity_covariance: [0.0; 9],
            linear_acceleration: Vector3::default(),
            linear_acceleration_covariance: [0.0; 9],
        };
        // stamp 8, string len 4 + "imu_link\0" 9 = 21 -> pad to 24, then
        // 4 + 9 + 3 + 9 + 3 + 9 = 37 doubles.
        assert_eq!(cdr(&m).len(), 24 + 37 * 8);
    }

    #[test]
    fn vehicle_odometry_layout() {
        let m = VehicleOdometry {
            timestamp: 1,
            timestamp_sample: 2,
            pose_frame: 1,
            position: [0.0; 3],
            q: [1.0, 0.0, 0.0, 0.0],
            velocity_frame: 1,
            velocity: [0.0; 3],
            angular_velocity: [0.0; 3],
            position_variance: [0.0; 3],
            orientation_variance: [0.0; 3],
            velocity_variance: [0.0; 3],
            reset_counter: 7,
            quality: -1,
        };
        // 16 (two u64) + 1 (pose_frame) + 3 pad + 7 floats (28) + 1 (velocity_frame)
        // + 3 pad + 15 floats (60) + 2 bytes = 114.
        let b = cdr(&m);
        assert_eq!(b.len(), 114);
        assert_eq!(b[16], 1);
        assert_eq!(f32::from_le_bytes(b[32..36].try_into().unwrap()), 1.0);
        assert_eq!(&b[112..], &[7, 0xff]);
    }

    /// One field of a `.msg` file: type, name, array length (1 for a scalar).
    fn msg_fields(text: &str) -> Vec<(String, String, usize)> {
        let mut v = Vec::new();
        for line in text.lines() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() || line.contains('=') {
                continue; // blank, comment or constant
            }
            let mut it = line.split_whitespace();
            let (ty, name) = (it.next().unwrap(), it.next().unwrap());
            let (base, n) = match ty.split_once('[') {
                Some((b, rest)) => (b, rest.trim_end_matches(']').parse().unwrap()),
                None => (ty, 1),
            };
            v.push((base.to_string(), name.to_string(), n));
        }
        v
    }

    /// The CDR body (little endian, aligned to each type's size as CDR
    /// requires) of a message laid out field by field from its `.msg`, with
    /// a distinct value in every element, and those values by field name.
    fn msg_bytes(text: &str) -> (Vec<u8>, Vec<(String, Vec<serde_yaml_ng::Value>)>) {
        use serde_yaml_ng::Value;
        let (mut b, mut expect) = (Vec::new(), Vec::new());
        for (i, (ty, name, n)) in msg_fields(text).into_iter().enumerate() {
            let mut vals = Vec::new();
            for j in 0..n {
                let k = (i * 4 + j + 1) as u64;
                let size = match ty.as_str() {
                    "uint64" | "float64" => 8,
                    "float32" => 4,
                    "uint8" | "int8" | "bool" => 1,
                    t => panic!("type {t} not handled"),
                };
                while b.len() % size != 0 {
                    b.push(0);
                }
                match ty.as_str() {
                    "uint64" => {
                        b.extend_from_slice(&(k << 40 | k).to_le_bytes());
                        vals.push(Value::from(k << 40 | k));
                    }
                    "float64" => {
                        let x = k as f64 + 0.25 + 1e-9;
                        b.extend_from_slice(&x.to_le_bytes());
                        vals.push(Value::from(x));
                    }
                    "float32" => {
                        let x = k as f32 + 0.5;
                        b.extend_from_slice(&x.to_le_bytes());
                        vals.push(Value::from(f64::from(x)));
                    }
                    "uint8" => {
                        b.push(k as u8);
                        vals.push(Value::from(k as u8));
                    }
                    "int8" => {
                        b.push(k as u8);
                        vals.push(Value::from(k as u8 as i8));
                    }
                    _ => {
                        b.push((k % 2) as u8);
                        vals.push(Value::from(k % 2 == 1));
                    }
                }
            }
            expect.push((name, vals));
        }
        (b, expect)
    }

    /// Decode the `.msg` layout into `T`: every field must land in the
    /// struct field of the same name, in the same order, and the whole body
    /// must be consumed; `T` must encode back to the same bytes.
    fn check_against_msg<T: Serialize + for<'de> Deserialize<'de>>(text: &str) {
        use serde_yaml_ng::Value;
        let (bytes, expect) = msg_bytes(text);
        let (m, used) = ros2_client::dds::rustdds::cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(&bytes).expect("decodes");
        assert_eq!(used, bytes.len(), "the struct reads the whole message");
        assert_eq!(cdr(&m), bytes, "encodes back to the .msg layout");
        let Value::Mapping(map) = serde_yaml_ng::to_value(&m).unwrap() else { panic!("not a struct") };
        let names: Vec<String> = map.keys().map(|k| k.as_str().unwrap().to_string()).collect();
        assert_eq!(names, expect.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>(), "field names and order");
        for (name, vals) in &expect {
            let got = &map[name.as_str()];
            let got = match got {
                Value::Sequence(s) => s.clone(),
                v => vec![v.clone()],
            };
            assert_eq!(&got, vals, "field {name}");
        }
    }

    #[test]
    fn px4_ground_truth_structs_match_the_msg_files() {
        check_against_msg::<VehicleLocalPosition>(include_str!("../../msg/px4/VehicleLocalPosition.msg"));
        check_against_msg::<VehicleAttitude>(include_str!("../../msg/px4/VehicleAttitude.msg"));
        check_against_msg::<VehicleAngularVelocity>(include_str!("../../msg/px4/VehicleAngularVelocity.msg"));
        check_against_msg::<VehicleGlobalPosition>(include_str!("../../msg/px4/VehicleGlobalPosition.msg"));
        check_against_msg::<VehicleOdometry>(include_str!("../../msg/VehicleOdometry.msg"));
    }
}
