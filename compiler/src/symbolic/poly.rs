//! [`Poly`]: sparse multivariate polynomials in the normalised parameters `δ_0, δ_1, …`
//! with `f64` coefficients.

use std::collections::BTreeMap;
use std::fmt;

/// A monomial `∏ δ_k^{e_k}`, stored as its exponent vector with trailing zeros trimmed so
/// that equal monomials compare equal.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Monomial(Vec<u32>);

impl Monomial {
    /// The monomial 1.
    pub fn one() -> Self {
        Self(Vec::new())
    }

    /// `δ_k`.
    pub fn var(k: usize) -> Self {
        let mut e = vec![0; k + 1];
        e[k] = 1;
        Self(e)
    }

    /// From an exponent vector (trailing zeros allowed).
    pub fn from_exponents(mut e: Vec<u32>) -> Self {
        while e.last() == Some(&0) {
            e.pop();
        }
        Self(e)
    }

    /// Exponent of `δ_k`.
    pub fn exponent(&self, k: usize) -> u32 {
        self.0.get(k).copied().unwrap_or(0)
    }

    /// Total degree.
    pub fn degree(&self) -> u32 {
        self.0.iter().sum()
    }

    /// Exponents, `δ_0` first (trailing zeros trimmed).
    pub fn exponents(&self) -> &[u32] {
        &self.0
    }

    fn mul(&self, other: &Self) -> Self {
        let n = self.0.len().max(other.0.len());
        Self::from_exponents(
            (0..n)
                .map(|k| self.exponent(k) + other.exponent(k))
                .collect(),
        )
    }

    /// `self / other` when `other` divides `self`.
    fn div(&self, other: &Self) -> Option<Self> {
        let n = self.0.len().max(other.0.len());
        let mut e = Vec::with_capacity(n);
        for k in 0..n {
            e.push(self.exponent(k).checked_sub(other.exponent(k))?);
        }
        Some(Self::from_exponents(e))
    }

    /// Componentwise minimum (the gcd of two monomials).
    fn gcd(&self, other: &Self) -> Self {
        let n = self.0.len().min(other.0.len());
        Self::from_exponents(
            (0..n)
                .map(|k| self.exponent(k).min(other.exponent(k)))
                .collect(),
        )
    }

    /// Graded lexicographic key: total degree first, then exponents.
    fn grlex(&self) -> (u32, &[u32]) {
        (self.degree(), &self.0)
    }
}

/// A polynomial `Σ c_α δ^α`; zero coefficients are never stored.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Poly {
    terms: BTreeMap<Monomial, f64>,
}

impl Poly {
    /// The zero polynomial.
    pub fn zero() -> Self {
        Self::default()
    }

    /// A constant.
    pub fn constant(c: f64) -> Self {
        Self::monomial(Monomial::one(), c)
    }

    /// `δ_k`.
    pub fn var(k: usize) -> Self {
        Self::monomial(Monomial::var(k), 1.0)
    }

    /// `c δ^α`.
    pub fn monomial(m: Monomial, c: f64) -> Self {
        let mut terms = BTreeMap::new();
        if c != 0.0 {
            terms.insert(m, c);
        }
        Self { terms }
    }

    /// The terms, in increasing monomial order.
    pub fn terms(&self) -> impl Iterator<Item = (&Monomial, f64)> {
        self.terms.iter().map(|(m, &c)| (m, c))
    }

    /// True for the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty()
    }

    /// The constant value, if the polynomial is constant.
    pub fn as_constant(&self) -> Option<f64> {
        match self.terms.len() {
            0 => Some(0.0),
            1 => self.terms.get(&Monomial::one()).copied(),
            _ => None,
        }
    }

    /// The value at `δ = 0`.
    pub fn constant_term(&self) -> f64 {
        self.terms.get(&Monomial::one()).copied().unwrap_or(0.0)
    }

    /// Degree in `δ_k`.
    pub fn degree_in(&self, k: usize) -> u32 {
        self.terms.keys().map(|m| m.exponent(k)).max().unwrap_or(0)
    }

    /// Total degree (0 for constants and zero).
    pub fn degree(&self) -> u32 {
        self.terms.keys().map(Monomial::degree).max().unwrap_or(0)
    }

    /// Largest parameter index that occurs, plus one.
    pub fn nvars(&self) -> usize {
        self.terms.keys().map(|m| m.0.len()).max().unwrap_or(0)
    }

    /// Largest absolute coefficient.
    pub fn max_coeff(&self) -> f64 {
        self.terms.values().fold(0.0, |a, c| a.max(c.abs()))
    }

    fn add_term(&mut self, m: Monomial, c: f64) {
        if c == 0.0 {
            return;
        }
        let entry = self.terms.entry(m).or_insert(0.0);
        *entry += c;
        if *entry == 0.0 {
            // Keep the representation canonical: no stored zeros.
            self.terms.retain(|_, v| *v != 0.0);
        }
    }

    /// `self + other`.
    pub fn add(&self, other: &Self) -> Self {
        let mut out = self.clone();
        for (m, c) in other.terms() {
            out.add_term(m.clone(), c);
        }
        out
    }

    /// `self − other`.
    pub fn sub(&self, other: &Self) -> Self {
        self.add(&other.scale(-1.0))
    }

    /// `α · self`.
    pub fn scale(&self, alpha: f64) -> Self {
        if alpha == 0.0 {
            return Self::zero();
        }
        Self {
            terms: self
                .terms
                .iter()
                .map(|(m, c)| (m.clone(), c * alpha))
                .collect(),
        }
    }

    /// `self · other`.
    pub fn mul(&self, other: &Self) -> Self {
        let mut out = Self::zero();
        for (m1, c1) in self.terms() {
            for (m2, c2) in other.terms() {
                out.add_term(m1.mul(m2), c1 * c2);
            }
        }
        out
    }

    /// `self^k`.
    pub fn pow(&self, k: u32) -> Self {
        let mut out = Self::constant(1.0);
        for _ in 0..k {
            out = out.mul(self);
        }
        out
    }

    /// Value at a point (`delta[k]` is `δ_k`; missing entries count as 0).
    pub fn eval(&self, delta: &[f64]) -> f64 {
        self.terms
            .iter()
            .map(|(m, c)| {
                c * m
                    .0
                    .iter()
                    .enumerate()
                    .map(|(k, &e)| delta.get(k).copied().unwrap_or(0.0).powi(e as i32))
                    .product::<f64>()
            })
            .sum()
    }

    /// The polynomial without its terms of magnitude at most `abs_tol` (rounding residues).
    pub fn without_terms_below(&self, abs_tol: f64) -> Self {
        Self {
            terms: self
                .terms
                .iter()
                .filter(|(_, c)| c.abs() > abs_tol)
                .map(|(m, &c)| (m.clone(), c))
                .collect(),
        }
    }

    /// Splits `self = p₀ + δ_k · q` with `p₀` free of `δ_k`: returns `(p₀, q)`.
    pub fn split_var(&self, k: usize) -> (Self, Self) {
        let mut p0 = Self::zero();
        let mut q = Self::zero();
        let dk = Monomial::var(k);
        for (m, c) in self.terms() {
            if m.exponent(k) == 0 {
                p0.add_term(m.clone(), c);
            } else {
                q.add_term(
                    m.div(&dk)
                        .expect("invariant: δ_k divides a monomial with e_k > 0"),
                    c,
                );
            }
        }
        (p0, q)
    }

    /// The gcd of all monomials (the monomial content).
    pub fn monomial_content(&self) -> Monomial {
        let mut it = self.terms.keys();
        let Some(first) = it.next() else {
            return Monomial::one();
        };
        it.fold(first.clone(), |g, m| g.gcd(m))
    }

    /// Divides by a monomial that divides every term.
    pub fn div_monomial(&self, m: &Monomial) -> Option<Self> {
        let mut out = Self::zero();
        for (t, c) in self.terms() {
            out.add_term(t.div(m)?, c);
        }
        Some(out)
    }

    /// Leading term in graded lexicographic order.
    fn leading(&self) -> Option<(&Monomial, f64)> {
        self.terms
            .iter()
            .max_by(|a, b| a.0.grlex().cmp(&b.0.grlex()))
            .map(|(m, &c)| (m, c))
    }

    /// Exact division `self / divisor`, if the remainder vanishes (multivariate division
    /// in graded lexicographic order). Coefficients whose magnitude falls below
    /// `rel_tol · max|coeff|` during the division count as zero.
    /// The divisor's own coefficients below `rel_tol` of its largest are dropped first
    /// (on δ ∈ [−1, 1] they change its values by less than that), so that rounding
    /// residues in high powers cannot make the leading term meaningless.
    pub fn div_exact(&self, divisor: &Self, rel_tol: f64) -> Option<Self> {
        let dscale = divisor.max_coeff();
        let mut divisor = divisor.clone();
        divisor.terms.retain(|_, c| c.abs() > rel_tol * dscale);
        let (lm, lc) = divisor.leading()?;
        let scale = self.max_coeff().max(f64::MIN_POSITIVE);
        let mut rem = self.clone();
        let mut quo = Self::zero();
        // Each step removes the leading term of the remainder; the number of steps is
        // bounded by the number of monomials below the leading one.
        let max_steps = 64 * (self.terms.len() + 1) * (divisor.terms.len() + 1);
        for _ in 0..max_steps {
            rem.terms.retain(|_, c| c.abs() > rel_tol * scale);
            let Some((rm, rc)) = rem.leading().map(|(m, c)| (m.clone(), c)) else {
                return Some(quo);
            };
            let t = rm.div(lm)?;
            let coef = rc / lc;
            quo.add_term(t.clone(), coef);
            rem = rem.sub(&divisor.mul(&Self::monomial(t, coef)));
        }
        None
    }
}

impl fmt::Display for Poly {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.terms.is_empty() {
            return write!(f, "0");
        }
        for (i, (m, c)) in self.terms.iter().enumerate() {
            let sep = if i == 0 { "" } else { " + " };
            write!(f, "{sep}{c}")?;
            for (k, &e) in m.0.iter().enumerate() {
                match e {
                    0 => {}
                    1 => write!(f, "·δ{k}")?,
                    _ => write!(f, "·δ{k}^{e}")?,
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic_and_eval() {
        let x = Poly::var(0);
        let y = Poly::var(2);
        let p = x.add(&Poly::constant(2.0)).mul(&y.sub(&x)); // (x + 2)(y − x)
        let d = [0.3, 9.0, -0.7];
        assert!((p.eval(&d) - (0.3 + 2.0) * (-0.7 - 0.3)).abs() < 1e-15);
        assert_eq!(p.degree_in(0), 2);
        assert_eq!(p.degree(), 2);
        assert!(p.sub(&p).is_zero());
    }

    #[test]
    fn exact_division() {
        let x = Poly::var(0);
        let y = Poly::var(1);
        let a = x.add(&y.scale(3.0)).add(&Poly::constant(1.0));
        let b = x.mul(&y).sub(&Poly::constant(2.0));
        let q = a.mul(&b).div_exact(&a, 1e-12).unwrap();
        assert_eq!(q, b);
        assert!(a.mul(&b).add(&x).div_exact(&a, 1e-12).is_none());
    }

    #[test]
    fn split_and_content() {
        let x = Poly::var(0);
        let y = Poly::var(1);
        let p = x.mul(&x).mul(&y).add(&x.mul(&y).scale(2.0)); // x²y + 2xy
        assert_eq!(p.monomial_content(), Monomial::from_exponents(vec![1, 1]));
        let (p0, q) = p.split_var(0);
        assert!(p0.is_zero());
        assert_eq!(q, x.mul(&y).add(&y.scale(2.0)));
    }
}
