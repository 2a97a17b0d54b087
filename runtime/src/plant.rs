//! Generalized plants: a model's whole closed loop with its uncertain parameters pulled out
//! above (the upper LFT with Δ) and its tunable elements pulled out below (the lower LFT
//! with the tunable block `K`), the form `lft(Δ, P, K)` that MATLAB's `systune` works on.
//!
//! Partition of the interconnection `M` of [`GeneralizedPlant::system`] (an
//! [`UncertainSystem`], Δ channels first):
//! - inputs: `[w_Δ; exogenous; w_K]`, outputs: `[z_Δ; regulated; z_K]`;
//! - `w_K = K z_K` with `K = diag(k_1 ⊗ I_{r_1}, …)` in [`GeneralizedPlant::tunables`]
//!   order: a tunable scalar `p = initial · (1 + v)` contributes `v I_r` (so `v = 0` is its
//!   initial value), a tunable SISO transfer function `k(s)` contributes `k(s) I_r`;
//! - the regulated outputs hold each requirement's weighted output first, then monitored
//!   signals (declared outputs, gimbal angles and LOS, named signals) for simulation.
//!
//! Requirements select exogenous inputs and regulated outputs by index; the transfer of
//! requirement `i` is `‖F_u(F_l(M, K), Δ)[outputs_i, inputs_i]‖∞`.

use faer::Mat;

use crate::interconnect::{append_all, lft_lower};
use crate::tf::TransferFunction;
use crate::uncertain::UncertainSystem;
use crate::{LtiError, StateSpace};

/// A named group of contiguous channels (a vector signal).
#[derive(Debug, Clone, PartialEq)]
pub struct SignalGroup {
    /// The signal's name in the model (`d`, `gamma1`, `siderostat.los`…).
    pub name: String,
    /// First channel (0-based, within the exogenous inputs or the regulated outputs).
    pub start: usize,
    /// Number of channels.
    pub len: usize,
}

/// What a tunable element is.
#[derive(Debug, Clone, PartialEq)]
pub enum TunableKind {
    /// A real scalar `p = initial · (1 + v)` within `[lower, upper]`; its block is `v I_r`.
    Scalar {
        /// The value the model was written with (the reference of `v`).
        initial: f64,
        /// The current value.
        value: f64,
        lower: f64,
        upper: f64,
    },
    /// A SISO transfer function of fixed `order`; its block is `k(s) I_r`.
    Tf {
        order: usize,
        /// Current numerator and denominator, descending powers of `s`.
        num: Vec<f64>,
        den: Vec<f64>,
        /// Its poles must lie in the open left half-plane.
        stable: bool,
    },
}

/// A tunable element and the number of copies `r` of its block.
#[derive(Debug, Clone, PartialEq)]
pub struct Tunable {
    pub name: String,
    pub kind: TunableKind,
    pub repeats: usize,
}

impl Tunable {
    /// The block `k ⊗ I_r` at the current value; a transfer function's states are named
    /// `NAME.x1`, `NAME.x2`, … over the `r` copies.
    pub fn block(&self) -> Result<StateSpace, LtiError> {
        let single = match &self.kind {
            TunableKind::Scalar { initial, value, .. } => {
                StateSpace::static_gain(Mat::from_fn(1, 1, |_, _| value / initial - 1.0))?
            }
            TunableKind::Tf { num, den, .. } => {
                TransferFunction::from_coeffs(num, den)?.to_state_space()?
            }
        };
        let block = append_all(&vec![single; self.repeats])?;
        let n = block.nstates();
        block.with_states((1..=n).map(|k| format!("{}.x{k}", self.name)))
    }

    /// Sets a tunable transfer function to `num/den` (descending powers of `s`, proper, of
    /// an order at most the tunable's). A lower order is padded to the tunable's by a
    /// cancelling factor `(s + a)^k` on both sides, `a` ten times the largest pole modulus of
    /// `den` (at least 1 rad/s): the transfer function is the one given, and the optimiser
    /// can move the extra pole and zero apart (the start of a 3rd-order tune from a
    /// 2nd-order controller).
    pub fn set_transfer_function(&mut self, num: &[f64], den: &[f64]) -> Result<(), LtiError> {
        let TunableKind::Tf {
            order,
            num: n0,
            den: d0,
            ..
        } = &mut self.kind
        else {
            return Err(LtiError::InvalidArgument(format!(
                "`{}` is a tunable scalar, not a transfer function",
                self.name
            )));
        };
        let trim = |c: &[f64]| -> Vec<f64> {
            let k = c.iter().position(|&x| x != 0.0).unwrap_or(c.len());
            c[k..].to_vec()
        };
        let (num, den) = (trim(num), trim(den));
        if den.is_empty() || den.len() - 1 > *order || num.len() > den.len() {
            return Err(LtiError::InvalidArgument(format!(
                "`{}` of order {order}: a start value must be proper and of order at most {order}",
                self.name
            )));
        }
        let poles = crate::analysis::poles(
            &TransferFunction::from_coeffs(&[1.0], &den)?.to_state_space()?,
        )?;
        let a = 10.0 * poles.iter().map(|z| z.norm()).fold(1.0_f64, f64::max);
        let times = |p: &[f64]| -> Vec<f64> {
            let mut r = vec![0.0; p.len() + 1];
            for (i, &x) in p.iter().enumerate() {
                r[i] += x;
                r[i + 1] += a * x;
            }
            r
        };
        let (mut n, mut d) = (num, den);
        while d.len() < *order + 1 {
            (n, d) = (times(&n), times(&d));
        }
        (*n0, *d0) = (n, d);
        Ok(())
    }
}

/// A requirement on a weighted closed-loop transfer (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Requirement {
    pub name: String,
    /// The objective (minimised) rather than a constraint.
    pub objective: bool,
    /// The bound of a constraint (`None` for the objective).
    pub bound: Option<f64>,
    /// Exogenous input channels.
    pub inputs: Vec<usize>,
    /// Regulated output channels.
    pub outputs: Vec<usize>,
}

/// A model's generalized plant (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct GeneralizedPlant {
    pub system: UncertainSystem,
    pub exogenous: Vec<SignalGroup>,
    pub regulated: Vec<SignalGroup>,
    pub tunables: Vec<Tunable>,
    pub requirements: Vec<Requirement>,
}

impl GeneralizedPlant {
    /// Number of exogenous input channels.
    pub fn nexogenous(&self) -> usize {
        self.exogenous.iter().map(|g| g.len).sum()
    }

    /// Number of regulated output channels.
    pub fn nregulated(&self) -> usize {
        self.regulated.iter().map(|g| g.len).sum()
    }

    /// Number of channels of the tunable block `K`.
    pub fn ntunable(&self) -> usize {
        self.tunables.iter().map(|t| t.repeats).sum()
    }

    /// The tunable block `K` at the current values.
    pub fn tunable_block(&self) -> Result<StateSpace, LtiError> {
        let blocks = self
            .tunables
            .iter()
            .filter(|t| t.repeats > 0)
            .map(Tunable::block)
            .collect::<Result<Vec<_>, _>>()?;
        append_all(&blocks)
    }

    /// The uncertain closed loop `F_l(M, K)` at the current tunable values: Δ channels
    /// first, then exogenous inputs → regulated outputs.
    pub fn closed_loop(&self) -> Result<UncertainSystem, LtiError> {
        let m = self.system.interconnection();
        let closed = if self.ntunable() == 0 {
            m.clone()
        } else {
            lft_lower(m, &self.tunable_block()?)?
        };
        UncertainSystem::new(
            closed,
            self.system.parameters().to_vec(),
            self.system.channels().to_vec(),
        )
    }

    /// The plant with the tunables `fixed` (indices into [`Self::tunables`]) held at their
    /// current values: their blocks are closed into the interconnection (its states
    /// appended after `M`'s) and their `repeats` set to 0, so that only the others remain
    /// tunable. The closed loop is unchanged: `with_fixed(f).closed_loop()` is
    /// `closed_loop()` up to the order of the states.
    pub fn with_fixed(&self, fixed: &[usize]) -> Result<GeneralizedPlant, LtiError> {
        if let Some(&bad) = fixed.iter().find(|&&i| i >= self.tunables.len()) {
            return Err(LtiError::InvalidArgument(format!(
                "with_fixed: tunable {bad} of a plant with {}",
                self.tunables.len()
            )));
        }
        let m = self.system.interconnection();
        let q = self.system.nchannels();
        let (first_in, first_out) = (q + self.nexogenous(), q + self.nregulated());
        let (mut keep_in, mut keep_out): (Vec<usize>, Vec<usize>) =
            ((0..first_in).collect(), (0..first_out).collect());
        let (mut close_in, mut close_out) = (Vec::new(), Vec::new());
        let mut blocks = Vec::new();
        let mut offset = 0;
        for (i, t) in self.tunables.iter().enumerate() {
            let channels = offset..offset + t.repeats;
            offset += t.repeats;
            if fixed.contains(&i) && t.repeats > 0 {
                close_in.extend(channels.clone().map(|c| first_in + c));
                close_out.extend(channels.map(|c| first_out + c));
                blocks.push(t.block()?);
            } else {
                keep_in.extend(channels.clone().map(|c| first_in + c));
                keep_out.extend(channels.map(|c| first_out + c));
            }
        }
        let mut tunables = self.tunables.clone();
        for &i in fixed {
            tunables[i].repeats = 0;
        }
        let system = if blocks.is_empty() {
            self.system.clone()
        } else {
            keep_in.extend(close_in);
            keep_out.extend(close_out);
            let ordered = m.select(&keep_in, &keep_out)?;
            let closed = lft_lower(&ordered, &append_all(&blocks)?)?;
            UncertainSystem::new(
                closed,
                self.system.parameters().to_vec(),
                self.system.channels().to_vec(),
            )?
        };
        Ok(GeneralizedPlant {
            system,
            exogenous: self.exogenous.clone(),
            regulated: self.regulated.clone(),
            tunables,
            requirements: self.requirements.clone(),
        })
    }

    /// The regulated group of this name.
    pub fn regulated_group(&self, name: &str) -> Option<&SignalGroup> {
        self.regulated.iter().find(|g| g.name == name)
    }

    /// The exogenous group of this name.
    pub fn exogenous_group(&self, name: &str) -> Option<&SignalGroup> {
        self.exogenous.iter().find(|g| g.name == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tf(order: usize) -> Tunable {
        Tunable {
            name: "K".into(),
            kind: TunableKind::Tf {
                order,
                num: vec![0.0; order + 1],
                den: {
                    let mut d = vec![0.0; order + 1];
                    d[0] = 1.0;
                    d
                },
                stable: true,
            },
            repeats: 1,
        }
    }

    #[test]
    fn a_lower_order_start_is_padded_with_a_cancelling_pair() {
        let mut k = tf(3);
        // (2 s + 1)/(s² + 3 s + 2): poles −1, −2, so the pad is (s + 20).
        k.set_transfer_function(&[2.0, 1.0], &[1.0, 3.0, 2.0])
            .unwrap();
        let TunableKind::Tf { num, den, .. } = &k.kind else {
            unreachable!()
        };
        assert_eq!(den, &vec![1.0, 23.0, 62.0, 40.0]);
        assert_eq!(num, &vec![2.0, 41.0, 20.0]);
        let g = k.block().unwrap();
        assert_eq!(g.nstates(), 3);
        for w in [0.1, 1.0, 30.0] {
            let s = faer::c64::new(0.0, w);
            let expect = (s * 2.0 + 1.0) / (s * s + s * 3.0 + 2.0);
            let v = g.eval(s).unwrap()[(0, 0)];
            assert!((v - expect).norm() < 1e-12 * expect.norm(), "ω = {w}");
        }
        // Same order: set as given.
        let mut k2 = tf(2);
        k2.set_transfer_function(&[2.0, 1.0], &[1.0, 3.0, 2.0])
            .unwrap();
        assert!(matches!(&k2.kind, TunableKind::Tf { den, .. } if den == &vec![1.0, 3.0, 2.0]));
        // Too high an order, improper, a scalar.
        assert!(
            tf(1)
                .set_transfer_function(&[1.0], &[1.0, 3.0, 2.0])
                .is_err()
        );
        assert!(
            tf(3)
                .set_transfer_function(&[1.0, 0.0, 0.0], &[1.0, 1.0])
                .is_err()
        );
        let mut scalar = Tunable {
            name: "t".into(),
            kind: TunableKind::Scalar {
                initial: 1.0,
                value: 1.0,
                lower: 0.5,
                upper: 2.0,
            },
            repeats: 1,
        };
        assert!(scalar.set_transfer_function(&[1.0], &[1.0, 1.0]).is_err());
    }
}
