//! Property tests of the system algebra (`interconnect`) and of tf→ss (`tf`): random small
//! systems (n ≤ 6, m, p ≤ 3) from shrinkable strategies with a fixed proptest seed.

use faer::linalg::solvers::Solve;
use faer::{Mat, c64};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use skychain_runtime::interconnect::{
    FeedbackSign, Sum, connect, feedback, lft_lower, lft_upper, series, star_product,
};
use skychain_runtime::tf::{Polynomial, TransferFunction};
use skychain_runtime::{LtiError, StateSpace};

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 256,
        rng_seed: RngSeed::Fixed(0x5ca1_ab1e),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// A system from flat data in [-1, 1]: `A = R − 2I`, `B`, `C` as drawn, `D` scaled by
/// `dscale` (small `D` keeps algebraic loops well conditioned).
fn build(n: usize, m: usize, p: usize, v: &[f64], dscale: f64) -> StateSpace {
    let mut it = v.iter().copied();
    let mut next = || {
        it.next()
            .expect("strategy draws exactly n²+nm+pn+pm values")
    };
    let a = Mat::from_fn(n, n, |i, j| next() - if i == j { 2.0 } else { 0.0 });
    let b = Mat::from_fn(n, m, |_, _| next());
    let c = Mat::from_fn(p, n, |_, _| next());
    let d = Mat::from_fn(p, m, |_, _| dscale * next());
    StateSpace::new(a, b, c, d).expect("finite, consistent sizes by construction")
}

/// A random system with `m` inputs and `p` outputs and `0..=6` states.
fn system(m: usize, p: usize, dscale: f64) -> impl Strategy<Value = StateSpace> {
    (0..=6usize).prop_flat_map(move |n| {
        proptest::collection::vec(-1.0..1.0f64, n * n + n * m + p * n + p * m)
            .prop_map(move |v| build(n, m, p, &v, dscale))
    })
}

fn dims() -> impl Strategy<Value = usize> {
    1..=3usize
}

fn to_c(m: &Mat<f64>) -> Mat<c64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| c64::new(m[(i, j)], 0.0))
}

fn fro(m: &Mat<c64>) -> f64 {
    let mut s = 0.0;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            s += m[(i, j)].norm_sqr();
        }
    }
    s.sqrt()
}

fn cond(m: &Mat<c64>) -> f64 {
    let s = m
        .singular_values()
        .expect("SVD of a small finite matrix converges");
    let (hi, lo) = s
        .iter()
        .fold((0.0f64, f64::INFINITY), |(h, l), &x| (h.max(x), l.min(x)));
    hi / lo
}

fn max_abs(m: faer::MatRef<'_, f64>) -> f64 {
    let mut s = 0.0f64;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            s = s.max(m[(i, j)].abs());
        }
    }
    s
}

/// Largest entry difference of two realisations, relative to their scale.
fn realisation_diff(x: &StateSpace, y: &StateSpace) -> f64 {
    let pairs = [
        (x.a(), y.a()),
        (x.b(), y.b()),
        (x.c(), y.c()),
        (x.d(), y.d()),
    ];
    let scale = pairs.iter().map(|(p, _)| max_abs(*p)).fold(1.0, f64::max);
    pairs
        .iter()
        .map(|(p, q)| max_abs((p.to_owned() - q.to_owned()).as_ref()))
        .fold(0.0, f64::max)
        / scale
}

const FREQS: [f64; 4] = [0.05, 0.7, 3.0, 40.0];

/// `[0 I_b; I_a 0]` with inputs `[a; b]`, outputs `[b; a]`: the star-product identity.
fn identity_block(a: usize, b: usize) -> StateSpace {
    let d = Mat::from_fn(a + b, a + b, |i, j| {
        f64::from((i < b && j == a + i) || (i >= b && j == i - b))
    });
    StateSpace::static_gain(d).expect("finite")
}

/// `F_l(M, K) = M₁₁ + M₁₂ K (I − M₂₂ K)⁻¹ M₂₁` pointwise; `None` when badly conditioned.
fn lower_pointwise(m: &Mat<c64>, k: &Mat<c64>) -> Option<Mat<c64>> {
    let (nu, ny) = (k.nrows(), k.ncols());
    let (p, q) = (m.nrows() - ny, m.ncols() - nu);
    let m11 = m.submatrix(0, 0, p, q).to_owned();
    let m12 = m.submatrix(0, q, p, nu).to_owned();
    let m21 = m.submatrix(p, 0, ny, q).to_owned();
    let m22 = m.submatrix(p, q, ny, nu).to_owned();
    let l = Mat::<c64>::identity(ny, ny) - &m22 * k;
    if cond(&l) > 1e6 {
        return None;
    }
    Some(m11 + &m12 * k * l.partial_piv_lu().solve(&m21))
}

/// `F_u(M, Δ) = M₂₂ + M₂₁ Δ (I − M₁₁ Δ)⁻¹ M₁₂` pointwise; `None` when badly conditioned.
fn upper_pointwise(m: &Mat<c64>, delta: &Mat<c64>) -> Option<Mat<c64>> {
    let (nd, nz) = (delta.nrows(), delta.ncols());
    let (p, q) = (m.nrows() - nz, m.ncols() - nd);
    let m11 = m.submatrix(0, 0, nz, nd).to_owned();
    let m12 = m.submatrix(0, nd, nz, q).to_owned();
    let m21 = m.submatrix(nz, 0, p, nd).to_owned();
    let m22 = m.submatrix(nz, nd, p, q).to_owned();
    let l = Mat::<c64>::identity(nz, nz) - &m11 * delta;
    if cond(&l) > 1e6 {
        return None;
    }
    Some(m22 + &m21 * delta * l.partial_piv_lu().solve(&m12))
}

fn assert_close(
    got: &Mat<c64>,
    want: &Mat<c64>,
    tol: f64,
    what: &str,
) -> Result<(), TestCaseError> {
    let err = fro(&(got - want));
    prop_assert!(
        err <= tol * fro(want).max(1e-12),
        "{what}: error {err:e}, size {:e}",
        fro(want)
    );
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    /// (P ⋆ Q) ⋆ R = P ⋆ (Q ⋆ R) as realisations (same stacked states), with
    /// P: [w₁; u₁] → [z₁; y₁], Q: [y₁; u₂] → [u₁; y₂], R: [y₂; w₃] → [u₂; z₃].
    #[test]
    fn star_product_is_associative(
        ((w1, u1, z1, y1, u2, y2, w3, z3), p, q, r) in
            (dims(), dims(), dims(), dims(), dims(), dims(), dims(), dims()).prop_flat_map(
                |(w1, u1, z1, y1, u2, y2, w3, z3)| (
                    Just((w1, u1, z1, y1, u2, y2, w3, z3)),
                    system(w1 + u1, z1 + y1, 0.3),
                    system(y1 + u2, u1 + y2, 0.3),
                    system(y2 + w3, u2 + z3, 0.3),
                ),
            ),
    ) {
        let left = star_product(&star_product(&p, &q, u1, y1).unwrap(), &r, u2, y2).unwrap();
        let right = star_product(&p, &star_product(&q, &r, u2, y2).unwrap(), u1, y1).unwrap();
        prop_assert_eq!(left.ninputs(), w1 + w3);
        prop_assert_eq!(left.noutputs(), z1 + z3);
        prop_assert!(realisation_diff(&left, &right) < 1e-12, "diff {:e}", realisation_diff(&left, &right));
    }

    /// `J = [0 I; I 0]` is a left and right identity of the star product.
    #[test]
    fn star_product_identity(g in (dims(), dims()).prop_flat_map(|(m, p)| system(m, p, 1.0)), split in 0..=3usize) {
        let (m, p) = (g.ninputs(), g.noutputs());
        let (nu, ny) = (split.min(m), split.min(p));
        let right = star_product(&g, &identity_block(ny, nu), nu, ny).unwrap();
        prop_assert!(realisation_diff(&right, &g) < 1e-15);
        let left = star_product(&identity_block(m, p), &g, p, m).unwrap();
        prop_assert!(realisation_diff(&left, &g) < 1e-15);
        // Channels that bypass J keep g's names.
        prop_assert_eq!(&right.inputs()[..m - nu], &g.inputs()[..m - nu]);
        prop_assert_eq!(&right.outputs()[..p - ny], &g.outputs()[..p - ny]);
        prop_assert_eq!(right.states(), g.states());
    }

    /// `feedback(G, K)` equals `(I + G K)⁻¹ G` (and `(I − G K)⁻¹ G` for positive feedback)
    /// at a few frequencies, relative 1e-9, where `I ∓ G K` is well conditioned.
    #[test]
    fn feedback_matches_closed_form(
        (g, k) in (dims(), dims()).prop_flat_map(|(m, p)| (system(m, p, 1.0), system(p, m, 1.0))),
        positive in any::<bool>(),
    ) {
        let sign = if positive { FeedbackSign::Positive } else { FeedbackSign::Negative };
        let sg = if positive { -1.0 } else { 1.0 };
        let t = match feedback(&g, &k, sign) {
            Ok(t) => t,
            Err(LtiError::IllPosed { .. }) => return Ok(()),
            Err(e) => return Err(TestCaseError::fail(format!("{e}"))),
        };
        for w in FREQS {
            let s = c64::new(0.0, w);
            let (Ok(gv), Ok(kv)) = (g.eval(s), k.eval(s)) else { continue };
            let gk = &gv * &kv;
            let l = Mat::<c64>::from_fn(gk.nrows(), gk.ncols(), |i, j| {
                gk[(i, j)] * sg + if i == j { c64::new(1.0, 0.0) } else { c64::new(0.0, 0.0) }
            });
            if cond(&l) > 1e6 { continue; }
            let want = l.partial_piv_lu().solve(&gv);
            let Ok(got) = t.eval(s) else { continue };
            assert_close(&got, &want, 1e-9, "feedback")?;
        }
    }

    /// Static LFTs equal direct substitution; dynamic ones equal pointwise substitution of
    /// the frequency responses, for `F_l` with static and dynamic `K` and `F_u` with static Δ.
    #[test]
    fn lft_matches_substitution(
        (m, kd, ks, dd) in (dims(), dims(), 1..=2usize, 1..=2usize).prop_flat_map(|(q, p, nu, ny)| (
            system(q + nu, p + ny, 1.0),
            system(ny, nu, 1.0),
            proptest::collection::vec(-1.0..1.0f64, nu * ny),
            proptest::collection::vec(-1.0..1.0f64, ny * nu),
        )),
    ) {
        let (nu, ny) = (kd.noutputs(), kd.ninputs());
        let kstat = Mat::from_fn(nu, ny, |i, j| ks[i * ny + j]);
        // Δ for the upper LFT closes M's first ny outputs into its first nu inputs.
        let delta = Mat::from_fn(nu, ny, |i, j| dd[i * ny + j]);
        let static_m = StateSpace::static_gain(m.d().to_owned()).unwrap();
        let cases: [(&str, Result<StateSpace, LtiError>); 4] = [
            ("F_l static", lft_lower(&static_m, &kstat)),
            ("F_l const K", lft_lower(&m, &kstat)),
            ("F_l dynamic K", lft_lower(&m, &kd)),
            ("F_u const Δ", lft_upper(&m, &delta)),
        ];
        for (what, res) in cases {
            let Ok(sys) = res else { continue };
            for w in FREQS {
                let s = c64::new(0.0, w);
                let (mv, Ok(kv)) = (if what == "F_l static" { Ok(to_c(&m.d().to_owned())) } else { m.eval(s) }, kd.eval(s)) else { continue };
                let Ok(mv) = mv else { continue };
                let want = match what {
                    "F_u const Δ" => upper_pointwise(&mv, &to_c(&delta)),
                    "F_l dynamic K" => lower_pointwise(&mv, &kv),
                    _ => lower_pointwise(&mv, &to_c(&kstat)),
                };
                let Some(want) = want else { continue };
                let Ok(got) = sys.eval(s) else { continue };
                assert_close(&got, &want, 1e-9, what)?;
            }
        }
    }

    /// A unity-feedback loop written by names with `connect` equals `feedback(K G, I)`.
    #[test]
    fn connect_equals_feedback(
        (g, k) in (dims(), dims()).prop_flat_map(|(m, p)| (system(m, p, 0.3), system(p, m, 0.3))),
    ) {
        let (m, p) = (g.ninputs(), g.noutputs());
        let names = |pre: &str, k: usize| (1..=k).map(|i| format!("{pre}{i}")).collect::<Vec<_>>();
        let (u, y, e, r) = (names("u", m), names("y", p), names("e", p), names("r", p));
        let g = g.with_inputs(u.clone()).unwrap().with_outputs(y.clone()).unwrap();
        let k = k.with_inputs(e.clone()).unwrap().with_outputs(u.clone()).unwrap();
        let sums: Vec<Sum> = (0..p).map(|i| Sum::new(e[i].clone(), &[(r[i].as_str(), 1.0), (y[i].as_str(), -1.0)])).collect();
        let rs: Vec<&str> = r.iter().map(String::as_str).collect();
        let ys: Vec<&str> = y.iter().map(String::as_str).collect();
        let by_names = connect(&[g.clone(), k.clone()], &sums, &rs, &ys).unwrap();
        let reference = feedback(&series(&k, &g).unwrap(), &StateSpace::static_gain(Mat::identity(p, p)).unwrap(), FeedbackSign::Negative).unwrap();
        prop_assert_eq!(by_names.inputs(), r.as_slice());
        prop_assert_eq!(by_names.outputs(), y.as_slice());
        for w in FREQS {
            let s = c64::new(0.0, w);
            let (Ok(a), Ok(b)) = (by_names.eval(s), reference.eval(s)) else { continue };
            assert_close(&a, &b, 1e-9, "connect vs feedback")?;
        }
    }

    /// tf→ss of random proper functions, poles and zeros spread over four decades (damping
    /// ≥ 0.05, so |G(jω)| has no zero on the axis; zeros may be in the RHP), equals the
    /// polynomial quotient to 1e-10 relative, or, where |G(jω)| is far below the size of
    /// the terms that make it up, to the first-order backward-error floor of evaluating ANY
    /// state-space form, `1e-12 (|D| + ‖sI−A‖ ‖C(sI−A)⁻¹‖ ‖(sI−A)⁻¹B‖)` (e.g. D = 1 but
    /// |G(0)| = 1e-7: `D + C(sI−A)⁻¹B` cancels two terms of size 1). The paper's functions
    /// are held to the strict 1e-10 in the `tf` unit tests.
    #[test]
    fn tf_to_ss_matches_polynomials(
        poles in proptest::collection::vec((-1.0..3.0f64, 0.05..1.0f64, any::<bool>()), 1..=3),
        zeros in proptest::collection::vec((-1.0..3.0f64, prop_oneof![-1.0..-0.05f64, 0.05..1.0f64], any::<bool>()), 0..=3),
        gain_exp in -3.0..3.0f64,
    ) {
        // Factors: (s + a) with a = 10^e, or (s² + 2ζω s + ω²) with ω = 10^e.
        let factor = |e: f64, z: f64, quad: bool| {
            let w = 10f64.powf(e);
            if quad { Polynomial::new(vec![1.0, 2.0 * z * w, w * w]) } else { Polynomial::new(vec![1.0, z.signum() * w]) }
        };
        let den = poles.iter().fold(Polynomial::constant(1.0), |acc, &(e, z, q)| &acc * &factor(e, z, q));
        let nmax = den.degree().unwrap_or(0);
        let mut num = Polynomial::constant(10f64.powf(gain_exp));
        for &(e, z, q) in &zeros {
            let f = factor(e, z, q);
            if (&num * &f).degree().unwrap_or(0) <= nmax { num = &num * &f; }
        }
        let g = TransferFunction::new(num, den).unwrap();
        let ss = g.to_state_space().unwrap();
        let d = ss.d()[(0, 0)].abs();
        for w in [0.1, 0.3, 1.0, 7.0, 50.0, 400.0, 3e3] {
            let s = c64::new(0.0, w);
            let want = g.eval(s).unwrap();
            let got = ss.eval(s).unwrap()[(0, 0)];
            let err = (got - want).norm();
            let floor = backward_error_floor(&ss, s);
            prop_assert!(err <= 1e-10 * want.norm() + 1e-12 * (d + floor), "ω = {w}: {err:e} vs |G| = {:e}, D = {d:e}", want.norm());
        }
    }
}

/// `‖sI−A‖ ‖C(sI−A)⁻¹‖ ‖(sI−A)⁻¹B‖` (Frobenius norms): the first-order amplification of a
/// backward error in the resolvent solve.
fn backward_error_floor(g: &StateSpace, s: c64) -> f64 {
    let n = g.nstates();
    if n == 0 {
        return 0.0;
    }
    let a = to_c(&g.a().to_owned());
    let si_a = Mat::<c64>::from_fn(
        n,
        n,
        |i, j| if i == j { s } else { c64::new(0.0, 0.0) } - a[(i, j)],
    );
    let rb = si_a.partial_piv_lu().solve(&to_c(&g.b().to_owned()));
    let si_at = si_a.transpose().to_owned();
    let crt = si_at
        .partial_piv_lu()
        .solve(&to_c(&g.c().transpose().to_owned()));
    fro(&si_a) * fro(&crt) * fro(&rb)
}
