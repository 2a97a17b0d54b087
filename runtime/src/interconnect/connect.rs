//! Interconnection by signal names ([`connect`]), like MATLAB `connect` and python-control
//! `interconnect`: one block-diagonal append of every system and summing junction, closed
//! by one static interconnection matrix through one lower LFT.

use std::collections::HashMap;

use faer::Mat;

use super::{append_all, lft_lower};
use crate::{LtiError, StateSpace};

/// A scalar summing junction `output = Σ gain · term`, e.g.
/// `Sum::new("e", &[("r", 1.0), ("y", -1.0)])` is `e = r − y`.
#[derive(Debug, Clone, PartialEq)]
pub struct Sum {
    /// The name of the signal the junction drives.
    pub output: String,
    /// The summed signals and their gains.
    pub terms: Vec<(String, f64)>,
}

impl Sum {
    /// `output = Σ gain · name` over `terms`.
    pub fn new(output: impl Into<String>, terms: &[(&str, f64)]) -> Self {
        Self {
            output: output.into(),
            terms: terms.iter().map(|(n, g)| ((*n).to_string(), *g)).collect(),
        }
    }

    /// A vector junction `outputs = Σ gain · names`, element by element: one scalar [`Sum`]
    /// per output. Every name list must have the length of `outputs`
    /// ([`LtiError::DimensionMismatch`] otherwise).
    pub fn vector(outputs: &[&str], terms: &[(&[&str], f64)]) -> Result<Vec<Sum>, LtiError> {
        for (t, (names, _)) in terms.iter().enumerate() {
            if names.len() != outputs.len() {
                return Err(LtiError::DimensionMismatch {
                    context: format!("vector sum term {t}"),
                    expected: format!("{} signals (as the outputs)", outputs.len()),
                    found: format!("{}", names.len()),
                });
            }
        }
        Ok(outputs
            .iter()
            .enumerate()
            .map(|(i, out)| Sum {
                output: (*out).to_string(),
                terms: terms
                    .iter()
                    .map(|(names, g)| (names[i].to_string(), *g))
                    .collect(),
            })
            .collect())
    }

    fn to_system(&self) -> Result<StateSpace, LtiError> {
        let k = self.terms.len();
        StateSpace::static_gain(Mat::from_fn(1, k, |_, j| self.terms[j].1))?
            .with_inputs(self.terms.iter().map(|(n, _)| n.clone()))?
            .with_outputs([self.output.clone()])
    }
}

/// Connects `systems` and `sums` by signal names and returns the system from the external
/// `inputs` to the selected `outputs` (both lists of signal names, so vector signals are
/// name lists).
///
/// Rules:
/// - every output of a system or a sum is a signal of that name; a name driven twice, or
///   driven and also listed in `inputs`, is [`LtiError::DuplicateSignal`] (as is a name
///   repeated in `inputs`);
/// - every input of a system or a term of a sum reads the signal of its name, which must
///   be driven by some output or be an external input, else [`LtiError::UnknownSignal`];
/// - each requested output must be a signal or an external input, and each external input
///   must be read by something, else [`LtiError::UnknownSignal`];
/// - a singular algebraic loop is [`LtiError::IllPosed`] naming the signals on it.
///
/// Construction: `G = diag(systems…, sums…)` with inputs `v` and outputs `y` (all signals),
/// and the static `M: [w; y] → [z; v]`, `z = F y + J w`, `v = H y + E w` with 0/1 entries;
/// the result is `F_l(M, G)` — one star product. Result inputs are named `inputs`, outputs
/// `outputs`, states are those of `systems` in order.
pub fn connect(
    systems: &[StateSpace],
    sums: &[Sum],
    inputs: &[&str],
    outputs: &[&str],
) -> Result<StateSpace, LtiError> {
    let mut blocks: Vec<StateSpace> = systems.to_vec();
    for s in sums {
        blocks.push(s.to_system()?);
    }
    let block_label = |b: usize| {
        if b < systems.len() {
            format!("system {b}")
        } else {
            format!("sum `{}`", sums[b - systems.len()].output)
        }
    };
    // Signals: block outputs, in append order.
    let mut driver: HashMap<&str, (usize, usize)> = HashMap::new();
    let mut signals: Vec<String> = Vec::new();
    for (b, blk) in blocks.iter().enumerate() {
        for name in blk.outputs() {
            if let Some(&(b0, _)) = driver.get(name.as_str()) {
                return Err(LtiError::DuplicateSignal {
                    name: name.clone(),
                    context: format!(
                        "connect: driven by {} and {}",
                        block_label(b0),
                        block_label(b)
                    ),
                });
            }
            driver.insert(name.as_str(), (b, signals.len()));
            signals.push(name.clone());
        }
    }
    let mut external: HashMap<&str, usize> = HashMap::new();
    for (r, &name) in inputs.iter().enumerate() {
        if external.insert(name, r).is_some() {
            return Err(LtiError::DuplicateSignal {
                name: name.to_string(),
                context: "connect: external inputs".into(),
            });
        }
        if let Some(&(b, _)) = driver.get(name) {
            return Err(LtiError::DuplicateSignal {
                name: name.to_string(),
                context: format!("connect: external input also driven by {}", block_label(b)),
            });
        }
    }

    let big = append_all(&blocks)?;
    let (nw, ny, nz, nv) = (inputs.len(), signals.len(), outputs.len(), big.ninputs());
    // D of M: rows [z; v], columns [w; y].
    let mut d = Mat::<f64>::zeros(nz + nv, nw + ny);
    let mut used = vec![false; nw];
    let mut wire = |row: usize, name: &str, context: &dyn Fn() -> String| -> Result<(), LtiError> {
        if let Some(&(_, q)) = driver.get(name) {
            d[(row, nw + q)] = 1.0;
        } else if let Some(&r) = external.get(name) {
            d[(row, r)] = 1.0;
            used[r] = true;
        } else {
            return Err(LtiError::UnknownSignal {
                name: name.to_string(),
                context: context(),
            });
        }
        Ok(())
    };
    for (i, &name) in outputs.iter().enumerate() {
        wire(i, name, &|| format!("connect: requested output {i}"))?;
    }
    let mut row = nz;
    for (b, blk) in blocks.iter().enumerate() {
        for (j, name) in blk.inputs().iter().enumerate() {
            wire(row, name, &|| {
                format!("connect: input {j} of {}", block_label(b))
            })?;
            row += 1;
        }
    }
    if let Some(r) = used.iter().position(|u| !u) {
        return Err(LtiError::UnknownSignal {
            name: inputs[r].to_string(),
            context: "connect: external input read by no system, sum or output".into(),
        });
    }
    let m_inputs = inputs
        .iter()
        .map(|s| s.to_string())
        .chain(signals.iter().cloned());
    let m_outputs = outputs
        .iter()
        .map(|s| s.to_string())
        .chain(big.inputs().iter().cloned());
    let m = StateSpace::static_gain(d)?
        .with_inputs(m_inputs)?
        .with_outputs(m_outputs)?;
    lft_lower(&m, &big)
}
