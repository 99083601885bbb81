"""PX4 flies on the node's INS: PX4 SIH with its own GPS off, the node with
`truth.source:=px4` (it follows SIH's ground truth over DDS) feeding
/fmu/in/vehicle_visual_odometry, all in this loopback-only namespace.

    .venv-ros/bin/python px4fly.py [--leg-m 50] [--hover-s 10] [--jam-s 25]
        (through tests/integration/netns.sh; prints the figures as JSON)

The flight: arm, take off to MIS_TAKEOFF_ALT (10 m), hover, fly a leg north
(VEHICLE_CMD_DO_REPOSITION as a vehicle_command over DDS), jam the GPS
(`SIM_GPS_JAM true` through the node's parameter service), watch PX4
(position error vs SIH's ground truth, eph, xy_valid, nav_state, failsafe
flags), unjam, land. test_px4_fly.py asserts on the figures.

PX4 is read with px4-listener (uORB inside PX4), about 3 samples a second
of each topic watched.
"""

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field

from px4sitl import Px4Sitl
from rosprobe import NodeProcess, RosProbe
from test_px4 import README_EKF2

from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float32, float64, uint8, uint16, uint32, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic


@dataclass
class VehicleCommand_(IdlStruct, typename="px4_msgs::msg::dds_::VehicleCommand_"):
    """px4_msgs/VehicleCommand of PX4 v1.15 (msg/VehicleCommand.msg), field for field."""
    timestamp: uint64
    param1: float32
    param2: float32
    param3: float32
    param4: float32
    param5: float64
    param6: float64
    param7: float32
    command: uint32
    target_system: uint8
    target_component: uint8
    source_system: uint8
    source_component: uint16
    confirmation: uint8
    from_external: bool


# PX4 SIH home (SIH_LOC_LAT0/LON0/H0 defaults of the kit).
HOME = (45.467116, -73.757837, 32.34)

# PX4 navigating on the node's odometry alone: the README's EKF2 recipe
# (test_px4.README_EKF2: GPS off in SIH and EKF2, EV position/velocity/yaw/
# height, EV height reference, floors, EKF2_EV_QMIN 1), plus what flying with
# no RC and no ground station needs.
PX4_PARAMS = {
    **README_EKF2,
    "MIS_TAKEOFF_ALT": 10.0,
    "NAV_DLL_ACT": 0,         # no GCS in the loop: no data-link-loss failsafe
    "COM_RC_IN_MODE": 4,      # no RC in the loop: stick input off (no RC-loss failsafe)
}

NODE_ARGS = ["--ros-args", "-p", "truth.source:=px4", "-p", "truth.timeout_s:=1.0", "-p", "seed:=11"]

NAV_STATES = {0: "MANUAL", 1: "ALTCTL", 2: "POSCTL", 3: "AUTO_MISSION", 4: "AUTO_LOITER", 5: "AUTO_RTL",
              12: "DESCEND", 13: "TERMINATION", 14: "OFFBOARD", 15: "STAB", 17: "AUTO_TAKEOFF", 18: "AUTO_LAND"}


def north_of(lat, lon, dn, de=0.0):
    r = 6378137.0
    return lat + math.degrees(dn / r), lon + math.degrees(de / (r * math.cos(math.radians(lat))))


@dataclass
class Sample:
    t: float                 # s since the flight script started
    truth: tuple             # x, y, z (NED) of SIH's ground truth
    est: tuple               # EKF2's x, y, z
    eph: float
    xy_valid: bool
    nav_state: int
    failsafe: bool
    local_position_invalid: bool
    arming_state: int

    @property
    def err_h(self) -> float:
        return math.hypot(self.est[0] - self.truth[0], self.est[1] - self.truth[1])


@dataclass
class Flight:
    px4: Px4Sitl
    t0: float = field(default_factory=time.monotonic)
    log: list = field(default_factory=list)
    events: dict = field(default_factory=dict)

    def now(self) -> float:
        return time.monotonic() - self.t0

    def sample(self) -> Sample | None:
        gt = self.px4.listen1("vehicle_local_position_groundtruth")
        lp = self.px4.listen1("vehicle_local_position")
        st = self.px4.listen1("vehicle_status")
        ff = self.px4.listen1("failsafe_flags")
        if not (gt and lp and st and ff):
            return None
        s = Sample(self.now(), (gt["x"], gt["y"], gt["z"]), (lp["x"], lp["y"], lp["z"]), lp["eph"], bool(lp["xy_valid"]),
                   int(st["nav_state"]), bool(st["failsafe"]), bool(ff.get("local_position_invalid", False)),
                   int(st["arming_state"]))
        self.log.append(s)
        return s

    def event(self, name: str, **kw):
        self.events[name] = dict(t=round(self.now(), 2), **kw)
        print(f"[{self.now():6.1f} s] {name} {kw}", file=sys.stderr, flush=True)

    def wait(self, pred, timeout: float, what: str) -> Sample:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            s = self.sample()
            if s and pred(s):
                return s
            time.sleep(0.1)
        last = self.log[-1] if self.log else None
        raise AssertionError(f"{what}: not within {timeout} s (last sample {last})")

    def watch(self, seconds: float) -> list[Sample]:
        out, end = [], time.monotonic() + seconds
        while time.monotonic() < end:
            s = self.sample()
            if s:
                out.append(s)
        assert out, f"no sample of PX4's topics for {seconds} s (PX4 alive: {self.px4.alive()}):\n{self.px4.logs()}"
        return out


def send_reposition(domain_id: int, lat: float, lon: float, alt_amsl: float, speed: float = 5.0):
    """VEHICLE_CMD_DO_REPOSITION (192) to PX4 on /fmu/in/vehicle_command (Cyclone DDS,
    the px4_msgs v1.15 VehicleCommand layout), sent a few times (best effort)."""
    dp = DomainParticipant(domain_id)
    w = DataWriter(dp, Topic(dp, "rt/fmu/in/vehicle_command", VehicleCommand_))
    # param2 bit 0: switch to guided (AUTO_LOITER) mode; param4 NaN: keep the yaw.
    cmd = VehicleCommand_(timestamp=0, param1=speed, param2=1.0, param3=0.0, param4=float("nan"), param5=lat, param6=lon,
                          param7=alt_amsl, command=192, target_system=1, target_component=1, source_system=1,
                          source_component=1, confirmation=0, from_external=True)
    time.sleep(1.5)   # discovery
    for _ in range(5):
        w.write(cmd)
        time.sleep(0.2)


def fly(domain_id: int, leg_m: float = 50.0, hover_s: float = 10.0, jam_s: float = 25.0, unjam_s: float = 15.0,
        land: bool = True) -> dict:
    res: dict = {"px4_params": PX4_PARAMS, "node_args": NODE_ARGS}
    with Px4Sitl(PX4_PARAMS, domain_id=domain_id) as px4:
        node = NodeProcess(NODE_ARGS, domain_id)
        probe = None
        try:
            node.wait_ready(timeout=90)
            f = Flight(px4)
            f.event("node_ready")
            px4.commander("set_ekf_origin", *(str(v) for v in HOME))
            # EKF2 fuses EV; commander's preflight checks pass.
            f.wait(lambda s: s.xy_valid, 90, "EKF2 local position valid on EV")
            f.event("xy_valid")
            end = time.monotonic() + 90
            while "pre_flight_checks_pass: True" not in px4.cmd("listener", "vehicle_status", "-n", "1"):
                assert time.monotonic() < end, "preflight checks did not pass:\n" + px4.commander("check")
                time.sleep(0.5)
            f.event("armable")
            px4.commander("arm")
            px4.commander("takeoff")
            f.event("takeoff_cmd")
            s = f.wait(lambda s: s.nav_state == 4 and -s.truth[2] > 8.0, 60, "take off to AUTO_LOITER near 10 m")
            f.event("hovering", truth_alt=round(-s.truth[2], 2))
            time.sleep(3.0)   # settle
            hov = f.watch(hover_s)
            errs = [s.err_h for s in hov]
            x0 = (sum(s.truth[0] for s in hov) / len(hov), sum(s.truth[1] for s in hov) / len(hov))
            wander = [math.hypot(s.truth[0] - x0[0], s.truth[1] - x0[1]) for s in hov]
            res["hover"] = dict(samples=len(hov), max_err_h_m=max(errs), mean_err_h_m=sum(errs) / len(errs),
                                max_eph_m=max(s.eph for s in hov), max_wander_m=max(wander),
                                alt_truth_m=-sum(s.truth[2] for s in hov) / len(hov),
                                max_err_v_m=max(abs(s.est[2] - s.truth[2]) for s in hov))
            f.event("hover_done", **{k: round(v, 3) if isinstance(v, float) else v for k, v in res["hover"].items()})
            if leg_m > 0:
                start = f.log[-1].truth
                lat, lon = north_of(HOME[0], HOME[1], start[0] + leg_m, start[1])
                send_reposition(domain_id, lat, lon, HOME[2] + 10.0)
                f.event("leg_cmd", north_m=leg_m)
                try:
                    f.wait(lambda s: s.truth[0] - start[0] > leg_m - 2.0, 60, f"fly {leg_m} m north")
                    time.sleep(3.0)
                    leg = f.watch(3.0)
                    res["leg"] = dict(flown_m=leg[-1].truth[0] - start[0],
                                      max_err_h_m=max(x.err_h for x in f.log if x.t >= f.events["leg_cmd"]["t"]),
                                      nav_state=NAV_STATES.get(leg[-1].nav_state, leg[-1].nav_state))
                except AssertionError as e:
                    res["leg"] = dict(error=str(e)[:300])
                f.event("leg_done", **res["leg"])
            # Jam the GPS through the node's parameter service.
            probe = RosProbe(domain_id)
            probe.warm_up()
            ok, reason = probe.set("SIM_GPS_JAM", True)
            assert ok, reason
            t_jam = f.now()
            f.event("jam")
            jam = []
            end = time.monotonic() + jam_s
            flagged = failsafe = None
            while time.monotonic() < end:
                s = f.sample()
                if not s:
                    continue
                jam.append(s)
                if flagged is None and (not s.xy_valid or s.local_position_invalid):
                    flagged = s
                    f.event("px4_flags_loss", after_s=round(s.t - t_jam, 2), err_h_m=round(s.err_h, 2), eph=round(s.eph, 2),
                            nav_state=NAV_STATES.get(s.nav_state, s.nav_state))
                if failsafe is None and s.failsafe:
                    failsafe = s
                    f.event("failsafe", after_s=round(s.t - t_jam, 2), nav_state=NAV_STATES.get(s.nav_state, s.nav_state),
                            err_h_m=round(s.err_h, 2), alt_truth_m=round(-s.truth[2], 2))
                if flagged and failsafe and (s.t - failsafe.t > 5.0 or not land):
                    break
            valid = [s for s in jam if flagged is None or s.t < flagged.t]
            res["jam"] = dict(
                flagged_after_s=None if flagged is None else flagged.t - t_jam,
                err_h_at_flag_m=None if flagged is None else flagged.err_h,
                eph_at_flag_m=None if flagged is None else flagged.eph,
                failsafe_after_s=None if failsafe is None else failsafe.t - t_jam,
                failsafe_nav_state=None if failsafe is None else NAV_STATES.get(failsafe.nav_state, failsafe.nav_state),
                max_ratio_err_eph_while_valid=max((s.err_h / max(s.eph, 1e-3) for s in valid), default=None),
                max_err_h_m=max(s.err_h for s in jam),
                nav_states=sorted({NAV_STATES.get(s.nav_state, s.nav_state) for s in jam}, key=str),
                alt_truth_end_m=-jam[-1].truth[2])
            ok, reason = probe.set("SIM_GPS_JAM", False)
            assert ok, reason
            t_un = f.now()
            f.event("unjam")
            un = f.watch(unjam_s)
            back = next((s for s in un if s.xy_valid), None)
            res["unjam"] = dict(xy_valid_after_s=None if back is None else back.t - t_un,
                                err_h_end_m=un[-1].err_h, nav_state_end=NAV_STATES.get(un[-1].nav_state, un[-1].nav_state),
                                failsafe_end=un[-1].failsafe, alt_truth_end_m=-un[-1].truth[2])
            f.event("unjam_done", **res["unjam"])
            if land and un[-1].arming_state == 2:
                px4.commander("land")
                s = f.wait(lambda s: s.arming_state == 1, 60, "land and disarm")
                f.event("landed", err_h_m=round(s.err_h, 2))
            res["events"] = f.events
        finally:
            if probe:
                probe.close()
            rc = node.stop()
            res["node_rc"] = rc
            res["node_log_tail"] = node.log()[-3000:]
    return res


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--leg-m", type=float, default=50.0)
    ap.add_argument("--hover-s", type=float, default=10.0)
    ap.add_argument("--jam-s", type=float, default=25.0)
    ap.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "42")))
    a = ap.parse_args()
    import rclpy
    rclpy.init()
    try:
        r = fly(a.domain, a.leg_m, a.hover_s, a.jam_s)
    finally:
        rclpy.shutdown()
    print(json.dumps(r, indent=1, default=str))


if __name__ == "__main__":
    main()
