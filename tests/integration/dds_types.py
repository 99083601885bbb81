"""An independent decoder for the node's own and PX4 messages: IDL types for
the `cyclonedds` PyPI package (Eclipse Cyclone DDS; the node uses RustDDS, so
this also checks RTPS interop), written by hand from the .msg files:

- msg/VehicleOdometry.msg  -> px4_msgs::msg::dds_::VehicleOdometry_
- msg/msg/InsStatus.msg    -> ins_gps_sim_msgs::msg::dds_::InsStatus_

ROS 2 maps a .msg `pkg/Name` to the DDS type `pkg::msg::dds_::Name_` and a
topic `/a/b` to the DDS topic `rt/a/b`; fields keep the .msg order (CDR is
positional), fixed arrays have no length prefix.

CYCLONEDDS_URI restricts Cyclone to loopback (multicast forced on `lo`, plus
a unicast peer at 127.0.0.1); it is set before the first participant exists.
"""
import os
import threading
import time
from collections import deque
from dataclasses import dataclass

CYCLONE_LOOPBACK = (
    "<CycloneDDS><Domain id='any'><General>"
    "<Interfaces><NetworkInterface name='lo' multicast='true'/></Interfaces>"
    "<AllowMulticast>true</AllowMulticast></General>"
    "<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>50</MaxAutoParticipantIndex>"
    "<Peers><Peer address='127.0.0.1'/></Peers></Discovery>"
    "</Domain></CycloneDDS>"
)
os.environ.setdefault("CYCLONEDDS_URI", CYCLONE_LOOPBACK)

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl.types import array, float32, float64, int8, int32, uint8, uint32, uint64  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402


@dataclass
class Time_(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header_(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time_
    frame_id: str


@dataclass
class VehicleOdometry_(IdlStruct, typename="px4_msgs::msg::dds_::VehicleOdometry_"):
    timestamp: uint64
    timestamp_sample: uint64
    pose_frame: uint8
    position: array[float32, 3]
    q: array[float32, 4]
    velocity_frame: uint8
    velocity: array[float32, 3]
    angular_velocity: array[float32, 3]
    position_variance: array[float32, 3]
    orientation_variance: array[float32, 3]
    velocity_variance: array[float32, 3]
    reset_counter: uint8
    quality: int8


POSE_FRAME_NED = 1
VELOCITY_FRAME_NED = 1


@dataclass
class InsStatus_(IdlStruct, typename="ins_gps_sim_msgs::msg::dds_::InsStatus_"):
    header: Header_
    mode: uint8
    initialised: bool
    dead_reckoning: bool
    horizontal_position_valid: bool
    jamming_state: uint8
    reset_counter: uint8
    time_since_gps_fused: float64
    gps_stamp: float64
    innovation: array[float64, 6]
    innovation_variance: array[float64, 6]
    test_ratio: array[float64, 6]
    fused: array[bool, 6]
    reject_reason: array[str, 6]
    fix_reject_reason: str
    nis_position: float64
    nis_velocity: float64
    position_std: array[float64, 3]
    velocity_std: array[float64, 3]
    attitude_std: array[float64, 3]
    gyro_bias: array[float64, 3]
    accel_bias: array[float64, 3]
    imu_samples: uint64
    imu_rejected: uint64
    gps_fused: uint64
    gps_rejected: uint64
    updates_skipped: uint64
    imu_gaps: uint64
    imu_bridged: uint64
    long_gaps: uint64
    heading_realigns: uint64
    last_imu_gap: float64
    heading_check_armed: bool


MODE_AIDED = 2
MODE_DEAD_RECKONING = 3
JAM_NONE = 0
JAM_DENIED = 1


@dataclass
class Got:
    t_mono: float
    msg: object


class DdsListener:
    """A Cyclone DDS reader of one topic, drained by a background thread."""

    def __init__(self, participant: DomainParticipant, topic: str, idl_type, best_effort: bool = True):
        self.topic_name = topic
        self.topic = Topic(participant, topic, idl_type)
        rel = Policy.Reliability.BestEffort if best_effort else Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100))
        self.reader = DataReader(participant, self.topic, qos=Qos(rel, Policy.History.KeepLast(200), Policy.Durability.Volatile))
        self.items = deque(maxlen=100_000)
        self.lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop.is_set():
            got = self.reader.take(N=200)
            now = time.monotonic()
            if got:
                with self.lock:
                    self.items.extend(Got(now, m) for m in got)
            else:
                time.sleep(0.005)

    def since(self, t_mono: float) -> list[Got]:
        with self.lock:
            return [g for g in self.items if g.t_mono >= t_mono]

    def latest(self):
        with self.lock:
            return self.items[-1].msg if self.items else None

    def wait_for(self, pred, timeout: float, since=None):
        start = time.monotonic() if since is None else since
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for g in self.since(start):
                if pred(g.msg):
                    return g
            time.sleep(0.01)
        return None

    def close(self):
        self._stop.set()
        self._thread.join(2)
