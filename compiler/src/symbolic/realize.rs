//! Realisation of polynomials, rational functions and matrices of them as [`Lfr`]s.
//!
//! A polynomial is realised by multivariate Horner nesting
//! (`p = p₀ + δ_k · q`, `p₀` free of `δ_k`), a rational function as `n · d⁻¹` (its
//! denominator is normalised to `d(0) = 1`), and a matrix entry by entry followed by the
//! exact structured reduction [`Lfr::reduce`], which merges the occurrences the entries
//! share. A transfer function in `p = 1/s` can also be realised in observer form
//! ([`realize_transfer`]: one channel of `p` per order, no hidden mode).

use faer::Mat;

use super::poly::Poly;
use super::rational::Rational;
use crate::lfr::{Lfr, LfrError};

/// Rank tolerance of the structured reduction, relative to the largest matrix entry.
const REDUCE_TOL: f64 = 1e-12;

/// The LFR of a polynomial (one row, one column).
pub fn realize_poly(p: &Poly) -> Lfr {
    if let Some(c) = p.as_constant() {
        return Lfr::scalar(c);
    }
    // Horner in the variable of highest degree: the fewest nested levels.
    let k = (0..p.nvars())
        .max_by_key(|&k| (p.degree_in(k), std::cmp::Reverse(k)))
        .expect("invariant: a non-constant polynomial has a variable");
    let (p0, q) = p.split_var(k);
    let dq = Lfr::parameter(k)
        .mul(&realize_poly(&q))
        .expect("invariant: 1 × 1 times 1 × 1");
    realize_poly(&p0)
        .add(&dq)
        .expect("invariant: 1 × 1 plus 1 × 1")
}

/// The LFR of a rational function. Fails when the denominator vanishes at δ = 0 (the
/// function is not defined at the nominal point).
pub fn realize_rational(r: &Rational) -> Result<Lfr, LfrError> {
    let n = realize_poly(r.num());
    if r.is_polynomial() {
        let d = r
            .den()
            .as_constant()
            .expect("invariant: polynomial means constant denominator");
        return Ok(n.scale(1.0 / d));
    }
    let d = realize_poly(r.den()).inverse()?;
    n.mul(&d)
}

/// The LFR of the SISO transfer function `Σ nᵢ pⁱ / Σ dᵢ pⁱ` in `p = 1/s` (variable
/// `p_var`), `num[i] = nᵢ`, `den[i] = dᵢ` rational in the other variables, `d₀ ≠ 0` at the
/// nominal point, in observer form: `y = c₀ u + p ([c₁, −e₁] [u; y] + p ([c₂, −e₂] [u; y]
/// + …))`, closed on `y`. It has exactly `n = deg` channels of `p` (a state per order: no
/// hidden mode). Two scalings of the rows are tried and the one with fewer channels of the
/// other variables kept: divided, `cᵢ = nᵢ/d₀`, `eᵢ = dᵢ/d₀` (exact rational division, so
/// common factors cancel: `τ/(τ + p)` has one τ), and undivided, rows `[nᵢ, −dᵢ]` under a
/// single `d₀⁻¹` (`k/(m₁m₂ s⁴ + k(m₁ + m₂) s²)` has six occurrences, not the eight of
/// `k/(m₁m₂)` and `k/m₁ + k/m₂`). Fails when `d₀` vanishes at the nominal point or `num`
/// has more coefficients than `den`.
pub fn realize_transfer(num: &[Rational], den: &[Rational], p_var: usize) -> Result<Lfr, LfrError> {
    if num.len() > den.len() || den.is_empty() {
        return Err(LfrError::Size {
            op: "realize_transfer",
            left: format!("{} numerator coefficients", num.len()),
            right: format!("{} denominator coefficients", den.len()),
        });
    }
    let d0 = &den[0];
    let singular = |_| LfrError::SingularNominal { rcond: 0.0 };
    let divided = observer_form(num, den, p_var, |c| c.div(d0).map_err(singular))?
        .feedback()?
        .reduce(REDUCE_TOL);
    let inv_d0 = realize_rational(&Rational::from(1.0).div(d0).map_err(singular)?)?;
    let undivided = inv_d0
        .mul(&observer_form(num, den, p_var, |c| Ok(c.clone()))?)?
        .feedback()?
        .reduce(REDUCE_TOL);
    Ok(if undivided.channels().len() < divided.channels().len() {
        undivided
    } else {
        divided
    })
}

/// The `1 × 2` LFR `[c₀, 0] + p ([c₁, −e₁] + p ([c₂, −e₂] + …))` of [`realize_transfer`],
/// with `cᵢ = scale(nᵢ)` and `eᵢ = scale(dᵢ)` (`e₀` unused: the row of `p⁰` is `[c₀, 0]`).
fn observer_form(
    num: &[Rational],
    den: &[Rational],
    p_var: usize,
    scale: impl Fn(&Rational) -> Result<Rational, LfrError>,
) -> Result<Lfr, LfrError> {
    let n = den.len() - 1;
    let zero = Rational::from(0.0);
    let row = |i: usize| -> Result<Lfr, LfrError> {
        let c = scale(num.get(i).unwrap_or(&zero))?;
        let e = if i == 0 {
            zero.clone()
        } else {
            scale(&den[i])?.neg()
        };
        realize_matrix(&[vec![c, e]])
    };
    let mut q = row(n)?;
    for i in (0..n).rev() {
        q = row(i)?.add(&Lfr::parameter(p_var).mul(&q)?)?;
    }
    Ok(q)
}

/// The LFR of a matrix of rational functions (`rows[i][j]`), reduced.
pub fn realize_matrix(rows: &[Vec<Rational>]) -> Result<Lfr, LfrError> {
    let ncols = rows.first().map_or(0, Vec::len);
    let mut out: Option<Lfr> = None;
    for (i, row) in rows.iter().enumerate() {
        if row.len() != ncols {
            return Err(LfrError::Size {
                op: "realize_matrix",
                left: format!("row 0 with {ncols} entries"),
                right: format!("row {i} with {}", row.len()),
            });
        }
        let mut r = Lfr::constant(Mat::zeros(1, 0));
        for x in row {
            r = r.hcat(&realize_rational(x)?)?;
        }
        let r = r.reduce(REDUCE_TOL);
        out = Some(match out {
            None => r,
            Some(o) => o.vcat(&r)?,
        });
    }
    Ok(out.map_or_else(
        || Lfr::constant(Mat::zeros(0, ncols)),
        |o| o.reduce(REDUCE_TOL),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `k p² / (1 + c p + p²)` (`k/(s² + c s + 1)` in `p = 1/s`, variables k = 0, c = 1,
    /// p = 2): two channels of p, one of k, one of c; its value matches at random points.
    #[test]
    fn observer_form_has_one_p_channel_per_order() {
        let (k, c, p) = (Poly::var(0), Poly::var(1), 2);
        let k = Rational::from(Poly::constant(2.0).add(&k.scale(0.4)));
        let c = Rational::from(Poly::constant(0.4).add(&c.scale(0.1)));
        let num = [Rational::from(0.0), Rational::from(0.0), k.clone()];
        let den = [Rational::from(1.0), c.clone(), Rational::from(1.0)];
        let l = realize_transfer(&num, &den, p).unwrap();
        assert_eq!(
            (l.repetitions(p), l.repetitions(0), l.repetitions(1)),
            (2, 1, 1)
        );
        for d in [[0.3, -0.7, 0.2], [-1.0, 1.0, -0.5], [0.9, 0.1, 1.3]] {
            let (kv, cv, pv) = (2.0 + 0.4 * d[0], 0.4 + 0.1 * d[1], d[2]);
            let want = kv * pv * pv / (1.0 + cv * pv + pv * pv);
            let got = l.eval(&d).unwrap()[(0, 0)];
            assert!(
                (got - want).abs() < 1e-13 * want.abs().max(1.0),
                "{got} vs {want}"
            );
        }
    }

    /// `τ/(τ + p)` (`τ s/(τ s + 1)`): the τ of the numerator cancels with d₀, one τ left.
    #[test]
    fn observer_form_divides_by_the_leading_coefficient() {
        let tau = Rational::from(Poly::constant(0.1).add(&Poly::var(0).scale(0.05)));
        let l = realize_transfer(
            std::slice::from_ref(&tau),
            &[tau.clone(), Rational::from(1.0)],
            1,
        )
        .unwrap();
        assert_eq!((l.repetitions(1), l.repetitions(0)), (1, 1));
        for d in [[0.5, 0.25], [-1.0, -2.0]] {
            let t = 0.1 + 0.05 * d[0];
            let want = t / (t + d[1]);
            let got = l.eval(&d).unwrap()[(0, 0)];
            assert!((got - want).abs() < 1e-13, "{got} vs {want}");
        }
    }

    #[test]
    fn horner_uses_degree_occurrences() {
        // p = 1 + 2 δ0 + 3 δ0² δ1
        let d0 = Poly::var(0);
        let d1 = Poly::var(1);
        let p = Poly::constant(1.0)
            .add(&d0.scale(2.0))
            .add(&d0.mul(&d0).mul(&d1).scale(3.0));
        let l = realize_poly(&p).reduce(REDUCE_TOL);
        assert_eq!(l.repetitions(0), 2);
        assert_eq!(l.repetitions(1), 1);
        for d in [[0.5, -0.25], [-1.0, 1.0]] {
            assert!((l.eval(&d).unwrap()[(0, 0)] - p.eval(&d)).abs() < 1e-14);
        }
    }

    #[test]
    fn matrix_entrywise_is_exact_and_reduced() {
        // [[m, m l], [m l, m l²]] entry by entry: exact, and reduced below the naive count.
        let m = Rational::from(Poly::constant(2.0).add(&Poly::var(0)));
        let l = Rational::from(Poly::constant(1.0).add(&Poly::var(1).scale(0.1)));
        let ml = m.mul(&l);
        let rows = vec![vec![m.clone(), ml.clone()], vec![ml.clone(), ml.mul(&l)]];
        let naive: usize = rows
            .iter()
            .flatten()
            .map(|r| realize_rational(r).unwrap().channels().len())
            .sum();
        let x = realize_matrix(&rows).unwrap();
        assert!(
            x.channels().len() < naive,
            "{} vs naive {naive}",
            x.channels().len()
        );
        let d = [0.7, -0.4];
        let v = x.eval(&d).unwrap();
        let (mm, ll) = (2.7, 0.96);
        assert!((v[(1, 1)] - mm * ll * ll).abs() < 1e-13 && (v[(0, 1)] - mm * ll).abs() < 1e-13);
    }

    #[test]
    fn structured_product_is_minimal() {
        // The same matrix built as [1; l] m [1, l] (how the multibody blocks are built):
        // one occurrence of m, two of l — the least possible.
        let m = realize_poly(&Poly::constant(2.0).add(&Poly::var(0)));
        let l = realize_poly(&Poly::constant(1.0).add(&Poly::var(1).scale(0.1)));
        let left = Lfr::scalar(1.0).vcat(&l).unwrap();
        let right = Lfr::scalar(1.0).hcat(&l).unwrap();
        let x = left
            .mul(&m)
            .unwrap()
            .mul(&right)
            .unwrap()
            .reduce(REDUCE_TOL);
        assert_eq!((x.repetitions(0), x.repetitions(1)), (1, 2));
        let v = x.eval(&[0.7, -0.4]).unwrap();
        assert!((v[(1, 1)] - 2.7 * 0.96 * 0.96).abs() < 1e-13);
    }

    #[test]
    fn rational_entry() {
        let x = Rational::var(0);
        let r = Rational::from(1.0)
            .div(&Rational::from(2.0).add(&x))
            .unwrap();
        let l = realize_rational(&r).unwrap();
        assert!((l.eval(&[0.5]).unwrap()[(0, 0)] - 0.4).abs() < 1e-15);
        let bad = Rational::from(1.0).div(&x).unwrap();
        assert!(realize_rational(&bad).is_err());
    }
}
