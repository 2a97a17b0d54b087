//! Minimal realisation: removal of the uncontrollable, then the unobservable, modes of a
//! [`StateSpace`] by orthogonal staircase reductions (the controllability staircase form
//! of SLICOT TB01PD, here with SVD-based rank decisions).
//!
//! `controllable_staircase` finds an orthogonal `Z` with
//! `Zᵀ A Z = [A_c, ∗; 0, A_u]`, `Zᵀ B = [B_c; 0]`: the SVD of `B` compresses its rows to
//! a block of rank `r₁`, then the SVD of the sub-diagonal block of `A` below it, and so on,
//! until a block has rank 0 (the rest is uncontrollable) or all states are reached.
//! The same reduction on the dual `(A_cᵀ, C_cᵀ)` removes the unobservable part.
//!
//! Tolerance: a singular value of a block counts when it exceeds
//! `tol_rel · ‖[A B]‖_F` (for the observable part: `tol_rel · ‖[A_cᵀ C_cᵀ]‖_F`, on the
//! controllable part `(A_c, C_c)`) with
//! `tol_rel = √ε ≈ 1.5e−8` by default ([`minreal_default_tol`], as MATLAB's `minreal`).
//! The loose default suits models assembled from physical data; pass a smaller `tol` to
//! keep very weakly controllable modes. Scale the system first (see [`crate::scaling`]):
//! the decisions are relative to the largest entries.

use faer::{Mat, MatRef};

use super::{numerical_rank, rebuild, svd_full};
use crate::{LtiError, StateSpace};

/// The default relative rank tolerance of [`minreal`]: `√ε`.
pub fn minreal_default_tol() -> f64 {
    f64::EPSILON.sqrt()
}

/// Result of [`controllable_staircase`]: `Zᵀ A Z`, `Zᵀ B`, `Z` and the controllable order.
pub(crate) struct Staircase {
    pub a: Mat<f64>,
    pub b: Mat<f64>,
    pub z: Mat<f64>,
    pub order: usize,
}

/// The orthogonal controllability staircase of `(A, B)` (see the module doc) with the
/// absolute rank threshold `tol_abs`.
pub(crate) fn controllable_staircase(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    tol_abs: f64,
) -> Result<Staircase, LtiError> {
    let n = a.nrows();
    let mut a = a.to_owned();
    let mut b = b.to_owned();
    let mut z = Mat::<f64>::identity(n, n);
    let mut k = 0;
    // The block to compress: `None` = B, `Some((col, width))` = A[k.., col..col + width].
    let mut block: Option<(usize, usize)> = None;
    while k < n {
        let rest = n - k;
        let blk = match block {
            None => b.clone(),
            Some((col, width)) => a.submatrix(k, col, rest, width).to_owned(),
        };
        if blk.ncols() == 0 {
            break;
        }
        let (u, s, _) = svd_full(blk.as_ref(), "minreal: staircase block")?;
        let r = numerical_rank(&s, tol_abs);
        if r == 0 {
            break;
        }
        let rows = u.transpose() * a.subrows(k, rest);
        a.subrows_mut(k, rest).copy_from(&rows);
        let cols = a.subcols(k, rest) * &u;
        a.subcols_mut(k, rest).copy_from(&cols);
        let brows = u.transpose() * b.subrows(k, rest);
        b.subrows_mut(k, rest).copy_from(&brows);
        let zc = z.subcols(k, rest) * &u;
        z.subcols_mut(k, rest).copy_from(&zc);
        // Below rank r the compressed block is zero up to tol_abs: make it exact.
        match block {
            None => b.submatrix_mut(k + r, 0, rest - r, b.ncols()).fill(0.0),
            Some((col, width)) => a.submatrix_mut(k + r, col, rest - r, width).fill(0.0),
        }
        block = Some((k, r));
        k += r;
    }
    Ok(Staircase { a, b, z, order: k })
}

/// A minimal realisation of `sys`: its uncontrollable modes, then its unobservable ones,
/// removed by orthogonal staircase reductions (see the module doc).
///
/// `tol` is the relative rank tolerance (`None`: [`minreal_default_tol`]); it must be finite
/// and nonnegative. Input and output names are kept, the kept states are named `x1..xk`.
/// When nothing is removed, `sys` is returned unchanged (state names included). `D` is
/// never changed; a system whose every mode is removed becomes the static gain `D`.
pub fn minreal(sys: &StateSpace, tol: Option<f64>) -> Result<StateSpace, LtiError> {
    let tol_rel = match tol {
        None => minreal_default_tol(),
        Some(t) if t.is_finite() && t >= 0.0 => t,
        Some(t) => {
            return Err(LtiError::InvalidArgument(format!(
                "minreal: the rank tolerance must be finite and nonnegative, got {t}"
            )));
        }
    };
    let n = sys.nstates();
    if n == 0 {
        return Ok(sys.clone());
    }
    let norm2 = |x: MatRef<'_, f64>| x.norm_l2().powi(2);
    // Controllable part.
    let tol_c = tol_rel * (norm2(sys.a()) + norm2(sys.b())).sqrt();
    let st = controllable_staircase(sys.a(), sys.b(), tol_c)?;
    let kc = st.order;
    let ac = st.a.submatrix(0, 0, kc, kc).to_owned();
    let bc = st.b.subrows(0, kc).to_owned();
    let cc = sys.c() * st.z.subcols(0, kc);
    // Observable part of the controllable part, on the dual system.
    let tol_o = tol_rel * (norm2(ac.as_ref()) + norm2(cc.as_ref())).sqrt();
    let so = controllable_staircase(ac.transpose(), cc.transpose(), tol_o)?;
    let ko = so.order;
    if ko == n {
        return Ok(sys.clone());
    }
    let a = so.a.submatrix(0, 0, ko, ko).transpose().to_owned();
    let c = so.b.subrows(0, ko).transpose().to_owned();
    let b = so.z.subcols(0, ko).transpose() * &bc;
    rebuild(sys, a, b, c, sys.d().to_owned())
}

/// The structurally minimal part of `sys`: the states reached from the inputs through the
/// nonzero pattern of `B` and `A` and reaching the outputs through `A` and `C` (an entry
/// is structurally zero when it is exactly `0.0`). The removed states are exactly
/// uncontrollable or unobservable, so the transfer function is unchanged. The kept states
/// keep their names and order; the system is returned unchanged when nothing is removed.
pub fn sminreal(sys: &StateSpace) -> Result<StateSpace, LtiError> {
    keep_states(sys, &structurally_minimal_states(sys))
}

/// The subsystem on the states `keep` (ascending indices): `(A[keep, keep], B[keep, ·],
/// C[·, keep], D)`, names kept; `sys` itself when `keep` holds every state.
pub(crate) fn keep_states(sys: &StateSpace, keep: &[usize]) -> Result<StateSpace, LtiError> {
    if keep.len() == sys.nstates() {
        return Ok(sys.clone());
    }
    let (a, b, c) = (sys.a(), sys.b(), sys.c());
    let k = keep.len();
    let ar = Mat::from_fn(k, k, |i, j| a[(keep[i], keep[j])]);
    let br = Mat::from_fn(k, b.ncols(), |i, j| b[(keep[i], j)]);
    let cr = Mat::from_fn(c.nrows(), k, |i, j| c[(i, keep[j])]);
    StateSpace::new(ar, br, cr, sys.d().to_owned())?
        .with_inputs(sys.inputs().iter().cloned())?
        .with_outputs(sys.outputs().iter().cloned())?
        .with_states(keep.iter().map(|&i| sys.states()[i].clone()))
}

/// The states reachable from `seeds` along the edges `edge(from, to)` (graph search).
fn closure(seeds: impl Iterator<Item = bool>, edge: impl Fn(usize, usize) -> bool) -> Vec<bool> {
    let mut mark: Vec<bool> = seeds.collect();
    let n = mark.len();
    let mut stack: Vec<usize> = (0..n).filter(|&i| mark[i]).collect();
    while let Some(from) = stack.pop() {
        for (to, m) in mark.iter_mut().enumerate() {
            if !*m && edge(from, to) {
                *m = true;
                stack.push(to);
            }
        }
    }
    mark
}

/// The indices (ascending) of the states [`sminreal`] keeps.
pub(crate) fn structurally_minimal_states(sys: &StateSpace) -> Vec<usize> {
    let n = sys.nstates();
    let (a, b, c) = (sys.a(), sys.b(), sys.c());
    // Forward: x_i is reached when B[i, ·] ≠ 0 or a reached x_j drives it (A[i, j] ≠ 0).
    let reached = closure(
        (0..n).map(|i| (0..b.ncols()).any(|k| b[(i, k)] != 0.0)),
        |from, to| a[(to, from)] != 0.0,
    );
    // Backward: x_j is seen when C[·, j] ≠ 0 or it drives a seen x_i (A[i, j] ≠ 0).
    let seen = closure(
        (0..n).map(|j| (0..c.nrows()).any(|k| c[(k, j)] != 0.0)),
        |from, to| a[(from, to)] != 0.0,
    );
    (0..n).filter(|&i| reached[i] && seen[i]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::c64;

    fn assert_same_response(g: &StateSpace, h: &StateSpace, rel: f64) {
        for w in [0.0, 0.1, 0.7, 1.0, 3.0, 20.0] {
            let s = c64::new(0.01, w);
            let (x, y) = (
                g.eval(s).expect("not a pole"),
                h.eval(s).expect("not a pole"),
            );
            let diff = (&x - &y).norm_l2();
            assert!(diff <= rel * x.norm_l2().max(1e-300), "ω = {w}: {diff:e}");
        }
    }

    #[test]
    fn pole_zero_cancellation() {
        // (s + 1) / ((s + 1)(s + 2)) in controllable companion form: the mode −1 is
        // unobservable; minreal leaves 1 / (s + 2).
        let g = StateSpace::from_rows(
            &[vec![0.0, 1.0], vec![-2.0, -3.0]],
            &[vec![0.0], vec![1.0]],
            &[vec![1.0, 1.0]],
            &[vec![0.0]],
        )
        .and_then(|g| g.with_inputs(["u"]))
        .and_then(|g| g.with_outputs(["y"]))
        .expect("valid system");
        let m = minreal(&g, None).expect("minreal");
        assert_eq!(m.nstates(), 1);
        assert!((m.a()[(0, 0)] + 2.0).abs() < 1e-14);
        assert_eq!(m.inputs(), ["u"]);
        assert_eq!(m.outputs(), ["y"]);
        assert_same_response(&g, &m, 1e-13);
    }

    #[test]
    fn uncontrollable_and_unobservable_blocks() {
        // x1: controllable and observable; x2: uncontrollable; x3: unobservable.
        let g = StateSpace::from_rows(
            &[
                vec![-1.0, 0.5, 0.0],
                vec![0.0, -2.0, 0.0],
                vec![0.3, 0.0, -3.0],
            ],
            &[vec![1.0], vec![0.0], vec![2.0]],
            &[vec![1.0, 1.0, 0.0]],
            &[vec![0.5]],
        )
        .expect("valid system");
        let m = minreal(&g, None).expect("minreal");
        assert_eq!(m.nstates(), 1);
        assert!((m.a()[(0, 0)] + 1.0).abs() < 1e-14);
        assert_eq!(m.d()[(0, 0)], 0.5);
        assert_same_response(&g, &m, 1e-13);
    }

    #[test]
    fn minimal_system_is_returned_unchanged() {
        let g = StateSpace::from_rows(
            &[vec![0.0, 1.0], vec![-2.0, -3.0]],
            &[vec![0.0], vec![1.0]],
            &[vec![3.0, 1.0]],
            &[vec![0.0]],
        )
        .and_then(|g| g.with_states(["pos", "vel"]))
        .expect("valid system");
        assert_eq!(minreal(&g, None), Ok(g.clone()));
        // All modes hidden: a zero input matrix leaves the static gain.
        let z = StateSpace::new(
            Mat::identity(2, 2),
            Mat::zeros(2, 1),
            Mat::ones(1, 2),
            Mat::ones(1, 1),
        )
        .expect("valid system");
        let m = minreal(&z, None).expect("minreal");
        assert_eq!(m.nstates(), 0);
        assert_eq!(m.d()[(0, 0)], 1.0);
        assert!(matches!(
            minreal(&g, Some(f64::NAN)),
            Err(LtiError::InvalidArgument(_))
        ));
    }

    #[test]
    fn sminreal_drops_structurally_hidden_states_only() {
        // x1 driven, seen; x2 not driven (only drives x1); x3 driven by x1, seen only
        // through x4; x4 seen; x5 driven by x1, never seen.
        let g = StateSpace::from_rows(
            &[
                vec![-1.0, 0.5, 0.0, 0.0, 0.0],
                vec![0.0, -2.0, 0.0, 0.0, 0.0],
                vec![0.7, 0.0, -3.0, 0.0, 0.0],
                vec![0.0, 0.0, 1.0, -4.0, 0.0],
                vec![2.0, 0.0, 0.0, 0.0, -5.0],
            ],
            &[vec![1.0], vec![0.0], vec![0.0], vec![0.0], vec![0.0]],
            &[vec![1.0, 0.0, 0.0, 1.0, 0.0]],
            &[vec![0.25]],
        )
        .and_then(|g| g.with_states(["a", "b", "c", "d", "e"]))
        .expect("valid system");
        let m = sminreal(&g).expect("sminreal");
        assert_eq!(m.states(), ["a", "c", "d"]);
        assert_eq!(m.a()[(1, 0)], 0.7);
        assert_same_response(&g, &m, 1e-14);
        // A numerical (not structural) cancellation is left to `minreal`.
        let pz = StateSpace::from_rows(
            &[vec![0.0, 1.0], vec![-2.0, -3.0]],
            &[vec![0.0], vec![1.0]],
            &[vec![1.0, 1.0]],
            &[vec![0.0]],
        )
        .expect("valid system");
        assert_eq!(sminreal(&pz), Ok(pz.clone()));
    }
}
