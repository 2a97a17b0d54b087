//! The worst-case oracle of `skychain tune`: for the plant's current tunables, the parameter
//! point of the box where the tuned design is worst (the nominal, the vertices or a seeded
//! subset of them, seeded random points, greedy coordinate moves from the worst, and the
//! spectral-abscissa ascent of `skychain robust` for unstable points the samples missed),
//! every point evaluated exactly as `skychain analyze` does; when that finds nothing worse
//! than the loop's tolerance, the final check's random points as well
//! ([`settle_on_check`]), so the loop does not stop on a design its check rejects. A
//! point where the closed loop cannot be formed or analysed is no scenario to tune on (the
//! search passes over it) and the design is not shown to work there (the check counts it
//! as unstable).

use rayon::prelude::*;
use skychain_runtime::plant::GeneralizedPlant;
use skychain_runtime::robust::unstable_points_in_box;
use skychain_runtime::synthesis::PlantBridge;

use crate::analyze::evaluate;
use crate::sampling::sample_deltas;

/// Relative accuracy of the γ of the worst-case search and of the check.
pub(super) const SEARCH_TOL: f64 = 1e-6;
/// A hard requirement above its bound by more than this (relative) is violated (the
/// tuning's own feasibility tolerance).
const HARD_TOL: f64 = 1e-6;
/// At most this many vertices of the box are tried (all of them when `2^k` is at most this).
const MAX_VERTICES: usize = 64;

/// The points of one worst-case search: the nominal, the vertices (all, or a seeded subset)
/// and seeded random points.
pub(super) fn search_points(k: usize, samples: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut pts = vec![vec![0.0; k]];
    if k == 0 {
        return pts;
    }
    if k < 63 && (1usize << k) <= MAX_VERTICES {
        pts.extend((0..1usize << k).map(|b| {
            (0..k)
                .map(|i| if (b >> i) & 1 == 1 { 1.0 } else { -1.0 })
                .collect()
        }));
    } else {
        pts.extend(
            sample_deltas(k, MAX_VERTICES, seed ^ 0x7e57_5eed)
                .into_iter()
                .map(|d| d.into_iter().map(|x| x.signum()).collect()),
        );
    }
    pts.extend(sample_deltas(k, samples, seed));
    pts
}

/// Per point, the requirement values γ (`+∞` where the closed loop is unstable), or `None`
/// where it cannot be evaluated.
pub(super) type PointGammas = Vec<Option<Vec<f64>>>;

/// The γ of every requirement at each point, in parallel (`+∞` where the loop is
/// unstable), `None` where the closed loop cannot be formed or analysed there (an ill-posed
/// algebraic loop, a decomposition that fails). Such a point is no scenario the tuning
/// could work on (the search passes over it), and the design is not shown to work there
/// (the check counts it as unstable). Fails only when the closed loop of the tunables
/// cannot be formed at all.
pub(super) fn gammas_at(
    plant: &GeneralizedPlant,
    points: &[Vec<f64>],
) -> Result<PointGammas, String> {
    let closed = plant
        .closed_loop()
        .map_err(|e| format!("the closed loop of the current tunables: {e}"))?;
    let nreq = plant.requirements.len();
    Ok(points
        .par_iter()
        .map(|d| match evaluate(plant, &closed, d, false, SEARCH_TOL) {
            Ok(p) if p.stable => Some(p.gammas),
            Ok(_) => Some(vec![f64::INFINITY; nreq]),
            Err(_) => None,
        })
        .collect())
}

/// How much worse than the tuned values a point is: `max(f/f_tuned, g/max(1, g_tuned))` in
/// synthesis units (constraints divided by their bound).
fn score(bridge: &PlantBridge, plant: &GeneralizedPlant, gammas: &[f64], f0: f64, g0: f64) -> f64 {
    let mut s = 0.0_f64;
    for ((r, g), b) in plant.requirements.iter().zip(gammas).zip(&bridge.bounds) {
        let v = g / b;
        let rel = if r.objective {
            v / f0.max(1e-300)
        } else {
            v / g0.max(1.0)
        };
        s = s.max(if rel.is_nan() { f64::INFINITY } else { rel });
    }
    s
}

/// The outcome of one worst-case search ([`worst_point`]).
pub(super) struct Worst {
    /// The worst point found (normalised δ).
    pub(super) delta: Vec<f64>,
    /// Closed-loop γ evaluations (the abscissa ascent counts as one).
    pub(super) evals: usize,
    /// Points that could not be evaluated ([`gammas_at`]).
    pub(super) failed: usize,
    /// Its [`score`] (`+∞` for an unstable point).
    pub(super) score: f64,
}

/// The point of `points` that scores worst ([`score`]; the first point if none can be
/// evaluated), its score, and the number of points that could not be evaluated.
fn best_of(
    bridge: &PlantBridge,
    plant: &GeneralizedPlant,
    points: &[Vec<f64>],
    f0: f64,
    g0: f64,
) -> Result<(Vec<f64>, f64, usize), String> {
    let gs = gammas_at(plant, points)?;
    let failed = gs.iter().filter(|g| g.is_none()).count();
    let (i, best_score) =
        worst_scored(bridge, plant, &gs, f0, g0).unwrap_or((0, f64::NEG_INFINITY));
    Ok((points[i].clone(), best_score, failed))
}

/// The index and [`score`] of the worst-scoring evaluated point of `gs` (the first of
/// equals); `None` if none was evaluated.
fn worst_scored(
    bridge: &PlantBridge,
    plant: &GeneralizedPlant,
    gs: &[Option<Vec<f64>>],
    f0: f64,
    g0: f64,
) -> Option<(usize, f64)> {
    let mut worst: Option<(usize, f64)> = None;
    for (i, g) in gs.iter().enumerate() {
        let Some(g) = g else { continue };
        let s = score(bridge, plant, g, f0, g0);
        if worst.is_none_or(|(_, w)| s > w) {
            worst = Some((i, s));
        }
    }
    worst
}

/// The worst point for the plant's current tunables: the best of the search points,
/// refined by greedy coordinate moves (to the bounds and by ±0.25), two passes; when all
/// of those are stable, an unstable point found by the abscissa ascent
/// ([`unstable_point`]) instead. Points that cannot be evaluated are passed over (and
/// counted); fails when none of the search points can be.
pub(super) fn worst_point(
    bridge: &PlantBridge,
    plant: &GeneralizedPlant,
    points: &[Vec<f64>],
    f0: f64,
    g0: f64,
) -> Result<Worst, String> {
    let (mut best, mut best_score, mut failed) = best_of(bridge, plant, points, f0, g0)?;
    let mut evals = points.len();
    if failed == points.len() {
        return Err(format!(
            "the closed loop could not be evaluated at any of the {failed} search points"
        ));
    }
    if !best_score.is_finite() {
        return Ok(Worst {
            delta: best,
            evals,
            failed,
            score: best_score,
        });
    }
    let k = best.len();
    for _ in 0..2 {
        let mut trials = Vec::with_capacity(4 * k);
        for i in 0..k {
            for t in [1.0, -1.0, best[i] + 0.25, best[i] - 0.25] {
                let t = f64::clamp(t, -1.0, 1.0);
                if t != best[i] {
                    let mut d = best.clone();
                    d[i] = t;
                    trials.push(d);
                }
            }
        }
        if trials.is_empty() {
            break;
        }
        let gs = gammas_at(plant, &trials)?;
        evals += trials.len();
        failed += gs.iter().filter(|g| g.is_none()).count();
        let mut improved = false;
        for (d, g) in trials.iter().zip(&gs) {
            let Some(g) = g else { continue };
            let s = score(bridge, plant, g, f0, g0);
            if s > best_score * (1.0 + 1e-9) {
                best = d.clone();
                best_score = s;
                improved = true;
            }
        }
        if !improved || !best_score.is_finite() {
            break;
        }
    }
    if best_score.is_finite() {
        let mut starts = points.to_vec();
        starts.push(best.clone());
        if let Some(d) = unstable_point(plant, &starts)? {
            return Ok(Worst {
                delta: d,
                evals: evals + 1,
                failed,
                score: f64::INFINITY,
            });
        }
    }
    Ok(Worst {
        delta: best,
        evals,
        failed,
        score: best_score,
    })
}

/// The oracle's answer when its search finds nothing worse than the tolerance allows
/// (`w.score ≤ 1 + tolerance`, so that the loop may stop on it): the final check's points
/// (`check`) are searched too, so that the loop does not stop on a design its own check
/// rejects. A check point that violates a hard requirement (the largest violation) is the
/// answer, else the worse of `w` and the check's worst point. The check's values, when
/// computed, are left in `evaluated` (the final check of the same design reuses them).
pub(super) fn settle_on_check(
    bridge: &PlantBridge,
    plant: &GeneralizedPlant,
    check: &[Vec<f64>],
    w: Worst,
    (f0, g0, tolerance): (f64, f64, f64),
    evaluated: &mut Option<PointGammas>,
) -> Result<Worst, String> {
    *evaluated = None;
    if w.score > 1.0 + tolerance || check.is_empty() {
        return Ok(w);
    }
    let gs = gammas_at(plant, check)?;
    let evals = w.evals + check.len();
    let failed = w.failed + gs.iter().filter(|g| g.is_none()).count();
    // The largest violation of a hard bound, else the worst score if above `w`'s.
    let mut violation = (1.0 + HARD_TOL, None);
    for (i, g) in gs.iter().enumerate() {
        let Some(g) = g else { continue };
        for ((r, v), b) in plant.requirements.iter().zip(g).zip(&bridge.bounds) {
            if !r.objective && (v / b > violation.0 || v.is_nan()) {
                violation = (if v.is_nan() { f64::INFINITY } else { v / b }, Some(i));
            }
        }
    }
    let worst = worst_scored(bridge, plant, &gs, f0, g0).filter(|&(_, s)| s > w.score);
    let answer = match violation.1.or(worst.map(|(i, _)| i)) {
        Some(i) => Worst {
            delta: check[i].clone(),
            evals,
            failed,
            score: score(bridge, plant, gs[i].as_deref().unwrap_or_default(), f0, g0),
        },
        None => Worst { evals, failed, ..w },
    };
    *evaluated = Some(gs);
    Ok(answer)
}

/// An unstable point of the box that the samples and coordinate moves missed: the spectral
/// abscissa ascent of `robstab` ([`unstable_points_in_box`], from the starts of largest
/// abscissa), kept only when [`evaluate`] also finds the closed loop unstable there (its
/// test, hidden modes at s = 0 removed, is the one the tuning is checked with); a point
/// `evaluate` cannot analyse is not kept.
pub(super) fn unstable_point(
    plant: &GeneralizedPlant,
    starts: &[Vec<f64>],
) -> Result<Option<Vec<f64>>, String> {
    let closed = plant
        .closed_loop()
        .map_err(|e| format!("the closed loop of the current tunables: {e}"))?;
    let found = unstable_points_in_box(&closed, starts, 1.0)
        .map_err(|e| format!("spectral-abscissa ascent: {e}"))?;
    Ok(found
        .into_iter()
        .find(|d| evaluate(plant, &closed, d, false, SEARCH_TOL).is_ok_and(|p| !p.stable)))
}
