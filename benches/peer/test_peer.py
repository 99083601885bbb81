#!/usr/bin/env python3
"""Unit tests of the peer-comparison harness: the error script (compare.py)
and the sanity check of the generated data (gen_data.py). They need numpy
only (no gnss-ins-sim, no KF-GINS) and leave nothing behind:

    .venv-peer/bin/python -m unittest discover -s benches/peer -p 'test_*.py'
"""

import math
import sys
import tempfile
import unittest
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import compare  # noqa: E402
import gen_data  # noqa: E402

LAT, LON, H = 47.397742, 8.545594, 488.0


def write_nav(path, rows, week, sep=" "):
    with open(path, "w") as f:
        for r in rows:
            f.write(sep.join([f"{week}"] + [f"{x:.12f}" for x in r]) + "\n")


def radii_deg(lat_deg, h):
    """Metres per degree of latitude and longitude (WGS-84)."""
    lat = math.radians(lat_deg)
    e2 = compare.E2_WGS
    rn = compare.A_WGS / math.sqrt(1 - e2 * math.sin(lat) ** 2)
    rm = rn * (1 - e2) / (1 - e2 * math.sin(lat) ** 2)
    return math.radians(1) * (rm + h), math.radians(1) * (rn + h) * math.cos(lat)


class CompareTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.d = Path(self.tmp.name)

    def tearDown(self):
        self.tmp.cleanup()

    def test_errors_in_metres_wrapped_angles_and_week_ignored(self):
        mlat, mlon = radii_deg(LAT, H)
        t = 345600.0 + np.arange(5) * 0.005
        truth = [[s, LAT, LON, H, 1.0, 2.0, 3.0, 179.5, 0.0, 0.5] for s in t]
        # KF-GINS style: week 0, tabs, yaw in [0, 360); roll across +-180.
        est = [[s, LAT + 1.0 / mlat, LON - 2.0 / mlon, H - 3.0, 1.5, 2.0, 2.0, -179.5, 0.25, 359.5] for s in t]
        write_nav(self.d / "truth.nav", truth, 2300)
        write_nav(self.d / "est.nav", est, 0, sep="\t")
        tt, e, unmatched = compare.errors(compare.read_nav(self.d / "est.nav"), compare.read_nav(self.d / "truth.nav"))
        self.assertEqual(unmatched, 0)
        self.assertEqual(len(tt), 5)
        want = [1.0, -2.0, 3.0, 0.5, 0.0, -1.0, 1.0, 0.25, -1.0]
        for k in range(9):
            # Metres from degrees printed to 1e-12 deg (0.1 um): 1e-6 m.
            self.assertAlmostEqual(float(e[0, k]), want[k], delta=1e-6, msg=f"component {k}")

    def test_summary_rmse_outage_window_and_unmatched(self):
        mlat, _ = radii_deg(LAT, H)
        t = 1000.0 + np.arange(100) * 0.1
        truth = [[s, LAT, LON, H, 0, 0, 0, 0, 0, 0] for s in t]
        north = np.where((t >= 1003.0) & (t < 1005.0), (t - 1003.0) * 10.0, 0.5)
        north[t >= 1005.0] = 100.0  # after the outage's end: not in its maximum
        est = [[s, LAT + n / mlat, LON, H, 0, 0, 0, 0, 0, 0] for s, n in zip(t, north)]
        est.append([t[-1] + 0.05, LAT, LON, H, 0, 0, 0, 0, 0, 0])  # between truth epochs
        write_nav(self.d / "truth.nav", truth, 2300)
        write_nav(self.d / "est.nav", est, 2300)
        s = compare.summary(compare.read_nav(self.d / "est.nav"), compare.read_nav(self.d / "truth.nav"), (1003.0, 1005.0))
        self.assertEqual(s["epochs"], 100)
        self.assertEqual(s["unmatched"], 1)
        self.assertEqual(s["outage_epochs"], 20)
        self.assertAlmostEqual(s["outage_max_h_m"], 19.0, delta=1e-5)
        self.assertAlmostEqual(s["pos_rmse_ned_m"][0], float(np.sqrt(np.mean(north**2))), delta=1e-5)
        self.assertAlmostEqual(s["pos_rmse_ned_m"][1], 0.0, delta=1e-6)

    def test_bad_files_name_the_file_and_line(self):
        p = self.d / "bad.nav"
        p.write_text("2300 1.0 47 8 400 0 0 0 0 0 0\n2300 1.0 47 8 400 0 0 0 0 0 0\n")
        with self.assertRaises(SystemExit) as c:
            compare.read_nav(p)
        self.assertIn("bad.nav: data line 2: time does not increase", str(c.exception))
        p.write_text("2300 1.0 47 8 400 0 0 0 0 0\n")
        with self.assertRaises(SystemExit) as c:
            compare.read_nav(p)
        self.assertIn("expected 11 columns, got 10", str(c.exception))
        p.write_text("2300 1.0 47 8 nan 0 0 0 0 0 0\n")
        with self.assertRaises(SystemExit) as c:
            compare.read_nav(p)
        self.assertIn("data line 1 is not finite", str(c.exception))


class TruthCheckTest(unittest.TestCase):
    def test_rotations(self):
        rng = np.random.RandomState(1)
        v = rng.normal(size=(50, 3)) * 0.7
        np.testing.assert_allclose(gen_data.rot_log(gen_data.rot_exp(v)), v, atol=1e-12)
        c = gen_data.dcm_nb(np.array([0.0]), np.array([0.0]), np.array([math.radians(90)]))[0]
        # Yaw 90 deg: body forward points east.
        np.testing.assert_allclose(c @ np.array([1.0, 0, 0]), [0, 1.0, 0], atol=1e-15)
        r = gen_data.dcm_nb(rng.normal(size=20), rng.normal(size=20) * 0.5, rng.normal(size=20) * 3)
        np.testing.assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), r.shape), atol=1e-14)

    def _at_rest(self, n, yaw_deg, gyro_err_deg_h=0.0, accel_err_mgal=0.0):
        """A vehicle at rest, level, heading yaw: truth and ideal increments."""
        dt = 1.0 / gen_data.FS_IMU
        lat = math.radians(LAT)
        pos = np.tile([lat, math.radians(LON), H], (n + 1, 1))
        att = np.tile([math.radians(yaw_deg), 0.0, 0.0], (n + 1, 1))  # yaw, pitch, roll
        c = gen_data.dcm_nb(att[:, 2], att[:, 1], att[:, 0])[0]
        wie = np.array([gen_data.W_IE * math.cos(lat), 0.0, -gen_data.W_IE * math.sin(lat)])
        g = gen_data.normal_gravity(lat, H)
        dth = np.tile(c.T @ wie * dt, (n, 1))
        dv = np.tile(c.T @ np.array([0.0, 0.0, -g]) * dt, (n, 1))
        dth[:, 0] += math.radians(gyro_err_deg_h) / 3600.0 * dt
        dv[:, 2] += accel_err_mgal * 1e-5 * dt
        sim = {"ref_pos": pos, "ref_vel": np.zeros((n + 1, 3)), "ref_att": att}
        dec = {"truth_idx": np.arange(n + 1), "dtheta_ref": dth, "dvel_ref": dv}
        return gen_data.check_truth(sim, dec)

    def test_consistent_data_pass_and_errors_are_measured(self):
        ok = self._at_rest(200, 30.0)
        self.assertLess(ok["gyro_equiv_deg_h"]["max"], 1e-6)
        self.assertLess(ok["accel_equiv_mgal"]["max"], 1e-4)
        self.assertLess(ok["vel_equiv_m_s"]["max"], 1e-9)
        # A 10 deg/h gyro error and a 50 mGal accelerometer error in the
        # increments are reported as such (to 0.1 %).
        bad = self._at_rest(200, 30.0, gyro_err_deg_h=10.0, accel_err_mgal=50.0)
        self.assertAlmostEqual(bad["gyro_equiv_deg_h"]["rms"], 10.0, delta=0.01)
        self.assertAlmostEqual(bad["accel_equiv_mgal"]["rms"], 50.0, delta=0.05)


if __name__ == "__main__":
    unittest.main()
