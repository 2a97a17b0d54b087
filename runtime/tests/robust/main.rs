//! Acceptance tests of robust analysis (`skychain_runtime::robust`): the Robust Control
//! Toolbox two-mass example, a parameter with an asymmetric (bilinear) range, bound
//! consistency on random uncertain systems, the δ-gradient against finite differences, and
//! the thread-count independence of Monte-Carlo sampling; the branch and bound over the
//! parameter box in [`branch_and_bound`].

mod branch_and_bound;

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
