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
//! per-frequency [`Rank`]s at its critical frequency is smallest (finite bounds first; where
//! none is finite, a fallback bound, for the worst-case gain the μ of the Δ channels alone;
//! the widest on ties; the candidates are all the parameters at the whole box and every few
//! levels of splitting, otherwise the few its parent ranked best), and both halves are
//! certified over the band (a half's sweep stops at the first bound above the goal: that
//! half is split again whatever its level; the worst box is the one of highest level, then
//! of highest bound met; where a finite bound of every box is wanted, as for the worst-case
//! gain, the leaves left over the goal are certified to their own level at the end,
//! [`certify_given_up`]). A sub-box whose centre is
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

/// How a sub-box does at one frequency, to rank the candidate halvings: its per-frequency
/// bound, and a fallback that still orders the halvings where that bound is infinite.
///
/// The worst-case gain's bound is infinite wherever the scalings do not prove the Δ loop
/// well posed on the sub-box, i.e. wherever the μ bound of the Δ channels alone is not
/// below 1 (a pendulum mode whose frequency the parameters move). Among such halvings the
/// one of smallest μ bound is nearest to a finite gain bound; ranked by width alone they
/// would be split along an arbitrary parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rank {
    /// The per-frequency bound (`+∞` when infinite).
    pub bound: f64,
    /// A secondary bound that orders the halvings whose `bound` is infinite (`+∞`: none).
    pub fallback: f64,
}

impl Rank {
    /// A bound with no fallback.
    pub(crate) fn bound(bound: f64) -> Self {
        Self {
            bound,
            fallback: f64::INFINITY,
        }
    }

    /// The ranking's order: finite bounds by value, then infinite ones by fallback.
    fn order(&self, other: &Self) -> std::cmp::Ordering {
        let key = |r: &Self| {
            if r.bound.is_finite() {
                (0, r.bound)
            } else if r.fallback.is_nan() {
                (1, f64::INFINITY)
            } else {
                (1, r.fallback)
            }
        };
        let (a, b) = (key(self), key(other));
        a.0.cmp(&b.0).then(a.1.total_cmp(&b.1))
    }
}

/// Sub-boxes narrower than this (in normalised units) are not split further.
const MIN_WIDTH: f64 = 1e-3;

/// A sub-box ranks only the parameters its parent ranked best, this many of them: each
/// candidate costs two per-frequency bounds, and on a model of many parameters (FIREBall:
/// 19 candidates, 38 bounds of a 157-channel Δ, three quarters of a split's time) most of
/// them barely move the bound.
const SHORTLIST: usize = 6;

/// Every this many levels of splitting a sub-box ranks all the parameters again (from the
/// whole box, level 0), so that one that matters only in a smaller box is not missed.
const FULL_RANKING_EVERY: usize = 4;

/// A sub-box of the partition being built: its depth (splits from the whole box) and the
/// candidates its ranking is restricted to (`None`: all of them).
struct Node {
    sub: SubBox,
    depth: usize,
    shortlist: Option<Vec<usize>>,
}

/// The branch and bound of the module documentation. `root` is the certificate of the whole
/// box capped at `goal`; a sub-box sweep stops once its level would exceed `give_up`
/// ([`Sweep::give_up`]: `goal`, such a box being split anyway, or `∞` for a finite level
/// of every sub-box, at the cost of a full sweep of each); `certify_box` certifies a
/// restricted system over a sweep (a band, uncapped); `bound_at` is the per-frequency
/// [`Rank`] of a restricted system at ω, used to choose the split parameter (it only ranks
/// the candidates: cheaper scalings than the certificate's will do).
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
    B: Fn(&UncertainSystem, f64) -> Result<Rank, RobustError> + Sync,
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

/// Certifies, over their band and to their own level, the sub-boxes of `bound` whose sweep
/// gave up ([`Sweep::give_up`]) and that the box budget left unsplit, then recomputes the
/// level (`root_level`: that of the whole box outside the bands). A branch and bound that
/// wants a finite bound of every box (the worst-case gain) gives up at the goal while it
/// splits, so that a box it splits anyway costs only the first bound over the goal, and
/// pays for the full sweep of the leaves only. A box that is infinite (no scalings prove
/// well-posedness somewhere in the band) stays so.
pub(crate) fn certify_given_up<C>(
    sys: &UncertainSystem,
    bound: &mut SplitBound,
    root_level: f64,
    certify_box: C,
) -> Result<(), RobustError>
where
    C: Fn(&UncertainSystem, Sweep) -> Result<Certificate, RobustError> + Sync,
{
    for band in &mut bound.bands {
        let sweep = Sweep {
            from: band.lo,
            to: band.hi,
            cap: f64::INFINITY,
            give_up: f64::INFINITY,
        };
        for b in band
            .boxes
            .iter_mut()
            .filter(|b| b.level().is_infinite() && b.certificate.peak_value.is_finite())
        {
            let sub = sys.restricted(&b.lo, &b.hi)?;
            b.certificate = match certify_box(&sub, sweep) {
                Err(RobustError::CertificationIncomplete { omega, .. }) => {
                    Certificate::infinite(omega)
                }
                other => other?,
            };
        }
    }
    if bound.unstable_point.is_none() {
        bound.level = bound
            .bands
            .iter()
            .map(Band::level)
            .fold(root_level, f64::max);
    }
    Ok(())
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
    B: Fn(&UncertainSystem, f64) -> Result<Rank, RobustError> + Sync,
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
    let mut boxes = vec![Node {
        sub: SubBox {
            lo: vec![-1.0; k],
            hi: vec![1.0; k],
            certificate: Certificate::infinite(gap.omega),
        },
        depth: 0,
        shortlist: None,
    }];
    let band = |boxes: Vec<Node>| Band {
        lo: gap.lo,
        hi: gap.hi,
        boxes: boxes.into_iter().map(|n| n.sub).collect(),
    };
    while boxes.len() < max_boxes {
        // The worst sub-box: the highest level, then (among those given up, level ∞) the
        // highest bound met.
        let key = |n: &Node| (n.sub.level(), n.sub.certificate.peak_value);
        let worst = (0..boxes.len())
            .max_by(|&i, &j| {
                let (a, b) = (key(&boxes[i]), key(&boxes[j]));
                a.0.total_cmp(&b.0)
                    .then(a.1.total_cmp(&b.1))
                    .then(j.cmp(&i))
            })
            .expect("at least one box");
        if boxes[worst].sub.level() <= goal {
            break;
        }
        let node = &boxes[worst];
        let parent = &node.sub;
        let splittable = |i: usize| reps[i] > 0 && parent.hi[i] - parent.lo[i] > MIN_WIDTH;
        let mut candidates: Vec<usize> = match &node.shortlist {
            Some(list) if node.depth % FULL_RANKING_EVERY != 0 => {
                list.iter().copied().filter(|&i| splittable(i)).collect()
            }
            _ => Vec::new(),
        };
        if candidates.is_empty() {
            candidates = (0..k).filter(|&i| splittable(i)).collect();
        }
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
        let scores: Vec<Rank> = candidates
            .par_iter()
            .map(|&i| -> Result<Rank, RobustError> {
                let mut worst_half: Option<Rank> = None;
                for (lo, hi) in halves(i) {
                    let r = bound_at(&sys.restricted(&lo, &hi)?, omega)?;
                    if worst_half.is_none_or(|w| r.order(&w).is_gt()) {
                        worst_half = Some(r);
                    }
                }
                Ok(worst_half.expect("two halves"))
            })
            .collect::<Result<_, _>>()?;
        let width = |i: usize| parent.hi[i] - parent.lo[i];
        let mut order: Vec<usize> = (0..candidates.len()).collect();
        order.sort_by(|&a, &b| {
            scores[a]
                .order(&scores[b])
                .then(width(candidates[b]).total_cmp(&width(candidates[a])))
                .then(a.cmp(&b))
        });
        let pick = candidates[order[0]];
        let shortlist: Vec<usize> = order
            .iter()
            .take(SHORTLIST)
            .map(|&j| candidates[j])
            .collect();
        let depth = node.depth + 1;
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
            children.push(Node {
                sub: SubBox {
                    lo,
                    hi,
                    certificate,
                },
                depth,
                shortlist: Some(shortlist.clone()),
            });
        }
        boxes.remove(worst);
        boxes.extend(children);
    }
    Ok((band(boxes), None))
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::{AtomicUsize, Ordering};

    use faer::Mat;

    use super::*;
    use crate::StateSpace;
    use crate::uncertain::UncertainParameter;

    /// Ten parameters, one Δ channel each, on a stable one-state system (every sub-box
    /// centre is stable).
    fn ten_parameters() -> UncertainSystem {
        let k = 10;
        let m = StateSpace::new(
            Mat::from_fn(1, 1, |_, _| -1.0),
            Mat::from_fn(1, k, |_, _| 0.1),
            Mat::from_fn(k, 1, |_, _| 0.1),
            Mat::zeros(k, k),
        )
        .unwrap();
        let params = (0..k)
            .map(|i| UncertainParameter {
                name: format!("p{i}"),
                unit: String::new(),
                nominal: 0.0,
                lower: -1.0,
                upper: 1.0,
                angle: false,
            })
            .collect();
        UncertainSystem::new(m, params, (0..k).collect()).unwrap()
    }

    /// A bound that the first parameter's half-width `w₀` dominates: `0.1 + 1.8 w₀^{1/4}`
    /// plus `0.01` per unit half-width of the others (read off the restricted system's
    /// physical ranges). Over 1 until `w₀ = 1/32`: five levels of splitting along `p0`.
    fn model_bound(s: &UncertainSystem) -> f64 {
        let w: Vec<f64> = s
            .parameters()
            .iter()
            .map(|p| 0.5 * (p.upper - p.lower))
            .collect();
        0.1 + 1.8 * w[0].powf(0.25) + 0.01 * w[1..].iter().sum::<f64>()
    }

    /// A certificate of level `level` at 1 rad/s, without gaps.
    fn fixed(level: f64) -> Certificate {
        Certificate {
            level,
            peak_omega: 1.0,
            peak_value: level,
            intervals: Vec::new(),
            gaps: Vec::new(),
        }
    }

    /// The whole box's certificate: level 0.5, with the band 0.5–2 rad/s left open at `value`.
    fn root_with_band(value: f64) -> Certificate {
        let mut root = fixed(0.5);
        root.gaps.push(Gap {
            lo: 0.5,
            hi: 2.0,
            omega: 1.0,
            value,
        });
        root
    }

    #[test]
    fn sub_boxes_rank_their_parents_shortlist_and_all_parameters_every_few_levels() {
        let sys = ten_parameters();
        let root = root_with_band(model_bound(&sys));
        let calls = AtomicUsize::new(0);
        let out = split_bound(
            &sys,
            1.0,
            1.0,
            &root,
            64,
            |s, _| Ok(fixed(model_bound(s))),
            |s, _| {
                calls.fetch_add(1, Ordering::Relaxed);
                Ok(Rank::bound(model_bound(s)))
            },
        )
        .unwrap();
        assert!(out.level <= 1.0, "{}", out.level);
        let boxes = &out.bands[0].boxes;
        assert_eq!(boxes.len(), 32);
        for b in boxes {
            assert!((b.hi[0] - b.lo[0] - 2.0 / 32.0).abs() < 1e-12, "{b:?}");
            assert!((1..10).all(|i| b.lo[i] == -1.0 && b.hi[i] == 1.0), "{b:?}");
        }
        // Two bounds per candidate: the whole box ranks all 10 parameters, the 14 boxes of
        // levels 1–3 the 6 of their parent's shortlist, the 16 of level 4 all 10 again
        // (with all ten at every split: 31 × 20 = 620).
        assert_eq!(calls.load(Ordering::Relaxed), 20 + 14 * 12 + 16 * 20);
    }

    /// Half-width of parameter `i` of a restricted system, in the whole box's units.
    fn half_width(s: &UncertainSystem, i: usize) -> f64 {
        let p = &s.parameters()[i];
        0.5 * (p.upper - p.lower)
    }

    #[test]
    fn infinite_bounds_are_ranked_by_their_fallback() {
        // A gain that is only finite (0.9, under the goal 1) where a μ-like fallback
        // 0.5 + w₃ (w₃: half-width of p3) is below 1: two halvings of p3.
        let sys = ten_parameters();
        let fallback = |s: &UncertainSystem| 0.5 + half_width(s, 3);
        let gain = |s: &UncertainSystem| {
            if fallback(s) < 1.0 {
                0.9
            } else {
                f64::INFINITY
            }
        };
        let root = root_with_band(f64::INFINITY);
        let run = |with_fallback: bool| {
            split_bound(
                &sys,
                1.0,
                1.0,
                &root,
                8,
                |s, _| Ok(fixed(gain(s))),
                |s, _| {
                    Ok(Rank {
                        bound: gain(s),
                        fallback: if with_fallback {
                            fallback(s)
                        } else {
                            f64::INFINITY
                        },
                    })
                },
            )
            .unwrap()
        };
        let out = run(true);
        assert_eq!(out.level, 0.9);
        let boxes = &out.bands[0].boxes;
        assert_eq!(boxes.len(), 4);
        for b in boxes {
            assert!((b.hi[3] - b.lo[3] - 0.5).abs() < 1e-12, "{b:?}");
            assert!(
                (0..10)
                    .filter(|&i| i != 3)
                    .all(|i| b.lo[i] == -1.0 && b.hi[i] == 1.0)
            );
        }
        // Ranked by width alone, the halvings go along p0, p1, … and 8 boxes prove nothing.
        assert!(run(false).level.is_infinite());
    }
}
