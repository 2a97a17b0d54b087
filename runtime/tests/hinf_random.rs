//! H∞ norm of 200 seeded random stable systems against a brute-force reference: the
//! largest `σ_max(G(jω))` on a dense logarithmic grid (augmented by 0, ∞ and a fine local
//! grid around every mode's natural frequency, on the scale of its damping), refined by
//! golden-section maximisation around the grid's top local maxima. The norm must be at least that value and within 1e-8 relative of it. "At least"
//! allows a relative slack of `max(2·10⁻¹⁰, ε ‖A‖ ‖(jωI − A)⁻¹‖)`: the level-set tolerance
//! (`2 tol`), or the rounding of `σ_max` itself near a lightly damped pole (two backward-stable
//! evaluations, dense LU and Hessenberg, differ by up to about that much).
//!
//! The systems (ChaCha8, fixed seed): n from 2 to 60, m and p from 1 to 4; modes with
//! damping ratios down to 1e-6; `A = V T V⁻¹` with `V` orthogonal-like or ill-conditioned
//! (non-normal `A`); `D` zero, small, comparable to or well above the dynamic part.

use faer::{Mat, c64};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use skychain_runtime::StateSpace;
use skychain_runtime::freqresp::{FrequencyEvaluator, logspace, sigma};
use skychain_runtime::norms::{NormStatus, hinf_norm};

fn randn(rng: &mut ChaCha8Rng) -> f64 {
    // Box–Muller.
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

fn log_uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    (lo.ln() + rng.random::<f64>() * (hi.ln() - lo.ln())).exp()
}

/// A random stable system of the given family (`kind` cycles through the variants).
fn random_system(rng: &mut ChaCha8Rng, kind: usize) -> StateSpace {
    let n = rng.random_range(2..=60usize);
    let m = rng.random_range(1..=4usize);
    let p = rng.random_range(1..=4usize);
    // Lightly damped family: ζ down to 1e-6, with the modes' frequencies within two decades
    // so that the peak stays a well-posed problem (`ε ‖A‖ / (ζω)` well below 1e-8).
    let (zeta_min, w_lo, w_hi) = if kind % 3 == 1 {
        (1e-6, 0.3, 30.0)
    } else {
        (1e-3, 1e-2, 1e2)
    };
    // Block-diagonal modal T: complex pairs [[σ, β], [−β, σ]] and real poles.
    let mut t = Mat::<f64>::zeros(n, n);
    let mut i = 0;
    while i < n {
        let w = log_uniform(rng, w_lo, w_hi);
        if i + 1 < n && rng.random::<f64>() < 0.7 {
            let z = log_uniform(rng, zeta_min, 1.0).min(0.99);
            let (s, b) = (-z * w, w * (1.0 - z * z).sqrt());
            t[(i, i)] = s;
            t[(i + 1, i + 1)] = s;
            t[(i, i + 1)] = b;
            t[(i + 1, i)] = -b;
            i += 2;
        } else {
            t[(i, i)] = -w;
            i += 1;
        }
    }
    let a = match kind % 4 {
        // Normal A (modal form).
        0 => t,
        // Mildly non-normal: V = I + 0.3·randn.
        1 | 2 => {
            let v = Mat::<f64>::from_fn(n, n, |r, c| {
                f64::from(u8::from(r == c)) + 0.3 * randn(rng) / (n as f64).sqrt()
            });
            similarity(&v, &t)
        }
        // Strongly non-normal: V = I + upper-triangular coupling of size 3.
        _ => {
            let v = Mat::<f64>::from_fn(n, n, |r, c| {
                if r == c {
                    1.0
                } else if c > r {
                    3.0 * randn(rng) / (n as f64).sqrt()
                } else {
                    0.0
                }
            });
            similarity(&v, &t)
        }
    };
    let b = Mat::<f64>::from_fn(n, m, |_, _| randn(rng));
    let c = Mat::<f64>::from_fn(p, n, |_, _| randn(rng));
    let d_scale = match (kind / 4) % 4 {
        0 => 0.0,
        1 => 0.1,
        2 => 10.0,
        _ => 1e3,
    };
    let d = Mat::<f64>::from_fn(p, m, |_, _| d_scale * randn(rng));
    StateSpace::new(a, b, c, d).expect("a finite random system")
}

fn similarity(v: &Mat<f64>, t: &Mat<f64>) -> Mat<f64> {
    use faer::linalg::solvers::Solve;
    // V T V⁻¹ = (V⁻ᵀ (V T)ᵀ)ᵀ.
    let vt = v * t;
    let lu = v.transpose().to_owned().partial_piv_lu();
    lu.solve(vt.transpose()).transpose().to_owned()
}

fn smax_dense(sys: &StateSpace, w: f64) -> f64 {
    let g = sys.eval(c64::new(0.0, w)).expect("no pole on the axis");
    g.singular_values()
        .expect("SVD")
        .into_iter()
        .fold(0.0, f64::max)
}

/// Golden-section maximisation of σ_max on [lo, hi] (dense reference evaluation).
fn golden(ev: &FrequencyEvaluator, lo: f64, hi: f64) -> (f64, f64) {
    let f = |w: f64| {
        let g = ev.eval(w).expect("no pole on the axis");
        g.singular_values()
            .expect("SVD")
            .into_iter()
            .fold(0.0, f64::max)
    };
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (lo, hi);
    let mut x1 = b - r * (b - a);
    let mut x2 = a + r * (b - a);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..200 {
        if b - a <= 1e-13 * b {
            break;
        }
        if f1 < f2 {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + r * (b - a);
            f2 = f(x2);
        } else {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - r * (b - a);
            f1 = f(x1);
        }
    }
    if f1 > f2 { (x1, f1) } else { (x2, f2) }
}

/// The brute-force reference peak `(ω, σ_max)`.
fn reference_peak(sys: &StateSpace) -> (f64, f64) {
    let poles = sys.a().to_owned().eigenvalues().expect("eigenvalues");
    let mut grid = logspace(-4.0, 4.0, 1200);
    grid.push(0.0);
    grid.extend(poles.iter().map(|z| z.norm()));
    grid.extend(poles.iter().map(|z| z.im.abs()));
    // Resolve every resonance on its own scale (two close modes inside one grid cell).
    for z in poles.iter().filter(|z| z.im > 0.0) {
        grid.extend((-6..=6).map(|k| (z.norm() + 0.5 * f64::from(k) * z.re.abs()).max(0.0)));
    }
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    let s: Vec<f64> = sigma(sys, &grid)
        .expect("grid response")
        .into_iter()
        .map(|v| v[0])
        .collect();
    let ev = FrequencyEvaluator::new(sys).expect("evaluator");
    // Local maxima of the grid, best first.
    let mut maxima: Vec<usize> = (0..grid.len())
        .filter(|&k| (k == 0 || s[k] >= s[k - 1]) && (k + 1 == grid.len() || s[k] >= s[k + 1]))
        .collect();
    maxima.sort_by(|&i, &j| s[j].total_cmp(&s[i]));
    let d_sigma = sys
        .d()
        .to_owned()
        .singular_values()
        .map(|v| v.into_iter().fold(0.0, f64::max))
        .unwrap_or(0.0);
    let mut best = (f64::INFINITY, d_sigma);
    for &k in maxima.iter().take(8) {
        let lo = if k == 0 { 0.0 } else { grid[k - 1] };
        let hi = if k + 1 == grid.len() {
            grid[k] * 2.0
        } else {
            grid[k + 1]
        };
        let (w, v) = golden(&ev, lo, hi);
        let cand = if s[k] > v { (grid[k], s[k]) } else { (w, v) };
        if cand.1 > best.1 {
            best = cand;
        }
    }
    if best.0.is_finite() {
        best.1 = smax_dense(sys, best.0);
    }
    best
}

/// `‖A‖_F ‖(jωI − A)⁻¹‖₂`: the relative sensitivity of `G(jω)` to rounding in `A`.
fn resolvent_condition(sys: &StateSpace, w: f64) -> f64 {
    if !w.is_finite() {
        return 1.0;
    }
    let n = sys.nstates();
    let a = sys.a();
    let m = Mat::<c64>::from_fn(n, n, |i, j| {
        c64::new(-a[(i, j)], if i == j { w } else { 0.0 })
    });
    let smin = m
        .singular_values()
        .expect("SVD")
        .into_iter()
        .fold(f64::INFINITY, f64::min);
    a.norm_l2() / smin
}

#[test]
fn random_stable_systems_match_brute_force() {
    run_cases(0x5c7c_4a11, 200);
}

/// A heavier sweep (2000 more systems, other seed): `cargo test --test hinf_random -- --ignored`.
#[test]
#[ignore]
fn many_more_random_systems() {
    run_cases(0x0bad_5eed, 2000);
}

fn run_cases(seed: u64, count: usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut worst = 0.0_f64;
    let mut ill_conditioned = 0;
    let mut beaten = 0;
    let mut most_below = 0.0_f64;
    let mut max_iterations = 0;
    for case in 0..count {
        let sys = random_system(&mut rng, case);
        let (w_ref, s_ref) = reference_peak(&sys);
        let h = hinf_norm(&sys).unwrap_or_else(|e| panic!("case {case}: {e}"));
        assert_eq!(h.status, NormStatus::Finite, "case {case}");
        max_iterations = max_iterations.max(h.iterations);
        // Rounding of σ_max itself: about ε ‖A‖ ‖(jωI − A)⁻¹‖ relative.
        let slack = 2e-10_f64.max(f64::EPSILON * resolvent_condition(&sys, w_ref));
        if slack > 2e-10 {
            ill_conditioned += 1;
        }
        // 1. No peak missed: at least the brute-force value.
        let below = (h.value - s_ref) / s_ref;
        most_below = most_below.min(below);
        assert!(
            h.value >= s_ref * (1.0 - slack),
            "case {case} (n = {}): H∞ {} below the brute-force peak {} at ω = {} (ours at {})",
            sys.nstates(),
            h.value,
            s_ref,
            w_ref,
            h.omega_peak
        );
        // 2. Our peak is attained: σ_max at our ω_peak by the independent dense evaluation
        //    is at least the brute-force value (same evaluator at both frequencies; up to
        //    the rounding of σ_max, which near a 1e6 resonance reaches 2e-10 between two
        //    frequencies 1e-12 apart).
        let ours_dense = if h.omega_peak.is_finite() {
            smax_dense(&sys, h.omega_peak)
        } else {
            h.value
        };
        assert!(
            ours_dense >= s_ref * (1.0 - slack),
            "case {case}: σ_max at our ω_peak {} is {ours_dense}, below {s_ref} at {w_ref}",
            h.omega_peak
        );
        // 3. The value agrees to 1e-8 with the best independently evaluated peak (the
        //    brute-force one, or ours when the golden-section search stopped short of a
        //    resonance sharper than its evaluation noise allows it to resolve).
        let best = s_ref.max(ours_dense);
        if ours_dense > s_ref * (1.0 + 1e-8) {
            beaten += 1;
        }
        let rel = (h.value - best) / best;
        worst = worst.max(rel.abs());
        assert!(
            rel.abs() <= 1e-8,
            "case {case} (n = {}): H∞ {} vs best evaluated peak {best} (brute force {s_ref}; ω {} \
             vs {})",
            sys.nstates(),
            h.value,
            h.omega_peak,
            w_ref
        );
    }
    eprintln!(
        "{count} systems: worst relative difference to the best evaluated peak {worst:.2e}; \
         most below brute force {most_below:.2e}; brute force beaten by more than 1e-8 in \
         {beaten} cases; at most {max_iterations} level-set iterations; {ill_conditioned} \
         cases with an evaluation condition above 2e-10 / ε"
    );
}
