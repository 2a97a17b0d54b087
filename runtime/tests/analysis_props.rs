//! Property tests of `skychain_runtime::analysis` on random systems (proptest with a fixed
//! seed, so every run sees the same cases): minimal realisation of systems with hidden
//! uncontrollable and unobservable modes, invariant zeros against closed forms, and the
//! balanced-truncation error bound.

use faer::{Mat, MatRef, c64};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use skychain_runtime::StateSpace;
use skychain_runtime::analysis::{
    balreal, balred, hankel_singular_values, is_stable, minreal, poles, similarity_transform, zeros,
};
use skychain_runtime::lyapunov::{controllability_gramian, observability_gramian};

fn config(cases: u32, seed: u64) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        ..Config::default()
    }
}

fn random(rng: &mut ChaCha8Rng, r: usize, c: usize) -> Mat<f64> {
    Mat::from_fn(r, c, |_, _| rng.random_range(-1.0..1.0))
}

/// A random stable matrix: a random one shifted so that its spectral abscissa lies in
/// `[−1.2, −0.2]`.
fn random_stable(rng: &mut ChaCha8Rng, n: usize) -> Mat<f64> {
    let m = random(rng, n, n);
    let abscissa = m
        .eigenvalues()
        .expect("eigenvalues of a small random matrix")
        .iter()
        .map(|z| z.re)
        .fold(f64::NEG_INFINITY, f64::max);
    let shift = abscissa + rng.random_range(0.2..1.2);
    Mat::from_fn(n, n, |i, j| m[(i, j)] - if i == j { shift } else { 0.0 })
}

fn random_orthogonal(rng: &mut ChaCha8Rng, n: usize) -> Mat<f64> {
    random(rng, n, n).qr().compute_Q()
}

fn random_stable_system(rng: &mut ChaCha8Rng, n: usize, m: usize, p: usize) -> StateSpace {
    let a = random_stable(rng, n);
    StateSpace::new(a, random(rng, n, m), random(rng, p, n), random(rng, p, m))
        .expect("random matrices are finite and of matching sizes")
}

/// Frequencies where the responses are compared: 0 and a log grid over 1e−2..1e2 rad/s.
fn grid(k: usize) -> Vec<f64> {
    let mut w = vec![0.0];
    w.extend((0..k).map(|i| 10f64.powf(-2.0 + 4.0 * i as f64 / (k - 1) as f64)));
    w
}

fn max_sv(g: MatRef<'_, c64>) -> f64 {
    g.singular_values()
        .expect("SVD of a small complex matrix")
        .first()
        .copied()
        .unwrap_or(0.0)
}

/// Embeds `sys` (order n) in a system of order n + nu + no with nu uncontrollable and no
/// unobservable extra stable modes, mixed by a random orthogonal change of coordinates.
fn hide_modes(rng: &mut ChaCha8Rng, sys: &StateSpace, nu: usize, no: usize) -> StateSpace {
    let (n, m, p) = (sys.nstates(), sys.ninputs(), sys.noutputs());
    let big = n + nu + no;
    let (au, ao) = (random_stable(rng, nu), random_stable(rng, no));
    let (a12, a31, a32) = (random(rng, n, nu), random(rng, no, n), random(rng, no, nu));
    let (bo, cu) = (random(rng, no, m), random(rng, p, nu));
    // States [x; x_u; x_o]: x_u is driven by nothing, x_o drives nothing.
    let a = Mat::from_fn(big, big, |i, j| {
        match (i < n, i < n + nu, j < n, j < n + nu) {
            (true, _, true, _) => sys.a()[(i, j)],
            (true, _, false, true) => a12[(i, j - n)],
            (false, true, false, true) => au[(i - n, j - n)],
            (false, false, true, _) => a31[(i - n - nu, j)],
            (false, false, false, true) => a32[(i - n - nu, j - n)],
            (false, false, false, false) => ao[(i - n - nu, j - n - nu)],
            _ => 0.0,
        }
    });
    let b = Mat::from_fn(big, m, |i, j| {
        if i < n {
            sys.b()[(i, j)]
        } else if i >= n + nu {
            bo[(i - n - nu, j)]
        } else {
            0.0
        }
    });
    let c = Mat::from_fn(p, big, |i, j| {
        if j < n {
            sys.c()[(i, j)]
        } else if j < n + nu {
            cu[(i, j - n)]
        } else {
            0.0
        }
    });
    let t = random_orthogonal(rng, big);
    let a = t.transpose() * &a * &t;
    let b = t.transpose() * &b;
    let c = &c * &t;
    StateSpace::new(a, b, c, sys.d().to_owned()).expect("finite matrices of matching sizes")
}

/// `[A − zI, B; C, 0]` as a complex matrix.
fn system_pencil(a: MatRef<'_, f64>, b: MatRef<'_, f64>, c: MatRef<'_, f64>, z: c64) -> Mat<c64> {
    let (n, m, p) = (a.nrows(), b.ncols(), c.nrows());
    Mat::from_fn(n + p, n + m, |i, j| match (i < n, j < n) {
        (true, true) if i == j => c64::new(a[(i, j)], 0.0) - z,
        (true, true) => c64::new(a[(i, j)], 0.0),
        (true, false) => c64::new(b[(i, j - n)], 0.0),
        (false, true) => c64::new(c[(i - n, j)], 0.0),
        (false, false) => c64::new(0.0, 0.0),
    })
}

/// Greedy matching of two sets of complex numbers; the largest distance, scaled by
/// `1 + |z|`.
fn set_distance(got: &[c64], expected: &[c64]) -> f64 {
    assert_eq!(
        got.len(),
        expected.len(),
        "got {got:?}, expected {expected:?}"
    );
    let mut left = expected.to_vec();
    let mut worst = 0.0_f64;
    for z in got {
        let (k, d) = left
            .iter()
            .enumerate()
            .map(|(k, e)| (k, (*e - *z).norm() / (1.0 + e.norm())))
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .expect("as many expected values as computed ones");
        worst = worst.max(d);
        left.remove(k);
    }
    worst
}

proptest! {
    #![proptest_config(config(40, 0x5eed_0001))]

    /// minreal recovers the order of a random minimal system hidden among uncontrollable
    /// and unobservable modes, and keeps its frequency response (relative 1e−8 at 10
    /// frequencies).
    #[test]
    fn minreal_removes_hidden_modes(
        seed in any::<u64>(),
        n in 1usize..=5,
        m in 1usize..=2,
        p in 1usize..=2,
        nu in 0usize..=2,
        no in 0usize..=2,
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let sys = random_stable_system(&mut rng, n, m, p);
        prop_assert_eq!(minreal(&sys, None).expect("minreal").nstates(), n, "not minimal");
        let hidden = hide_modes(&mut rng, &sys, nu, no);
        let red = minreal(&hidden, None).expect("minreal");
        prop_assert_eq!(red.nstates(), n);
        prop_assert_eq!(red.inputs(), sys.inputs());
        prop_assert_eq!(red.outputs(), sys.outputs());
        for w in grid(9) {
            let s = c64::new(0.0, w);
            let g = sys.eval(s).expect("stable: no pole on the axis");
            let h = red.eval(s).expect("stable: no pole on the axis");
            let err = (&g - &h).norm_l2();
            prop_assert!(
                err <= 1e-8 * g.norm_l2(),
                "ω = {}: error {:e} vs {:e}", w, err, g.norm_l2()
            );
        }
    }
}

proptest! {
    #![proptest_config(config(40, 0x5eed_0002))]

    /// Square systems with an invertible D: the zeros are the eigenvalues of A − B D⁻¹ C;
    /// zeros and poles do not depend on the state coordinates.
    #[test]
    fn zeros_of_biproper_square_systems(seed in any::<u64>(), n in 1usize..=6, m in 1usize..=3) {
        use faer::linalg::solvers::Solve;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let a = random_stable(&mut rng, n);
        let (b, c) = (random(&mut rng, n, m), random(&mut rng, m, n));
        let d = Mat::from_fn(m, m, |i, j| {
            rng.random_range(-0.4..0.4) + if i == j { 2.0 } else { 0.0 }
        });
        let dinv_c = d.partial_piv_lu().solve(&c);
        let closed = &a - &b * &dinv_c;
        let expected = closed.eigenvalues().expect("eigenvalues");
        let sys = StateSpace::new(a, b, c, d).expect("valid system");
        let z = zeros(&sys, None).expect("zeros");
        prop_assert!(set_distance(&z, &expected) < 1e-9);
        let t = random(&mut rng, n, n) + Mat::<f64>::identity(n, n) * 2.0;
        let moved = similarity_transform(&sys, t.as_ref()).expect("T well conditioned");
        prop_assert!(set_distance(&zeros(&moved, None).expect("zeros"), &z) < 1e-8);
        let p0 = poles(&sys).expect("poles");
        prop_assert!(set_distance(&poles(&moved).expect("poles"), &p0) < 1e-8);
    }

    /// Strictly proper square systems (CB generically invertible) have n − m zeros, at
    /// which the system pencil is rank deficient; tall or wide ones have none.
    #[test]
    fn zeros_of_strictly_proper_and_non_square(
        seed in any::<u64>(),
        n in 2usize..=6,
        m in 1usize..=2,
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let a = random_stable(&mut rng, n);
        let (b, c) = (random(&mut rng, n, m), random(&mut rng, m, n));
        let sys = StateSpace::new(a.clone(), b.clone(), c.clone(), Mat::zeros(m, m))
            .expect("valid");
        let z = zeros(&sys, None).expect("zeros");
        prop_assert_eq!(z.len(), n.saturating_sub(m), "zeros {:?}", z);
        for zi in &z {
            let pencil = system_pencil(a.as_ref(), b.as_ref(), c.as_ref(), *zi);
            let s = pencil.singular_values().expect("SVD");
            prop_assert!(
                s[n + m - 1] <= 1e-8 * s[0],
                "σ_min / σ_max = {:e} at {}", s[n + m - 1] / s[0], zi
            );
        }
        // One more output (tall) or one more input (wide): no zeros.
        let (c_tall, d_tall) = (random(&mut rng, m + 1, n), random(&mut rng, m + 1, m));
        let tall = StateSpace::new(a.clone(), b.clone(), c_tall, d_tall).expect("valid");
        prop_assert_eq!(zeros(&tall, None).expect("zeros"), Vec::<c64>::new());
        let b_wide = random(&mut rng, n, m + 1);
        let wide = StateSpace::new(a, b_wide, c, Mat::zeros(m, m + 1)).expect("valid");
        prop_assert_eq!(zeros(&wide, None).expect("zeros"), Vec::<c64>::new());
    }
}

proptest! {
    #![proptest_config(config(24, 0x5eed_0003))]

    /// Balanced truncation: both Gramians of the balanced realisation equal diag(σ), the
    /// reduced model is stable and ‖G − G_r‖∞ ≤ 2 Σ_{i>r} σᵢ on a dense frequency grid.
    #[test]
    fn balanced_truncation_bound(
        seed in any::<u64>(),
        n in 2usize..=7,
        m in 1usize..=2,
        p in 1usize..=2,
        r_frac in 0.0f64..1.0,
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let sys = random_stable_system(&mut rng, n, m, p);
        let (bal, hsv) = balreal(&sys).expect("stable and (generically) minimal");
        prop_assert_eq!(&hankel_singular_values(&sys).expect("hsv"), &hsv);
        prop_assert!(hsv.windows(2).all(|w| w[0] >= w[1]) && hsv[n - 1] > 0.0);
        let wc = controllability_gramian(&bal).expect("stable");
        let wo = observability_gramian(&bal).expect("stable");
        for i in 0..n {
            for j in 0..n {
                let target = if i == j { hsv[i] } else { 0.0 };
                prop_assert!((wc[(i, j)] - target).abs() <= 1e-9 * hsv[0], "Wc[{},{}]", i, j);
                prop_assert!((wo[(i, j)] - target).abs() <= 1e-9 * hsv[0], "Wo[{},{}]", i, j);
            }
        }
        let r = ((r_frac * (n - 1) as f64) as usize + 1).min(n - 1);
        let red = balred(&sys, r).expect("balred");
        prop_assert_eq!(red.nstates(), r);
        if hsv[r - 1] > hsv[r] * (1.0 + 1e-6) {
            prop_assert!(is_stable(&red, None).expect("poles"));
        }
        let bound = 2.0 * hsv[r..].iter().sum::<f64>();
        let mut worst = 0.0_f64;
        for k in 0..=400 {
            let w = if k == 0 {
                0.0
            } else {
                10f64.powf(-3.0 + 6.0 * (k - 1) as f64 / 399.0)
            };
            let s = c64::new(0.0, w);
            let e = sys.eval(s).expect("stable") - red.eval(s).expect("stable");
            worst = worst.max(max_sv(e.as_ref()));
        }
        // Slack: when σ_r ≈ σ_{r+1}, G_r may have a pole very near 0 (seen: −5e−5) and
        // its DC gain then carries a relative rounding error far above ε.
        prop_assert!(
            worst <= bound * (1.0 + 1e-6) + 1e-11 * hsv[0],
            "{:e} > {:e}", worst, bound
        );
        // Any order-r model has ‖G − G_r‖∞ ≥ σ_{r+1}; the grid may miss a sharp peak, so
        // only half of it is required: the comparison is not vacuous.
        prop_assert!(worst >= 0.5 * hsv[r], "{:e} < σ_r+1 / 2 = {:e}", worst, 0.5 * hsv[r]);
        // The frequency response of the balanced realisation is unchanged.
        for w in grid(5) {
            let s = c64::new(0.0, w);
            let g = sys.eval(s).expect("stable");
            let err = (&g - &bal.eval(s).expect("stable")).norm_l2();
            prop_assert!(err <= 1e-9 * g.norm_l2().max(hsv[0]));
        }
    }
}

/// A hand-made SISO example: (s + 1) / ((s + 1)(s + 2)(s + 3)) in companion form, order 3,
/// has minimal order 2, and after minreal no zero is left.
#[test]
fn pole_zero_cancellation_order() {
    let g = StateSpace::from_rows(
        &[
            vec![0.0, 1.0, 0.0],
            vec![0.0, 0.0, 1.0],
            vec![-6.0, -11.0, -6.0],
        ],
        &[vec![0.0], vec![0.0], vec![1.0]],
        &[vec![1.0, 1.0, 0.0]],
        &[vec![0.0]],
    )
    .expect("valid system");
    let z = zeros(&g, None).expect("zeros");
    assert_eq!(z.len(), 1);
    assert!((z[0] - c64::new(-1.0, 0.0)).norm() < 1e-12);
    let m = minreal(&g, None).expect("minreal");
    assert_eq!(m.nstates(), 2);
    assert_eq!(zeros(&m, None), Ok(Vec::new()));
    let mut p = poles(&m).expect("poles");
    p.sort_by(|x, y| x.re.total_cmp(&y.re));
    assert!((p[0] - c64::new(-3.0, 0.0)).norm() < 1e-12);
    assert!((p[1] - c64::new(-2.0, 0.0)).norm() < 1e-12);
}
