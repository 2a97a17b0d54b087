//! [`ParamMap`]: how a physical uncertain parameter depends on its normalised `δ ∈ [−1, 1]`.
//!
//! - Nominal at the centre of the range: affine, `p = c + h δ` (one occurrence of δ).
//! - Nominal off-centre (an asymmetric range such as `250 kg in [0, 1000] kg`): the
//!   bilinear map `p = (p₀ + b δ)/(1 + c δ)` with `p(−1) = lower`, `p(0) = nominal`,
//!   `p(1) = upper`, monotone on [−1, 1] (still one occurrence, the choice of MATLAB's `ureal`
//!   for asymmetric ranges). Then δ = 0 is the nominal model, as the LFT convention wants.
//! - Angles: the parameter is `t = tan(θ/2)`, mapped to δ as above from the range of `t`;
//!   `sin(kθ + φ)` and `cos(kθ + φ)` are rational in `t` (`e^{iθ} = (1 + i t)²/(1 + t²)`).
//!   The range must stay inside (−180°, 180°), where `t` is finite.

use thiserror::Error;

use skychain_runtime::uncertain::{UncertainParameter, normalisation_coefficients};

use super::poly::Poly;
use super::rational::{Bilinear, Rational};

/// Why a parameter's range cannot be normalised.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamMapError {
    /// `lower ≥ upper`, or a non-finite bound.
    #[error("empty or reversed range [{lower}, {upper}]")]
    EmptyRange { lower: f64, upper: f64 },
    /// The nominal is not strictly inside the range.
    #[error("nominal {nominal} is not strictly inside [{lower}, {upper}]")]
    NominalOutside {
        nominal: f64,
        lower: f64,
        upper: f64,
    },
    /// An angle range reaching ±180°, where tan(θ/2) is infinite.
    #[error("angle range [{lower}, {upper}] rad reaches ±π, where tan(θ/2) is infinite")]
    AngleRange { lower: f64, upper: f64 },
    /// The value of an angle parameter asked for directly (only its trigonometric
    /// functions are rational in `t = tan(θ/2)`).
    #[error("the angle itself is not rational in tan(θ/2): use sin, cos or tan of it")]
    AngleValue,
}

/// The normalisation of one uncertain parameter (index `index` into δ). The numeric maps
/// (physical ↔ δ) are the runtime's [`UncertainParameter`] ones, so that the compiled model
/// and the runtime agree by construction; this type adds the symbolic side.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamMap {
    index: usize,
    param: UncertainParameter,
}

impl ParamMap {
    /// A parameter with its nominal value and range, in SI units (radians for angles).
    pub fn new(
        index: usize,
        nominal: f64,
        lower: f64,
        upper: f64,
        angle: bool,
    ) -> Result<Self, ParamMapError> {
        if !(lower.is_finite() && upper.is_finite() && lower < upper) {
            return Err(ParamMapError::EmptyRange { lower, upper });
        }
        if !(nominal > lower && nominal < upper) {
            return Err(ParamMapError::NominalOutside {
                nominal,
                lower,
                upper,
            });
        }
        if angle && (lower <= -std::f64::consts::PI || upper >= std::f64::consts::PI) {
            return Err(ParamMapError::AngleRange { lower, upper });
        }
        Ok(Self {
            index,
            param: UncertainParameter {
                name: String::new(),
                unit: String::new(),
                nominal,
                lower,
                upper,
                angle,
            },
        })
    }

    /// The runtime's description of this parameter (name and unit left empty).
    pub fn parameter(&self) -> &UncertainParameter {
        &self.param
    }

    /// Index of this parameter's δ.
    pub fn index(&self) -> usize {
        self.index
    }

    /// The mapped quantity (`p` or `t`) as a rational function of δ.
    fn mapped(&self) -> Rational {
        let (nom, lo, hi) = self.param.mapped_range();
        let (p0, b, c) = normalisation_coefficients(nom, lo, hi);
        let d = Poly::var(self.index);
        let num = Poly::constant(p0).add(&d.scale(b));
        if c == 0.0 {
            return num.into();
        }
        Rational::new(num, Poly::constant(1.0).add(&d.scale(c)))
            .expect("invariant: 1 + cδ is not the zero polynomial")
    }

    /// The physical value `p(δ)`. Fails for an angle parameter (see [`Self::sin`]).
    ///
    /// Off-centre, the value remembers its denominator `1 + c δ` (a [`Bilinear`] factor),
    /// so that the expressions built from it cancel that factor, and what it hides, as the
    /// same expressions of a centred parameter would (see [`Rational`]), and the
    /// realisation works in the centred variable. A `c` at the rounding level of a
    /// symmetric range written with `±` (`2 m ± 0.01 m` gives `c ≈ 1e-14`, above the runtime's
    /// `1e-14` cut) keeps the plain quotient, so that such models realise as before.
    pub fn value(&self) -> Result<Rational, ParamMapError> {
        if self.param.angle {
            return Err(ParamMapError::AngleValue);
        }
        let (nom, lo, hi) = self.param.mapped_range();
        let (p0, b, c) = normalisation_coefficients(nom, lo, hi);
        if c.abs() <= rounding_level(nom, lo, hi) {
            return Ok(self.mapped());
        }
        let num = Poly::constant(p0).add(&Poly::var(self.index).scale(b));
        // What the same range centred gives (`Self::mapped` with the nominal at 0.5 (lo + hi),
        // as the checker sets it), in the centred variable u = (c + δ)/(1 + c δ).
        let centred =
            Poly::constant(0.5 * (lo + hi)).add(&Poly::var(self.index).scale((hi - lo) / 2.0));
        Ok(Rational::bilinear(
            num,
            Bilinear { var: self.index, c },
            centred,
        ))
    }

    /// `tan(θ/2)` for an angle parameter, `tan(p/2)` is not rational otherwise.
    pub fn tan_half(&self) -> Result<Rational, ParamMapError> {
        if !self.param.angle {
            return Err(ParamMapError::AngleValue);
        }
        Ok(self.mapped())
    }

    /// `(cos kθ, sin kθ)` as rational functions of δ. With `t = tan(θ/2) = N(δ)/D(δ)`
    /// (`D = 1` for an affine map): `e^{ikθ} = (1 + i t)^{2k} / (1 + t²)^k =
    /// (D + i N)^{2k} / (D² + N²)^k`, computed on the polynomials so that both share one
    /// denominator of degree `2|k|` and no spurious factor of `D` appears.
    fn cis(&self, k: i32) -> Result<(Rational, Rational), ParamMapError> {
        let t = self.tan_half()?;
        let (n, d) = (t.num().clone(), t.den().clone());
        // (D + i N)^{2|k|} as (re, im), by repeated multiplication.
        let (mut re, mut im) = (Poly::constant(1.0), Poly::zero());
        for _ in 0..2 * k.unsigned_abs() {
            // (re + i im)(D + i N) = (re D − im N) + i (im D + re N)
            let nre = re.mul(&d).sub(&im.mul(&n));
            let nim = im.mul(&d).add(&re.mul(&n));
            re = nre;
            im = nim;
        }
        let den = d.mul(&d).add(&n.mul(&n)).pow(k.unsigned_abs());
        let cos = Rational::new(re, den.clone()).expect("invariant: D² + N² > 0 on the box");
        let sin = Rational::new(im, den).expect("invariant: D² + N² > 0 on the box");
        Ok((cos, if k < 0 { sin.neg() } else { sin }))
    }

    /// `sin(kθ + φ)` as a rational function of δ (angle parameters only).
    pub fn sin(&self, k: i32, phi: f64) -> Result<Rational, ParamMapError> {
        let (c, s) = self.cis(k)?;
        Ok(s.scale(phi.cos()).add(&c.scale(phi.sin())))
    }

    /// `cos(kθ + φ)` as a rational function of δ (angle parameters only).
    pub fn cos(&self, k: i32, phi: f64) -> Result<Rational, ParamMapError> {
        let (c, s) = self.cis(k)?;
        Ok(c.scale(phi.cos()).sub(&s.scale(phi.sin())))
    }

    /// The physical value (radians for an angle) at a normalised δ.
    pub fn to_physical(&self, delta: f64) -> f64 {
        self.param.to_physical(delta)
    }

    /// The normalised δ of a physical value (radians for an angle); the inverse of
    /// [`Self::to_physical`].
    pub fn to_delta(&self, physical: f64) -> f64 {
        self.param.to_delta(physical)
    }
}

/// The size of the rounding error of `c = (2 nom − hi − lo)/(hi − lo)` (a few ulps of the
/// bounds, relative to the width): a smaller `|c|` is a centred range computed in floating
/// point, not an off-centre nominal.
fn rounding_level(nom: f64, lo: f64, hi: f64) -> f64 {
    8.0 * f64::EPSILON * nom.abs().max(lo.abs()).max(hi.abs()) / (hi - lo)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(r: &Rational, k: usize, d: f64) -> f64 {
        let mut v = vec![0.0; k + 1];
        v[k] = d;
        r.eval(&v).unwrap()
    }

    #[test]
    fn affine_and_bilinear_hit_the_bounds() {
        let m = ParamMap::new(0, 1500.0, 1425.0, 1575.0, false).unwrap();
        let v = m.value().unwrap();
        assert_eq!(v.num().degree(), 1);
        assert!((at(&v, 0, -1.0) - 1425.0).abs() < 1e-9 && (at(&v, 0, 1.0) - 1575.0).abs() < 1e-9);
        let b = ParamMap::new(1, 250.0, 0.0, 1000.0, false).unwrap();
        let v = b.value().unwrap();
        for (d, expect) in [(-1.0, 0.0), (0.0, 250.0), (1.0, 1000.0)] {
            assert!((at(&v, 1, d) - expect).abs() < 1e-9, "{d}");
            assert!((b.to_delta(expect) - d).abs() < 1e-12);
        }
        // Monotone on the box.
        let xs: Vec<f64> = (0..=20)
            .map(|i| at(&v, 1, -1.0 + 0.1 * f64::from(i)))
            .collect();
        assert!(xs.windows(2).all(|w| w[1] > w[0]));
    }

    #[test]
    fn trigonometry_through_tan_half() {
        let deg = std::f64::consts::PI / 180.0;
        let el = ParamMap::new(2, 12.5 * deg, 5.0 * deg, 20.0 * deg, true).unwrap();
        for d in [-1.0, -0.3, 0.0, 0.8, 1.0] {
            let th = el.to_physical(d);
            assert!((el.to_delta(th) - d).abs() < 1e-12);
            for k in [-2, 1, 2, 3] {
                let phi = 10.0 * deg;
                let s = at(&el.sin(k, phi).unwrap(), 2, d);
                let c = at(&el.cos(k, phi).unwrap(), 2, d);
                let a = f64::from(k) * th + phi;
                assert!(
                    (s - a.sin()).abs() < 1e-14 && (c - a.cos()).abs() < 1e-14,
                    "k = {k}, δ = {d}"
                );
            }
        }
        assert!((el.to_physical(-1.0) - 5.0 * deg).abs() < 1e-15);
        assert!((el.to_physical(1.0) - 20.0 * deg).abs() < 1e-15);
        assert_eq!(el.value(), Err(ParamMapError::AngleValue));
    }

    #[test]
    fn bad_ranges() {
        assert!(matches!(
            ParamMap::new(0, 1.0, 2.0, 1.0, false),
            Err(ParamMapError::EmptyRange { .. })
        ));
        assert!(matches!(
            ParamMap::new(0, 3.0, 1.0, 2.0, false),
            Err(ParamMapError::NominalOutside { .. })
        ));
        assert!(matches!(
            ParamMap::new(0, 0.0, -3.2, 1.0, true),
            Err(ParamMapError::AngleRange { .. })
        ));
    }
}
