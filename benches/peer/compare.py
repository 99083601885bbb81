#!/usr/bin/env python3
"""Errors of navigation results against a truth, the same code for every
filter (KF-GINS's KF_GINS_Navresult.nav and `ins_gps_sim replay`'s
navresult.nav share KF-GINS's 11-column nav format).

    compare.py TRUTH.nav RESULT.nav [RESULT.nav ...] [--outage START:END]

Conventions (checked against both filters' sources):
- columns: week, seconds of week, latitude, longitude [deg], ellipsoidal
  height [m], velocity north, east, down [m/s], roll, pitch, yaw [deg]
  (Z-Y-X Euler angles of the FRD body in NED);
- KF-GINS writes week 0 and yaw in [0, 360); `replay` writes the options'
  `gnssweek` and yaw in [0, 360); the truth yaw may be in any range. Epochs
  are matched on the seconds of week alone (within 1 us; the data never
  cross a week), and angle differences are wrapped to [-180, 180) deg;
- errors are estimate - truth: north/east/down in metres at the truth
  (latitude and longitude differences times the WGS-84 meridian and
  prime-vertical radii plus height, the longitude's times cos(latitude);
  down = -height difference);
- RMSE over every matched epoch; the outage's largest horizontal error is
  the maximum of sqrt(north^2 + east^2) over the epochs with
  START <= t < END (the first fix after the outage is at END).
"""

import argparse
import json
import math
import sys

import numpy as np

A_WGS = 6378137.0
E2_WGS = (1.0 / 298.257223563) * (2.0 - 1.0 / 298.257223563)
MATCH_S = 1e-6


def read_nav(path):
    """(sow, lat [rad], lon [rad], h, v (n,3), rpy [rad] (n,3)) of a nav file."""
    try:
        a = np.loadtxt(path, ndmin=2)
    except (OSError, ValueError) as e:
        raise SystemExit(f"compare: {path}: cannot read a nav file: {e}")
    if a.shape[1] != 11:
        raise SystemExit(f"compare: {path}: expected 11 columns, got {a.shape[1]}")
    if a.shape[0] == 0:
        raise SystemExit(f"compare: {path}: no data lines")
    if not np.all(np.isfinite(a)):
        bad = int(np.argwhere(~np.all(np.isfinite(a), axis=1))[0, 0]) + 1
        raise SystemExit(f"compare: {path}: data line {bad} is not finite")
    sow = a[:, 1]
    if np.any(np.diff(sow) <= 0):
        bad = int(np.argwhere(np.diff(sow) <= 0)[0, 0]) + 2
        raise SystemExit(f"compare: {path}: data line {bad}: time does not increase")
    return {"sow": sow, "lat": np.radians(a[:, 2]), "lon": np.radians(a[:, 3]), "h": a[:, 4], "v": a[:, 5:8], "rpy": np.radians(a[:, 8:11])}


def wrap_deg(x):
    return (x + 180.0) % 360.0 - 180.0


def errors(est, truth):
    """Per matched epoch: time and the 9 errors [m, m/s, deg]; unmatched count."""
    k = np.searchsorted(truth["sow"], est["sow"])
    k = np.clip(k, 1, len(truth["sow"]) - 1)
    left = np.abs(truth["sow"][k - 1] - est["sow"]) <= np.abs(truth["sow"][k] - est["sow"])
    k = np.where(left, k - 1, k)
    ok = np.abs(truth["sow"][k] - est["sow"]) <= MATCH_S
    i, k = np.nonzero(ok)[0], k[ok]
    lat_t, h_t = truth["lat"][k], truth["h"][k]
    s2 = np.sin(lat_t) ** 2
    rn = A_WGS / np.sqrt(1.0 - E2_WGS * s2)
    rm = rn * (1.0 - E2_WGS) / (1.0 - E2_WGS * s2)
    dlon = (est["lon"][i] - truth["lon"][k] + math.pi) % (2 * math.pi) - math.pi
    e = np.empty((len(i), 9))
    e[:, 0] = (est["lat"][i] - lat_t) * (rm + h_t)
    e[:, 1] = dlon * (rn + h_t) * np.cos(lat_t)
    e[:, 2] = -(est["h"][i] - h_t)
    e[:, 3:6] = est["v"][i] - truth["v"][k]
    e[:, 6:9] = wrap_deg(np.degrees(est["rpy"][i] - truth["rpy"][k]))
    return est["sow"][i], e, int(len(est["sow"]) - len(i))


def summary(est, truth, outage=None):
    t, e, unmatched = errors(est, truth)
    if len(t) == 0:
        raise SystemExit("compare: no epoch of the result matches the truth's times")
    rmse = np.sqrt(np.mean(e**2, axis=0))
    out = {
        "epochs": int(len(t)),
        "unmatched": unmatched,
        "t0": float(t[0]),
        "t1": float(t[-1]),
        "pos_rmse_ned_m": rmse[0:3].tolist(),
        "vel_rmse_ned_m_s": rmse[3:6].tolist(),
        "att_rmse_rpy_deg": rmse[6:9].tolist(),
        "pos_rmse_h_m": float(math.sqrt(rmse[0] ** 2 + rmse[1] ** 2)),
        "max_h_m": float(np.max(np.hypot(e[:, 0], e[:, 1]))),
    }
    if outage is not None:
        m = (t >= outage[0]) & (t < outage[1])
        out["outage"] = list(outage)
        out["outage_epochs"] = int(m.sum())
        out["outage_max_h_m"] = float(np.max(np.hypot(e[m, 0], e[m, 1]))) if m.any() else float("nan")
        out["outage_max_h_at"] = float(t[m][np.argmax(np.hypot(e[m, 0], e[m, 1]))] - outage[0]) if m.any() else float("nan")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("truth")
    ap.add_argument("results", nargs="+")
    ap.add_argument("--outage", help="START:END [s of week]")
    a = ap.parse_args()
    outage = None
    if a.outage:
        try:
            s, e = (float(x) for x in a.outage.split(":"))
        except ValueError:
            sys.exit(f"compare: --outage {a.outage}: expected START:END in seconds of week")
        if not e > s:
            sys.exit(f"compare: --outage {a.outage}: END must be after START")
        outage = (s, e)
    truth = read_nav(a.truth)
    res = {p: summary(read_nav(p), truth, outage) for p in a.results}
    json.dump(res, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
