"""Multi-vehicle: the PX4 odometry topic follows the node namespace (or a
remap), so each namespaced node feeds its own PX4 instance (PX4 SITL
instance N reads /px4_N/fmu/in/vehicle_visual_odometry)."""
import time

from dds_types import DdsListener, DomainParticipant, VehicleOdometry_
from rosprobe import NodeProcess


def test_two_namespaced_nodes_feed_two_px4_topics(spare_domains):
    domain = next(spare_domains)
    # Node 1 in the namespace of PX4 instance 1; node 2 in its own namespace,
    # remapped to PX4 instance 2's topic.
    n1 = NodeProcess(["--ros-args", "-r", "__ns:=/px4_1", "-p", "scenario:=stationary"], domain)
    n2 = NodeProcess(["--ros-args", "-r", "__ns:=/uav2", "-p", "scenario:=stationary", "-r",
                      "fmu/in/vehicle_visual_odometry:=/px4_2/fmu/in/vehicle_visual_odometry"], domain)
    dp = DomainParticipant(domain)
    topics = {t: DdsListener(dp, f"rt/{t}", VehicleOdometry_) for t in
              ("px4_1/fmu/in/vehicle_visual_odometry", "px4_2/fmu/in/vehicle_visual_odometry",
               "fmu/in/vehicle_visual_odometry", "uav2/fmu/in/vehicle_visual_odometry")}
    try:
        r1, r2 = n1.wait_ready(), n2.wait_ready()
        assert "/px4_1/fmu/in/vehicle_visual_odometry" in r1, r1
        assert "/px4_2/fmu/in/vehicle_visual_odometry" in r2, r2
        time.sleep(3.0)
        counts = {t: len(lst.since(0.0)) for t, lst in topics.items()}
        # 50 Hz each: well over 50 samples in 3 s on each vehicle's topic,
        # nothing on the single-vehicle topic or the unremapped name.
        assert counts["px4_1/fmu/in/vehicle_visual_odometry"] > 50, counts
        assert counts["px4_2/fmu/in/vehicle_visual_odometry"] > 50, counts
        assert counts["fmu/in/vehicle_visual_odometry"] == 0, counts
        assert counts["uav2/fmu/in/vehicle_visual_odometry"] == 0, counts
    finally:
        for lst in topics.values():
            lst.close()
        rc1, rc2 = n1.stop(), n2.stop()
    assert (rc1, rc2) == (0, 0), (n1.log()[-2000:], n2.log()[-2000:])
