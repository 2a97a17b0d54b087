//! Equilibration of a state-space system by a diagonal state similarity with powers of 2.
//!
//! This module owns [`equilibrate`] and [`balancing_scale`]: in the manner of SLICOT
//! TB01ID, the system matrix `S = [[A, B], [C, 0]]` is balanced by a diagonal similarity
//! on the states only, `x = T x̃` with `T = diag(t)` and every `tᵢ` a power of 2, so that
//! for each state the 1-norm of its column of `[A; C]` and the 1-norm of its row of
//! `[A, B]` (diagonal entry of `A` excluded) are close. The scaled system is
//! `(T⁻¹ A T, T⁻¹ B, C T, D)`: it has the same transfer function and, because the factors
//! are powers of 2, the scaling itself introduces no rounding error.

use faer::{Mat, MatRef};

use crate::{LtiError, StateSpace};

/// An equilibrated system and the state scaling that produced it.
#[derive(Debug, Clone, PartialEq)]
pub struct Equilibration {
    /// `(T⁻¹ A T, T⁻¹ B, C T, D)`, with the names of the original system.
    pub system: StateSpace,
    /// The diagonal of `T` (powers of 2): original state `xᵢ = scale[i] · x̃ᵢ`.
    pub scale: Vec<f64>,
}

/// Sweeps at most this many times over the states.
const MAX_SWEEPS: usize = 100;

/// The TB01ID-style balancing vector `t` (powers of 2) for `(A, B, C)`.
///
/// Fails with [`LtiError::DimensionMismatch`] unless `A` is `n × n`, `B` has `n` rows and
/// `C` has `n` columns.
pub fn balancing_scale(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
) -> Result<Vec<f64>, LtiError> {
    let n = a.nrows();
    if a.ncols() != n || b.nrows() != n || c.ncols() != n {
        return Err(LtiError::DimensionMismatch {
            context: "balancing_scale".into(),
            expected: format!("A {n} × {n}, B with {n} rows, C with {n} columns"),
            found: format!(
                "A {} × {}, B with {} rows, C with {} columns",
                a.nrows(),
                a.ncols(),
                b.nrows(),
                c.ncols()
            ),
        });
    }
    let mut t = vec![1.0_f64; n];
    // 1/t (exact: powers of 2).
    let mut r = vec![1.0_f64; n];
    // |A| with a zero diagonal, column by column (`abs_cols[i n..]` is column i) and row by
    // row (`abs_rows[i n..]` is row i), so that both sums below run over contiguous memory;
    // the scaled sums are then `col_i = t_i (Σ_j |a_ji| / t_j + Σ_k |c_ki|)` and
    // `row_i = (Σ_j |a_ij| t_j + Σ_k |b_ik|) / t_i`.
    let mut abs_cols = vec![0.0_f64; n * n];
    let mut abs_rows = vec![0.0_f64; n * n];
    for j in 0..n {
        for i in 0..n {
            if i != j {
                let v = a[(i, j)].abs();
                abs_cols[j * n + i] = v;
                abs_rows[i * n + j] = v;
            }
        }
    }
    let c_sums: Vec<f64> = (0..n)
        .map(|i| (0..c.nrows()).map(|k| c[(k, i)].abs()).sum())
        .collect();
    let b_sums: Vec<f64> = (0..n)
        .map(|i| (0..b.ncols()).map(|k| b[(i, k)].abs()).sum())
        .collect();
    for _ in 0..MAX_SWEEPS {
        let mut changed = false;
        for i in 0..n {
            let col = t[i] * (weighted_sum(&abs_cols[i * n..(i + 1) * n], &r) + c_sums[i]);
            let row = r[i] * (weighted_sum(&abs_rows[i * n..(i + 1) * n], &t) + b_sums[i]);
            if col == 0.0 || row == 0.0 || !col.is_finite() || !row.is_finite() {
                continue;
            }
            // Scaling state i by f multiplies its column norm by f and divides its row
            // norm by f: choose f = 2^k with f² ≈ row / col.
            let k = (0.5 * (row / col).log2()).round();
            if k == 0.0 {
                continue;
            }
            let f = 2.0_f64.powi(k as i32);
            if col * f + row / f < 0.95 * (col + row) {
                t[i] *= f;
                r[i] = 1.0 / t[i];
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    Ok(t)
}

/// `Σ_j x_j w_j` with four running sums (vectorisable).
fn weighted_sum(x: &[f64], w: &[f64]) -> f64 {
    let mut acc = [0.0_f64; 4];
    let (xc, wc) = (x.chunks_exact(4), w.chunks_exact(4));
    let (xr, wr) = (xc.remainder(), wc.remainder());
    for (xs, ws) in xc.zip(wc) {
        for k in 0..4 {
            acc[k] += xs[k] * ws[k];
        }
    }
    let tail: f64 = xr.iter().zip(wr).map(|(a, b)| a * b).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Equilibrates `sys` (TB01ID-style, powers of 2): see the module documentation.
pub fn equilibrate(sys: &StateSpace) -> Result<Equilibration, LtiError> {
    let t = balancing_scale(sys.a(), sys.b(), sys.c())?;
    let (a, b, c) = (sys.a(), sys.b(), sys.c());
    let n = sys.nstates();
    let at = Mat::<f64>::from_fn(n, n, |i, j| a[(i, j)] * t[j] / t[i]);
    let bt = Mat::<f64>::from_fn(n, sys.ninputs(), |i, j| b[(i, j)] / t[i]);
    let ct = Mat::<f64>::from_fn(sys.noutputs(), n, |i, j| c[(i, j)] * t[j]);
    let system = StateSpace::new(at, bt, ct, sys.d().to_owned())?
        .with_inputs(sys.inputs().iter().cloned())?
        .with_outputs(sys.outputs().iter().cloned())?
        .with_states(sys.states().iter().cloned())?;
    Ok(Equilibration { system, scale: t })
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::c64;

    #[test]
    fn badly_scaled_system_is_balanced_and_transfer_function_kept() {
        // States measured in wildly different units.
        let s = [1.0, 1e6, 1e-5];
        let a0 = [[-1.0, 2.0, 0.5], [0.3, -2.0, 1.0], [1.0, -0.7, -3.0]];
        let a = Mat::from_fn(3, 3, |i, j| a0[i][j] * s[i] / s[j]);
        let b = Mat::from_fn(3, 1, |i, _| s[i]);
        let c = Mat::from_fn(1, 3, |_, j| 1.0 / s[j]);
        let sys = StateSpace::new(a, b, c, Mat::zeros(1, 1)).unwrap();
        let eq = equilibrate(&sys).unwrap();
        assert!(eq.scale.iter().all(|t| t.log2().fract() == 0.0));
        let amax = (0..3)
            .flat_map(|i| (0..3).map(move |j| (i, j)))
            .map(|(i, j)| eq.system.a()[(i, j)].abs())
            .fold(0.0, f64::max);
        assert!(amax < 100.0, "scaled A still unbalanced: {amax}");
        let w = c64::new(0.0, 0.7);
        let g0 = sys.eval(w).unwrap()[(0, 0)];
        let g1 = eq.system.eval(w).unwrap()[(0, 0)];
        assert!((g0 - g1).norm() <= 1e-12 * g0.norm());
    }
}
