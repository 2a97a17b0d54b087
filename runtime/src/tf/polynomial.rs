//! [`Polynomial`]: real polynomials in `s` with coefficients in descending powers, as a
//! paper writes them, and their exact arithmetic and Horner evaluation.

use faer::c64;

/// A real polynomial in `s`, coefficients in DESCENDING powers of `s`:
/// `Polynomial::new(vec![3043.0, 958000.0, 7360.0])` is `3043 s² + 958000 s + 7360`.
///
/// Leading zeros are stripped on construction (so `[0, 0, 1, 2]` is `s + 2`); trailing zeros
/// are genuine coefficients (`[1, 0, 0]` is `s²`). The zero polynomial has no coefficients
/// and no degree.
#[derive(Debug, Clone, PartialEq)]
pub struct Polynomial {
    /// Descending powers, first entry non-zero (empty for the zero polynomial).
    coeffs: Vec<f64>,
}

impl Polynomial {
    /// A polynomial from coefficients in descending powers of `s` (leading zeros dropped).
    pub fn new(coeffs: impl Into<Vec<f64>>) -> Self {
        let mut coeffs: Vec<f64> = coeffs.into();
        let lead = coeffs
            .iter()
            .position(|&c| c != 0.0)
            .unwrap_or(coeffs.len());
        coeffs.drain(..lead);
        Self { coeffs }
    }

    /// The constant polynomial `c`.
    pub fn constant(c: f64) -> Self {
        Self::new(vec![c])
    }

    /// The monomial `s`.
    pub fn s() -> Self {
        Self::new(vec![1.0, 0.0])
    }

    /// The zero polynomial.
    pub fn zero() -> Self {
        Self { coeffs: Vec::new() }
    }

    /// The coefficients in descending powers (empty for the zero polynomial; otherwise the
    /// first one is non-zero).
    pub fn coeffs(&self) -> &[f64] {
        &self.coeffs
    }

    /// The degree, `None` for the zero polynomial.
    pub fn degree(&self) -> Option<usize> {
        self.coeffs.len().checked_sub(1)
    }

    /// Whether every coefficient is zero.
    pub fn is_zero(&self) -> bool {
        self.coeffs.is_empty()
    }

    /// Whether every coefficient is finite.
    pub fn is_finite(&self) -> bool {
        self.coeffs.iter().all(|c| c.is_finite())
    }

    /// The leading coefficient (0 for the zero polynomial).
    pub fn leading(&self) -> f64 {
        self.coeffs.first().copied().unwrap_or(0.0)
    }

    /// The coefficient of `s^k` (0 above the degree).
    pub fn coeff_of_power(&self, k: usize) -> f64 {
        let n = self.coeffs.len();
        if k < n { self.coeffs[n - 1 - k] } else { 0.0 }
    }

    /// Value at a complex point by Horner's rule.
    pub fn eval(&self, s: c64) -> c64 {
        self.coeffs
            .iter()
            .fold(c64::new(0.0, 0.0), |acc, &c| acc * s + c64::new(c, 0.0))
    }

    /// Value at a real point by Horner's rule.
    pub fn eval_real(&self, x: f64) -> f64 {
        self.coeffs.iter().fold(0.0, |acc, &c| acc * x + c)
    }

    /// The polynomial times a scalar.
    pub fn scale(&self, k: f64) -> Self {
        Self::new(self.coeffs.iter().map(|c| c * k).collect::<Vec<_>>())
    }
}

impl std::ops::Mul for &Polynomial {
    type Output = Polynomial;
    fn mul(self, rhs: &Polynomial) -> Polynomial {
        if self.is_zero() || rhs.is_zero() {
            return Polynomial::zero();
        }
        let mut out = vec![0.0; self.coeffs.len() + rhs.coeffs.len() - 1];
        for (i, a) in self.coeffs.iter().enumerate() {
            for (j, b) in rhs.coeffs.iter().enumerate() {
                out[i + j] += a * b;
            }
        }
        Polynomial::new(out)
    }
}

impl std::ops::Add for &Polynomial {
    type Output = Polynomial;
    fn add(self, rhs: &Polynomial) -> Polynomial {
        let n = self.coeffs.len().max(rhs.coeffs.len());
        // Align on the constant term: index from the end.
        let out: Vec<f64> = (0..n)
            .rev()
            .map(|k| self.coeff_of_power(k) + rhs.coeff_of_power(k))
            .collect();
        Polynomial::new(out)
    }
}

impl std::ops::Neg for &Polynomial {
    type Output = Polynomial;
    fn neg(self) -> Polynomial {
        self.scale(-1.0)
    }
}

impl std::ops::Sub for &Polynomial {
    type Output = Polynomial;
    fn sub(self, rhs: &Polynomial) -> Polynomial {
        self + &(-rhs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn descending_coefficients_and_degree() {
        let p = Polynomial::new(vec![0.0, 0.0, 3043.0, 958000.0, 7360.0]);
        assert_eq!(p.degree(), Some(2));
        assert_eq!(p.coeffs(), &[3043.0, 958000.0, 7360.0]);
        assert_eq!(p.coeff_of_power(0), 7360.0);
        assert_eq!(p.eval_real(2.0), 3043.0 * 4.0 + 958000.0 * 2.0 + 7360.0);
        assert_eq!(Polynomial::new(vec![1.0, 0.0, 0.0]).degree(), Some(2));
        assert_eq!(Polynomial::new(vec![0.0, 0.0]).degree(), None);
        assert!(Polynomial::new(Vec::new()).is_zero());
    }

    #[test]
    fn arithmetic() {
        let a = Polynomial::new(vec![1.0, 2.0]); // s + 2
        let b = Polynomial::new(vec![1.0, -2.0]); // s - 2
        assert_eq!((&a * &b).coeffs(), &[1.0, 0.0, -4.0]);
        assert_eq!((&a + &b).coeffs(), &[2.0, 0.0]);
        assert_eq!((&a - &a).degree(), None);
        let s = c64::new(0.3, 1.7);
        let v = (&a * &b).eval(s);
        assert!((v - (s * s - c64::new(4.0, 0.0))).norm() < 1e-14);
    }
}
