//! Tunable blocks and their parametrisations: the map from the real parameter vector `θ`
//! of one block to its state-space data `(A, B, C, D)`, with the analytic derivatives
//! `∂(A, B, C, D)/∂θ_k` the subgradients are chained with.
//!
//! A block with `ny` inputs and `nu` outputs realises `u = K(s) y`,
//! `K(s) = D + C (sI − A)⁻¹ B` (`A` is `n × n`, `B` `n × ny`, `C` `nu × n`, `D` `nu × ny`).
//! The four kinds and their parameters:
//!
//! - [`BlockKind::TransferFunction`] (SISO, order `n`): `θ = [b₀ … bₙ, den…]`, the numerator
//!   coefficients in descending powers of `s` over a monic denominator. Without the
//!   `stable` flag the denominator parameters are its `n` coefficients `a₁ … aₙ`. With
//!   it, the denominator is a product of quadratic factors (and one linear factor for odd
//!   `n`) in the shifted variable `t = s + m` (`m` the controller stability margin):
//!   `t² + e^{η₁} t + e^{η₀}` and `t + e^{η}`. Every such factor has its roots in
//!   `Re s < −m` and every polynomial with roots there has such a factorisation, so the
//!   stability constraint with margin holds by construction and never has to be
//!   penalised. Realisation: observable companion form
//!   (`A[i][0] = −aᵢ₊₁`, `A[i][i+1] = 1`, `B[i] = bᵢ₊₁ − b₀ aᵢ₊₁`, `C = e₁ᵀ`, `D = b₀`).
//! - [`BlockKind::StateSpace`]: `θ` = the entries of `A`, `B`, `C`, `D` (row-major, in that
//!   order). Over-parametrised (any similarity gives the same `K`), harmless for BFGS. With
//!   the `stable` flag the optimiser keeps `max Re λ(A) < −m`.
//! - [`BlockKind::StaticGain`]: `θ` = the entries of `D` (row-major).
//! - [`BlockKind::Scalar`]: one real `p ∈ (lower, upper)` entering the plant as `p · I_r`
//!   (or `(1/p) · I_r` when `reciprocal`, so that a time constant `τ` can be tuned when
//!   the plant is an LFT in `1/τ`: a pole `−1/τ` is not an LFT of `τ` itself). One
//!   parameter `θ`: `p = exp(L + (U − L) σ(θ))` with `L, U` the logs of finite positive
//!   bounds (`σ` the logistic function), `p = lo + (hi − lo) σ(θ)` for finite bounds
//!   that are not both positive, `p = lo + e^θ` (`p = hi − e^θ`) with one bound, `p = θ`
//!   with none. Log scales make time constants spanning decades equally easy to move.
//!   An affine map `g ↦ gain · g + offset` of the entered value `g` (`p` or `1/p`) can be
//!   set with [`TunableBlock::with_affine`], for plants whose tunable channel carries a
//!   relative deviation such as `v = p / p₀ − 1` (`gain = 1/p₀`, `offset = −1`) rather than
//!   `p` itself; the bounds and the parametrisation stay those of `p`.
//!
//! The transfer function's polynomials (stable factors, companion form) are in
//! [`polynomial`], the scalar's map in [`scalar`]; this module assembles the blocks.

mod polynomial;
pub(super) mod scalar;

use faer::Mat;

use polynomial::{companion, roots, stable_denominator, stable_factor_parameters};
use scalar::ScalarMap;

use super::SynthesisError;
use crate::tf::TransferFunction;
use crate::{LtiError, StateSpace};

/// The state-space data `(A, B, C, D)` of a block, or a derivative of it.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockMatrices {
    /// `n × n`.
    pub a: Mat<f64>,
    /// `n × ny`.
    pub b: Mat<f64>,
    /// `nu × n`.
    pub c: Mat<f64>,
    /// `nu × ny`.
    pub d: Mat<f64>,
}

impl BlockMatrices {
    /// All-zero data of the given sizes (`n` states, `ny` inputs, `nu` outputs).
    pub fn zeros(n: usize, ny: usize, nu: usize) -> Self {
        Self {
            a: Mat::zeros(n, n),
            b: Mat::zeros(n, ny),
            c: Mat::zeros(nu, n),
            d: Mat::zeros(nu, ny),
        }
    }

    /// The data of a system.
    pub fn from_system(sys: &StateSpace) -> Self {
        Self {
            a: sys.a().to_owned(),
            b: sys.b().to_owned(),
            c: sys.c().to_owned(),
            d: sys.d().to_owned(),
        }
    }

    /// The system `D + C (sI − A)⁻¹ B` (fails only on non-finite data).
    pub fn to_system(&self) -> Result<StateSpace, LtiError> {
        StateSpace::new(
            self.a.clone(),
            self.b.clone(),
            self.c.clone(),
            self.d.clone(),
        )
    }

    /// `Σ ⟨self, other⟩` over the four matrices (Frobenius inner product).
    pub fn inner(&self, other: &BlockMatrices) -> f64 {
        fn dot(x: &Mat<f64>, y: &Mat<f64>) -> f64 {
            let mut s = 0.0;
            for j in 0..x.ncols() {
                for i in 0..x.nrows() {
                    s += x[(i, j)] * y[(i, j)];
                }
            }
            s
        }
        dot(&self.a, &other.a)
            + dot(&self.b, &other.b)
            + dot(&self.c, &other.c)
            + dot(&self.d, &other.d)
    }
}

/// What a tunable block is and its initial value (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub enum BlockKind {
    /// A SISO transfer function `num/den` of order `deg den`.
    TransferFunction {
        /// Initial numerator, descending powers of `s`, degree ≤ that of `den`.
        num: Vec<f64>,
        /// Initial denominator, descending powers of `s` (leading coefficient non-zero).
        den: Vec<f64>,
        /// Keep the poles in `Re s < −margin` by construction.
        stable: bool,
    },
    /// A state-space block with free `A, B, C, D`.
    StateSpace {
        /// Initial data (its sizes fix the order and the input/output counts).
        initial: BlockMatrices,
        /// Require `max Re λ(A) < −margin`.
        stable: bool,
    },
    /// A static gain matrix (`nu × ny`).
    StaticGain {
        /// Initial gain.
        initial: Mat<f64>,
    },
    /// A bounded scalar entering the plant as `p · I_repeat` (or `(1/p) · I_repeat`).
    Scalar {
        /// Initial value, within the bounds (a value at a finite bound starts
        /// `BOUND_START_FRACTION` = 1e-6 of the range inside it: the parametrisation is open).
        value: f64,
        /// Lower bound (may be `−∞`).
        lower: f64,
        /// Upper bound (may be `+∞`).
        upper: f64,
        /// Number of repetitions `r` of the scalar in the LFT.
        repeat: usize,
        /// The block is `(1/p) I_r` instead of `p I_r`.
        reciprocal: bool,
        /// The block is `(gain · g + offset) I_r`, `g` = `p` or `1/p` (default 1).
        gain: f64,
        /// See `gain` (default 0).
        offset: f64,
    },
}

/// A named tunable block.
#[derive(Debug, Clone, PartialEq)]
pub struct TunableBlock {
    /// Name, for reports.
    pub name: String,
    /// Kind and initial value.
    pub kind: BlockKind,
}

impl TunableBlock {
    /// A SISO transfer-function block of order `deg den`, initialised at `tf`.
    pub fn transfer_function(
        name: impl Into<String>,
        tf: &TransferFunction,
        stable: bool,
    ) -> Result<Self, SynthesisError> {
        let name = name.into();
        let den = tf.den().coeffs().to_vec();
        let num = tf.num().coeffs().to_vec();
        let block = Self {
            name,
            kind: BlockKind::TransferFunction { num, den, stable },
        };
        block.validate()?;
        Ok(block)
    }

    /// A state-space block initialised at `sys` (its order and sizes are the block's).
    pub fn state_space(name: impl Into<String>, sys: &StateSpace, stable: bool) -> Self {
        Self {
            name: name.into(),
            kind: BlockKind::StateSpace {
                initial: BlockMatrices::from_system(sys),
                stable,
            },
        }
    }

    /// A static gain block (`nu × ny`) initialised at `d`.
    pub fn static_gain(name: impl Into<String>, d: Mat<f64>) -> Self {
        Self {
            name: name.into(),
            kind: BlockKind::StaticGain { initial: d },
        }
    }

    /// A scalar `p ∈ (lower, upper)` entering as `p · I_repeat` (`reciprocal`: as
    /// `(1/p) · I_repeat`), initialised at `value`.
    pub fn scalar(
        name: impl Into<String>,
        value: f64,
        lower: f64,
        upper: f64,
        repeat: usize,
        reciprocal: bool,
    ) -> Result<Self, SynthesisError> {
        let block = Self {
            name: name.into(),
            kind: BlockKind::Scalar {
                value,
                lower,
                upper,
                repeat,
                reciprocal,
                gain: 1.0,
                offset: 0.0,
            },
        };
        block.validate()?;
        Ok(block)
    }

    /// A scalar block entering as `(gain · g + offset) I_r` instead of `g I_r` (`g` = `p`
    /// or `1/p`); other kinds are returned unchanged.
    pub fn with_affine(mut self, new_gain: f64, new_offset: f64) -> Result<Self, SynthesisError> {
        if let BlockKind::Scalar { gain, offset, .. } = &mut self.kind {
            *gain = new_gain;
            *offset = new_offset;
        }
        self.validate()?;
        Ok(self)
    }

    /// The numerator and monic denominator (descending powers of `s`, both of length
    /// `n + 1`) of a transfer-function block at `theta` (`None` for other kinds).
    pub fn transfer_function_at(&self, theta: &[f64], margin: f64) -> Option<(Vec<f64>, Vec<f64>)> {
        match &self.kind {
            BlockKind::TransferFunction { stable, .. } => {
                let n = self.nstates();
                let num = theta[..=n].to_vec();
                let den = if *stable {
                    stable_denominator(&theta[n + 1..], margin).0
                } else {
                    let mut den = vec![1.0];
                    den.extend_from_slice(&theta[n + 1..]);
                    den
                };
                Some((num, den))
            }
            _ => None,
        }
    }

    /// Checks the initial data of the block.
    pub fn validate(&self) -> Result<(), SynthesisError> {
        let bad = |msg: String| {
            Err(SynthesisError::InvalidProblem(format!(
                "block `{}`: {msg}",
                self.name
            )))
        };
        match &self.kind {
            BlockKind::TransferFunction { num, den, .. } => {
                let den = trim(den);
                let num = trim(num);
                if den.is_empty() {
                    return bad("zero denominator".into());
                }
                if num.len() > den.len() {
                    return bad("improper transfer function".into());
                }
                if num.iter().chain(den).any(|x| !x.is_finite()) {
                    return bad("non-finite coefficient".into());
                }
            }
            BlockKind::StateSpace { initial, .. } => {
                let n = initial.a.nrows();
                let (nu, ny) = (initial.d.nrows(), initial.d.ncols());
                if initial.a.ncols() != n
                    || initial.b.nrows() != n
                    || initial.b.ncols() != ny
                    || initial.c.nrows() != nu
                    || initial.c.ncols() != n
                {
                    return bad("inconsistent state-space sizes".into());
                }
            }
            BlockKind::StaticGain { .. } => {}
            BlockKind::Scalar {
                value,
                lower,
                upper,
                repeat,
                reciprocal,
                gain,
                offset,
            } => {
                if !(gain.is_finite() && offset.is_finite()) || *gain == 0.0 {
                    return bad(format!(
                        "affine map {gain} · p + {offset} must be finite and non-degenerate"
                    ));
                }
                if *repeat == 0 {
                    return bad("a scalar must be repeated at least once".into());
                }
                if lower.is_nan()
                    || upper.is_nan()
                    || !(lower < upper && lower <= value && value <= upper)
                    || !value.is_finite()
                {
                    return bad(format!(
                        "initial value {value} must lie within [{lower}, {upper}] (lower < upper)"
                    ));
                }
                if *reciprocal && *lower < 0.0 {
                    return bad("a reciprocal scalar needs a non-negative lower bound".into());
                }
            }
        }
        Ok(())
    }

    /// Number of block inputs `ny`.
    pub fn ninputs(&self) -> usize {
        match &self.kind {
            BlockKind::TransferFunction { .. } => 1,
            BlockKind::StateSpace { initial, .. } => initial.d.ncols(),
            BlockKind::StaticGain { initial } => initial.ncols(),
            BlockKind::Scalar { repeat, .. } => *repeat,
        }
    }

    /// Number of block outputs `nu`.
    pub fn noutputs(&self) -> usize {
        match &self.kind {
            BlockKind::TransferFunction { .. } => 1,
            BlockKind::StateSpace { initial, .. } => initial.d.nrows(),
            BlockKind::StaticGain { initial } => initial.nrows(),
            BlockKind::Scalar { repeat, .. } => *repeat,
        }
    }

    /// Number of states `n` of the realisation.
    pub fn nstates(&self) -> usize {
        match &self.kind {
            BlockKind::TransferFunction { den, .. } => trim(den).len().saturating_sub(1),
            BlockKind::StateSpace { initial, .. } => initial.a.nrows(),
            BlockKind::StaticGain { .. } | BlockKind::Scalar { .. } => 0,
        }
    }

    /// Number of parameters.
    pub fn nparams(&self) -> usize {
        match &self.kind {
            BlockKind::TransferFunction { .. } => 2 * self.nstates() + 1,
            BlockKind::StateSpace { initial, .. } => {
                let (n, ny, nu) = (initial.a.nrows(), initial.d.ncols(), initial.d.nrows());
                n * n + n * ny + nu * n + nu * ny
            }
            BlockKind::StaticGain { initial } => initial.nrows() * initial.ncols(),
            BlockKind::Scalar { .. } => 1,
        }
    }

    /// Whether the optimiser must keep `max Re λ(A) < −margin` (a state-space block with
    /// the `stable` flag; a stable transfer function is stable by construction).
    pub fn requires_stability(&self) -> bool {
        matches!(self.kind, BlockKind::StateSpace { stable: true, .. }) && self.nstates() > 0
    }

    /// The parameters of the initial value. `margin` is the controller stability margin
    /// (used by stable transfer functions, whose initial poles are moved into
    /// `Re s < −margin` if needed).
    pub fn initial_parameters(&self, margin: f64) -> Result<Vec<f64>, SynthesisError> {
        self.validate()?;
        Ok(match &self.kind {
            BlockKind::TransferFunction { num, den, stable } => {
                let den = trim(den);
                let n = den.len() - 1;
                let lead = den[0];
                let num = trim(num);
                let mut theta = vec![0.0; n + 1 - num.len()];
                theta.extend(num.iter().map(|x| x / lead));
                if *stable {
                    theta.extend(stable_factor_parameters(&roots(den)?, margin)?);
                } else {
                    theta.extend(den[1..].iter().map(|x| x / lead));
                }
                theta
            }
            BlockKind::StateSpace { initial, .. } => {
                let mut theta = Vec::with_capacity(self.nparams());
                for m in [&initial.a, &initial.b, &initial.c, &initial.d] {
                    push_row_major(&mut theta, m);
                }
                theta
            }
            BlockKind::StaticGain { initial } => {
                let mut theta = Vec::new();
                push_row_major(&mut theta, initial);
                theta
            }
            BlockKind::Scalar {
                value,
                lower,
                upper,
                ..
            } => vec![ScalarMap::new(*lower, *upper).inverse(*value)],
        })
    }

    /// The scalar's physical value `p` at `theta` (`None` for other kinds).
    pub fn scalar_value(&self, theta: &[f64]) -> Option<f64> {
        match &self.kind {
            BlockKind::Scalar { lower, upper, .. } => {
                Some(ScalarMap::new(*lower, *upper).value(theta[0]).0)
            }
            _ => None,
        }
    }

    /// The state-space data at `theta`.
    pub fn realise(&self, theta: &[f64], margin: f64) -> BlockMatrices {
        self.realise_with_derivatives(theta, margin, false).0
    }

    /// The state-space data at `theta` and, if `derivatives`, `∂(A, B, C, D)/∂θ_k` for
    /// every parameter `k` (empty otherwise).
    pub fn realise_with_derivatives(
        &self,
        theta: &[f64],
        margin: f64,
        derivatives: bool,
    ) -> (BlockMatrices, Vec<BlockMatrices>) {
        assert_eq!(
            theta.len(),
            self.nparams(),
            "parameter slice of the block's length"
        );
        match &self.kind {
            BlockKind::TransferFunction { stable, .. } => {
                let n = self.nstates();
                let num = &theta[..=n];
                let (den, dden_deta) = if *stable {
                    stable_denominator(&theta[n + 1..], margin)
                } else {
                    let mut den = vec![1.0];
                    den.extend_from_slice(&theta[n + 1..]);
                    let mut d = vec![vec![0.0; n + 1]; n];
                    for (k, row) in d.iter_mut().enumerate() {
                        row[k + 1] = 1.0;
                    }
                    (den, d)
                };
                let (m, dnum, dcoef) = companion(num, &den);
                if !derivatives {
                    return (m, Vec::new());
                }
                let mut ds = dnum;
                for dd in &dden_deta {
                    let mut acc = BlockMatrices::zeros(n, 1, 1);
                    for (k, dk) in dcoef.iter().enumerate() {
                        let w = dd[k + 1];
                        if w != 0.0 {
                            acc.a += dk.a.as_ref() * faer::Scale(w);
                            acc.b += dk.b.as_ref() * faer::Scale(w);
                        }
                    }
                    ds.push(acc);
                }
                (m, ds)
            }
            BlockKind::StateSpace { initial, .. } => {
                let (n, ny, nu) = (initial.a.nrows(), initial.d.ncols(), initial.d.nrows());
                let mut m = BlockMatrices::zeros(n, ny, nu);
                let mut k = 0;
                for mat in [&mut m.a, &mut m.b, &mut m.c, &mut m.d] {
                    for i in 0..mat.nrows() {
                        for j in 0..mat.ncols() {
                            mat[(i, j)] = theta[k];
                            k += 1;
                        }
                    }
                }
                if !derivatives {
                    return (m, Vec::new());
                }
                let mut ds = Vec::with_capacity(k);
                for which in 0..4 {
                    let (r, c) = match which {
                        0 => (n, n),
                        1 => (n, ny),
                        2 => (nu, n),
                        _ => (nu, ny),
                    };
                    for i in 0..r {
                        for j in 0..c {
                            let mut dk = BlockMatrices::zeros(n, ny, nu);
                            [&mut dk.a, &mut dk.b, &mut dk.c, &mut dk.d][which][(i, j)] = 1.0;
                            ds.push(dk);
                        }
                    }
                }
                (m, ds)
            }
            BlockKind::StaticGain { initial } => {
                let (nu, ny) = (initial.nrows(), initial.ncols());
                let mut m = BlockMatrices::zeros(0, ny, nu);
                for i in 0..nu {
                    for j in 0..ny {
                        m.d[(i, j)] = theta[i * ny + j];
                    }
                }
                if !derivatives {
                    return (m, Vec::new());
                }
                let ds = (0..nu * ny)
                    .map(|k| {
                        let mut dk = BlockMatrices::zeros(0, ny, nu);
                        dk.d[(k / ny, k % ny)] = 1.0;
                        dk
                    })
                    .collect();
                (m, ds)
            }
            BlockKind::Scalar {
                lower,
                upper,
                repeat,
                reciprocal,
                gain,
                offset,
                ..
            } => {
                let (p, dp) = ScalarMap::new(*lower, *upper).value(theta[0]);
                let (v, dv) = if *reciprocal {
                    (1.0 / p, -dp / (p * p))
                } else {
                    (p, dp)
                };
                let (v, dv) = (gain * v + offset, gain * dv);
                let r = *repeat;
                let mut m = BlockMatrices::zeros(0, r, r);
                let mut dm = BlockMatrices::zeros(0, r, r);
                for i in 0..r {
                    m.d[(i, i)] = v;
                    dm.d[(i, i)] = dv;
                }
                (m, if derivatives { vec![dm] } else { Vec::new() })
            }
        }
    }

    /// The gradient `∂φ/∂θ` of a scalar function `φ` of the block's data from its
    /// gradient `grad = ∂φ/∂(A, B, C, D)` (the chain rule through the parametrisation).
    pub fn pullback(&self, theta: &[f64], margin: f64, grad: &BlockMatrices) -> Vec<f64> {
        match &self.kind {
            BlockKind::StateSpace { .. } | BlockKind::StaticGain { .. } => {
                let mut g = Vec::with_capacity(self.nparams());
                for m in [&grad.a, &grad.b, &grad.c, &grad.d] {
                    push_row_major(&mut g, m);
                }
                g
            }
            _ => {
                let (_, ds) = self.realise_with_derivatives(theta, margin, true);
                ds.iter().map(|d| grad.inner(d)).collect()
            }
        }
    }
}

fn push_row_major(v: &mut Vec<f64>, m: &Mat<f64>) {
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            v.push(m[(i, j)]);
        }
    }
}

/// The coefficients without leading zeros.
fn trim(c: &[f64]) -> &[f64] {
    let k = c.iter().position(|&x| x != 0.0).unwrap_or(c.len());
    &c[k..]
}
