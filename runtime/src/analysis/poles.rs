//! Poles, stability and modal data (natural frequency, damping) of a [`StateSpace`].
//!
//! The poles are the eigenvalues of `A` (faer's real Schur based solver; complex poles
//! come in exact conjugate pairs). Ordering, used by every function here: increasing
//! natural frequency `|λ|`, ties broken by increasing imaginary part, then real part, so
//! that a conjugate pair is adjacent with the negative imaginary part first. Continuous
//! time: stability means `Re λ < 0` for every pole.

use std::cmp::Ordering;

use faer::c64;

use super::eigenvalues;
use crate::{LtiError, StateSpace};

/// One pole and its modal data, as in MATLAB's `damp`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModalInfo {
    /// Natural frequency `ωₙ = |λ|` in rad/s.
    pub omega_n: f64,
    /// Damping ratio `ζ = −Re λ / |λ|` (1 for a stable real pole, −1 for an unstable one,
    /// between −1 and 1 for a complex pole). A pole at the origin gets `ζ = −1` (MATLAB's
    /// convention `ζ = −cos ∠λ` with `∠0 = 0`); it is never NaN.
    pub zeta: f64,
    /// The pole `λ` itself.
    pub pole: c64,
}

/// The ordering of poles and zeros: by `|λ|`, then `Im λ`, then `Re λ`.
pub(crate) fn by_frequency(x: &c64, y: &c64) -> Ordering {
    x.norm()
        .total_cmp(&y.norm())
        .then(x.im.total_cmp(&y.im))
        .then(x.re.total_cmp(&y.re))
}

/// The poles of `sys` (eigenvalues of `A`), sorted by increasing natural frequency `|λ|`,
/// then by increasing imaginary part (see the module doc). Empty for a static gain.
pub fn poles(sys: &StateSpace) -> Result<Vec<c64>, LtiError> {
    let mut p = eigenvalues(sys.a(), "poles: eigenvalues of A")?;
    if p.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
        return Err(LtiError::Decomposition {
            algorithm: "eigenvalues of A".into(),
            detail: "non-finite eigenvalue".into(),
        });
    }
    p.sort_by(by_frequency);
    Ok(p)
}

/// The spectral abscissa `max Re λ` over the poles; `−∞` for a system without states.
pub fn spectral_abscissa(sys: &StateSpace) -> Result<f64, LtiError> {
    Ok(poles(sys)?
        .iter()
        .map(|z| z.re)
        .fold(f64::NEG_INFINITY, f64::max))
}

/// Whether every pole satisfies `Re λ < −margin` (strictly). `margin = None` means 0:
/// plain asymptotic stability, so an integrator or an undamped mode is *not* stable. A
/// positive margin asks for a decay rate of at least `margin` (1/s); a negative one
/// tolerates poles slightly in the right half-plane. A system without states is stable.
pub fn is_stable(sys: &StateSpace, margin: Option<f64>) -> Result<bool, LtiError> {
    let margin = margin.unwrap_or(0.0);
    if !margin.is_finite() {
        return Err(LtiError::InvalidArgument(format!(
            "is_stable: the stability margin must be finite, got {margin}"
        )));
    }
    Ok(spectral_abscissa(sys)? < -margin)
}

/// Modal data of every pole (natural frequency, damping ratio), in the order of [`poles`].
pub fn modal_info(sys: &StateSpace) -> Result<Vec<ModalInfo>, LtiError> {
    Ok(poles(sys)?
        .into_iter()
        .map(|pole| {
            let omega_n = pole.norm();
            let zeta = if omega_n > 0.0 {
                -pole.re / omega_n
            } else {
                -1.0
            };
            ModalInfo {
                omega_n,
                zeta,
                pole,
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    /// Block diagonal: a lightly damped pair (ωₙ = 2, ζ = 0.1), a real pole at −0.5 and
    /// an integrator.
    fn example() -> StateSpace {
        let (wn, z) = (2.0_f64, 0.1_f64);
        let a = Mat::from_fn(4, 4, |i, j| match (i, j) {
            (0, 1) => 1.0,
            (1, 0) => -wn * wn,
            (1, 1) => -2.0 * z * wn,
            (2, 2) => -0.5,
            _ => 0.0,
        });
        StateSpace::new(a, Mat::ones(4, 1), Mat::ones(1, 4), Mat::zeros(1, 1))
            .expect("valid test system")
    }

    #[test]
    fn poles_sorted_by_frequency_with_modal_data() {
        let sys = example();
        let p = poles(&sys).expect("eigenvalues of a 4 × 4 matrix");
        assert_eq!(p.len(), 4);
        assert_eq!(p[0], c64::new(0.0, 0.0));
        assert!((p[1] - c64::new(-0.5, 0.0)).norm() < 1e-14);
        let wd = 2.0 * (1.0_f64 - 0.01).sqrt();
        assert!((p[2] - c64::new(-0.2, -wd)).norm() < 1e-13, "{:?}", p[2]);
        assert!((p[3] - c64::new(-0.2, wd)).norm() < 1e-13, "{:?}", p[3]);
        let m = modal_info(&sys).expect("eigenvalues");
        assert_eq!((m[0].omega_n, m[0].zeta), (0.0, -1.0));
        assert!((m[1].omega_n - 0.5).abs() < 1e-14 && (m[1].zeta - 1.0).abs() < 1e-14);
        for mi in &m[2..] {
            assert!((mi.omega_n - 2.0).abs() < 1e-13);
            assert!((mi.zeta - 0.1).abs() < 1e-13);
        }
    }

    #[test]
    fn stability_and_abscissa() {
        let sys = example();
        assert_eq!(spectral_abscissa(&sys), Ok(0.0));
        assert_eq!(is_stable(&sys, None), Ok(false));
        assert_eq!(is_stable(&sys, Some(-1e-3)), Ok(true));
        let stable = StateSpace::from_rows(
            &[vec![-1.0, 1.0], vec![0.0, -0.2]],
            &[vec![0.0], vec![1.0]],
            &[vec![1.0, 0.0]],
            &[vec![0.0]],
        )
        .expect("valid test system");
        assert_eq!(is_stable(&stable, None), Ok(true));
        assert_eq!(is_stable(&stable, Some(0.1)), Ok(true));
        assert_eq!(is_stable(&stable, Some(0.2)), Ok(false));
        assert!(matches!(
            is_stable(&stable, Some(f64::NAN)),
            Err(LtiError::InvalidArgument(_))
        ));
        let gain = StateSpace::static_gain(Mat::ones(2, 2)).expect("valid gain");
        assert_eq!(spectral_abscissa(&gain), Ok(f64::NEG_INFINITY));
        assert_eq!(is_stable(&gain, None), Ok(true));
        assert_eq!(poles(&gain), Ok(Vec::new()));
    }
}
