//! Overlapping Allan deviation of a rate record (IEEE Std 952-1997 annex C,
//! IEEE Std 1293-2018; Riley, *Handbook of Frequency Stability Analysis*,
//! NIST SP 1065, section 5.2.4) and the graphical noise-term fits of Analysis of MEMS IMU Errors Impact on UAV Positioning Accuracy's
//! Figure 7.
//!
//! ## Definition
//!
//! For `n` samples `y_i` of a rate (rad/s, m/s^2) at interval `tau0 = 1/rate`,
//! with the integrated record ("phase") `x_k = tau0 * sum_{i<k} y_i`,
//! `k = 0..=n`, the overlapping Allan variance at `tau = m tau0` is
//!
//! ```text
//! sigma^2(tau) = 1 / (2 tau^2 (n + 1 - 2m)) * sum_{k=0}^{n-2m} (x_{k+2m} - 2 x_{k+m} + x_k)^2
//! ```
//!
//! computed from the cumulative sum, O(n) per `m`. The mean is removed
//! before summing (the Allan variance ignores a constant; this keeps the
//! cumulative sum small and the second differences exact to ~1e-13).
//!
//! ## Confidence
//!
//! Each point carries the equivalent degrees of freedom for white rate noise
//! of the overlapping estimator (Howe, Allan & Barnes 1981; NIST SP 1065
//! Table 9): `edf = (3(N-1)/(2m) - 2(N-2)/N) * 4m^2/(4m^2+5)` with `N = n+1`
//! phase points; the relative standard deviation of the ADEV estimate is then
//! `1/sqrt(2 edf)` (since `sigma_hat^2 ~ sigma^2 chi2_edf / edf`). For other
//! noise types the EDF is smaller; treat it as a guide there.
//!
//! ## Fits (IEEE 952 graphical method)
//!
//! - White noise `N` (angle/velocity random walk, units/sqrt(Hz) = units*sqrt(s)):
//!   the value at tau = 1 s of the slope -1/2 line through the region where the
//!   curve has slope -1/2 (`sigma = N / sqrt(tau)`).
//! - Bias instability `B`: the minimum of the curve (the flat region) divided
//!   by `sqrt(2 ln 2 / pi) = 0.664`.
//! - Rate random walk `K`: the value at tau = 3 s of the slope +1/2 line
//!   through the region where the curve rises with slope +1/2
//!   (`sigma = K sqrt(tau / 3)`).
//!
//! A region is the set of points whose local log-log slope is within
//! [`SLOPE_TOLERANCE`] of the nominal slope, on the correct side of the
//! minimum, and with enough clusters; the line's level is the
//! `1/rel_sigma^2`-weighted mean over it (so the best-determined points
//! dominate).

/// Local slopes within this distance of the nominal slope belong to a region.
pub const SLOPE_TOLERANCE: f64 = 0.1;
/// `sqrt(2 ln 2 / pi)`: the flicker-floor factor of the bias instability.
pub const BIAS_INSTABILITY_FACTOR: f64 = 0.664_282_089_490_752_6;

/// One point of an Allan deviation curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdevPoint {
    /// Cluster size in samples.
    pub m: usize,
    /// Cluster time `m / rate` \[s\].
    pub tau_s: f64,
    /// Overlapping Allan deviation [units of the input].
    pub adev: f64,
    /// Number of second differences summed.
    pub n_terms: usize,
    /// Equivalent degrees of freedom (white-noise formula).
    pub edf: f64,
    /// Relative standard deviation of `adev`, `1/sqrt(2 edf)`.
    pub rel_sigma: f64,
}

/// Why an Allan deviation could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AllanError {
    #[error("need at least 3 samples, got {0}")]
    TooShort(usize),
    #[error("sample rate {0} Hz must be finite and > 0")]
    BadRate(f64),
    #[error("sample {index} is not finite ({value})")]
    NonFinite { index: usize, value: f64 },
    #[error("cluster size m = {m} must be in 1..={max} for {n} samples")]
    BadClusterSize { m: usize, max: usize, n: usize },
}

/// Cluster sizes from 1 to the largest usable (`n/2`), about `per_decade`
/// per decade, log-spaced, strictly increasing.
pub fn log_spaced_m(n_samples: usize, per_decade: usize) -> Vec<usize> {
    let max_m = n_samples / 2;
    let per_decade = per_decade.max(1) as f64;
    let mut out = Vec::new();
    let mut i = 0u32;
    loop {
        let m = 10f64.powf(f64::from(i) / per_decade).round() as usize;
        if m > max_m {
            break;
        }
        if out.last() != Some(&m) {
            out.push(m);
        }
        i += 1;
    }
    out
}

/// Equivalent degrees of freedom of the overlapping ADEV for white rate
/// noise (see the module documentation), at least 1.
pub fn white_noise_edf(n_samples: usize, m: usize) -> f64 {
    let big_n = (n_samples + 1) as f64;
    let m = m as f64;
    let edf = (3.0 * (big_n - 1.0) / (2.0 * m) - 2.0 * (big_n - 2.0) / big_n) * (4.0 * m * m) / (4.0 * m * m + 5.0);
    edf.max(1.0)
}

/// Cumulative sum of a record with its mean removed, ready for any number of
/// cluster sizes. Holds `n + 1` values.
#[derive(Debug, Clone)]
pub struct Integrated {
    x: Vec<f64>,
    rate_hz: f64,
}

impl Integrated {
    pub fn new(samples: &[f64], rate_hz: f64) -> Result<Self, AllanError> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(AllanError::BadRate(rate_hz));
        }
        if samples.len() < 3 {
            return Err(AllanError::TooShort(samples.len()));
        }
        if let Some((index, &value)) = samples.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(AllanError::NonFinite { index, value });
        }
        let mean = samples.iter().sum::<f64>() / samples.len() as f64;
        let mut x = Vec::with_capacity(samples.len() + 1);
        let mut acc = 0.0;
        x.push(acc);
        for &y in samples {
            acc += y - mean;
            x.push(acc);
        }
        Ok(Self { x, rate_hz })
    }

    pub fn n_samples(&self) -> usize {
        self.x.len() - 1
    }

    /// The overlapping ADEV at cluster size `m` (1..=n/2).
    pub fn adev(&self, m: usize) -> Result<AdevPoint, AllanError> {
        let n = self.n_samples();
        let max = n / 2;
        if m == 0 || m > max {
            return Err(AllanError::BadClusterSize { m, max, n });
        }
        let x = &self.x;
        let terms = n + 1 - 2 * m;
        // Four independent accumulators let the loop pipeline.
        let mut acc = [0.0f64; 4];
        let chunks = terms / 4;
        for c in 0..chunks {
            let k = 4 * c;
            for (j, a) in acc.iter_mut().enumerate() {
                let kk = k + j;
                let d = x[kk + 2 * m] - 2.0 * x[kk + m] + x[kk];
                *a += d * d;
            }
        }
        for kk in 4 * chunks..terms {
            let d = x[kk + 2 * m] - 2.0 * x[kk + m] + x[kk];
            acc[0] += d * d;
        }
        let sum = (acc[0] + acc[1]) + (acc[2] + acc[3]);
        // x is in sample units (no tau0), so the tau0^2 factors cancel: /(2 m^2 terms).
        let mf = m as f64;
        let avar = sum / (2.0 * mf * mf * terms as f64);
        let edf = white_noise_edf(n, m);
        Ok(AdevPoint { m, tau_s: mf / self.rate_hz, adev: avar.sqrt(), n_terms: terms, edf, rel_sigma: 1.0 / (2.0 * edf).sqrt() })
    }
}

/// Overlapping ADEV at the given cluster sizes.
pub fn overlapping_adev(samples: &[f64], rate_hz: f64, ms: &[usize]) -> Result<Vec<AdevPoint>, AllanError> {
    let integ = Integrated::new(samples, rate_hz)?;
    ms.iter().map(|&m| integ.adev(m)).collect()
}

/// Overlapping ADEV at log-spaced cluster sizes (10 per decade).
pub fn overlapping_adev_log(samples: &[f64], rate_hz: f64) -> Result<Vec<AdevPoint>, AllanError> {
    overlapping_adev(samples, rate_hz, &log_spaced_m(samples.len(), 10))
}

/// A fitted straight line of fixed slope on the log-log plot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFit {
    /// `N` (value at tau = 1 s) or `K` (value at tau = 3 s).
    pub value: f64,
    /// Cluster-time range of the points used [s].
    pub tau_min_s: f64,
    pub tau_max_s: f64,
    pub n_points: usize,
    /// Relative standard deviation of `value`: the weighted mean of the
    /// points' `rel_sigma` (exact if the points were fully correlated, an
    /// upper bound otherwise, since neighbouring ADEV points share data).
    pub rel_sigma: f64,
}

/// The bias-instability floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloorFit {
    /// `B = adev_min / 0.664`.
    pub value: f64,
    /// The minimum of the curve and where it is.
    pub adev_min: f64,
    pub tau_s: f64,
}

/// The three noise terms read off an ADEV curve; `None` where the curve has
/// no such region. The white and random-walk regions lie below and above the
/// floor's cluster time (the whole curve if it has no floor).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseFit {
    pub white: Option<LineFit>,
    pub bias_instability: Option<FloorFit>,
    pub rate_random_walk: Option<LineFit>,
}

/// Local log-log slopes (central differences, one-sided at the ends).
pub fn local_slopes(points: &[AdevPoint]) -> Vec<f64> {
    let n = points.len();
    (0..n)
        .map(|i| {
            if n < 2 {
                return f64::NAN;
            }
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            let (pa, pb) = (&points[a], &points[b]);
            (pb.adev.ln() - pa.adev.ln()) / (pb.tau_s.ln() - pa.tau_s.ln())
        })
        .collect()
}

fn line_fit(points: &[AdevPoint], idx: &[usize], level: impl Fn(&AdevPoint) -> f64) -> Option<LineFit> {
    if idx.is_empty() {
        return None;
    }
    let (mut sw, mut swl, mut swr) = (0.0, 0.0, 0.0);
    for &i in idx {
        let p = &points[i];
        let w = 1.0 / (p.rel_sigma * p.rel_sigma);
        sw += w;
        swl += w * level(p).ln();
        swr += w * p.rel_sigma;
    }
    Some(LineFit {
        value: (swl / sw).exp(),
        tau_min_s: idx.iter().map(|&i| points[i].tau_s).fold(f64::INFINITY, f64::min),
        tau_max_s: idx.iter().map(|&i| points[i].tau_s).fold(0.0, f64::max),
        n_points: idx.len(),
        rel_sigma: swr / sw,
    })
}

/// Read `N`, `B` and `K` off a curve (see the module documentation).
pub fn fit_noise_terms(points: &[AdevPoint]) -> NoiseFit {
    let usable: Vec<AdevPoint> = points.iter().copied().filter(|p| p.adev.is_finite() && p.adev > 0.0).collect();
    if usable.len() < 2 {
        return NoiseFit { white: None, bias_instability: None, rate_random_walk: None };
    }
    let slopes = local_slopes(&usable);
    // The floor: the running minimum from small tau, up to the first
    // significant rise (by more than 3 (rel_i + rel_min)); points with fewer
    // than ~8 degrees of freedom (rel_sigma > 0.25) are not considered. A
    // Gauss-Markov bias falls again beyond its hump, so the global minimum
    // would not be the flat region.
    let mut i_min = 0usize;
    let mut rose = false;
    for i in 1..usable.len() {
        let (p, pm) = (&usable[i], &usable[i_min]);
        if p.rel_sigma > 0.25 {
            break;
        }
        if p.adev < pm.adev {
            i_min = i;
        } else if p.adev > pm.adev * (1.0 + 3.0 * (p.rel_sigma + pm.rel_sigma)) {
            rose = true;
            break;
        }
    }
    let p_min = usable[i_min];
    let white_idx: Vec<usize> = (0..=i_min)
        .filter(|&i| (slopes[i] + 0.5).abs() <= SLOPE_TOLERANCE && usable[i].rel_sigma <= 0.1)
        .collect();
    let rrw_idx: Vec<usize> = (i_min..usable.len())
        .filter(|&i| (slopes[i] - 0.5).abs() <= SLOPE_TOLERANCE && usable[i].rel_sigma <= 0.5)
        .collect();
    NoiseFit {
        white: line_fit(&usable, &white_idx, |p| p.adev * p.tau_s.sqrt()),
        // Without a rise after it the minimum is just the end of a falling curve.
        bias_instability: rose
            .then_some(FloorFit { value: p_min.adev / BIAS_INSTABILITY_FACTOR, adev_min: p_min.adev, tau_s: p_min.tau_s }),
        rate_random_walk: line_fit(&usable, &rrw_idx, |p| p.adev * (3.0 / p.tau_s).sqrt()),
    }
}

/// Theoretical ADEV curves of the noise terms, to compare with a measured one.
pub mod theory {
    /// White rate noise of density `n` [units*sqrt(s)]: `n / sqrt(tau)`.
    /// For the SDF model, `n = stddev / sqrt(rate)`.
    pub fn white(n: f64, tau_s: f64) -> f64 {
        n / tau_s.sqrt()
    }

    /// Rate random walk of density `k`: `k sqrt(tau / 3)`.
    pub fn random_walk(k: f64, tau_s: f64) -> f64 {
        k * (tau_s / 3.0).sqrt()
    }

    /// First-order Gauss-Markov process with stationary std `q` and
    /// correlation time `tc` (continuous time; the sampled process agrees
    /// when the sample interval is much shorter than `tc`):
    /// `sigma^2 = q^2 (tc/tau)^2 (4 e^{-tau/tc} - e^{-2tau/tc} + 2 tau/tc - 3)`.
    /// For the SDF dynamic bias, `q = dynamic_bias_stddev sqrt(tc / 2)`.
    /// Small `tau/tc`: `sigma^2 ~ (2/3) q^2 tau/tc` (a random walk with
    /// `k^2 = 2 q^2 / tc`); large: `2 q^2 tc / tau` (white).
    pub fn gauss_markov(q: f64, tc_s: f64, tau_s: f64) -> f64 {
        let x = tau_s / tc_s;
        let f = if x < 0.1 {
            // Taylor series of 4e^{-x} - e^{-2x} + 2x - 3: sum_k (-1)^k (4 - 2^k)/k! x^k, k >= 3.
            let c = [2.0 / 3.0, -0.5, 7.0 / 30.0, -1.0 / 12.0, 124.0 / 5040.0, -1.0 / 160.0];
            let mut acc = 0.0;
            let mut xp = x * x * x;
            for ck in c {
                acc += ck * xp;
                xp *= x;
            }
            acc
        } else {
            4.0 * (-x).exp() - (-2.0 * x).exp() + 2.0 * x - 3.0
        };
        (q * q * f / (x * x)).max(0.0).sqrt()
    }

    /// The ADEV an SDF noise axis produces (white noise plus the dynamic
    /// bias; a constant turn-on bias does not show), sampled at `rate_hz`.
    pub fn sdf_axis(p: &crate::config::NoiseParams, rate_hz: f64, tau_s: f64) -> f64 {
        let w = white(p.stddev / rate_hz.sqrt(), tau_s);
        let gm = if p.dynamic_bias_stddev > 0.0 && p.dynamic_bias_correlation_time > 0.0 {
            let tc = p.dynamic_bias_correlation_time;
            gauss_markov(p.dynamic_bias_stddev * (tc / 2.0).sqrt(), tc, tau_s)
        } else {
            0.0
        };
        (w * w + gm * gm).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_spacing() {
        let m = log_spaced_m(2000, 10);
        assert_eq!(m[..5], [1, 2, 3, 4, 5]);
        assert_eq!(*m.last().unwrap(), 1000);
        assert!(m.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn matches_direct_definition() {
        // A deterministic record; compare with the textbook cluster-average form.
        let y: Vec<f64> = (0..200).map(|i| ((i * 7919) % 101) as f64 * 0.01 + 3.0).collect();
        let rate = 10.0;
        for m in [1usize, 2, 5, 17, 66, 100] {
            let ybar: Vec<f64> = (0..=y.len() - m).map(|k| y[k..k + m].iter().sum::<f64>() / m as f64).collect();
            let d: Vec<f64> = (0..ybar.len() - m).map(|k| ybar[k + m] - ybar[k]).collect();
            let avar = d.iter().map(|v| v * v).sum::<f64>() / (2.0 * d.len() as f64);
            let p = overlapping_adev(&y, rate, &[m]).unwrap()[0];
            assert!((p.adev - avar.sqrt()).abs() < 1e-12 * avar.sqrt().max(1.0), "m={m}");
            assert_eq!(p.n_terms, d.len());
            assert!((p.tau_s - m as f64 / rate).abs() < 1e-15);
        }
    }

    #[test]
    fn errors() {
        assert!(matches!(overlapping_adev(&[1.0, 2.0], 1.0, &[1]), Err(AllanError::TooShort(2))));
        assert!(matches!(overlapping_adev(&[1.0; 10], 0.0, &[1]), Err(AllanError::BadRate(_))));
        assert!(matches!(overlapping_adev(&[1.0, f64::NAN, 2.0], 1.0, &[1]), Err(AllanError::NonFinite { index: 1, .. })));
        assert!(matches!(overlapping_adev(&[1.0; 10], 1.0, &[6]), Err(AllanError::BadClusterSize { .. })));
        assert_eq!(overlapping_adev(&[4.0; 10], 1.0, &[1, 5]).unwrap()[1].adev, 0.0);
    }

    #[test]
    fn gauss_markov_theory_limits_and_continuity() {
        let (q, tc) = (2.0, 10.0);
        let small = theory::gauss_markov(q, tc, 1e-3);
        assert!((small / (q * (2.0 / 3.0 * 1e-3 / tc).sqrt()) - 1.0).abs() < 1e-4);
        let large = theory::gauss_markov(q, tc, 1e5);
        assert!((large / (q * (2.0 * tc / 1e5).sqrt()) - 1.0).abs() < 1e-3);
        // Series and closed form agree at the switch-over.
        let a = theory::gauss_markov(q, tc, 0.999_999 * tc * 0.1);
        let b = theory::gauss_markov(q, tc, 1.000_001 * tc * 0.1);
        assert!((a / b - 1.0).abs() < 1e-5);
    }
}
