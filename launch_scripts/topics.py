#!/usr/bin/env python3
"""Look at the topics of a running ins_gps_sim node with rclpy, for machines
without the `ros2` command line (e.g. rclpy from PyPI wheels).

    topics.py list [--duration S]              topics of the node, types, measured rates
    topics.py echo TOPIC [--count N]           the last N messages of TOPIC (default 1)
    topics.py plot TOPIC FIELD [--duration S] [--png FILE]
                                               one numeric field over S seconds: a text
                                               sparkline with min/mean/max/std, and a PNG
                                               (matplotlib) rewritten every second

TOPIC is absolute (/imu/data) or relative to the node's namespace (imu/data).
FIELD is a dotted path with optional indices: linear_acceleration.z,
pose.pose.position.x, position[2], position_std[0]. Messages whose type rclpy
cannot import (px4_msgs/VehicleOdometry, ins_gps_sim_msgs/InsStatus: no wheels
exist) are read through Cyclone DDS with the IDL types of
tests/integration/dds_types.py. Options: --node (default /ins_gps_sim),
--timeout seconds to wait for the node and the first message (default 10).
ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE apply as usual; run it with
the venv's python (.venv-ros/bin/python).
"""
from __future__ import annotations

import argparse
import dataclasses
import importlib
import math
import os
import re
import sys
import threading
import time
from collections import deque
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

REPO = Path(__file__).resolve().parents[1]
# Types rclpy has no Python package for, decoded by the project's own IDL types.
DDS_FALLBACK = {
    "px4_msgs/msg/VehicleOdometry": "VehicleOdometry_",
    "ins_gps_sim_msgs/msg/InsStatus": "InsStatus_",
}
# The node's topics that are not its own data.
INFRA = {"/parameter_events", "/rosout"}
# A reliable reader matches the node's reliable writers; best effort would
# match them too, but could lose samples and bias the measured rate.
QOS = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.VOLATILE)
SPARKS = "▁▂▃▄▅▆▇█"


class Fail(Exception):
    """An error for the user: printed as one line, exit status 1."""


# ---------------------------------------------------------------- message access


def ros_type(type_name: str):
    """sensor_msgs/msg/Imu -> the rclpy class, or None when it cannot be imported."""
    try:
        pkg, kind, name = type_name.split("/")
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ValueError, ImportError, AttributeError):
        return None


def dds_type(type_name: str):
    cls = DDS_FALLBACK.get(type_name)
    if cls is None:
        return None
    sys.path.insert(0, str(REPO / "tests" / "integration"))
    import dds_types  # noqa: E402  (sets CYCLONEDDS_URI to loopback before the first participant)

    return getattr(dds_types, cls)


def fields_of(msg):
    """(name, value) pairs of an rclpy message or an IDL dataclass, in order."""
    if dataclasses.is_dataclass(msg):
        return [(f.name, getattr(msg, f.name)) for f in dataclasses.fields(msg)]
    if hasattr(msg, "get_fields_and_field_types"):
        return [(n, getattr(msg, n)) for n in msg.get_fields_and_field_types()]
    return None


def is_message(v) -> bool:
    return fields_of(v) is not None and not isinstance(v, (str, bytes))


def scalar(v) -> str:
    if isinstance(v, bytes):  # a ROS `byte` field (rclpy gives bytes of length 1)
        return str(v[0]) if len(v) == 1 else "[" + ", ".join(str(b) for b in v) + "]"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, str):
        plain = v and v.strip() == v and ":" not in v and v.lower() not in ("true", "false", "null", "~")
        try:
            float(v)
            plain = False  # a string that reads as a number
        except ValueError:
            pass
        return v if plain else repr(v)
    return str(v)


def to_yaml(msg, indent: int = 0) -> list[str]:
    """The message as YAML-like lines, like `ros2 topic echo`."""
    pad = "  " * indent
    out = []
    for name, v in fields_of(msg):
        if is_message(v):
            out.append(f"{pad}{name}:")
            out += to_yaml(v, indent + 1)
            continue
        seq = None
        if isinstance(v, bytes) and len(v) == 1:
            seq = None
        elif isinstance(v, (list, tuple)):
            seq = list(v)
        elif hasattr(v, "tolist") and not isinstance(v, (str, bytes)):  # numpy / array.array
            seq = v.tolist()
        if seq is None:
            out.append(f"{pad}{name}: {scalar(v)}")
        elif seq and is_message(seq[0]):
            out.append(f"{pad}{name}:")
            for item in seq:
                sub = to_yaml(item, 0) or ["{}"]
                out.append(f"{pad}- {sub[0]}")
                out += [f"{pad}  {line}" for line in sub[1:]]
        else:
            out.append(f"{pad}{name}: [{', '.join(scalar(x) for x in seq)}]")
    return out


_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def parse_field(path: str):
    steps = []
    for part in path.split("."):
        m = _PART.match(part)
        if not m:
            raise Fail(f"field {path!r}: {part!r} is not NAME or NAME[INDEX]")
        steps.append(m.group(1))
        steps += [int(i) for i in re.findall(r"\[(\d+)\]", m.group(2))]
    return steps


def get_field(msg, steps, path: str) -> float:
    v = msg
    for s in steps:
        try:
            v = v[s] if isinstance(s, int) else getattr(v, s)
        except (AttributeError, IndexError, TypeError):
            names = [n for n, _ in fields_of(v) or []]
            what = f"index {s} out of range" if isinstance(s, int) else f"no field {s!r} (has: {', '.join(names)})"
            raise Fail(f"field {path!r}: {what}") from None
    if isinstance(v, bool):
        return float(v)
    if isinstance(v, bytes) and len(v) == 1:
        return float(v[0])
    try:
        return float(v)
    except (TypeError, ValueError):
        raise Fail(f"field {path!r} is not a number (it is {type(v).__name__})") from None


def stamp_s(msg):
    h = getattr(msg, "header", None)
    st = getattr(h, "stamp", None)
    if st is not None and (st.sec or st.nanosec):
        return st.sec + st.nanosec * 1e-9
    ts = getattr(msg, "timestamp_sample", None) or getattr(msg, "timestamp", None)
    if isinstance(ts, int) and ts > 0:
        return ts * 1e-6  # PX4 microseconds
    return None


# ---------------------------------------------------------------- readers


class Sink:
    """Arrival times (monotonic) and the last messages of one topic."""

    def __init__(self, keep: int = 100_000):
        self.t = deque(maxlen=keep)
        self.msgs = deque(maxlen=keep)
        self.lock = threading.Lock()

    def add(self, msg):
        with self.lock:
            self.t.append(time.monotonic())
            self.msgs.append(msg)

    def snapshot(self):
        with self.lock:
            return list(self.t), list(self.msgs)


class Inspector:
    def __init__(self, node_name: str, timeout: float):
        self.timeout = timeout
        full = "/" + node_name.strip("/")
        self.ns, self.name = full.rsplit("/", 1)
        self.ns = self.ns or "/"
        self.full = full
        rclpy.init()
        self.node = Node("ins_gps_sim_topics")
        self._dds = None
        self._dds_readers = []
        self._stop = threading.Event()
        self._spin = threading.Thread(target=self._spin_loop, daemon=True)
        self._spin.start()

    def _spin_loop(self):
        while not self._stop.is_set() and rclpy.ok():
            try:
                rclpy.spin_once(self.node, timeout_sec=0.05)
            except Exception:
                if self._stop.is_set():
                    return
                raise

    def close(self):
        self._stop.set()
        self._spin.join(5)
        for r in self._dds_readers:
            r.close()
        self.node.destroy_node()
        rclpy.shutdown()

    def resolve(self, topic: str) -> str:
        if topic.startswith("/"):
            return topic
        return (self.ns.rstrip("/") + "/" + topic) if self.ns != "/" else "/" + topic

    def node_topics(self) -> dict[str, str]:
        """Topic -> type of every topic the node publishes (waits for discovery)."""
        deadline = time.monotonic() + self.timeout
        found, last = {}, None
        while time.monotonic() < deadline:
            try:
                got = self.node.get_publisher_names_and_types_by_node(self.name, self.ns)
            except Exception:  # node not (yet) in the graph
                got = []
            found = {t: types[0] for t, types in got}
            # Discovery fills in over a few hundred ms: wait until it is stable.
            if found and found == last:
                return found
            last = found
            time.sleep(0.5)
        if not found:
            raise Fail(f"node {self.full} not found within {self.timeout} s "
                       "(is it running, with the same ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE?)")
        return found

    def type_of(self, topic: str) -> str:
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            for t, types in self.node.get_topic_names_and_types():
                if t == topic and types:
                    return types[0]
            time.sleep(0.2)
        raise Fail(f"topic {topic} not found within {self.timeout} s")

    def subscribe(self, topic: str, type_name: str) -> Sink:
        sink = Sink()
        cls = ros_type(type_name)
        if cls is not None:
            self.node.create_subscription(cls, topic, sink.add, QOS)
            return sink
        idl = dds_type(type_name)
        if idl is None:
            raise Fail(f"topic {topic}: type {type_name} is neither importable in rclpy nor one of "
                       f"the project's DDS types ({', '.join(DDS_FALLBACK)})")
        from dds_types import DdsListener, DomainParticipant  # noqa: E402

        if self._dds is None:
            self._dds = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
        # ROS 2 maps topic /a/b to the DDS topic rt/a/b. The node writes these
        # reliably; a reliable reader loses nothing on loopback.
        listener = DdsListener(self._dds, "rt" + topic, idl, best_effort=False)
        self._dds_readers.append(listener)

        def pump():
            seen = 0
            while not self._stop.is_set():
                with listener.lock:
                    items = list(listener.items)[seen:]
                seen += len(items)
                with sink.lock:
                    for g in items:
                        sink.t.append(g.t_mono)
                        sink.msgs.append(g.msg)
                time.sleep(0.01)

        threading.Thread(target=pump, daemon=True).start()
        return sink

    def wait_first(self, topic: str, sink: Sink):
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            if sink.t:
                return
            time.sleep(0.01)
        raise Fail(f"no message on {topic} within {self.timeout} s")


# A new reader can get a burst at the match (a reliable writer's history in
# flight, discovery delays): the rate is measured from arrivals after this
# settling time, when at least two remain.
SETTLE_S = 0.5


def rate_hz(times: list[float]) -> float | None:
    if len(times) >= 2:
        settled = [t for t in times if t >= times[0] + SETTLE_S]
        if len(settled) >= 2:
            times = settled
    if len(times) < 2 or times[-1] <= times[0]:
        return None
    return (len(times) - 1) / (times[-1] - times[0])


# ---------------------------------------------------------------- commands


def cmd_list(ins: Inspector, duration: float, show_all: bool) -> int:
    topics = ins.node_topics()
    names = sorted(t for t in topics if show_all or t not in INFRA)
    sinks = {}
    for t in names:
        try:
            sinks[t] = ins.subscribe(t, topics[t])
        except Fail as e:
            print(f"warning: {e}", file=sys.stderr)
    t0 = time.monotonic()
    time.sleep(duration)
    width = max(len(t) for t in names)
    twidth = max(len(topics[t]) for t in names)
    print(f"# node {ins.full}: {len(names)} topics, rates measured over {duration:g} s")
    for t in names:
        if t not in sinks:
            rate = "type not readable"
        else:
            times = [x for x in sinks[t].snapshot()[0] if x >= t0]
            r = rate_hz(times)
            rate = f"{r:8.2f} Hz" if r is not None else f"{len(times):3d} msg in {duration:g} s"
        print(f"{t:<{width}}  {topics[t]:<{twidth}}  {rate}")
    return 0


def cmd_echo(ins: Inspector, topic: str, count: int) -> int:
    topic = ins.resolve(topic)
    type_name = ins.type_of(topic)
    sink = ins.subscribe(topic, type_name)
    ins.wait_first(topic, sink)
    deadline = time.monotonic() + ins.timeout
    while len(sink.t) < count and time.monotonic() < deadline:
        time.sleep(0.01)
    _, msgs = sink.snapshot()
    if len(msgs) < count:
        raise Fail(f"only {len(msgs)} of {count} messages on {topic} within {ins.timeout} s")
    print(f"# {topic} [{type_name}]")
    for m in msgs[-count:]:
        print("\n".join(to_yaml(m)))
        print("---")
    return 0


def sparkline(values: list[float], width: int) -> str:
    if not values:
        return ""
    n = len(values)
    bins = min(width, n)
    means = []
    for b in range(bins):
        chunk = values[b * n // bins:(b + 1) * n // bins]
        means.append(sum(chunk) / len(chunk))
    lo, hi = min(means), max(means)
    if hi == lo:
        return SPARKS[len(SPARKS) // 2] * bins
    return "".join(SPARKS[min(len(SPARKS) - 1, int((m - lo) / (hi - lo) * len(SPARKS)))] for m in means)


def write_png(path: Path, xs, ys, topic: str, field: str, xlabel: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3.5), dpi=100)
    ax.plot(xs, ys, lw=0.8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(field)
    ax.set_title(f"{topic}: {field} ({len(ys)} samples)")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    tmp = path.with_name(path.name + ".tmp.png")
    fig.savefig(tmp)
    plt.close(fig)
    os.replace(tmp, path)  # a viewer never sees a half-written file


def cmd_plot(ins: Inspector, topic: str, field: str, duration: float, png: Path | None, width: int) -> int:
    steps = parse_field(field)
    topic = ins.resolve(topic)
    type_name = ins.type_of(topic)
    if png is not None:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            raise Fail("--png needs matplotlib in this Python (pip install matplotlib)") from None
        if not png.parent.is_dir():
            raise Fail(f"--png {png}: folder {png.parent} does not exist")
    sink = ins.subscribe(topic, type_name)
    ins.wait_first(topic, sink)
    get_field(sink.snapshot()[1][-1], steps, field)  # a bad field fails now, not after S seconds
    t0 = time.monotonic()
    live = sys.stderr.isatty()
    next_draw = t0 + 1.0

    def series():
        times, msgs = sink.snapshot()
        pairs = [(t, m) for t, m in zip(times, msgs) if t0 <= t <= t0 + duration]
        ys = [get_field(m, steps, field) for _, m in pairs]
        st = [stamp_s(m) for _, m in pairs]
        if st and all(s is not None for s in st):
            return [s - st[0] for s in st], ys, "stamp - first stamp [s]"
        return [t - t0 for t, _ in pairs], ys, "arrival time [s]"

    while True:
        now = time.monotonic()
        done = now >= t0 + duration
        if done or now >= next_draw:
            xs, ys, xlabel = series()
            if png is not None and ys:
                write_png(png, xs, ys, topic, field, xlabel)
            if live and not done:
                print(f"\r{sparkline(ys, width)} {ys[-1] if ys else float('nan'):.6g}", end="", file=sys.stderr)
            next_draw = now + 1.0
        if done:
            break
        time.sleep(0.05)
    if live:
        print(file=sys.stderr)
    xs, ys, _ = series()
    if not ys:
        raise Fail(f"no message on {topic} in {duration:g} s")
    finite = [y for y in ys if math.isfinite(y)]
    print(f"# {topic} [{type_name}] {field}: {len(ys)} samples in {duration:g} s"
          + (f", {len(ys) - len(finite)} not finite" if len(finite) < len(ys) else ""))
    print(sparkline(finite, width))
    if finite:
        mean = sum(finite) / len(finite)
        std = math.sqrt(sum((y - mean) ** 2 for y in finite) / (len(finite) - 1)) if len(finite) > 1 else 0.0
        print(f"min {min(finite):.6g}  mean {mean:.6g}  max {max(finite):.6g}  std {std:.6g}  last {ys[-1]:.6g}")
    if png is not None:
        print(f"plot: {png}")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--node", default="/ins_gps_sim")
    ap.add_argument("--timeout", type=float, default=10.0)
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("list", help="topics of the node with types and measured rates")
    p.add_argument("--duration", type=float, default=3.0, help="seconds to measure the rates (default 3)")
    p.add_argument("--all", action="store_true", help="also /parameter_events and /rosout")
    p = sub.add_parser("echo", help="print the last message(s) of a topic")
    p.add_argument("topic")
    p.add_argument("--count", type=int, default=1)
    p = sub.add_parser("plot", help="one numeric field over time: sparkline, statistics, PNG")
    p.add_argument("topic")
    p.add_argument("field")
    p.add_argument("--duration", type=float, default=10.0, help="seconds to record (default 10)")
    p.add_argument("--png", type=Path, help="write (and rewrite every second) a PNG plot")
    p.add_argument("--width", type=int, default=72, help="sparkline width in characters")
    a = ap.parse_args(argv)
    if a.timeout <= 0 or not math.isfinite(a.timeout):
        ap.error(f"--timeout {a.timeout}: must be a positive number of seconds")
    if a.command in ("list", "plot") and (not a.duration > 0 or not math.isfinite(a.duration)):
        ap.error(f"--duration {a.duration}: must be a positive number of seconds")
    if a.command == "echo" and a.count < 1:
        ap.error(f"--count {a.count}: must be at least 1")
    if a.command == "plot":
        if a.width < 1:
            ap.error(f"--width {a.width}: must be at least 1")
        try:
            parse_field(a.field)
        except Fail as e:
            ap.error(str(e))

    ins = Inspector(a.node, a.timeout)
    try:
        if a.command == "list":
            return cmd_list(ins, a.duration, a.all)
        if a.command == "echo":
            return cmd_echo(ins, a.topic, a.count)
        return cmd_plot(ins, a.topic, a.field, a.duration, a.png, a.width)
    except Fail as e:
        print(f"topics.py: {e}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # e.g. `topics.py echo ... | head`
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        ins.close()


if __name__ == "__main__":
    sys.exit(main())
