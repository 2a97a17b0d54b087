//! System algebra on [`StateSpace`]: the Redheffer [`star_product`], and everything built
//! on it — [`series`], [`parallel`], [`feedback`], [`append`], [`lft_lower`], [`lft_upper`]
//! and the name-based [`connect`]. Every function here closes its loops through the one
//! star product, so well-posedness is checked (and reported as [`LtiError::IllPosed`]
//! with the loop's signal names) in one place.
//!
//! Conventions: signals keep the names of the operands' inputs and outputs; states are
//! the operands' states stacked in argument order. Feedback is negative by default, as in
//! MATLAB `feedback`. LFTs follow Zhou–Doyle–Glover / MATLAB `lft`:
//! `F_l(M, K) = M₁₁ + M₁₂ K (I − M₂₂ K)⁻¹ M₂₁` (K closes M's LAST inputs/outputs) and
//! `F_u(M, Δ) = M₂₂ + M₂₁ Δ (I − M₁₁ Δ)⁻¹ M₁₂` (Δ closes M's FIRST inputs/outputs).

mod connect;
mod star;

use faer::{Mat, MatRef};

pub use connect::{Sum, connect};
pub use star::star_product;

use crate::{LtiError, StateSpace};

fn mismatch(context: &str, expected: String, found: String) -> LtiError {
    LtiError::DimensionMismatch {
        context: context.to_string(),
        expected,
        found,
    }
}

/// A block closing an LFT: a constant matrix or a dynamic system.
#[derive(Debug, Clone, Copy)]
pub enum Block<'a> {
    /// A static gain (its rows are the block's outputs, its columns its inputs).
    Static(MatRef<'a, f64>),
    /// A dynamic system.
    Dynamic(&'a StateSpace),
}

impl<'a> From<&'a StateSpace> for Block<'a> {
    fn from(s: &'a StateSpace) -> Self {
        Block::Dynamic(s)
    }
}

impl<'a> From<&'a Mat<f64>> for Block<'a> {
    fn from(m: &'a Mat<f64>) -> Self {
        Block::Static(m.as_ref())
    }
}

impl<'a> From<MatRef<'a, f64>> for Block<'a> {
    fn from(m: MatRef<'a, f64>) -> Self {
        Block::Static(m)
    }
}

impl Block<'_> {
    fn to_system(self) -> Result<StateSpace, LtiError> {
        match self {
            Block::Static(m) => StateSpace::static_gain(m.to_owned()),
            Block::Dynamic(s) => Ok(s.clone()),
        }
    }
}

/// The sign of the feedback path in [`feedback`]; negative by default.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum FeedbackSign {
    /// `u = r − K y`.
    #[default]
    Negative,
    /// `u = r + K y`.
    Positive,
}

impl FeedbackSign {
    fn value(self) -> f64 {
        match self {
            FeedbackSign::Negative => -1.0,
            FeedbackSign::Positive => 1.0,
        }
    }
}

/// `g2` after `g1`: `y = G₂ G₁ u` (the star product with an empty `u` channel). Inputs of
/// `g1`, outputs of `g2`, states `[x₁; x₂]`.
pub fn series(g1: &StateSpace, g2: &StateSpace) -> Result<StateSpace, LtiError> {
    if g2.ninputs() != g1.noutputs() {
        return Err(mismatch(
            "series: inputs of g2",
            format!("{} (outputs of g1)", g1.noutputs()),
            format!("{}", g2.ninputs()),
        ));
    }
    star_product(g1, g2, 0, g1.noutputs())
}

/// Block diagonal `diag(G₁, G₂)`: inputs `[u₁; u₂]`, outputs `[y₁; y₂]`, states `[x₁; x₂]`
/// (the star product with no loop).
pub fn append(g1: &StateSpace, g2: &StateSpace) -> Result<StateSpace, LtiError> {
    star_product(g1, g2, 0, 0)
}

/// Block diagonal of any number of systems (the `0 × 0` static gain for none).
pub fn append_all(systems: &[StateSpace]) -> Result<StateSpace, LtiError> {
    let mut iter = systems.iter();
    let Some(first) = iter.next() else {
        return StateSpace::static_gain(Mat::zeros(0, 0));
    };
    iter.try_fold(first.clone(), |acc, g| append(&acc, g))
}

/// `G₁ + G₂` (same inputs, summed outputs), as `[I I] · diag(G₁, G₂) · [I; I]`. Names of
/// `g1`, states `[x₁; x₂]`.
pub fn parallel(g1: &StateSpace, g2: &StateSpace) -> Result<StateSpace, LtiError> {
    let (m, p) = (g1.ninputs(), g1.noutputs());
    if g2.ninputs() != m || g2.noutputs() != p {
        return Err(mismatch(
            "parallel: size of g2",
            format!("{p} × {m} (as g1)"),
            format!("{} × {}", g2.noutputs(), g2.ninputs()),
        ));
    }
    let split = StateSpace::static_gain(Mat::from_fn(2 * m, m, |i, j| f64::from(i % m == j)))?;
    let sum = StateSpace::static_gain(Mat::from_fn(p, 2 * p, |i, j| f64::from(j % p == i)))?;
    let inner = series(&split, &append(g1, g2)?)?;
    series(&inner, &sum)?
        .with_inputs(g1.inputs().iter().cloned())?
        .with_outputs(g1.outputs().iter().cloned())
}

/// The closed loop of `g` (`m` inputs, `p` outputs) with `k` (`p` inputs, `m` outputs) in
/// the feedback path: `u = r + sign · K y`, `y = G u`, so for the default negative sign
/// `T = (I + G K)⁻¹ G` from `r` to `y` (MATLAB `feedback(g, k)`). Inputs and outputs keep
/// `g`'s names; states `[x_g; x_k]`. A singular `I − sign·D_g D_k` is
/// [`LtiError::IllPosed`] naming `g`'s outputs and inputs on the loop.
pub fn feedback(
    g: &StateSpace,
    k: &StateSpace,
    sign: FeedbackSign,
) -> Result<StateSpace, LtiError> {
    let (m, p) = (g.ninputs(), g.noutputs());
    if k.ninputs() != p || k.noutputs() != m {
        return Err(mismatch(
            "feedback: size of k",
            format!("{m} × {p} (inputs × outputs of g, transposed)"),
            format!("{} × {}", k.noutputs(), k.ninputs()),
        ));
    }
    let sg = sign.value();
    let n = g.nstates();
    // P: [r; v] → [y; y], y = G (r + sign v); the loop v = K y closes P's last channels.
    let b = Mat::from_fn(n, 2 * m, |i, j| {
        g.b()[(i, j % m)] * if j < m { 1.0 } else { sg }
    });
    let c = Mat::from_fn(2 * p, n, |i, j| g.c()[(i % p, j)]);
    let d = Mat::from_fn(2 * p, 2 * m, |i, j| {
        g.d()[(i % p, j % m)] * if j < m { 1.0 } else { sg }
    });
    let names = |v: &[String]| v.iter().chain(v).cloned().collect::<Vec<_>>();
    let plant = StateSpace::new(g.a().to_owned(), b, c, d)?
        .with_inputs(names(g.inputs()))?
        .with_outputs(names(g.outputs()))?
        .with_states(g.states().iter().cloned())?;
    star_product(&plant, k, m, p)
}

/// The lower LFT `F_l(M, K) = M₁₁ + M₁₂ K (I − M₂₂ K)⁻¹ M₂₁`: `K` (`nu` outputs, `ny`
/// inputs) closes the LAST `nu` inputs and LAST `ny` outputs of `M`, i.e.
/// `M = [M₁₁ M₁₂; M₂₁ M₂₂]` with `M₂₂` the `ny × nu` corner. Result: `M`'s remaining
/// inputs and outputs (names kept), states `[x_M; x_K]`.
pub fn lft_lower<'a>(m: &StateSpace, k: impl Into<Block<'a>>) -> Result<StateSpace, LtiError> {
    let k = k.into().to_system()?;
    let (nu, ny) = (k.noutputs(), k.ninputs());
    if nu > m.ninputs() || ny > m.noutputs() {
        return Err(mismatch(
            "lft_lower: size of K",
            format!("at most {} × {}", m.ninputs(), m.noutputs()),
            format!("{nu} × {ny}"),
        ));
    }
    star_product(m, &k, nu, ny)
}

/// The upper LFT `F_u(M, Δ) = M₂₂ + M₂₁ Δ (I − M₁₁ Δ)⁻¹ M₁₂`: `Δ` (`nd` outputs, `nz`
/// inputs) closes the FIRST `nd` inputs and FIRST `nz` outputs of `M`, i.e.
/// `M = [M₁₁ M₁₂; M₂₁ M₂₂]` with `M₁₁` the `nz × nd` corner. Result: `M`'s remaining
/// inputs and outputs (names kept), states `[x_Δ; x_M]`. On the loop, `Δ`'s inputs and
/// outputs take the names of the `M` channels they are wired to.
pub fn lft_upper<'a>(m: &StateSpace, delta: impl Into<Block<'a>>) -> Result<StateSpace, LtiError> {
    let delta = delta.into().to_system()?;
    let (nd, nz) = (delta.noutputs(), delta.ninputs());
    if nd > m.ninputs() || nz > m.noutputs() {
        return Err(mismatch(
            "lft_upper: size of Δ",
            format!("at most {} × {}", m.ninputs(), m.noutputs()),
            format!("{nd} × {nz}"),
        ));
    }
    let delta = delta
        .with_inputs(m.outputs()[..nz].iter().cloned())?
        .with_outputs(m.inputs()[..nd].iter().cloned())?;
    star_product(&delta, m, nz, nd)
}

#[cfg(test)]
mod tests;
