//! The public facade [`Ins`]: IMU in, GPS in, solution and status out.
//!
//! Flow per IMU sample: validate, build the bias-corrected increment of the
//! interval since the previous sample, strapdown step, accumulate the
//! transition matrix and process noise, propagate the covariance (every
//! sample by default). Per GPS fix: validate and quality-check, align in time
//! (extrapolate the prediction by the velocity), gate, fuse sequentially in
//! Joseph form, feed the error back into the nominal state (closed loop) and
//! zero it; or reset position and velocity as the policy in
//! [`crate::ins::gps_aiding`] says.
//!
//! Nothing here panics on data: every non-finite input is rejected and
//! counted, and a non-finite state (which validated inputs cannot produce)
//! restarts the filter and is counted.

use nalgebra::{Matrix3, SMatrix, UnitQuaternion, Vector3};

use crate::config::BiasModel;
use crate::ins::align::{self, Aligner};
use crate::ins::config::{GpsAidingConfig, ImuSampleModel, InsConfig};
use crate::ins::eskf::{self, ProcessModel, ProcessNoise, ScalarMeas, SystemBlocks};
use crate::ins::gaps::{self, NominalPeriod, RateActivity};
use crate::ins::gps_aiding::{self, AidingTimers, G_HPOS, G_VEL, G_VPOS, Meas3};
use crate::ins::mechanization::{self, ImuIncrement, MechHistory, MechTerms, NavState, RateHistory, quat_from_rotvec};
use crate::ins::realign::{Decision, HeadingEstimate, HeadingMonitor};
use crate::ins::state::{ATT, BA, BG, Covariance, ErrorState, ImuErrors, N15, N21, P, SA, SG, StateSet, V};
use crate::ins::status::{
    ComponentStatus, GpsAidStatus, InsCounters, InsMode, InsOutput, InsStatus, RejectReason, ResetReason,
};
use crate::types::{GpsFix, ImuSample, JamState, TimeNs};

/// Errors of [`Ins`] calls. Inputs that produce one are counted in
/// [`InsStatus::counters`]; the filter stays usable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InsError {
    #[error("invalid INS configuration: {0}")]
    Config(String),
    #[error("IMU sample at t = {t_ns} ns is not finite; rejected")]
    NonFiniteImu { t_ns: TimeNs },
    #[error("IMU sample at t = {t_ns} ns out of range (|gyro| = {gyro_norm:.3e} rad/s, |accel| = {accel_norm:.3e} m/s^2); rejected")]
    ImuOutOfRange { t_ns: TimeNs, gyro_norm: f64, accel_norm: f64 },
    #[error("IMU sample at t = {t_ns} ns is not after the previous one ({prev_ns} ns); rejected")]
    NonMonotonicImu { t_ns: TimeNs, prev_ns: TimeNs },
    #[error("IMU gap of {dt_s:.3} s before t = {t_ns} ns: bridged (straight line between the samples, bridge error added to the covariance)")]
    ImuGapBridged { dt_s: f64, t_ns: TimeNs },
    #[error("IMU gap of {dt_s:.3} s before t = {t_ns} ns exceeds max_imu_gap_s: filter restarted")]
    ImuGapRestart { dt_s: f64, t_ns: TimeNs },
    #[error("non-finite navigation state or covariance after {what}: filter restarted")]
    NumericRestart { what: &'static str },
    #[error("invalid initial state: {0}")]
    InvalidInit(String),
}

/// An explicit initial state (instead of levelling + first fix), e.g. from a
/// KF-GINS options file or the truth. Standard deviations are 1 sigma of the
/// error-state components (NED metres, m/s, rad about the NED axes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitState {
    pub nav: NavState,
    pub pos_std_ned: Vector3<f64>,
    pub vel_std_ned: Vector3<f64>,
    pub att_std_ned: Vector3<f64>,
    /// Initial IMU-error estimates (KF-GINS `initgyrbias` ...; their stds are
    /// the spec's `*_init_std`). The 15-state filter applies the scale
    /// factors as fixed corrections (it does not estimate them).
    pub imu_errors: ImuErrors,
}

#[inline]
fn secs(a: TimeNs, b: TimeNs) -> f64 {
    (a as f64 - b as f64) * 1e-9
}

#[inline]
fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// Variance at time `t` of an IMU error with spread `init` at t = 0: for the
/// gz-exact model one Gauss-Markov state (the initial spread decays, the
/// stationary one builds up); for constant + Gauss-Markov the constant's
/// variance plus the in-run part's, which starts at zero.
fn gm_variance_at(model: BiasModel, init: f64, gm: f64, tau: f64, t: f64) -> f64 {
    if tau > 0.0 {
        let e = (-2.0 * t.max(0.0) / tau).exp();
        match model {
            BiasModel::GzExact => init * init * e + gm * gm * (1.0 - e),
            BiasModel::ConstantPlusGm => init * init + gm * gm * (1.0 - e),
        }
    } else {
        init * init
    }
}

/// The filter of size `N` (15 or 21).
#[derive(Debug, Clone)]
struct Engine<const N: usize> {
    cfg: InsConfig,
    pm: ProcessModel,
    lever_b: Vector3<f64>,
    nav: NavState,
    err: ImuErrors,
    p: Covariance<N>,
    hist: MechHistory,
    prev: Option<ImuSample>,
    /// The sample before `prev`, for the three-point increment (None after a restart or gap).
    prev2: Option<ImuSample>,
    last_terms: Option<MechTerms>,
    omega_b: Vector3<f64>,
    f_b: Vector3<f64>,
    acc_s: SystemBlocks,
    acc_q: ProcessNoise,
    acc_dt: f64,
    initialised: bool,
    /// Levelling windows, gyro integration and the heading hint.
    aligner: Aligner,
    timers: AidingTimers,
    counters: InsCounters,
    reset_counter: u8,
    last_reset_reason: Option<ResetReason>,
    gps_status: GpsAidStatus,
    jam_state: Option<JamState>,
    last_jam_ns: Option<TimeNs>,
    last_skip: Option<eskf::UpdateSkip>,
    /// A non-finite covariance was seen; the filter restarts at the next check.
    cov_fault: bool,
    /// The filter has been initialised before (a later initialisation is a reset).
    ever_initialised: bool,
    /// Nominal IMU period, learned (lost samples: intervals above 1.5 of it).
    nominal: NominalPeriod,
    /// The vehicle's rate activity, for the bridge error of a gap.
    activity: RateActivity,
    /// Extra white noise (attitude, velocity PSDs, body axes) while bridging a gap.
    extra_q: Option<(Vector3<f64>, Vector3<f64>)>,
    /// Heading check from GPS velocity changes.
    head: HeadingMonitor,
    last_gap_s: f64,
}

impl<const N: usize> Engine<N> {
    fn new(cfg: InsConfig) -> Self {
        Self {
            pm: ProcessModel::new(&cfg.imu),
            lever_b: v3(&cfg.gps.lever_arm_b),
            cfg,
            nav: NavState { t_ns: 0, pos: crate::earth::Geodetic::new(0.0, 0.0, 0.0), v_ned: Vector3::zeros(), q_nb: UnitQuaternion::identity() },
            err: ImuErrors::default(),
            p: Covariance::<N>::zeros(),
            hist: MechHistory::default(),
            prev: None,
            prev2: None,
            last_terms: None,
            omega_b: Vector3::zeros(),
            f_b: Vector3::zeros(),
            acc_s: SystemBlocks::zero(),
            acc_q: ProcessNoise::zero(),
            acc_dt: 0.0,
            initialised: false,
            aligner: Aligner::default(),
            timers: AidingTimers::default(),
            counters: InsCounters::default(),
            reset_counter: 0,
            last_reset_reason: None,
            gps_status: GpsAidStatus::default(),
            jam_state: None,
            last_jam_ns: None,
            last_skip: None,
            cov_fault: false,
            ever_initialised: false,
            nominal: NominalPeriod::default(),
            activity: RateActivity::default(),
            extra_q: None,
            head: HeadingMonitor::default(),
            last_gap_s: 0.0,
        }
    }

    /// Back to alignment, keeping counters and the reset counter; the current
    /// heading becomes the hint for the next initialisation.
    fn restart(&mut self) {
        let hint = (self.initialised && self.nav.is_finite()).then(|| crate::frames::euler_from_q(&self.nav.q_nb).2);
        self.initialised = false;
        self.hist.reset();
        self.prev2 = None;
        self.aligner.reset();
        if let Some(yaw) = hint {
            self.aligner.set_hint(yaw);
        }
        self.clear_accumulated();
        self.err = ImuErrors::default();
        self.p = Covariance::<N>::zeros();
        self.timers = AidingTimers::default();
        self.last_terms = None;
        self.cov_fault = false;
        self.extra_q = None;
        self.head = HeadingMonitor::default();
        self.activity.break_continuity();
    }

    // ---------------------------------------------------------------- IMU

    fn handle_imu(&mut self, s: &ImuSample) -> Result<(), InsError> {
        self.counters.imu_samples += 1;
        if !s.is_finite() {
            self.counters.imu_non_finite += 1;
            return Err(InsError::NonFiniteImu { t_ns: s.t_ns });
        }
        let (gn, an) = (s.gyro.norm(), s.accel.norm());
        if gn > self.cfg.max_gyro_rad_s || an > self.cfg.max_accel_m_s2 {
            self.counters.imu_out_of_range += 1;
            return Err(InsError::ImuOutOfRange { t_ns: s.t_ns, gyro_norm: gn, accel_norm: an });
        }
        let Some(prev) = self.prev else {
            self.prev = Some(*s);
            self.aligner.add(s, self.cfg.init.align_time_s);
            self.set_rates(s);
            return Ok(());
        };
        if s.t_ns <= prev.t_ns {
            self.counters.imu_non_monotonic += 1;
            return Err(InsError::NonMonotonicImu { t_ns: s.t_ns, prev_ns: prev.t_ns });
        }
        let dt = secs(s.t_ns, prev.t_ns);
        let older = self.prev2.take();
        self.prev = Some(*s);
        self.prev2 = Some(prev);
        if !self.initialised {
            self.set_rates(s);
            if dt > self.cfg.max_imu_dt_s {
                // Levelling needs a contiguous window: start it again.
                self.counters.imu_gaps += 1;
                self.aligner.reset();
                self.aligner.add(s, self.cfg.init.align_time_s);
                return Err(InsError::ImuGapRestart { dt_s: dt, t_ns: s.t_ns });
            }
            self.aligner.add(s, self.cfg.init.align_time_s);
            if !self.nominal.is_lost(dt) {
                self.nominal.update(dt, self.cfg.max_imu_dt_s);
                self.activity.add(s.t_ns, &s.gyro, &s.accel, &self.pm.q_gyro, &self.pm.q_accel, self.cfg.realign.activity_hold_s);
            } else {
                self.activity.break_continuity();
            }
            return Ok(());
        }
        let mut result = Ok(());
        let lost = self.nominal.is_lost(dt) || dt > self.cfg.max_imu_dt_s;
        if dt > self.cfg.max_imu_dt_s {
            self.counters.imu_gaps += 1;
            if dt > self.cfg.max_imu_gap_s {
                self.counters.gap_restarts += 1;
                self.restart();
                self.aligner.add(s, self.cfg.init.align_time_s);
                self.set_rates(s);
                return Err(InsError::ImuGapRestart { dt_s: dt, t_ns: s.t_ns });
            }
            result = Err(InsError::ImuGapBridged { dt_s: dt, t_ns: s.t_ns });
        }
        if lost {
            self.bridge(&prev, s, dt);
            self.prev2 = None;
        } else {
            self.nominal.update(dt, self.cfg.max_imu_dt_s);
            self.step(older.as_ref(), &prev, s, dt, self.cfg.imu_sample_model);
        }
        self.activity.add(s.t_ns, &s.gyro, &s.accel, &self.pm.q_gyro, &self.pm.q_accel, self.cfg.realign.activity_hold_s);
        if self.cov_fault || !self.nav.is_finite() || !self.err.is_finite() {
            self.counters.numeric_restarts += 1;
            self.restart();
            return Err(InsError::NumericRestart { what: "IMU propagation" });
        }
        result
    }

    /// Bridge a lost interval `prev -> s` of `dt` seconds ([`crate::ins::gaps`]):
    /// the straight line between the two samples over the unobserved stretch,
    /// in sub-steps of at most `max(nominal, 10 ms)`, with the bridge error
    /// as extra white noise on attitude and velocity over it.
    fn bridge(&mut self, prev: &ImuSample, s: &ImuSample, dt: f64) {
        let model = self.cfg.imu_sample_model;
        let nominal = self.nominal.get().unwrap_or(dt).min(dt);
        let t_obs = gaps::unobserved_s(model, dt, nominal);
        self.counters.imu_bridged += 1;
        self.last_gap_s = dt;
        self.hist.reset();
        if t_obs >= self.cfg.realign.gap_s {
            self.counters.long_gaps += 1;
            self.head.armed = true;
        }
        if t_obs >= 0.1 {
            // The strapdown change over a bridge is not a measurement.
            self.head.clear();
        }
        self.activity.break_continuity();
        let span_ns = match model {
            ImuSampleModel::Point => s.t_ns - prev.t_ns,
            ImuSampleModel::IntervalMean => ((t_obs * 1e9).round() as TimeNs).min(s.t_ns - prev.t_ns),
        };
        if span_ns > 0 && t_obs > 0.0 {
            let mut var_w = gaps::bridge_variance(&prev.gyro, &s.gyro, &self.activity.q_w, t_obs);
            if t_obs >= self.cfg.realign.gap_s {
                // A long gap may hide any manoeuvre (module docs of `gaps`):
                // the attitude random-walks by `long_gap_att_std_rad` over it,
                // so the propagation correlates it with the velocity and
                // position errors it makes.
                var_w += Vector3::repeat(self.cfg.realign.long_gap_att_std_rad.powi(2));
            }
            let var_f = gaps::bridge_variance(&prev.accel, &s.accel, &self.activity.q_f, t_obs);
            self.extra_q = Some((var_w / t_obs, var_f / t_obs));
            let n = (t_obs / nominal.max(0.01)).ceil().max(1.0) as TimeNs;
            let lerp = |t_ns: TimeNs, u: f64| ImuSample { t_ns, gyro: prev.gyro + (s.gyro - prev.gyro) * u, accel: prev.accel + (s.accel - prev.accel) * u };
            let mut last = *prev;
            for k in 1..=n {
                let t_k = prev.t_ns + span_ns * k / n;
                let cur = match model {
                    ImuSampleModel::Point => lerp(t_k, k as f64 / n as f64),
                    // An interval mean of the straight line is its mid value.
                    ImuSampleModel::IntervalMean => lerp(t_k, (k as f64 - 0.5) / n as f64),
                };
                self.step(None, &last, &cur, secs(t_k, last.t_ns), model);
                last = cur;
            }
            self.extra_q = None;
            if last.t_ns < s.t_ns {
                self.step(None, &last, s, secs(s.t_ns, last.t_ns), model);
            }
        } else {
            self.step(None, prev, s, dt, model);
        }
        self.hist.reset();
    }

    fn set_rates(&mut self, s: &ImuSample) {
        self.omega_b = self.err.correct_gyro(&s.gyro);
        self.f_b = self.err.correct_accel(&s.accel);
    }

    /// One interval: strapdown, nominal bias decay, F and Q accumulation,
    /// covariance propagation when due.
    #[inline]
    fn step(&mut self, older: Option<&ImuSample>, prev: &ImuSample, cur: &ImuSample, dt: f64, model: ImuSampleModel) {
        let w0 = self.err.correct_gyro(&prev.gyro);
        let f0 = self.err.correct_accel(&prev.accel);
        let w1 = self.err.correct_gyro(&cur.gyro);
        let f1 = self.err.correct_accel(&cur.accel);
        let old = older.map(|o| (self.err.correct_gyro(&o.gyro), self.err.correct_accel(&o.accel), secs(prev.t_ns, o.t_ns)));
        let rh = RateHistory { omega_prev: &w0, f_prev: &f0, older: old.as_ref().map(|(w, f, h)| (w, f, *h)) };
        let inc = ImuIncrement::from_rates(model, &rh, &w1, &f1, dt);
        let (nav_new, terms) = mechanization::strapdown_step(&self.nav, &self.hist, &inc, cur.t_ns);
        mechanization::advance_history(&mut self.hist, &inc, &self.nav.v_ned, &nav_new.v_ned);
        let mut f = eskf::system_matrix(&self.nav.v_ned, &terms, &self.pm, &self.err);
        if self.cfg.cov_predict_period_s <= 0.0 {
            f.scale(dt);
            let mut q = ProcessNoise::zero();
            q.accumulate(&terms.c_nb, &self.pm, dt);
            if let Some((qa, qv)) = &self.extra_q {
                q.add_body_white(&terms.c_nb, qa, qv, dt);
            }
            let rep = eskf::propagate_covariance(&mut self.p, &f, &q);
            self.count_repair(rep);
        } else {
            self.acc_s.add_scaled(&f, dt);
            self.acc_q.accumulate(&terms.c_nb, &self.pm, dt);
            if let Some((qa, qv)) = &self.extra_q {
                self.acc_q.add_body_white(&terms.c_nb, qa, qv, dt);
            }
            self.acc_dt += dt;
            if self.acc_dt + 1e-12 >= self.cfg.cov_predict_period_s {
                self.flush_covariance();
            }
        }
        // The nominal Gauss-Markov errors decay as the model says (exact for
        // the gz-sensors bias, which decays towards zero; the decay is zero
        // for the constant + Gauss-Markov model, ProcessModel).
        let decay = |x: &mut Vector3<f64>, d: &Vector3<f64>| {
            for i in 0..3 {
                x[i] *= 1.0 + d[i] * dt;
            }
        };
        decay(&mut self.err.gyro_bias, &self.pm.decay[0]);
        decay(&mut self.err.accel_bias, &self.pm.decay[1]);
        if N == N21 {
            decay(&mut self.err.gyro_scale, &self.pm.decay[2]);
            decay(&mut self.err.accel_scale, &self.pm.decay[3]);
        }
        self.head.add_ins(&(nav_new.v_ned - self.nav.v_ned), dt);
        self.nav = nav_new;
        self.omega_b = w1;
        self.f_b = f1;
        self.last_terms = Some(terms);
    }

    /// Covariance floor for what the linear error model leaves out when the
    /// attitude and accelerometer-bias errors are both large (issue 9: a
    /// 50 mg turn-on bias levels into a 3 deg tilt that stays unobservable
    /// while the vehicle neither turns nor accelerates).
    ///
    /// The specific-force error in NED is, to second order,
    /// `c = phi x f_n - C dba + 1/2 phi x (phi x f_n) - phi x (C dba)`; the
    /// filter models the first two terms. Levelling ties the horizontal tilt
    /// to the horizontal bias (`g phi_h ~ (C dba)_h`), and then the
    /// second-order terms are (with `f_n = (0, 0, -g)`, `g phi_E = -(C dba)_N`,
    /// `g phi_N = (C dba)_E`; the vertical part of `1/2 phi x (phi x f_n)` is
    /// `g |phi_h|^2 / 2`, that of `-phi x (C dba)` is `-|dba_h|^2 / g`):
    /// - vertical: `-|dba_h|^2 / (2 g)` with `dba_h` the NED-horizontal bias
    ///   error not yet separated from the tilt; for `dba_h ~ N(0, s^2 I)` its
    ///   second moment is `2 s^4 / g^2`;
    /// - horizontal: about `1.5 phi_D dba_h + phi_h dba_D` (heading error
    ///   times horizontal bias, tilt times vertical bias); second moment
    ///   `2.25 P_psi s^2 + P_tilt P_bD`.
    ///
    /// The filter attributes them to the modelled combination `c` (the
    /// vertical bias, the tilt-bias pair), so the variance of each component
    /// of `c` is kept at least at these second moments, by adding variance to
    /// the accelerometer bias along the body axis that maps onto that NED
    /// axis (a positive semi-definite addition, so the covariance stays
    /// valid; the components do not disturb each other because those axes
    /// are orthogonal). For small biases the floors are far below the
    /// filter's own variance and nothing changes.
    fn second_order_floor(&mut self) {
        if !self.initialised {
            return;
        }
        let c = self.nav.q_nb.to_rotation_matrix().into_inner();
        let f_n = c * self.f_b;
        let g = f_n.norm().max(1.0);
        let pba_n = c * self.p.fixed_view::<3, 3>(BA, BA) * c.transpose();
        let s2 = 0.5 * (pba_n[(0, 0)] + pba_n[(1, 1)]).max(0.0);
        let p_psi = self.p[(ATT + 2, ATT + 2)].max(0.0);
        let p_tilt = 0.5 * (self.p[(ATT, ATT)] + self.p[(ATT + 1, ATT + 1)]).max(0.0);
        let p_bd = pba_n[(2, 2)].max(0.0);
        let floor_h = 2.25 * p_psi * s2 + p_tilt * p_bd;
        let floor = [floor_h, floor_h, 2.0 * s2 * s2 / (g * g)];
        // Rows of c = H x: phi block -(f_n x), bias block -C (scale factors aside).
        let sk = crate::frames::skew(&f_n);
        for (i, fl) in floor.iter().enumerate() {
            if !(fl.is_finite() && *fl > 0.0) {
                continue;
            }
            let mut h = nalgebra::SVector::<f64, N>::zeros();
            for k in 0..3 {
                h[ATT + k] = -sk[(i, k)];
                h[BA + k] = -c[(i, k)];
            }
            let var = (self.p * h).dot(&h);
            if var.is_finite() && var < *fl {
                // Add (fl - var) u u^T to the bias block, u = C^T e_i (unit): var(c_i) grows by exactly that.
                let u = c.row(i).transpose();
                let add = (fl - var) * u * u.transpose();
                let mut blk = self.p.fixed_view_mut::<3, 3>(BA, BA);
                blk += add;
                self.counters.second_order_floored += 1;
            }
        }
        // Gyro: the attitude error's rate is `-(I + 1/2 phi x) C dbg` to
        // second order; the filter models `-C dbg`. The second moment of the
        // left-out `1/2 (phi x C dbg)_i` is `1/4 (P_phi_j P_b_k + P_phi_k P_b_j)`
        // (NED axes i, j, k; the bias covariance rotated into NED): a 3 deg/s
        // bias against a 4 deg tilt is a 1e-3 rad/s rate error, far above the
        // gyro noise while the filter converges. Floored as for the
        // accelerometer, along the body axis onto NED axis i.
        let pbg_n = c * self.p.fixed_view::<3, 3>(BG, BG) * c.transpose();
        let pphi = Vector3::new(self.p[(ATT, ATT)], self.p[(ATT + 1, ATT + 1)], self.p[(ATT + 2, ATT + 2)]).map(|x| x.max(0.0));
        let pb = Vector3::new(pbg_n[(0, 0)], pbg_n[(1, 1)], pbg_n[(2, 2)]).map(|x| x.max(0.0));
        for i in 0..3 {
            let (j, k) = ((i + 1) % 3, (i + 2) % 3);
            let fl = 0.25 * (pphi[j] * pb[k] + pphi[k] * pb[j]);
            let var = pbg_n[(i, i)];
            if fl.is_finite() && var.is_finite() && var < fl {
                let u = c.row(i).transpose();
                let add = (fl - var) * u * u.transpose();
                let mut blk = self.p.fixed_view_mut::<3, 3>(BG, BG);
                blk += add;
                self.counters.second_order_floored += 1;
            }
        }
    }

    fn count_repair(&mut self, rep: eskf::CovRepair) {
        self.counters.cov_floored += rep.floored as u64;
        self.cov_fault |= rep.non_finite;
    }

    fn flush_covariance(&mut self) {
        if self.acc_dt > 0.0 {
            let rep = eskf::propagate_covariance(&mut self.p, &self.acc_s, &self.acc_q);
            self.count_repair(rep);
            self.clear_accumulated();
        }
    }

    // ---------------------------------------------------------------- GPS

    fn handle_gps(&mut self, fix: &GpsFix) -> GpsAidStatus {
        self.counters.gps_fixes += 1;
        let mut st = GpsAidStatus { t_ns: fix.t_ns, ..Default::default() };
        self.jam_state = Some(fix.jam);
        if fix.jam != JamState::Ok {
            self.last_jam_ns = Some(fix.t_ns);
        }
        let reject = |st: &mut GpsAidStatus, r: RejectReason| {
            st.fix_reject = Some(r);
            for c in st.pos.iter_mut().chain(st.vel.iter_mut()) {
                c.reject = Some(r);
            }
        };
        match gps_aiding::check_fix(fix, &self.cfg.gps) {
            Ok(()) => {
                // Before initialisation every good velocity feeds the in-motion levelling.
                if !self.initialised && self.cfg.gps.fuse_velocity {
                    if let Some(v) = fix.v_ned {
                        let std = fix.vel_std_ned.map(|s| s.max(self.cfg.gps.vel_noise_floor_m_s));
                        self.aligner.add_gps(fix.t_ns, &v, &std);
                    }
                }
            }
            Err(r) => {
                match r {
                    RejectReason::NoFix => self.counters.gps_no_fix += 1,
                    RejectReason::NonFinite => self.counters.gps_non_finite += 1,
                    RejectReason::OutOfRange => self.counters.gps_out_of_range += 1,
                    _ => self.counters.gps_quality_rejected += 1,
                }
                self.timers.on_quality_fail();
                if let RejectReason::Quality(q) = r {
                    st.quality = Some(gps_aiding::quality_detail(fix, &self.cfg.gps, q));
                }
                reject(&mut st, r);
                self.gps_status = st;
                return st;
            }
        }
        if let Err(r) = self.timers.on_quality_pass(fix.t_ns, &self.cfg.gps) {
            reject(&mut st, r);
            self.gps_status = st;
            return st;
        }
        if !self.initialised {
            if self.initialise(fix) {
                st.initialised = true;
            } else {
                reject(&mut st, RejectReason::NotInitialised);
            }
            self.gps_status = st;
            return st;
        }
        let dt_off = secs(fix.t_ns, self.nav.t_ns);
        if dt_off.abs() > self.cfg.gps.max_time_offset_s {
            self.counters.gps_time_rejected += 1;
            reject(&mut st, RejectReason::TimeOffset);
            self.gps_status = st;
            return st;
        }
        self.flush_covariance();
        self.second_order_floor();
        if self.check_heading(fix, dt_off, &mut st) {
            self.gps_status = st;
            return st;
        }
        self.fuse(fix, dt_off, &mut st);
        if self.cov_fault || !self.nav.is_finite() || !self.err.is_finite() || !self.p.diagonal().iter().all(|x| x.is_finite()) {
            self.counters.numeric_restarts += 1;
            self.restart();
        }
        self.gps_status = st;
        st
    }

    /// Feed the fix's velocity to the heading check ([`crate::ins::realign`])
    /// and realign the heading if it fails. Returns true if it realigned
    /// (position and velocity were then reset to this fix).
    fn check_heading(&mut self, fix: &GpsFix, dt_off: f64, st: &mut GpsAidStatus) -> bool {
        let rc = self.cfg.realign;
        if !rc.heading_check || !self.cfg.gps.fuse_velocity {
            return false;
        }
        let Some(v) = fix.v_ned else { return false };
        let std = fix.vel_std_ned.map(|x| x.max(self.cfg.gps.vel_noise_floor_m_s));
        // What separates the strapdown change from the GPS one besides the
        // GPS noise: tilt error times g, accelerometer bias (both grow with
        // dt), accelerometer white noise (variance grows with dt).
        let g = crate::earth::gravity_ned(&self.nav.pos).norm();
        let d = self.p.diagonal();
        let tilt_var = d[ATT].max(d[ATT + 1]).max(0.0);
        let ba_var = d[BA].max(d[BA + 1]).max(d[BA + 2]).max(0.0);
        let qa = self.pm.q_accel.max();
        self.head.add_gps(fix.t_ns, &v, &std, g * g * tilt_var + ba_var, qa, rc.pair_s, rc.window_s);
        match self.head.check(d[ATT + 2], &rc) {
            Decision::Realign(e) => {
                self.realign_heading(&e, fix, dt_off);
                st.reset = true;
                for c in st.pos.iter_mut().chain(st.vel.iter_mut()) {
                    c.reject = Some(RejectReason::NotUsed);
                }
                true
            }
            Decision::Consistent(_) | Decision::Undecided => false,
        }
    }

    /// Turn the heading by the estimate, give it the estimate's variance
    /// (heading cross-covariances zeroed: the old heading's correlations
    /// belong to a wrong heading), and reset position and velocity to the fix.
    fn realign_heading(&mut self, e: &HeadingEstimate, fix: &GpsFix, dt_off: f64) {
        let dq = quat_from_rotvec(&Vector3::new(0.0, 0.0, e.dpsi));
        self.nav.q_nb = UnitQuaternion::new_normalize((dq * self.nav.q_nb).into_inner());
        let k = ATT + 2;
        for j in 0..N {
            self.p[(k, j)] = 0.0;
            self.p[(j, k)] = 0.0;
        }
        self.p[(k, k)] = e.var.max(eskf::MIN_VARIANCE);
        self.counters.heading_realigns += 1;
        self.head.clear();
        self.head.armed = false;
        let (mp, mv) = self.measurements(fix, dt_off);
        self.reset_to_fix(&mp, mv.as_ref(), ResetReason::HeadingRealigned);
        self.timers.reject_since_ns = [None; 3];
        self.timers.last_hpos_fused_ns = Some(fix.t_ns);
        self.timers.last_usable_ns = Some(fix.t_ns);
        if let Some(prev) = self.prev {
            self.set_rates(&prev);
        }
    }

    fn measurements(&self, fix: &GpsFix, dt_off: f64) -> (Meas3<N>, Option<Meas3<N>>) {
        let c = self.nav.q_nb.to_rotation_matrix().into_inner();
        let g = &self.cfg.gps;
        let pos = gps_aiding::position_measurement::<N>(&self.nav.pos, &self.nav.v_ned, &c, &self.lever_b, fix, dt_off, g.pos_noise_floor_m);
        let vel = match (g.fuse_velocity, fix.v_ned) {
            (true, Some(z)) => {
                let w_ie = crate::earth::omega_ie_ned(self.nav.pos.lat_rad);
                Some(gps_aiding::velocity_measurement::<N>(
                    &self.nav.v_ned,
                    &c,
                    &self.omega_b,
                    &w_ie,
                    &self.lever_b,
                    &z,
                    &fix.vel_std_ned,
                    g.vel_noise_floor_m_s,
                ))
            }
            _ => None,
        };
        (pos, vel)
    }

    /// NIS `y^T S^-1 y` of a 3D measurement with the full a-priori `S`.
    fn nis3(&self, m: &Meas3<N>) -> Option<f64> {
        let mut s = Matrix3::from_diagonal(&m.r);
        let u: [_; 3] = [self.p * m.h[0], self.p * m.h[1], self.p * m.h[2]];
        for i in 0..3 {
            for j in 0..3 {
                s[(i, j)] += m.h[i].dot(&u[j]);
            }
        }
        let chol = s.cholesky()?;
        let x = chol.solve(&m.y);
        let nis = m.y.dot(&x);
        nis.is_finite().then_some(nis)
    }

    fn fuse(&mut self, fix: &GpsFix, dt_off: f64, st: &mut GpsAidStatus) {
        let gate = self.cfg.gps.gate_sigma;
        let (mp, mv) = self.measurements(fix, dt_off);
        // A-priori innovations, variances and test ratios.
        let comp = |m: &Meas3<N>, i: usize, p: &Covariance<N>| {
            let s = eskf::innovation_variance(p, &m.h[i], m.r[i]);
            ComponentStatus { innovation: m.y[i], innovation_variance: s, test_ratio: gps_aiding::test_ratio(m.y[i], s, gate), fused: false, reject: None }
        };
        for i in 0..3 {
            st.pos[i] = comp(&mp, i, &self.p);
            st.vel[i] = match &mv {
                Some(m) => comp(m, i, &self.p),
                None => ComponentStatus { reject: Some(RejectReason::NotUsed), ..Default::default() },
            };
        }
        if !self.cfg.gps.fuse_vertical {
            st.pos[2].reject = Some(RejectReason::NotUsed);
        }
        let ok = |c: &ComponentStatus| c.test_ratio <= 1.0;
        let present = [true, self.cfg.gps.fuse_vertical, mv.is_some()];
        let pass = [ok(&st.pos[0]) && ok(&st.pos[1]), ok(&st.pos[2]), st.vel.iter().all(ok)];
        let nis_pos = self.nis3(&mp);
        let nis_vel = mv.as_ref().and_then(|m| self.nis3(m));

        if let Some(reason) = self.timers.decide(fix.t_ns, present, pass, &self.cfg.gps) {
            self.reset_to_fix(&mp, mv.as_ref(), reason);
            st.reset = true;
            // A gate-triggered reset marks every component as gated; a reset
            // after a long outage marks only those that failed the gate.
            let gated = |g: usize| reason != ResetReason::AidingTimeout || (present[g] && !pass[g]);
            let (hpos, vpos, vel) = (gated(G_HPOS), gated(G_VPOS), gated(G_VEL));
            for (i, c) in st.pos.iter_mut().enumerate() {
                if c.reject.is_none() && if i < 2 { hpos } else { vpos } {
                    c.reject = Some(RejectReason::Gate);
                }
            }
            for c in st.vel.iter_mut() {
                if c.reject.is_none() && vel {
                    c.reject = Some(RejectReason::Gate);
                }
            }
            return;
        }

        let mut dx = ErrorState::<N>::zeros();
        let mut fused_any = false;
        let mut hpos_fused = false;
        let groups: [(usize, &[usize]); 3] = [(G_HPOS, &[0, 1]), (G_VPOS, &[2]), (G_VEL, &[0, 1, 2])];
        for (g, idx) in groups {
            if !present[g] {
                continue;
            }
            let (m, cs) = if g == G_VEL {
                match &mv {
                    Some(m) => (m, &mut st.vel),
                    None => continue,
                }
            } else {
                (&mp, &mut st.pos)
            };
            for &i in idx {
                if !pass[g] {
                    cs[i].reject = Some(RejectReason::Gate);
                    self.counters.gps_gate_rejected += 1;
                    continue;
                }
                match eskf::scalar_update(&mut self.p, &mut dx, &ScalarMeas { h: m.h[i], y: m.y[i], r: m.r[i] }) {
                    Ok(_) => {
                        cs[i].fused = true;
                        fused_any = true;
                        hpos_fused |= g == G_HPOS;
                    }
                    Err(skip) => {
                        cs[i].reject = Some(RejectReason::Numerical(skip));
                        self.counters.updates_skipped += 1;
                        self.last_skip = Some(skip);
                    }
                }
            }
        }
        if st.pos.iter().all(|c| c.fused) {
            st.nis_pos = nis_pos;
        }
        if st.vel.iter().all(|c| c.fused) {
            st.nis_vel = nis_vel;
        }
        if fused_any {
            self.counters.gps_fused += 1;
            self.inject(&dx);
        }
        if hpos_fused {
            self.timers.last_hpos_fused_ns = Some(fix.t_ns);
        }
    }

    /// Closed-loop feedback of the estimated error into the nominal state
    /// (then the error state is zero), with the attitude reset Jacobian
    /// `G = I + 1/2 \[dphi x\]` applied to the covariance (Solà sec. 7.2, for a
    /// global attitude error).
    fn inject(&mut self, dx: &ErrorState<N>) {
        let dp = Vector3::new(dx[P], dx[P + 1], dx[P + 2]);
        let dphi = Vector3::new(dx[ATT], dx[ATT + 1], dx[ATT + 2]);
        self.nav.pos = self.nav.pos.offset_ned(&dp);
        self.nav.v_ned += Vector3::new(dx[V], dx[V + 1], dx[V + 2]);
        self.nav.q_nb = UnitQuaternion::new_normalize((quat_from_rotvec(&dphi) * self.nav.q_nb).into_inner());
        self.head.rotate(dphi.z);
        self.err.gyro_bias += Vector3::new(dx[BG], dx[BG + 1], dx[BG + 2]);
        self.err.accel_bias += Vector3::new(dx[BA], dx[BA + 1], dx[BA + 2]);
        if N == N21 {
            self.err.gyro_scale += Vector3::new(dx[SG], dx[SG + 1], dx[SG + 2]);
            self.err.accel_scale += Vector3::new(dx[SA], dx[SA + 1], dx[SA + 2]);
        }
        // The mechanization history holds corrected increments of the old
        // bias; the change is tiny and only enters the coning/sculling terms.
        let g = Matrix3::identity() + 0.5 * crate::frames::skew(&dphi);
        // Only rows/columns ATT change: P <- G P G^T done densely on those.
        let rows = g * self.p.fixed_rows::<3>(ATT);
        self.p.fixed_rows_mut::<3>(ATT).copy_from(&rows);
        let cols = self.p.fixed_columns::<3>(ATT) * g.transpose();
        self.p.fixed_columns_mut::<3>(ATT).copy_from(&cols);
        let rep = eskf::condition(&mut self.p);
        self.count_repair(rep);
        if let Some(prev) = self.prev {
            self.set_rates(&prev);
        }
    }

    /// Reset position and velocity to the fix (velocity only if the fix has
    /// one), covariance from the fix, cross-covariances zeroed.
    fn reset_to_fix(&mut self, mp: &Meas3<N>, mv: Option<&Meas3<N>>, reason: ResetReason) {
        // Innovations are antenna-based: the state moves by the full innovation.
        self.nav.pos = self.nav.pos.offset_ned(&mp.y);
        let zero_cross = |p: &mut Covariance<N>, start: usize, var: &Vector3<f64>| {
            for i in start..start + 3 {
                for j in 0..N {
                    p[(i, j)] = 0.0;
                    p[(j, i)] = 0.0;
                }
            }
            for i in 0..3 {
                p[(start + i, start + i)] = var[i];
            }
        };
        zero_cross(&mut self.p, P, &mp.r);
        if let Some(m) = mv {
            self.nav.v_ned += m.y;
            zero_cross(&mut self.p, V, &m.r);
        }
        // `reset_counter` (PX4) steps on every discontinuity; `counters.resets`
        // counts the aiding policy's resets, a heading realignment is counted
        // in `counters.heading_realigns` instead.
        self.reset_counter = self.reset_counter.wrapping_add(1);
        if reason != ResetReason::HeadingRealigned {
            self.counters.resets += 1;
        }
        self.last_reset_reason = Some(reason);
        self.hist.reset();
        if reason != ResetReason::HeadingRealigned {
            // Position and velocity jumped; the heading that let them drift
            // off is suspect: check it at the next manoeuvre.
            self.head.armed = true;
        }
        if reason == ResetReason::PersistentRejection {
            // The gate failed for seconds: the covariance did not describe
            // the error. Position and velocity got the fix's; the heading
            // (which a reset cannot observe) gets at least the initial
            // heading uncertainty back, so that GPS can correct it.
            let k = ATT + 2;
            let floor = self.cfg.init.heading_std_rad.powi(2);
            if self.p[(k, k)] < floor {
                self.p[(k, k)] = floor;
                self.counters.heading_inflations += 1;
            }
        }
    }

    /// Bookkeeping common to both initialisations: a re-initialisation is a
    /// state discontinuity and counts as a reset (PX4 `reset_counter`).
    /// Forget the transition and noise accumulated since the last covariance
    /// propagation (decimated propagation, `cov_predict_period_s`).
    fn clear_accumulated(&mut self) {
        self.acc_s = SystemBlocks::zero();
        self.acc_q = ProcessNoise::zero();
        self.acc_dt = 0.0;
    }

    /// Start (or restart) the filter from the initial covariance `p`.
    fn start_with_covariance(&mut self, mut p: Covariance<N>) {
        eskf::condition(&mut p);
        self.p = p;
        self.clear_accumulated();
        self.mark_initialised();
    }

    fn mark_initialised(&mut self) {
        if self.ever_initialised {
            self.reset_counter = self.reset_counter.wrapping_add(1);
            self.counters.resets += 1;
            self.last_reset_reason = Some(ResetReason::Reinitialised);
        }
        self.ever_initialised = true;
        self.initialised = true;
    }

    fn initialise_explicit(&mut self, init: &InitState) -> Result<(), InsError> {
        let stds = [init.pos_std_ned, init.vel_std_ned, init.att_std_ned];
        if !init.nav.is_finite() || stds.iter().any(|v| !v.iter().all(|x| x.is_finite() && *x >= 0.0)) {
            return Err(InsError::InvalidInit("state and standard deviations must be finite, stds >= 0".into()));
        }
        let e = &init.imu_errors;
        if !e.is_finite() || e.gyro_scale.iter().chain(e.accel_scale.iter()).any(|s| *s <= -0.5 || *s >= 0.5) {
            return Err(InsError::InvalidInit("initial IMU errors must be finite, scale factors within +-50 %".into()));
        }
        self.nav = init.nav;
        self.nav.q_nb = UnitQuaternion::new_normalize(init.nav.q_nb.into_inner());
        self.err = init.imu_errors;
        self.hist.reset();
        self.prev2 = None;
        let mut p = Covariance::<N>::zeros();
        for (b, v) in [(P, &init.pos_std_ned), (V, &init.vel_std_ned), (ATT, &init.att_std_ned)] {
            for i in 0..3 {
                p[(b + i, b + i)] = v[i] * v[i];
            }
        }
        self.init_imu_error_covariance(&mut p, init.nav.t_ns);
        self.start_with_covariance(p);
        self.cov_fault = false;
        if let Some(prev) = self.prev {
            self.set_rates(&prev);
        }
        self.timers = AidingTimers { last_hpos_fused_ns: Some(init.nav.t_ns), ..Default::default() };
        Ok(())
    }

    /// Bias and scale-factor variances at time `t_ns`: the spec's switch-on
    /// spread propagated by its Gauss-Markov model (sensor switched on at t = 0).
    fn init_imu_error_covariance(&self, p: &mut Covariance<N>, t_ns: TimeNs) {
        let spec = &self.cfg.imu;
        let t0_s = t_ns as f64 * 1e-9;
        let gm_block = |p: &mut Covariance<N>, start: usize, init: &[f64; 3], gm: &[f64; 3], tau: &[f64; 3]| {
            for i in 0..3 {
                p[(start + i, start + i)] = gm_variance_at(spec.bias_model, init[i], gm[i], tau[i], t0_s).max(eskf::MIN_VARIANCE);
            }
        };
        gm_block(p, BG, &spec.gyro_bias_init_std, &spec.gyro_bias_gm_std, &spec.gyro_bias_tau_s);
        gm_block(p, BA, &spec.accel_bias_init_std, &spec.accel_bias_gm_std, &spec.accel_bias_tau_s);
        if N == N21 {
            gm_block(p, SG, &spec.gyro_scale_init_std, &spec.gyro_scale_gm_std, &spec.gyro_scale_tau_s);
            gm_block(p, SA, &spec.accel_scale_init_std, &spec.accel_scale_gm_std, &spec.accel_scale_tau_s);
        }
    }

    /// Initialise from a good fix after levelling. Returns false if not yet aligned.
    ///
    /// Levelling (see [`crate::ins::align`]): `C_n_b0 m = r` with `m` the mean
    /// specific force of the last complete window in its first body frame and
    /// `r = a_n + (2 w_ie + w_en) x v - g_n`. Which `a_n`:
    /// - the GPS velocity slope over the window when the window had at least
    ///   2 GPS velocities and the vehicle was seen to move: turned by more
    ///   than [`align::STILL_ROTATION_RAD`], a horizontal speed above
    ///   [`align::still_speed_m_s`], or a slope significant at 99.9 % (chi-square,
    ///   2 dof, 13.8). Its covariance enters the tilt (`sigma_a / g` per axis,
    ///   0.33 deg with 0.06 m/s fixes at 10 Hz over 1 s);
    /// - zero otherwise (a vehicle at rest: today's static levelling, whose
    ///   error is the accelerometer's, ~1e-6 rad for the x500 IMU; using the
    ///   noisy slope there would claim and make a tilt error 3000 times larger);
    /// - without GPS velocity: zero, and if the IMU shows motion (turned, or
    ///   `||m| - g|` above what bias and noise explain) the horizontal
    ///   acceleration a level turn would need, `a^2 = |m|^2 - g^2`, is added
    ///   as variance `a^2 / g^2` per tilt axis (honest for level turns and
    ///   accelerations, which is what a vehicle that cannot be levelled at rest
    ///   is most likely doing; a rough bound otherwise).
    fn initialise(&mut self, fix: &GpsFix) -> bool {
        let Some(mean) = self.aligner.mean() else { return false };
        let Some(prev) = self.prev else { return false };
        let t0 = prev.t_ns;
        let q_a_now = self.aligner.attitude();
        let (yaw, q_a_bh, t_hint) = self.aligner.hint().unwrap_or((self.cfg.init.heading_rad, q_a_now, t0));
        let use_vel = self.cfg.gps.fuse_velocity;
        let v = fix.v_ned.filter(|_| use_vel).unwrap_or_else(Vector3::zeros);
        let w_ie = crate::earth::omega_ie_ned(fix.pos.lat_rad);
        let w_en = crate::earth::omega_en_ned(&fix.pos, &v);
        let g_n = crate::earth::gravity_ned(&fix.pos);
        let g = g_n.norm();
        let cor = (2.0 * w_ie + w_en).cross(&v);
        let spec = &self.cfg.imu;
        let t_win = mean.duration_s.max(1e-3);
        // Per-axis variance of the window's mean specific force from white noise.
        let noise_var = v3(&spec.accel_noise_density).norm_squared() / 3.0 / t_win;
        let rotated = mean.rotation_rad > align::STILL_ROTATION_RAD;
        // The gyro bias 1 sigma at t0 (prior), per axis.
        let t_s = t0 as f64 * 1e-9;
        let sigma_bg_prior = Vector3::from_fn(|i, _| {
            gm_variance_at(spec.bias_model, spec.gyro_bias_init_std[i], spec.gyro_bias_gm_std[i], spec.gyro_bias_tau_s[i], t_s).sqrt()
        });
        let mut a_n = Vector3::zeros();
        let mut a_var = Vector3::zeros();
        let mut motion_var = 0.0;
        let mut gps_still = false;
        match mean.gps.slope().filter(|_| use_vel) {
            Some((a, var)) => {
                let chi2: f64 = (0..2).map(|i| if var[i] > 0.0 { a[i] * a[i] / var[i] } else { 0.0 }).sum();
                let gps_moving = mean.gps.max_speed_h > align::still_speed_m_s(mean.gps.max_std_h) || chi2 > 13.8155;
                gps_still = !gps_moving;
                if rotated || gps_moving {
                    a_n = a;
                    a_var = var;
                }
            }
            None => {
                let bias = v3(&spec.accel_bias_init_std).norm() + v3(&spec.accel_bias_gm_std).norm();
                let f_tol = 0.05 + 3.0 * (bias + noise_var.sqrt());
                if rotated || (mean.f_b0.norm() - g).abs() > f_tol {
                    motion_var = (mean.f_b0.norm_squared() - g * g).max(0.0) / (g * g);
                }
            }
        }
        // At rest with a large gyro bias (issue 9: consumer MEMS, up to
        // 3 deg/s): the gyro "turns" the window by the bias, more than
        // STILL_ROTATION_RAD, while the GPS sees a still vehicle. When the
        // window's mean rate is what the bias explains (per axis against the
        // prior bias sigma plus the Earth rate: chi-square, 3 dof, 99.9 %,
        // 16.27), the body is taken as not turning: level with the raw mean
        // specific force, no gyro carry (its error would be the bias times
        // the span). A vehicle turning on the spot during the window at a
        // rate the bias could explain cannot be told from a bias by GPS and
        // accelerometers; it is taken as a bias (a hover yaw of 15 deg/s is
        // not, with a 3 deg/s bias sigma).
        let rate_chi2: f64 = (0..3).map(|i| mean.omega_b[i].powi(2) / (sigma_bg_prior[i].powi(2) + crate::earth::OMEGA_IE.powi(2))).sum();
        let rest_raw = gps_still && rotated && rate_chi2 <= 16.27;
        let at_rest = gps_still && (!rotated || rest_raw) && rate_chi2 <= 16.27;
        if rest_raw {
            a_n = Vector3::zeros();
            a_var = Vector3::zeros();
        }
        let r = a_n + cor - g_n;
        let hint_in_window = t_hint >= mean.t_start_ns;
        let (f_level, q_b0_bh, carry) = if rest_raw {
            // The hint's body is the window's if it was given in it or after (no rotation at rest).
            let q_b0_bh = if hint_in_window { UnitQuaternion::identity() } else { mean.q_a_b0.inverse() * q_a_bh };
            (mean.f_b, q_b0_bh, UnitQuaternion::identity())
        } else {
            (mean.f_b0, mean.q_a_b0.inverse() * q_a_bh, mean.q_a_b0.inverse() * q_a_now)
        };
        let Some(q_n_b0) = align::solve_attitude(&f_level, &r, yaw, &q_b0_bh) else { return false };
        // C_n_b0 refers to NED at the window's mean time: turn it to t0.
        let w_in = w_ie + w_en;
        let turn = UnitQuaternion::from_scaled_axis(-w_in * secs(t0, mean.t_mean_ns));
        let q = UnitQuaternion::new_normalize((turn * q_n_b0 * carry).into_inner());
        if !q.coords.iter().all(|x| x.is_finite()) {
            return false;
        }
        let c = q.to_rotation_matrix().into_inner();
        let c_n_b0 = q_n_b0.to_rotation_matrix().into_inner();
        let cl = c * self.lever_b;
        let dt_off = secs(t0, fix.t_ns);
        let pos = fix.pos.offset_ned(&(-cl + v * dt_off));
        self.nav = NavState { t_ns: t0, pos, v_ned: v, q_nb: q };
        self.err = ImuErrors::default();
        self.hist.reset();

        // Initial covariance.
        let mut p = Covariance::<N>::zeros();
        self.init_imu_error_covariance(&mut p, t0);
        // Levelling: phi = J (mean(C_n_b) db_a [+ mean(C_n_b diag f) ds_a] + noise - da_n) (see align.rs).
        let jt = align::tilt_jacobian(&r);
        let (mean_c, mean_cf) = if rest_raw { (Matrix3::identity(), Matrix3::from_diagonal(&mean.f_b)) } else { (mean.mean_c, mean.mean_cf) };
        let mut j = SMatrix::<f64, 3, N>::zeros();
        j.fixed_view_mut::<3, 3>(0, BA).copy_from(&(jt * c_n_b0 * mean_c));
        if N == N21 {
            j.fixed_view_mut::<3, 3>(0, SA).copy_from(&(jt * c_n_b0 * mean_cf));
        }
        let p_att_err = j * p * j.transpose();
        let cross = j * p; // cov(phi, x)
        for r in 0..3 {
            for k in 0..N {
                p[(ATT + r, k)] = cross[(r, k)];
                p[(k, ATT + r)] = cross[(r, k)];
            }
        }
        // Gyro integration over the window and the carry to t0 (bounds,
        // align::gyro_tilt_variance); none when levelled at rest from the raw
        // mean (no gyro integration used; the hint's carry only if it was
        // given before the window).
        let sigma_bg = sigma_bg_prior.max();
        let arw = v3(&spec.gyro_noise_density).norm() / 3f64.sqrt();
        let gyro_var = if rest_raw { 0.0 } else { align::gyro_tilt_variance(sigma_bg, arw, t_win, secs(t0, mean.t_end_ns)) };
        let hint_var = if rest_raw && hint_in_window {
            0.0
        } else if rest_raw {
            align::gyro_tilt_variance(sigma_bg, arw, 0.0, secs(mean.t_start_ns, t_hint).abs())
        } else {
            align::gyro_tilt_variance(sigma_bg, arw, 0.0, secs(t0, t_hint).abs())
        };
        let mut p_att = p_att_err
            + jt * Matrix3::from_diagonal(&(Vector3::repeat(noise_var) + a_var)) * jt.transpose();
        let tilt_var = gyro_var + motion_var + self.cfg.init.tilt_extra_std_rad.powi(2);
        p_att[(0, 0)] += tilt_var;
        p_att[(1, 1)] += tilt_var;
        // The heading error is a rotation about r (the solution keeps C m = r):
        // phi = dpsi r / r_D, so a banked or accelerating start correlates it
        // with the tilt (2 deg of heading in a 2 m/s^2 turn is 0.4 deg of tilt).
        let k_head = if r.z.abs() > 1.0 { r / r.z } else { Vector3::z() };
        p_att += k_head * k_head.transpose() * (self.cfg.init.heading_std_rad.powi(2) + hint_var);
        p.fixed_view_mut::<3, 3>(ATT, ATT).copy_from(&p_att);
        // Position of the IMU = antenna - C l: dr = (C l x) phi + fix noise.
        let sk = crate::frames::skew(&cl);
        let r_pos = fix.pos_std_ned.map(|s| s.max(self.cfg.gps.pos_noise_floor_m).powi(2));
        let p_att_full = p.fixed_rows::<3>(ATT).into_owned(); // 3 x N
        let p_pos_x = sk * p_att_full;
        for r in 0..3 {
            for k in 0..N {
                p[(P + r, k)] = p_pos_x[(r, k)];
                p[(k, P + r)] = p_pos_x[(r, k)];
            }
        }
        let p_pp = sk * p_att * sk.transpose() + Matrix3::from_diagonal(&r_pos);
        p.fixed_view_mut::<3, 3>(P, P).copy_from(&p_pp);
        let v_var = match fix.v_ned.filter(|_| use_vel) {
            Some(_) => fix.vel_std_ned.map(|s| s.max(self.cfg.gps.vel_noise_floor_m_s).powi(2)),
            None => Vector3::repeat(self.cfg.init.vel_std_no_gps_m_s.powi(2)),
        };
        for i in 0..3 {
            p[(V + i, V + i)] = v_var[i];
        }
        if at_rest {
            self.calibrate_gyro_at_rest(&mut p, &mean, &c, &w_ie, t_win);
        }
        self.start_with_covariance(p);
        self.aligner.clear_hint();
        self.timers.last_hpos_fused_ns = Some(fix.t_ns);
        self.timers.last_usable_ns = Some(fix.t_ns);
        self.timers.reject_since_ns = [None; 3];
        self.set_rates(&prev);
        true
    }

    /// Gyro bias from a window at rest: the mean rate, `m = b + C^T w_ie +
    /// noise` (`C = C_b^n`), measures the bias. Fused with the prior (zero
    /// mean, the spec's variance `P_bg`) as one Kalman update per axis:
    /// `b_hat = k (m - C^T w_ie)`, `k = P / (P + R)`, `P <- P R / (P + R)`, with `R` the
    /// white noise over the window (`N^2 / T`) plus the Earth rate's
    /// projection error from the attitude's uncertainty (`|w_ie|^2` times
    /// the attitude variance, a bound). For a small-bias IMU `k` is tiny and
    /// nothing changes; for a consumer MEMS with a 3 deg/s turn-on bias it
    /// is what makes the heading usable before the vehicle moves (a
    /// vertical-axis bias is not observable from GPS at rest).
    fn calibrate_gyro_at_rest(&mut self, p: &mut Covariance<N>, mean: &align::AlignMean, c_nb: &Matrix3<f64>, w_ie: &Vector3<f64>, t_win: f64) {
        let m = mean.omega_b - c_nb.transpose() * w_ie;
        if !m.iter().all(|x| x.is_finite()) {
            return;
        }
        let att_var = (0..3).map(|i| p[(ATT + i, ATT + i)]).sum::<f64>();
        let proj_var = w_ie.norm_squared() * att_var;
        let spec = &self.cfg.imu;
        for i in 0..3 {
            let pv = p[(BG + i, BG + i)];
            let r = spec.gyro_noise_density[i].powi(2) / t_win + proj_var;
            if !(pv > 0.0 && r > 0.0 && pv.is_finite() && r.is_finite()) {
                continue;
            }
            let k = pv / (pv + r);
            self.err.gyro_bias[i] = k * m[i];
            // The bias error is uncorrelated with the rest of the initial
            // state (nothing else used the gyro mean); the row is scaled by
            // (1 - k), which keeps P positive semi-definite.
            for j in 0..N {
                if j != BG + i {
                    let x = p[(BG + i, j)] * (1.0 - k);
                    p[(BG + i, j)] = x;
                    p[(j, BG + i)] = x;
                }
            }
            p[(BG + i, BG + i)] = pv * r / (pv + r);
        }
    }

    // ---------------------------------------------------------------- outputs

    fn dr_flags(&self) -> (bool, bool, Option<f64>) {
        if !self.initialised {
            return (false, false, None);
        }
        let since = self.timers.since_hpos_fused_s(self.nav.t_ns).map(|s| s.max(0.0));
        let s = since.unwrap_or(f64::INFINITY);
        (s > self.cfg.gps.dead_reckoning_timeout_s, s <= self.cfg.gps.noaid_timeout_s, since)
    }

    fn output(&self) -> Option<InsOutput> {
        if !self.initialised {
            return None;
        }
        let (dr, valid, _) = self.dr_flags();
        Some(InsOutput {
            nav: self.nav,
            cov_pva: self.p.fixed_view::<9, 9>(0, 0).into_owned(),
            omega_ib_b: self.omega_b,
            f_ib_b: self.f_b,
            imu_errors: self.err,
            reset_counter: self.reset_counter,
            hpos_valid: valid,
            dead_reckoning: dr,
        })
    }

    fn status(&self) -> InsStatus {
        let (dr, valid, since) = self.dr_flags();
        let mode = if self.initialised {
            if dr { InsMode::DeadReckoning } else { InsMode::Aided }
        } else if self.aligner.mean().is_some() {
            InsMode::WaitingForGps
        } else {
            InsMode::Aligning
        };
        let d = self.p.diagonal();
        let sd = |i: usize| Vector3::new(d[i].max(0.0).sqrt(), d[i + 1].max(0.0).sqrt(), d[i + 2].max(0.0).sqrt());
        InsStatus {
            t_ns: self.prev.map_or(0, |p| p.t_ns),
            mode,
            initialised: self.initialised,
            dead_reckoning: dr,
            hpos_valid: valid,
            jam_state: self.jam_state,
            last_jam_t_ns: self.last_jam_ns,
            reset_counter: self.reset_counter,
            last_reset_reason: self.last_reset_reason,
            gps: self.gps_status,
            time_since_gps_fused_s: since,
            pos_std_ned: sd(P),
            vel_std_ned: sd(V),
            att_std_ned: sd(ATT),
            imu_errors: self.err,
            counters: self.counters,
            last_update_skip: self.last_skip,
            last_imu_gap_s: self.last_gap_s,
            heading_check_armed: self.head.armed,
        }
    }

    fn covariance_dyn(&self) -> nalgebra::DMatrix<f64> {
        nalgebra::DMatrix::from_iterator(N, N, self.p.iter().copied())
    }
}

#[derive(Debug, Clone)]
enum Inner {
    S15(Box<Engine<N15>>),
    S21(Box<Engine<N21>>),
}

macro_rules! dispatch {
    ($self:expr, $e:ident => $body:expr) => {
        match $self {
            Inner::S15($e) => $body,
            Inner::S21($e) => $body,
        }
    };
}

/// The INS/GPS navigation filter (15 or 21 error states).
#[derive(Debug, Clone)]
pub struct Ins {
    inner: Inner,
}

impl Ins {
    /// A filter with this configuration (validated; resolve the IMU spec from
    /// the simulator first with [`InsConfig::resolved`] if wanted).
    pub fn new(cfg: InsConfig) -> Result<Ins, InsError> {
        cfg.validate().map_err(InsError::Config)?;
        let inner = match cfg.states {
            StateSet::Fifteen => Inner::S15(Box::new(Engine::new(cfg))),
            StateSet::TwentyOne => Inner::S21(Box::new(Engine::new(cfg))),
        };
        Ok(Ins { inner })
    }

    /// Feed one IMU sample (samples must come in increasing time).
    pub fn handle_imu(&mut self, s: &ImuSample) -> Result<(), InsError> {
        dispatch!(&mut self.inner, e => e.handle_imu(s))
    }

    /// Feed one GPS epoch; returns what was done with it (also in `status().gps`).
    pub fn handle_gps(&mut self, fix: &GpsFix) -> GpsAidStatus {
        dispatch!(&mut self.inner, e => e.handle_gps(fix))
    }

    /// Heading \[rad\] of the vehicle now (at the last IMU sample fed, or at
    /// the next one if none has been) to use at the next initialisation
    /// instead of `init.heading_rad` (e.g. the truth plus a drawn error); its
    /// 1-sigma is `init.heading_std_rad`. The filter carries it to the
    /// initialisation time with its gyro (a vehicle that turns between the
    /// hint and the start keeps the hint's meaning); the carry's gyro error is
    /// added to the heading variance. An IMU gap before initialisation
    /// re-anchors the hint to the sample after the gap.
    pub fn set_heading_hint(&mut self, yaw_rad: f64) {
        if yaw_rad.is_finite() {
            dispatch!(&mut self.inner, e => e.aligner.set_hint(yaw_rad))
        }
    }

    /// Initialise explicitly (no levelling, no fix needed), at the time of the
    /// last IMU sample given (or before the first one). Bias and scale-factor
    /// estimates start at `init.imu_errors` with the spec's uncertainty.
    pub fn initialise(&mut self, init: &InitState) -> Result<(), InsError> {
        dispatch!(&mut self.inner, e => e.initialise_explicit(init))
    }

    /// The solution with covariances; `None` until initialised. With
    /// `cov_predict_period_s > 0` the covariance may lag the state by up to
    /// that period.
    pub fn output(&self) -> Option<InsOutput> {
        dispatch!(&self.inner, e => e.output())
    }

    pub fn status(&self) -> InsStatus {
        dispatch!(&self.inner, e => e.status())
    }

    /// The full error-state covariance (N x N, layout of [`crate::ins::state`]).
    pub fn covariance(&self) -> nalgebra::DMatrix<f64> {
        dispatch!(&self.inner, e => e.covariance_dyn())
    }

    /// The navigation state (also before initialisation, when it is meaningless).
    pub fn nav(&self) -> NavState {
        dispatch!(&self.inner, e => e.nav)
    }

    pub fn config(&self) -> &InsConfig {
        dispatch!(&self.inner, e => &e.cfg)
    }

    /// Change the GPS-aiding settings while running (gate, quality checks,
    /// which groups are fused, timeouts); they take effect at the next fix
    /// (the timers keep running, measured against the new timeouts). The
    /// lever arm keeps its start-up value. `Err` (and nothing changes) if
    /// the result does not validate.
    pub fn set_gps_aiding(&mut self, gps: &GpsAidingConfig) -> Result<(), InsError> {
        let mut c = *self.config();
        let lever = c.gps.lever_arm_b;
        c.gps = *gps;
        c.gps.lever_arm_b = lever;
        c.validate().map_err(InsError::Config)?;
        dispatch!(&mut self.inner, e => e.cfg.gps = c.gps);
        Ok(())
    }

    pub fn is_initialised(&self) -> bool {
        dispatch!(&self.inner, e => e.initialised)
    }

    /// Number of error states (15 or 21).
    pub fn num_states(&self) -> usize {
        match self.inner {
            Inner::S15(_) => N15,
            Inner::S21(_) => N21,
        }
    }
}
