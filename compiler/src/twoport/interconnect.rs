//! The interconnection of the substructures: the stacked blocks closed by the constant
//! signal routing (children's wrenches up, port motions down, coordinates in), the
//! acceleration channels inverted, and which coordinates reach anything at all.

use faer::Mat;
use faer::linalg::solvers::DenseSolveCore;

use super::TwoPortError;
use crate::lfr::Lfr;
use crate::mechanics::Scalar;
use crate::symbolic::Rational;

type R = Rational;

/// Where a local input (or a model output) takes its value from.
#[derive(Debug, Clone, Copy)]
pub(super) enum Source {
    /// An entry of `g = [q; q̇; q̈; u]`.
    Global(usize),
    /// An output of a substructure (index into the stacked outputs).
    Local(usize),
}

/// A substructure: its exact matrix (outputs × inputs) in δ and where its inputs
/// and outputs sit in the stacked vectors.
pub(super) struct Block {
    pub matrix: Vec<Vec<R>>,
    pub input_offset: usize,
    pub output_offset: usize,
}

/// Which entries of `g` reach the given rows through entries that are not identically zero
/// (a backward search over the signal graph).
pub(super) fn needed_globals<'a>(
    blocks: &[Block],
    sources: &[Vec<(Source, f64)>],
    nout: usize,
    ng: usize,
    rows: impl Iterator<Item = &'a Vec<(Source, f64)>>,
) -> Vec<bool> {
    let mut global = vec![false; ng];
    let mut out_seen = vec![false; nout];
    let mut in_seen = vec![false; sources.len()];
    let mut stack: Vec<usize> = Vec::new(); // local outputs to expand
    let mut visit = |s: Source, global: &mut Vec<bool>, stack: &mut Vec<usize>| match s {
        Source::Global(k) => global[k] = true,
        Source::Local(o) => {
            if !out_seen[o] {
                out_seen[o] = true;
                stack.push(o);
            }
        }
    };
    for row in rows {
        for &(s, _) in row {
            visit(s, &mut global, &mut stack);
        }
    }
    while let Some(o) = stack.pop() {
        let b = blocks
            .iter()
            .rev()
            .find(|b| b.output_offset <= o)
            .expect("invariant: every output belongs to a block");
        let row = &b.matrix[o - b.output_offset];
        for (i, x) in row.iter().enumerate() {
            let vi = b.input_offset + i;
            if !x.is_exact_zero() && !in_seen[vi] {
                in_seen[vi] = true;
                for &(s, _) in &sources[vi] {
                    visit(s, &mut global, &mut stack);
                }
            }
        }
    }
    global
}

/// Closes `v = E g + F y` around the stacked blocks `y = L(δ) v` and returns the map
/// `g ↦ E_out g + F_out y`. With `L = (A, B, C, D)` and `N = (I − F D)⁻¹`:
/// `A' = A + B N F C`, `B' = B N E`, `y = (C + D N F C) w + D N E g`. The channels are the
/// blocks' own, once each.
pub(super) fn close_interconnection(
    l: &Lfr,
    nv: usize,
    e: &Mat<f64>,
    f: &Mat<f64>,
    e_out: &Mat<f64>,
    f_out: &Mat<f64>,
) -> Result<Lfr, TwoPortError> {
    let (a, b, cm, d) = l.matrices();
    let fd = f * d;
    let ifd = Mat::<f64>::identity(nv, nv) - &fd;
    let nmat = ifd.partial_piv_lu().inverse();
    let nfc = &nmat * (f * cm);
    let ne = &nmat * e;
    let a2 = a + b * &nfc;
    let b2 = b * &ne;
    let c2 = cm + d * &nfc;
    let d2 = d * &ne;
    let c3 = f_out * &c2;
    let d3 = f_out * &d2 + e_out;
    Ok(Lfr::from_parts(l.channels().to_vec(), a2, b2, c3, d3)?)
}

/// From `G: [x; q̈; u] ↦ [r; y]` (`x = [q_keep; q̇_keep]`, `n` residuals) to the LFR of
/// `[ẋ; y]` in `[x; u]`: `r = 0` solved for `q̈` (the nominal `∂r/∂q̈ = −M(0)` is invertible).
pub(super) fn invert_accelerations(
    gl: &Lfr,
    keep: &[usize],
    n: usize,
    m: usize,
    p: usize,
) -> Result<Lfr, TwoPortError> {
    let (a, b, cm, d) = gl.matrices();
    let nk = keep.len();
    let q = gl.channels().len();
    let nh = 2 * nk + m;
    // Column of h = [x; u] in g'.
    let hcol = |j: usize| if j < 2 * nk { j } else { j + n };
    let dra = Mat::from_fn(n, n, |i, j| d[(i, 2 * nk + j)]);
    let x = crate::lfr::checked_inverse(dra.as_ref())
        .map_err(|rcond| TwoPortError::SingularMass { rcond })?;
    let cr = Mat::from_fn(n, q, |i, j| cm[(i, j)]);
    let drh = Mat::from_fn(n, nh, |i, j| d[(i, hcol(j))]);
    let acc_w = -(&x * &cr);
    let acc_h = -(&x * &drh);
    let ba = Mat::from_fn(q, n, |i, j| b[(i, 2 * nk + j)]);
    let bh = Mat::from_fn(q, nh, |i, j| b[(i, hcol(j))]);
    let a2 = a + &ba * &acc_w;
    let b2 = &bh + &ba * &acc_h;
    let cy = Mat::from_fn(p, q, |i, j| cm[(n + i, j)]);
    let dya = Mat::from_fn(p, n, |i, j| d[(n + i, 2 * nk + j)]);
    let dyh = Mat::from_fn(p, nh, |i, j| d[(n + i, hcol(j))]);
    let cy2 = &cy + &dya * &acc_w;
    let dy2 = &dyh + &dya * &acc_h;
    let rows = 2 * nk + p;
    let c2 = Mat::from_fn(rows, q, |i, j| {
        if i < nk {
            0.0
        } else if i < 2 * nk {
            acc_w[(keep[i - nk], j)]
        } else {
            cy2[(i - 2 * nk, j)]
        }
    });
    let d2 = Mat::from_fn(rows, nh, |i, j| {
        if i < nk {
            f64::from(u8::from(j == nk + i))
        } else if i < 2 * nk {
            acc_h[(keep[i - nk], j)]
        } else {
            dy2[(i - 2 * nk, j)]
        }
    });
    Ok(Lfr::from_parts(gl.channels().to_vec(), a2, b2, c2, d2)?)
}
