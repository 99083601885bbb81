"""Issue #9 target on real ROS 2: follow mode, a 1.5 s gap in the truth
stream during a turn (the played circle: 5 m radius at 2 m/s, a steady
0.4 rad/s turn, yaw along the velocity), x500 IMU noise and GPS.

The node's IMU and GPS stop for the gap (follow mode makes no sensor
sample without truth), so its INS sees a 1.5 s IMU gap in the turn. It must
bridge it with a covariance that covers the bridge's error, and get the
position back with GPS:

- the heading error of ins/odometry against the node's truth/odometry
  (paired by stamp) stays inside 5 sigma of its reported heading std at
  every epoch, before, right after and long after the gap. Bound: a
  consistent filter's heading error is N(0, sigma^2) at each epoch; the
  errors are correlated over the GPS correction time (seconds), so the
  ~30 s compared hold a few dozen effectively independent values, and a
  consistent filter exceeds 5 sigma (two-sided 5.7e-7) anywhere with
  probability below 1e-4;
- the horizontal position error is under 1 m from 5 s after the gap on;
- ins/status and /diagnostics count the gap (imu_gaps, imu_bridged,
  long_gaps, last_imu_gap) and the reset counter moves at most once (the
  first fix after the gap may reset position; no reset every 7 s).
"""
from __future__ import annotations

import math
import time

from test_follow import CIRCLE, INS_DIAG, case, check_all_finite, count, follow_args, stamp_ns, status_of, vec, \
    wait_ins_aided, wait_player_time
from test_ins import quat_err_enu

GAP_S = 1.5
Z_HEADING = 5.0


def test_truth_gap_in_a_turn_keeps_heading_honest_and_position_recovers(spare_domains):
    with case(spare_domains, follow_args(zero_noise=False), step_ns=20_000_000) as c:
        p = c.player
        p.start()
        t_aided = wait_ins_aided(c)
        # Converge in the steady turn first.
        wait_player_time(c, CIRCLE.steady_from() + 12.0)
        before = c.status.latest()
        assert before is not None and before.mode == 2, "INS not aided before the gap"
        last_before = p.now_stamp_ns()
        t_gap = time.monotonic()
        p.pause()
        time.sleep(max(0.0, t_gap + GAP_S - time.monotonic()))
        p.resume()
        time.sleep(9.0)
        after = c.status.latest()

        est = {stamp_ns(m): m for m in c.msgs("/ins/odometry", t_aided)}
        tru = {stamp_ns(m): m for m in c.msgs("/truth/odometry", t_aided)}
        common = sorted(set(est) & set(tru))
        assert len(common) > 500, f"{len(common)} paired INS/truth epochs"
        after_gap = [s for s in common if s > last_before + int(GAP_S * 0.9e9)]
        assert after_gap, "no INS output after the gap"
        first_after = after_gap[0]
        gap_len = (first_after - max(s for s in common if s <= last_before)) * 1e-9
        assert gap_len >= GAP_S, f"the INS outputs spanned only {gap_len:.2f} s"

        worst = (0.0, None)
        rows = []
        for s in common:
            e, t = est[s], tru[s]
            ez = quat_err_enu(e.pose.pose.orientation, t.pose.pose.orientation)[2]
            sd = math.sqrt(e.pose.covariance[35])
            z = abs(ez) / sd
            dp = vec(e.pose.pose.position) - vec(t.pose.pose.position)
            rows.append((s, ez, sd, math.hypot(dp[0], dp[1])))
            if z > worst[0]:
                worst = (z, s)
        late = [r for r in rows if r[0] >= first_after + 5_000_000_000]
        assert late, "no epochs from 5 s after the gap"
        pos_late = max(r[3] for r in late)
        # Recovery time: from the first output after the gap until the
        # horizontal error stays under 1 m.
        bad_after = [r[0] for r in rows if r[0] >= first_after and r[3] >= 1.0]
        recovery = 0.0 if not bad_after else (max(bad_after) - first_after) * 1e-9
        pre = [r for r in rows if r[0] <= last_before][-1]
        post = [r for r in rows if r[0] >= first_after][0]
        print(f"gap {gap_len:.2f} s in the turn: heading error/std before {math.degrees(pre[1]):.3f}/"
              f"{math.degrees(pre[2]):.3f} deg, first after {math.degrees(post[1]):.3f}/{math.degrees(post[2]):.3f} deg; "
              f"worst |e|/sigma {worst[0]:.2f}; horizontal error first after {post[3]:.3f} m, max from 5 s after "
              f"{pos_late:.3f} m, recovery {recovery:.2f} s; reset_counter {before.reset_counter} -> {after.reset_counter}; "
              f"ins/status imu_gaps {after.imu_gaps} bridged {after.imu_bridged} long {after.long_gaps} "
              f"last_gap {after.last_imu_gap:.3f} s realigns {after.heading_realigns}")
        assert worst[0] < Z_HEADING, f"heading error reached {worst[0]:.2f} sigma at stamp {worst[1]}"
        assert pos_late < 1.0, f"horizontal error {pos_late:.3f} m from 5 s after the gap"
        assert (after.reset_counter - before.reset_counter) % 256 <= 1, (before.reset_counter, after.reset_counter)
        assert after.imu_gaps >= 1 and after.imu_bridged >= 1 and after.long_gaps >= 1, after
        assert after.last_imu_gap >= GAP_S, after.last_imu_gap
        diags = [status_of(r.msg, INS_DIAG) for r in c.rec("/diagnostics").since(t_gap)]
        diags = [d for d in diags if d is not None]
        assert diags, "no INS diagnostics after the gap"
        v = diags[-1][2]
        assert count(v, "imu_gaps") >= 1 and count(v, "long_gaps") >= 1, v
        assert float(v["last_imu_gap_s"]) >= GAP_S, v
        assert diags[-1][0] == 0, f"INS diagnostics not OK at the end: {diags[-1][:2]}"
        check_all_finite(c)
