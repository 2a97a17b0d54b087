//! Pointing error metrics after the ESA pointing error engineering handbook
//! (ESSB-HB-E-003, 2011, the handbook of ECSS-E-ST-60-10C; Ott et al. 2013): the
//! absolute and relative pointing errors, measured on a time series and predicted in the
//! frequency domain.
//!
//! This module owns [`PointingMetrics`] (a streaming accumulator per axis),
//! [`ErrorStats`], the window weightings [`ape_weight`] and [`rpe_weight`], and the
//! predictions [`variance_from_psd`], [`variance_from_system`] and
//! [`rpe_variance_rational`].
//!
//! Definitions, for the pointing error `e(t)` of one axis:
//! - **APE** (absolute performance error): `e(t)` itself.
//! - **RPE** (relative performance error) over windows of `Δt` s: `e(t) − ē_w`, `ē_w` the
//!   mean of `e` over the window `w` that contains `t`. In the time domain the run is cut
//!   into consecutive, non-overlapping windows of `Δt` (the last incomplete one is left
//!   out of the RPE statistics).
//! - **Statistics over the run** ([`ErrorStats`]): mean, RMS, maximum of `|·|`, and the
//!   95 % and 99.73 % percentiles of `|·|` (the handbook's confidence levels; 99.73 % is
//!   the "3σ" level of a Gaussian). Percentiles are exact (all `|·|` samples are kept,
//!   one `f64` per sample and per metric).
//! - **Frequency domain**: a stationary error of two-sided PSD `Φ_e(ω)` (rad/s, the
//!   convention of [`crate::sim::discretize`]) has `σ²_APE = (1/2π) ∫ Φ_e dω` and
//!   `σ²_RPE = (1/2π) ∫ |F_RPE(ω)|² Φ_e dω` with the window weighting
//!   `|F_RPE(ω)|² = 1 − sinc²(ωΔt/2)`, `sinc x = sin x / x`: the expectation of the
//!   variance of `e` about its window mean. (It follows from
//!   `ē = (1/Δt) ∫_w e`, whose transfer `(e^{jωΔt} − 1)/(jωΔt)` has squared modulus
//!   `sinc²(ωΔt/2)`, averaged over the window.) The handbook's rational approximation,
//!   used in the paper's H∞ weight `W_{e_d}`, is
//!   `F_RPE(s) ≈ (Δt² s² + Δt √12 s) / (Δt² s² + 6 Δt s + 12)`: exact at `ω → 0`
//!   (`ω²Δt²/12`) and `ω → ∞` (1), so `σ²_RPE ≈ W ‖F_RPE G‖₂²` ([`rpe_variance_rational`]).
//!
//! Units: the metrics are in the unit of the samples times `scale` (the CLI passes radians
//! and `scale = 180·3600/π` for arcseconds); times in seconds, frequencies in rad/s.

use faer::Mat;

use crate::freqresp::FrequencyEvaluator;
use crate::norms::h2_norm;
use crate::{LtiError, StateSpace};

/// Statistics of one error metric over a run (in the caller's unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorStats {
    /// Number of samples.
    pub samples: usize,
    /// Mean (signed).
    pub mean: f64,
    /// Root mean square.
    pub rms: f64,
    /// Maximum of `|·|`.
    pub max_abs: f64,
    /// 95 % percentile of `|·|`.
    pub p95: f64,
    /// 99.73 % percentile of `|·|`.
    pub p997: f64,
}

impl ErrorStats {
    /// Statistics of `values` (`values` is reordered). Percentiles by linear interpolation
    /// between order statistics (numpy's default). Zero samples give all-zero statistics.
    pub fn of(values: &mut [f64]) -> Self {
        let n = values.len();
        if n == 0 {
            return Self {
                samples: 0,
                mean: 0.0,
                rms: 0.0,
                max_abs: 0.0,
                p95: 0.0,
                p997: 0.0,
            };
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let rms = (values.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
        for v in values.iter_mut() {
            *v = v.abs();
        }
        values.sort_by(f64::total_cmp);
        let pct = |q: f64| {
            let pos = q * (n - 1) as f64;
            let i = pos.floor() as usize;
            let f = pos - i as f64;
            if i + 1 < n {
                values[i] + f * (values[i + 1] - values[i])
            } else {
                values[n - 1]
            }
        };
        Self {
            samples: n,
            mean,
            rms,
            max_abs: values[n - 1],
            p95: pct(0.95),
            p997: pct(0.9973),
        }
    }
}

/// APE and RPE statistics of one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisMetrics {
    /// Absolute performance error.
    pub ape: ErrorStats,
    /// Relative performance error over the windows.
    pub rpe: ErrorStats,
}

/// A streaming accumulator of the APE and RPE of several axes, fed one sample (all axes)
/// per step, e.g. from a simulation sink.
#[derive(Debug, Clone)]
pub struct PointingMetrics {
    axes: usize,
    window: usize,
    scale: f64,
    ape: Vec<Vec<f64>>,
    rpe: Vec<Vec<f64>>,
    current: Vec<Vec<f64>>,
}

impl PointingMetrics {
    /// `axes` axes sampled every `ts` s, RPE windows of `window_s` s (rounded to a whole
    /// number of samples, at least 1), values multiplied by `scale` (unit conversion).
    pub fn new(axes: usize, ts: f64, window_s: f64, scale: f64) -> Result<Self, LtiError> {
        if !(ts.is_finite() && ts > 0.0 && window_s.is_finite() && window_s > 0.0) {
            return Err(LtiError::InvalidArgument(format!(
                "pointing metrics: sampling period ({ts}) and window ({window_s}) must be positive"
            )));
        }
        if !scale.is_finite() {
            return Err(LtiError::InvalidArgument(format!(
                "pointing metrics: non-finite scale {scale}"
            )));
        }
        let window = ((window_s / ts).round() as usize).max(1);
        Ok(Self {
            axes,
            window,
            scale,
            ape: vec![Vec::new(); axes],
            rpe: vec![Vec::new(); axes],
            current: vec![Vec::with_capacity(window); axes],
        })
    }

    /// The window length in samples.
    pub fn window_samples(&self) -> usize {
        self.window
    }

    /// Adds one sample of every axis (`e.len()` must be the number of axes).
    pub fn push(&mut self, e: &[f64]) {
        debug_assert_eq!(e.len(), self.axes);
        for (a, &v) in e.iter().enumerate() {
            let v = v * self.scale;
            self.ape[a].push(v);
            let cur = &mut self.current[a];
            cur.push(v);
            if cur.len() == self.window {
                let mean = cur.iter().sum::<f64>() / self.window as f64;
                self.rpe[a].extend(cur.iter().map(|x| x - mean));
                cur.clear();
            }
        }
    }

    /// The statistics per axis so far.
    pub fn finish(&self) -> Vec<AxisMetrics> {
        (0..self.axes)
            .map(|a| AxisMetrics {
                ape: ErrorStats::of(&mut self.ape[a].clone()),
                rpe: ErrorStats::of(&mut self.rpe[a].clone()),
            })
            .collect()
    }
}

/// The APE weighting `|F_APE(ω)|² = 1`.
pub fn ape_weight(_omega: f64) -> f64 {
    1.0
}

/// The RPE window weighting `|F_RPE(ω)|² = 1 − sinc²(ωΔt/2)` (ω in rad/s, `Δt` in s).
pub fn rpe_weight(omega: f64, window_s: f64) -> f64 {
    let x = 0.5 * omega * window_s;
    if x.abs() < 1e-4 {
        // 1 − sinc² x = x²/3 − 2x⁴/45 + …
        let x2 = x * x;
        x2 / 3.0 - 2.0 * x2 * x2 / 45.0
    } else {
        let s = x.sin() / x;
        1.0 - s * s
    }
}

/// `(1/2π) ∫ F(ω) Φ(ω) dω` over `ω ∈ ℝ` from a two-sided PSD `Φ` sampled at increasing
/// non-negative `omegas` (rad/s), i.e. `(1/π) ∫ F Φ dω` on the grid by trapezoids.
/// For a Welch estimate use [`crate::psd::Psd::two_sided_rad`].
pub fn variance_from_psd(
    omegas: &[f64],
    phi: &[f64],
    weight: impl Fn(f64) -> f64,
) -> Result<f64, LtiError> {
    if omegas.len() != phi.len() || omegas.len() < 2 {
        return Err(LtiError::InvalidArgument(format!(
            "variance_from_psd: {} frequencies for {} densities (need the same, ≥ 2)",
            omegas.len(),
            phi.len()
        )));
    }
    if omegas.windows(2).any(|w| w[1] <= w[0]) || omegas[0] < 0.0 {
        return Err(LtiError::InvalidArgument(
            "variance_from_psd: frequencies must be ≥ 0 and increasing".into(),
        ));
    }
    let mut s = 0.0;
    for k in 1..omegas.len() {
        let f0 = weight(omegas[k - 1]) * phi[k - 1];
        let f1 = weight(omegas[k]) * phi[k];
        s += 0.5 * (f0 + f1) * (omegas[k] - omegas[k - 1]);
    }
    Ok(s / std::f64::consts::PI)
}

/// Per output `i`, `σ²_i = (1/2π) ∫ F(ω) Σ_j W_j |G_ij(jω)|² dω` for `sys` driven by
/// independent white noises of two-sided intensities `intensity[j]` (one per input).
///
/// The integral over `ω ∈ (0, ∞)` is taken in `u = ln ω` by adaptive Gauss–Kronrod (7–15
/// points) to relative accuracy `rel_tol`, from `10⁻¹² ω_lo` to `10¹² ω_hi` (globally adaptive, QUADPACK's QAG), `ω_lo`, `ω_hi`
/// the smallest and largest nonzero pole magnitudes and `1/Δt`-like scales given in
/// `extra_scales` (e.g. `[1/Δt]`). The system must be stable with `D = 0` on the
/// noise inputs for a finite APE (the integrand is then integrable at both ends).
pub fn variance_from_system(
    sys: &StateSpace,
    intensity: &[f64],
    weight: impl Fn(f64) -> f64 + Sync,
    extra_scales: &[f64],
    rel_tol: f64,
) -> Result<Vec<f64>, LtiError> {
    let (p, m) = (sys.noutputs(), sys.ninputs());
    if intensity.len() != m {
        return Err(LtiError::DimensionMismatch {
            context: "variance_from_system: intensities".into(),
            expected: format!("{m} (one per input)"),
            found: format!("{}", intensity.len()),
        });
    }
    let ev = FrequencyEvaluator::new(sys)?;
    let poles = if sys.nstates() > 0 {
        crate::eig::real_eigenvalues(sys.a(), "A")?
    } else {
        Vec::new()
    };
    if let Some(z) = poles.iter().find(|z| z.re >= 0.0) {
        return Err(LtiError::Unstable {
            context: "variance_from_system".into(),
            abscissa: z.re,
        });
    }
    let mut scales: Vec<f64> = poles
        .iter()
        .map(|z| z.norm())
        .filter(|&r| r > 0.0)
        .collect();
    scales.extend(
        extra_scales
            .iter()
            .copied()
            .filter(|s| s.is_finite() && *s > 0.0),
    );
    if scales.is_empty() {
        scales.push(1.0);
    }
    let lo = scales.iter().copied().fold(f64::INFINITY, f64::min) * 1e-12;
    let hi = scales.iter().copied().fold(0.0, f64::max) * 1e12;
    let integrand = |u: f64| -> Result<Vec<f64>, LtiError> {
        let w = u.exp();
        let g = ev.eval(w)?;
        let f = weight(w);
        Ok((0..p)
            .map(|i| {
                let s: f64 = (0..m).map(|j| intensity[j] * g[(i, j)].norm_sqr()).sum();
                f * s * w
            })
            .collect())
    };
    // One panel per decade of [ln lo, ln hi], then global adaptive bisection.
    let (a, b) = (lo.ln(), hi.ln());
    let panels = ((b - a) / std::f64::consts::LN_10).ceil().max(1.0) as usize;
    let total = adaptive_gk(&integrand, a, b, panels, rel_tol, 20_000)?;
    Ok(total
        .into_iter()
        .map(|v| v / std::f64::consts::PI)
        .collect())
}

/// Gauss–Kronrod 7–15 nodes on [−1, 1] (positive half, the centre first) and weights.
const XGK: [f64; 8] = [
    0.000_000_000_000_000_0,
    0.207_784_955_007_898_5,
    0.405_845_151_377_397_2,
    0.586_087_235_467_691_1,
    0.741_531_185_599_394_4,
    0.864_864_423_359_769_1,
    0.949_107_912_342_758_5,
    0.991_455_371_120_813,
];
const WGK: [f64; 8] = [
    0.209_482_141_084_727_8,
    0.204_432_940_075_298_9,
    0.190_350_578_064_785_4,
    0.169_004_726_639_267_9,
    0.140_653_259_715_525_9,
    0.104_790_010_322_250_2,
    0.063_092_092_629_979_0,
    0.022_935_322_010_529_2,
];
/// Gauss 7-point weights at the Kronrod nodes 0, 2, 4, 6 (indices into `XGK`).
const WG: [f64; 4] = [
    0.417_959_183_673_469_4,
    0.381_830_050_505_118_9,
    0.279_705_391_489_276_7,
    0.129_484_966_168_87,
];

type VecResult = Result<Vec<f64>, LtiError>;

fn gk15(f: &impl Fn(f64) -> VecResult, a: f64, b: f64) -> Result<(Vec<f64>, Vec<f64>), LtiError> {
    let c = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    let f0 = f(c)?;
    let mut k: Vec<f64> = f0.iter().map(|v| v * WGK[0]).collect();
    let mut g: Vec<f64> = f0.iter().map(|v| v * WG[0]).collect();
    for i in 1..8 {
        let fp = f(c + h * XGK[i])?;
        let fm = f(c - h * XGK[i])?;
        for q in 0..k.len() {
            let s = fp[q] + fm[q];
            k[q] += WGK[i] * s;
            if i % 2 == 0 {
                g[q] += WG[i / 2] * s;
            }
        }
    }
    let err = k.iter().zip(&g).map(|(x, y)| ((x - y) * h).abs()).collect();
    Ok((k.into_iter().map(|v| v * h).collect(), err))
}

/// Globally adaptive Gauss–Kronrod (QUADPACK's QAG strategy) of a vector-valued
/// integrand on `[a, b]`, starting from `panels` equal panels: the panel with the largest
/// error estimate is bisected until `Σ err ≤ rel_tol |Σ value|` for every component, or
/// `max_panels` is reached ([`LtiError::NonConvergence`]).
fn adaptive_gk(
    f: &impl Fn(f64) -> VecResult,
    a: f64,
    b: f64,
    panels: usize,
    rel_tol: f64,
    max_panels: usize,
) -> VecResult {
    struct Panel {
        a: f64,
        b: f64,
        value: Vec<f64>,
        err: Vec<f64>,
    }
    let eval = |a: f64, b: f64| -> Result<Panel, LtiError> {
        let (value, err) = gk15(f, a, b)?;
        Ok(Panel { a, b, value, err })
    };
    let mut list: Vec<Panel> = (0..panels)
        .map(|k| {
            let u0 = a + (b - a) * k as f64 / panels as f64;
            let u1 = a + (b - a) * (k + 1) as f64 / panels as f64;
            eval(u0, u1)
        })
        .collect::<Result<_, _>>()?;
    let dim = list[0].value.len();
    let mut total = vec![0.0; dim];
    let mut errs = vec![0.0; dim];
    for p in &list {
        for q in 0..dim {
            total[q] += p.value[q];
            errs[q] += p.err[q];
        }
    }
    loop {
        // The worst component relative to its tolerance.
        let ratio = |q: usize| errs[q] / (rel_tol * total[q].abs()).max(f64::MIN_POSITIVE);
        let Some(worst) = (0..dim).max_by(|&x, &y| ratio(x).total_cmp(&ratio(y))) else {
            return Ok(total);
        };
        if errs[worst] <= rel_tol * total[worst].abs() || errs[worst] == 0.0 {
            return Ok(total);
        }
        if list.len() >= max_panels {
            return Err(LtiError::NonConvergence {
                algorithm: "adaptive Gauss–Kronrod quadrature of the weighted PSD".into(),
                iterations: list.len(),
                detail: format!(
                    "estimated relative error {:e} > {rel_tol:e}",
                    errs[worst] / total[worst].abs()
                ),
            });
        }
        let (idx, _) = list
            .iter()
            .enumerate()
            .max_by(|x, y| x.1.err[worst].total_cmp(&y.1.err[worst]))
            .expect("at least one panel");
        let p = list.swap_remove(idx);
        let c = 0.5 * (p.a + p.b);
        let (l, r) = (eval(p.a, c)?, eval(c, p.b)?);
        for q in 0..dim {
            total[q] += l.value[q] + r.value[q] - p.value[q];
            errs[q] += l.err[q] + r.err[q] - p.err[q];
        }
        list.push(l);
        list.push(r);
    }
}

/// The rational RPE weighting `F_RPE(s) = (Δt² s² + Δt √12 s) / (Δt² s² + 6 Δt s + 12)` as a
/// state-space system (2 states, biproper, `D = 1`).
pub fn rpe_filter(window_s: f64) -> Result<StateSpace, LtiError> {
    let t = window_s;
    if !(t.is_finite() && t > 0.0) {
        return Err(LtiError::InvalidArgument(format!(
            "RPE window must be positive, got {t}"
        )));
    }
    // F = 1 + (−(6 − √12)/t s − 12/t²) / (s² + (6/t) s + 12/t²).
    let sqrt12 = 12f64.sqrt();
    StateSpace::from_rows(
        &[vec![0.0, 1.0], vec![-12.0 / (t * t), -6.0 / t]],
        &[vec![0.0], vec![1.0]],
        &[vec![-12.0 / (t * t), -(6.0 - sqrt12) / t]],
        &[vec![1.0]],
    )
}

/// Per output `i`, `σ²_RPE,i ≈ Σ_j W_j ‖F_RPE G_ij‖₂²` with the rational weighting of
/// [`rpe_filter`] (the paper's approximation), by H2 norms of the series connection.
/// Requires `D = 0` and a stable `sys`.
pub fn rpe_variance_rational(
    sys: &StateSpace,
    intensity: &[f64],
    window_s: f64,
) -> Result<Vec<f64>, LtiError> {
    let (n, m, p) = (sys.nstates(), sys.ninputs(), sys.noutputs());
    if intensity.len() != m {
        return Err(LtiError::DimensionMismatch {
            context: "rpe_variance_rational: intensities".into(),
            expected: format!("{m} (one per input)"),
            found: format!("{}", intensity.len()),
        });
    }
    let f = rpe_filter(window_s)?;
    let (fa, fb, fc, fd) = (f.a(), f.b(), f.c(), f.d());
    let (a, b, c) = (sys.a(), sys.b(), sys.c());
    let mut out = Vec::with_capacity(p);
    for i in 0..p {
        // x = [x_G; x_F]: ẋ_G = A x_G + B W^{1/2} w, ẋ_F = A_F x_F + B_F c_i x_G,
        // z = C_F x_F + D_F c_i x_G.
        let big_a = Mat::<f64>::from_fn(n + 2, n + 2, |r, s| match (r < n, s < n) {
            (true, true) => a[(r, s)],
            (true, false) => 0.0,
            (false, true) => fb[(r - n, 0)] * c[(i, s)],
            (false, false) => fa[(r - n, s - n)],
        });
        let big_b = Mat::<f64>::from_fn(n + 2, m, |r, j| {
            if r < n {
                b[(r, j)] * intensity[j].sqrt()
            } else {
                0.0
            }
        });
        let big_c = Mat::<f64>::from_fn(1, n + 2, |_, s| {
            if s < n {
                fd[(0, 0)] * c[(i, s)]
            } else {
                fc[(0, s - n)]
            }
        });
        let series = StateSpace::new(big_a, big_b, big_c, Mat::zeros(1, m))?;
        let h = h2_norm(&series)?;
        out.push(h * h);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpe_weight_series_and_limits() {
        let dt = 100.0;
        // Continuity across the series switch and the limits 0 and 1.
        let x = 2e-4 / dt * 2.0;
        let a = rpe_weight(x * 0.999_999, dt);
        let b = rpe_weight(x * 1.000_001, dt);
        assert!((a - b).abs() < 1e-12);
        assert!(rpe_weight(0.0, dt) == 0.0);
        assert!((rpe_weight(1e4, dt) - 1.0).abs() < 1e-9);
        // 1 − sinc²(π) = 1 at ωΔt/2 = π.
        assert!((rpe_weight(2.0 * std::f64::consts::PI / dt, dt) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn stats_of_a_known_sample() {
        let mut v: Vec<f64> = (0..=100).map(|k| k as f64 - 50.0).collect();
        let s = ErrorStats::of(&mut v);
        assert_eq!(s.samples, 101);
        assert!(s.mean.abs() < 1e-12);
        assert_eq!(s.max_abs, 50.0);
        // |v| sorted: 0, 1, 1, 2, 2, …, 50, 50; the 95 % position is 0.95·100 = 95.
        assert!((s.p95 - 48.0).abs() < 1e-12, "{}", s.p95);
        let rms = ((0..=100).map(|k| ((k - 50) * (k - 50)) as f64).sum::<f64>() / 101.0).sqrt();
        assert!((s.rms - rms).abs() < 1e-12);
    }

    #[test]
    fn first_order_ape_matches_closed_form() {
        // 1/(s + a), W = 1: σ² = 1/(2a).
        let a = 0.7;
        let sys =
            StateSpace::from_rows(&[vec![-a]], &[vec![1.0]], &[vec![1.0]], &[vec![0.0]]).unwrap();
        let v = variance_from_system(&sys, &[1.0], ape_weight, &[], 1e-10).unwrap();
        assert!((v[0] - 0.5 / a).abs() < 1e-8 * 0.5 / a, "{}", v[0]);
    }

    #[test]
    fn first_order_rpe_matches_closed_form() {
        // OU process of variance σ² = 1/(2a), correlation e^{−a|τ|}: the expected variance
        // about a window mean of length T is σ² (1 − 2/(aT) + 2 (1 − e^{−aT})/(aT)²).
        let (a, t) = (0.05_f64, 100.0_f64);
        let sys =
            StateSpace::from_rows(&[vec![-a]], &[vec![1.0]], &[vec![1.0]], &[vec![0.0]]).unwrap();
        let v =
            variance_from_system(&sys, &[1.0], |w| rpe_weight(w, t), &[1.0 / t], 1e-10).unwrap();
        let at = a * t;
        let exact = 0.5 / a * (1.0 - 2.0 / at + 2.0 * (1.0 - (-at).exp()) / (at * at));
        assert!((v[0] - exact).abs() < 1e-7 * exact, "{} vs {exact}", v[0]);
        let r = rpe_variance_rational(&sys, &[1.0], t).unwrap();
        // The rational approximation is close, not exact.
        assert!((r[0] - exact).abs() < 0.15 * exact, "{} vs {exact}", r[0]);
    }
}
