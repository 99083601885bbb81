"""ROS 2 launch file: this node's sensors and INS on a PX4 SITL + Gazebo flight.

    ros2 launch launch_scripts/px4_sitl.launch.py [model:=x500_0] [world:=default]
        [bridge_imu:=false] [start_agent:=true] [agent_port:=8888] [binary:=PATH]
        [params_file:=FILE] [origin_lat_deg:=...] [origin_lon_deg:=...] [origin_alt_m:=...]

Start PX4 first (`make px4_sitl gz_x500` in PX4-Autopilot; see README,
"Flying PX4 SITL with this node's sensors"). This file starts:

- `ros_gz_bridge parameter_bridge` for, Gazebo -> ROS only:
  - `/model/<model>/odometry`  gz.msgs.Odometry -> nav_msgs/msg/Odometry
    (the model's OdometryPublisher: pose in the world ENU frame, twist in
    the body FLU frame);
  - `/clock`  gz.msgs.Clock -> rosgraph_msgs/msg/Clock (sim time);
  - with `bridge_imu:=true`, the model's IMU
    `/world/<world>/model/<model>/link/base_link/sensor/imu_sensor/imu`
    gz.msgs.IMU -> sensor_msgs/msg/Imu, remapped to `/<model>/imu` (the
    topic PX4's gz_bridge itself reads). Use it only if that IMU is
    noiseless: PX4's x500 SDF gives it Gaussian noise, which would enter
    the truth; by default the truth specific force and rate are derived from
    the odometry.
- `MicroXRCEAgent udp4 -p <agent_port>` (with `start_agent:=true`), which
  PX4's uxrce_dds_client connects to, so `/fmu/in/vehicle_visual_odometry`
  reaches EKF2.
- this node (`binary`, default the cargo release build) with
  `truth.source:=topic`, `use_sim_time:=true`, the truth topics above and
  the geodetic origin of the Gazebo world (PX4's `default` world:
  `<spherical_coordinates>` 47.397971057728974, 8.546163739800146,
  altitude 0). Another world: pass its `<spherical_coordinates>`.

The node is a plain cargo-built binary (not a colcon package), started with
ExecuteProcess; build it first with `cargo build --release`.
"""
import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration

REPO = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))

# PX4-gazebo-models worlds/default.sdf <spherical_coordinates> (ENU world frame).
DEFAULT_WORLD_ORIGIN = ("47.397971057728974", "8.546163739800146", "0.0")


def imu_gz_topic(world: str, model: str) -> str:
    """The IMU topic of a PX4 Gazebo model (PX4 gz_bridge subscribes to the same)."""
    return f"/world/{world}/model/{model}/link/base_link/sensor/imu_sensor/imu"


def _bridge_and_node(context, *args, **kwargs):
    model = LaunchConfiguration("model").perform(context)
    world = LaunchConfiguration("world").perform(context)
    bridge_imu = LaunchConfiguration("bridge_imu").perform(context).lower() in ("true", "1", "yes")
    odom_topic = f"/model/{model}/odometry"
    imu_ros_topic = f"/{model}/imu"

    # parameter_bridge syntax: TOPIC@ROS_TYPE[GZ_TYPE  ('[' = Gazebo -> ROS only).
    bridges = [
        f"{odom_topic}@nav_msgs/msg/Odometry[gz.msgs.Odometry",
        "/clock@rosgraph_msgs/msg/Clock[gz.msgs.Clock",
    ]
    remaps = []
    if bridge_imu:
        gz_imu = imu_gz_topic(world, model)
        bridges.append(f"{gz_imu}@sensor_msgs/msg/Imu[gz.msgs.IMU")
        remaps = ["--ros-args", "-r", f"{gz_imu}:={imu_ros_topic}"]
    bridge = ExecuteProcess(
        cmd=["ros2", "run", "ros_gz_bridge", "parameter_bridge", *bridges, *remaps],
        name="ros_gz_bridge",
        output="screen",
    )

    node_cmd = [LaunchConfiguration("binary").perform(context), "--ros-args"]
    params_file = LaunchConfiguration("params_file").perform(context)
    if params_file:
        node_cmd += ["--params-file", params_file]
    node_cmd += [
        "-p", "use_sim_time:=true",
        "-p", "truth.source:=topic",
        "-p", f"truth.odometry_topic:={odom_topic}",
        "-p", "truth.frame:=enu_flu",
        "-p", f"truth.origin_lat_deg:={LaunchConfiguration('origin_lat_deg').perform(context)}",
        "-p", f"truth.origin_lon_deg:={LaunchConfiguration('origin_lon_deg').perform(context)}",
        "-p", f"truth.origin_alt_m:={LaunchConfiguration('origin_alt_m').perform(context)}",
    ]
    if bridge_imu:
        node_cmd += ["-p", f"truth.imu_topic:={imu_ros_topic}"]
    node = ExecuteProcess(
        cmd=node_cmd,
        name="ins_gps_sim",
        output="screen",
        # SIGINT on Ctrl-C; the node exits cleanly on SIGINT and SIGTERM.
        sigterm_timeout="5",
    )
    return [bridge, node]


def generate_launch_description():
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(REPO, "target"))
    lat, lon, alt = DEFAULT_WORLD_ORIGIN
    args = [
        DeclareLaunchArgument("model", default_value="x500_0",
                              description="Gazebo model name (PX4 names instance N of gz_x500 'x500_N')"),
        DeclareLaunchArgument("world", default_value="default", description="Gazebo world name (PX4_GZ_WORLD)"),
        DeclareLaunchArgument("bridge_imu", default_value="false",
                              description="also bridge the model's IMU and use it as the truth specific force/rate"),
        DeclareLaunchArgument("start_agent", default_value="true", description="start MicroXRCEAgent"),
        DeclareLaunchArgument("agent_port", default_value="8888", description="MicroXRCEAgent UDP port (PX4 default 8888)"),
        DeclareLaunchArgument("binary", default_value=os.path.join(target, "release", "ins_gps_sim"),
                              description="the ins_gps_sim binary (cargo build --release)"),
        DeclareLaunchArgument("params_file", default_value="",
                              description="optional ROS 2 parameters file of the node (noise, GPS, jamming)"),
        DeclareLaunchArgument("origin_lat_deg", default_value=lat, description="latitude of the Gazebo world origin"),
        DeclareLaunchArgument("origin_lon_deg", default_value=lon, description="longitude of the Gazebo world origin"),
        DeclareLaunchArgument("origin_alt_m", default_value=alt, description="WGS-84 height of the Gazebo world origin"),
    ]
    agent = ExecuteProcess(
        cmd=["MicroXRCEAgent", "udp4", "-p", LaunchConfiguration("agent_port")],
        name="micro_xrce_agent",
        output="screen",
        condition=IfCondition(LaunchConfiguration("start_agent")),
    )
    return LaunchDescription([*args, agent, OpaqueFunction(function=_bridge_and_node)])
