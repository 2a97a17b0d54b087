//! The robust stability margin (MATLAB `robstab`): the largest `k` such that
//! `F_u(M, Δ(δ))` is stable for every `δ ∈ [−k, k]^n`.
//!
//! - **Lower bound** `1/β`: `β` a mixed-μ upper bound of `M₁₁` (D,G scalings of
//!   [`super::bounds::rs_mu_upper`]) certified over `[0, ∞]` by
//!   the sweep of [`super::certificate`] (nominal stability plus the certificate exclude any
//!   pole crossing the imaginary axis, at infinity included, as δ grows from 0 inside the
//!   box).
//! - **Upper bound**: a destabilising δ (a real-μ lower bound). Along a direction `v`
//!   (`‖v‖∞ = 1`) the closed loop `F_u(M, Δ(κ v))` is scanned from the certified lower bound
//!   outwards (geometric steps of 2 %) until it is unstable, and the first crossing is
//!   located by bisection. Directions: the vertices of the box (all when `2^n` is at most
//!   `max_vertices`, otherwise random ones) and seeded random ones; the best is then
//!   improved coordinate by coordinate (golden sections over each `v_i` in brackets of
//!   half-width 1, 0.1, 0.01, which reach worst points inside faces). Rays miss the narrow
//!   tongues where two lightly damped modes coalesce (flutter): the spectral abscissa
//!   `α(δ)` of `F_u(M, Δ(δ))` is therefore also maximised over the box `[−κ, κ]^n`,
//!   `κ = min(1, best ray)`, by projected gradient ascent from the points of largest `α`
//!   among the rays' directions (gradient from the left and right eigenvectors of the
//!   rightmost pole, see [`super::destabilise`]); an unstable point it reaches starts a
//!   ray of its own. The point reported is `(1 + ε) κ v`, checked to
//!   have a closed-loop pole in the open right half-plane; its `‖·‖∞` is the upper bound and
//!   `|Im|` of that pole the critical frequency.
//! - **Branch and bound** (`split.max_boxes > 1`, MATLAB `robstab` does the same): the D,G
//!   bound of many repeated real parameters over a wide box can be far above the real μ, so
//!   the lower bound can be far below the upper one. The question asked of the margin is
//!   then whether the box `[−k_t, k_t]^n` is robustly stable, `k_t = min(1, upper / (1 +
//!   tolerance))`: its capped certificate, at level 1 from the start (the widest
//!   intervals), leaves the frequency bands where the bound exceeds 1 to the partitions of
//!   [`super::split`], each sub-box certified over its band at level 1 too. If every
//!   band's partition certifies μ < 1, no δ of that box puts a pole on the imaginary axis,
//!   and the lower bound is `k_t`; a sub-box whose centre is unstable is a destabilising
//!   point inside it, and becomes the upper bound. The declared box (`k_t = 1`) is asked
//!   first, before the whole box's uncapped certificate and the rays: when it is certified
//!   the lower bound is 1 without them (the rays then start from 1), which on a large model
//!   saves the longest sweep; otherwise the steps above run as without splitting, then the
//!   branch and bound of the box `k_t < 1` if the upper bound asks for it.

use super::RobustError;
use super::bounds::{FrequencyBound, rs_mu_upper};
use super::certificate::{BoundProblem, Certificate, Sweep, certify};
use super::destabilise::{Probe, destabilising_point, probe, scaled};
use super::kyp::Multiplier;
use super::scalings::{FULL_SCALING_LIMIT, RealBlocks, ScalingPlan, ScalingStructure};
use super::small::CMat;
use super::split::{Rank, SplitBound, SplitOptions, split_bound};
use crate::StateSpace;
use crate::freqresp::FrequencyEvaluator;
use crate::scaling::equilibrate;
use crate::uncertain::UncertainSystem;

/// Options of [`robust_stability`].
#[derive(Debug, Clone, PartialEq)]
pub struct RobstabOptions {
    /// Relative excess of the certified μ level over the largest per-frequency bound
    /// (default 1e-4).
    pub margin: f64,
    /// All vertex directions when `2^n` is at most this, else this many random vertices
    /// (default 256).
    pub max_vertices: usize,
    /// Random directions besides the vertices (default 8).
    pub random_directions: usize,
    /// Seed of the random directions (default 0).
    pub seed: u64,
    /// Relative step `ε` beyond the located crossing for the verified point (default 1e-5).
    pub verify_factor: f64,
    /// Scan a direction up to this multiple of the lower bound (default 100).
    pub max_ratio: f64,
    /// Maximum number of certified frequency intervals (default 4000).
    pub max_intervals: usize,
    /// The D,G scalings of the μ bound (default [`ScalingStructure::Auto`]).
    pub scalings: ScalingStructure,
    /// Branch and bound of the lower bound (default: none; see the module documentation):
    /// `max_boxes` per frequency band, `tolerance` the relative gap to the upper bound at
    /// which it is not tried.
    pub split: SplitOptions,
}

impl Default for RobstabOptions {
    fn default() -> Self {
        Self {
            margin: 1e-4,
            max_vertices: 256,
            random_directions: 8,
            seed: 0,
            verify_factor: 1e-5,
            max_ratio: 100.0,
            max_intervals: 4000,
            scalings: ScalingStructure::Auto,
            split: SplitOptions::default(),
        }
    }
}

/// The result of [`robust_stability`].
#[derive(Debug, Clone, PartialEq)]
pub struct RobustStability {
    /// Certified lower bound of the margin `k_max` (`+∞` when `M₁₁ ≡ 0`).
    pub lower: f64,
    /// Upper bound: `‖δ‖∞` of the verified destabilising point (`+∞` if none was found).
    pub upper: f64,
    /// Critical frequency: `|Im λ|` of the right-half-plane pole at the destabilising point
    /// (rad/s), or the μ peak frequency when no point was found.
    pub omega: f64,
    /// Frequency of the peak of the per-frequency μ upper bound (rad/s).
    pub mu_peak_omega: f64,
    /// The destabilising normalised parameters (`|δ_i|` may exceed 1).
    pub destabilizing_delta: Option<Vec<f64>>,
    /// The same in physical units (the parameter maps extrapolated beyond the range).
    pub destabilizing_physical: Option<Vec<f64>>,
    /// The certificate of the whole box's lower bound (level `1/lower` unless the branch
    /// and bound raised `lower`; D,G scalings per interval). When the declared box's branch
    /// and bound certified it first, the capped certificate of that box instead (level at
    /// most 1, its gaps covered by the sub-boxes of `split`).
    pub certificate: Certificate,
    /// The branch and bound, when one ran.
    pub split: Option<MarginSplit>,
}

/// The branch and bound of the margin (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct MarginSplit {
    /// The scale `k_t` of the box it answered for, `[−k_t, k_t]^n`; the sub-boxes' corners
    /// are normalised to that box (times `k_t`: δ of the declared box).
    pub scale: f64,
    /// Its certified μ bound over that box (`≤ 1`: robustly stable over it) and the
    /// partitions of the frequency bands.
    pub bound: SplitBound,
}

impl MarginSplit {
    /// Whether the box `[−k_t, k_t]^n` is certified robustly stable.
    pub fn certified(&self) -> bool {
        self.bound.level <= 1.0 && self.bound.unstable_point.is_none()
    }
}

pub(super) struct RsProblem {
    plan: ScalingPlan,
    sys: StateSpace,
    ev: FrequencyEvaluator,
}

impl RsProblem {
    /// The μ problem of `M₁₁` (the Δ channels only), equilibrated.
    pub(super) fn new(
        sys: &UncertainSystem,
        scalings: ScalingStructure,
    ) -> Result<Self, RobustError> {
        let (m, q) = (sys.interconnection(), sys.nchannels());
        let m11 = StateSpace::new(
            m.a().to_owned(),
            m.b().subcols(0, q).to_owned(),
            m.c().subrows(0, q).to_owned(),
            m.d().submatrix(0, 0, q, q).to_owned(),
        )?;
        let eq = equilibrate(&m11)?.system;
        Ok(Self {
            plan: ScalingPlan::new(RealBlocks::from_channels(sys.channels()), scalings),
            ev: FrequencyEvaluator::new(&eq)?,
            sys: eq,
        })
    }

    /// The optimised per-frequency bound at ω (`+∞` when infinite).
    pub(super) fn bound_at(&self, omega: f64) -> Result<f64, RobustError> {
        let b = self.bound(&self.response(omega)?, None, 0.0, f64::INFINITY)?;
        Ok(b.map_or(f64::INFINITY, |b| b.value))
    }
}

impl BoundProblem for RsProblem {
    fn system(&self) -> &StateSpace {
        &self.sys
    }
    fn evaluator(&self) -> &FrequencyEvaluator {
        &self.ev
    }
    fn bound(
        &self,
        m: &CMat,
        warm: Option<&[f64]>,
        target: f64,
        abandon: f64,
    ) -> Result<Option<FrequencyBound>, RobustError> {
        self.plan.bound(warm, target, abandon, |b, w, t| {
            rs_mu_upper(b, m, w, t).map(Some)
        })
    }
    fn multiplier(&self, theta: &[f64], level: f64) -> Multiplier {
        self.plan.blocks_of(theta).rs_multiplier(theta, level)
    }
}

/// The robust stability margin bounds of `sys` (see the module documentation). Fails with
/// [`RobustError::NominallyUnstable`] when the nominal system is unstable.
pub fn robust_stability(
    sys: &UncertainSystem,
    opts: &RobstabOptions,
) -> Result<RobustStability, RobustError> {
    if !(opts.margin > 0.0 && opts.margin < 1.0 && opts.verify_factor > 0.0) {
        return Err(RobustError::InvalidOption(format!(
            "margin must be in (0, 1) and the verification factor positive, got {} and {}",
            opts.margin, opts.verify_factor
        )));
    }
    if opts.split.max_boxes == 0
        || !(opts.split.tolerance >= 0.0 && opts.split.tolerance.is_finite())
    {
        return Err(RobustError::InvalidOption(format!(
            "box splitting: at least 1 box and a non-negative tolerance, got {} and {}",
            opts.split.max_boxes, opts.split.tolerance
        )));
    }
    let m = sys.interconnection();
    let abscissa = crate::analysis::spectral_abscissa(m)?;
    if abscissa >= 0.0 {
        return Err(RobustError::NominallyUnstable { abscissa });
    }
    let q = sys.nchannels();
    let k = sys.parameters().len();
    // With a branch and bound, the declared box first (module documentation).
    let mut declared = None;
    if opts.split.max_boxes > 1
        && q > 0
        && k > 0
        && let Some((root, bound)) = split_box(sys, opts)?
    {
        if !root.gaps.is_empty() && bound.level <= 1.0 && bound.unstable_point.is_none() {
            return declared_box_certified(sys, opts, root, bound);
        }
        declared = Some(bound);
    }
    let problem = RsProblem::new(sys, opts.scalings)?;
    let cert = certify(&problem, opts.margin, opts.max_intervals, 0.0, Sweep::FULL)?;
    let lower = if cert.level.is_finite() {
        1.0 / cert.level
    } else {
        0.0
    };
    let peak = cert.peak_omega;
    let mut out = RobustStability {
        lower,
        upper: f64::INFINITY,
        omega: peak,
        mu_peak_omega: peak,
        destabilizing_delta: None,
        destabilizing_physical: None,
        certificate: cert,
        split: None,
    };
    if q == 0 || !lower.is_finite() || k == 0 {
        return Ok(out);
    }
    if let Some((point, w)) = destabilising_point(sys, opts, lower)? {
        set_destabilising(sys, &mut out, point, w);
    }
    let centre = declared.as_ref().and_then(|b| b.unstable_point.clone());
    if opts.split.max_boxes > 1 {
        split_margin(sys, opts, &mut out, declared)?;
    }
    // An unstable sub-box centre met by the declared box's branch and bound, when closer
    // than what the rays and the branch and bound of `k_t < 1` found.
    if let Some(c) = centre
        && c.iter().fold(0.0_f64, |a, x| a.max(x.abs())) < out.upper
        && let Probe::Unstable(_, w) = probe(sys, &c)?
    {
        set_destabilising(sys, &mut out, c, w);
    }
    Ok(out)
}

/// Records a verified destabilising point `point` (normalised δ) whose rightmost pole has
/// `|Im| = w` as the upper bound.
fn set_destabilising(sys: &UncertainSystem, out: &mut RobustStability, point: Vec<f64>, w: f64) {
    out.upper = point.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
    out.omega = w;
    out.destabilizing_physical = Some(
        sys.parameters()
            .iter()
            .zip(&point)
            .map(|(p, &d)| p.to_physical(d))
            .collect(),
    );
    out.destabilizing_delta = Some(point);
}

/// The level the branch and bound certifies at: the whole (capped) sweep and each sub-box
/// only answer whether μ ≤ 1, so they certify at level 1 from the start (the largest slack,
/// the widest certified intervals), and their per-frequency optimisations stop well below
/// it. `certify`'s level is `known_lower · (1 + margin)`, rounded: the known lower bound is
/// taken a few ulps under `1 / (1 + margin)` so that the level is not above 1.
fn split_known_lower(margin: f64) -> f64 {
    (1.0 - 8.0 * f64::EPSILON) / (1.0 + margin)
}

/// The branch and bound of the module documentation, raising `out.lower` to `k_t` or
/// lowering `out.upper` to a sub-box centre found unstable. `declared` is that of the
/// declared box, already run (`k_t = 1`: it is the answer).
fn split_margin(
    sys: &UncertainSystem,
    opts: &RobstabOptions,
    out: &mut RobustStability,
    declared: Option<SplitBound>,
) -> Result<(), RobustError> {
    let target = if out.upper.is_finite() {
        (out.upper / (1.0 + opts.split.tolerance)).min(1.0)
    } else {
        1.0
    };
    if out.lower >= target {
        return Ok(());
    }
    let bound = if target >= 1.0 {
        declared
    } else {
        let k = sys.parameters().len();
        let boxed = sys.restricted(&vec![-target; k], &vec![target; k])?;
        split_box(&boxed, opts)?.map(|(_, b)| b)
    };
    // A capped sweep that cannot get past a frequency leaves the margin as it was.
    let Some(bound) = bound else {
        return Ok(());
    };
    if let Some(centre) = &bound.unstable_point {
        let point = scaled(centre, target);
        if let Probe::Unstable(_, w) = probe(sys, &point)? {
            set_destabilising(sys, out, point, w);
        }
    } else if bound.level <= 1.0 {
        out.lower = out.lower.max(target);
    }
    out.split = Some(MarginSplit {
        scale: target,
        bound,
    });
    Ok(())
}

/// The capped certificate of `boxed` at level 1 and the branch and bound of its gaps, in
/// the box's own normalised coordinates; `None` when the capped sweep cannot get past a
/// frequency.
fn split_box(
    boxed: &UncertainSystem,
    opts: &RobstabOptions,
) -> Result<Option<(Certificate, SplitBound)>, RobustError> {
    let certify_over = |s: &UncertainSystem, sweep: Sweep| -> Result<Certificate, RobustError> {
        certify(
            &RsProblem::new(s, opts.scalings)?,
            opts.margin,
            opts.max_intervals,
            split_known_lower(opts.margin),
            sweep,
        )
    };
    let capped = Sweep {
        cap: 1.0,
        ..Sweep::FULL
    };
    let root = match certify_over(boxed, capped) {
        Err(RobustError::CertificationIncomplete { .. }) => return Ok(None),
        other => other?,
    };
    let ranking = ranking_scalings(boxed, opts.scalings);
    // A sub-box over 1 is split whatever its level: its sweep stops there.
    let bound = split_bound(
        boxed,
        1.0,
        1.0,
        &root,
        opts.split.max_boxes,
        certify_over,
        |s, omega| Ok(Rank::bound(RsProblem::new(s, ranking)?.bound_at(omega)?)),
    )?;
    Ok(Some((root, bound)))
}

/// The margin when the declared box's branch and bound certified it (`lower = 1`): the
/// destabilising point is searched beyond the box, the μ peak is where the whole box's
/// bound was largest in the bands left to the sub-boxes.
fn declared_box_certified(
    sys: &UncertainSystem,
    opts: &RobstabOptions,
    root: Certificate,
    bound: SplitBound,
) -> Result<RobustStability, RobustError> {
    let peak = root
        .gaps
        .iter()
        .max_by(|a, b| a.value.total_cmp(&b.value))
        .map_or(root.peak_omega, |g| g.omega);
    let mut out = RobustStability {
        lower: 1.0,
        upper: f64::INFINITY,
        omega: peak,
        mu_peak_omega: peak,
        destabilizing_delta: None,
        destabilizing_physical: None,
        certificate: root,
        split: Some(MarginSplit { scale: 1.0, bound }),
    };
    if let Some((point, w)) = destabilising_point(sys, opts, 1.0)? {
        set_destabilising(sys, &mut out, point, w);
    }
    Ok(out)
}

/// The scalings that rank the candidate split parameters: under
/// [`ScalingStructure::Auto`] on a large Δ (more than [`FULL_SCALING_LIMIT`] full-scaling
/// parameters), the diagonal ones. They rank the halvings as the full ones do on FIREBall's
/// 19 blocks (at its peak) at a fraction of the cost of a full optimisation per candidate.
pub(crate) fn ranking_scalings(
    sys: &UncertainSystem,
    scalings: ScalingStructure,
) -> ScalingStructure {
    let large = RealBlocks::from_channels(sys.channels()).nparams() > FULL_SCALING_LIMIT;
    if scalings == ScalingStructure::Auto && large {
        ScalingStructure::Diagonal
    } else {
        scalings
    }
}
