//! Unit tests of the H∞ / L∞ norms on systems with closed-form norms.

use faer::{Mat, c64};

use super::*;
use crate::StateSpace;

fn ss(a: &[Vec<f64>], b: &[Vec<f64>], c: &[Vec<f64>], d: &[Vec<f64>]) -> StateSpace {
    StateSpace::from_rows(a, b, c, d).expect("test system")
}

fn second_order(wn: f64, zeta: f64) -> StateSpace {
    ss(
        &[vec![0.0, 1.0], vec![-wn * wn, -2.0 * zeta * wn]],
        &[vec![0.0], vec![wn * wn]],
        &[vec![1.0, 0.0]],
        &[vec![0.0]],
    )
}

#[test]
fn first_order_peak_at_zero() {
    let a = 4.0;
    let h = hinf_norm(&ss(&[vec![-a]], &[vec![1.0]], &[vec![1.0]], &[vec![0.0]])).unwrap();
    assert_eq!(h.status, NormStatus::Finite);
    assert!((h.value - 1.0 / a).abs() <= 1e-14 / a);
    assert!(h.omega_peak.abs() <= 1e-6, "{}", h.omega_peak);
}

#[test]
fn second_order_resonance() {
    for (wn, zeta) in [(3.0, 0.05), (0.2, 1e-4), (50.0, 0.3)] {
        let h = hinf_norm(&second_order(wn, zeta)).unwrap();
        let value = 1.0 / (2.0 * zeta * (1.0 - zeta * zeta).sqrt());
        let wr = wn * (1.0 - 2.0 * zeta * zeta).sqrt();
        assert!(
            (h.value - value).abs() <= 1e-10 * value,
            "ζ = {zeta}: {}",
            h.value
        );
        assert!(
            (h.omega_peak - wr).abs() <= 1e-8 * wr,
            "ζ = {zeta}: {}",
            h.omega_peak
        );
    }
}

#[test]
fn static_gain_is_sigma_max_of_d() {
    let sys =
        StateSpace::static_gain(Mat::from_fn(2, 2, |i, j| [[1.0, 2.0], [3.0, 4.0]][i][j])).unwrap();
    let h = hinf_norm(&sys).unwrap();
    // σ_max of [[1, 2], [3, 4]] = sqrt(15 + sqrt(221)).
    let expect = (15.0 + 221f64.sqrt()).sqrt();
    assert!((h.value - expect).abs() <= 1e-14 * expect);
    assert_eq!(h.omega_peak, f64::INFINITY);
}

#[test]
fn peak_at_infinity_uses_feedthrough() {
    // s / (s + 1) = 1 − 1/(s + 1): |G(jω)| < 1, supremum 1 at ω = ∞.
    let sys = ss(&[vec![-1.0]], &[vec![1.0]], &[vec![-1.0]], &[vec![1.0]]);
    let h = hinf_norm(&sys).unwrap();
    assert!((h.value - 1.0).abs() <= 1e-12);
    assert_eq!(h.omega_peak, f64::INFINITY);
    // A resonance just above σ_max(D): 1 + 1e-3 ω² / (s² + 0.2 s + 1)-like peak.
    let mut sys2 = second_order(1.0, 0.1).into_matrices();
    sys2.3[(0, 0)] = 0.5;
    let sys2 = StateSpace::new(sys2.0, sys2.1, sys2.2, sys2.3).unwrap();
    let h2 = hinf_norm(&sys2).unwrap();
    let ev = crate::freqresp::FrequencyEvaluator::new(&sys2).unwrap();
    let at_peak = ev.eval(h2.omega_peak).unwrap()[(0, 0)].norm();
    assert!((at_peak - h2.value).abs() <= 1e-14 * h2.value);
    for w in crate::freqresp::logspace(-2.0, 2.0, 401) {
        assert!(ev.eval(w).unwrap()[(0, 0)].norm() <= h2.value * (1.0 + 1e-12));
    }
}

#[test]
fn unstable_is_infinite_but_linf_finite() {
    // 1 / (s − 1): unstable; |G(jω)| = 1 / sqrt(1 + ω²), L∞ = 1 at ω = 0.
    let sys = ss(&[vec![1.0]], &[vec![1.0]], &[vec![1.0]], &[vec![0.0]]);
    let h = hinf_norm(&sys).unwrap();
    assert_eq!(h.value, f64::INFINITY);
    assert_eq!(h.status, NormStatus::Unstable);
    let l = linf_norm(&sys).unwrap();
    assert_eq!(l.status, NormStatus::Finite);
    assert!((l.value - 1.0).abs() <= 1e-12);
}

#[test]
fn imaginary_axis_pole_is_infinite() {
    let sys = ss(
        &[vec![0.0, 1.0], vec![-4.0, 0.0]],
        &[vec![0.0], vec![1.0]],
        &[vec![1.0, 0.0]],
        &[vec![0.0]],
    );
    for h in [hinf_norm(&sys).unwrap(), linf_norm(&sys).unwrap()] {
        assert_eq!(h.value, f64::INFINITY);
        assert_eq!(h.status, NormStatus::ImaginaryAxisPole);
        assert!((h.omega_peak - 2.0).abs() < 1e-12);
    }
}

#[test]
fn directions_are_singular_vectors_at_the_peak() {
    // Two inputs, two outputs, two modes.
    let sys = ss(
        &[
            vec![-0.1, 2.0, 0.0, 0.3],
            vec![-2.0, -0.1, 0.0, 0.0],
            vec![0.0, 0.0, -0.05, 5.0],
            vec![0.0, 0.0, -5.0, -0.05],
        ],
        &[
            vec![1.0, 0.0],
            vec![0.0, 1.0],
            vec![1.0, 1.0],
            vec![0.5, -1.0],
        ],
        &[vec![1.0, 0.0, 1.0, 0.0], vec![0.0, 1.0, 0.0, -1.0]],
        &[vec![0.1, 0.0], vec![0.0, 0.2]],
    );
    let h = hinf_norm(&sys).unwrap();
    let g = sys.eval(c64::new(0.0, h.omega_peak)).unwrap();
    let gv = &g * &h.input_direction;
    for i in 0..2 {
        let expect = h.output_direction[i] * c64::new(h.value, 0.0);
        assert!((gv[i] - expect).norm() <= 1e-10 * h.value);
    }
}

#[test]
fn options_are_checked() {
    let sys = second_order(1.0, 0.1);
    let bad = HinfOptions {
        tol: 0.0,
        ..HinfOptions::default()
    };
    assert!(matches!(
        hinf_norm_with(&sys, &bad),
        Err(crate::LtiError::InvalidArgument(_))
    ));
    let no_eq = HinfOptions {
        equilibrate: false,
        ..HinfOptions::default()
    };
    let (a, b) = (
        hinf_norm(&sys).unwrap(),
        hinf_norm_with(&sys, &no_eq).unwrap(),
    );
    assert!((a.value - b.value).abs() <= 1e-12 * a.value);
}

#[test]
fn unstable_mirror_has_the_same_linf_norm() {
    // 1/(s² ∓ 2ζω s + ω²) have the same |G(jω)|: L∞ of the unstable one = H∞ of the stable.
    let (w, z) = (1.5, 0.02);
    let mk = |sign: f64| {
        ss(
            &[vec![0.0, 1.0], vec![-w * w, sign * 2.0 * z * w]],
            &[vec![0.0], vec![1.0]],
            &[vec![1.0, 0.0]],
            &[vec![0.0]],
        )
    };
    let stable = hinf_norm(&mk(-1.0)).unwrap();
    let unstable = linf_norm(&mk(1.0)).unwrap();
    assert_eq!(unstable.status, NormStatus::Finite);
    assert!((stable.value - unstable.value).abs() <= 1e-10 * stable.value);
    assert!((stable.omega_peak - unstable.omega_peak).abs() <= 1e-8 * stable.omega_peak);
}

#[test]
fn badly_scaled_states_give_the_same_norm() {
    // The same transfer function with states in units 1e-6 .. 1e6.
    let base = ss(
        &[
            vec![-0.02, 1.0, 0.0, 0.0],
            vec![-1.0, -0.02, 0.5, 0.0],
            vec![0.0, 0.0, -0.1, 7.0],
            vec![0.0, 0.0, -7.0, -0.1],
        ],
        &[vec![0.0], vec![1.0], vec![0.0], vec![1.0]],
        &[vec![1.0, 0.0, 2.0, 0.0]],
        &[vec![0.0]],
    );
    let s = [1e-6, 1e3, 1.0, 1e6];
    let (a, b, c, d) = base.clone().into_matrices();
    let scaled = StateSpace::new(
        Mat::from_fn(4, 4, |i, j| a[(i, j)] * s[i] / s[j]),
        Mat::from_fn(4, 1, |i, _| b[(i, 0)] * s[i]),
        Mat::from_fn(1, 4, |_, j| c[(0, j)] / s[j]),
        d,
    )
    .unwrap();
    let (h0, h1) = (hinf_norm(&base).unwrap(), hinf_norm(&scaled).unwrap());
    assert!(
        (h0.value - h1.value).abs() <= 1e-10 * h0.value,
        "{} vs {}",
        h0.value,
        h1.value
    );
    assert!((h0.omega_peak - h1.omega_peak).abs() <= 1e-8 * h0.omega_peak);
}

/// `max σ_max` over 20 001 log-spaced frequencies from `10^lo` to `10^hi` rad/s: the
/// dense-grid reference of the flat-peak tests.
fn grid_max(sys: &StateSpace, lo: f64, hi: f64) -> f64 {
    let omegas: Vec<f64> = (0..20_001)
        .map(|i| 10f64.powf(lo + (hi - lo) * f64::from(i) / 20_000.0))
        .collect();
    crate::freqresp::sigma(sys, &omegas)
        .expect("frequency response")
        .iter()
        .map(|s| s[0])
        .fold(0.0, f64::max)
}

/// The H∞ norm at tolerance `tol` (other options default).
fn norm_at_tol(sys: &StateSpace, tol: f64) -> HinfNorm {
    hinf_norm_with(
        sys,
        &HinfOptions {
            tol,
            ..HinfOptions::default()
        },
    )
    .expect("norm")
}

/// S&P Example 2.11's tuned mixed-sensitivity loop (8 states): a flat peak of 1.3757094 at
/// 0.413 rad/s, 3e-4 above σ_max(D) = 1.37526, and a second peak of 1.3756771 at 18.4 rad/s.
/// At `cond(K(γ)) = 6.5e3` the Hamiltonian's eigenvalues near 0.34 rad/s had real parts of
/// 1e-6 and the first peak was missed. Reference: a dense grid of 20 001 frequencies.
#[test]
fn flat_peak_just_above_the_feedthrough_is_found() {
    let sys = crate::io::system_from_json(include_str!("../../tests/data/flat_peak_above_d.json"))
        .expect("test system");
    let grid = grid_max(&sys, -3.0, 3.0);
    for tol in [1e-6, 1e-9, 1e-12] {
        let h = norm_at_tol(&sys, tol);
        assert!(
            h.value >= grid * (1.0 - 1e-12),
            "tol {tol}: {} < grid {grid}",
            h.value
        );
        assert!(
            h.value <= grid * (1.0 + 1e-8),
            "tol {tol}: {} vs grid {grid}",
            h.value
        );
        assert!(
            (h.omega_peak - 0.4132).abs() < 1e-3,
            "tol {tol}: ω = {}",
            h.omega_peak
        );
    }
}

/// S&P Example 2.11's loop as the optimiser left it at norm tolerance 1e-9 (8 states): a
/// very flat peak of 1.3660258 at 0.0248 rad/s (σ_max within 10⁻⁵ of it from 0.01 to 0.05
/// rad/s) and a second one of 1.3660149 at 4.90 rad/s. A level just above the second peak
/// crosses the flat one at 0.0107 and 0.0650 rad/s, transversally but so shallowly that the
/// computed eigenvalues sat 9·10⁻⁴ and 1.5·10⁻⁴ (relative) off the axis, beyond the test's
/// τ = 10⁻⁶: the level test saw no crossing and returned the lower peak. They have no mirror
/// partner, which marks them as imaginary. Reference: a dense grid of 20 001 frequencies.
#[test]
fn shallow_crossings_of_a_very_flat_peak_are_found() {
    let sys = crate::io::system_from_json(include_str!(
        "../../tests/data/flat_peak_shallow_crossings.json"
    ))
    .expect("test system");
    let grid = grid_max(&sys, -4.0, 3.0);
    assert!(grid > 1.36602576, "the flat peak: {grid}");
    for tol in [1e-6, 1e-9, 1e-10, 1e-12] {
        let h = norm_at_tol(&sys, tol);
        assert!(
            h.value >= grid * (1.0 - 1e-12),
            "tol {tol}: {} at {} rad/s < grid {grid}",
            h.value,
            h.omega_peak
        );
        assert!(h.value <= grid * (1.0 + 1e-9), "tol {tol}: {}", h.value);
        assert!(
            (0.01..0.05).contains(&h.omega_peak),
            "tol {tol}: ω = {}",
            h.omega_peak
        );
    }
}
