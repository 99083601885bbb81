//! `simulate`: run a scenario through the sensor simulator and write it in
//! the KF-GINS text formats ([`super::kfgins`]), for `replay` or for other
//! filters (KF-GINS itself reads these files).
//!
//! Outputs in `--out` (default `./ins_gps_sim_out/simulate/`):
//!
//! - `imu.txt`: `t dtheta_x dtheta_y dtheta_z dvel_x dvel_y dvel_z`, one line
//!   per IMU sample. The simulator samples the rates at instants; the
//!   increment of the interval `(t_{k-1}, t_k]` is the integral of the
//!   quadratic through the samples at `t_{k-2}, t_{k-1}, t_k` (third-order
//!   Adams-Moulton, exactly the quadrature the navigation filter applies to
//!   point samples, [`crate::ins::mechanization::ImuIncrement::from_rates`]),
//!   the trapezoid for the first interval. The first line (t = 0) has no
//!   interval before it and carries `rate * 1/rate_hz`; KF-GINS and `replay`
//!   use it only as the starting sample.
//! - `gnss.txt`: `t lat lon h std_n std_e std_d`, one line per fix (antenna
//!   position; the receiver's reported std). A jammed-denied epoch has no
//!   fix and no line; a degraded fix is written with its (large) std.
//! - `truth.nav`: `week sow lat lon h vn ve vd roll pitch yaw` of the IMU at
//!   every `--truth-every`-th IMU epoch (yaw in [0, 360) deg).
//! - `options.yaml`: the KF-GINS options: the file names, the true initial
//!   state at t = 0 with stds ([`INIT_POS_STD_M`] ...), the IMU noise the
//!   filter should assume (the simulated IMU's, as
//!   [`crate::ins::FilterImuSpec::from_sim`] derives it), the lever arm.
//!
//! Precision and time convention: see [`super::kfgins`] (week 2300, sow =
//! `--gps-sow` + t by default 0 + t).

use std::path::{Path, PathBuf};

use clap::Args;
use nalgebra::Vector3;

use super::common::{check_range, parse_jam, run_overrides, CliError, CommonArgs};
use super::kfgins::{self, GnssLine, GpsEpoch, ImuLine, LineWriter, NavLine, Options};
use super::progress::{cancelled, Progress};
use super::table::{num, Table};
use crate::config::{JamWindow, SimConfig};
use crate::ins::mechanization::{ImuIncrement, RateHistory};
use crate::ins::{FilterImuSpec, ImuSampleModel};
use crate::sim::engine::{SimEvent, Simulator};
use crate::types::{ns_to_s, s_to_ns, FixStatus, ImuSample, TruthState};

/// Initial-state stds written to the options file (the state itself is the
/// truth): position N, E, D [m].
pub const INIT_POS_STD_M: [f64; 3] = [0.05, 0.05, 0.1];
/// Velocity N, E, D [m/s].
pub const INIT_VEL_STD_M_S: [f64; 3] = [0.02, 0.02, 0.02];
/// Roll, pitch, yaw [deg].
pub const INIT_ATT_STD_DEG: [f64; 3] = [0.05, 0.05, 0.2];

/// Parse a 3-vector `x,y,z`.
pub fn parse_vec3(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s.split(',').map(|p| p.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|_| format!("'{s}': expected three numbers x,y,z"))?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|a| a.is_finite()) => Ok([*x, *y, *z]),
        _ => Err(format!("'{s}': expected three finite numbers x,y,z")),
    }
}

/// Options of `simulate`.
#[derive(Args, Debug, Clone)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub common: CommonArgs,
    /// Built-in scenario (stationary, straight_cruise, drone_flight, circle).
    #[arg(long, value_name = "NAME")]
    pub scenario: Option<String>,
    /// Duration [s].
    #[arg(long, default_value_t = 600.0, value_name = "S")]
    pub duration: f64,
    /// IMU rate [Hz] (default: the configuration's, 250).
    #[arg(long = "imu-rate", value_name = "HZ")]
    pub imu_rate: Option<f64>,
    /// GPS rate [Hz] (default: the configuration's, 10).
    #[arg(long = "gps-rate", value_name = "HZ")]
    pub gps_rate: Option<f64>,
    /// GPS jamming window START:END[:denied|degraded] in seconds; may repeat.
    #[arg(long = "jam", value_name = "START:END[:MODE]", value_parser = parse_jam)]
    pub jam: Vec<JamWindow>,
    /// GPS antenna position from the IMU, body FRD, x,y,z [m].
    #[arg(long = "lever-arm", value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub lever_arm: Option<[f64; 3]>,
    /// GPS week of scenario time 0.
    #[arg(long = "gps-week", default_value_t = kfgins::DEFAULT_WEEK, value_name = "WEEK")]
    pub gps_week: u32,
    /// GPS seconds of week of scenario time 0.
    #[arg(long = "gps-sow", default_value_t = 0.0, value_name = "S")]
    pub gps_sow: f64,
    /// Write the truth at every N-th IMU epoch.
    #[arg(long = "truth-every", default_value_t = 1, value_name = "N")]
    pub truth_every: u64,
}

/// Everything that defines a simulated data set.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulateSetup {
    pub cfg: SimConfig,
    pub duration_s: f64,
    pub lever_arm_b: Vector3<f64>,
    pub epoch: GpsEpoch,
    pub truth_every: u64,
}

impl SimulateSetup {
    /// From the command line (validated).
    pub fn from_args(a: &SimulateArgs) -> Result<Self, CliError> {
        check_range("--duration", a.duration, 0.01, 7.0 * 86_400.0)?;
        check_range("--gps-sow", a.gps_sow, 0.0, kfgins::SECONDS_PER_WEEK)?;
        if a.gps_sow + a.duration >= kfgins::SECONDS_PER_WEEK {
            return Err(CliError::Usage(format!(
                "--gps-sow {} + --duration {} s crosses the end of the GPS week (604800 s): KF-GINS's time is seconds of week",
                a.gps_sow, a.duration
            )));
        }
        if a.truth_every == 0 {
            return Err(CliError::Usage("--truth-every must be >= 1".into()));
        }
        let forced = run_overrides(a.scenario.as_deref(), a.imu_rate, a.gps_rate);
        let mut cfg = a.common.config(&[], &forced)?;
        cfg.jam_windows.extend(a.jam.iter().copied());
        crate::sim::engine::validate(&cfg)?;
        let l = a.lever_arm.unwrap_or([0.0; 3]);
        check_range("--lever-arm", l.iter().fold(0.0f64, |m, x| m.max(x.abs())), 0.0, 100.0)?;
        Ok(Self { cfg, duration_s: a.duration, lever_arm_b: Vector3::from(l), epoch: GpsEpoch { week0: a.gps_week, sow0: a.gps_sow }, truth_every: a.truth_every })
    }
}

/// Receives the lines as they are produced.
pub trait Sink {
    fn imu(&mut self, l: &ImuLine) -> Result<(), CliError>;
    fn gnss(&mut self, l: &GnssLine) -> Result<(), CliError>;
    fn truth(&mut self, l: &NavLine) -> Result<(), CliError>;
}

/// Collects everything in memory (tests, small runs).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Collect {
    pub imu: Vec<ImuLine>,
    pub gnss: Vec<GnssLine>,
    pub truth: Vec<NavLine>,
}

impl Sink for Collect {
    fn imu(&mut self, l: &ImuLine) -> Result<(), CliError> {
        self.imu.push(*l);
        Ok(())
    }
    fn gnss(&mut self, l: &GnssLine) -> Result<(), CliError> {
        self.gnss.push(*l);
        Ok(())
    }
    fn truth(&mut self, l: &NavLine) -> Result<(), CliError> {
        self.truth.push(*l);
        Ok(())
    }
}

/// What a simulation produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Generated {
    /// Truth at the first IMU epoch (t = 0).
    pub first_truth: TruthState,
    pub imu_lines: u64,
    pub gnss_lines: u64,
    /// GPS epochs without a fix (jammed, denied).
    pub gnss_no_fix: u64,
    /// Fixes written while jammed in degraded mode.
    pub gnss_degraded: u64,
    pub truth_lines: u64,
    /// Samples the simulator dropped (non-finite).
    pub dropped: u64,
}

/// The nav line of a truth state at scenario time `t_s` (yaw in [0, 360) deg).
pub fn truth_line(epoch: &GpsEpoch, t_s: f64, truth: &TruthState) -> NavLine {
    let (week, sow) = epoch.week_sow(t_s);
    let (r, p, y) = crate::frames::euler_from_q(&truth.q_nb);
    NavLine { week, sow, pos: truth.pos, v_ned: truth.v_ned, rpy: Vector3::new(r, p, y.rem_euclid(std::f64::consts::TAU)) }
}

/// The increment line for sample `cur` given the two before it (see the
/// module documentation).
pub fn increment_line(epoch: &GpsEpoch, older: Option<&ImuSample>, prev: Option<&ImuSample>, cur: &ImuSample, nominal_dt_s: f64) -> ImuLine {
    let t_s = epoch.sow(ns_to_s(cur.t_ns));
    let inc = match prev {
        None => ImuIncrement { dt_s: nominal_dt_s, dtheta_b: cur.gyro * nominal_dt_s, dvel_b: cur.accel * nominal_dt_s },
        Some(p) => {
            let dt = (cur.t_ns - p.t_ns) as f64 * 1e-9;
            let old = older.map(|o| (&o.gyro, &o.accel, (p.t_ns - o.t_ns) as f64 * 1e-9));
            let hist = RateHistory { omega_prev: &p.gyro, f_prev: &p.accel, older: old };
            ImuIncrement::from_rates(ImuSampleModel::Point, &hist, &cur.gyro, &cur.accel, dt)
        }
    };
    ImuLine { t_s, dtheta_b: inc.dtheta_b, dvel_b: inc.dvel_b }
}

/// Run the simulation for `setup`, handing every line to `sink`.
pub fn generate(setup: &SimulateSetup, sink: &mut dyn Sink, progress: Option<&Progress>) -> Result<Generated, CliError> {
    let mut sim = Simulator::new(setup.cfg.clone())?;
    sim.set_gps_lever_arm(setup.lever_arm_b).map_err(|e| CliError::Usage(format!("--lever-arm: {e}")))?;
    let end_ns = s_to_ns(setup.duration_s);
    let nominal_dt = 1.0 / setup.cfg.imu_rate_hz;
    let (mut older, mut prev): (Option<ImuSample>, Option<ImuSample>) = (None, None);
    let mut first_truth: Option<TruthState> = None;
    let mut g = Generated { first_truth: TruthState { t_ns: 0, pos: crate::earth::Geodetic::nan(), v_ned: Vector3::zeros(), q_nb: nalgebra::UnitQuaternion::identity(), omega_ib_b: Vector3::zeros(), f_ib_b: Vector3::zeros() }, imu_lines: 0, gnss_lines: 0, gnss_no_fix: 0, gnss_degraded: 0, truth_lines: 0, dropped: 0 };
    let mut steps = 0u64;
    let mut imu_k = 0u64;
    while sim.peek_next_time() <= end_ns {
        steps += 1;
        if steps % 8192 == 0 {
            if cancelled() {
                return Err(CliError::Interrupted);
            }
            if let Some(p) = progress {
                p.inc(8192);
            }
        }
        match sim.step() {
            Ok(SimEvent::Imu { truth, sample }) => {
                first_truth.get_or_insert(truth);
                sink.imu(&increment_line(&setup.epoch, older.as_ref(), prev.as_ref(), &sample, nominal_dt))?;
                g.imu_lines += 1;
                if imu_k % setup.truth_every == 0 {
                    sink.truth(&truth_line(&setup.epoch, ns_to_s(sample.t_ns), &truth))?;
                    g.truth_lines += 1;
                }
                imu_k += 1;
                older = prev;
                prev = Some(sample);
            }
            Ok(SimEvent::Gps { fix, .. }) => {
                if fix.status != FixStatus::Fix || !fix.pos.is_finite() {
                    g.gnss_no_fix += 1;
                    continue;
                }
                if fix.jam != crate::types::JamState::Ok {
                    g.gnss_degraded += 1;
                }
                sink.gnss(&GnssLine { t_s: setup.epoch.sow(ns_to_s(fix.t_ns)), pos: fix.pos, std_ned: fix.pos_std_ned, vel: None })?;
                g.gnss_lines += 1;
            }
            Err(_) => g.dropped += 1,
        }
    }
    if let Some(p) = progress {
        p.inc(steps % 8192);
    }
    g.first_truth = first_truth.ok_or_else(|| CliError::Run("the simulation produced no IMU sample".into()))?;
    Ok(g)
}

/// The options file for a simulated data set: file names, the true initial
/// state with [`INIT_POS_STD_M`] etc., the simulated IMU's noise as the
/// filter models it, the lever arm.
pub fn options_for(setup: &SimulateSetup, first_truth: &TruthState, imu: &Path, gnss: &Path, truth: &Path) -> Options {
    let (r, p, y) = crate::frames::euler_from_q(&first_truth.q_nb);
    // What a reader of the file gets: KF-GINS's options are constant +
    // Gauss-Markov whatever the simulated sensor's model. The scale-factor
    // stds are the unit's actual errors (0 when it has none, so that a
    // 15-state replay, which cannot estimate them, accepts the file).
    let mut spec = FilterImuSpec { bias_model: crate::config::BiasModel::ConstantPlusGm, ..FilterImuSpec::from_sim(&setup.cfg.imu, setup.cfg.imu_rate_hz) };
    spec.gyro_scale_init_std = setup.cfg.imu.gyro_errors.scale_factor.map(f64::abs);
    spec.accel_scale_init_std = setup.cfg.imu.accel_errors.scale_factor.map(f64::abs);
    Options {
        imu_path: Some(imu.to_path_buf()),
        gnss_path: Some(gnss.to_path_buf()),
        truth_path: Some(truth.to_path_buf()),
        imu_columns: 7,
        imu_rate_hz: setup.cfg.imu_rate_hz,
        start_s: setup.epoch.sow(0.0),
        end_s: None,
        week: setup.epoch.week0,
        init_pos: first_truth.pos,
        init_v_ned: first_truth.v_ned,
        init_rpy: Vector3::new(r, p, y.rem_euclid(std::f64::consts::TAU)),
        init_pos_std_ned: Vector3::from(INIT_POS_STD_M),
        init_vel_std_ned: Vector3::from(INIT_VEL_STD_M_S),
        init_att_std: Vector3::from(INIT_ATT_STD_DEG.map(f64::to_radians)),
        imu: spec,
        init_imu_errors: Default::default(),
        scale_std_keys: Vec::new(),
        lever_arm_b: setup.lever_arm_b,
    }
}

/// Writes the three data files.
struct FileSink {
    imu: LineWriter,
    gnss: LineWriter,
    truth: LineWriter,
}

impl Sink for FileSink {
    fn imu(&mut self, l: &ImuLine) -> Result<(), CliError> {
        self.imu.imu(l)
    }
    fn gnss(&mut self, l: &GnssLine) -> Result<(), CliError> {
        self.gnss.gnss(l)
    }
    fn truth(&mut self, l: &NavLine) -> Result<(), CliError> {
        self.truth.nav(l)
    }
}

/// File names inside the output directory.
pub const IMU_FILE: &str = "imu.txt";
pub const GNSS_FILE: &str = "gnss.txt";
pub const TRUTH_FILE: &str = "truth.nav";
pub const OPTIONS_FILE: &str = "options.yaml";

/// What `simulate` wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulateReport {
    pub setup: SimulateSetup,
    pub generated: Generated,
    pub files: Vec<PathBuf>,
}

/// Simulate `setup` into `dir`.
pub fn write_dataset(setup: &SimulateSetup, dir: &Path, progress: Option<&Progress>) -> Result<SimulateReport, CliError> {
    std::fs::create_dir_all(dir).map_err(|e| CliError::io(dir, e))?;
    let (pi, pg, pt, po) = (dir.join(IMU_FILE), dir.join(GNSS_FILE), dir.join(TRUTH_FILE), dir.join(OPTIONS_FILE));
    let mut sink = FileSink { imu: LineWriter::create(&pi)?, gnss: LineWriter::create(&pg)?, truth: LineWriter::create(&pt)? };
    let generated = generate(setup, &mut sink, progress)?;
    sink.imu.finish()?;
    sink.gnss.finish()?;
    sink.truth.finish()?;
    // Paths relative to the options file (replay resolves them from there).
    let opts = options_for(setup, &generated.first_truth, Path::new(IMU_FILE), Path::new(GNSS_FILE), Path::new(TRUTH_FILE));
    let c = &setup.cfg;
    let source = if !c.imu_source.sdf.is_empty() { format!("SDF {}", c.imu_source.sdf) } else { format!("preset {}", c.imu_source.preset) };
    let jams: Vec<String> = c.jam_windows.iter().map(|w| format!("{}-{} s {:?}", w.start_s, w.end_s, w.mode)).collect();
    let header = vec![
        "KF-GINS options written by ins_gps_sim simulate".to_string(),
        format!("scenario {}, {} s, seed {}, IMU {} at {} Hz, GPS {} Hz", c.scenario, setup.duration_s, c.seed, source, c.imu_rate_hz, c.gps_rate_hz),
        format!("jamming windows: {}", if jams.is_empty() { "none".into() } else { jams.join(", ") }),
        format!("scenario t = 0 is GPS week {} sow {}; initial state = the truth at t = 0", setup.epoch.week0, setup.epoch.sow0),
    ];
    std::fs::write(&po, opts.to_yaml(&header)).map_err(|e| CliError::io(&po, e))?;
    Ok(SimulateReport { setup: setup.clone(), generated, files: vec![pi, pg, pt, po] })
}

/// Run `simulate`: write the files, print a summary.
pub fn run(args: &SimulateArgs) -> Result<SimulateReport, CliError> {
    let setup = SimulateSetup::from_args(args)?;
    let dir = args.common.out_dir("simulate")?;
    let total = (setup.duration_s * (setup.cfg.imu_rate_hz + setup.cfg.gps_rate_hz)) as u64;
    let progress = Progress::new("simulate", "samples", total, !args.common.quiet);
    let rep = write_dataset(&setup, &dir, Some(&progress))?;
    progress.finish();
    let g = &rep.generated;
    let c = &setup.cfg;
    let mut t = Table::new(
        format!("simulate: {} {} s, seed {}, IMU {} Hz, GPS {} Hz, GPS week {} sow {} at t = 0", c.scenario, num(setup.duration_s), c.seed, num(c.imu_rate_hz), num(c.gps_rate_hz), setup.epoch.week0, setup.epoch.sow0),
        &["file", "lines", "content"],
    );
    t.row(vec![IMU_FILE.into(), g.imu_lines.to_string(), "t dtheta_xyz [rad] dvel_xyz [m/s], body FRD".into()]);
    t.row(vec![GNSS_FILE.into(), g.gnss_lines.to_string(), format!("t lat lon [deg] h [m] std_ned [m]; {} epochs without fix, {} degraded", g.gnss_no_fix, g.gnss_degraded)]);
    t.row(vec![TRUTH_FILE.into(), g.truth_lines.to_string(), "week sow lat lon h vn ve vd roll pitch yaw (deg, m, m/s)".into()]);
    t.row(vec![OPTIONS_FILE.into(), "-".into(), "KF-GINS options: initial state (truth), IMU noise, lever arm".into()]);
    if g.dropped > 0 {
        t.note(format!("{} non-finite samples were dropped by the simulator", g.dropped));
    }
    t.note("precision: time 1 ns, increments 17 significant digits, lat/lon 1e-12 deg, h 1e-8 m, velocity 1e-9 m/s, angles 1e-10 deg");
    super::common::say(&t.render());
    super::common::say_wrote(&rep.files);
    super::common::say(&format!("replay with: ins_gps_sim replay {}", dir.join(OPTIONS_FILE).display()));
    Ok(rep)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::JamMode;

    #[test]
    fn parses_jam_windows_and_vectors() {
        assert_eq!(parse_jam("120:180").unwrap(), JamWindow { start_s: 120.0, end_s: 180.0, mode: JamMode::Denied });
        assert_eq!(parse_jam("1.5:2:degraded").unwrap().mode, JamMode::Degraded);
        for bad in ["1", "2:1", "a:3", "1:2:loud", "1:2:3:4", "-1:2"] {
            assert!(parse_jam(bad).is_err(), "{bad}");
        }
        assert_eq!(parse_vec3("0.1,-0.2, 0.3").unwrap(), [0.1, -0.2, 0.3]);
        assert!(parse_vec3("1,2").is_err() && parse_vec3("1,2,nan").is_err());
    }
}
