#!/usr/bin/env python3
"""Data sets for the side-by-side comparison with KF-GINS, made with
gnss-ins-sim (Aceinna, MIT licence; used from its source tree, not vendored).

    gen_data.py --out DIR [--case NAME ...] [--gnss-seeds N] [--force]

For every case, DIR/NAME/ gets, in the KF-GINS text formats (NED navigation
frame, FRD body frame, GPS seconds of week):

    imu.txt        t dtheta_x dtheta_y dtheta_z dvel_x dvel_y dvel_z
                   increments [rad, m/s] over the interval ending at t, 200 Hz
    gnss_full.txt  t lat lon h std_n std_e std_d  [deg, deg, m, m], all fixes
    gnss.txt       the same without the fixes of the 60 s outage
    truth.nav      week sow lat lon h vn ve vd roll pitch yaw  [deg, m, m/s, deg]
    options.yaml   the options both filters get (KF-GINS's keys and units)
    imu_known.txt, options_known.yaml
                   the "bias known" variant: turn-on biases subtracted from
                   the increments, initial bias std = the in-run std
    gnss_sK.txt, options_sK.yaml, options_known_sK.yaml (--gnss-seeds N,
                   K = 1..N): more GNSS noise realisations, same IMU data
    case.json      what was simulated: error parameters, the turn-on biases
                   the filters are not told, seeds, outage, the sanity checks

How the data are made
---------------------
gnss-ins-sim integrates its reference trajectory with forward Euler steps
at the simulation rate and gives, at step i, the ideal rates of the
interval (t_i, t_i+1]. The simulation runs at 1000 Hz (5 steps per IMU
line) so that this first-order scheme leaves an error far below the sensors'
(the sanity check below measures it); one 200 Hz line is the sum of 5
consecutive 1000 Hz samples times their period, so the white noise of the
line has the datasheet density (sigma = ARW * sqrt(0.005 s)). The sensor
errors are gnss-ins-sim's own: a constant turn-on bias (drawn here with a
fixed seed, never written to the options), a first-order Gauss-Markov
in-run bias starting at zero, white noise; GNSS positions with white noise
of the stated std (the std written to the GNSS file). No scale-factor or
misalignment errors, no lever arm (gnss-ins-sim has none).

The sanity check is independent of gnss-ins-sim's code: the ideal
increments are compared, epoch by epoch, with what the truth file implies
through the strapdown equations on the WGS-84 Earth (coded here):
attitude change with the Earth and transport rates, velocity change with
normal gravity and Coriolis, position change with the mean velocity. The
residuals are given as equivalent sensor errors (deg/h, mGal) and must be
small next to the IMU's in-run bias. The simulated errors are checked too:
the white-noise std from first differences against the datasheet density,
the run mean against the turn-on bias, the GNSS errors against their std.
"""

import argparse
import hashlib
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

G0 = 9.80665  # m/s^2 per g (datasheet mg)
D2R = math.pi / 180.0
FS_SIM = 1000.0  # simulation rate [Hz]
FS_IMU = 200.0  # IMU line rate [Hz]
WEEK = 2300  # GPS week written to the nav files
SOW0 = 345600.0  # GPS seconds of week of simulation time 0 (a Thursday, 00:00)
OUTAGE_S = (240.0, 300.0)  # GNSS outage [s after time 0]: the S-curve and what follows

# Sensor error parameters from the manufacturers' data sheets (typical
# values). "turnon" is the data sheet's initial bias error (1 sigma); the
# turn-on bias drawn for the data is sign * U(0.5, 1) * turnon per axis, so
# it stays within the filters' initial std. gnss-ins-sim's built-in classes
# ('low-', 'mid-', 'high-accuracy') have no turn-on bias; the closest one is
# named for reference.
CASES = {
    "adis16488": {
        "title": "ADIS16488-class IMU (industrial/tactical MEMS)",
        "datasheet": "Analog Devices ADIS16488A, typical",
        "closest_builtin": "mid-accuracy (3.5 deg/h, 0.25 deg/sqrt(h), 0.05 mg, 0.03 m/s/sqrt(h))",
        "gyro_arw_deg_rt_h": 0.26,
        "gyro_instab_deg_h": 5.1,
        "gyro_turnon_deg_s": 0.2,
        "accel_vrw_m_s_rt_h": 0.029,
        "accel_instab_mg": 0.1,
        "accel_turnon_mg": 16.0,
        "corr_s": 100.0,
        "scale_std_ppm": 1000.0,
        "gnss_hz": 5.0,
        "gnss_std_m": [1.0, 1.0, 2.0],
        "seed": 16488,
    },
    "adis16405": {
        "title": "ADIS16405-class IMU (consumer-grade MEMS)",
        "datasheet": "Analog Devices ADIS16405, typical",
        "closest_builtin": "low-accuracy (10 deg/h, 0.75 deg/sqrt(h), 0.2 mg, 0.05 m/s/sqrt(h)), noisier here",
        "gyro_arw_deg_rt_h": 2.0,
        "gyro_instab_deg_h": 25.2,
        "gyro_turnon_deg_s": 3.0,
        "accel_vrw_m_s_rt_h": 0.2,
        "accel_instab_mg": 0.2,
        "accel_turnon_mg": 50.0,
        "corr_s": 100.0,
        "scale_std_ppm": 1000.0,
        "gnss_hz": 5.0,
        "gnss_std_m": [1.0, 1.0, 2.0],
        "seed": 16405,
    },
}
# The same IMU, errors and seed (so the same turn-on biases and IMU noise)
# with 1 Hz GNSS: the lower end of a consumer receiver's rate.
CASES["adis16405_1hz"] = {
    **CASES["adis16405"],
    "title": "ADIS16405-class IMU (consumer-grade MEMS), 1 Hz GNSS",
    "gnss_hz": 1.0,
}

HERE = Path(__file__).resolve().parent
MOTION = HERE / "motion_drive.csv"

# ------------------------------------------------------------ WGS-84 Earth

A_WGS = 6378137.0
F_WGS = 1.0 / 298.257223563
E2_WGS = F_WGS * (2.0 - F_WGS)
W_IE = 7.292115e-5
GM_WGS = 3.986004418e14


def radii(lat):
    """Meridian and prime-vertical radii [m]."""
    s2 = np.sin(lat) ** 2
    w = np.sqrt(1.0 - E2_WGS * s2)
    return A_WGS * (1.0 - E2_WGS) / w**3, A_WGS / w


def normal_gravity(lat, h):
    """WGS-84 normal gravity (Somigliana) with the second-order height term [m/s^2]."""
    ge, k = 9.7803253359, 0.00193185265241
    s2 = np.sin(lat) ** 2
    g0 = ge * (1.0 + k * s2) / np.sqrt(1.0 - E2_WGS * s2)
    m = W_IE**2 * A_WGS**2 * A_WGS * (1.0 - F_WGS) / GM_WGS
    return g0 * (1.0 - 2.0 / A_WGS * (1.0 + F_WGS + m - 2.0 * F_WGS * s2) * h + 3.0 * h * h / A_WGS**2)


def dcm_nb(roll, pitch, yaw):
    """Body-to-NED direction cosine matrices (ZYX Euler), shape (n, 3, 3)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    c = np.empty(roll.shape + (3, 3))
    c[..., 0, 0] = cp * cy
    c[..., 0, 1] = sr * sp * cy - cr * sy
    c[..., 0, 2] = cr * sp * cy + sr * sy
    c[..., 1, 0] = cp * sy
    c[..., 1, 1] = sr * sp * sy + cr * cy
    c[..., 1, 2] = cr * sp * sy - sr * cy
    c[..., 2, 0] = -sp
    c[..., 2, 1] = sr * cp
    c[..., 2, 2] = cr * cp
    return c


def skew(v):
    s = np.zeros(v.shape[:-1] + (3, 3))
    s[..., 0, 1], s[..., 0, 2] = -v[..., 2], v[..., 1]
    s[..., 1, 0], s[..., 1, 2] = v[..., 2], -v[..., 0]
    s[..., 2, 0], s[..., 2, 1] = -v[..., 1], v[..., 0]
    return s


def rot_exp(v):
    """Rotation matrices of rotation vectors (Rodrigues)."""
    th = np.linalg.norm(v, axis=-1)[..., None, None]
    k = skew(v)
    small = th < 1e-8
    a = np.where(small, 1.0 - th**2 / 6.0, np.sin(th) / np.where(small, 1.0, th))
    b = np.where(small, 0.5 - th**2 / 24.0, (1.0 - np.cos(th)) / np.where(small, 1.0, th**2))
    return np.eye(3) + a * k + b * (k @ k)


def rot_log(r):
    """Rotation vectors of rotation matrices (angles below pi)."""
    v = 0.5 * np.stack([r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]], axis=-1)
    s = np.linalg.norm(v, axis=-1)
    c = 0.5 * (np.trace(r, axis1=-2, axis2=-1) - 1.0)
    th = np.arctan2(s, c)
    f = np.where(s < 1e-12, 1.0, th / np.where(s < 1e-12, 1.0, s))
    return v * f[..., None]


def earth_transport_rates(lat, h, v):
    """w_ie^n and w_en^n [rad/s], shape (n, 3)."""
    rm, rn = radii(lat)
    wie = np.stack([W_IE * np.cos(lat), np.zeros_like(lat), -W_IE * np.sin(lat)], axis=-1)
    wen = np.stack([v[:, 1] / (rn + h), -v[:, 0] / (rm + h), -v[:, 1] * np.tan(lat) / (rn + h)], axis=-1)
    return wie, wen


# ------------------------------------------------------------ simulation


def gnss_ins_sim_path():
    p = Path(os.environ.get("GNSS_INS_SIM", HERE.parent.parent.parent / "shared" / "third_party" / "gnss-ins-sim"))
    if not (p / "gnss_ins_sim" / "sim" / "ins_sim.py").is_file():
        sys.exit(f"gen_data: gnss-ins-sim not found at {p} (set GNSS_INS_SIM to its source tree)")
    return p.resolve()


def fingerprint(name, case, gis):
    h = hashlib.sha256()
    h.update(Path(__file__).read_bytes())
    h.update(MOTION.read_bytes())
    h.update(json.dumps(case, sort_keys=True).encode())
    h.update(name.encode())
    commit = gis / "COMMIT"
    h.update(commit.read_bytes() if commit.is_file() else b"no COMMIT")
    for f in ("sim/ins_sim.py", "sim/imu_model.py", "pathgen/pathgen.py", "geoparams/geoparams.py"):
        h.update((gis / "gnss_ins_sim" / f).read_bytes())
    h.update(np.__version__.encode())
    return h.hexdigest()[:16]


def simulate(case, gis):
    """Run gnss-ins-sim; return its arrays at 1000 Hz and the turn-on biases."""
    sys.path.insert(0, str(gis))
    from gnss_ins_sim.sim import imu_model, ins_sim  # noqa: E402

    rng = np.random.RandomState(case["seed"] + 1)

    def turnon(bound):
        return np.sign(rng.uniform(-1, 1, 3)) * rng.uniform(0.5, 1.0, 3) * bound

    gyro_b = turnon(case["gyro_turnon_deg_s"] * 3600.0)  # deg/h
    accel_b = turnon(case["accel_turnon_mg"] * 1e-3 * G0)  # m/s^2
    err = {
        "gyro_b": gyro_b,
        "gyro_arw": np.full(3, case["gyro_arw_deg_rt_h"]),
        "gyro_b_stability": np.full(3, case["gyro_instab_deg_h"]),
        "gyro_b_corr": np.full(3, case["corr_s"]),
        "accel_b": accel_b,
        "accel_vrw": np.full(3, case["accel_vrw_m_s_rt_h"]),
        "accel_b_stability": np.full(3, case["accel_instab_mg"] * 1e-3 * G0),
        "accel_b_corr": np.full(3, case["corr_s"]),
    }
    gps = {"stdp": np.array(case["gnss_std_m"], dtype=float), "stdv": np.array([0.05, 0.05, 0.05])}
    imu = imu_model.IMU(accuracy=err, axis=6, gps=True, gps_opt=gps)
    # IMU() with a dict writes into the module's built-in error dicts: copy.
    imu.gyro_err, imu.accel_err = dict(imu.gyro_err), dict(imu.accel_err)
    np.random.seed(case["seed"])
    sim = ins_sim.Sim([FS_SIM, case["gnss_hz"], FS_SIM], str(MOTION), ref_frame=0, imu=imu, mode=None, env=None, algorithm=None)
    sim.run(1)
    d = sim.dmgr
    out = {
        "time": np.asarray(d.time.data),
        "ref_pos": np.asarray(d.ref_pos.data),  # lat, lon [rad], h [m]
        "ref_vel": np.asarray(d.ref_vel.data),  # NED [m/s]
        "ref_att": np.asarray(d.ref_att_euler.data),  # yaw, pitch, roll [rad]
        "ref_gyro": np.asarray(d.ref_gyro.data),
        "ref_accel": np.asarray(d.ref_accel.data),
        "gyro": np.asarray(d.gyro.data[0]),
        "accel": np.asarray(d.accel.data[0]),
        "gps_time": np.asarray(d.gps_time.data),
        "gps": np.asarray(d.gps.data[0]),  # lat, lon [rad], h, vN, vE, vD
        "ref_gps": np.asarray(d.ref_gps.data),
        "gps_err": imu.gps_err,
    }
    return out, gyro_b, accel_b


def decimate(sim):
    """200 Hz lines: increments over (t_j-1, t_j] from the 1000 Hz samples."""
    r = int(round(FS_SIM / FS_IMU))
    n = (len(sim["time"]) - 1) // r  # lines j = 1..n; truth epochs 0..n
    dt_s = 1.0 / FS_SIM

    def inc(x):
        return x[: n * r].reshape(n, r, 3).sum(axis=1) * dt_s

    idx = np.arange(n + 1) * r
    return {
        "n": n,
        "truth_idx": idx,
        "dtheta": inc(sim["gyro"]),
        "dvel": inc(sim["accel"]),
        "dtheta_ref": inc(sim["ref_gyro"]),
        "dvel_ref": inc(sim["ref_accel"]),
    }


# ------------------------------------------------------------ sanity checks


def check_truth(sim, dec):
    """Residuals of the ideal increments against the truth's strapdown equations."""
    dt = 1.0 / FS_IMU
    idx = dec["truth_idx"]
    pos, vel, att = sim["ref_pos"][idx], sim["ref_vel"][idx], sim["ref_att"][idx]
    lat, h = pos[:, 0], pos[:, 2]
    c = dcm_nb(att[:, 2], att[:, 1], att[:, 0])
    # Mid-interval Earth quantities (from the truth).
    latm, hm, vm = 0.5 * (lat[1:] + lat[:-1]), 0.5 * (h[1:] + h[:-1]), 0.5 * (vel[1:] + vel[:-1])
    wie, wen = earth_transport_rates(latm, hm, vm)
    # Attitude: C_nb(j) = exp(-[w_in dt]) C_nb(j-1) exp([dtheta]) to second order.
    rel = np.swapaxes(c[:-1], -1, -2) @ rot_exp((wie + wen) * dt) @ c[1:]
    dth_truth = rot_log(rel)
    att_res = (dth_truth - dec["dtheta_ref"]) / dt  # rad/s
    # Velocity: dv^n = C_nb(mid) dv^b + (g - (2 w_ie + w_en) x v) dt, with
    # C_nb(mid) half-way along the truth's rotation of the body in NED.
    cmid = c[:-1] @ rot_exp(0.5 * rot_log(np.swapaxes(c[:-1], -1, -2) @ c[1:]))
    g = np.stack([np.zeros_like(latm), np.zeros_like(latm), normal_gravity(latm, hm)], axis=-1)
    dv_pred = np.einsum("nij,nj->ni", cmid, dec["dvel_ref"]) + (g - np.cross(2.0 * wie + wen, vm)) * dt
    vel_res = (np.diff(vel, axis=0) - dv_pred) / dt  # m/s^2
    # Position: the mean velocity over the interval.
    rm, rn = radii(latm)
    dn = np.diff(lat) * (rm + hm)
    de = np.diff(pos[:, 1]) * (rn + hm) * np.cos(latm)
    dd = -np.diff(h)
    pos_res = (np.stack([dn, de, dd], axis=-1) - vm * dt) / dt  # m/s
    r2d_h = 180.0 / math.pi * 3600.0

    def stats(x, scale):
        m = np.linalg.norm(x, axis=1) * scale
        return {"rms": float(np.sqrt(np.mean(m**2))), "max": float(m.max())}

    return {
        "gyro_equiv_deg_h": stats(att_res, r2d_h),
        "accel_equiv_mgal": stats(vel_res, 1e5),
        "vel_equiv_m_s": stats(pos_res, 1.0),
    }


def check_errors(case, sim, dec, gyro_b, accel_b):
    """The errors gnss-ins-sim added, against what was asked for."""
    dt = 1.0 / FS_IMU
    n = dec["n"]
    ew = (dec["dtheta"] - dec["dtheta_ref"]) / dt  # rad/s
    ea = (dec["dvel"] - dec["dvel_ref"]) / dt  # m/s^2
    # White noise at 200 Hz: sigma = density / sqrt(dt); first differences
    # remove the slow biases (the Gauss-Markov step adds < 1e-3 relative).
    sg = case["gyro_arw_deg_rt_h"] * D2R / 60.0 / math.sqrt(dt)
    sa = case["accel_vrw_m_s_rt_h"] / 60.0 / math.sqrt(dt)
    wg = np.std(np.diff(ew, axis=0), axis=0) / math.sqrt(2.0) / sg
    wa = np.std(np.diff(ea, axis=0), axis=0) / math.sqrt(2.0) / sa
    # Relative standard error of that std: the differences have lag-1
    # correlation -1/2, so var(s^2)/sigma^4 = (2/N)(1 + 2/4) = 3/N and the
    # std's relative error is sqrt(3)/2/sqrt(N) < 1/sqrt(N); allow 6/sqrt(N).
    tol_w = 6.0 / math.sqrt(n)
    # Run mean - turn-on bias: white part sigma/sqrt(N) plus the Gauss-Markov
    # part, whose mean over T has std instab * sqrt(2 tau / T) (T >> tau).
    T = n * dt
    gm_g = case["gyro_instab_deg_h"] * D2R / 3600.0 * math.sqrt(2.0 * case["corr_s"] / T)
    gm_a = case["accel_instab_mg"] * 1e-3 * G0 * math.sqrt(2.0 * case["corr_s"] / T)
    dg = (ew.mean(axis=0) - gyro_b * D2R / 3600.0) / math.hypot(gm_g, sg / math.sqrt(n))
    da = (ea.mean(axis=0) - accel_b) / math.hypot(gm_a, sa / math.sqrt(n))
    # GNSS: error in metres at the truth.
    gi = np.rint(sim["gps_time"] * FS_SIM).astype(int)
    tp = sim["ref_pos"][gi]
    rm, rn = radii(tp[:, 0])
    gp = sim["gps"]
    e = np.stack([(gp[:, 0] - tp[:, 0]) * (rm + tp[:, 2]), (gp[:, 1] - tp[:, 1]) * (rn + tp[:, 2]) * np.cos(tp[:, 0]), -(gp[:, 2] - tp[:, 2])], axis=-1)
    std = np.array(case["gnss_std_m"])
    ng = len(e)
    gs = e.std(axis=0) / std
    gm = e.mean(axis=0) / (std / math.sqrt(ng))
    tol_g = 5.0 / math.sqrt(2.0 * ng)
    ok = bool(
        np.all(np.abs(wg - 1) < tol_w)
        and np.all(np.abs(wa - 1) < tol_w)
        and np.all(np.abs(dg) < 5)
        and np.all(np.abs(da) < 5)
        and np.all(np.abs(gs - 1) < tol_g)
        and np.all(np.abs(gm) < 5)
    )
    return {
        "ok": ok,
        "white_gyro_std_ratio": wg.tolist(),
        "white_accel_std_ratio": wa.tolist(),
        "white_tolerance": tol_w,
        "mean_minus_turnon_gyro_z": dg.tolist(),
        "mean_minus_turnon_accel_z": da.tolist(),
        "gnss_std_ratio": gs.tolist(),
        "gnss_std_tolerance": tol_g,
        "gnss_mean_z": gm.tolist(),
        "notes": "std ratios must be 1 within the tolerance (6 or 5 standard errors); z-scores within +-5",
    }


# ------------------------------------------------------------ writing


def set_key(lines, key, value):
    """The options lines with `key: value` replaced."""
    return [f"{key}: {value}" if ln.startswith(f"{key}:") else ln for ln in lines]


def write_gnss(path, t_gps, gps, std, outage):
    """A GNSS file without the fixes of the outage; returns the fixes kept."""
    kept = 0
    with open(path, "w") as f:
        for t, g in zip(t_gps, gps):
            if not (outage[0] <= t < outage[1]):
                f.write(f"{t:.9f} {math.degrees(g[0]):.12f} {math.degrees(g[1]):.12f} {g[2]:.8f} {std[0]:.8f} {std[1]:.8f} {std[2]:.8f}\n")
                kept += 1
    return kept


def write_case(name, case, out, gis, force, gnss_seeds=0):
    d = out / name
    meta_path = d / "case.json"
    fp = fingerprint(name, case, gis)
    if not force and meta_path.is_file():
        try:
            meta = json.loads(meta_path.read_text())
            if meta.get("fingerprint") == fp and meta.get("gnss_seeds", 0) >= gnss_seeds and all((d / f).is_file() for f in ("imu.txt", "imu_known.txt", "gnss.txt", "truth.nav", "options.yaml", "options_known.yaml")):
                print(f"gen_data: {name}: up to date ({d})", file=sys.stderr)
                return meta
        except ValueError:
            pass
    d.mkdir(parents=True, exist_ok=True)
    print(f"gen_data: {name}: running gnss-ins-sim ({case['title']}) ...", file=sys.stderr)
    sim, gyro_b, accel_b = simulate(case, gis)
    dec = decimate(sim)
    n = dec["n"]
    dt = 1.0 / FS_IMU
    t_line = SOW0 + np.arange(1, n + 1) * dt
    with open(d / "imu.txt", "w") as f:
        for j in range(n):
            a, b = dec["dtheta"][j], dec["dvel"][j]
            f.write(f"{t_line[j]:.9f} {a[0]:.16e} {a[1]:.16e} {a[2]:.16e} {b[0]:.16e} {b[1]:.16e} {b[2]:.16e}\n")
    idx = dec["truth_idx"]
    pos, vel, att = sim["ref_pos"][idx], sim["ref_vel"][idx], sim["ref_att"][idx]
    t_truth = SOW0 + np.arange(n + 1) * dt
    with open(d / "truth.nav", "w") as f:
        for j in range(n + 1):
            p, v, e = pos[j], vel[j], att[j]
            yaw = math.degrees(e[0]) % 360.0
            f.write(
                f"{WEEK} {t_truth[j]:.9f} {math.degrees(p[0]):.12f} {math.degrees(p[1]):.12f} {p[2]:.8f} "
                f"{v[0]:.9f} {v[1]:.9f} {v[2]:.9f} {math.degrees(e[2]):.10f} {math.degrees(e[1]):.10f} {yaw:.10f}\n"
            )
    std = case["gnss_std_m"]
    t_gps = SOW0 + sim["gps_time"]
    o0, o1 = SOW0 + OUTAGE_S[0], SOW0 + OUTAGE_S[1]
    kept = 0
    with open(d / "gnss_full.txt", "w") as ff, open(d / "gnss.txt", "w") as fc:
        for t, g in zip(t_gps, sim["gps"]):
            line = f"{t:.9f} {math.degrees(g[0]):.12f} {math.degrees(g[1]):.12f} {g[2]:.8f} {std[0]:.8f} {std[1]:.8f} {std[2]:.8f}\n"
            ff.write(line)
            if not (o0 <= t < o1):
                fc.write(line)
                kept += 1
    # Start at the first IMU line; the initial state is the truth there.
    j0 = 1
    p, v, e = pos[j0], vel[j0], att[j0]
    kfdir = d / "kf-gins"
    kfdir.mkdir(exist_ok=True)

    def vec(x, fmt="{:.12g}"):
        return "[ " + ", ".join(fmt.format(float(a)) for a in x) + " ]"

    gyro_tb = case["gyro_turnon_deg_s"] * 3600.0
    accel_tb = case["accel_turnon_mg"] * 1e-3 * G0 * 1e5
    opts = [
        f"# {case['title']}, gnss-ins-sim data made by benches/peer/gen_data.py (case {name}).",
        "# The same file is given to KF-GINS and to `ins_gps_sim replay`; the",
        "# turn-on biases of the data are NOT in it (initial IMU errors 0, with",
        "# the data sheet's initial bias error as their std).",
        f'imupath: "{(d / "imu.txt").resolve()}"',
        f'gnsspath: "{(d / "gnss.txt").resolve()}"',
        f'outputpath: "{kfdir.resolve()}"',
        "imudatalen: 7",
        f"imudatarate: {int(FS_IMU)}",
        f"starttime: {t_line[0]:.9f}",
        "endtime: -1",
        f"initpos: [ {math.degrees(p[0]):.12f}, {math.degrees(p[1]):.12f}, {p[2]:.8f} ]   # truth [deg, deg, m]",
        f"initvel: [ {v[0]:.9f}, {v[1]:.9f}, {v[2]:.9f} ]   # truth [m/s]",
        f"initatt: [ {math.degrees(e[2]):.10f}, {math.degrees(e[1]):.10f}, {math.degrees(e[0]) % 360.0:.10f} ]   # truth roll, pitch, yaw [deg]",
        "initgyrbias: [ 0, 0, 0 ]   # [deg/h]: not told",
        "initaccbias: [ 0, 0, 0 ]   # [mGal]: not told",
        "initgyrscale: [ 0, 0, 0 ]  # [ppm]",
        "initaccscale: [ 0, 0, 0 ]  # [ppm]",
        "initposstd: [ 0.5, 0.5, 1.0 ]   # [m]",
        "initvelstd: [ 0.05, 0.05, 0.05 ]   # [m/s]",
        "initattstd: [ 0.1, 0.1, 0.5 ]   # [deg]",
        f"initbgstd: {vec([gyro_tb] * 3)}   # [deg/h] data sheet initial bias error",
        f"initbastd: {vec([accel_tb] * 3)}   # [mGal] data sheet initial bias error",
        "imunoise:",
        f"  arw: {vec([case['gyro_arw_deg_rt_h']] * 3)}   # [deg/sqrt(h)]",
        f"  vrw: {vec([case['accel_vrw_m_s_rt_h']] * 3)}   # [m/s/sqrt(h)]",
        f"  gbstd: {vec([case['gyro_instab_deg_h']] * 3)}   # [deg/h] in-run (Gauss-Markov sigma)",
        f"  abstd: {vec([case['accel_instab_mg'] * 1e-3 * G0 * 1e5] * 3)}   # [mGal] in-run (Gauss-Markov sigma)",
        f"  gsstd: {vec([case['scale_std_ppm']] * 3)}   # [ppm] (the data have no scale error)",
        f"  asstd: {vec([case['scale_std_ppm']] * 3)}   # [ppm]",
        f"  corrtime: {case['corr_s'] / 3600.0:.17g}   # [h] = {case['corr_s']:g} s, the simulated in-run bias's",
        "antlever: [ 0.0, 0.0, 0.0 ]   # [m] gnss-ins-sim has no lever arm",
        "# extensions of ins_gps_sim (KF-GINS ignores them):",
        f'truthpath: "{(d / "truth.nav").resolve()}"',
        f"gnssweek: {WEEK}",
    ]
    (d / "options.yaml").write_text("\n".join(opts) + "\n")
    # The "bias known" variant: the same data with the turn-on biases taken
    # out of the increments (what a calibrated or pre-aligned IMU gives), and
    # the initial bias std the in-run one (KF-GINS's default for initbgstd).
    dtheta_k = dec["dtheta"] - gyro_b * D2R / 3600.0 * dt
    dvel_k = dec["dvel"] - accel_b * dt
    with open(d / "imu_known.txt", "w") as f:
        for j in range(n):
            a, b = dtheta_k[j], dvel_k[j]
            f.write(f"{t_line[j]:.9f} {a[0]:.16e} {a[1]:.16e} {a[2]:.16e} {b[0]:.16e} {b[1]:.16e} {b[2]:.16e}\n")
    kfdir_k = d / "kf-gins-known"
    kfdir_k.mkdir(exist_ok=True)
    known = []
    for line in opts:
        if line.startswith("imupath:"):
            line = f'imupath: "{(d / "imu_known.txt").resolve()}"'
        elif line.startswith("outputpath:"):
            line = f'outputpath: "{kfdir_k.resolve()}"'
        elif line.startswith("initbgstd:") or line.startswith("initbastd:"):
            continue
        elif line.startswith("# turn-on biases of the data are NOT"):
            line = "# turn-on biases are subtracted from the increments (bias known);"
        elif line.startswith("# the data sheet's initial bias error"):
            line = "# the initial bias std is the in-run one."
        known.append(line)
    (d / "options_known.yaml").write_text("\n".join(known) + "\n")
    # More GNSS noise realisations (gnss-ins-sim's own GNSS model on the same
    # reference, seeds seed * 1000 + k), the IMU data unchanged: for the
    # spread of the figures over GNSS noise.
    if gnss_seeds:
        sys.path.insert(0, str(gis))
        from gnss_ins_sim.pathgen import pathgen  # noqa: E402
    for k in range(1, gnss_seeds + 1):
        np.random.seed(case["seed"] * 1000 + k)
        gk = pathgen.gps_gen(sim["ref_gps"], sim["gps_err"], 0)
        write_gnss(d / f"gnss_s{k}.txt", t_gps, gk, std, (o0, o1))
        for src, stem, kf in ((opts, "options", "kf-gins"), (known, "options_known", "kf-gins-known")):
            kd = d / f"{kf}-s{k}"
            kd.mkdir(exist_ok=True)
            lines = set_key(src, "gnsspath", f'"{(d / f"gnss_s{k}.txt").resolve()}"')
            lines = set_key(lines, "outputpath", f'"{kd.resolve()}"')
            (d / f"{stem}_s{k}.yaml").write_text("\n".join(lines) + "\n")
    meta = {
        "name": name,
        "fingerprint": fp,
        "case": case,
        "gnss_ins_sim": str(gis),
        "gnss_ins_sim_commit": (gis / "COMMIT").read_text().strip() if (gis / "COMMIT").is_file() else None,
        "numpy": np.__version__,
        "motion_file": str(MOTION),
        "sim_rate_hz": FS_SIM,
        "imu_rate_hz": FS_IMU,
        "imu_lines": int(n),
        "duration_s": float(n * dt),
        "week": WEEK,
        "sow0": SOW0,
        "start_sow": float(t_line[0]),
        "outage_sow": [o0, o1],
        "gnss_lines_full": int(len(t_gps)),
        "gnss_lines": kept,
        "gnss_seeds": gnss_seeds,
        "turnon_gyro_bias_deg_s": (gyro_b / 3600.0).tolist(),
        "turnon_accel_bias_mg": (accel_b / (1e-3 * G0)).tolist(),
        "max_speed_m_s": float(np.linalg.norm(vel, axis=1).max()),
        "path_length_m": float(np.sum(np.linalg.norm(vel, axis=1)) * dt),
        "truth_check": check_truth(sim, dec),
        "error_check": check_errors(case, sim, dec, gyro_b, accel_b),
    }
    tc = meta["truth_check"]
    # The data's own inconsistency must be small next to the IMU's in-run
    # bias (what the filters can never remove): RMS under a tenth of it.
    meta["truth_check"]["ok"] = bool(
        tc["gyro_equiv_deg_h"]["rms"] < 0.1 * case["gyro_instab_deg_h"]
        and tc["accel_equiv_mgal"]["rms"] < 0.1 * case["accel_instab_mg"] * 1e-3 * G0 * 1e5
        and tc["vel_equiv_m_s"]["rms"] < 1e-3
    )
    meta_path.write_text(json.dumps(meta, indent=1) + "\n")
    return meta


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, type=Path, help="output folder (one sub-folder per case)")
    ap.add_argument("--case", action="append", choices=sorted(CASES), help="case to make (repeatable; default all)")
    ap.add_argument("--force", action="store_true", help="regenerate even when up to date")
    ap.add_argument("--gnss-seeds", type=int, default=0, help="also write N more GNSS noise realisations (gnss_sK.txt, options*_sK.yaml)")
    a = ap.parse_args()
    if a.gnss_seeds < 0:
        sys.exit("gen_data: --gnss-seeds must be >= 0")
    gis = gnss_ins_sim_path()
    a.out.mkdir(parents=True, exist_ok=True)
    bad = []
    for name in a.case or sorted(CASES):
        m = write_case(name, CASES[name], a.out.resolve(), gis, a.force, a.gnss_seeds)
        tc, ec = m["truth_check"], m["error_check"]
        print(
            f"gen_data: {name}: {m['imu_lines']} IMU lines, {m['duration_s']:.0f} s, {m['gnss_lines']} of {m['gnss_lines_full']} GNSS fixes; "
            f"truth check: gyro {tc['gyro_equiv_deg_h']['rms']:.3g} deg/h RMS (max {tc['gyro_equiv_deg_h']['max']:.3g}), "
            f"accel {tc['accel_equiv_mgal']['rms']:.3g} mGal RMS (max {tc['accel_equiv_mgal']['max']:.3g}), "
            f"position {tc['vel_equiv_m_s']['rms']:.2g} m/s RMS: {'ok' if tc['ok'] else 'FAILED'}; "
            f"error check: {'ok' if ec['ok'] else 'FAILED'}",
            file=sys.stderr,
        )
        if not (tc["ok"] and ec["ok"]):
            bad.append(name)
    if bad:
        sys.exit(f"gen_data: sanity check failed for {', '.join(bad)} (see case.json)")


if __name__ == "__main__":
    main()
