//! Realisation of polynomials, rational functions and matrices of them as [`Lfr`]s.
//!
//! A polynomial is realised by multivariate Horner nesting
//! (`p = p₀ + δ_k · q`, `p₀` free of `δ_k`), a rational function as `n · d⁻¹` (its
//! denominator is normalised to `d(0) = 1`), and a matrix entry by entry followed by the
//! exact structured reduction [`Lfr::reduce`], which merges the occurrences the entries
//! share.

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
