//! Test support for the INS tests: a small analytic truth generator, a
//! Gazebo-style noisy IMU and a white-noise GPS, all seeded. These are
//! stand-ins independent of `sim::` so the filter can be tested on its own;
//! the end-to-end tests use the real simulator.
#![allow(dead_code)]

use nalgebra::{UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use ins_gps_sim::config::{ImuModelConfig, NoiseParams};
use ins_gps_sim::earth::{self, Geodetic};
use ins_gps_sim::frames::q_from_euler;
use ins_gps_sim::ins::mechanization::rotvec_from_quat;
use ins_gps_sim::ins::{GpsAidStatus, Ins, InsOutput, NavState};
use ins_gps_sim::sim::engine::{SimEvent, Simulator};
use ins_gps_sim::rng;
use ins_gps_sim::types::{FixStatus, GpsFix, ImuSample, JamState, TimeNs, TruthSource, TruthState};

pub const ORIGIN: Geodetic = Geodetic { lat_rad: 0.827_246_655_910_802_2, lon_rad: 0.149_148_751_838_672_3, h_m: 488.0 };

/// Velocity (NED) and its derivative, and Euler angles and their rates, as
/// functions of time: the kinematics of an analytic test trajectory.
pub trait Kinematics: Send {
    /// (v_ned, a_ned) at t [s].
    fn vel(&self, t: f64) -> (Vector3<f64>, Vector3<f64>);
    /// ((roll, pitch, yaw), their rates) at t.
    fn euler(&self, t: f64) -> (Vector3<f64>, Vector3<f64>);
}

/// A smooth manoeuvring flight: straight and level at `v0` north until
/// `T0_S`, then speed, heading, height, roll and pitch all vary (each as
/// `A (1 - cos(w tau))`, so acceleration and rates start from zero).
pub struct Wavy {
    pub v0: f64,
}

impl Wavy {
    pub const T0_S: f64 = 5.0;
    fn tau(t: f64) -> f64 {
        (t - Self::T0_S).max(0.0)
    }
}

/// `A (1 - cos(w tau))` and its time derivative.
fn wave(a: f64, w: f64, tau: f64) -> (f64, f64) {
    (a * (1.0 - (w * tau).cos()), a * w * (w * tau).sin())
}

impl Kinematics for Wavy {
    fn vel(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let tau = Self::tau(t);
        let (n, dn) = wave(5.0, 0.05, tau);
        let (e, de) = wave(10.0, 0.03, tau);
        let (d, dd) = wave(0.5, 0.1, tau);
        (Vector3::new(self.v0 + n, e, d), Vector3::new(dn, de, dd))
    }
    fn euler(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let tau = Self::tau(t);
        let (v, a) = self.vel(t);
        let yaw = v.y.atan2(v.x);
        let yaw_rate = (v.x * a.y - v.y * a.x) / (v.x * v.x + v.y * v.y);
        let (r, dr) = wave(0.2, 0.07, tau);
        let (p, dp) = wave(0.05, 0.11, tau);
        (Vector3::new(r, p, yaw), Vector3::new(dr, dp, yaw_rate))
    }
}

/// Straight and level at constant NED velocity, heading along it.
pub struct Straight {
    pub v_ned: Vector3<f64>,
}

impl Kinematics for Straight {
    fn vel(&self, _t: f64) -> (Vector3<f64>, Vector3<f64>) {
        (self.v_ned, Vector3::zeros())
    }
    fn euler(&self, _t: f64) -> (Vector3<f64>, Vector3<f64>) {
        (Vector3::new(0.0, 0.0, self.v_ned.y.atan2(self.v_ned.x)), Vector3::zeros())
    }
}

/// A truth source from kinematics: position integrated on the ellipsoid with
/// RK4 (1 ms steps), specific force and angular rate from the WGS-84 NED
/// navigation equations (Groves eqs. 5.46-5.56):
/// `f_ib_b = C_bn (a + (2 w_ie + w_en) x v - g)`, `w_ib_b = w_nb_b + C_bn w_in_n`.
pub struct AnalyticTruth<K: Kinematics> {
    pub k: K,
    t_s: f64,
    pos: Geodetic,
}

impl<K: Kinematics> AnalyticTruth<K> {
    pub fn new(k: K, origin: Geodetic) -> Self {
        Self { k, t_s: 0.0, pos: origin }
    }

    fn rate(&self, pos: &Geodetic, t: f64) -> Vector3<f64> {
        earth::geodetic_rate(pos, &self.k.vel(t).0)
    }

    fn advance(&mut self, t_end: f64) {
        while self.t_s < t_end - 1e-12 {
            let h = (t_end - self.t_s).min(1e-3);
            let t = self.t_s;
            let p = self.pos;
            let add = |p: &Geodetic, d: &Vector3<f64>, s: f64| Geodetic::new(p.lat_rad + d.x * s, p.lon_rad + d.y * s, p.h_m + d.z * s);
            let k1 = self.rate(&p, t);
            let k2 = self.rate(&add(&p, &k1, h / 2.0), t + h / 2.0);
            let k3 = self.rate(&add(&p, &k2, h / 2.0), t + h / 2.0);
            let k4 = self.rate(&add(&p, &k3, h), t + h);
            let d = (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0;
            self.pos = add(&p, &d, h);
            self.t_s += h;
        }
    }
}

impl<K: Kinematics> TruthSource for AnalyticTruth<K> {
    fn state_at(&mut self, t_ns: TimeNs) -> TruthState {
        let t = t_ns as f64 * 1e-9;
        self.advance(t);
        let (v, a) = self.k.vel(t);
        let (e, er) = self.k.euler(t);
        let q_nb = q_from_euler(e.x, e.y, e.z);
        let c_bn = q_nb.inverse();
        let w_ie = earth::omega_ie_ned(self.pos.lat_rad);
        let w_en = earth::omega_en_ned(&self.pos, &v);
        let g = earth::gravity_ned(&self.pos);
        let f_ib_b = c_bn * (a + (2.0 * w_ie + w_en).cross(&v) - g);
        // Euler-rate kinematics (Z-Y-X): w_nb_b.
        let (sr, cr) = e.x.sin_cos();
        let (sp, cp) = e.y.sin_cos();
        let w_nb_b = Vector3::new(er.x - er.z * sp, er.y * cr + er.z * sr * cp, -er.y * sr + er.z * cr * cp);
        let omega_ib_b = w_nb_b + c_bn * (w_ie + w_en);
        TruthState { t_ns, pos: self.pos, v_ned: v, q_nb, omega_ib_b, f_ib_b }
    }
    fn name(&self) -> &str {
        "analytic"
    }
}

/// The error-free IMU sample of a truth state.
pub fn perfect_imu(t: &TruthState) -> ImuSample {
    ImuSample { t_ns: t.t_ns, gyro: t.omega_ib_b, accel: t.f_ib_b }
}

/// Gazebo SDF-style noise per axis (interfaces.md sec. 1): turn-on bias with
/// random sign, Gauss-Markov dynamic bias on the same variable, white noise.
pub struct NoisyImu {
    cfg: ImuModelConfig,
    bias: [f64; 6],
    last_t: Option<TimeNs>,
    rng: ChaCha8Rng,
}

impl NoisyImu {
    pub fn new(cfg: ImuModelConfig, seed: u64) -> Self {
        let mut r = rng::stream(seed, 101);
        let mut bias = [0.0; 6];
        for (i, b) in bias.iter_mut().enumerate() {
            let p = if i < 3 { &cfg.gyro[i] } else { &cfg.accel[i - 3] };
            let n: f64 = StandardNormal.sample(&mut r);
            let mut x = p.bias_mean + p.bias_stddev * n;
            if r.random::<bool>() {
                x = -x;
            }
            *b = x;
        }
        Self { cfg, bias, last_t: None, rng: rng::stream(seed, 102) }
    }

    /// Current total bias (gyro xyz, accel xyz).
    pub fn bias(&self) -> [f64; 6] {
        self.bias
    }

    pub fn sample(&mut self, t: &TruthState) -> ImuSample {
        let dt = self.last_t.map_or(0.0, |l| (t.t_ns - l) as f64 * 1e-9);
        self.last_t = Some(t.t_ns);
        let mut out = [0.0; 6];
        let x = [t.omega_ib_b.x, t.omega_ib_b.y, t.omega_ib_b.z, t.f_ib_b.x, t.f_ib_b.y, t.f_ib_b.z];
        for i in 0..6 {
            let p: NoiseParams = if i < 3 { self.cfg.gyro[i] } else { self.cfg.accel[i - 3] };
            if p.dynamic_bias_stddev > 0.0 && p.dynamic_bias_correlation_time > 0.0 && dt > 0.0 {
                let tau = p.dynamic_bias_correlation_time;
                let sbd = (-p.dynamic_bias_stddev.powi(2) * tau / 2.0 * (-2.0 * dt / tau).exp_m1()).sqrt();
                let n: f64 = StandardNormal.sample(&mut self.rng);
                self.bias[i] = (-dt / tau).exp() * self.bias[i] + sbd * n;
            }
            let n: f64 = StandardNormal.sample(&mut self.rng);
            out[i] = x[i] + self.bias[i] + p.mean + p.stddev * n;
        }
        ImuSample { t_ns: t.t_ns, gyro: Vector3::new(out[0], out[1], out[2]), accel: Vector3::new(out[3], out[4], out[5]) }
    }
}

/// The same SDF block on every axis.
pub fn sdf_imu(gyro: NoiseParams, accel: NoiseParams) -> ImuModelConfig {
    ImuModelConfig { gyro: [gyro; 3], accel: [accel; 3], ..Default::default() }
}

/// A tactical-grade MEMS IMU at `rate` Hz in SDF terms: ARW 0.15 deg/sqrt(h),
/// gyro bias instability ~1 deg/h (GM, tau 300 s), turn-on 3 deg/h; VRW
/// 0.03 m/s/sqrt(h), accel bias ~50 ug (GM, tau 300 s), turn-on 0.2 mg.
pub fn tactical_imu(rate: f64) -> ImuModelConfig {
    let tau = 300.0;
    let arw = 0.15_f64.to_radians() / 60.0; // rad/sqrt(s)
    let vrw = 0.03 / 60.0; // m/s/sqrt(s)
    let gb = 1.0_f64.to_radians() / 3600.0;
    let ab = 50e-6 * earth::G0;
    let g = NoiseParams {
        stddev: arw * rate.sqrt(),
        bias_stddev: 3.0_f64.to_radians() / 3600.0,
        dynamic_bias_stddev: gb / (tau / 2.0_f64).sqrt(),
        dynamic_bias_correlation_time: tau,
        ..Default::default()
    };
    let a = NoiseParams {
        stddev: vrw * rate.sqrt(),
        bias_stddev: 0.2e-3 * earth::G0,
        dynamic_bias_stddev: ab / (tau / 2.0_f64).sqrt(),
        dynamic_bias_correlation_time: tau,
        ..Default::default()
    };
    sdf_imu(g, a)
}

/// White-noise GPS at the antenna (lever arm `l_b`), PX4 SITL defaults.
pub struct WhiteGps {
    pub pos_std: Vector3<f64>,
    pub vel_std: Vector3<f64>,
    pub lever_b: Vector3<f64>,
    pub num_sats: u8,
    rng: ChaCha8Rng,
}

impl WhiteGps {
    pub fn new(seed: u64) -> Self {
        Self {
            pos_std: Vector3::new(0.2, 0.2, 0.5),
            vel_std: Vector3::new(0.06, 0.06, 0.158),
            lever_b: Vector3::zeros(),
            num_sats: 10,
            rng: rng::stream(seed, 103),
        }
    }

    pub fn fix(&mut self, t: &TruthState) -> GpsFix {
        let c = t.q_nb.to_rotation_matrix().into_inner();
        let cl = c * self.lever_b;
        let w_ie = earth::omega_ie_ned(t.pos.lat_rad);
        let v_a = t.v_ned + c * t.omega_ib_b.cross(&self.lever_b) - w_ie.cross(&cl);
        let mut n = || -> f64 { StandardNormal.sample(&mut self.rng) };
        let dp = Vector3::new(n() * self.pos_std.x, n() * self.pos_std.y, n() * self.pos_std.z);
        let dv = Vector3::new(n() * self.vel_std.x, n() * self.vel_std.y, n() * self.vel_std.z);
        GpsFix {
            t_ns: t.t_ns,
            status: FixStatus::Fix,
            pos: t.pos.offset_ned(&(cl + dp)),
            pos_std_ned: self.pos_std,
            v_ned: Some(v_a + dv),
            vel_std_ned: self.vel_std,
            num_sats: self.num_sats,
            jam: JamState::Ok,
        }
    }
}

pub fn no_fix(t_ns: TimeNs) -> GpsFix {
    GpsFix {
        t_ns,
        status: FixStatus::NoFix,
        pos: Geodetic::nan(),
        pos_std_ned: Vector3::repeat(f64::NAN),
        v_ned: None,
        vel_std_ned: Vector3::repeat(f64::NAN),
        num_sats: 0,
        jam: JamState::Denied,
    }
}

/// Errors of a solution against the truth, "true - estimate": position (NED
/// m), velocity (NED m/s), attitude phi with C = Exp(phi) C_hat (rad).
pub fn errors(nav: &NavState, t: &TruthState) -> [Vector3<f64>; 3] {
    let dp = t.pos.ned_from(&nav.pos);
    let dv = t.v_ned - nav.v_ned;
    let phi = rotvec_from_quat(&(t.q_nb * nav.q_nb.inverse()));
    [dp, dv, phi]
}

/// NEES of the position, velocity and attitude errors (3 dof each).
pub fn nees(out: &InsOutput, t: &TruthState) -> [f64; 3] {
    let e = errors(&out.nav, t);
    let covs = [out.cov_pos_ned(), out.cov_vel_ned(), out.cov_att_ned()];
    let mut r = [f64::NAN; 3];
    for k in 0..3 {
        if let Some(ch) = covs[k].cholesky() {
            r[k] = e[k].dot(&ch.solve(&e[k]));
        }
    }
    r
}

/// Heading (yaw) of a truth attitude.
pub fn yaw_of(q: &UnitQuaternion<f64>) -> f64 {
    q.euler_angles().2
}

/// Errors and 1-sigma of position, velocity, attitude.
pub type ErrSigma = ([Vector3<f64>; 3], [Vector3<f64>; 3]);

/// What the GPS does at one epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GpsMode {
    Normal,
    /// No fix (jammed, denied).
    Lost,
    /// A fix offset from the truth by this NED vector [m], otherwise normal.
    Offset(Vector3<f64>),
    /// A degraded "garbage" fix: honest 30 m / 45 m std, 4 satellites, jamming reported.
    Garbage,
}

/// Truth + noisy IMU + GPS + filter, stepped together at `imu_rate` with GPS
/// every `gps_every` IMU samples.
pub struct Harness<T: TruthSource> {
    pub truth: T,
    pub imu: NoisyImu,
    pub gps: WhiteGps,
    pub ins: ins_gps_sim::ins::Ins,
    pub k: u64,
    pub dt_ns: u64,
    pub gps_every: u64,
    pub last_truth: TruthState,
    garbage_rng: ChaCha8Rng,
}

impl<T: TruthSource> Harness<T> {
    pub fn new(mut truth: T, imu: ImuModelConfig, cfg: ins_gps_sim::ins::InsConfig, imu_rate: f64, gps_rate: f64, seed: u64) -> Self {
        let t0 = truth.state_at(0);
        let mut ins = ins_gps_sim::ins::Ins::new(cfg).expect("valid config");
        // Heading from the truth with a drawn error of the configured sigma.
        let mut r = rng::stream(seed, 104);
        let n: f64 = StandardNormal.sample(&mut r);
        ins.set_heading_hint(yaw_of(&t0.q_nb) + n * cfg.init.heading_std_rad);
        Self {
            truth,
            imu: NoisyImu::new(imu, seed),
            gps: WhiteGps::new(seed),
            ins,
            k: 0,
            dt_ns: (1e9 / imu_rate).round() as u64,
            gps_every: (imu_rate / gps_rate).round() as u64,
            last_truth: t0,
            garbage_rng: rng::stream(seed, 105),
        }
    }

    /// One IMU sample (and a GPS epoch when due). Returns true on GPS epochs.
    pub fn step(&mut self, mode: GpsMode) -> bool {
        let t = self.truth.state_at(self.k * self.dt_ns);
        let s = self.imu.sample(&t);
        let _ = self.ins.handle_imu(&s);
        let gps_epoch = self.k % self.gps_every == 0;
        if gps_epoch {
            let fix = match mode {
                GpsMode::Normal => self.gps.fix(&t),
                GpsMode::Lost => no_fix(t.t_ns),
                GpsMode::Offset(d) => {
                    let mut f = self.gps.fix(&t);
                    f.pos = f.pos.offset_ned(&d);
                    f
                }
                GpsMode::Garbage => {
                    let mut f = self.gps.fix(&t);
                    let mut n = || -> f64 { StandardNormal.sample(&mut self.garbage_rng) };
                    let d = Vector3::new(30.0 * n(), 30.0 * n(), 45.0 * n());
                    f.pos = t.pos.offset_ned(&d);
                    f.pos_std_ned = Vector3::new(21.2, 21.2, 45.0);
                    f.v_ned = f.v_ned.map(|v| v + Vector3::new(2.0 * n(), 2.0 * n(), 2.0 * n()));
                    f.vel_std_ned = Vector3::repeat(2.0);
                    f.num_sats = 4;
                    f.jam = JamState::Degraded;
                    f
                }
            };
            self.ins.handle_gps(&fix);
        }
        self.last_truth = t;
        self.k += 1;
        gps_epoch
    }

    /// Run for `secs` seconds, calling `each` after every GPS epoch.
    pub fn run(&mut self, secs: f64, mode: GpsMode, mut each: impl FnMut(&Self)) {
        let n = (secs * 1e9 / self.dt_ns as f64).round() as u64;
        for _ in 0..n {
            if self.step(mode) {
                each(self);
            }
        }
    }

    pub fn t_s(&self) -> f64 {
        self.last_truth.t_ns as f64 * 1e-9
    }

    /// Errors (true - estimate) and 1-sigma of position, velocity, attitude.
    pub fn err_sigma(&self) -> Option<ErrSigma> {
        let out = self.ins.output()?;
        Some((errors(&out.nav, &self.last_truth), out.std_pos_vel_att()))
    }
}

/// Drive `ins` with `sim`'s events up to scenario time `end_ns`, as the node
/// and `montecarlo` do: the heading hint at t = 0 is the true yaw plus one
/// N(0, `init.heading_std_rad`) draw from the seed's `INIT` stream. After
/// each GPS fix `on_gps(ins, truth, status)` runs; returning false stops
/// the run. Returns the truth of the last IMU sample.
pub fn drive_ins(
    sim: &mut Simulator,
    ins: &mut Ins,
    seed: u64,
    end_ns: TimeNs,
    mut on_gps: impl FnMut(&Ins, &TruthState, &GpsAidStatus) -> bool,
) -> Option<TruthState> {
    let z: f64 = StandardNormal.sample(&mut rng::stream(seed, rng::streams::INIT));
    let heading_std = ins.config().init.heading_std_rad;
    let mut last = None;
    while sim.peek_next_time() <= end_ns {
        match sim.step() {
            Ok(SimEvent::Imu { truth, sample }) => {
                if sample.t_ns == 0 {
                    ins.set_heading_hint(yaw_of(&truth.q_nb) + z * heading_std);
                }
                let _ = ins.handle_imu(&sample);
                last = Some(truth);
            }
            Ok(SimEvent::Gps { truth, fix }) => {
                let st = ins.handle_gps(&fix);
                if !on_gps(ins, &truth, &st) {
                    break;
                }
            }
            Err(_) => {}
        }
    }
    last
}
