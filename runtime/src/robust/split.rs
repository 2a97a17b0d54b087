//! Branch and bound over the parameter box: a certified upper bound over `[−1, 1]^k` as
//! the largest of certified bounds over sub-boxes (MATLAB `wcgain` does the same).
//!
//! D,G scalings of repeated real parameters are conservative, the more so the wider the
//! box and the more repeated the parameters; over a smaller box the bound tightens. The
//! supremum over the box is the largest supremum over any cover of it, so certified bounds
//! of the sub-boxes of a partition give a certified bound of the box. Each sub-box is a
//! renormalised [`UncertainSystem::restricted`], certified like the whole box.
//!
//! The driver: start from the whole box and its certificate; while the largest sub-box
//! bound exceeds the attained lower bound by more than the tolerance and the box budget
//! allows, split that sub-box in two halves along the parameter for which the larger of the
//! halves' per-frequency bounds at its critical frequency is smallest (the widest on ties
//! or when none is finite), and certify both halves. A sub-box whose centre is unstable
//! ends the search: the box is not robustly stable, and the centre is the witness.

use rayon::prelude::*;

use super::RobustError;
use super::certificate::Certificate;
use crate::uncertain::UncertainSystem;

/// Options of the box splitting.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitOptions {
    /// The most sub-boxes of the partition (default 1: no splitting).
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

/// One sub-box `lo ≤ δ ≤ hi` of the normalised box with its certificate.
#[derive(Debug, Clone, PartialEq)]
pub struct SubBox {
    /// Lower corner (normalised δ of the whole box).
    pub lo: Vec<f64>,
    /// Upper corner.
    pub hi: Vec<f64>,
    /// Its certificate (level `+∞` when none is finite).
    pub certificate: Certificate,
}

impl SubBox {
    /// The certified bound over the sub-box.
    pub fn level(&self) -> f64 {
        self.certificate.level
    }
}

/// The outcome of [`split_bound`].
#[derive(Debug, Clone, PartialEq)]
pub struct SplitBound {
    /// The certified bound over the whole box: the largest sub-box level (`+∞` if one is
    /// infinite).
    pub level: f64,
    /// The partition, in the order it was produced.
    pub boxes: Vec<SubBox>,
    /// A normalised point of the whole box whose system is unstable (the centre of a
    /// sub-box), when one was met.
    pub unstable_point: Option<Vec<f64>>,
}

/// Sub-boxes narrower than this (in normalised units) are not split further.
const MIN_WIDTH: f64 = 1e-3;

/// The branch and bound of the module documentation. `root` is the certificate of the whole
/// box; `certify_box` certifies a restricted system; `bound_at` is the per-frequency bound of
/// a restricted system at ω (`+∞` when infinite), used to choose the split parameter.
pub(crate) fn split_bound<C, B>(
    sys: &UncertainSystem,
    lower: f64,
    root: Certificate,
    opts: &SplitOptions,
    certify_box: C,
    bound_at: B,
) -> Result<SplitBound, RobustError>
where
    C: Fn(&UncertainSystem) -> Result<Certificate, RobustError> + Sync,
    B: Fn(&UncertainSystem, f64) -> Result<f64, RobustError> + Sync,
{
    if !(opts.tolerance >= 0.0 && opts.tolerance.is_finite() && opts.max_boxes >= 1) {
        return Err(RobustError::InvalidOption(format!(
            "box splitting: the tolerance must be a non-negative number and the box budget at least 1, got {} and {}",
            opts.tolerance, opts.max_boxes
        )));
    }
    let k = sys.parameters().len();
    let reps = sys.repetitions();
    let mut boxes = vec![SubBox {
        lo: vec![-1.0; k],
        hi: vec![1.0; k],
        certificate: root,
    }];
    let goal = lower * (1.0 + opts.tolerance);
    while boxes.len() < opts.max_boxes {
        let (worst, level) = boxes
            .iter()
            .enumerate()
            .map(|(i, b)| (i, b.level()))
            .fold((0, f64::NEG_INFINITY), |a, x| if x.1 > a.1 { x } else { a });
        if level <= goal {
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
            let abscissa = crate::analysis::spectral_abscissa(sub.interconnection())?;
            if abscissa >= 0.0 {
                let centre = lo.iter().zip(&hi).map(|(a, b)| 0.5 * (a + b)).collect();
                return Ok(SplitBound {
                    level: f64::INFINITY,
                    boxes,
                    unstable_point: Some(centre),
                });
            }
            let certificate = certify_box(&sub)?;
            children.push(SubBox {
                lo,
                hi,
                certificate,
            });
        }
        boxes.remove(worst);
        boxes.extend(children);
    }
    let level = boxes
        .iter()
        .map(SubBox::level)
        .fold(f64::NEG_INFINITY, f64::max);
    Ok(SplitBound {
        level,
        boxes,
        unstable_point: None,
    })
}
