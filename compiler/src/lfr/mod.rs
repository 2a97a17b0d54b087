//! Linear fractional representations (LFRs) of matrix-valued rational functions of the
//! normalised uncertain parameters, their arithmetic, and their structured order reduction.
//!
//! An [`Lfr`] stands for the `p × m` matrix function
//!
//! ```text
//! X(δ) = D + C Δ (I − A Δ)⁻¹ B,      Δ = diag(δ_{k₁}, δ_{k₂}, …, δ_{k_q})
//! ```
//!
//! where channel `i` of the `q × q` uncertainty carries parameter `kᵢ` ([`Lfr::channels`]).
//! This is the upper LFT `F_u([A B; C D], Δ)` with the Δ channels first (Zhou, Doyle &
//! Glover's convention). Parameters are normalised: `δ_k ∈ [−1, 1]`, `δ = 0` the nominal.
//!
//! Arithmetic (sum, product, inverse, concatenation) is exact and adds the Δ channels of
//! the operands; [`Lfr::reduce`] then removes the channels that do not contribute
//! (the n-D Kalman decomposition of D'Andrea & Khatri, done with orthogonal bases block by
//! block), which is exact too: the function `X(δ)` is unchanged over the whole box, only
//! the number of repetitions of each `δ_k` falls. [`Lfr::affine`] realises an affine
//! matrix function `M₀ + Σ δ_k M_k` with `rank M_k` repetitions of `δ_k` (the SVD form of
//! Morton's factorisation), which is the least any LFR of it can have.

use faer::{Mat, MatRef};
use thiserror::Error;

mod reduce;

/// Why an LFR operation could not be carried out.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LfrError {
    /// Operand sizes do not fit.
    #[error("LFR size mismatch in {op}: {left} and {right}")]
    Size {
        op: &'static str,
        left: String,
        right: String,
    },
    /// The inverse of a function whose nominal value (δ = 0) is singular: the inverse has
    /// no LFR around the nominal point.
    #[error("cannot invert: the nominal value (δ = 0) is singular (rcond {rcond:e})")]
    SingularNominal { rcond: f64 },
    /// `I − A Δ` is singular at the point asked for: the LFR is ill posed there.
    #[error("LFR is ill posed at this parameter point (I − AΔ singular)")]
    IllPosed,
    /// A parameter index beyond the values supplied.
    #[error("parameter index {index} but only {given} values given")]
    MissingParameter { index: usize, given: usize },
}

/// A linear fractional representation `X(δ) = D + C Δ (I − A Δ)⁻¹ B` (see the module
/// documentation). Invariant: `A` is `q × q`, `B` is `q × m`, `C` is `p × q`, `D` is `p × m`,
/// `channels.len() == q`.
#[derive(Debug, Clone, PartialEq)]
pub struct Lfr {
    channels: Vec<usize>,
    a: Mat<f64>,
    b: Mat<f64>,
    c: Mat<f64>,
    d: Mat<f64>,
}

fn size(m: MatRef<'_, f64>) -> String {
    format!("{} × {}", m.nrows(), m.ncols())
}

fn block_diag(x: MatRef<'_, f64>, y: MatRef<'_, f64>) -> Mat<f64> {
    let (r1, c1) = (x.nrows(), x.ncols());
    Mat::from_fn(r1 + y.nrows(), c1 + y.ncols(), |i, j| {
        if i < r1 && j < c1 {
            x[(i, j)]
        } else if i >= r1 && j >= c1 {
            y[(i - r1, j - c1)]
        } else {
            0.0
        }
    })
}

fn vstack(x: MatRef<'_, f64>, y: MatRef<'_, f64>) -> Mat<f64> {
    debug_assert_eq!(x.ncols(), y.ncols(), "vstack: equal column counts");
    let r1 = x.nrows();
    Mat::from_fn(r1 + y.nrows(), x.ncols(), |i, j| {
        if i < r1 { x[(i, j)] } else { y[(i - r1, j)] }
    })
}

fn hstack(x: MatRef<'_, f64>, y: MatRef<'_, f64>) -> Mat<f64> {
    debug_assert_eq!(x.nrows(), y.nrows(), "hstack: equal row counts");
    let c1 = x.ncols();
    Mat::from_fn(x.nrows(), c1 + y.ncols(), |i, j| {
        if j < c1 { x[(i, j)] } else { y[(i, j - c1)] }
    })
}

fn max_abs(m: MatRef<'_, f64>) -> f64 {
    let mut s = 0.0f64;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            s = s.max(m[(i, j)].abs());
        }
    }
    s
}

impl Lfr {
    /// A constant matrix (no uncertainty).
    pub fn constant(d: Mat<f64>) -> Self {
        let (p, m) = (d.nrows(), d.ncols());
        Self {
            channels: Vec::new(),
            a: Mat::zeros(0, 0),
            b: Mat::zeros(0, m),
            c: Mat::zeros(p, 0),
            d,
        }
    }

    /// The scalar constant `value` (a 1 × 1 LFR).
    pub fn scalar(value: f64) -> Self {
        Self::constant(Mat::from_fn(1, 1, |_, _| value))
    }

    /// The scalar `δ_k` itself (one channel).
    pub fn parameter(k: usize) -> Self {
        let one = || Mat::from_fn(1, 1, |_, _| 1.0);
        Self {
            channels: vec![k],
            a: Mat::zeros(1, 1),
            b: one(),
            c: one(),
            d: Mat::zeros(1, 1),
        }
    }

    /// Builds an LFR from its matrices. Fails when the sizes do not fit.
    pub fn from_parts(
        channels: Vec<usize>,
        a: Mat<f64>,
        b: Mat<f64>,
        c: Mat<f64>,
        d: Mat<f64>,
    ) -> Result<Self, LfrError> {
        let q = channels.len();
        let ok = a.nrows() == q
            && a.ncols() == q
            && b.nrows() == q
            && c.ncols() == q
            && c.nrows() == d.nrows()
            && b.ncols() == d.ncols();
        if !ok {
            return Err(LfrError::Size {
                op: "from_parts",
                left: format!("q = {q}, A {}, B {}", size(a.as_ref()), size(b.as_ref())),
                right: format!("C {}, D {}", size(c.as_ref()), size(d.as_ref())),
            });
        }
        Ok(Self {
            channels,
            a,
            b,
            c,
            d,
        })
    }

    /// The affine function `M₀ + Σ δ_k M_k`, with `rank(M_k)` repetitions of `δ_k`: each
    /// `M_k = U_k Σ_k V_kᵀ` is split as `(U_k Σ_k^{1/2}) δ_k I (Σ_k^{1/2} V_kᵀ)`. Singular
    /// values below `rel_tol · max|M_k|` are dropped as rank.
    pub fn affine(
        m0: Mat<f64>,
        terms: &[(usize, Mat<f64>)],
        rel_tol: f64,
    ) -> Result<Self, LfrError> {
        let (p, m) = (m0.nrows(), m0.ncols());
        let mut out = Self::constant(m0);
        for (k, mk) in terms {
            if mk.nrows() != p || mk.ncols() != m {
                return Err(LfrError::Size {
                    op: "affine",
                    left: size(out.d.as_ref()),
                    right: size(mk.as_ref()),
                });
            }
            let scale = max_abs(mk.as_ref());
            if scale == 0.0 {
                continue;
            }
            let svd = mk
                .thin_svd()
                .expect("invariant: SVD of a finite matrix converges");
            let s = svd.S().column_vector();
            let r = (0..s.nrows()).filter(|&i| s[i] > rel_tol * scale).count();
            let u = Mat::from_fn(p, r, |i, j| svd.U()[(i, j)] * s[j].sqrt());
            let v = Mat::from_fn(r, m, |i, j| svd.V()[(j, i)] * s[i].sqrt());
            let term = Self {
                channels: vec![*k; r],
                a: Mat::zeros(r, r),
                b: v,
                c: u,
                d: Mat::zeros(p, m),
            };
            out = out.add(&term)?;
        }
        Ok(out)
    }

    /// Number of rows `p` of `X(δ)`.
    pub fn nrows(&self) -> usize {
        self.d.nrows()
    }
    /// Number of columns `m` of `X(δ)`.
    pub fn ncols(&self) -> usize {
        self.d.ncols()
    }
    /// Parameter index of each Δ channel (length `q`).
    pub fn channels(&self) -> &[usize] {
        &self.channels
    }
    /// The nominal value `X(0) = D`.
    pub fn nominal(&self) -> MatRef<'_, f64> {
        self.d.as_ref()
    }
    /// The four matrices `(A, B, C, D)`.
    pub fn matrices(
        &self,
    ) -> (
        MatRef<'_, f64>,
        MatRef<'_, f64>,
        MatRef<'_, f64>,
        MatRef<'_, f64>,
    ) {
        (
            self.a.as_ref(),
            self.b.as_ref(),
            self.c.as_ref(),
            self.d.as_ref(),
        )
    }

    /// How many Δ channels carry parameter `k`.
    pub fn repetitions(&self, k: usize) -> usize {
        self.channels.iter().filter(|&&c| c == k).count()
    }

    /// `X + Y`.
    pub fn add(&self, other: &Self) -> Result<Self, LfrError> {
        if self.nrows() != other.nrows() || self.ncols() != other.ncols() {
            return Err(LfrError::Size {
                op: "add",
                left: size(self.d.as_ref()),
                right: size(other.d.as_ref()),
            });
        }
        Ok(Self {
            channels: [self.channels.as_slice(), other.channels.as_slice()].concat(),
            a: block_diag(self.a.as_ref(), other.a.as_ref()),
            b: vstack(self.b.as_ref(), other.b.as_ref()),
            c: hstack(self.c.as_ref(), other.c.as_ref()),
            d: &self.d + &other.d,
        })
    }

    /// `X − Y`.
    pub fn sub(&self, other: &Self) -> Result<Self, LfrError> {
        self.add(&other.scale(-1.0))
    }

    /// `α X`.
    pub fn scale(&self, alpha: f64) -> Self {
        Self {
            channels: self.channels.clone(),
            a: self.a.clone(),
            b: self.b.clone(),
            c: &self.c * faer::Scale(alpha),
            d: &self.d * faer::Scale(alpha),
        }
    }

    /// The matrix product `X Y` (the series connection: `Y` first, then `X`).
    pub fn mul(&self, other: &Self) -> Result<Self, LfrError> {
        if self.ncols() != other.nrows() {
            return Err(LfrError::Size {
                op: "mul",
                left: size(self.d.as_ref()),
                right: size(other.d.as_ref()),
            });
        }
        let (q1, q2) = (self.channels.len(), other.channels.len());
        let b1c2 = &self.b * &other.c;
        let a = Mat::from_fn(q1 + q2, q1 + q2, |i, j| match (i < q1, j < q1) {
            (true, true) => self.a[(i, j)],
            (true, false) => b1c2[(i, j - q1)],
            (false, true) => 0.0,
            (false, false) => other.a[(i - q1, j - q1)],
        });
        let b = vstack((&self.b * &other.d).as_ref(), other.b.as_ref());
        let c = hstack(self.c.as_ref(), (&self.d * &other.c).as_ref());
        Ok(Self {
            channels: [self.channels.as_slice(), other.channels.as_slice()].concat(),
            a,
            b,
            c,
            d: &self.d * &other.d,
        })
    }

    /// `X⁻¹` for a square `X` whose nominal value `D` is invertible:
    /// `A' = A − B D⁻¹ C`, `B' = B D⁻¹`, `C' = −D⁻¹ C`, `D' = D⁻¹`.
    pub fn inverse(&self) -> Result<Self, LfrError> {
        if self.nrows() != self.ncols() {
            return Err(LfrError::Size {
                op: "inverse",
                left: size(self.d.as_ref()),
                right: "a square matrix".into(),
            });
        }
        let dinv = checked_inverse(self.d.as_ref())
            .map_err(|rcond| LfrError::SingularNominal { rcond })?;
        let b_dinv = &self.b * &dinv;
        Ok(Self {
            channels: self.channels.clone(),
            a: &self.a - &b_dinv * &self.c,
            b: b_dinv,
            c: -(&dinv * &self.c),
            d: dinv,
        })
    }

    /// Closes the last `p` inputs of a `p × (m + p)` LFR on its outputs: the `p × m` LFR of
    /// `y = X_u u + X_y y`, i.e. `(I − X_y)⁻¹ X_u`, with the same channels. With
    /// `E = (I − D_y)⁻¹`: `A' = A + B_y E C`, `B' = B_u + B_y E D_u`, `C' = E C`,
    /// `D' = E D_u`. Fails when `I − D_y` is singular (the loop is ill posed at δ = 0).
    pub fn feedback(&self) -> Result<Self, LfrError> {
        let p = self.nrows();
        if self.ncols() < p {
            return Err(LfrError::Size {
                op: "feedback",
                left: size(self.d.as_ref()),
                right: format!("at least {p} columns"),
            });
        }
        let m = self.ncols() - p;
        let i_dy = Mat::from_fn(p, p, |i, j| f64::from(i == j) - self.d[(i, m + j)]);
        let e =
            checked_inverse(i_dy.as_ref()).map_err(|rcond| LfrError::SingularNominal { rcond })?;
        let b_u = self.b.subcols(0, m).to_owned();
        let b_y = self.b.subcols(m, p).to_owned();
        let d_u = self.d.subcols(0, m).to_owned();
        let ec = &e * &self.c;
        let ed = &e * &d_u;
        Ok(Self {
            channels: self.channels.clone(),
            a: &self.a + &b_y * &ec,
            b: &b_u + &b_y * &ed,
            c: ec,
            d: ed,
        })
    }

    /// The LFR in centred variables `u_k` turned into one in `δ_k`, for
    /// `u_k = (c_k + δ_k)/(1 + c_k δ_k)` (`coefficients`: the pairs `(k, c_k)`, `|c_k| < 1`;
    /// the other parameters unchanged), the map of an off-centre parameter's δ to its
    /// centred coordinate ([`crate::symbolic::Rational::in_centred_variables`]). Exact, and
    /// every channel is kept. Writing `Δ_u = D₀ + S W` with `D₀ = diag(c)`, `S = diag(1 − c²)`
    /// and `W = Δ (I + diag(c) Δ)⁻¹` (1 and 0 on the other channels), `D₀` is closed into
    /// the LFR (`Q = (I − A D₀)⁻¹`: `A ← Q A`, `B ← Q B`, `C ← C (I + D₀ Q A)`,
    /// `D ← D + C D₀ Q B`), `S` scales the rows of `A` and `B`, and
    /// `W (I − A W)⁻¹ = Δ (I − (A − diag(c)) Δ)⁻¹` leaves `A − diag(c)`.
    /// Fails when `I − A D₀` is singular: the LFR is ill posed at the nominal point.
    pub fn with_bilinear_channels(&self, coefficients: &[(usize, f64)]) -> Result<Self, LfrError> {
        let q = self.channels.len();
        let coef: Vec<f64> = self
            .channels
            .iter()
            .map(|k| {
                coefficients
                    .iter()
                    .find(|(j, _)| j == k)
                    .map_or(0.0, |(_, c)| *c)
            })
            .collect();
        let d0 = Mat::from_fn(q, q, |i, j| if i == j { coef[i] } else { 0.0 });
        let i_ad0 = Mat::<f64>::identity(q, q) - &self.a * &d0;
        let qm = checked_inverse(i_ad0.as_ref()).map_err(|_| LfrError::IllPosed)?;
        let qa = &qm * &self.a;
        let qb = &qm * &self.b;
        let c = &self.c * (Mat::<f64>::identity(q, q) + &d0 * &qa);
        let d = &self.d + &self.c * &d0 * &qb;
        let mut a = Mat::from_fn(q, q, |i, j| (1.0 - coef[i] * coef[i]) * qa[(i, j)]);
        let b = Mat::from_fn(q, qb.ncols(), |i, j| (1.0 - coef[i] * coef[i]) * qb[(i, j)]);
        for (i, ci) in coef.iter().enumerate() {
            a[(i, i)] -= ci;
        }
        Ok(Self {
            channels: self.channels.clone(),
            a,
            b,
            c,
            d,
        })
    }

    /// `[X Y]` (same number of rows).
    pub fn hcat(&self, other: &Self) -> Result<Self, LfrError> {
        if self.nrows() != other.nrows() {
            return Err(LfrError::Size {
                op: "hcat",
                left: size(self.d.as_ref()),
                right: size(other.d.as_ref()),
            });
        }
        Ok(Self {
            channels: [self.channels.as_slice(), other.channels.as_slice()].concat(),
            a: block_diag(self.a.as_ref(), other.a.as_ref()),
            b: block_diag(self.b.as_ref(), other.b.as_ref()),
            c: hstack(self.c.as_ref(), other.c.as_ref()),
            d: hstack(self.d.as_ref(), other.d.as_ref()),
        })
    }

    /// `[X; Y]` (same number of columns).
    pub fn vcat(&self, other: &Self) -> Result<Self, LfrError> {
        if self.ncols() != other.ncols() {
            return Err(LfrError::Size {
                op: "vcat",
                left: size(self.d.as_ref()),
                right: size(other.d.as_ref()),
            });
        }
        Ok(Self {
            channels: [self.channels.as_slice(), other.channels.as_slice()].concat(),
            a: block_diag(self.a.as_ref(), other.a.as_ref()),
            b: vstack(self.b.as_ref(), other.b.as_ref()),
            c: block_diag(self.c.as_ref(), other.c.as_ref()),
            d: vstack(self.d.as_ref(), other.d.as_ref()),
        })
    }

    /// `diag(X, Y)`.
    pub fn block_diag(&self, other: &Self) -> Self {
        Self {
            channels: [self.channels.as_slice(), other.channels.as_slice()].concat(),
            a: block_diag(self.a.as_ref(), other.a.as_ref()),
            b: block_diag(self.b.as_ref(), other.b.as_ref()),
            c: block_diag(self.c.as_ref(), other.c.as_ref()),
            d: block_diag(self.d.as_ref(), other.d.as_ref()),
        }
    }

    /// `X(δ)` at a parameter point (`delta[k]` is `δ_k`).
    pub fn eval(&self, delta: &[f64]) -> Result<Mat<f64>, LfrError> {
        use faer::linalg::solvers::Solve;
        let q = self.channels.len();
        if let Some(&k) = self.channels.iter().find(|&&k| k >= delta.len()) {
            return Err(LfrError::MissingParameter {
                index: k,
                given: delta.len(),
            });
        }
        if q == 0 {
            return Ok(self.d.clone());
        }
        let dl = |i: usize| delta[self.channels[i]];
        // (I − A Δ) x = B  ⇒  X = D + C Δ x.
        let m = Mat::from_fn(q, q, |i, j| {
            f64::from(u8::from(i == j)) - self.a[(i, j)] * dl(j)
        });
        if reciprocal_condition(m.as_ref()) <= 1e-14 {
            return Err(LfrError::IllPosed);
        }
        let x = m.partial_piv_lu().solve(&self.b);
        let dx = Mat::from_fn(q, self.ncols(), |i, j| dl(i) * x[(i, j)]);
        Ok(&self.d + &self.c * &dx)
    }

    /// Reorders the channels so that equal parameters are contiguous, in increasing
    /// parameter order (a similarity by a permutation; `X(δ)` unchanged).
    pub fn grouped(&self) -> Self {
        let mut order: Vec<usize> = (0..self.channels.len()).collect();
        order.sort_by_key(|&i| self.channels[i]);
        let q = order.len();
        Self {
            channels: order.iter().map(|&i| self.channels[i]).collect(),
            a: Mat::from_fn(q, q, |i, j| self.a[(order[i], order[j])]),
            b: Mat::from_fn(q, self.ncols(), |i, j| self.b[(order[i], j)]),
            c: Mat::from_fn(self.nrows(), q, |i, j| self.c[(i, order[j])]),
            d: self.d.clone(),
        }
    }
}

/// The inverse of a square `m` whose reciprocal condition number is above 1e-13 (the empty
/// matrix for an empty one), or that reciprocal condition number.
pub(crate) fn checked_inverse(m: MatRef<'_, f64>) -> Result<Mat<f64>, f64> {
    use faer::linalg::solvers::DenseSolveCore;
    let rcond = reciprocal_condition(m);
    if rcond <= 1e-13 {
        return Err(rcond);
    }
    Ok(if m.nrows() == 0 {
        Mat::zeros(0, 0)
    } else {
        m.partial_piv_lu().inverse()
    })
}

/// Reciprocal 2-norm condition number `σ_min / σ_max` (1 for an empty matrix, 0 for a
/// zero matrix).
pub(crate) fn reciprocal_condition(m: MatRef<'_, f64>) -> f64 {
    if m.nrows() == 0 {
        return 1.0;
    }
    match m.singular_values() {
        Ok(s) => {
            let (hi, lo) = (s[0], s[s.len() - 1]);
            if hi > 0.0 { lo / hi } else { 0.0 }
        }
        Err(_) => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(v: f64) -> Lfr {
        Lfr::scalar(v)
    }
    fn p(k: usize) -> Lfr {
        Lfr::parameter(k)
    }
    fn at(x: &Lfr, d: &[f64]) -> f64 {
        x.eval(d).unwrap()[(0, 0)]
    }

    #[test]
    fn bilinear_channels_map_the_centred_variable() {
        // X(u, δ₁) = (2 + u)(1 − 3 u δ₁) with u = (c + δ₀)/(1 + c δ₀).
        let u = p(0);
        let x = s(2.0)
            .add(&u)
            .unwrap()
            .mul(&s(1.0).sub(&u.mul(&p(1)).unwrap().scale(3.0)).unwrap())
            .unwrap();
        let c = -0.4;
        let y = x.with_bilinear_channels(&[(0, c)]).unwrap();
        assert_eq!(y.channels().len(), x.channels().len());
        for d in [[-1.0, 1.0], [0.0, 0.0], [0.3, -0.6], [1.0, -1.0]] {
            let uv = (c + d[0]) / (1.0 + c * d[0]);
            let want = (2.0 + uv) * (1.0 - 3.0 * uv * d[1]);
            assert!((at(&y, &d) - want).abs() < 1e-13, "{d:?}");
        }
    }

    /// `1/(s² (s² + 2))` in `p = 1/s`, in observer form (four channels of p, `A` the
    /// companion matrix with `−2` below the diagonal): nothing to remove, so `reduce` keeps
    /// its exact zeros (up to an exact power-of-two scaling). An orthonormal basis of the whole block would round the
    /// exact zeros of the double integrator, and move its poles at s = 0 by √ε.
    #[test]
    fn reduce_keeps_a_block_that_does_not_shrink_exact() {
        let x = Lfr {
            channels: vec![0; 4],
            a: Mat::from_fn(4, 4, |i, j| match (i, j) {
                (1, 0) => -2.0,
                _ if j == i + 1 => 1.0,
                _ => 0.0,
            }),
            b: Mat::from_fn(4, 1, |i, _| f64::from(i == 3)),
            c: Mat::from_fn(1, 4, |_, j| f64::from(j == 0)),
            d: Mat::zeros(1, 1),
        };
        let r = x.reduce(1e-12);
        assert_eq!(r.channels(), x.channels());
        // The power-of-two balancing may rescale entries, exactly; no zero may fill in.
        let zeros = |m: &Mat<f64>| -> Vec<bool> {
            (0..m.nrows())
                .flat_map(|i| (0..m.ncols()).map(move |j| (i, j)))
                .map(|(i, j)| m[(i, j)] == 0.0)
                .collect()
        };
        for (got, want) in [(&r.a, &x.a), (&r.b, &x.b), (&r.c, &x.c)] {
            assert_eq!(zeros(got), zeros(want), "{got:?}");
        }
        for pv in [0.5_f64, -3.0, 1e3] {
            let want = pv.powi(4) / (1.0 + 2.0 * pv * pv);
            assert!((at(&r, &[pv]) - want).abs() <= 1e-13 * want.abs(), "{pv}");
        }
    }

    #[test]
    fn rational_scalar_function_is_exact() {
        // X = (1 + 2δ₀)(3 − δ₁) / (1 + 0.5 δ₀ δ₁)
        let num = s(1.0)
            .add(&p(0).scale(2.0))
            .unwrap()
            .mul(&s(3.0).sub(&p(1)).unwrap())
            .unwrap();
        let den = s(1.0).add(&p(0).mul(&p(1)).unwrap().scale(0.5)).unwrap();
        let x = num.mul(&den.inverse().unwrap()).unwrap();
        for &(d0, d1) in &[(0.0, 0.0), (1.0, -1.0), (-0.7, 0.3), (0.99, 0.99)] {
            let expect = (1.0 + 2.0 * d0) * (3.0 - d1) / (1.0 + 0.5 * d0 * d1);
            assert!((at(&x, &[d0, d1]) - expect).abs() < 1e-13 * expect.abs().max(1.0));
            let r = x.reduce(1e-12);
            assert!((at(&r, &[d0, d1]) - expect).abs() < 1e-12 * expect.abs().max(1.0));
        }
    }

    #[test]
    fn reduction_merges_redundant_occurrences() {
        // δ₀ + δ₀ + 3 δ₀ has one occurrence after reduction; δ₀² has two.
        let x = p(0).add(&p(0)).unwrap().add(&p(0).scale(3.0)).unwrap();
        assert_eq!(x.repetitions(0), 3);
        let r = x.reduce(1e-12);
        assert_eq!(r.repetitions(0), 1);
        assert!((at(&r, &[0.4]) - 2.0).abs() < 1e-14);
        let sq = p(0)
            .mul(&p(0))
            .unwrap()
            .add(&p(0).mul(&p(0)).unwrap())
            .unwrap();
        let r = sq.reduce(1e-12);
        assert_eq!(r.repetitions(0), 2);
        assert!((at(&r, &[0.5]) - 0.5).abs() < 1e-14);
    }

    #[test]
    fn affine_uses_rank_repetitions() {
        // M0 + δ₀ (u vᵀ) + δ₁ M₁ with rank(M₁) = 2.
        let m0 = Mat::from_fn(3, 3, |i, j| (i + 2 * j) as f64);
        let m_a = Mat::from_fn(3, 3, |i, j| (i as f64 + 1.0) * (j as f64 - 1.0));
        let m_b = Mat::from_fn(
            3,
            3,
            |i, j| if i == j && i < 2 { 1.0 + i as f64 } else { 0.0 },
        );
        let x = Lfr::affine(m0.clone(), &[(0, m_a.clone()), (1, m_b.clone())], 1e-12).unwrap();
        assert_eq!((x.repetitions(0), x.repetitions(1)), (1, 2));
        let d = [0.3, -0.8];
        let got = x.eval(&d).unwrap();
        let expect = &m0 + &m_a * faer::Scale(d[0]) + &m_b * faer::Scale(d[1]);
        assert!(max_abs((&got - &expect).as_ref()) < 1e-13);
    }

    #[test]
    fn inverse_of_singular_nominal_is_an_error() {
        assert!(matches!(
            p(0).inverse(),
            Err(LfrError::SingularNominal { .. })
        ));
    }

    #[test]
    fn ill_posed_point_is_an_error() {
        // 1 / (1 − δ) at δ = 1.
        let x = s(1.0).sub(&p(0)).unwrap().inverse().unwrap();
        assert!((at(&x, &[0.5]) - 2.0).abs() < 1e-14);
        assert_eq!(x.eval(&[1.0]), Err(LfrError::IllPosed));
    }

    #[test]
    fn matrix_function_reduction_keeps_values() {
        // [[m g l, m l], [m, 1 / m]] with m = 2 + δ₀, l = 1 + 0.1 δ₁: built naively then reduced.
        let m = s(2.0).add(&p(0)).unwrap();
        let l = s(1.0).add(&p(1).scale(0.1)).unwrap();
        let g = 9.81;
        let ml = m.mul(&l).unwrap();
        let row1 = ml.scale(g).hcat(&ml).unwrap();
        let row2 = m.hcat(&m.inverse().unwrap()).unwrap();
        let x = row1.vcat(&row2).unwrap();
        let r = x.reduce(1e-12);
        assert!(
            r.channels().len() < x.channels().len(),
            "{} vs {}",
            r.channels().len(),
            x.channels().len()
        );
        for d in [[0.0, 0.0], [1.0, 1.0], [-1.0, 0.5], [0.3, -1.0]] {
            let (mm, ll) = (2.0 + d[0], 1.0 + 0.1 * d[1]);
            let expect = [[mm * g * ll, mm * ll], [mm, 1.0 / mm]];
            let got = r.eval(&d).unwrap();
            for i in 0..2 {
                for j in 0..2 {
                    assert!(
                        (got[(i, j)] - expect[i][j]).abs() < 1e-12 * expect[i][j].abs().max(1.0)
                    );
                }
            }
        }
    }
}
