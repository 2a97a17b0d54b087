//! The exact structured order reduction of an [`Lfr`]: the n-D Kalman decomposition of
//! D'Andrea & Khatri, with block-diagonal orthogonal bases (one per parameter), that
//! removes the Δ channels unreachable from the inputs or unobservable from the outputs and
//! leaves `X(δ)` unchanged over the whole box.

use faer::{Mat, MatRef};

use super::{Lfr, hstack, max_abs};

/// Below this fraction of `rel_tol` times the largest entry of the (balanced) LFR, a
/// singular value is noise whatever the block.
const NOISE_FLOOR: f64 = 1e-4;

/// Rank decision: a singular value counts when above `rel` times the largest one of the
/// same matrix and above the absolute `floor`.
#[derive(Debug, Clone, Copy)]
struct RankTol {
    rel: f64,
    floor: f64,
}

/// Orthonormal basis (columns) of the column space of `m` (rank decided by `tol`).
fn orth(m: MatRef<'_, f64>, tol: RankTol) -> Mat<f64> {
    if m.nrows() == 0 || m.ncols() == 0 {
        return Mat::zeros(m.nrows(), 0);
    }
    let svd = m
        .thin_svd()
        .expect("invariant: SVD of a finite matrix converges");
    let s = svd.S().column_vector();
    let top = if s.nrows() > 0 { s[0] } else { 0.0 };
    let threshold = (tol.rel * top).max(tol.floor);
    let rank = (0..s.nrows()).filter(|&i| s[i] > threshold).count();
    svd.U().subcols(0, rank).to_owned()
}

impl Lfr {
    /// Exact structured order reduction: removes the Δ channels that are unreachable
    /// from the inputs or unobservable from the outputs (n-D Kalman decomposition with
    /// block-diagonal orthogonal bases). `rel_tol` decides numerical rank relative to the
    /// largest entry of `[A B; C D]` (1e-12 is a good default).
    ///
    /// Reachable subspace: the smallest block-structured `V = ⊕ V_k` (one `V_k` per
    /// parameter) with `P_k range(B) ⊆ V` and `P_k A V ⊆ V` for every block projector
    /// `P_k`. Every term `Δ (AΔ)ʲ B` of the Neumann series lies in `V`, so projecting on an
    /// orthonormal block basis `T` of `V` keeps `X(δ)`: `(TᵀAT, TᵀB, CT, D)`. The dual step
    /// does the same on `(Aᵀ, Cᵀ, Bᵀ)`.
    pub fn reduce(&self, rel_tol: f64) -> Self {
        let g = self.grouped().balanced();
        let scale = max_abs(g.a.as_ref())
            .max(max_abs(g.b.as_ref()))
            .max(max_abs(g.c.as_ref()))
            .max(max_abs(g.d.as_ref()))
            .max(f64::MIN_POSITIVE);
        let tol = RankTol {
            rel: rel_tol,
            floor: NOISE_FLOOR * rel_tol * scale,
        };
        let r = g.project_reachable(tol);
        r.dual().project_reachable(tol).dual()
    }

    /// A diagonal similarity on the Δ channels, by powers of two, that balances the row norms
    /// of `[A B]` against the column norms of `[A; C]` (as LAPACK's `gebal` does for a
    /// matrix). `X(δ)` is unchanged (Δ is diagonal, so it commutes with the scaling); rank
    /// decisions then see every channel at its own scale.
    fn balanced(&self) -> Self {
        let q = self.channels.len();
        let mut out = self.clone();
        for _ in 0..20 {
            let mut changed = false;
            for i in 0..q {
                let row: f64 = (0..q).map(|j| out.a[(i, j)].powi(2)).sum::<f64>()
                    + (0..out.b.ncols())
                        .map(|j| out.b[(i, j)].powi(2))
                        .sum::<f64>();
                let col: f64 = (0..q).map(|j| out.a[(j, i)].powi(2)).sum::<f64>()
                    + (0..out.c.nrows())
                        .map(|j| out.c[(j, i)].powi(2))
                        .sum::<f64>();
                if row == 0.0 || col == 0.0 {
                    continue;
                }
                // t with row/t ≈ col·t, rounded to a power of two.
                let t = 2f64.powi(((row.sqrt() / col.sqrt()).log2() / 2.0).round() as i32);
                if t != 1.0 {
                    changed = true;
                    for j in 0..q {
                        out.a[(i, j)] /= t;
                        out.a[(j, i)] *= t;
                    }
                    for j in 0..out.b.ncols() {
                        out.b[(i, j)] /= t;
                    }
                    for j in 0..out.c.nrows() {
                        out.c[(j, i)] *= t;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        out
    }

    /// `(Aᵀ, Cᵀ, Bᵀ, Dᵀ)`: the LFR of `X(δ)ᵀ` (Δ is diagonal, so push-through applies).
    fn dual(&self) -> Self {
        Self {
            channels: self.channels.clone(),
            a: self.a.transpose().to_owned(),
            b: self.c.transpose().to_owned(),
            c: self.b.transpose().to_owned(),
            d: self.d.transpose().to_owned(),
        }
    }

    /// Projects a grouped LFR on its reachable block-structured subspace.
    fn project_reachable(&self, tol: RankTol) -> Self {
        let q = self.channels.len();
        if q == 0 {
            return self.clone();
        }
        // Contiguous block ranges of equal parameters.
        let mut blocks: Vec<(usize, usize, usize)> = Vec::new(); // (param, start, len)
        for (i, &k) in self.channels.iter().enumerate() {
            match blocks.last_mut() {
                Some((kk, _, len)) if *kk == k => *len += 1,
                _ => blocks.push((k, i, 1)),
            }
        }
        let rows = |m: MatRef<'_, f64>, start: usize, len: usize| m.subrows(start, len).to_owned();
        // A block whose reachable subspace is all of it keeps the identity basis rather
        // than an orthonormal one: the same span, and no rounding in a block that does not
        // shrink (a double integrator's exact zeros stay exact, so its poles stay at s = 0
        // rather than moving by √ε).
        let basis = |m: MatRef<'_, f64>, l: usize| {
            let v = orth(m, tol);
            if v.ncols() == l {
                Mat::identity(l, l)
            } else {
                v
            }
        };
        // Initial bases: P_k range(B).
        let mut bases: Vec<Mat<f64>> = blocks
            .iter()
            .map(|&(_, s, l)| basis(rows(self.b.as_ref(), s, l).as_ref(), l))
            .collect();
        loop {
            let t = assemble_block_basis(&blocks, &bases, q);
            let at = &self.a * &t;
            let mut grew = false;
            let next: Vec<Mat<f64>> = blocks
                .iter()
                .zip(&bases)
                .map(|(&(_, s, l), old)| {
                    let cand = hstack(
                        rows(self.b.as_ref(), s, l).as_ref(),
                        rows(at.as_ref(), s, l).as_ref(),
                    );
                    let new = basis(cand.as_ref(), l);
                    if new.ncols() > old.ncols() {
                        grew = true;
                    }
                    new
                })
                .collect();
            bases = next;
            if !grew {
                break;
            }
        }
        let t = assemble_block_basis(&blocks, &bases, q);
        let channels = blocks
            .iter()
            .zip(&bases)
            .flat_map(|(&(k, _, _), v)| std::iter::repeat_n(k, v.ncols()))
            .collect();
        let tt = t.transpose();
        Self {
            channels,
            a: tt * &self.a * &t,
            b: tt * &self.b,
            c: &self.c * &t,
            d: self.d.clone(),
        }
    }
}

/// The `q × r` block-diagonal basis matrix from per-block bases.
fn assemble_block_basis(
    blocks: &[(usize, usize, usize)],
    bases: &[Mat<f64>],
    q: usize,
) -> Mat<f64> {
    let r: usize = bases.iter().map(Mat::ncols).sum();
    let mut t = Mat::zeros(q, r);
    let mut col = 0;
    for (&(_, start, len), v) in blocks.iter().zip(bases) {
        for j in 0..v.ncols() {
            for i in 0..len {
                t[(start + i, col + j)] = v[(i, j)];
            }
        }
        col += v.ncols();
    }
    t
}
