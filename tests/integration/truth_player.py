"""A played-back truth stream for the follow-mode tests (issue #5).

`Circle` is the closed form of the trajectory: a horizontal circle of radius
R flown counter-clockwise at horizontal speed V with a steady climb VZ, the
body yawing with the velocity (x forward along the horizontal velocity, no
pitch or roll), so the body rate w.r.t. the world is a constant OMEGA = V / R
about the up axis. Frames as ROS and Gazebo use them: world ENU (REP-103),
body FLU, the odometry twist in the body frame (REP-105).

`Player` publishes it, like ros_gz_bridge does for a Gazebo model:
nav_msgs/Odometry (and optionally a noiseless sensor_msgs/Imu as Gazebo's IMU
reports it: specific force in a flat, non-rotating world with gravity
9.8 m/s^2 down), stamped with its own clock, and optionally
rosgraph_msgs/Clock at a chosen speed-up. Fault hooks (gap, time reversal,
NaN) are applied between two regular samples.

The geodesy (WGS-84 ECEF <-> geodetic, normal gravity with the north term,
Earth rate) is written here from the formulas (Groves, *Principles of GNSS,
Inertial, and Multisensor Integrated Navigation Systems*, 2nd ed., eqs.
2.112, 2.113, 2.134, 2.140, 2.150), independently of the node's Rust code.
"""
from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu

from rosprobe import WGS84_A, WGS84_E2, normal_gravity, radii

OMEGA_IE = 7.292115e-5  # WGS-84 Earth rotation rate [rad/s]
G_SIM = 9.8  # Gazebo's default <gravity> magnitude [m/s^2] (truth.sim_gravity_mps2 default)


# ---------------------------------------------------------------- geodesy


def c_e_enu(lat: float, lon: float) -> np.ndarray:
    """Columns: east, north, up of the local frame at (lat, lon), in ECEF."""
    sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    return np.array([[-so, -sl * co, cl * co], [co, -sl * so, cl * so], [0.0, cl, sl]])


def c_e_ned(lat: float, lon: float) -> np.ndarray:
    """Columns: north, east, down at (lat, lon), in ECEF (Groves eq. 2.150)."""
    e = c_e_enu(lat, lon)
    return np.column_stack([e[:, 1], e[:, 0], -e[:, 2]])


def geodetic_to_ecef(lat: float, lon: float, h: float) -> np.ndarray:
    """Groves eq. 2.112."""
    re = WGS84_A / math.sqrt(1.0 - WGS84_E2 * math.sin(lat) ** 2)
    return np.array([
        (re + h) * math.cos(lat) * math.cos(lon),
        (re + h) * math.cos(lat) * math.sin(lon),
        ((1.0 - WGS84_E2) * re + h) * math.sin(lat),
    ])


def ecef_to_geodetic(r: np.ndarray) -> tuple[float, float, float]:
    """Fixed-point iteration of Groves eq. 2.113 (converges to 1e-12 rad in a
    few steps near the surface; 10 are done)."""
    x, y, z = r
    lon = math.atan2(y, x)
    p = math.hypot(x, y)
    lat = math.atan2(z, p * (1.0 - WGS84_E2))
    h = 0.0
    for _ in range(10):
        re = WGS84_A / math.sqrt(1.0 - WGS84_E2 * math.sin(lat) ** 2)
        h = p / math.cos(lat) - re
        lat = math.atan2(z, p * (1.0 - WGS84_E2 * re / (re + h)))
    return lat, lon, h


@dataclass(frozen=True)
class Origin:
    lat_deg: float
    lon_deg: float
    alt_m: float

    @property
    def lat(self) -> float:
        return math.radians(self.lat_deg)

    @property
    def lon(self) -> float:
        return math.radians(self.lon_deg)

    def r0_e(self) -> np.ndarray:
        return geodetic_to_ecef(self.lat, self.lon, self.alt_m)

    def geodetic(self, p_enu: np.ndarray) -> tuple[float, float, float]:
        """(lat, lon [rad], h [m]) of a point of the origin's ENU tangent frame."""
        return ecef_to_geodetic(self.r0_e() + c_e_enu(self.lat, self.lon) @ p_enu)

    def omega_ie_enu(self) -> np.ndarray:
        """Earth rate in the (Earth-fixed) ENU frame at the origin."""
        return OMEGA_IE * np.array([0.0, math.cos(self.lat), math.sin(self.lat)])

    def gravity_enu(self, p_enu: np.ndarray) -> np.ndarray:
        """WGS-84 normal gravity vector (points down) at a point, resolved in
        the origin's ENU axes: Somigliana + free-air (rosprobe.normal_gravity)
        down, plus the north term -8.08e-9 h sin(2 lat) m/s^2 (Groves eq.
        2.140), at the point's own geodetic position, rotated into ENU0."""
        lat, lon, h = self.geodetic(p_enu)
        g_ned = np.array([-8.08e-9 * h * math.sin(2.0 * lat), 0.0, normal_gravity(lat, h)])
        return c_e_enu(self.lat, self.lon).T @ (c_e_ned(lat, lon) @ g_ned)


# ---------------------------------------------------------------- the closed form


def rot_z(psi: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Circle:
    """At rest for T0 s (as a vehicle on the ground before take-off, so the
    INS levels on a resting IMU), then a smooth start over TR s (speed
    ramped with the quintic smoothstep S(u) = 6u^5 - 15u^4 + 10u^3, whose
    first and second derivatives vanish at both ends), then steady flight:
    a horizontal circle of radius R at speed V climbing at VZ, yaw along the
    velocity. With the progress g(t) = int_0^t r, r = S((t - T0) / TR):
    p(t) = (R cos th, R sin th, Z0 + VZ g), th = (V / R) g, yaw = th + pi/2,
    body rate (0, 0, th') about the up axis (constant V / R when steady)."""

    R: float = 5.0
    V: float = 2.0
    VZ: float = 0.5
    Z0: float = 0.0
    T0: float = 4.0
    TR: float = 2.0

    @property
    def omega(self) -> float:
        """Steady body rate V / R [rad/s]."""
        return self.V / self.R

    def steady_from(self) -> float:
        return self.T0 + self.TR

    def _ramp(self, t: float) -> tuple[float, float, float]:
        """(g, r, r') at t."""
        if t <= self.T0:
            return 0.0, 0.0, 0.0
        u = (t - self.T0) / self.TR
        if u >= 1.0:
            return self.TR * 0.5 + (t - self.T0 - self.TR), 1.0, 0.0
        g = self.TR * (u**6 - 3 * u**5 + 2.5 * u**4)
        r = 6 * u**5 - 15 * u**4 + 10 * u**3
        dr = (30 * u**4 - 60 * u**3 + 30 * u**2) / self.TR
        return g, r, dr

    def theta(self, t: float) -> float:
        return self.omega * self._ramp(t)[0]

    def position(self, t: float) -> np.ndarray:
        g, _, _ = self._ramp(t)
        th = self.omega * g
        return np.array([self.R * math.cos(th), self.R * math.sin(th), self.Z0 + self.VZ * g])

    def velocity(self, t: float) -> np.ndarray:
        g, r, _ = self._ramp(t)
        th, thd = self.omega * g, self.omega * r
        return np.array([-self.R * math.sin(th) * thd, self.R * math.cos(th) * thd, self.VZ * r])

    def acceleration(self, t: float) -> np.ndarray:
        g, r, dr = self._ramp(t)
        th, thd, thdd = self.omega * g, self.omega * r, self.omega * dr
        c, s = math.cos(th), math.sin(th)
        return np.array([-self.R * (c * thd**2 + s * thdd), self.R * (-s * thd**2 + c * thdd), self.VZ * dr])

    def yaw(self, t: float) -> float:
        return self.theta(t) + math.pi / 2.0

    def c_w_b(self, t: float) -> np.ndarray:
        """Body FLU -> world ENU."""
        return rot_z(self.yaw(t))

    def quaternion(self, t: float) -> tuple[float, float, float, float]:
        """(w, x, y, z), body FLU -> world ENU."""
        half = 0.5 * self.yaw(t)
        return math.cos(half), 0.0, 0.0, math.sin(half)

    def omega_wb_b(self, t: float) -> np.ndarray:
        return np.array([0.0, 0.0, self.omega * self._ramp(t)[1]])

    def velocity_body(self, t: float) -> np.ndarray:
        return self.c_w_b(t).T @ self.velocity(t)

    def gazebo_imu(self, t: float, g_sim: float = G_SIM) -> tuple[np.ndarray, np.ndarray]:
        """What Gazebo's IMU reports (flat, non-rotating world): specific
        force R_bw (a_w - g_w) with g_w = (0, 0, -g_sim), and omega_wb_b."""
        f = self.c_w_b(t).T @ (self.acceleration(t) - np.array([0.0, 0.0, -g_sim]))
        return f, self.omega_wb_b(t)

    def true_imu(self, t: float, origin: Origin) -> tuple[np.ndarray, np.ndarray]:
        """What an ideal IMU on the rotating WGS-84 Earth reads (Groves eqs.
        5.27 and 5.36 resolved in the Earth-fixed frame ENU0):
        f_ib_b = C_b_w (a_w + 2 omega_ie_w x v_w - g_w(r)),
        omega_ib_b = omega_wb_b + C_b_w omega_ie_w."""
        c_bw = self.c_w_b(t).T
        p, v, a = self.position(t), self.velocity(t), self.acceleration(t)
        w_ie = origin.omega_ie_enu()
        f = c_bw @ (a + 2.0 * np.cross(w_ie, v) - origin.gravity_enu(p))
        return f, self.omega_wb_b(t) + c_bw @ w_ie


# ---------------------------------------------------------------- the player


def to_time(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


@dataclass
class Published:
    stamp_ns: int
    kind: str  # "odom", "imu", "clock", "bad_odom"


class Player:
    """Publishes the circle on one ROS domain from a background thread.

    One step every `step_ns` of the player's clock: the IMU (if enabled) every
    step, the odometry every `odom_every` steps, /clock (if enabled) every
    step. The clock is wall time (`time.time_ns()` at start + elapsed) unless
    `clock_speed` is given, then sim time starting at `sim_start_ns` and
    advancing `clock_speed` times faster than the wall.

    Stamps are exact multiples of step_ns after the start stamp; t = 0 of the
    closed form is the start stamp (`t_of(stamp)`).
    """

    ODOM_QOS = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

    def __init__(self, domain_id: int, circle: Circle, *, odom_topic: str = "/model/x500_0/odometry",
                 imu_topic: str | None = None, step_ns: int = 20_000_000, odom_every: int = 1,
                 clock_speed: float | None = None, sim_start_ns: int = 100_000_000_000):
        self.circle = circle
        self.step_ns = step_ns
        self.odom_every = odom_every
        self.clock_speed = clock_speed
        self.sim_start_ns = sim_start_ns
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node("truth_player", context=self.context)
        self.odom_pub = self.node.create_publisher(Odometry, odom_topic, self.ODOM_QOS)
        self.imu_pub = self.node.create_publisher(Imu, imu_topic, self.ODOM_QOS) if imu_topic else None
        self.clock_pub = self.node.create_publisher(Clock, "/clock", 10) if clock_speed else None
        self.start_ns: int | None = None
        self.k = 0
        self.log: list[Published] = []
        self.lock = threading.Lock()
        self._paused = threading.Event()
        self._freeze = threading.Event()
        self._pending: list = []  # one-shot injections for the next step
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- time

    def t_of(self, stamp_ns: int) -> float:
        """Closed-form time [s] of a stamp."""
        return (stamp_ns - self.start_ns) * 1e-9

    def stamp_of_step(self, k: int) -> int:
        return self.start_ns + k * self.step_ns

    def now_stamp_ns(self) -> int:
        """Stamp of the newest step published."""
        with self.lock:
            return self.stamp_of_step(max(self.k - 1, 0))

    # -- messages

    def odometry(self, stamp_ns: int, *, position=None, orientation=None) -> Odometry:
        c, t = self.circle, self.t_of(stamp_ns)
        m = Odometry()
        m.header.stamp = to_time(stamp_ns)
        m.header.frame_id = "world"
        m.child_frame_id = "x500_0/base_link"
        p = c.position(t) if position is None else position
        q = c.quaternion(t) if orientation is None else orientation
        m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z = (float(x) for x in p)
        (m.pose.pose.orientation.w, m.pose.pose.orientation.x,
         m.pose.pose.orientation.y, m.pose.pose.orientation.z) = (float(x) for x in q)
        vb = c.velocity_body(t)
        m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.linear.z = (float(x) for x in vb)
        w = c.omega_wb_b(t)
        m.twist.twist.angular.x, m.twist.twist.angular.y, m.twist.twist.angular.z = (float(x) for x in w)
        return m

    def imu(self, stamp_ns: int) -> Imu:
        f, w = self.circle.gazebo_imu(self.t_of(stamp_ns))
        m = Imu()
        m.header.stamp = to_time(stamp_ns)
        m.header.frame_id = "x500_0/base_link/imu_sensor"
        m.orientation.w = 1.0
        m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = (float(x) for x in w)
        m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = (float(x) for x in f)
        return m

    def _record(self, stamp_ns: int, kind: str):
        with self.lock:
            self.log.append(Published(stamp_ns, kind))

    # -- fault hooks (take effect at the next step)

    def inject_after_next(self, make):
        """`make(prev_stamp_ns) -> Odometry` is published once, right after
        the next regular odometry sample (whose stamp it receives)."""
        with self.lock:
            self._pending.append(make)

    def pause(self):
        """A truth gap: stop publishing the streams; the clock (wall or sim)
        keeps running, so the stamps after `resume` jump over the gap."""
        self._paused.set()

    def resume(self):
        self._paused.clear()

    def freeze(self):
        """The simulation pauses (sim time only): nothing is published except
        /clock, which repeats the same time at 10 Hz, as Gazebo does paused."""
        self._freeze.set()

    def unfreeze(self):
        self._freeze.clear()

    # -- running

    def start(self):
        self.start_ns = self.sim_start_ns if self.clock_speed else time.time_ns()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def stop(self):
        self._stop.set()
        if self._thread:
            self._thread.join(5)
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)

    def _run(self):
        speed = self.clock_speed or 1.0
        wall_step = self.step_ns * 1e-9 / speed
        t_wall = time.monotonic()
        frozen_since = None
        while not self._stop.is_set():
            if self._freeze.is_set():
                # Sim time stands still; the schedule is shifted by the pause.
                if frozen_since is None:
                    frozen_since = time.monotonic()
                if self.clock_pub:
                    self.clock_pub.publish(Clock(clock=to_time(self.stamp_of_step(max(self.k - 1, 0)))))
                time.sleep(0.1)
                continue
            if frozen_since is not None:
                t_wall += time.monotonic() - frozen_since
                frozen_since = None
            delay = t_wall - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            t_wall += wall_step
            with self.lock:
                k = self.k
                self.k += 1
            stamp = self.stamp_of_step(k)
            if self.clock_pub:
                self.clock_pub.publish(Clock(clock=to_time(stamp)))
                self._record(stamp, "clock")
            if self._paused.is_set():
                continue
            if self.imu_pub:
                self.imu_pub.publish(self.imu(stamp))
                self._record(stamp, "imu")
            if k % self.odom_every == 0:
                self.odom_pub.publish(self.odometry(stamp))
                self._record(stamp, "odom")
                with self.lock:
                    pending, self._pending = self._pending, []
                for make in pending:
                    self.odom_pub.publish(make(stamp))
                    self._record(stamp, "bad_odom")
