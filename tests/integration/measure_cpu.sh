#!/usr/bin/env bash
# Measure the node's CPU use (user + system time from /proc/PID/stat) over a
# window, at a given IMU rate, with one rclpy subscriber per published topic
# (so every message is really sent): rclpy for the standard types, Cyclone DDS
# (tests/integration/dds_types.py) for the PX4 odometry and ins/status. Runs inside the loopback-only netns.
#
#   tests/integration/measure_cpu.sh [IMU_RATE_HZ] [SECONDS] [BINARY]
#
# Prints: rate, window, CPU seconds, percent of one core. With
# MEASURE_THREADS=1 it also prints the CPU of each thread name over the window
# (tokio workers vs RustDDS threads), and EXTRA_ARGS adds node arguments
# (e.g. EXTRA_ARGS="-p publish_batch_ms:=0").
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$here/../.." && pwd)
rate=${1:-250}
secs=${2:-20}
bin=${3:-${CARGO_TARGET_DIR:-$repo/target}/release/ins_gps_sim}
venv=${INS_GPS_SIM_VENV:-$repo/.venv-ros}
[[ -x "$bin" ]] || { echo "no binary $bin (cargo build --release)" >&2; exit 2; }
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-151}
exec "$here/netns.sh" bash -c '
set -euo pipefail
rate=$1 secs=$2 bin=$3 venv=$4 here=$5 threads_on=$6 EXTRA_ARGS=$7
"$bin" --ros-args -p imu_rate_hz:=$rate.0 $EXTRA_ARGS >/dev/null 2>/tmp/ins_gps_sim_cpu.err &
pid=$!
"$venv/bin/python" - "$secs" "$here" <<PY &
import sys, time, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, NavSatFix
from nav_msgs.msg import Odometry
from geometry_msgs.msg import TwistWithCovarianceStamped
from diagnostic_msgs.msg import DiagnosticArray
sys.path.insert(0, sys.argv[2])
import os
from dds_types import DdsListener, DomainParticipant, VehicleOdometry_, InsStatus_
dp = DomainParticipant(int(os.environ["ROS_DOMAIN_ID"]))
dds = [DdsListener(dp, "rt/fmu/in/vehicle_visual_odometry", VehicleOdometry_), DdsListener(dp, "rt/ins/status", InsStatus_)]
rclpy.init(); n = rclpy.create_node("cpu_probe")
qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)
count = {}
for t, ty in (("/imu/data", Imu), ("/gps/fix", NavSatFix), ("/gps/vel", TwistWithCovarianceStamped), ("/truth/odometry", Odometry), ("/ins/odometry", Odometry), ("/diagnostics", DiagnosticArray)):
    n.create_subscription(ty, t, lambda m, t=t: count.__setitem__(t, count.get(t, 0) + 1), qos)
end = time.time() + float(sys.argv[1]) + 8
while time.time() < end:
    rclpy.spin_once(n, timeout_sec=0.05)
count.update({d.topic_name: len(d.items) for d in dds})
print("received", count, file=sys.stderr)
PY
py=$!
sleep 6   # discovery and warm-up
ticks() { awk "{print \$14 + \$15}" /proc/$pid/stat; }
hz=$(getconf CLK_TCK)
threads() { for f in /proc/$pid/task/*/stat; do sed -E "s/^[0-9]+ \((.*)\) [A-Z] /\1|/" "$f" 2>/dev/null | awk -F"|" "{split(\$2, a, \" \"); print \$1 \"|\" (a[11] + a[12])}"; done; }
t0=$(ticks); s0=$(date +%s.%N)
[[ "$threads_on" == 1 ]] && threads >/tmp/ins_gps_sim_threads0
sleep "$secs"
t1=$(ticks); s1=$(date +%s.%N)
[[ "$threads_on" == 1 ]] && threads >/tmp/ins_gps_sim_threads1
kill -TERM $pid; wait $pid || true
wait $py || true
if [[ "$threads_on" == 1 ]]; then
    awk -F"|" -v hz=$hz -v w=$secs "NR==FNR { a[\$1] += \$2; next } { b[\$1] += \$2 } END { for (k in b) printf \"thread %-18s %6.2f %%\n\", k, 100*(b[k]-a[k])/hz/w }" /tmp/ins_gps_sim_threads0 /tmp/ins_gps_sim_threads1 | sort -k3 -nr
fi
awk -v a=$t0 -v b=$t1 -v hz=$hz -v s0=$s0 -v s1=$s1 -v r=$rate "BEGIN { cpu=(b-a)/hz; w=s1-s0; printf \"imu_rate_hz=%d window_s=%.1f cpu_s=%.2f cpu_percent_of_one_core=%.2f\n\", r, w, cpu, 100*cpu/w }"
' bash "$rate" "$secs" "$bin" "$venv" "$here" "${MEASURE_THREADS:-0}" "${EXTRA_ARGS:-}"
