//! The H2 norm from the controllability Gramian.

use crate::lyapunov::{controllability_gramian, spectral_abscissa};
use crate::{LtiError, StateSpace};

/// The H2 norm `sqrt(trace(C P Cᵀ))`, `P` the controllability Gramian
/// (`A P + P Aᵀ + B Bᵀ = 0`).
///
/// Returns `f64::INFINITY` when `D ≠ 0` (the impulse response has a Dirac part) or when
/// the system is not asymptotically stable (an eigenvalue of `A` with `Re λ ≥ 0`), as
/// MATLAB's `norm(sys, 2)` does. A static gain `D = 0` has norm 0.
pub fn h2_norm(sys: &StateSpace) -> Result<f64, LtiError> {
    let d = sys.d();
    let d_nonzero = (0..d.ncols()).any(|j| (0..d.nrows()).any(|i| d[(i, j)] != 0.0));
    if d_nonzero {
        return Ok(f64::INFINITY);
    }
    if sys.nstates() == 0 {
        return Ok(0.0);
    }
    if spectral_abscissa(sys.a())? >= 0.0 {
        return Ok(f64::INFINITY);
    }
    let p = controllability_gramian(sys)?;
    let cpct = sys.c() * &p * sys.c().transpose();
    let trace: f64 = (0..cpct.nrows()).map(|i| cpct[(i, i)]).sum();
    Ok(trace.max(0.0).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_closed_form() {
        // 1/(s + a): H2 = 1/sqrt(2a).
        let a = 3.0;
        let sys =
            StateSpace::from_rows(&[vec![-a]], &[vec![1.0]], &[vec![1.0]], &[vec![0.0]]).unwrap();
        let h2 = h2_norm(&sys).unwrap();
        assert!((h2 - 1.0 / (2.0 * a).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn second_order_closed_form() {
        // ω² / (s² + 2ζω s + ω²): H2² = ω / (4ζ).
        let (w, z) = (2.5_f64, 0.05_f64);
        let sys = StateSpace::from_rows(
            &[vec![0.0, 1.0], vec![-w * w, -2.0 * z * w]],
            &[vec![0.0], vec![w * w]],
            &[vec![1.0, 0.0]],
            &[vec![0.0]],
        )
        .unwrap();
        let h2 = h2_norm(&sys).unwrap();
        let expect = (w / (4.0 * z)).sqrt();
        assert!((h2 - expect).abs() < 1e-12 * expect, "{h2} vs {expect}");
    }

    #[test]
    fn feedthrough_or_unstable_is_infinite() {
        let with_d =
            StateSpace::from_rows(&[vec![-1.0]], &[vec![1.0]], &[vec![1.0]], &[vec![0.1]]).unwrap();
        assert_eq!(h2_norm(&with_d).unwrap(), f64::INFINITY);
        let unstable =
            StateSpace::from_rows(&[vec![1.0]], &[vec![1.0]], &[vec![1.0]], &[vec![0.0]]).unwrap();
        assert_eq!(h2_norm(&unstable).unwrap(), f64::INFINITY);
        let marginal =
            StateSpace::from_rows(&[vec![0.0]], &[vec![1.0]], &[vec![1.0]], &[vec![0.0]]).unwrap();
        assert_eq!(h2_norm(&marginal).unwrap(), f64::INFINITY);
    }
}
