#!/usr/bin/env python3
"""Run KF-GINS and `ins_gps_sim replay` on the same data sets and print one
table per case (called by benches/peer_compare.sh, which builds both and
makes the data first).

    run_bench.py --data DIR --kf-gins BIN --ours BIN --out DIR
                 [--case NAME ...] [--variant blind|known ...] [--repeat N]
                 [--markdown FILE] [--json FILE]

Each filter runs as its own process on the case's options file (the same
file for both; KF-GINS writes to its `outputpath`, replay to `--out`). CPU
time is the process's user + system time from wait4(2) (the minimum over
--repeat runs); the errors come from compare.py on both result files against
the truth; the number of resets is the `resets N` of replay's summary line
(KF-GINS has no reset: it never reinitialises). The timed replay runs read
no truth (`--no-truth`), as KF-GINS reads none; one more run with the truth
must give the same solution to the byte, and its own RMSE (replay_summary.csv,
computed by the Rust code) must agree with compare.py's to 1e-3 (relative):
a check of compare.py.
"""

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import compare  # noqa: E402

VARIANTS = {
    "blind": ("options.yaml", "kf-gins", "turn-on biases not told to the filters"),
    "known": ("options_known.yaml", "kf-gins-known", "turn-on biases subtracted from the increments (bias known)"),
}
OURS = [("ours, 21 states", "21"), ("ours, 15 states", "15")]


def run(cmd, cwd, log):
    """Run `cmd`; return (exit code, user + sys CPU [s], wall [s], stdout)."""
    t0 = time.monotonic()
    with open(log, "w") as lf:
        p = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=lf, stdin=subprocess.DEVNULL, text=True)
        out = p.stdout.read()
        p.stdout.close()
        _, status, ru = os.wait4(p.pid, 0)
        p.returncode = os.waitstatus_to_exitcode(status)
        lf.write(out)
    return p.returncode, ru.ru_utime + ru.ru_stime, time.monotonic() - t0, out


def yaml_value(path, key):
    for line in Path(path).read_text().splitlines():
        m = re.match(rf"^{key}:\s*\"?([^\"#]*?)\"?\s*(#.*)?$", line)
        if m:
            return m.group(1)
    raise SystemExit(f"run_bench: {path}: no '{key}'")


def bench_case(case_dir, variant, a, out_root):
    meta = json.loads((case_dir / "case.json").read_text())
    opt_name, _, vdesc = VARIANTS[variant]
    options = case_dir / opt_name
    truth = compare.read_nav(case_dir / "truth.nav")
    outage = tuple(meta["outage_sow"])
    runs = out_root / f"{meta['name']}-{variant}"
    runs.mkdir(parents=True, exist_ok=True)
    cols = {}
    # KF-GINS
    kdir = Path(yaml_value(options, "outputpath"))
    kdir.mkdir(parents=True, exist_ok=True)
    knav = kdir / "KF_GINS_Navresult.nav"
    cpu = []
    for r in range(a.repeat):
        if knav.exists():
            knav.unlink()
        rc, c, w, out = run([a.kf_gins, str(options)], case_dir, runs / "kf-gins.log")
        if rc != 0 or not knav.is_file() or "Process Finish" not in out:
            raise SystemExit(f"run_bench: KF-GINS failed on {options} (exit {rc}); see {runs / 'kf-gins.log'}")
        cpu.append(c)
    cols["KF-GINS"] = {"summary": compare.summary(compare.read_nav(knav), truth, outage), "cpu_s": min(cpu), "cpu_all_s": cpu, "resets": None}
    # ours
    for label, states in OURS:
        odir = runs / f"ours-{states}"
        cdir = runs / f"ours-{states}-truth"
        log = runs / f"ours-{states}.log"
        cpu = []
        # Timed runs as KF-GINS runs: no truth to read or compare with.
        for r in range(a.repeat):
            cmd = [a.ours, "replay", str(options), "--states", states, "--no-truth", "--out", str(odir), "--no-plot", "--quiet"]
            rc, c, w, out = run(cmd, case_dir, log)
            if rc != 0:
                raise SystemExit(f"run_bench: replay failed on {options} (exit {rc}); see {log}")
            cpu.append(c)
        m = re.search(r"\bresets (\d+)", out)
        if not m:
            raise SystemExit(f"run_bench: no 'resets N' in replay's output ({log})")
        # One more run with the truth, for replay's own error statistics;
        # its solution must be the timed runs' to the byte.
        cmd = [a.ours, "replay", str(options), "--states", states, "--out", str(cdir), "--no-plot", "--quiet"]
        rc, _, _, _ = run(cmd, case_dir, runs / f"ours-{states}-truth.log")
        if rc != 0:
            raise SystemExit(f"run_bench: replay with the truth failed on {options} (exit {rc})")
        if (cdir / "navresult.nav").read_bytes() != (odir / "navresult.nav").read_bytes():
            raise SystemExit(f"run_bench: replay's solution differs between runs ({odir}, {cdir})")
        s = compare.summary(compare.read_nav(odir / "navresult.nav"), truth, outage)
        # Cross-check compare.py against replay's own (Rust) error statistics.
        own = {}
        for line in (cdir / "replay_summary.csv").read_text().splitlines()[1:]:
            f = line.split(",")
            own[f[0]] = float(f[2])
        mine = dict(zip(["north", "east", "down", "v north", "v east", "v down", "roll", "pitch", "yaw"], s["pos_rmse_ned_m"] + s["vel_rmse_ned_m_s"] + s["att_rmse_rpy_deg"]))
        worst = max(abs(mine[k] - own[k]) / max(abs(own[k]), 1e-9) for k in mine)
        if worst > 1e-3:
            raise SystemExit(f"run_bench: compare.py and replay disagree on the RMSE by {worst:.2g} (relative) for {cdir}: {mine} vs {own}")
        cols[label] = {"summary": s, "cpu_s": min(cpu), "cpu_all_s": cpu, "resets": int(m.group(1)), "crosscheck_rel": worst}
    res = {"case": meta, "variant": variant, "variant_desc": vdesc, "columns": cols}
    if a.gnss_seeds:
        res["spread"] = spread(case_dir, variant, meta, a, runs, truth, outage, cols)
    return res


def spread(case_dir, variant, meta, a, runs, truth, outage, cols):
    """The figures over GNSS noise realisations: the main one and seeds 1..N."""
    if meta.get("gnss_seeds", 0) < a.gnss_seeds:
        raise SystemExit(f"run_bench: {case_dir} has {meta.get('gnss_seeds', 0)} GNSS seeds, {a.gnss_seeds} asked (gen_data.py --gnss-seeds)")
    stem = VARIANTS[variant][0][: -len(".yaml")]
    per = {name: [c["summary"] | {"resets": c["resets"]}] for name, c in cols.items()}
    for k in range(1, a.gnss_seeds + 1):
        options = case_dir / f"{stem}_s{k}.yaml"
        kdir = Path(yaml_value(options, "outputpath"))
        kdir.mkdir(parents=True, exist_ok=True)
        knav = kdir / "KF_GINS_Navresult.nav"
        if knav.exists():
            knav.unlink()
        rc, _, _, out = run([a.kf_gins, str(options)], case_dir, runs / f"kf-gins-s{k}.log")
        if rc != 0 or not knav.is_file() or "Process Finish" not in out:
            raise SystemExit(f"run_bench: KF-GINS failed on {options} (exit {rc})")
        per["KF-GINS"].append(compare.summary(compare.read_nav(knav), truth, outage) | {"resets": None})
        for label, states in OURS:
            odir = runs / f"ours-{states}-s{k}"
            cmd = [a.ours, "replay", str(options), "--states", states, "--no-truth", "--out", str(odir), "--no-plot", "--quiet"]
            rc, _, _, out = run(cmd, case_dir, runs / f"ours-{states}-s{k}.log")
            m = re.search(r"\bresets (\d+)", out)
            if rc != 0 or not m:
                raise SystemExit(f"run_bench: replay failed on {options} (exit {rc})")
            per[label].append(compare.summary(compare.read_nav(odir / "navresult.nav"), truth, outage) | {"resets": int(m.group(1))})
    return per


def spread_table(res):
    per = res["spread"]
    n = len(next(iter(per.values())))
    k = per["KF-GINS"]
    lines = [
        f"Over {n} GNSS noise realisations (the one above and gen_data.py's seeds 1..{n - 1}; the IMU data the same): mean (min-max)",
        "",
        "| filter | horizontal RMSE [m] | down RMSE [m] | yaw RMSE [deg] | outage max horizontal [m] | resets | better than KF-GINS: horizontal RMSE, outage max |",
        "|---|---|---|---|---|---|---|",
    ]

    def mm(xs, nd):
        return f"{sum(xs) / len(xs):.{nd}f} ({min(xs):.{nd}f}-{max(xs):.{nd}f})"

    for name, rs in per.items():
        h = [r["pos_rmse_h_m"] for r in rs]
        d = [r["pos_rmse_ned_m"][2] for r in rs]
        y = [r["att_rmse_rpy_deg"][2] for r in rs]
        o = [r["outage_max_h_m"] for r in rs]
        resets = "-" if rs[0]["resets"] is None else mm([r["resets"] for r in rs], 1)
        if name == "KF-GINS":
            wins = "-"
        else:
            wh = sum(r["pos_rmse_h_m"] < q["pos_rmse_h_m"] for r, q in zip(rs, k))
            wo = sum(r["outage_max_h_m"] < q["outage_max_h_m"] for r, q in zip(rs, k))
            wins = f"{wh} of {n}, {wo} of {n}"
        lines.append(f"| {name} | {mm(h, 2)} | {mm(d, 2)} | {mm(y, 3)} | {mm(o, 1)} | {resets} | {wins} |")
    return "\n".join(lines)


def fmt3(v, nd=2):
    return " / ".join(f"{x:.{nd}f}" for x in v)


def table(res):
    m = res["case"]
    c = m["case"]
    cols = res["columns"]
    names = list(cols)
    o0 = m["outage_sow"][0] - m["sow0"]
    o1 = m["outage_sow"][1] - m["sow0"]
    gb = ", ".join(f"{x:+.3f}" for x in m["turnon_gyro_bias_deg_s"])
    ab = ", ".join(f"{x:+.1f}" for x in m["turnon_accel_bias_mg"])
    lines = [
        f"### {m['name']}, {res['variant']}: {c['title']}",
        "",
        f"{m['duration_s']:.0f} s drive, {m['path_length_m'] / 1000:.1f} km, up to {m['max_speed_m_s']:.0f} m/s, IMU {m['imu_rate_hz']:.0f} Hz "
        f"({c['datasheet']}: ARW {c['gyro_arw_deg_rt_h']} deg/sqrt(h), in-run {c['gyro_instab_deg_h']} deg/h; VRW {c['accel_vrw_m_s_rt_h']} m/s/sqrt(h), in-run {c['accel_instab_mg']} mg; "
        f"correlation time {c['corr_s']:.0f} s), turn-on bias gyro {gb} deg/s, accel {ab} mg, {res['variant_desc']}; "
        f"GNSS {c['gnss_hz']:g} Hz, std {'/'.join(f'{x:g}' for x in c['gnss_std_m'])} m N/E/D, outage {o0:.0f}-{o1:.0f} s; seed {c['seed']}.",
        "",
        "| | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
    ]

    def row(label, f):
        lines.append(f"| {label} | " + " | ".join(f(cols[n]) for n in names) + " |")

    row("position RMSE N / E / D [m]", lambda x: fmt3(x["summary"]["pos_rmse_ned_m"]))
    row("velocity RMSE N / E / D [m/s]", lambda x: fmt3(x["summary"]["vel_rmse_ned_m_s"], 3))
    row("attitude RMSE roll / pitch / yaw [deg]", lambda x: fmt3(x["summary"]["att_rmse_rpy_deg"], 3))
    row(f"largest horizontal error in the {o1 - o0:.0f} s outage [m]", lambda x: f"{x['summary']['outage_max_h_m']:.2f}")
    row("resets", lambda x: "none (no reset logic)" if x["resets"] is None else str(x["resets"]))
    row("CPU user+sys [s]", lambda x: f"{x['cpu_s']:.2f}")
    n = cols[names[0]]["summary"]["epochs"]
    lines.append("")
    lines.append(f"Epochs compared: {n} per filter (every IMU line after the first).")
    if "spread" in res:
        lines += ["", spread_table(res)]
    return "\n".join(lines)


def summary_table(results):
    """All cases in one table (the README's)."""
    lines = [
        "| case | filter | position RMSE N / E / D [m] | velocity RMSE N / E / D [m/s] | attitude RMSE roll / pitch / yaw [deg] | outage max horizontal [m] | resets | CPU [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        for name, x in r["columns"].items():
            s = x["summary"]
            lines.append(
                f"| {r['case']['name']}, {r['variant']} | {name} | {fmt3(s['pos_rmse_ned_m'])} | {fmt3(s['vel_rmse_ned_m_s'], 3)} | "
                f"{fmt3(s['att_rmse_rpy_deg'], 3)} | {s['outage_max_h_m']:.1f} | {'-' if x['resets'] is None else x['resets']} | {x['cpu_s']:.2f} |"
            )
    return "\n".join(lines)


def summary_spread_table(results):
    """All cases over the GNSS noise realisations, in one table."""
    lines = [
        "| case | filter | horizontal RMSE [m] | down RMSE [m] | yaw RMSE [deg] | outage max horizontal [m] | resets | better than KF-GINS (horizontal RMSE, outage max) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        if "spread" not in r:
            continue
        k = r["spread"]["KF-GINS"]
        n = len(k)
        for name, rs in r["spread"].items():
            def mean(f):
                return sum(f(x) for x in rs) / n
            wins = "-" if name == "KF-GINS" else (
                f"{sum(x['pos_rmse_h_m'] < q['pos_rmse_h_m'] for x, q in zip(rs, k))}, "
                f"{sum(x['outage_max_h_m'] < q['outage_max_h_m'] for x, q in zip(rs, k))} of {n}"
            )
            resets = "-" if rs[0]["resets"] is None else f"{mean(lambda x: x['resets']):.1f}"
            lines.append(
                f"| {r['case']['name']}, {r['variant']} | {name} | {mean(lambda x: x['pos_rmse_h_m']):.2f} | {mean(lambda x: x['pos_rmse_ned_m'][2]):.2f} | "
                f"{mean(lambda x: x['att_rmse_rpy_deg'][2]):.3f} | {mean(lambda x: x['outage_max_h_m']):.1f} | {resets} | {wins} |"
            )
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, type=Path)
    ap.add_argument("--kf-gins", required=True)
    ap.add_argument("--ours", required=True)
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--case", action="append")
    ap.add_argument("--variant", action="append", choices=sorted(VARIANTS))
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--gnss-seeds", type=int, default=0, help="also run on N more GNSS noise realisations and print the spread")
    ap.add_argument("--markdown", type=Path)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    if a.repeat < 1:
        sys.exit("run_bench: --repeat must be >= 1")
    if a.gnss_seeds < 0:
        sys.exit("run_bench: --gnss-seeds must be >= 0")
    cases = a.case or sorted(p.name for p in a.data.iterdir() if (p / "case.json").is_file())
    if not cases:
        sys.exit(f"run_bench: no case in {a.data} (run gen_data.py first)")
    variants = a.variant or ["blind", "known"]
    results, tables = [], []
    for name in cases:
        d = a.data / name
        if not (d / "case.json").is_file():
            sys.exit(f"run_bench: {d}: no case.json (run gen_data.py --case {name})")
        for v in variants:
            r = bench_case(d, v, a, a.out)
            results.append(r)
            t = table(r)
            tables.append(t)
            print(t + "\n", flush=True)
    st = "### all cases\n\n" + summary_table(results) + "\n"
    if a.gnss_seeds:
        st += f"\n### all cases, mean over {a.gnss_seeds + 1} GNSS noise realisations\n\n" + summary_spread_table(results) + "\n"
    print(st, flush=True)
    if a.markdown:
        a.markdown.write_text("\n\n".join(tables) + "\n\n" + st)
    if a.json:
        a.json.write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main()
