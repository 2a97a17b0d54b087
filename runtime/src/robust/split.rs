//! Branch and bound over the parameter box, frequency by frequency band: a certified upper
//! bound over `[−1, 1]^k` as the largest of certified bounds over sub-boxes (MATLAB
//! `wcgain` and `robstab` do the same).
//!
//! D,G scalings of repeated real parameters are conservative, the more so the wider the
//! box and the more repeated the parameters; over a smaller box the bound tightens. The
//! supremum over the box is the largest supremum over any cover of it, so certified bounds
//! of the sub-boxes of a partition give a certified bound of the box, and the partition may
//! differ from one frequency band to the next. Each sub-box is a renormalised
//! [`UncertainSystem::restricted`].
//!
//! The driver: the whole box is first certified with its per-frequency bound capped at the
//! goal (the attained lower bound times `1 + tolerance`); the bands where it exceeds the cap
//! are left as [`Gap`]s (a lightly damped mode whose frequency the parameters move is the
//! typical one). Each gap gets its own partition: starting from the whole box, while the
//! largest sub-box bound over the band exceeds the goal and the box budget allows, the worst
//! sub-box is split in two halves along the parameter for which the larger of the halves'
//! per-frequency bounds at its critical frequency is smallest (the widest on ties or when
//! none is finite), and both halves are certified over the band (when only whether the
//! bound is under the goal matters, as for the stability margin, a half's sweep stops at
//! the first bound above it: that half is split again whatever its level; the worst box is
//! the one of highest level, then of highest bound met). A sub-box whose centre is
//! unstable (a pole right of the imaginary axis by more than rounding, the test of
//! [`super::destabilise`]'s rays) ends the search: the box is not robustly stable, and the
//! centre is the witness.

use rayon::prelude::*;

use super::RobustError;
use super::certificate::{Certificate, Gap, Sweep};
use crate::uncertain::UncertainSystem;

/// Options of the box splitting.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitOptions {
    /// The most sub-boxes of the partition of each frequency band (default 1: no
    /// splitting).
    pub max_boxes: usize,
    /// Relative gap `upper ≤ lower · (1 + tolerance)` at which splitting stops (default
    /// 0.05, MATLAB `wcgain`'s relative tolerance).
    pub tolerance: f64,
}

impl Default for SplitOptions {
    fn default() -> Self {
        Self {
            max_boxes: 1,
            tolerance: 0.05,
        }
    }
}

/// One sub-box `lo ≤ δ ≤ hi` of the normalised box with its certificate over a band.
#[derive(Debug, Clone, PartialEq)]
pub struct SubBox {
    /// Lower corner (normalised δ of the whole box).
    pub lo: Vec<f64>,
    /// Upper corner.
    pub hi: Vec<f64>,
    /// Its certificate over the band (level `+∞` when none is finite).
    pub certificate: Certificate,
}

impl SubBox {
    /// The certified bound over the sub-box and the band.
    pub fn level(&self) -> f64 {
        self.certificate.level
    }
}

/// The partition of the box over one frequency band `[lo, hi]` (a gap of the whole box's
/// certificate).
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Lower end, rad/s.
    pub lo: f64,
    /// Upper end, rad/s (`∞` includes `ω = ∞`).
    pub hi: f64,
    /// The partition, in the order it was produced.
    pub boxes: Vec<SubBox>,
}

impl Band {
    /// The certified bound over the band: the largest sub-box level.
    pub fn level(&self) -> f64 {
        self.boxes
            .iter()
            .map(SubBox::level)
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// The outcome of the branch and bound (`split_bound`).
#[derive(Debug, Clone, PartialEq)]
pub struct SplitBound {
    /// The certified bound over the whole box and all frequencies: the largest of the whole
    /// box's level outside the bands and of the bands' levels (`+∞` if one is infinite).
    pub level: f64,
    /// The partitioned bands, in increasing frequency.
    pub bands: Vec<Band>,
    /// A normalised point of the whole box whose system is unstable (the centre of a
    /// sub-box), when one was met.
    pub unstable_point: Option<Vec<f64>>,
}

impl SplitBound {
    /// Sub-boxes over all bands.
    pub fn nboxes(&self) -> usize {
        self.bands.iter().map(|b| b.boxes.len()).sum()
    }
}

/// Sub-boxes narrower than this (in normalised units) are not split further.
const MIN_WIDTH: f64 = 1e-3;

/// The branch and bound of the module documentation. `root` is the certificate of the whole
/// box capped at `goal`; a sub-box sweep stops once its level would exceed `give_up`
/// ([`Sweep::give_up`]: `goal` when only whether the bound is under it matters, `∞` when a
/// finite bound of a box the budget leaves unsplit is wanted); `certify_box` certifies a
/// restricted system over a sweep (a band, uncapped); `bound_at` is the per-frequency bound
/// of a restricted system at ω (`+∞` when infinite), used to choose the split parameter (it
/// only ranks the candidates: cheaper scalings than the certificate's will do).
pub(crate) fn split_bound<C, B>(
    sys: &UncertainSystem,
    goal: f64,
    give_up: f64,
    root: &Certificate,
    max_boxes: usize,
    certify_box: C,
    bound_at: B,
) -> Result<SplitBound, RobustError>
where
    C: Fn(&UncertainSystem, Sweep) -> Result<Certificate, RobustError> + Sync,
    B: Fn(&UncertainSystem, f64) -> Result<f64, RobustError> + Sync,
{
    let mut bands = Vec::with_capacity(root.gaps.len());
    for gap in &root.gaps {
        let (band, unstable) = split_band(
            sys,
            (goal, give_up),
            gap,
            max_boxes,
            &certify_box,
            &bound_at,
        )?;
        bands.push(band);
        if unstable.is_some() {
            return Ok(SplitBound {
                level: f64::INFINITY,
                bands,
                unstable_point: unstable,
            });
        }
    }
    let level = bands.iter().map(Band::level).fold(root.level, f64::max);
    Ok(SplitBound {
        level,
        bands,
        unstable_point: None,
    })
}

/// The partition of one gap (see the module documentation), and an unstable sub-box centre
/// if one was met.
fn split_band<C, B>(
    sys: &UncertainSystem,
    (goal, give_up): (f64, f64),
    gap: &Gap,
    max_boxes: usize,
    certify_box: &C,
    bound_at: &B,
) -> Result<(Band, Option<Vec<f64>>), RobustError>
where
    C: Fn(&UncertainSystem, Sweep) -> Result<Certificate, RobustError> + Sync,
    B: Fn(&UncertainSystem, f64) -> Result<f64, RobustError> + Sync,
{
    let k = sys.parameters().len();
    let reps = sys.repetitions();
    let sweep = Sweep {
        from: gap.lo,
        to: gap.hi,
        cap: f64::INFINITY,
        give_up,
    };
    // The whole box over the band: above the cap somewhere, first to be split.
    let mut boxes = vec![SubBox {
        lo: vec![-1.0; k],
        hi: vec![1.0; k],
        certificate: Certificate::infinite(gap.omega),
    }];
    let band = |boxes: Vec<SubBox>| Band {
        lo: gap.lo,
        hi: gap.hi,
        boxes,
    };
    while boxes.len() < max_boxes {
        // The worst sub-box: the highest level, then (among those given up, level ∞) the
        // highest bound met.
        let key = |b: &SubBox| (b.level(), b.certificate.peak_value);
        let worst = (0..boxes.len())
            .max_by(|&i, &j| {
                let (a, b) = (key(&boxes[i]), key(&boxes[j]));
                a.0.total_cmp(&b.0)
                    .then(a.1.total_cmp(&b.1))
                    .then(j.cmp(&i))
            })
            .expect("at least one box");
        if boxes[worst].level() <= goal {
            break;
        }
        let parent = &boxes[worst];
        let candidates: Vec<usize> = (0..k)
            .filter(|&i| reps[i] > 0 && parent.hi[i] - parent.lo[i] > MIN_WIDTH)
            .collect();
        if candidates.is_empty() {
            break;
        }
        let halves = |i: usize| -> [(Vec<f64>, Vec<f64>); 2] {
            let mid = 0.5 * (parent.lo[i] + parent.hi[i]);
            let (mut hi1, mut lo2) = (parent.hi.clone(), parent.lo.clone());
            hi1[i] = mid;
            lo2[i] = mid;
            [(parent.lo.clone(), hi1), (lo2, parent.hi.clone())]
        };
        // The split parameter: the smallest larger-half bound at the parent's critical
        // frequency.
        let omega = parent.certificate.peak_omega;
        let scores: Vec<f64> = candidates
            .par_iter()
            .map(|&i| -> Result<f64, RobustError> {
                let mut worst_half = 0.0_f64;
                for (lo, hi) in halves(i) {
                    let sub = sys.restricted(&lo, &hi)?;
                    worst_half = worst_half.max(bound_at(&sub, omega)?);
                }
                Ok(worst_half)
            })
            .collect::<Result<_, _>>()?;
        let width = |i: usize| parent.hi[i] - parent.lo[i];
        let pick = (0..candidates.len())
            .min_by(|&a, &b| {
                let (sa, sb) = (scores[a], scores[b]);
                let key = |s: f64| if s.is_finite() { s } else { f64::MAX };
                key(sa)
                    .total_cmp(&key(sb))
                    .then(width(candidates[b]).total_cmp(&width(candidates[a])))
            })
            .map(|j| candidates[j])
            .expect("a candidate");
        let parts = halves(pick);
        let mut children = Vec::with_capacity(2);
        for (lo, hi) in parts {
            let sub = sys.restricted(&lo, &hi)?;
            if super::destabilise::nominal_is_unstable(&sub)? {
                let centre = lo.iter().zip(&hi).map(|(a, b)| 0.5 * (a + b)).collect();
                return Ok((band(boxes), Some(centre)));
            }
            // A sweep that cannot get past a frequency certifies nothing over the band:
            // the sub-box is split further.
            let certificate = match certify_box(&sub, sweep) {
                Err(RobustError::CertificationIncomplete { omega, .. }) => {
                    Certificate::infinite(omega)
                }
                other => other?,
            };
            children.push(SubBox {
                lo,
                hi,
                certificate,
            });
        }
        boxes.remove(worst);
        boxes.extend(children);
    }
    Ok((band(boxes), None))
}
