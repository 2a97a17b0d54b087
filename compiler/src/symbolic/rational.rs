//! [`Rational`]: exact rational functions `n(δ)/d(δ)` of the normalised parameters, kept
//! in a canonical, simplified form.
//!
//! There is no polynomial gcd: a common factor of numerator and denominator is cancelled
//! when the whole denominator (or numerator) divides the other, and, for the
//! [`Bilinear`] factors `1 + c δ_k` that an off-centre parameter's map brings into
//! denominators, factor by factor. The latter is what keeps an off-centre parameter's
//! expressions as small as a centred one's: without it, `m = (p₀ + b δ)/(1 + c δ)` in a
//! centre-of-gravity quotient `(m₁ z₁ + m z)/(m₁ + m)` leaves denominators `(1 + c δ)·G(δ)ᵏ`
//! in which neither side divides the other, and the degrees grow with every operation.
//! A value built from off-centre parameters also carries its *centred form*, the same
//! operations done on those parameters' centred (affine) coordinates, which the LFT
//! realisation uses ([`Rational::in_centred_variables`]).

use std::fmt;

use thiserror::Error;

use super::poly::Poly;

/// Relative size under which a coefficient produced by cancellation counts as zero.
const CANCEL_TOL: f64 = 1e-13;

/// Relative size (to the largest term summed) under which a coefficient left by the
/// change of variables of [`Rational::in_centred_variables`] is a rounding residue.
const SUBSTITUTION_TOL: f64 = 1e-14;

/// Why a rational operation failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RationalError {
    /// Division by the zero function.
    #[error("division by zero")]
    DivisionByZero,
}

/// The denominator factor `1 + c δ_var` of an off-centre parameter's bilinear map
/// (`|c| < 1`, so it is positive on the box).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bilinear {
    /// Index of the parameter's δ.
    pub var: usize,
    /// The coefficient `c` of `1 + c δ`.
    pub c: f64,
}

impl Bilinear {
    /// `1 + c δ_var`.
    pub fn poly(&self) -> Poly {
        Poly::constant(1.0).add(&Poly::var(self.var).scale(self.c))
    }
}

/// A rational function `num / den`.
///
/// Canonical form: `den` is never zero; when `den(0) ≠ 0` it is scaled so that
/// `den(0) = 1` (the form an LFT realisation wants); common monomial factors are removed,
/// a denominator that divides the numerator exactly is cancelled, and so is every
/// [`Bilinear`] factor the value was built from that divides both (with the part of the
/// denominator left once those factors are taken out, when it divides the numerator).
///
/// Equality compares the function's `num` and `den` only.
#[derive(Debug, Clone)]
pub struct Rational {
    num: Poly,
    den: Poly,
    /// The bilinear factors the value was built from (those that may divide `den`), at
    /// most one per parameter; empty for functions of centred parameters only.
    bilinear: Vec<Bilinear>,
    /// The same function in the centred variables of those factors, computed alongside
    /// by the same operations (see [`Self::in_centred_variables`]); `None` without factors.
    centred: Option<Box<Rational>>,
}

impl PartialEq for Rational {
    fn eq(&self, other: &Self) -> bool {
        self.num == other.num && self.den == other.den
    }
}

impl From<Poly> for Rational {
    fn from(p: Poly) -> Self {
        Self {
            num: p,
            den: Poly::constant(1.0),
            bilinear: Vec::new(),
            centred: None,
        }
    }
}

impl From<f64> for Rational {
    fn from(c: f64) -> Self {
        Poly::constant(c).into()
    }
}

impl Rational {
    /// `δ_k`.
    pub fn var(k: usize) -> Self {
        Poly::var(k).into()
    }

    /// `num / den`, simplified.
    pub fn new(num: Poly, den: Poly) -> Result<Self, RationalError> {
        if den.is_zero() {
            return Err(RationalError::DivisionByZero);
        }
        Ok(Self {
            num,
            den,
            bilinear: Vec::new(),
            centred: None,
        }
        .simplified())
    }

    /// `num / (1 + c δ_var)`, the value of an off-centre parameter (see
    /// [`super::ParamMap`]), with `centred` the same value in the parameter's centred
    /// variable `u = (c + δ)/(1 + c δ)` (`centre + half-width · u`). The factor is
    /// remembered, so that the values built from it cancel it (and what it hides) whenever
    /// it divides their numerator; and every value built from it carries its centred form
    /// too, computed by the same operations as for the model with the range centred.
    pub fn bilinear(num: Poly, factor: Bilinear, centred: Poly) -> Self {
        Self {
            num,
            den: factor.poly(),
            bilinear: vec![factor],
            centred: Some(Box::new(centred.into())),
        }
        .simplified()
    }

    /// The centred form (see [`Self::bilinear`]): the one carried, else the function itself.
    fn centred_form(&self) -> Rational {
        match &self.centred {
            Some(c) => (**c).clone(),
            None => Self {
                num: self.num.clone(),
                den: self.den.clone(),
                bilinear: Vec::new(),
                centred: None,
            },
        }
    }

    /// `op` on the centred forms, when one of the operands carries one.
    fn centred_op(
        &self,
        other: &Self,
        op: impl Fn(&Rational, &Rational) -> Option<Rational>,
    ) -> Option<Box<Rational>> {
        if self.centred.is_none() && other.centred.is_none() {
            return None;
        }
        op(&self.centred_form(), &other.centred_form()).map(Box::new)
    }

    /// The bilinear factors the value was built from (see [`Self::bilinear`]).
    pub fn bilinear_factors(&self) -> &[Bilinear] {
        &self.bilinear
    }

    /// The same function in the centred variables `u_k` of the given factors (the other
    /// δ unchanged): `u_k = (c_k + δ_k)/(1 + c_k δ_k)`, the parameter's affine coordinate
    /// (`u = −1, c, 1` at the lower bound, the nominal, the upper bound), i.e.
    /// `δ_k = (u_k − c_k)/(1 − c_k u_k)` substituted and the powers of `1 − c_k u_k`
    /// cleared. A parameter's value `(p₀ + b δ)/(1 + c δ)` becomes `centre + half-width · u`,
    /// so the function is the one the same model with this parameter centred has: a
    /// polynomial of degree `e` in the physical value (a numerator of degree `e` over
    /// `(1 + c δ)ᵉ`) becomes a polynomial of degree `e` in `u`. The result carries no
    /// factors. [`crate::lfr::Lfr::with_bilinear_channels`] maps its realisation back to δ.
    ///
    /// A value built from [`Self::bilinear`] values returns the centred form it carries
    /// (the very numbers of the centred model); the substitution is the fallback.
    pub fn in_centred_variables(&self, factors: &[Bilinear]) -> Self {
        if let Some(c) = &self.centred {
            return (**c).clone();
        }
        if self.bilinear.is_empty() {
            return self.centred_form();
        }
        let (mut num, mut den) = (self.num.clone(), self.den.clone());
        for f in factors {
            let (n, en) = substitute_bilinear(&num, f);
            let (d, ed) = substitute_bilinear(&den, f);
            // n/d = [n̂ / (1 − cu)^en] / [d̂ / (1 − cu)^ed]
            let l = Poly::constant(1.0).sub(&Poly::var(f.var).scale(f.c));
            num = n.mul(&l.pow(ed.saturating_sub(en)));
            den = d.mul(&l.pow(en.saturating_sub(ed)));
        }
        Self::new(num, den).expect("invariant: a change of variables keeps a non-zero denominator")
    }

    /// The numerator.
    pub fn num(&self) -> &Poly {
        &self.num
    }

    /// The denominator.
    pub fn den(&self) -> &Poly {
        &self.den
    }

    /// True when the denominator is a constant.
    pub fn is_polynomial(&self) -> bool {
        self.den.as_constant().is_some()
    }

    /// The constant value, if the function is constant.
    pub fn as_constant(&self) -> Option<f64> {
        Some(self.num.as_constant()? / self.den.as_constant()?)
    }

    /// True for the zero function.
    pub fn is_zero(&self) -> bool {
        self.num.is_zero()
    }

    fn simplified(mut self) -> Self {
        if self.num.is_zero() {
            return Self::from(0.0);
        }
        // Common monomial content.
        let g = self
            .num
            .monomial_content()
            .exponents()
            .iter()
            .zip(self.den.monomial_content().exponents())
            .map(|(a, b)| *a.min(b))
            .collect::<Vec<_>>();
        let g = super::poly::Monomial::from_exponents(g);
        if g.degree() > 0 {
            self.num = self
                .num
                .div_monomial(&g)
                .expect("invariant: content divides numerator");
            self.den = self
                .den
                .div_monomial(&g)
                .expect("invariant: content divides denominator");
        }
        if !self.bilinear.is_empty() && self.den.as_constant().is_none() {
            self.cancel_bilinear();
        }
        // A denominator dividing the numerator (or the other way round) cancels.
        if self.den.as_constant().is_none() {
            if let Some(q) = self.num.div_exact(&self.den, CANCEL_TOL) {
                self.num = q;
                self.den = Poly::constant(1.0);
            } else if let Some(q) = self.den.div_exact(&self.num, CANCEL_TOL) {
                self.num = Poly::constant(1.0);
                self.den = q;
            }
        }
        // Normalise: den(0) = 1 when possible, else the largest coefficient of den is 1.
        let d0 = self.den.constant_term();
        let s = if d0 != 0.0 { d0 } else { self.den.max_coeff() };
        if s != 1.0 {
            self.num = self.num.scale(1.0 / s);
            self.den = self.den.scale(1.0 / s);
        }
        self
    }

    /// With `den = R · Π L_iᵉⁱ` (`L_i` the remembered bilinear factors, `R` free of them):
    /// cancels each `L_i` the numerator has, then `R` if it divides the numerator.
    fn cancel_bilinear(&mut self) {
        let mut rest = self.den.clone();
        let mut powers: Vec<(Poly, u32)> = self
            .bilinear
            .iter()
            .map(|f| {
                let e = strip(&mut rest, f);
                (f.poly(), e)
            })
            .collect();
        if powers.iter().all(|(_, e)| *e == 0) {
            return;
        }
        let mut num = self.num.clone();
        for (l, e) in &mut powers {
            while *e > 0 {
                match num.div_exact(l, CANCEL_TOL) {
                    Some(q) => {
                        num = q;
                        *e -= 1;
                    }
                    None => break,
                }
            }
        }
        if rest.as_constant().is_none()
            && let Some(q) = num.div_exact(&rest, CANCEL_TOL)
        {
            num = q;
            rest = Poly::constant(1.0);
        }
        let mut den = rest;
        for (l, e) in &powers {
            den = den.mul(&l.pow(*e));
        }
        self.num = num;
        self.den = den;
    }

    /// `self` carrying the centred form `centred` (dropped for the zero function).
    fn with_centred(mut self, centred: Option<Box<Rational>>) -> Self {
        self.centred = if self.num.is_zero() { None } else { centred };
        self
    }

    /// The remembered bilinear factors of `self` and `other`.
    fn bilinear_union(&self, other: &Self) -> Vec<Bilinear> {
        let mut out = self.bilinear.clone();
        for f in &other.bilinear {
            if !out.contains(f) {
                out.push(*f);
            }
        }
        out
    }

    /// `self + other`.
    pub fn add(&self, other: &Self) -> Self {
        let centred = self.centred_op(other, |a, b| Some(a.add(b)));
        self.add_plain(other).with_centred(centred)
    }

    /// `self + other` without the centred forms.
    fn add_plain(&self, other: &Self) -> Self {
        let bilinear = self.bilinear_union(other);
        let centred = None;
        if self.den == other.den {
            return Self {
                num: self.num.add(&other.num),
                den: self.den.clone(),
                bilinear,
                centred,
            }
            .simplified();
        }
        // One denominator a multiple of the other (equal up to rounding, or (1 + t²)² and
        // 1 + t²): use the larger one, so that sums of terms sharing a factor do not
        // square it (cos² + sin² of a tan-half-angle would otherwise double its degree).
        if let Some(q) = self.den_quotient(other) {
            return Self {
                num: self.num.mul(&q).add(&other.num),
                den: other.den.clone(),
                bilinear,
                centred,
            }
            .simplified();
        }
        if let Some(q) = other.den_quotient(self) {
            return Self {
                num: self.num.add(&other.num.mul(&q)),
                den: self.den.clone(),
                bilinear,
                centred,
            }
            .simplified();
        }
        Self {
            num: self.num.mul(&other.den).add(&other.num.mul(&self.den)),
            den: self.den.mul(&other.den),
            bilinear,
            centred,
        }
        .simplified()
    }

    /// `q` with `other.den = q · self.den` (to rounding), for non-constant denominators.
    fn den_quotient(&self, other: &Self) -> Option<Poly> {
        if self.den.as_constant().is_some() || other.den.degree() < self.den.degree() {
            return None;
        }
        other.den.div_exact(&self.den, CANCEL_TOL)
    }

    /// `self − other`.
    pub fn sub(&self, other: &Self) -> Self {
        self.add(&other.neg())
    }

    /// `−self`.
    pub fn neg(&self) -> Self {
        self.scale(-1.0)
    }

    /// `α · self`.
    pub fn scale(&self, alpha: f64) -> Self {
        Self {
            num: self.num.scale(alpha),
            den: self.den.clone(),
            bilinear: self.bilinear.clone(),
            centred: None,
        }
        .simplified()
        .with_centred(self.centred.as_ref().map(|c| Box::new(c.scale(alpha))))
    }

    /// `self · other`.
    pub fn mul(&self, other: &Self) -> Self {
        Self {
            num: self.num.mul(&other.num),
            den: self.den.mul(&other.den),
            bilinear: self.bilinear_union(other),
            centred: None,
        }
        .simplified()
        .with_centred(self.centred_op(other, |a, b| Some(a.mul(b))))
    }

    /// `1 / self`.
    pub fn inv(&self) -> Result<Self, RationalError> {
        if self.num.is_zero() {
            return Err(RationalError::DivisionByZero);
        }
        Ok(Self {
            num: self.den.clone(),
            den: self.num.clone(),
            bilinear: self.bilinear.clone(),
            centred: None,
        }
        .simplified()
        .with_centred(
            self.centred
                .as_ref()
                .and_then(|c| c.inv().ok())
                .map(Box::new),
        ))
    }

    /// `self / other`.
    pub fn div(&self, other: &Self) -> Result<Self, RationalError> {
        Ok(self.mul(&other.inv()?))
    }

    /// `self^k` for an integer `k` (negative powers invert).
    pub fn powi(&self, k: i32) -> Result<Self, RationalError> {
        let p = Self {
            num: self.num.pow(k.unsigned_abs()),
            den: self.den.pow(k.unsigned_abs()),
            bilinear: self.bilinear.clone(),
            centred: None,
        }
        .simplified()
        .with_centred(self.centred.as_ref().map(|c| {
            Box::new(
                c.powi(k.abs())
                    .expect("invariant: a positive power never divides"),
            )
        }));
        if k < 0 { p.inv() } else { Ok(p) }
    }

    /// Value at a point; `None` where the denominator vanishes.
    pub fn eval(&self, delta: &[f64]) -> Option<f64> {
        let d = self.den.eval(delta);
        (d != 0.0).then(|| self.num.eval(delta) / d)
    }
}

/// `p(δ_k = (u − c)/(1 − c u)) · (1 − c u)ᵉ` with `e` the degree of `p` in `δ_k`
/// (`f = 1 + c δ_k`), and `e`: `Σ_j p_j (u − c)^j (1 − c u)^{e−j}` for `p = Σ_j p_j δ_kʲ`.
/// The terms that cancel in that sum leave rounding residues, which are dropped: below
/// [`SUBSTITUTION_TOL`] times the largest term summed, they are no part of the function,
/// and left in they would cost Δ channels of their own.
fn substitute_bilinear(p: &Poly, f: &Bilinear) -> (Poly, u32) {
    let e = p.degree_in(f.var);
    if e == 0 {
        return (p.clone(), 0);
    }
    let u = Poly::var(f.var);
    let shifted = u.sub(&Poly::constant(f.c));
    let l = Poly::constant(1.0).sub(&u.scale(f.c));
    let mut rest = p.clone();
    let mut out = Poly::zero();
    let mut scale = 0.0f64;
    for j in 0..=e {
        let (pj, q) = rest.split_var(f.var);
        let term = pj.mul(&shifted.pow(j)).mul(&l.pow(e - j));
        scale = scale.max(term.max_coeff());
        out = out.add(&term);
        rest = q;
    }
    (out.without_terms_below(SUBSTITUTION_TOL * scale), e)
}

/// Divides `p` by the factor `f` as often as it goes; returns the power taken out.
fn strip(p: &mut Poly, f: &Bilinear) -> u32 {
    let l = f.poly();
    let mut e = 0;
    while p.degree_in(f.var) > 0 {
        match p.div_exact(&l, CANCEL_TOL) {
            Some(q) => {
                *p = q;
                e += 1;
            }
            None => break,
        }
    }
    e
}

impl fmt::Display for Rational {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_polynomial() {
            write!(f, "{}", self.num)
        } else {
            write!(f, "({}) / ({})", self.num, self.den)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cancels_common_factors() {
        let x = Rational::var(0);
        let one = Rational::from(1.0);
        // (x² − 1)/(x − 1) = x + 1
        let r = x.mul(&x).sub(&one).div(&x.sub(&one)).unwrap();
        assert!(r.is_polynomial());
        assert_eq!(r, x.add(&one));
        // x / (x y) = 1 / y
        let y = Rational::var(1);
        let r = x.div(&x.mul(&y)).unwrap();
        assert_eq!(r, y.inv().unwrap());
    }

    #[test]
    fn normalised_denominator() {
        let x = Rational::var(0);
        let r = Rational::from(3.0)
            .div(&x.scale(2.0).add(&Rational::from(4.0)))
            .unwrap();
        assert_eq!(r.den().constant_term(), 1.0);
        assert!((r.eval(&[0.5]).unwrap() - 3.0 / 5.0).abs() < 1e-15);
    }

    #[test]
    fn off_centre_factors_cancel_and_centre() {
        // m = (400 + 400 δ)/(1 + δ/3): 0, 400, 600 at δ = −1, 0, 1; d = 2100 + 105 δ₁.
        let f = Bilinear {
            var: 0,
            c: 1.0 / 3.0,
        };
        let m = Rational::bilinear(
            Poly::constant(400.0).add(&Poly::var(0).scale(400.0)),
            f,
            Poly::constant(300.0).add(&Poly::var(0).scale(300.0)),
        );
        let d = Rational::from(2100.0).add(&Rational::var(1).scale(105.0));
        let (z1, z) = (Rational::from(-1.9), Rational::from(-3.0));
        // The inertia about the pivot through the CoG quotient: d z1² + m z², whose only
        // denominator is m's.
        let c = d.mul(&z1).add(&m.mul(&z)).div(&d.add(&m)).unwrap();
        let sq = |x: &Rational| x.mul(x);
        let i = d
            .mul(&sq(&z1.sub(&c)))
            .add(&m.mul(&sq(&z.sub(&c))))
            .add(&d.add(&m).mul(&sq(&c)));
        assert_eq!(i.den(), &f.poly(), "{i}");
        // In the centred variable u = (c + δ)/(1 + c δ), m = 300 + 300 u: a polynomial.
        let u = i.in_centred_variables(&[f]);
        assert!(u.is_polynomial() && u.num().degree() == 1, "{u}");
        for (dl, d1) in [(-1.0, 0.5), (0.0, 0.0), (0.7, -1.0), (1.0, 1.0)] {
            let (mv, dv) = (m.eval(&[dl]).unwrap(), 2100.0 + 105.0 * d1);
            let direct = dv * 1.9 * 1.9 + mv * 9.0;
            let uv = (f.c + dl) / (1.0 + f.c * dl);
            assert!((i.eval(&[dl, d1]).unwrap() - direct).abs() < 1e-9 * direct);
            assert!((u.eval(&[uv, d1]).unwrap() - direct).abs() < 1e-9 * direct);
        }
    }

    #[test]
    fn division_by_zero_is_an_error() {
        let x = Rational::var(0);
        assert_eq!(x.div(&x.sub(&x)), Err(RationalError::DivisionByZero));
    }
}
