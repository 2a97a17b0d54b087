//! Transfer functions: [`Polynomial`] (descending powers of `s`), SISO
//! [`TransferFunction`], MIMO [`TransferMatrix`], their conversion to a well-conditioned
//! [`StateSpace`] realisation, and Padé approximants of a pure delay ([`pade`]).
//!
//! Conventions: continuous time, `s` in rad/s, delays in seconds. A transfer function is
//! only checked for properness when it is realised ([`LtiError::Improper`]).

mod pade;
mod polynomial;
mod realize;

use faer::{Mat, c64};

pub use pade::{pade, pade_coefficients, pade_state_space};
pub use polynomial::Polynomial;

use crate::{LtiError, StateSpace};

/// A SISO transfer function `num(s) / den(s)`, with a non-zero denominator and finite
/// coefficients. Numerator and denominator are kept as given (no cancellation, no
/// normalisation) until realisation.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferFunction {
    num: Polynomial,
    den: Polynomial,
}

impl TransferFunction {
    /// `num / den`. Fails with [`LtiError::InvalidArgument`] on a zero denominator and
    /// [`LtiError::NonFinite`] on a NaN or infinite coefficient. Improper functions are
    /// accepted here (they can be multiplied by strictly proper ones) and rejected by
    /// [`TransferFunction::to_state_space`].
    pub fn new(num: Polynomial, den: Polynomial) -> Result<Self, LtiError> {
        if !num.is_finite() {
            return Err(LtiError::NonFinite {
                context: "transfer function numerator".into(),
            });
        }
        if !den.is_finite() {
            return Err(LtiError::NonFinite {
                context: "transfer function denominator".into(),
            });
        }
        if den.is_zero() {
            return Err(LtiError::InvalidArgument(
                "transfer function with a zero denominator".into(),
            ));
        }
        Ok(Self { num, den })
    }

    /// `num / den` from coefficient slices in descending powers of `s`.
    pub fn from_coeffs(num: &[f64], den: &[f64]) -> Result<Self, LtiError> {
        Self::new(Polynomial::new(num), Polynomial::new(den))
    }

    /// The constant transfer function `k`.
    pub fn gain(k: f64) -> Result<Self, LtiError> {
        Self::new(Polynomial::constant(k), Polynomial::constant(1.0))
    }

    /// The numerator.
    pub fn num(&self) -> &Polynomial {
        &self.num
    }

    /// The denominator (never zero).
    pub fn den(&self) -> &Polynomial {
        &self.den
    }

    /// Whether `deg num ≤ deg den` (a zero numerator is proper).
    pub fn is_proper(&self) -> bool {
        self.num.degree().unwrap_or(0) <= self.den.degree().unwrap_or(0)
    }

    /// `num(s) / den(s)` by Horner's rule. Fails with [`LtiError::Singular`] at a root of the
    /// denominator (or where the quotient overflows).
    pub fn eval(&self, s: c64) -> Result<c64, LtiError> {
        let v = self.num.eval(s) / self.den.eval(s);
        if v.re.is_finite() && v.im.is_finite() {
            Ok(v)
        } else {
            Err(LtiError::Singular {
                context: "transfer function evaluation".into(),
                detail: format!("s = {s} is (numerically) a pole"),
            })
        }
    }

    /// A realisation: monic denominator, observable companion form, power-of-two diagonal
    /// balancing (see the module `realize`). Its order is `deg den` (no cancellation of
    /// common factors). Names are the defaults `u1`, `y1`, `x1..xn`.
    pub fn to_state_space(&self) -> Result<StateSpace, LtiError> {
        let (a, b, c, d) = realize::realise(&self.num, &self.den, "SISO transfer function")?;
        StateSpace::new(a, b, c, d)
    }
}

impl TryFrom<&TransferFunction> for StateSpace {
    type Error = LtiError;
    fn try_from(tf: &TransferFunction) -> Result<Self, LtiError> {
        tf.to_state_space()
    }
}

impl std::ops::Mul for &TransferFunction {
    type Output = TransferFunction;
    /// The series product (no cancellation).
    fn mul(self, rhs: &TransferFunction) -> TransferFunction {
        TransferFunction {
            num: &self.num * &rhs.num,
            den: &self.den * &rhs.den,
        }
    }
}

impl std::ops::Add for &TransferFunction {
    type Output = TransferFunction;
    /// The parallel sum over the product of the denominators (no cancellation).
    fn add(self, rhs: &TransferFunction) -> TransferFunction {
        TransferFunction {
            num: &(&self.num * &rhs.den) + &(&rhs.num * &self.den),
            den: &self.den * &rhs.den,
        }
    }
}

impl std::ops::Neg for &TransferFunction {
    type Output = TransferFunction;
    fn neg(self) -> TransferFunction {
        TransferFunction {
            num: -&self.num,
            den: self.den.clone(),
        }
    }
}

impl std::ops::Sub for &TransferFunction {
    type Output = TransferFunction;
    fn sub(self, rhs: &TransferFunction) -> TransferFunction {
        self + &(-rhs)
    }
}

/// A MIMO transfer matrix: `p × m` SISO entries (`G[i][j]` from input `j` to output `i`),
/// with optional input and output names.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferMatrix {
    /// Row-major entries.
    entries: Vec<TransferFunction>,
    nrows: usize,
    ncols: usize,
    inputs: Option<Vec<String>>,
    outputs: Option<Vec<String>>,
}

impl TransferMatrix {
    /// From rows of entries; ragged rows give [`LtiError::DimensionMismatch`].
    pub fn new(rows: Vec<Vec<TransferFunction>>) -> Result<Self, LtiError> {
        let nrows = rows.len();
        let ncols = rows.first().map_or(0, Vec::len);
        for (i, r) in rows.iter().enumerate() {
            if r.len() != ncols {
                return Err(LtiError::DimensionMismatch {
                    context: format!("transfer matrix row {i}"),
                    expected: format!("{ncols} entries"),
                    found: format!("{}", r.len()),
                });
            }
        }
        Ok(Self {
            entries: rows.into_iter().flatten().collect(),
            nrows,
            ncols,
            inputs: None,
            outputs: None,
        })
    }

    /// A `1 × 1` matrix.
    pub fn siso(tf: TransferFunction) -> Self {
        Self {
            entries: vec![tf],
            nrows: 1,
            ncols: 1,
            inputs: None,
            outputs: None,
        }
    }

    /// Names the inputs (one per column).
    pub fn with_inputs<S: Into<String>>(
        mut self,
        names: impl IntoIterator<Item = S>,
    ) -> Result<Self, LtiError> {
        self.inputs = Some(check_names(
            names,
            self.ncols,
            "transfer matrix input names",
        )?);
        Ok(self)
    }

    /// Names the outputs (one per row).
    pub fn with_outputs<S: Into<String>>(
        mut self,
        names: impl IntoIterator<Item = S>,
    ) -> Result<Self, LtiError> {
        self.outputs = Some(check_names(
            names,
            self.nrows,
            "transfer matrix output names",
        )?);
        Ok(self)
    }

    /// Number of outputs `p` (rows).
    pub fn noutputs(&self) -> usize {
        self.nrows
    }

    /// Number of inputs `m` (columns).
    pub fn ninputs(&self) -> usize {
        self.ncols
    }

    /// The entry from input `j` to output `i`; `None` out of range.
    pub fn get(&self, i: usize, j: usize) -> Option<&TransferFunction> {
        (i < self.nrows && j < self.ncols).then(|| &self.entries[i * self.ncols + j])
    }

    /// The input names, if set.
    pub fn inputs(&self) -> Option<&[String]> {
        self.inputs.as_deref()
    }

    /// The output names, if set.
    pub fn outputs(&self) -> Option<&[String]> {
        self.outputs.as_deref()
    }

    /// `G(s)` entry by entry.
    pub fn eval(&self, s: c64) -> Result<Mat<c64>, LtiError> {
        let mut g = Mat::<c64>::zeros(self.nrows, self.ncols);
        for i in 0..self.nrows {
            for j in 0..self.ncols {
                g[(i, j)] = self.entries[i * self.ncols + j].eval(s)?;
            }
        }
        Ok(g)
    }

    /// A realisation obtained by realising every entry ([`TransferFunction::to_state_space`])
    /// and stacking: `A` block diagonal over the entries (row-major order), entry `(i, j)`'s
    /// `B` block in column `j`, its `C` block in row `i`. The order is the sum of the entry
    /// orders: NOT minimal in general (entries sharing poles are not merged); reduce it
    /// afterwards if needed. Names come from the matrix when set, else the defaults.
    pub fn to_state_space(&self) -> Result<StateSpace, LtiError> {
        let (p, m) = (self.nrows, self.ncols);
        let mut parts = Vec::with_capacity(self.entries.len());
        for (k, e) in self.entries.iter().enumerate() {
            let ctx = format!("transfer matrix entry ({}, {})", k / m, k % m);
            parts.push(realize::realise(e.num(), e.den(), &ctx)?);
        }
        let n: usize = parts.iter().map(|q| q.0.nrows()).sum();
        let mut a = Mat::<f64>::zeros(n, n);
        let mut b = Mat::<f64>::zeros(n, m);
        let mut c = Mat::<f64>::zeros(p, n);
        let mut d = Mat::<f64>::zeros(p, m);
        let mut off = 0;
        for (k, (ak, bk, ck, dk)) in parts.iter().enumerate() {
            let (i, j) = (k / m, k % m);
            let nk = ak.nrows();
            a.as_mut().submatrix_mut(off, off, nk, nk).copy_from(ak);
            b.as_mut().submatrix_mut(off, j, nk, 1).copy_from(bk);
            c.as_mut().submatrix_mut(i, off, 1, nk).copy_from(ck);
            d[(i, j)] = dk[(0, 0)];
            off += nk;
        }
        let mut ss = StateSpace::new(a, b, c, d)?;
        if let Some(names) = &self.inputs {
            ss = ss.with_inputs(names.iter().cloned())?;
        }
        if let Some(names) = &self.outputs {
            ss = ss.with_outputs(names.iter().cloned())?;
        }
        Ok(ss)
    }
}

impl TryFrom<&TransferMatrix> for StateSpace {
    type Error = LtiError;
    fn try_from(tm: &TransferMatrix) -> Result<Self, LtiError> {
        tm.to_state_space()
    }
}

fn check_names<S: Into<String>>(
    names: impl IntoIterator<Item = S>,
    expected: usize,
    context: &str,
) -> Result<Vec<String>, LtiError> {
    let names: Vec<String> = names.into_iter().map(Into::into).collect();
    if names.len() != expected {
        return Err(LtiError::DimensionMismatch {
            context: context.to_string(),
            expected: format!("{expected} names"),
            found: format!("{}", names.len()),
        });
    }
    Ok(names)
}

#[cfg(test)]
mod tests;
