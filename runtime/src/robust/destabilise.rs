//! The search for destabilising parameter points behind the upper bound of
//! [`super::robstab`]: probes of the closed loop `F_u(M, Δ(δ))` by its poles, rays from the
//! certified lower bound outwards, and the projected ascent of the spectral abscissa (see
//! the module documentation of [`super::robstab`] for the method).

use faer::linalg::solvers::{PartialPivLu, Solve};
use faer::{Mat, c64};
use rayon::prelude::*;

use super::RobustError;
use super::montecarlo::{box_vertices, sample_delta};
use super::robstab::RobstabOptions;
use crate::LtiError;
use crate::uncertain::UncertainSystem;

/// A pole with `Re λ ≤ 1e-11 |λ| + MARGINAL` (rad/s) is not a crossing. A mode at s = 0
/// that no δ moves (a free yaw the hidden-mode removal left, up to rounding) comes out at
/// `±1e-16`-ish with a sign set by rounding; taken for unstable it made the scan report a
/// "destabilising" point next to the certified lower bound (FIREBall: [0.48141, 0.48155]
/// at 0 rad/s, while the closed loop at twice that point has no pole right of −0.001 but
/// the free integrator). A genuine crossing beyond the verified step `ε` moves a pole by
/// far more than 1e-9 rad/s (a time constant of 30 years).
const MARGINAL: f64 = 1e-9;

/// What the closed loop `F_u(M, Δ(δ))` is at one point of a ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Probe {
    Stable,
    /// Unstable: `Re` and `|Im|` of the rightmost pole (an ill-posed point counts as
    /// unstable, with `∞`).
    Unstable(f64, f64),
    /// The point could not be evaluated (a decomposition did not converge, a non-finite
    /// realisation...): far outside the box the closed loop can be numerically wild. It is
    /// neither stable nor destabilising; a ray ends there.
    Unevaluable,
}

/// Probes `F_u(M, Δ(δ))`. Numerical failures become [`Probe::Unevaluable`]; errors that
/// mean a defect of the system (sizes, unknown signals) are passed on.
pub(super) fn probe(sys: &UncertainSystem, delta: &[f64]) -> Result<Probe, RobustError> {
    let numerical = |e: &LtiError| {
        matches!(
            e,
            LtiError::NonFinite { .. }
                | LtiError::NonConvergence { .. }
                | LtiError::Decomposition { .. }
                | LtiError::Singular { .. }
        )
    };
    let g = match sys.at_delta(delta) {
        Ok(g) => g,
        Err(LtiError::IllPosed { .. }) => return Ok(Probe::Unstable(f64::INFINITY, f64::INFINITY)),
        Err(e) if numerical(&e) => return Ok(Probe::Unevaluable),
        Err(e) => return Err(e.into()),
    };
    let poles = match crate::analysis::poles(&g) {
        Ok(p) => p,
        Err(e) if numerical(&e) => return Ok(Probe::Unevaluable),
        Err(e) => return Err(e.into()),
    };
    let worst = poles.iter().copied().max_by(|a, b| a.re.total_cmp(&b.re));
    Ok(match worst {
        Some(z) if is_crossing(z) => Probe::Unstable(z.re, z.im.abs()),
        _ => Probe::Stable,
    })
}

pub(super) fn scaled(v: &[f64], k: f64) -> Vec<f64> {
    v.iter().map(|x| x * k).collect()
}

/// The first destabilising `κ` along a ray in `(k0, cap]`, `at(κ)` probing the point `κ v`:
/// `(κ_stable, κ_unstable)` bracketing the crossing to 1e-12 relative, or `None`. The scan
/// ends at the first unevaluable point (no crossing on that ray); an unevaluable point met
/// while bisecting ends the bisection with the bracket found so far, whose unstable end
/// was evaluated.
fn ray_crossing(
    mut at: impl FnMut(f64) -> Result<Probe, RobustError>,
    k0: f64,
    cap: f64,
) -> Result<Option<(f64, f64)>, RobustError> {
    let mut lo = k0;
    let mut hi = None;
    let mut k = k0;
    while k < cap {
        k = (k * 1.02).min(cap);
        match at(k)? {
            Probe::Unstable(..) => {
                hi = Some(k);
                break;
            }
            Probe::Unevaluable => return Ok(None),
            Probe::Stable => lo = k,
        }
    }
    let Some(mut hi) = hi else { return Ok(None) };
    while hi - lo > 1e-12 * hi {
        let mid = 0.5 * (lo + hi);
        match at(mid)? {
            Probe::Unstable(..) => hi = mid,
            Probe::Stable => lo = mid,
            Probe::Unevaluable => break,
        }
    }
    Ok(Some((lo, hi)))
}

/// Margin along a direction in the ∞-norm (`κ · ‖v‖∞`), `∞` if none below the cap.
fn ray_margin(sys: &UncertainSystem, v: &[f64], k0: f64, cap: f64) -> Result<f64, RobustError> {
    let nv = v.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
    if nv == 0.0 {
        return Ok(f64::INFINITY);
    }
    let crossing = ray_crossing(|k| probe(sys, &scaled(v, k)), k0 / nv, cap / nv)?;
    Ok(crossing.map_or(f64::INFINITY, |(_, hi)| hi * nv))
}

/// The shared test of a sub-box centre in [`super::split`]: the nominal of `sys` is
/// unstable, with the tolerance of [`probe`].
pub(crate) fn nominal_is_unstable(sys: &UncertainSystem) -> Result<bool, RobustError> {
    let zero = vec![0.0; sys.parameters().len()];
    Ok(matches!(probe(sys, &zero)?, Probe::Unstable(..)))
}

/// Starting points of the abscissa ascent.
const ASCENT_STARTS: usize = 8;

/// Iterations of each abscissa ascent.
const ASCENT_ITERATIONS: usize = 60;

/// Whether a pole counts as unstable (the test of [`probe`]).
fn is_crossing(z: c64) -> bool {
    z.re > 1e-11 * z.norm() + MARGINAL
}

/// The spectral abscissa `α` of `F_u(M, Δ(δ))` and its gradient in δ, from the rightmost
/// pole that is not a fixed mode at zero (`|λ| ≤` [`MARGINAL`]). With
/// `A(δ) = A + B₁ Δ (I − D₁₁ Δ)⁻¹ C₁`,
/// `∂A/∂δ_i = B₁ (I − Δ D₁₁)⁻¹ E_i (I − D₁₁ Δ)⁻¹ C₁` (`E_i` selects the channels of δ_i),
/// and `∂λ = wᵀ ∂A x / (wᵀ x)` for the right and left eigenvectors `x`, `w` of the pole:
/// `∂α/∂δ_i = Re Σ_{c ∈ δ_i} p_c q_c / (wᵀ x)` with `p = wᵀ B₁ (I − Δ D₁₁)⁻¹`,
/// `q = (I − D₁₁ Δ)⁻¹ C₁ x`. `None` where the point cannot be evaluated (ill-posed, a
/// decomposition failed, a defective pole) or every pole is a fixed zero.
fn abscissa_and_gradient(
    sys: &UncertainSystem,
    delta: &[f64],
) -> Result<Option<(f64, Vec<f64>)>, RobustError> {
    let Ok(g) = sys.at_delta(delta) else {
        return Ok(None);
    };
    let n = g.nstates();
    let pick = |s: &[c64]| {
        (0..s.len())
            .filter(|&i| s[i].norm() > MARGINAL)
            .max_by(|&i, &j| {
                s[i].re
                    .total_cmp(&s[j].re)
                    .then(s[i].im.total_cmp(&s[j].im))
            })
    };
    let Ok(Some(t)) = crate::eig::eigen_triple(g.a(), "closed-loop A", pick) else {
        return Ok(None);
    };
    let (lambda, x, w, den) = (t.value, &t.right, &t.left, t.dot);
    // A defective pole (orthogonal eigenvectors) or a NaN: no gradient.
    if den.norm().is_nan() || den.norm() <= 1e-12 * w.norm_l2() * x.norm_l2() {
        return Ok(None);
    }
    let m = sys.interconnection();
    let q = sys.nchannels();
    let dv = sys.delta_block(delta)?;
    let d11 = m.d().submatrix(0, 0, q, q);
    // q = (I − D₁₁Δ)⁻¹ C₁x and pᵀ = (I − ΔD₁₁)⁻ᵀ B₁ᵀw = (I − D₁₁ᵀΔ)⁻¹ B₁ᵀw, complex right
    // sides solved as two real ones.
    let eye = |i: usize, j: usize| f64::from(u8::from(i == j));
    let lu_q = Mat::from_fn(q, q, |i, j| eye(i, j) - d11[(i, j)] * dv[(j, j)]).partial_piv_lu();
    let lu_p = Mat::from_fn(q, q, |i, j| eye(i, j) - d11[(j, i)] * dv[(j, j)]).partial_piv_lu();
    let c1x: Vec<c64> = (0..q)
        .map(|c| (0..n).map(|i| x[i] * m.c()[(c, i)]).sum())
        .collect();
    let wb1: Vec<c64> = (0..q)
        .map(|c| (0..n).map(|i| w[i] * m.b()[(i, c)]).sum())
        .collect();
    let solve = |lu: &PartialPivLu<f64>, r: &[c64]| -> Vec<c64> {
        let re = lu.solve(Mat::from_fn(q, 1, |i, _| r[i].re));
        let im = lu.solve(Mat::from_fn(q, 1, |i, _| r[i].im));
        (0..q).map(|i| c64::new(re[(i, 0)], im[(i, 0)])).collect()
    };
    let qv = solve(&lu_q, &c1x);
    let pv = solve(&lu_p, &wb1);
    let mut grad = vec![0.0; sys.parameters().len()];
    for (c, &i) in sys.channels().iter().enumerate() {
        grad[i] += (pv[c] * qv[c] / den).re;
    }
    if grad.iter().any(|g| !g.is_finite()) || !lambda.re.is_finite() {
        return Ok(None);
    }
    Ok(Some((lambda.re, grad)))
}

/// Projected gradient ascent of the spectral abscissa over `[−κ, κ]^n` from `start`: the
/// first point whose rightmost pole is a crossing, or `None` when the ascent stalls first.
fn ascend_abscissa(
    sys: &UncertainSystem,
    start: Vec<f64>,
    kappa: f64,
) -> Result<Option<Vec<f64>>, RobustError> {
    let clamp =
        |x: Vec<f64>| -> Vec<f64> { x.into_iter().map(|v| v.clamp(-kappa, kappa)).collect() };
    let mut x = clamp(start);
    let Some((mut a, mut g)) = abscissa_and_gradient(sys, &x)? else {
        return Ok(None);
    };
    let mut t = 0.1 * kappa;
    for _ in 0..ASCENT_ITERATIONS {
        if a > 0.0 && matches!(probe(sys, &x)?, Probe::Unstable(..)) {
            return Ok(Some(x));
        }
        let gn = g.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        if gn == 0.0 {
            break;
        }
        let mut moved = false;
        while t > 1e-9 * kappa {
            let y = clamp(x.iter().zip(&g).map(|(xi, gi)| xi + t * gi / gn).collect());
            match abscissa_and_gradient(sys, &y)? {
                Some((ay, gy)) if ay > a => {
                    (x, a, g) = (y, ay, gy);
                    t = (2.0 * t).min(kappa);
                    moved = true;
                    break;
                }
                _ => t /= 3.0,
            }
        }
        if !moved {
            break;
        }
    }
    Ok((a > 0.0 && matches!(probe(sys, &x)?, Probe::Unstable(..))).then_some(x))
}

/// The unstable points the abscissa ascent over `[−κ, κ]^n` reaches from the
/// eight candidates of largest spectral abscissa (each clamped to the box; ties
/// and order as given), one ascent per start, in parallel: each point returned has a
/// closed-loop pole in the open right half-plane (the test of the rays), in the order of
/// its start's abscissa. Empty when every ascent stalls on stable points. With `κ = 1`
/// and sampled points of the box as candidates it finds the narrow tongues, where two
/// lightly damped modes coalesce, that sampling and coordinate moves miss.
pub fn unstable_points_in_box(
    sys: &UncertainSystem,
    candidates: &[Vec<f64>],
    kappa: f64,
) -> Result<Vec<Vec<f64>>, RobustError> {
    let mut starts: Vec<(f64, Vec<f64>)> = candidates
        .par_iter()
        .map(|d| {
            let x: Vec<f64> = d.iter().map(|v| v.clamp(-kappa, kappa)).collect();
            let a = abscissa_and_gradient(sys, &x)?.map_or(f64::NEG_INFINITY, |(a, _)| a);
            Ok((a, x))
        })
        .collect::<Result<_, RobustError>>()?;
    // A stable sort keeps the given order among equal abscissas (deterministic).
    starts.sort_by(|a, b| b.0.total_cmp(&a.0));
    starts.truncate(ASCENT_STARTS);
    let reached: Vec<Option<Vec<f64>>> = starts
        .par_iter()
        .map(|(_, x)| ascend_abscissa(sys, x.clone(), kappa))
        .collect::<Result<_, _>>()?;
    Ok(reached.into_iter().flatten().collect())
}

/// A verified destabilising point along the rays of the module documentation, from the
/// certified lower bound `lower` outwards, with `|Im|` of its crossing pole.
pub(super) fn destabilising_point(
    sys: &UncertainSystem,
    opts: &RobstabOptions,
    lower: f64,
) -> Result<Option<(Vec<f64>, f64)>, RobustError> {
    let k = sys.parameters().len();
    // Directions.
    let k0 = lower.max(1e-9);
    let cap = k0 * opts.max_ratio;
    let mut dirs: Vec<Vec<f64>> = Vec::new();
    dirs.extend(box_vertices(k, opts.max_vertices, opts.seed ^ 0xd1_5ab1e));
    dirs.extend((0..opts.random_directions).map(|i| sample_delta(k, opts.seed, i)));
    let margins: Vec<f64> = dirs
        .par_iter()
        .map(|v| ray_margin(sys, v, k0, cap))
        .collect::<Result<_, _>>()?;
    let (ibest, mut best) =
        margins.iter().enumerate().fold(
            (0, f64::INFINITY),
            |acc, (i, &m)| if m < acc.1 { (i, m) } else { acc },
        );
    let mut v = dirs[ibest].clone();
    let nv = v.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
    v.iter_mut().for_each(|x| *x /= nv);
    // Abscissa ascent inside [−κ, κ]^n (module documentation).
    let kappa = best.min(1.0);
    if kappa > k0 {
        let starts: Vec<Vec<f64>> = dirs
            .iter()
            .map(|d| {
                let nd = d.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
                scaled(d, kappa / nd)
            })
            .collect();
        for x in unstable_points_in_box(sys, &starts, kappa)? {
            // The ray through x, scanned up to x itself (unstable).
            let nx = x.iter().fold(0.0_f64, |a, y| a.max(y.abs()));
            let m = ray_margin(sys, &x, k0, nx)?;
            if m < best {
                best = m;
                v = x.iter().map(|y| y / nx).collect();
            }
        }
    }
    // No ray and no ascent found a crossing.
    if !best.is_finite() {
        return Ok(None);
    }
    // Coordinate refinement (golden section on each v_i in a shrinking bracket around its
    // value), for few parameters.
    if k <= 12 {
        let r = 0.5 * (5f64.sqrt() - 1.0);
        for width in [1.0, 0.1, 0.01, 0.01] {
            for i in 0..k {
                let eval = |x: f64, v: &[f64]| -> Result<f64, RobustError> {
                    let mut w = v.to_vec();
                    w[i] = x;
                    ray_margin(sys, &w, k0, best * 1.5)
                };
                let (mut a, mut b) = ((v[i] - width).max(-1.0), (v[i] + width).min(1.0));
                let (mut x1, mut x2) = (b - r * (b - a), a + r * (b - a));
                let (mut f1, mut f2) = (eval(x1, &v)?, eval(x2, &v)?);
                for _ in 0..12 {
                    if f1 < f2 {
                        b = x2;
                        x2 = x1;
                        f2 = f1;
                        x1 = b - r * (b - a);
                        f1 = eval(x1, &v)?;
                    } else {
                        a = x1;
                        x1 = x2;
                        f1 = f2;
                        x2 = a + r * (b - a);
                        f2 = eval(x2, &v)?;
                    }
                }
                let (x, f) = if f1 < f2 { (x1, f1) } else { (x2, f2) };
                if f < best * (1.0 - 1e-9) {
                    best = f;
                    v[i] = x;
                }
            }
        }
    }
    // The verified point.
    let nv = v.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
    let crossing = ray_crossing(|k| probe(sys, &scaled(&v, k)), k0 / nv, 2.0 * best / nv)?;
    let Some((_, khi)) = crossing else {
        return Ok(None);
    };
    let mut point = scaled(&v, khi * (1.0 + opts.verify_factor));
    let mut pole = probe(sys, &point)?;
    if !matches!(pole, Probe::Unstable(..)) {
        point = scaled(&v, khi);
        pole = probe(sys, &point)?;
    }
    let Probe::Unstable(_, w) = pole else {
        return Ok(None);
    };
    Ok(Some((point, w)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::StateSpace;

    /// A ray that is stable up to 2, unstable on (2, 3) and unevaluable from 3.
    fn toy(k: f64) -> Result<Probe, RobustError> {
        Ok(if k >= 3.0 {
            Probe::Unevaluable
        } else if k > 2.0 {
            Probe::Unstable(k - 2.0, 1.0)
        } else {
            Probe::Stable
        })
    }

    #[test]
    fn a_ray_crossing_is_bracketed_before_the_unevaluable_region() {
        let (lo, hi) = ray_crossing(toy, 1.0, 100.0).unwrap().unwrap();
        assert!(lo <= 2.0 && hi > 2.0 && hi - lo <= 1e-11 * hi, "{lo} {hi}");
    }

    #[test]
    fn an_unevaluable_point_ends_the_ray_without_a_crossing() {
        // Starting beyond the unstable window: the first probes are unevaluable.
        assert_eq!(ray_crossing(toy, 3.5, 100.0).unwrap(), None);
        // A ray that is stable, then unevaluable, then unstable: the scan stops at the
        // unevaluable point and reports nothing.
        let wild = |k: f64| -> Result<Probe, RobustError> {
            Ok(match k {
                k if k < 2.0 => Probe::Stable,
                k if k < 2.5 => Probe::Unevaluable,
                _ => Probe::Unstable(1.0, 0.0),
            })
        };
        assert_eq!(ray_crossing(wild, 1.0, 100.0).unwrap(), None);
    }

    /// A mode at +1e-14 rad/s that no δ moves (rounding of a free integrator) is no
    /// crossing; a pole that δ pushes to +1e-3 is.
    #[test]
    fn a_pole_at_zero_up_to_rounding_is_not_a_crossing() {
        use faer::Mat;
        // States (x1, x2): x1' = 1e-14 x1 (fixed), x2' = −x2 + w, z = 2 x2: at δ,
        // x2' = (−1 + 2δ) x2, unstable beyond δ = 0.5.
        let m = StateSpace::new(
            Mat::from_fn(2, 2, |i, j| match (i, j) {
                (0, 0) => 1e-14,
                (1, 1) => -1.0,
                _ => 0.0,
            }),
            Mat::from_fn(2, 1, |i, _| f64::from(i == 1)),
            Mat::from_fn(1, 2, |_, j| if j == 1 { 2.0 } else { 0.0 }),
            Mat::zeros(1, 1),
        )
        .unwrap();
        let p = crate::uncertain::UncertainParameter {
            name: "k".into(),
            unit: String::new(),
            nominal: 1.0,
            lower: 0.0,
            upper: 2.0,
            angle: false,
        };
        let sys = UncertainSystem::new(m, vec![p], vec![0]).unwrap();
        assert_eq!(probe(&sys, &[0.3]).unwrap(), Probe::Stable);
        assert!(matches!(probe(&sys, &[0.5005]).unwrap(), Probe::Unstable(re, _) if re > 9e-4));
    }

    /// Two coupled oscillators (ω ≈ 1 and 1.3 rad/s, ζ ≈ 0.02) with three Δ channels (the
    /// first parameter twice) and a non-zero `D₁₁`: the abscissa gradient agrees with
    /// central differences of the poles.
    #[test]
    fn the_abscissa_gradient_matches_finite_differences() {
        use faer::Mat;
        let a = Mat::from_fn(4, 4, |i, j| match (i, j) {
            (0, 2) | (1, 3) => 1.0,
            (2, 0) => -1.0,
            (3, 1) => -1.69,
            (2, 2) => -0.04,
            (3, 3) => -0.05,
            (2, 1) | (3, 0) => 0.1,
            _ => 0.0,
        });
        let b = Mat::from_fn(4, 3, |i, j| {
            if i >= 2 {
                0.3 + 0.2 * (i + j) as f64 * if j == 1 { -1.0 } else { 1.0 }
            } else {
                0.0
            }
        });
        let c = Mat::from_fn(3, 4, |i, j| 0.25 * ((i * 4 + j) % 5) as f64 - 0.4);
        let d = Mat::from_fn(3, 3, |i, j| {
            0.1 * (i as f64 - j as f64) + if i == j { 0.05 } else { 0.0 }
        });
        let m = StateSpace::new(a, b, c, d).unwrap();
        let p = |name: &str| crate::uncertain::UncertainParameter {
            name: name.into(),
            unit: String::new(),
            nominal: 1.0,
            lower: 0.5,
            upper: 1.5,
            angle: false,
        };
        let sys = UncertainSystem::new(m, vec![p("a"), p("b")], vec![0, 0, 1]).unwrap();
        for delta in [[0.3, -0.4], [-0.7, 0.2], [0.5, 0.6]] {
            let (alpha, grad) = abscissa_and_gradient(&sys, &delta).unwrap().unwrap();
            let at =
                |d: &[f64]| crate::analysis::spectral_abscissa(&sys.at_delta(d).unwrap()).unwrap();
            assert!((alpha - at(&delta)).abs() < 1e-12, "{alpha}");
            for i in 0..2 {
                let h = 1e-6;
                let (mut up, mut dn) = (delta, delta);
                up[i] += h;
                dn[i] -= h;
                let fd = (at(&up) - at(&dn)) / (2.0 * h);
                assert!(
                    (grad[i] - fd).abs() <= 1e-6 * (1.0 + fd.abs()),
                    "δ = {delta:?}, ∂α/∂δ_{i}: {} vs {fd}",
                    grad[i]
                );
            }
        }
    }

    #[test]
    fn an_unevaluable_point_inside_the_bracket_keeps_the_evaluated_unstable_end() {
        // Stable below 2, unevaluable on [2, 2.001), unstable above: the scan's step lands
        // on an unstable point, the bisection then meets the unevaluable band.
        let band = |k: f64| -> Result<Probe, RobustError> {
            Ok(match k {
                k if k < 2.0 => Probe::Stable,
                k if k < 2.001 => Probe::Unevaluable,
                _ => Probe::Unstable(1.0, 0.0),
            })
        };
        let (lo, hi) = ray_crossing(band, 1.0, 100.0).unwrap().unwrap();
        assert!(lo < 2.0 && hi >= 2.001, "{lo} {hi}");
        assert!(matches!(band(hi).unwrap(), Probe::Unstable(..)));
    }
}
