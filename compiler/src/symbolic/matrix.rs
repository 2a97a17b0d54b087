//! Realisation of polynomial matrices with few occurrences: the matrix form of Horner's
//! scheme with an SVD factorisation at each level (Morton's factorisation generalised).
//!
//! `P(δ) = P₀ + δ_k Q(δ)` with `P₀` free of `δ_k`. The coefficient matrices of `Q` span a
//! column space of dimension `r` (and a row space of dimension `r'`); with an orthonormal
//! basis `U` of the smaller of the two, `δ_k Q = U (δ_k I_r) (Uᵀ Q)` (or
//! `(Q V)(δ_k I_{r'}) Vᵀ`), so `δ_k` occurs `min(r, r')` times at this level instead of once
//! per entry. The variable split first is the one with the smallest such rank.

use std::collections::BTreeSet;

use faer::Mat;

use super::poly::{Monomial, Poly};
use crate::lfr::Lfr;

/// Relative singular-value threshold of the rank decisions.
const RANK_TOL: f64 = 1e-12;

/// A dense polynomial matrix, row-major.
type PolyMat = Vec<Vec<Poly>>;

fn dims(p: &PolyMat) -> (usize, usize) {
    (p.len(), p.first().map_or(0, Vec::len))
}

/// The monomials that occur anywhere in `p`.
fn monomials(p: &PolyMat) -> Vec<Monomial> {
    let set: BTreeSet<Monomial> = p
        .iter()
        .flatten()
        .flat_map(|e| e.terms().map(|(m, _)| m.clone()))
        .collect();
    set.into_iter().collect()
}

/// The coefficient matrix of monomial `m` in `p`.
fn coefficient(p: &PolyMat, m: &Monomial) -> Mat<f64> {
    let (r, c) = dims(p);
    Mat::from_fn(r, c, |i, j| {
        p[i][j]
            .terms()
            .find(|(t, _)| *t == m)
            .map_or(0.0, |(_, v)| v)
    })
}

/// Orthonormal basis of the column space spanned by all coefficient matrices of `p`
/// (`transpose`: of the row space).
fn range_basis(p: &PolyMat, transpose: bool) -> Mat<f64> {
    let (r, c) = dims(p);
    let mons = monomials(p);
    let rows = if transpose { c } else { r };
    let width = if transpose { r } else { c };
    let mut stacked = Mat::zeros(rows, width * mons.len());
    for (k, m) in mons.iter().enumerate() {
        let cm = coefficient(p, m);
        for i in 0..rows {
            for j in 0..width {
                stacked[(i, k * width + j)] = if transpose { cm[(j, i)] } else { cm[(i, j)] };
            }
        }
    }
    if stacked.ncols() == 0 || rows == 0 {
        return Mat::zeros(rows, 0);
    }
    let svd = stacked
        .thin_svd()
        .expect("invariant: SVD of a finite matrix converges");
    let s = svd.S().column_vector();
    let top = if s.nrows() > 0 { s[0] } else { 0.0 };
    let rank = (0..s.nrows()).filter(|&i| s[i] > RANK_TOL * top).count();
    svd.U().subcols(0, rank).to_owned()
}

/// `U p` for a constant `U`.
fn left_mul(u: &Mat<f64>, p: &PolyMat) -> PolyMat {
    let (r, c) = dims(p);
    (0..u.nrows())
        .map(|i| {
            (0..c)
                .map(|j| (0..r).fold(Poly::zero(), |acc, k| acc.add(&p[k][j].scale(u[(i, k)]))))
                .collect()
        })
        .collect()
}

/// `p V` for a constant `V`.
fn right_mul(p: &PolyMat, v: &Mat<f64>) -> PolyMat {
    let (r, c) = dims(p);
    (0..r)
        .map(|i| {
            (0..v.ncols())
                .map(|j| (0..c).fold(Poly::zero(), |acc, k| acc.add(&p[i][k].scale(v[(k, j)]))))
                .collect()
        })
        .collect()
}

/// `δ_k I_r` as an LFR.
fn repeated(k: usize, r: usize) -> Lfr {
    Lfr::from_parts(
        vec![k; r],
        Mat::zeros(r, r),
        Mat::identity(r, r),
        Mat::identity(r, r),
        Mat::zeros(r, r),
    )
    .expect("invariant: δI has consistent sizes")
}

fn constant_matrix(p: &PolyMat) -> Option<Mat<f64>> {
    let (r, c) = dims(p);
    let mut m = Mat::zeros(r, c);
    for i in 0..r {
        for j in 0..c {
            m[(i, j)] = p[i][j].as_constant()?;
        }
    }
    Some(m)
}

/// Realises a polynomial matrix as an LFR (see the module documentation).
pub fn realize_poly_matrix(p: &[Vec<Poly>]) -> Lfr {
    let p: PolyMat = p.to_vec();
    if let Some(c) = constant_matrix(&p) {
        return Lfr::constant(c);
    }
    let nvars = p.iter().flatten().map(Poly::nvars).max().unwrap_or(0);
    // Split on the variable whose quotient has the smallest rank.
    let mut best: Option<(usize, bool, Mat<f64>, PolyMat, PolyMat)> = None;
    for k in 0..nvars {
        if p.iter().flatten().all(|e| e.degree_in(k) == 0) {
            continue;
        }
        let (p0, q): (PolyMat, PolyMat) = {
            let split: Vec<Vec<(Poly, Poly)>> = p
                .iter()
                .map(|row| row.iter().map(|e| e.split_var(k)).collect())
                .collect();
            (
                split
                    .iter()
                    .map(|r| r.iter().map(|(a, _)| a.clone()).collect())
                    .collect(),
                split
                    .iter()
                    .map(|r| r.iter().map(|(_, b)| b.clone()).collect())
                    .collect(),
            )
        };
        let u = range_basis(&q, false);
        let v = range_basis(&q, true);
        let (rank, left, basis) = if u.ncols() <= v.ncols() {
            (u.ncols(), true, u)
        } else {
            (v.ncols(), false, v)
        };
        if best.as_ref().is_none_or(|b| rank < b.2.ncols()) {
            best = Some((k, left, basis, p0, q));
        }
    }
    let (k, left, basis, p0, q) = best.expect("invariant: a non-constant matrix has a variable");
    let r = basis.ncols();
    let term = if left {
        // δ_k Q = U (δ_k I) (Uᵀ Q)
        let inner = realize_poly_matrix(&left_mul(&basis.transpose().to_owned(), &q));
        Lfr::constant(basis.clone())
            .mul(&repeated(k, r))
            .and_then(|x| x.mul(&inner))
            .expect("invariant: U (p×r), δI (r×r), UᵀQ (r×m) fit")
    } else {
        // δ_k Q = (Q V) (δ_k I) Vᵀ
        let inner = realize_poly_matrix(&right_mul(&q, &basis));
        inner
            .mul(&repeated(k, r))
            .and_then(|x| x.mul(&Lfr::constant(basis.transpose().to_owned())))
            .expect("invariant: QV (p×r), δI (r×r), Vᵀ (r×m) fit")
    };
    realize_poly_matrix(&p0)
        .add(&term)
        .expect("invariant: equal sizes")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eval(p: &[Vec<Poly>], d: &[f64]) -> Mat<f64> {
        Mat::from_fn(p.len(), p[0].len(), |i, j| p[i][j].eval(d))
    }

    #[test]
    fn product_structure_beats_entrywise() {
        // [[m, m l], [m l, m l²]] = [1; l] m [1, l] needs m once and l twice; additive
        // splitting cannot see the product and finds m twice, l twice — still fewer than
        // the entry-wise Horner realisation (12 occurrences).
        let m = Poly::constant(2.0).add(&Poly::var(0));
        let l = Poly::constant(1.0).add(&Poly::var(1).scale(0.1));
        let ml = m.mul(&l);
        let p = vec![vec![m.clone(), ml.clone()], vec![ml.clone(), ml.mul(&l)]];
        let x = realize_poly_matrix(&p).reduce(1e-12);
        assert_eq!(
            (x.repetitions(0), x.repetitions(1)),
            (2, 2),
            "{:?}",
            x.channels()
        );
        let entrywise: usize = p
            .iter()
            .flatten()
            .map(|e| crate::symbolic::realize_poly(e).channels().len())
            .sum();
        assert_eq!(entrywise, 12);
        for d in [[0.3, -0.9], [-1.0, 1.0], [0.0, 0.0]] {
            let diff = &x.eval(&d).unwrap() - &eval(&p, &d);
            assert!(diff.norm_max() < 1e-12);
        }
    }

    #[test]
    fn affine_matrix_uses_coefficient_ranks() {
        let a = Poly::var(0);
        let b = Poly::var(1);
        let one = Poly::constant(1.0);
        // M0 + δ0 [[1, 2], [2, 4]] + δ1 I
        let p = vec![
            vec![one.add(&a).add(&b), a.scale(2.0)],
            vec![a.scale(2.0), one.scale(3.0).add(&a.scale(4.0)).add(&b)],
        ];
        let x = realize_poly_matrix(&p).reduce(1e-12);
        assert_eq!((x.repetitions(0), x.repetitions(1)), (1, 2));
        let diff = &x.eval(&[0.4, -0.2]).unwrap() - &eval(&p, &[0.4, -0.2]);
        assert!(diff.norm_max() < 1e-13);
    }
}
