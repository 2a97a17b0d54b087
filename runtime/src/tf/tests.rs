//! Unit tests of the transfer-function module: the paper's ill-scaled controllers and
//! weights, and the Padé approximants.

use super::*;

fn jw(w: f64) -> c64 {
    c64::new(0.0, w)
}

fn tf(num: &[f64], den: &[f64]) -> TransferFunction {
    TransferFunction::from_coeffs(num, den).expect("test data: non-zero finite denominator")
}

/// The controllers and weight of the paper, with coefficients spanning eight decades.
fn paper_functions() -> Vec<(&'static str, TransferFunction)> {
    let c1 = tf(&[3043.0, 958000.0, 7360.0], &[1.0, 357.0, 900.0]);
    let c2 = tf(&[140.0, 3259.0, 166.0], &[1.0, 357.0, 900.0]);
    let kel = tf(&[0.36, 33.0, 284.0, 4823.0], &[1.0, 1054.0, 1807.0, 665.0]);
    let lead = tf(&[100.0, 0.01], &[100.0, 1.0]);
    let wu = &(&tf(&[2.5e5, 2.5e5 * 0.56, 2.5e5 * 0.16], &[1.0, 56.0, 1600.0]) * &lead) * &lead;
    vec![("C1", c1), ("C2", c2), ("K_el", kel), ("W_u", wu)]
}

fn log_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64))
        .collect()
}

/// tf→ss of the paper's functions: the realisation's frequency response equals the
/// polynomial quotient to 1e-10 relative on 1e-3..1e5 rad/s. For `W_u` below 1 rad/s the
/// response (→ 2.5e-3 at DC) is a cancellation of its feedthrough `D = 2.5e5` against
/// `C(sI−A)⁻¹B`: no realisation with that D can be relatively accurate there, so the
/// error is measured against `|G| + |D|` (the backward-error scale of `C(sI−A)⁻¹B + D`).
#[test]
fn paper_functions_realise_accurately() {
    for (name, g) in paper_functions() {
        let ss = g.to_state_space().expect("paper functions are proper");
        assert_eq!(
            ss.nstates(),
            g.den().degree().expect("non-zero denominator")
        );
        let d = ss.d()[(0, 0)].abs();
        for w in log_grid(1e-3, 1e5, 81) {
            let exact = g.eval(jw(w)).expect("no pole on the imaginary axis");
            let got = ss.eval(jw(w)).expect("no pole on the imaginary axis")[(0, 0)];
            let rel = (got - exact).norm() / exact.norm();
            let mixed = (got - exact).norm() / (exact.norm() + d);
            assert!(
                rel < 1e-10 || (name == "W_u" && w < 1.0 && mixed < 1e-13),
                "{name} at {w} rad/s: relative error {rel:e} (mixed {mixed:e})"
            );
        }
    }
}

#[test]
fn balancing_tames_the_companion_form() {
    // C1's companion matrix [−357 1; −900 0] has off-diagonal entries 1 and 900; balanced,
    // they are within a factor 8 of each other (≈ √900 = 30 each).
    let ss = paper_functions()[0].1.to_state_space().expect("proper");
    let a = ss.a();
    let ratio = (a[(0, 1)].abs() / a[(1, 0)].abs()).max(a[(1, 0)].abs() / a[(0, 1)].abs());
    assert!(ratio <= 8.0, "off-diagonal ratio {ratio}");
    assert!(a[(0, 1)].abs().max(a[(1, 0)].abs()) < 100.0, "A = {a:?}");
}

#[test]
fn improper_and_zero_denominator_are_rejected() {
    let e = tf(&[1.0, 0.0, 0.0], &[1.0, 1.0]).to_state_space();
    assert!(matches!(
        e,
        Err(LtiError::Improper {
            num_degree: 2,
            den_degree: 1,
            ..
        })
    ));
    assert!(matches!(
        TransferFunction::from_coeffs(&[1.0], &[0.0, 0.0]),
        Err(LtiError::InvalidArgument(_))
    ));
    assert!(matches!(
        TransferFunction::from_coeffs(&[f64::NAN], &[1.0]),
        Err(LtiError::NonFinite { .. })
    ));
    assert!(matches!(
        tf(&[1.0], &[1.0, 0.0]).eval(jw(0.0)),
        Err(LtiError::Singular { .. })
    ));
}

#[test]
fn algebra_of_transfer_functions() {
    let a = tf(&[1.0], &[1.0, 1.0]);
    let b = tf(&[2.0, 1.0], &[1.0, 3.0]);
    let s = c64::new(0.2, 1.3);
    let (va, vb) = (a.eval(s).unwrap(), b.eval(s).unwrap());
    assert!(((&a * &b).eval(s).unwrap() - va * vb).norm() < 1e-14);
    assert!(((&a + &b).eval(s).unwrap() - (va + vb)).norm() < 1e-14);
    assert!(((&a - &b).eval(s).unwrap() - (va - vb)).norm() < 1e-14);
}

#[test]
fn transfer_matrix_stacks_entries() {
    let g = TransferMatrix::new(vec![
        vec![tf(&[1.0], &[1.0, 1.0]), tf(&[2.0], &[1.0, 2.0, 5.0])],
        vec![tf(&[3.0], &[1.0]), tf(&[1.0, 0.0], &[1.0, 4.0])],
    ])
    .unwrap()
    .with_inputs(["f", "tau"])
    .unwrap()
    .with_outputs(["theta", "omega"])
    .unwrap();
    let ss = g.to_state_space().unwrap();
    assert_eq!(ss.nstates(), 4);
    assert_eq!(ss.inputs(), &["f".to_string(), "tau".to_string()]);
    assert_eq!(ss.outputs(), &["theta".to_string(), "omega".to_string()]);
    for w in [0.1, 1.0, 10.0] {
        let (x, y) = (g.eval(jw(w)).unwrap(), ss.eval(jw(w)).unwrap());
        for i in 0..2 {
            for j in 0..2 {
                assert!((x[(i, j)] - y[(i, j)]).norm() <= 1e-12 * x[(i, j)].norm().max(1.0));
            }
        }
    }
    assert!(TransferMatrix::new(vec![vec![tf(&[1.0], &[1.0])], vec![]]).is_err());
}

#[test]
fn pade_third_order_textbook_coefficients() {
    // (120 − 60x + 12x² − x³)/(120 + 60x + 12x² + x³), x = sτ, τ = 70 ms.
    let tau = 0.07;
    let c = pade_coefficients(3);
    for (k, expect) in [1.0, 60.0 / 120.0, 12.0 / 120.0, 1.0 / 120.0]
        .iter()
        .enumerate()
    {
        assert!((c[k] - expect).abs() < 1e-15, "c_{k} = {}", c[k]);
    }
    let r = pade(tau, 3).unwrap();
    let (num, den) = (r.num(), r.den());
    assert_eq!((num.degree(), den.degree()), (Some(3), Some(3)));
    // Rescale so that the constant term of the denominator is 120.
    let k = 120.0 / den.coeff_of_power(0);
    let want_den = [120.0, 60.0 * tau, 12.0 * tau * tau, tau * tau * tau];
    for (p, w) in want_den.iter().enumerate() {
        let sign = if p % 2 == 1 { -1.0 } else { 1.0 };
        assert!(
            (den.coeff_of_power(p) * k - w).abs() <= 1e-13 * w,
            "den s^{p}"
        );
        assert!(
            (num.coeff_of_power(p) * k - sign * w).abs() <= 1e-13 * w,
            "num s^{p}"
        );
    }
}

/// `(N!)² / ((2N)! (2N+1)!)`, the constant of the Padé remainder.
fn pade_error_constant(n: usize) -> f64 {
    // (N!)²/(2N)! = Π_{k=1}^{N} k/(N+k), then divide by (2N+1)!.
    let c: f64 = (1..=n).map(|k| k as f64 / (n + k) as f64).product();
    (1..=2 * n + 1).fold(c, |acc, k| acc / k as f64)
}

/// Orders 1..8, ωτ on 1e-3..20: all-pass to rounding (TF and SS), error (and the phase
/// error `2 asin(err/2)` it implies) within the
/// rigorous remainder bound `C_N (ωτ)^{2N+1} / |P_N(jωτ)|` (+ rounding), `|P_N(jωτ)| ≥ 1`
/// (so the simpler bound `C_N (ωτ)^{2N+1}` holds too), and the bound is tight (error ≥
/// half of it) wherever it lies between 1e-8 and 1e-2.
#[test]
fn pade_all_pass_and_error_bound() {
    let tau = 0.07;
    for n in 1..=8 {
        let r = pade(tau, n).unwrap();
        let ss = pade_state_space(tau, n).unwrap();
        assert_eq!(ss.nstates(), n);
        let cn = pade_error_constant(n);
        let p = Polynomial::new(pade_coefficients(n).into_iter().rev().collect::<Vec<_>>());
        for y in log_grid(1e-3, 20.0, 200) {
            let w = y / tau;
            let v = r.eval(jw(w)).unwrap();
            assert!(
                (v.norm() - 1.0).abs() < 4.0 * f64::EPSILON,
                "|R_{n}| at ωτ = {y}"
            );
            let vs = ss.eval(jw(w)).unwrap()[(0, 0)];
            assert!(
                (vs.norm() - 1.0).abs() < 1e-11,
                "|R_{n}| (ss) at ωτ = {y}: {}",
                vs.norm()
            );
            assert!((vs - v).norm() < 1e-11, "ss vs tf, order {n}, ωτ = {y}");
            let exact = c64::new(y.cos(), -y.sin());
            let err = (exact - v).norm();
            let q = p.eval(jw(y)).norm();
            assert!(q >= 1.0 - 1e-15, "|P_{n}(j{y})| = {q}");
            let bound = cn * y.powi(2 * n as i32 + 1) / q;
            assert!(
                err <= bound * (1.0 + 1e-9) + 1e-14,
                "order {n}, ωτ = {y}: {err:e} > {bound:e}"
            );
            assert!(err <= cn * y.powi(2 * n as i32 + 1) + 1e-14);
            // Both sides are unimodular, so the phase error is 2 asin(err / 2).
            let phase = (v * c64::new(y.cos(), y.sin())).arg().abs();
            assert!(phase <= 2.0 * (bound.min(2.0) / 2.0).asin() * (1.0 + 1e-9) + 1e-14);
            if (1e-8..1e-2).contains(&bound) {
                assert!(err >= 0.5 * bound, "order {n}, ωτ = {y}: bound not tight");
            }
        }
    }
}

#[test]
fn pade_edge_cases() {
    assert!(matches!(pade(-1.0, 3), Err(LtiError::InvalidArgument(_))));
    assert!(matches!(
        pade(f64::NAN, 3),
        Err(LtiError::InvalidArgument(_))
    ));
    assert!(matches!(
        pade_state_space(f64::INFINITY, 3),
        Err(LtiError::InvalidArgument(_))
    ));
    assert_eq!(
        pade(0.5, 0).unwrap().eval(jw(3.0)).unwrap(),
        c64::new(1.0, 0.0)
    );
    assert_eq!(pade_state_space(0.0, 4).unwrap().nstates(), 0);
    // Large orders stay all-pass and accurate at low frequency, as TF and in state space.
    let r = pade(0.07, 40).unwrap();
    for y in [0.1, 1.0, 10.0, 100.0] {
        let v = r.eval(jw(y / 0.07)).unwrap();
        assert!((v.norm() - 1.0).abs() < 1e-14);
        if y <= 10.0 {
            assert!(
                (v - c64::new(y.cos(), -y.sin())).norm() < 1e-12,
                "TF order 40 at ωτ = {y}"
            );
        }
    }
    for n in [20, 40, 80, 200] {
        let ss = pade_state_space(0.07, n).unwrap();
        for y in [0.1, 1.0, 10.0] {
            let v = ss.eval(jw(y / 0.07)).unwrap()[(0, 0)];
            let exact = c64::new(y.cos(), -y.sin());
            assert!(
                (v.norm() - 1.0).abs() < 1e-6,
                "order {n} at ωτ = {y}: |R| = {}",
                v.norm()
            );
            assert!((v - exact).norm() < 1e-6, "order {n} at ωτ = {y}");
        }
    }
}
