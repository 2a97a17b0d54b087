//! Acceptance tests of robust analysis (`skychain_runtime::robust`): the Robust Control
//! Toolbox two-mass example, a parameter with an asymmetric (bilinear) range, bound
//! consistency on random uncertain systems, the δ-gradient against finite differences, and
//! the thread-count independence of Monte-Carlo sampling.

use faer::{Mat, c64};
use skychain_runtime::StateSpace;
use skychain_runtime::interconnect::lft_lower;
use skychain_runtime::robust::{
    RobstabOptions, WcGainOptions, gain_and_gradient, robust_stability, sample_map,
    select_channels, worst_case_gain,
};
use skychain_runtime::tf::TransferFunction;
use skychain_runtime::uncertain::{
    UncertainParameter, UncertainSystem, normalisation_coefficients,
};

fn param(name: &str, nominal: f64, lower: f64, upper: f64) -> UncertainParameter {
    UncertainParameter {
        name: name.into(),
        unit: String::new(),
        nominal,
        lower,
        upper,
        angle: false,
    }
}

fn mat(rows: &[&[f64]]) -> Mat<f64> {
    Mat::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

/// The two-mass plant as an LFT (by hand): `m1 ẍ1 = k(x2 − x1) + u`, `m2 ẍ2 = k(x1 − x2)`,
/// `y = x2`, with m1, m2, k = 1 ± 20 %. Each of `1/m1`, `1/m2`, `k` appears once:
/// `1/m = 1/(1 + 0.2δ) = F_u([[−0.2, 1], [−0.2, 1]], δ)` and `k(x2 − x1) = (x2 − x1) + 0.2 w_k`.
/// States (x1, v1, x2, v2); inputs (w1, w2, wk, extra…); outputs (z1, z2, zk, …).
/// Returns the open-loop plant matrices with inputs (w, u) and outputs (z, y).
fn two_mass_plant() -> StateSpace {
    let a = mat(&[
        &[0.0, 1.0, 0.0, 0.0],
        &[-1.0, 0.0, 1.0, 0.0],
        &[0.0, 0.0, 0.0, 1.0],
        &[1.0, 0.0, -1.0, 0.0],
    ]);
    // v̇1 = z1 = −0.2 w1 + (x2 − x1) + 0.2 wk + u;  v̇2 = z2 = −0.2 w2 − (x2 − x1) − 0.2 wk.
    let b = mat(&[
        &[0.0, 0.0, 0.0, 0.0],
        &[-0.2, 0.0, 0.2, 1.0],
        &[0.0, 0.0, 0.0, 0.0],
        &[0.0, -0.2, -0.2, 0.0],
    ]);
    let c = mat(&[
        &[-1.0, 0.0, 1.0, 0.0],
        &[1.0, 0.0, -1.0, 0.0],
        &[-1.0, 0.0, 1.0, 0.0],
        &[0.0, 0.0, 1.0, 0.0],
    ]);
    let d = mat(&[
        &[-0.2, 0.0, 0.2, 1.0],
        &[0.0, -0.2, -0.2, 0.0],
        &[0.0, 0.0, 0.0, 0.0],
        &[0.0, 0.0, 0.0, 0.0],
    ]);
    StateSpace::new(a, b, c, d).unwrap()
}

fn two_mass_params() -> Vec<UncertainParameter> {
    vec![
        param("m1", 1.0, 0.8, 1.2),
        param("m2", 1.0, 0.8, 1.2),
        param("k", 1.0, 0.8, 1.2),
    ]
}

fn controller() -> StateSpace {
    let lead = TransferFunction::from_coeffs(&[1.0, 1.0], &[0.001, 1.0]).unwrap();
    let k = &(&(&lead * &lead) * &lead) * &TransferFunction::gain(100.0).unwrap();
    k.to_state_space().unwrap()
}

/// The closed loop with unity negative feedback: inputs (w, r), outputs (z, y), the loop
/// `u = K (r − y)`.
fn two_mass_closed_loop() -> UncertainSystem {
    let p = two_mass_plant();
    let n = p.nstates();
    // P_ext: inputs (w1, w2, wk, r, u), outputs (z1, z2, zk, y, e = r − y).
    let b = Mat::from_fn(n, 5, |i, j| match j {
        0..=2 => p.b()[(i, j)],
        3 => 0.0,
        _ => p.b()[(i, 3)],
    });
    let c = Mat::from_fn(5, n, |i, j| match i {
        0..=3 => p.c()[(i, j)],
        _ => -p.c()[(3, j)],
    });
    let d = Mat::from_fn(5, 5, |i, j| {
        let pd = |ii: usize, jj: usize| p.d()[(ii, jj)];
        match (i, j) {
            (0..=3, 0..=2) => pd(i, j),
            (0..=3, 3) => 0.0,
            (0..=3, 4) => pd(i, 3),
            (4, 0..=2) => -pd(3, j),
            (4, 3) => 1.0,
            _ => -pd(3, 3),
        }
    });
    let pext = StateSpace::new(p.a().to_owned(), b, c, d).unwrap();
    let m = lft_lower(&pext, &controller()).unwrap();
    UncertainSystem::new(m, two_mass_params(), vec![0, 1, 2]).unwrap()
}

#[test]
fn two_mass_lft_matches_the_closed_form() {
    let plant = UncertainSystem::new(two_mass_plant(), two_mass_params(), vec![0, 1, 2]).unwrap();
    assert_eq!(plant.repetitions(), vec![1, 1, 1]);
    let mut seed = 11u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        2.0 * ((seed >> 11) as f64 / (1u64 << 53) as f64) - 1.0
    };
    for _ in 0..10 {
        let delta = [rnd(), rnd(), rnd()];
        let (m1, m2, k) = (
            1.0 + 0.2 * delta[0],
            1.0 + 0.2 * delta[1],
            1.0 + 0.2 * delta[2],
        );
        let g = plant.at_delta(&delta).unwrap();
        for w in [0.3, 1.7, 20.0] {
            let s = c64::new(0.0, w);
            let v = g.eval(s).unwrap()[(0, 0)];
            let kk = c64::new(k, 0.0);
            let expect = kk / (s * s * (s * s * c64::new(m1 * m2, 0.0) + kk * (m1 + m2)));
            assert!(
                (v - expect).norm() <= 1e-10 * expect.norm(),
                "δ = {delta:?}, ω = {w}"
            );
        }
    }
}

#[test]
fn two_mass_robust_stability_margin() {
    let sys = two_mass_closed_loop();
    let rs = robust_stability(&sys, &RobstabOptions::default()).unwrap();
    eprintln!("two-mass robstab: {rs:?}");
    assert!(rs.lower >= 2.8826 && rs.lower <= 2.90, "lower {}", rs.lower);
    assert!(rs.upper <= 2.8864 && rs.upper >= 2.87, "upper {}", rs.upper);
    assert!(rs.lower <= rs.upper);
    assert!((rs.omega - 575.0).abs() <= 5.75, "ω {}", rs.omega);
    let phys = rs.destabilizing_physical.expect("a destabilising point");
    assert!((phys[0] - 0.423).abs() < 3e-3, "m1 {}", phys[0]);
    assert!((phys[1] - 0.423).abs() < 3e-3, "m2 {}", phys[1]);
    assert!((phys[2] - 1.577).abs() < 3e-3, "k {}", phys[2]);
    // Independent check of the destabilising point: the closed loop at those physical
    // values, rebuilt from the physical parameters, has a pole in the right half-plane,
    // and the scaled-down point (inside the certified margin) is stable.
    let g = sys.at_physical(&phys).unwrap();
    let a = skychain_runtime::analysis::spectral_abscissa(&g).unwrap();
    assert!(a > 0.0, "abscissa {a}");
    let inside: Vec<f64> = rs
        .destabilizing_delta
        .unwrap()
        .iter()
        .map(|d| d * 0.99 * rs.lower / rs.upper)
        .collect();
    let g = sys.at_delta(&inside).unwrap();
    assert!(skychain_runtime::analysis::spectral_abscissa(&g).unwrap() < 0.0);
}

#[test]
fn two_mass_worst_case_gain_brackets_sampling() {
    let sys = two_mass_closed_loop();
    // Complementary sensitivity r → y.
    let t = select_channels(&sys, &[0], &[0]).unwrap();
    let wc = worst_case_gain(&t, &WcGainOptions::default()).unwrap();
    eprintln!("two-mass wcgain: {wc:?}");
    assert!(wc.lower.is_finite() && wc.upper.is_finite());
    assert!(wc.lower <= wc.upper, "{} > {}", wc.lower, wc.upper);
    // The worst point is in the box and its gain is what the closed loop has there.
    assert!(wc.worst_delta.iter().all(|d| d.abs() <= 1.0));
    let g = t.at_delta(&wc.worst_delta).unwrap();
    let h = skychain_runtime::norms::hinf_norm(&g).unwrap().value;
    assert!((h - wc.lower).abs() <= 1e-8 * h);
    // No sample exceeds the certified upper bound; the lower bound beats the samples.
    let gains = sample_map(
        &t,
        200,
        5,
        |_, d| {
            skychain_runtime::norms::hinf_norm(&t.at_delta(d).unwrap())
                .unwrap()
                .value
        },
        None,
    );
    let smax = gains.iter().copied().fold(0.0, f64::max);
    assert!(smax <= wc.upper, "sample {smax} above upper {}", wc.upper);
    assert!(
        smax <= wc.lower * (1.0 + 1e-9),
        "sample {smax} above lower {}",
        wc.lower
    );
    // The gap of the bounds is small on this example.
    assert!(wc.upper <= 1.05 * wc.lower, "[{}, {}]", wc.lower, wc.upper);
}

/// `ẋ = (p − 6) x + u`, `y = x`, with `p ∈ [0.5, 4]`, nominal 1 (a bilinear map,
/// `p = (p0 + bδ)/(1 + cδ)`, whose pole δ = −1/c = 1.4 lies beyond the destabilising point):
/// `‖G‖∞ = 1/(6 − p)`, worst at `p = 4` (gain 0.5, at ω = 0); unstable for `p > 6`.
fn asymmetric_system() -> UncertainSystem {
    let (p0, b, c) = normalisation_coefficients(1.0, 0.5, 4.0);
    // p(δ) = F_u([[−c, 1], [b − c p0, p0]], δ): p x = p0 x + (b − c p0) w, z = −c w + x.
    let m = StateSpace::new(
        mat(&[&[p0 - 6.0]]),
        mat(&[&[b - c * p0, 1.0]]),
        mat(&[&[1.0], &[1.0]]),
        mat(&[&[-c, 0.0], &[0.0, 0.0]]),
    )
    .unwrap();
    UncertainSystem::new(m, vec![param("p", 1.0, 0.5, 4.0)], vec![0]).unwrap()
}

#[test]
fn asymmetric_range_in_physical_units() {
    let sys = asymmetric_system();
    for p in [0.5, 0.8, 1.0, 2.5, 4.0] {
        let g = sys.at_physical(&[p]).unwrap();
        let v = g.eval(c64::new(0.0, 0.4)).unwrap()[(0, 0)];
        let expect = c64::new(1.0, 0.0) / (c64::new(6.0 - p, 0.4));
        assert!((v - expect).norm() < 1e-12, "p = {p}");
    }
    let wc = worst_case_gain(&sys, &WcGainOptions::default()).unwrap();
    assert!((wc.lower - 0.5).abs() < 1e-9, "lower {}", wc.lower);
    assert!(
        wc.upper >= 0.5 && wc.upper <= 0.5 * 1.01,
        "upper {}",
        wc.upper
    );
    assert!((wc.worst_physical[0] - 4.0).abs() < 1e-9, "{wc:?}");
    assert!(wc.omega.abs() < 1e-6);
    // Destabilising at p = 6: δ = (x − p0)/(b − c x) by hand (≈ 1.129, beyond the range).
    let (p0, b, c) = normalisation_coefficients(1.0, 0.5, 4.0);
    let kcrit = (6.0 - p0) / (b - c * 6.0);
    assert!(kcrit > 1.0 && kcrit < -1.0 / c);
    let rs = robust_stability(&sys, &RobstabOptions::default()).unwrap();
    assert!(
        rs.lower <= kcrit * (1.0 + 1e-9) && rs.lower >= kcrit * 0.999,
        "{rs:?}"
    );
    assert!(rs.upper >= kcrit && rs.upper <= kcrit * 1.001, "{rs:?}");
    let phys = rs.destabilizing_physical.unwrap()[0];
    assert!((phys - 6.0).abs() < 1e-2, "destabilising p = {phys}");
    assert!(rs.omega.abs() < 1e-6);
}

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }
}

/// A random stable uncertain system: `n ≤ 3` states, `k ≤ 2` parameters with `r ≤ 2`
/// repetitions each, one external input and output.
fn random_system(rng: &mut Lcg) -> UncertainSystem {
    let n = 1 + ((rng.next() + 0.5) * 2.999) as usize;
    let k = 1 + ((rng.next() + 0.5) * 1.999) as usize;
    let mut channels = Vec::new();
    for i in 0..k {
        let r = 1 + ((rng.next() + 0.5) * 1.999) as usize;
        channels.extend(std::iter::repeat_n(i, r));
    }
    let q = channels.len();
    let mut a = Mat::from_fn(n, n, |_, _| 2.0 * rng.next());
    for i in 0..n {
        a[(i, i)] -= 1.5;
    }
    let scale = 0.3 + (rng.next() + 0.5);
    let b = Mat::from_fn(n, q + 1, |_, _| scale * rng.next());
    let c = Mat::from_fn(q + 1, n, |_, _| scale * rng.next());
    let d = Mat::from_fn(q + 1, q + 1, |_, _| 0.2 * rng.next());
    let m = StateSpace::new(a, b, c, d).unwrap();
    let params = (0..k)
        .map(|i| {
            if i % 2 == 0 {
                param(&format!("p{i}"), 1.0, 0.5, 1.5)
            } else {
                param(&format!("p{i}"), 1.0, 0.5, 3.0)
            }
        })
        .collect();
    UncertainSystem::new(m, params, channels).unwrap()
}

#[test]
fn bounds_are_ordered_on_random_systems() {
    let mut rng = Lcg(2024);
    let mut checked = (0, 0);
    let mut tried = 0;
    while checked.1 < 100 {
        tried += 1;
        assert!(tried < 400, "too many nominally unstable systems");
        let sys = random_system(&mut rng);
        let nominal = sys.nominal().unwrap();
        if skychain_runtime::analysis::spectral_abscissa(&nominal).unwrap() >= -1e-3 {
            continue;
        }
        let rs = robust_stability(&sys, &RobstabOptions::default()).unwrap();
        assert!(rs.lower <= rs.upper, "robstab system {tried}: {rs:?}");
        if let Some(d) = &rs.destabilizing_delta {
            let g = sys.at_delta(d);
            assert!(
                g.is_err()
                    || skychain_runtime::analysis::spectral_abscissa(&g.unwrap()).unwrap() > 0.0
            );
        }
        let wc = worst_case_gain(&sys, &WcGainOptions::default()).unwrap();
        assert!(wc.lower <= wc.upper, "wcgain system {tried}: {wc:?}");
        if rs.lower > 1.0 {
            assert!(
                wc.upper.is_finite() || wc.lower.is_infinite(),
                "{rs:?} {wc:?}"
            );
        }
        if wc.lower.is_finite() {
            checked.0 += 1;
        }
        checked.1 += 1;
    }
    assert!(
        checked.0 >= 30,
        "only {} systems with a finite worst-case gain",
        checked.0
    );
}

#[test]
fn delta_gradient_matches_finite_differences() {
    let mut rng = Lcg(77);
    let mut compared = 0;
    for _ in 0..60 {
        let sys = random_system(&mut rng);
        let k = sys.parameters().len();
        let delta: Vec<f64> = (0..k).map(|_| 0.8 * rng.next()).collect();
        let at = gain_and_gradient(&sys, &delta).unwrap();
        if !at.value.is_finite() {
            continue;
        }
        for i in 0..k {
            let h = 1e-6;
            let f = |x: f64| {
                let mut d = delta.clone();
                d[i] = x;
                gain_and_gradient(&sys, &d).unwrap().value
            };
            let (fp, fm) = (f(delta[i] + h), f(delta[i] - h));
            let (fwd, bwd) = ((fp - at.value) / h, (at.value - fm) / h);
            // Differentiable here (one-sided slopes agree): the central difference must match.
            if (fwd - bwd).abs() <= 1e-3 * (fwd.abs() + bwd.abs() + 1e-3) {
                let fd = (fp - fm) / (2.0 * h);
                assert!(
                    (fd - at.gradient[i]).abs() <= 1e-5 * (1.0 + at.value),
                    "∂/∂δ{i}: fd {fd} vs analytic {} (value {})",
                    at.gradient[i],
                    at.value
                );
                compared += 1;
            }
        }
    }
    assert!(
        compared >= 40,
        "only {compared} differentiable points compared"
    );
}

#[test]
fn monte_carlo_is_independent_of_the_thread_count() {
    let sys = two_mass_closed_loop();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let count = std::sync::atomic::AtomicUsize::new(0);
            let progress = |done: usize| {
                count.fetch_max(done, std::sync::atomic::Ordering::Relaxed);
            };
            let out = sample_map(
                &sys,
                64,
                42,
                |i, d| {
                    let g = sys.at_delta(d).unwrap();
                    (
                        i,
                        d.to_vec(),
                        skychain_runtime::analysis::spectral_abscissa(&g).unwrap(),
                    )
                },
                Some(&progress),
            );
            assert_eq!(count.load(std::sync::atomic::Ordering::Relaxed), 64);
            out
        })
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one, two);
    assert!(one.iter().enumerate().all(|(i, s)| s.0 == i));
    assert!(one.iter().all(|s| s.1.iter().all(|d| d.abs() <= 1.0)));
}

/// Box splitting (branch and bound) tightens a conservative certified bound: on the first
/// random system whose whole-box D,G bound exceeds the attained gain by over 3 %, a
/// partition into at most 8 sub-boxes brings the gap under 1 %, the sub-boxes tile the box
/// and every sub-box bound is at least the gain attained inside it.
#[test]
fn splitting_the_box_tightens_a_conservative_bound() {
    use skychain_runtime::robust::SplitOptions;
    let mut rng = Lcg(2024);
    let (sys, wc) = (0..400)
        .find_map(|_| {
            let sys = random_system(&mut rng);
            let nominal = sys.nominal().unwrap();
            if skychain_runtime::analysis::spectral_abscissa(&nominal).unwrap() >= -1e-3 {
                return None;
            }
            let wc = worst_case_gain(&sys, &WcGainOptions::default()).unwrap();
            (wc.lower.is_finite() && wc.upper > 1.03 * wc.lower).then_some((sys, wc))
        })
        .expect("a random system with a conservative bound");
    let opts = WcGainOptions {
        split: SplitOptions {
            max_boxes: 8,
            tolerance: 0.005,
        },
        ..Default::default()
    };
    let ws = worst_case_gain(&sys, &opts).unwrap();
    let split = ws.split.as_ref().expect("the box was split");
    assert_eq!(ws.lower, wc.lower);
    assert!(
        ws.upper >= ws.lower && ws.upper < 1.01 * ws.lower && ws.upper < wc.upper,
        "{} → [{}, {}]",
        wc.upper,
        ws.lower,
        ws.upper
    );
    assert!(!split.bands.is_empty());
    let k = sys.parameters().len();
    for band in &split.bands {
        assert!(band.boxes.len() >= 2 && band.boxes.len() <= 8);
        assert!(band.lo < band.hi);
        // A tiling: volumes add up to the box's, and sampled points fall in exactly one box
        // (boundaries aside).
        let volume: f64 = band
            .boxes
            .iter()
            .map(|b| (0..k).map(|i| b.hi[i] - b.lo[i]).product::<f64>())
            .sum();
        assert!(
            (volume - 2f64.powi(k as i32)).abs() < 1e-12,
            "volume {volume}"
        );
        // Over the band, each sub-box's level bounds the gain of its points.
        let top = if band.hi.is_finite() {
            band.hi
        } else {
            1e4 * band.lo.max(1.0)
        };
        let omegas: Vec<f64> = (0..=40)
            .map(|i| band.lo.max(1e-6) * (top / band.lo.max(1e-6)).powf(f64::from(i) / 40.0))
            .collect();
        for j in 0..50 {
            let d = skychain_runtime::robust::sample_delta(k, 7, j);
            let inside: Vec<_> = band
                .boxes
                .iter()
                .filter(|b| (0..k).all(|i| b.lo[i] <= d[i] && d[i] <= b.hi[i]))
                .collect();
            assert_eq!(inside.len(), 1, "{d:?}");
            let s = skychain_runtime::freqresp::sigma(&sys.at_delta(&d).unwrap(), &omegas).unwrap();
            let g = s.iter().map(|v| v[0]).fold(0.0_f64, f64::max);
            assert!(
                g <= inside[0].level(),
                "{d:?}: {} > {}",
                g,
                inside[0].level()
            );
        }
    }
    // And the whole bound holds everywhere.
    assert_bounds_sampled_gains(&sys, ws.upper);
    // A zero tolerance and a budget of one split leave a half over the goal (the lower
    // bound itself: a certified level exceeds it by the margin at least): its sweep gave
    // up at the goal while splitting, and is then certified to its own, finite, level.
    let one = WcGainOptions {
        split: SplitOptions {
            max_boxes: 2,
            tolerance: 0.0,
        },
        ..Default::default()
    };
    let w2 = worst_case_gain(&sys, &one).unwrap();
    let split = w2.split.as_ref().expect("the box was split");
    let goal = w2.lower;
    let levels: Vec<f64> = split
        .bands
        .iter()
        .flat_map(|b| b.boxes.iter().map(|x| x.level()))
        .collect();
    assert!(
        levels.iter().all(|l| l.is_finite()) && levels.iter().any(|&l| l > goal),
        "{levels:?} (goal {goal})"
    );
    assert!(
        w2.upper.is_finite() && w2.upper >= ws.upper && w2.upper >= w2.lower,
        "[{}, {}] vs {}",
        w2.lower,
        w2.upper,
        ws.upper
    );
    assert_bounds_sampled_gains(&sys, w2.upper);
}

/// `upper` is at least the H∞ norm of `sys` at 50 seeded points of its box.
fn assert_bounds_sampled_gains(sys: &UncertainSystem, upper: f64) {
    let k = sys.parameters().len();
    for j in 0..50 {
        let d = skychain_runtime::robust::sample_delta(k, 7, j);
        let g = skychain_runtime::norms::hinf_norm(&sys.at_delta(&d).unwrap()).unwrap();
        assert!(g.value <= upper, "{d:?}: {} > {}", g.value, upper);
    }
}

/// Two lightly damped modes (ζ = 0.005 near 1 rad/s) and four non-symmetric stiffness
/// perturbations `−a f_i (g_iᵀ (x, v))`, each its own parameter on [−1, 1]: the `t`-th
/// draw of a seeded generator.
fn lightly_damped_system(t: usize) -> UncertainSystem {
    let mut rng = Lcg(11);
    let (n, c, amp) = (2, 0.01, 0.2);
    let mut draw = || {
        let k0 = [1.0, 1.0 + 0.05 * rng.next()];
        let dirs: Vec<(Vec<f64>, Vec<f64>)> = (0..4)
            .map(|_| {
                let f: Vec<f64> = (0..n).map(|_| rng.next()).collect();
                let mut g: Vec<f64> = f.iter().map(|x| x + 0.3 * rng.next()).collect();
                g.extend((0..n).map(|_| 0.02 * rng.next()));
                (f, g)
            })
            .collect();
        (k0, dirs)
    };
    let (k0, dirs) = (0..=t).map(|_| draw()).last().expect("a draw");
    let q = dirs.len();
    let a = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, false) if j == n + i => 1.0,
        (false, true) if j == i - n => -k0[j],
        (false, false) if j == i => -c,
        _ => 0.0,
    });
    let b = Mat::from_fn(
        2 * n,
        q,
        |i, j| if i >= n { -amp * dirs[j].0[i - n] } else { 0.0 },
    );
    let cz = Mat::from_fn(q, 2 * n, |i, j| dirs[i].1[j]);
    let m = StateSpace::new(a, b, cz, Mat::zeros(q, q)).unwrap();
    let params = (0..q)
        .map(|i| param(&format!("k{i}"), 0.0, -1.0, 1.0))
        .collect();
    UncertainSystem::new(m, params, (0..q).collect()).unwrap()
}

#[test]
fn the_margin_certificate_crosses_a_lightly_damped_resonance() {
    // The Hamiltonian of the certificate carries the modes' mirrored pairs, damped far
    // below the imaginary-axis tolerance: taken for crossings, they stopped the sweep at
    // the resonance ("no interval around the frontier").
    let sys = lightly_damped_system(5);
    let k = sys.parameters().len();
    let rs = robust_stability(&sys, &RobstabOptions::default()).unwrap();
    assert!(
        rs.lower > 0.3 && rs.lower <= rs.upper && rs.upper.is_finite(),
        "[{}, {}]",
        rs.lower,
        rs.upper
    );
    assert!(!rs.certificate.intervals.is_empty());
    // The certified box is stable: points inside it (vertices and random), scaled to
    // just under the lower bound.
    for j in 0..64 {
        let d = skychain_runtime::robust::sample_delta(k, 3, j);
        let d: Vec<f64> = d
            .iter()
            .map(|&x| 0.999 * rs.lower * if j % 2 == 0 { x.signum() } else { x })
            .collect();
        let a = skychain_runtime::analysis::spectral_abscissa(&sys.at_delta(&d).unwrap()).unwrap();
        assert!(a < 0.0, "{d:?}: abscissa {a}");
    }
}

/// The lightly damped draw 11 widened so that its certified margin lower bound is 0.9:
/// a flutter tongue lies inside the box, which the rays miss.
fn flutter_draw() -> UncertainSystem {
    let base = lightly_damped_system(11);
    let scale = robust_stability(&base, &RobstabOptions::default())
        .unwrap()
        .lower
        / 0.9;
    widened(&base, scale)
}

/// `sys` with its parameter box widened `s` times about the nominal (the Δ inputs of `M`
/// scaled by `s`): the margin is divided by `s`.
fn widened(sys: &UncertainSystem, s: f64) -> UncertainSystem {
    let (m, q) = (sys.interconnection(), sys.nchannels());
    let scale = |j: usize| if j < q { s } else { 1.0 };
    let b = Mat::from_fn(m.nstates(), m.ninputs(), |i, j| scale(j) * m.b()[(i, j)]);
    let d = Mat::from_fn(m.noutputs(), m.ninputs(), |i, j| scale(j) * m.d()[(i, j)]);
    let m = StateSpace::new(m.a().to_owned(), b, m.c().to_owned(), d).unwrap();
    UncertainSystem::new(m, sys.parameters().to_vec(), sys.channels().to_vec()).unwrap()
}

/// Branch and bound of the margin, on lightly damped systems widened so that the whole
/// box's lower bound is 80–90 % of what it should answer for, `k_t = min(1, upper / 1.05)`.
/// Splitting into at most 96 sub-boxes per band either certifies that box (the lower bound
/// becomes `k_t`, the partitions tile it, points inside it are stable), or meets a sub-box
/// centre that is unstable: a flutter tongue of the two nearly coincident modes that no ray
/// from the vertices crossed, which lowers the upper bound and is checked by the poles.
/// Which split meets the tongue depends on the order of the partition: on the third system
/// it is the split to 65 boxes (57 when a given-up sub-box's peak was refined to its end).
#[test]
fn splitting_the_box_certifies_the_margin_or_finds_a_closer_instability() {
    use skychain_runtime::analysis::spectral_abscissa;
    use skychain_runtime::robust::SplitOptions;
    let opts = RobstabOptions {
        split: SplitOptions {
            max_boxes: 96,
            tolerance: 0.05,
        },
        ..Default::default()
    };
    // (draw, whole-box lower bound aimed at, certified expected)
    let cases = [(4, 0.9, true), (0, 0.8, true), (7, 0.9, false)];
    for (t, ratio, certified) in cases {
        let base = lightly_damped_system(t);
        let scale = robust_stability(&base, &RobstabOptions::default())
            .unwrap()
            .lower
            / ratio;
        let sys = widened(&base, scale);
        let k = sys.parameters().len();
        let rs = robust_stability(&sys, &RobstabOptions::default()).unwrap();
        let kt = (rs.upper / 1.05).min(1.0);
        assert!(
            rs.lower < 0.98 * kt,
            "system {t}: [{}, {}]",
            rs.lower,
            rs.upper
        );
        let split_rs = robust_stability(&sys, &opts).unwrap();
        let split = split_rs.split.as_ref().expect("the box was split");
        assert!(
            (split.scale - kt).abs() <= 1e-12 * kt,
            "{} vs {kt}",
            split.scale
        );
        assert_eq!(split.certified(), certified, "system {t}: {split:?}");
        assert!(split_rs.lower <= split_rs.upper);
        for band in &split.bound.bands {
            let volume: f64 = band
                .boxes
                .iter()
                .map(|b| (0..k).map(|i| b.hi[i] - b.lo[i]).product::<f64>())
                .sum();
            assert!((volume - 2f64.powi(k as i32)).abs() < 1e-12, "{volume}");
        }
        if certified {
            assert_eq!(split_rs.lower, kt, "system {t}, whole box: {}", rs.lower);
            // With k_t = 1 the declared box was certified first and the rays started from
            // 1, not from the whole box's lower bound: the same crossing, bisected to 1e-12.
            let rel = (split_rs.upper - rs.upper).abs() / rs.upper;
            assert!(rel < 1e-9, "system {t}: {} vs {}", split_rs.upper, rs.upper);
            if kt == 1.0 {
                assert!(split_rs.certificate.level <= 1.0);
                assert!(
                    !split_rs.certificate.gaps.is_empty(),
                    "the capped certificate"
                );
            }
            assert!(split.bound.bands.iter().all(|b| b.level() <= 1.0));
        } else {
            assert_eq!(split_rs.lower, rs.lower);
            assert!(split_rs.upper < rs.upper, "system {t}: {}", split_rs.upper);
            let d = split_rs.destabilizing_delta.as_ref().expect("a point");
            let a = spectral_abscissa(&sys.at_delta(d).unwrap()).unwrap();
            assert!(a > 0.0, "system {t}: {d:?}: abscissa {a}");
        }
        // Points inside the certified box are stable.
        for j in 0..200 {
            let d: Vec<f64> = skychain_runtime::robust::sample_delta(k, 5, j)
                .iter()
                .map(|&x| 0.9999 * split_rs.lower * if j % 4 == 0 { x.signum() } else { x })
                .collect();
            let a = spectral_abscissa(&sys.at_delta(&d).unwrap()).unwrap();
            assert!(a < 0.0, "system {t}: {d:?}: abscissa {a}");
        }
    }
}

/// The abscissa ascent of `robstab`'s upper bound reaches a flutter tongue that the rays
/// from the vertices miss: on this lightly damped system (widened so that the certified
/// lower bound is 0.9) the rays alone gave a first destabilising point beyond 1.04, the
/// branch and bound one at 0.995; the ascent gives one under 0.92, checked by its poles,
/// with the lower bound still below it.
#[test]
fn the_abscissa_ascent_finds_a_flutter_tongue() {
    let sys = flutter_draw();
    let rs = robust_stability(&sys, &RobstabOptions::default()).unwrap();
    assert!(
        rs.lower <= rs.upper && rs.upper < 0.92,
        "[{}, {}]",
        rs.lower,
        rs.upper
    );
    let d = rs
        .destabilizing_delta
        .as_ref()
        .expect("a destabilising point");
    let a = skychain_runtime::analysis::spectral_abscissa(&sys.at_delta(d).unwrap()).unwrap();
    assert!(a > 0.0, "{d:?}: abscissa {a}");
}

/// The robust tuning's stability search (`unstable_points_in_box`, κ = 1) on the widened
/// draw 11: the box's vertices and 64 seeded samples are all stable (the tongue is
/// narrow), and the ascent from them reaches points of the box whose closed loop has a
/// right-half-plane pole.
#[test]
fn the_ascent_from_stable_samples_reaches_an_unstable_point_of_the_box() {
    use skychain_runtime::robust::{sample_delta, unstable_points_in_box};
    let sys = flutter_draw();
    let k = sys.parameters().len();
    let abscissa = |d: &[f64]| {
        skychain_runtime::analysis::spectral_abscissa(&sys.at_delta(d).unwrap()).unwrap()
    };
    let mut starts: Vec<Vec<f64>> = (0..1usize << k)
        .map(|b| {
            (0..k)
                .map(|i| if (b >> i) & 1 == 1 { 1.0 } else { -1.0 })
                .collect()
        })
        .collect();
    starts.extend((0..64).map(|i| sample_delta(k, 3, i)));
    for d in &starts {
        assert!(
            abscissa(d) < 0.0,
            "{d:?} is unstable: the test needs stable starts"
        );
    }
    let found = unstable_points_in_box(&sys, &starts, 1.0).unwrap();
    assert!(!found.is_empty(), "no unstable point reached");
    for d in &found {
        assert!(d.iter().all(|x| x.abs() <= 1.0), "{d:?} outside the box");
        assert!(abscissa(d) > 0.0, "{d:?}: abscissa {}", abscissa(d));
    }
}

/// `sys` with one fast stable pole at `−p` seen by the first Δ channel (a gain of 1e-3 at
/// low frequency): it raises the top of the certificate's frequency grid to `100 p`.
fn with_fast_pole(sys: &UncertainSystem, p: f64) -> UncertainSystem {
    let m = sys.interconnection();
    let (n, mi, po) = (m.nstates(), m.ninputs(), m.noutputs());
    let a = Mat::from_fn(n + 1, n + 1, |i, j| match (i < n, j < n) {
        (true, true) => m.a()[(i, j)],
        (false, false) => -p,
        _ => 0.0,
    });
    let b = Mat::from_fn(n + 1, mi, |i, j| {
        if i < n {
            m.b()[(i, j)]
        } else if j == 0 {
            1e-3 * p
        } else {
            0.0
        }
    });
    let c = Mat::from_fn(po, n + 1, |i, j| {
        if j < n {
            m.c()[(i, j)]
        } else if i == 0 {
            1.0
        } else {
            0.0
        }
    });
    let m = StateSpace::new(a, b, c, m.d().to_owned()).unwrap();
    UncertainSystem::new(m, sys.parameters().to_vec(), sys.channels().to_vec()).unwrap()
}

/// The capped sweep of the branch and bound leaves a gap only around the resonance (1 rad/s)
/// even when a fast pole (1e7 rad/s) puts the top of the frequency grid at 1e9 rad/s: the
/// scan that ends a gap starts where the bound went over the cap (it started at 1e-6 × the
/// grid top, 1000 rad/s here, and the gap ran to there).
#[test]
fn a_fast_pole_does_not_widen_the_gaps_of_the_branch_and_bound() {
    use skychain_runtime::robust::SplitOptions;
    let base = lightly_damped_system(4);
    let scale = robust_stability(&base, &RobstabOptions::default())
        .unwrap()
        .lower
        / 0.9;
    let sys = with_fast_pole(&widened(&base, scale), 1e7);
    let opts = RobstabOptions {
        split: SplitOptions {
            max_boxes: 64,
            tolerance: 0.05,
        },
        ..Default::default()
    };
    let rs = robust_stability(&sys, &opts).unwrap();
    let split = rs.split.as_ref().expect("the box was split");
    assert!(split.certified(), "{split:?}");
    let gaps = &rs.certificate.gaps;
    assert!(!gaps.is_empty());
    for g in gaps {
        assert!(g.lo > 0.5 && g.hi < 2.0, "gap [{}, {}] rad/s", g.lo, g.hi);
    }
}
