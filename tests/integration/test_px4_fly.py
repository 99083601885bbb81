"""PX4 flies on the node's INS (px4fly.py): PX4 v1.15.4 SIH with its GPS off,
the node with truth.source:=px4 following SIH's ground truth, EKF2 on the
node's odometry alone. Take off to 10 m, hover, jam the GPS, check PX4 flags
the loss. The 50 m leg and the landing are left to `px4fly.py` (README) to
keep CI short.
"""
import pytest

from px4fly import fly

# Hover with GPS (the INS aided): EKF2's horizontal error vs SIH's ground truth.
# Measured 0.08-0.09 m mean, 0.17-0.22 m max in 2 of 3 runs, 1.7 m mean / 4.6 m max
# in one on the loaded 2-core VM (EKF2's eph 0.9 m then); a failed EV fusion
# (EKF2 on its IMU alone, no GPS) drifts without bound. The bounds allow the bad run.
HOVER_MEAN_ERR_M = 2.0
HOVER_MAX_ERR_M = 6.0
# Jam -> PX4 flags the loss (xy_valid false or failsafe_flags.local_position_invalid):
# the INS's horizontal position goes invalid after ins.gps.noaid_timeout_s (5 s), then
# EKF2 dead-reckons for EKF2_NOAID_TOUT (5 s): 10 s, plus 5 s margin (measured 9.1 s).
FLAG_WITHIN_S = 15.0


@pytest.fixture(scope="module")
def flight(spare_domains):
    return fly(next(spare_domains), leg_m=0.0, hover_s=8.0, jam_s=FLAG_WITHIN_S + 5.0, unjam_s=4.0, land=False)


def test_hover_holds_with_gps(flight):
    h = flight["hover"]
    assert h["samples"] >= 10, h
    assert h["mean_err_h_m"] <= HOVER_MEAN_ERR_M, h
    assert h["max_err_h_m"] <= HOVER_MAX_ERR_M, h
    assert 8.0 <= h["alt_truth_m"] <= 12.0, h   # MIS_TAKEOFF_ALT 10 m


def test_px4_flags_the_jam(flight):
    j = flight["jam"]
    assert j["flagged_after_s"] is not None, j
    assert j["flagged_after_s"] <= FLAG_WITHIN_S, j
    assert flight["node_rc"] == 0, flight["node_log_tail"]
