//! Error-state extended Kalman filter: the continuous-time error model, its
//! discretisation, covariance propagation, the scalar Joseph-form update and
//! the closed-loop feedback into the navigation state.
//!
//! Error model (layout and sign conventions in [`crate::ins::state`]; the
//! phi-angle model of Shin 2005 sec. 3.2 / KF-GINS, Groves sec. 14.2.4,
//! re-derived here for the "true = estimate + error" convention):
//!
//! ```text
//! d(dr)/dt  = F_rr dr + dv
//! d(dv)/dt  = F_vr dr + F_vv dv - (f^n x) phi - C dba - C diag(f^b) dsa - C w_a
//! d(phi)/dt = -(J_ie,r + J_en,r) dr - J_en,v dv - (w_in^n x) phi - C dbg - C diag(w^b) dsg - C w_g
//! d(db)/dt  = -db / tau + w_b          (each bias / scale factor, first-order Gauss-Markov)
//! ```
//!
//! (the last row with `tau` for the gz-exact bias model; with the
//! constant + Gauss-Markov model it is `d(db)/dt = w_b`, see [`ProcessModel`]).
//!
//! with `C = C_b^n`, `J_x,y = d(omega_x^n)/d(y)`, and
//! `F_vr = (v x)(2 J_ie,r + J_en,r) + dg/dr` (Coriolis and transport-rate
//! variation, plus the normal-gravity gradient, mainly `dg_D/dr_D = -dg/dh
//! ~ 2 g / R`, which makes the vertical channel diverge as `cosh(sqrt(2g/R) t)`),
//! `F_vv = -((2 w_ie + w_en) x) + (v x) J_en,v`. The horizontal channel's
//! Schuler loop closes through `-J_en,v dv` in the attitude row.
//!
//! Discretisation: `Phi = I + F dt` per IMU interval (or `I + sum F dt` over
//! a propagation period), `P <- Phi P Phi^T + Q`, `Q = G Qc G^T dt` with
//! `Qc` the filter's own noise densities squared and `2 sigma^2 / tau` for the
//! Gauss-Markov states. The product form keeps `P` positive semi-definite;
//! `P` is symmetrised after every step and its diagonal guarded.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use serde::{Deserialize, Serialize};

use crate::config::BiasModel;
use crate::ins::config::FilterImuSpec;
use crate::ins::mechanization::MechTerms;
use crate::ins::state::{ATT, BA, BG, Covariance, ErrorState, ImuErrors, P, SA, SG, V};

/// Smallest variance any state keeps (guards against round-off driving a
/// variance to or below zero).
pub const MIN_VARIANCE: f64 = 1e-30;

/// Continuous-time process model from the filter's IMU spec.
///
/// ## The two bias models
///
/// - [`BiasModel::GzExact`] (gz-sensors): each bias is one first-order
///   Gauss-Markov state, `db/dt = -b/tau + w`, turn-on value included. The
///   estimate and the error decay with `-1/tau` (`decay`), `q = 2 sigma^2 / tau`.
///   Exact for that sensor.
/// - [`BiasModel::ConstantPlusGm`] (a real sensor, KF-GINS's options): the
///   bias is `c + g`, `c` a random constant (the turn-on bias, `init_std`),
///   `g` an in-run Gauss-Markov process (`gm_std`, `tau`). **One state per
///   axis carries the sum; both terms live in its covariance**: the initial
///   variance is `init_std^2 + var(g at the start)`, and the process noise
///   is the in-run part's driving density `q = 2 sigma^2 / tau` with no
///   decay (`decay = 0`: neither the estimate nor the error decays by
///   itself). The in-run increments over an interval `T` have variance
///   `2 sigma^2 (1 - exp(-T/tau))`, which this random walk matches for
///   `T << tau` and bounds from above for longer unaided stretches
///   (conservative, never over-confident). Why not separate states for `c`
///   and `g`: with GPS position (and velocity) only, `c` and `g` are not
///   separately observable (only their sum enters the IMU), so six more
///   states would carry a fully correlated pair at the price of a 21- or
///   27-state covariance for every IMU sample (the propagation is the
///   filter's cost: about twice the work of the 15-state filter). The one
///   thing the split would add, the decay of `g`'s estimate towards zero
///   over `tau`, is what KF-GINS does not model either. Decaying the single
///   state instead (today's gz-exact model) is wrong for a constant: an
///   unobserved 3 deg/s turn-on bias would be "forgotten" over `tau` while
///   it is still there (issue 9's blind replay diverged that way).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcessModel {
    /// Gyro white-noise PSD per axis \[rad^2/s\].
    pub q_gyro: Vector3<f64>,
    /// Accelerometer white-noise PSD per axis \[m^2/s^3\].
    pub q_accel: Vector3<f64>,
    /// `-1/tau` (0 for a random constant) of gyro bias, accel bias, gyro
    /// scale, accel scale, per axis \[1/s\].
    pub decay: [Vector3<f64>; 4],
    /// Driving PSD `2 sigma^2 / tau` of the same four error triads.
    pub q_gm: [Vector3<f64>; 4],
    /// Whether the noise densities are equal on all axes (then `C D C^T = d I`).
    isotropic: bool,
}

impl ProcessModel {
    pub fn new(spec: &FilterImuSpec) -> Self {
        let v = |a: &[f64; 3]| Vector3::new(a[0], a[1], a[2]);
        let decays = spec.bias_model == BiasModel::GzExact;
        let gm = |sigma: &[f64; 3], tau: &[f64; 3]| {
            let mut d = Vector3::zeros();
            let mut q = Vector3::zeros();
            for i in 0..3 {
                if tau[i] > 0.0 {
                    d[i] = if decays { -1.0 / tau[i] } else { 0.0 };
                    q[i] = 2.0 * sigma[i] * sigma[i] / tau[i];
                }
            }
            (d, q)
        };
        let (d0, q0) = gm(&spec.gyro_bias_gm_std, &spec.gyro_bias_tau_s);
        let (d1, q1) = gm(&spec.accel_bias_gm_std, &spec.accel_bias_tau_s);
        let (d2, q2) = gm(&spec.gyro_scale_gm_std, &spec.gyro_scale_tau_s);
        let (d3, q3) = gm(&spec.accel_scale_gm_std, &spec.accel_scale_tau_s);
        let q_gyro = v(&spec.gyro_noise_density).component_mul(&v(&spec.gyro_noise_density));
        let q_accel = v(&spec.accel_noise_density).component_mul(&v(&spec.accel_noise_density));
        let iso = |q: &Vector3<f64>| q.x == q.y && q.y == q.z;
        Self { q_gyro, q_accel, decay: [d0, d1, d2, d3], q_gm: [q0, q1, q2, q3], isotropic: iso(&q_gyro) && iso(&q_accel) }
    }
}

/// `C diag(d) C^T` for a rotation `C`.
#[inline]
fn rotate_diag(c: &Matrix3<f64>, d: &Vector3<f64>, isotropic: bool) -> Matrix3<f64> {
    if isotropic {
        Matrix3::from_diagonal_element(d.x)
    } else {
        let cd = Matrix3::from_columns(&[c.column(0) * d.x, c.column(1) * d.y, c.column(2) * d.z]);
        cd * c.transpose()
    }
}

/// The non-zero 3x3 blocks of `F` (or of `sum F dt`, or of a discrete `Q`),
/// named by (row block, column block).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SystemBlocks {
    pub pp: Matrix3<f64>,
    /// `F_pv` is the identity; kept as a scalar factor (dt when accumulated).
    pub pv: f64,
    pub vp: Matrix3<f64>,
    pub vv: Matrix3<f64>,
    pub vatt: Matrix3<f64>,
    pub vba: Matrix3<f64>,
    pub vsa: Matrix3<f64>,
    pub attp: Matrix3<f64>,
    pub attv: Matrix3<f64>,
    pub attatt: Matrix3<f64>,
    pub attbg: Matrix3<f64>,
    pub attsg: Matrix3<f64>,
    /// Diagonals of the bias and scale-factor rows: BG, BA, SG, SA.
    pub diag: [Vector3<f64>; 4],
}

impl SystemBlocks {
    pub fn zero() -> Self {
        let z = Matrix3::zeros();
        Self { pp: z, pv: 0.0, vp: z, vv: z, vatt: z, vba: z, vsa: z, attp: z, attv: z, attatt: z, attbg: z, attsg: z, diag: [Vector3::zeros(); 4] }
    }

    /// The full `N x N` matrix (15 or 21 states) of these blocks, for checks
    /// and tests against dense products; the filter itself never builds it.
    pub fn to_dense<const N: usize>(&self) -> SMatrix<f64, N, N> {
        let mut f = SMatrix::<f64, N, N>::zeros();
        let mut put = |r: usize, c: usize, m: &Matrix3<f64>| f.fixed_view_mut::<3, 3>(r, c).copy_from(m);
        put(P, P, &self.pp);
        put(P, V, &(Matrix3::identity() * self.pv));
        put(V, P, &self.vp);
        put(V, V, &self.vv);
        put(V, ATT, &self.vatt);
        put(V, BA, &self.vba);
        put(ATT, P, &self.attp);
        put(ATT, V, &self.attv);
        put(ATT, ATT, &self.attatt);
        put(ATT, BG, &self.attbg);
        if N > SA {
            put(V, SA, &self.vsa);
            put(ATT, SG, &self.attsg);
        }
        for (k, b) in [BG, BA, SG, SA].iter().enumerate() {
            if b + 3 <= N {
                put(*b, *b, &Matrix3::from_diagonal(&self.diag[k]));
            }
        }
        f
    }

    /// `self *= s` (e.g. `F` to `F dt`).
    #[inline]
    pub fn scale(&mut self, s: f64) {
        self.pp *= s;
        self.pv *= s;
        self.vp *= s;
        self.vv *= s;
        self.vatt *= s;
        self.vba *= s;
        self.vsa *= s;
        self.attp *= s;
        self.attv *= s;
        self.attatt *= s;
        self.attbg *= s;
        self.attsg *= s;
        for d in self.diag.iter_mut() {
            *d *= s;
        }
    }

    /// `self += other * s`.
    #[inline]
    pub fn add_scaled(&mut self, o: &SystemBlocks, s: f64) {
        self.pp += o.pp * s;
        self.pv += o.pv * s;
        self.vp += o.vp * s;
        self.vv += o.vv * s;
        self.vatt += o.vatt * s;
        self.vba += o.vba * s;
        self.vsa += o.vsa * s;
        self.attp += o.attp * s;
        self.attv += o.attv * s;
        self.attatt += o.attatt * s;
        self.attbg += o.attbg * s;
        self.attsg += o.attsg * s;
        for i in 0..4 {
            self.diag[i] += o.diag[i] * s;
        }
    }
}

#[inline]
fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The continuous-time system matrix `F` at the state `v_ned` with the step's
/// Earth terms and corrected IMU means (see the module doc for the model).
/// `err` supplies the current scale-factor estimates: with the sensor model of
/// [`crate::ins::state`], `d omega = (db_g + diag(omega_hat) ds_g) / (1 + s_hat_g)`
/// per axis (and alike for the accelerometer), so the bias and scale columns
/// carry `1 / (1 + s_hat)` (exactly 1 in the 15-state filter).
pub fn system_matrix(v: &Vector3<f64>, t: &MechTerms, pm: &ProcessModel, err: &ImuErrors) -> SystemBlocks {
    let e = &t.earth;
    let rmh = e.rm + e.h;
    let rnh = e.rn + e.h;
    let (vn, ve, vd) = (v.x, v.y, v.z);
    let tan = e.tan_lat;
    let oie = crate::earth::OMEGA_IE;

    // Position-error kinematics of the curvilinear NED metres (derived from
    // Groves eq. 2.111): d(dr)/dt = dv + F_rr dr. The change of R_N along the
    // meridian (dR_N/dlat = R_N e^2 s c / W^2) adds small e^2 terms to the
    // east row; for the north row the R_M terms cancel.
    let w2 = 1.0 - crate::earth::E2 * e.sin_lat * e.sin_lat;
    let drn = e.rn * crate::earth::E2 * e.sin_lat * e.cos_lat / w2 / rnh;
    let pp = Matrix3::new(
        -vd / rmh,
        0.0,
        vn / rmh,
        ve * tan / rmh - ve * drn / rmh,
        -(vd / rnh + vn * tan / rmh) + drn * vn / rmh,
        ve / rnh,
        0.0,
        0.0,
        0.0,
    );
    // Jacobians of the Earth rate and the transport rate w.r.t. the NED
    // position error (columns N, E, D) and the velocity error.
    let j_ie_r = Matrix3::new(-oie * e.sin_lat / rmh, 0.0, 0.0, 0.0, 0.0, 0.0, -oie * e.cos_lat / rmh, 0.0, 0.0);
    let sec2 = 1.0 / (e.cos_lat * e.cos_lat);
    let j_en_r = Matrix3::new(
        0.0,
        0.0,
        ve / (rnh * rnh),
        0.0,
        0.0,
        -vn / (rmh * rmh),
        -ve * sec2 / (rnh * rmh),
        0.0,
        -ve * tan / (rnh * rnh),
    );
    let j_en_v = Matrix3::new(0.0, 1.0 / rnh, 0.0, -1.0 / rmh, 0.0, 0.0, 0.0, -tan / rnh, 0.0);
    let sv = skew(v);
    let mut vp = sv * (2.0 * j_ie_r + j_en_r);
    // Gravity variation with the position error: dg_D/dr_N from latitude,
    // dg_D/dr_D = -dg/dh (about +2 g / R: the unstable vertical channel), and
    // the north component's height term (Groves eq. 2.140).
    let (dg_dlat, dg_dh) = crate::ins::mechanization::gravity_gradient(e.sin_lat, e.cos_lat, e.h);
    vp[(2, 0)] += dg_dlat / rmh;
    vp[(2, 2)] -= dg_dh;
    vp[(0, 2)] += 8.08e-9 * 2.0 * e.sin_lat * e.cos_lat;
    let vv = -skew(&(2.0 * e.omega_ie_n + e.omega_en_n)) + sv * j_en_v;
    let c = t.c_nb;
    let kg = err.gyro_scale.map(|x| 1.0 / (1.0 + x));
    let ka = err.accel_scale.map(|x| 1.0 / (1.0 + x));
    let c_kg = Matrix3::from_columns(&[c.column(0) * kg.x, c.column(1) * kg.y, c.column(2) * kg.z]);
    let c_ka = Matrix3::from_columns(&[c.column(0) * ka.x, c.column(1) * ka.y, c.column(2) * ka.z]);
    SystemBlocks {
        pp,
        pv: 1.0,
        vp,
        vv,
        vatt: -skew(&t.f_ib_n),
        vba: -c_ka,
        vsa: -Matrix3::from_columns(&[c_ka.column(0) * t.f_ib_b.x, c_ka.column(1) * t.f_ib_b.y, c_ka.column(2) * t.f_ib_b.z]),
        attp: -(j_ie_r + j_en_r),
        attv: -j_en_v,
        attatt: -skew(&e.omega_in_n()),
        attbg: -c_kg,
        attsg: -Matrix3::from_columns(&[c_kg.column(0) * t.omega_ib_b.x, c_kg.column(1) * t.omega_ib_b.y, c_kg.column(2) * t.omega_ib_b.z]),
        diag: pm.decay,
    }
}

/// Discrete process noise accumulated over an interval: full 3x3 blocks for
/// velocity and attitude (the body noise rotated into NED), diagonals for the
/// Gauss-Markov states.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcessNoise {
    pub vv: Matrix3<f64>,
    pub attatt: Matrix3<f64>,
    pub diag: [Vector3<f64>; 4],
}

impl ProcessNoise {
    pub fn zero() -> Self {
        Self { vv: Matrix3::zeros(), attatt: Matrix3::zeros(), diag: [Vector3::zeros(); 4] }
    }
    /// Add the noise of an interval `dt` at attitude `c_nb`.
    #[inline]
    pub fn accumulate(&mut self, c_nb: &Matrix3<f64>, pm: &ProcessModel, dt: f64) {
        self.vv += rotate_diag(c_nb, &pm.q_accel, pm.isotropic) * dt;
        self.attatt += rotate_diag(c_nb, &pm.q_gyro, pm.isotropic) * dt;
        for i in 0..4 {
            self.diag[i] += pm.q_gm[i] * dt;
        }
    }
    /// Add extra white noise of PSDs `q_att_b` (attitude) and `q_vel_b`
    /// (velocity), given per body axis, over `dt` at attitude `c_nb`
    /// (the bridge error of an IMU gap, [`crate::ins::gaps`]).
    pub fn add_body_white(&mut self, c_nb: &Matrix3<f64>, q_att_b: &Vector3<f64>, q_vel_b: &Vector3<f64>, dt: f64) {
        self.attatt += rotate_diag(c_nb, q_att_b, false) * dt;
        self.vv += rotate_diag(c_nb, q_vel_b, false) * dt;
    }
}

/// `out\[r0.., j\] += coef * a\[r0.., k\]` on column-major `N x N` storage.
#[inline(always)]
fn axpy_col<const N: usize>(out: &mut [f64], a: &[f64], j: usize, k: usize, coef: f64, r0: usize) {
    let o = &mut out[j * N + r0..(j + 1) * N];
    let x = &a[k * N + r0..(k + 1) * N];
    for (oi, xi) in o.iter_mut().zip(x.iter()) {
        *oi += coef * xi;
    }
}

/// `out\[r0.., J..J+3\] += a\[r0.., K..K+3\] * M^T`: one fused pass over the rows
/// (each input column read once, each output column written once).
#[inline(always)]
fn block_kernel<const N: usize>(out: &mut [f64], a: &[f64], jb: usize, kb: usize, m: &Matrix3<f64>, r0: usize) {
    let (m00, m01, m02) = (m[(0, 0)], m[(0, 1)], m[(0, 2)]);
    let (m10, m11, m12) = (m[(1, 0)], m[(1, 1)], m[(1, 2)]);
    let (m20, m21, m22) = (m[(2, 0)], m[(2, 1)], m[(2, 2)]);
    let a0 = &a[kb * N + r0..(kb + 1) * N];
    let a1 = &a[(kb + 1) * N + r0..(kb + 2) * N];
    let a2 = &a[(kb + 2) * N + r0..(kb + 3) * N];
    let (o0, rest) = out[jb * N..(jb + 3) * N].split_at_mut(N);
    let (o1, o2) = rest.split_at_mut(N);
    let (o0, o1, o2) = (&mut o0[r0..], &mut o1[r0..], &mut o2[r0..]);
    let n = N - r0;
    let (a0, a1, a2, o0, o1, o2) = (&a0[..n], &a1[..n], &a2[..n], &mut o0[..n], &mut o1[..n], &mut o2[..n]);
    for r in 0..n {
        let (x0, x1, x2) = (a0[r], a1[r], a2[r]);
        o0[r] += m00 * x0 + m01 * x1 + m02 * x2;
        o1[r] += m10 * x0 + m11 * x1 + m12 * x2;
        o2[r] += m20 * x0 + m21 * x1 + m22 * x2;
    }
}

/// `out += a S^T` (so `out = a Phi^T` when `out` starts as a copy of `a`).
/// With `lower`, only rows at or below each output block are computed (the
/// rest is filled from symmetry by the caller).
#[inline(always)]
fn right_mul_phi_t<const N: usize>(out: &mut [f64], a: &[f64], s: &SystemBlocks, lower: bool) {
    let r0 = |jb: usize| if lower { jb } else { 0 };
    block_kernel::<N>(out, a, P, P, &s.pp, r0(P));
    for i in 0..3 {
        axpy_col::<N>(out, a, P + i, V + i, s.pv, r0(P));
    }
    block_kernel::<N>(out, a, V, P, &s.vp, r0(V));
    block_kernel::<N>(out, a, V, V, &s.vv, r0(V));
    block_kernel::<N>(out, a, V, ATT, &s.vatt, r0(V));
    block_kernel::<N>(out, a, V, BA, &s.vba, r0(V));
    block_kernel::<N>(out, a, ATT, P, &s.attp, r0(ATT));
    block_kernel::<N>(out, a, ATT, V, &s.attv, r0(ATT));
    block_kernel::<N>(out, a, ATT, ATT, &s.attatt, r0(ATT));
    block_kernel::<N>(out, a, ATT, BG, &s.attbg, r0(ATT));
    if N > SA {
        block_kernel::<N>(out, a, V, SA, &s.vsa, r0(V));
        block_kernel::<N>(out, a, ATT, SG, &s.attsg, r0(ATT));
    }
    let starts = [BG, BA, SG, SA];
    for (b, d) in starts.iter().zip(s.diag.iter()) {
        if *b + 3 <= N {
            for i in 0..3 {
                if d[i] != 0.0 {
                    axpy_col::<N>(out, a, b + i, b + i, d[i], r0(*b));
                }
            }
        }
    }
}

/// The body of [`propagate_covariance`], inlined into each instruction-set
/// variant. The operation order is fixed and no fused multiply-add is used,
/// so every variant gives bit-identical results.
#[inline(always)]
fn propagate_body<const N: usize>(p: &mut Covariance<N>, s: &SystemBlocks, q: &ProcessNoise) {
    // B = P Phi^T (full).
    let mut b = *p;
    right_mul_phi_t::<N>(b.as_mut_slice(), p.as_slice(), s, false);
    // X = B^T = Phi P; P' = X Phi^T, lower triangle (by blocks) only.
    let x = b.transpose();
    *p = x;
    right_mul_phi_t::<N>(p.as_mut_slice(), x.as_slice(), s, true);
    // Mirror the lower triangle into the upper: exactly symmetric.
    let d = p.as_mut_slice();
    for j in 0..N {
        for i in (j + 1)..N {
            d[i * N + j] = d[j * N + i];
        }
    }
    // Process noise (symmetric blocks).
    for r in 0..3 {
        for c in 0..3 {
            d[(V + c) * N + V + r] += q.vv[(r, c)];
            d[(ATT + c) * N + ATT + r] += q.attatt[(r, c)];
        }
    }
    let starts = [BG, BA, SG, SA];
    for (b, dq) in starts.iter().zip(q.diag.iter()) {
        if *b + 3 <= N {
            for i in 0..3 {
                d[(b + i) * N + b + i] += dq[i];
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn propagate_avx<const N: usize>(p: &mut Covariance<N>, s: &SystemBlocks, q: &ProcessNoise) {
    propagate_body::<N>(p, s, q)
}

fn propagate_generic<const N: usize>(p: &mut Covariance<N>, s: &SystemBlocks, q: &ProcessNoise) {
    propagate_body::<N>(p, s, q)
}

/// What was repaired in the covariance after a step (counted by the caller).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CovRepair {
    /// Diagonal entries raised to [`MIN_VARIANCE`].
    pub floored: u32,
    /// The covariance had a non-finite diagonal entry.
    pub non_finite: bool,
}

/// Symmetrise `P` and floor its diagonal; reports repairs.
pub fn condition<const N: usize>(p: &mut Covariance<N>) -> CovRepair {
    for j in 0..N {
        for i in 0..j {
            let m = 0.5 * (p[(i, j)] + p[(j, i)]);
            p[(i, j)] = m;
            p[(j, i)] = m;
        }
    }
    guard_diagonal(p)
}

/// `P <- Phi P Phi^T + Q` with `Phi = I + S` (S = F dt, or sum of F dt over a
/// propagation period), exploiting the block sparsity of `S`; then guard the
/// diagonal. Two sparse right-multiplications on column-major storage
/// (`B = P Phi^T`, `P' = B^T Phi^T`, the second on the lower triangle only,
/// then mirrored, so `P'` is exactly symmetric), each a dozen fused
/// 3-column passes. Uses AVX when the CPU has it (identical results: no FMA).
pub fn propagate_covariance<const N: usize>(p: &mut Covariance<N>, s: &SystemBlocks, q: &ProcessNoise) -> CovRepair {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU supports AVX (checked just above).
            unsafe { propagate_avx::<N>(p, s, q) };
        } else {
            propagate_generic::<N>(p, s, q);
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    propagate_generic::<N>(p, s, q);
    guard_diagonal(p)
}

/// Floor the diagonal at [`MIN_VARIANCE`] and report non-finite entries.
pub fn guard_diagonal<const N: usize>(p: &mut Covariance<N>) -> CovRepair {
    let mut rep = CovRepair::default();
    for i in 0..N {
        let d = p[(i, i)];
        if !d.is_finite() {
            rep.non_finite = true;
        } else if d < MIN_VARIANCE {
            p[(i, i)] = MIN_VARIANCE;
            rep.floored += 1;
        }
    }
    rep
}

/// Why a scalar update was skipped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UpdateSkip {
    /// The innovation variance `h P h^T + r` was not finite.
    NonFiniteInnovationVariance,
    /// The innovation variance was zero or negative (singular).
    NonPositiveInnovationVariance,
    /// The measurement, its variance or its row was not finite.
    NonFiniteMeasurement,
}

impl std::fmt::Display for UpdateSkip {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            UpdateSkip::NonFiniteInnovationVariance => "innovation variance not finite",
            UpdateSkip::NonPositiveInnovationVariance => "innovation variance <= 0 (singular)",
            UpdateSkip::NonFiniteMeasurement => "measurement not finite",
        })
    }
}

/// One scalar measurement `y = h dx + noise(r)` (y: innovation of the nominal state).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalarMeas<const N: usize> {
    pub h: SVector<f64, N>,
    /// Innovation against the nominal (not yet corrected) state.
    pub y: f64,
    /// Measurement noise variance.
    pub r: f64,
}

/// Innovation variance `h P h^T + r` of a row.
#[inline]
pub fn innovation_variance<const N: usize>(p: &Covariance<N>, h: &SVector<f64, N>, r: f64) -> f64 {
    (p * h).dot(h) + r
}

/// Scalar Joseph-form update (Bucy & Joseph; Groves eq. 3.58):
/// `K = P h / s`, `P <- (I - K h) P (I - K h)^T + K r K^T`, computed exactly
/// as two rank-one products in O(N^2); `dx += K (y - h dx)` for the error
/// state accumulated over the epoch. Returns the innovation variance used.
pub fn scalar_update<const N: usize>(p: &mut Covariance<N>, dx: &mut ErrorState<N>, m: &ScalarMeas<N>) -> Result<f64, UpdateSkip> {
    if !m.y.is_finite() || !m.r.is_finite() || m.r < 0.0 || !m.h.iter().all(|x| x.is_finite()) {
        return Err(UpdateSkip::NonFiniteMeasurement);
    }
    let u = *p * m.h;
    let s = u.dot(&m.h) + m.r;
    if !s.is_finite() {
        return Err(UpdateSkip::NonFiniteInnovationVariance);
    }
    if s <= 0.0 || s <= 1e-12 * m.r.max(MIN_VARIANCE) {
        return Err(UpdateSkip::NonPositiveInnovationVariance);
    }
    let k = u / s;
    let innov = m.y - m.h.dot(dx);
    *dx += k * innov;
    // (I - K h) P = P - K u^T ; then M (I - K h)^T = M - (M h) K^T ; + r K K^T.
    let mut mm: SMatrix<f64, N, N> = *p - k * u.transpose();
    let w = mm * m.h;
    mm -= w * k.transpose();
    mm += (k * k.transpose()) * m.r;
    *p = mm;
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ins::mechanization::EarthTerms;

    fn terms() -> MechTerms {
        let v = Vector3::new(40.0, -25.0, 2.0);
        let c = nalgebra::UnitQuaternion::from_euler_angles(0.1, -0.2, 2.0).to_rotation_matrix().into_inner();
        let f_b = Vector3::new(0.5, -0.3, -9.7);
        MechTerms {
            earth: EarthTerms::new(0.8, 500.0, &v),
            c_nb: c,
            omega_ib_b: Vector3::new(0.01, -0.02, 0.05),
            f_ib_b: f_b,
            f_ib_n: c * f_b,
        }
    }

    fn random_spd<const N: usize>(seed: u64) -> SMatrix<f64, N, N> {
        use rand::Rng;
        let mut rng = crate::rng::stream(seed, 99);
        let a = SMatrix::<f64, N, N>::from_fn(|_, _| rng.random_range(-1.0..1.0));
        a * a.transpose() + SMatrix::<f64, N, N>::identity() * 0.1
    }

    fn check_sparse_matches_dense<const N: usize>() {
        let spec = FilterImuSpec {
            gyro_scale_tau_s: [1000.0; 3],
            gyro_scale_gm_std: [1e-3; 3],
            accel_noise_density: [1e-3, 2e-3, 3e-3],
            ..FilterImuSpec::default()
        };
        let pm = ProcessModel::new(&spec);
        let t = terms();
        let dt = 0.004;
        let mut s = SystemBlocks::zero();
        s.add_scaled(&system_matrix(&Vector3::new(40.0, -25.0, 2.0), &t, &pm, &ImuErrors::default()), dt);
        let mut q = ProcessNoise::zero();
        q.accumulate(&t.c_nb, &pm, dt);
        let p0 = random_spd::<N>(3);
        let mut p = p0;
        propagate_covariance(&mut p, &s, &q);
        let phi = SMatrix::<f64, N, N>::identity() + s.to_dense::<N>();
        let mut expect = phi * p0 * phi.transpose();
        expect.fixed_view_mut::<3, 3>(V, V).add_assign(&q.vv);
        expect.fixed_view_mut::<3, 3>(ATT, ATT).add_assign(&q.attatt);
        for (k, b) in [BG, BA, SG, SA].iter().enumerate() {
            if b + 3 <= N {
                for i in 0..3 {
                    expect[(b + i, b + i)] += q.diag[k][i];
                }
            }
        }
        let err = (p - expect).abs().max();
        assert!(err < 1e-12 * expect.abs().max(), "N={N} err {err}");
        assert_eq!(p, p.transpose());
    }

    use std::ops::AddAssign;

    #[test]
    fn sparse_propagation_equals_dense_product() {
        check_sparse_matches_dense::<15>();
        check_sparse_matches_dense::<21>();
    }

    #[test]
    fn system_matrix_matches_numerical_jacobian_of_the_rates() {
        // The transport-rate Jacobians against finite differences of earth::omega_en_ned.
        use crate::earth::{Geodetic, omega_en_ned, omega_ie_ned, radii};
        let pos = Geodetic::new(0.8, 0.1, 500.0);
        let v = Vector3::new(40.0, -25.0, 2.0);
        let pm = ProcessModel::new(&FilterImuSpec::default());
        let mut t = terms();
        t.earth = EarthTerms::new(pos.lat_rad, pos.h_m, &v);
        let f = system_matrix(&v, &t, &pm, &ImuErrors::default());
        let (rm, _rn) = radii(pos.lat_rad);
        // d(omega_in)/d(r_N): move north by 1 m (true = est + dr, so omega_in(est) - omega_in(true) = -J dr).
        let d = 1.0;
        let p_n = Geodetic::new(pos.lat_rad + d / (rm + pos.h_m), pos.lon_rad, pos.h_m);
        let w = |p: &Geodetic, v: &Vector3<f64>| omega_ie_ned(p.lat_rad) + omega_en_ned(p, v);
        let num_n = (w(&p_n, &v) - w(&pos, &v)) / d;
        assert!((num_n + f.attp.column(0)).norm() < 1e-3 * num_n.norm() + 1e-15, "{num_n} {}", f.attp.column(0));
        let p_d = Geodetic::new(pos.lat_rad, pos.lon_rad, pos.h_m - d);
        let num_d = (w(&p_d, &v) - w(&pos, &v)) / d;
        assert!((num_d + f.attp.column(2)).norm() < 1e-3 * num_d.norm() + 1e-18);
        for k in 0..3 {
            let mut v2 = v;
            v2[k] += d;
            let num = (w(&pos, &v2) - w(&pos, &v)) / d;
            assert!((num + f.attv.column(k)).norm() < 1e-9 * (1.0 + num.norm()));
        }
    }

    #[test]
    fn joseph_update_matches_textbook_and_stays_symmetric() {
        let p0 = random_spd::<15>(5);
        let mut h = SVector::<f64, 15>::zeros();
        h[P] = 1.0;
        h[ATT + 1] = 0.3;
        let m = ScalarMeas { h, y: 0.7, r: 0.04 };
        let mut p = p0;
        let mut dx = SVector::<f64, 15>::zeros();
        let s = scalar_update(&mut p, &mut dx, &m).unwrap();
        let k = p0 * h / s;
        let expect = p0 - k * (p0 * h).transpose();
        assert!((p - expect).abs().max() < 1e-12);
        assert!((dx - k * 0.7).norm() < 1e-14);
        assert!((p - p.transpose()).abs().max() < 1e-12);
    }

    #[test]
    fn singular_innovation_variance_is_skipped_with_reason() {
        // GIVEN a state that is perfectly known in the measured direction and a noiseless measurement
        let mut p = Covariance::<15>::zeros();
        let mut dx = ErrorState::<15>::zeros();
        let mut h = SVector::<f64, 15>::zeros();
        h[P] = 1.0;
        // WHEN it is fused THEN the update is skipped, saying why, and nothing changes
        let r = scalar_update(&mut p, &mut dx, &ScalarMeas { h, y: 1.0, r: 0.0 });
        assert_eq!(r, Err(UpdateSkip::NonPositiveInnovationVariance));
        assert_eq!(p, Covariance::<15>::zeros());
        // AND a non-finite measurement is refused
        p[(0, 0)] = 1.0;
        let r = scalar_update(&mut p, &mut dx, &ScalarMeas { h, y: f64::NAN, r: 1.0 });
        assert_eq!(r, Err(UpdateSkip::NonFiniteMeasurement));
        p[(0, 0)] = f64::INFINITY;
        let r = scalar_update(&mut p, &mut dx, &ScalarMeas { h, y: 1.0, r: 1.0 });
        assert_eq!(r, Err(UpdateSkip::NonFiniteInnovationVariance));
        assert_eq!(dx, ErrorState::<15>::zeros());
    }
}
