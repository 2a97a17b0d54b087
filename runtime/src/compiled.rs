//! Run-time support of models compiled to Rust (`skychain-compiler`'s codegen, the
//! `skychain-generated` crate): the static metadata types a generated module fills in
//! ([`ParameterInfo`], [`TfInfo`], [`TunableInfo`], [`RequirementInfo`]), constant sparse
//! matrices ([`SparseMatrix`]) and the two run-time steps every generated module shares —
//! the uncertain system from its constant LFT matrices ([`lft_system`]) and the state-space
//! plant from the second-order matrices ([`SecondOrderMatrices::to_state_space`]) — and the
//! whole generalized plant from its constants ([`PlantMatrices`], [`plant_system`]).
//!
//! Generated code evaluates the entries of `M, C, K, B, Cq, Cv` as straight-line arithmetic
//! and calls into this module for everything that is the same for every model, so that a
//! generated module stays small.

use faer::Mat;

use crate::plant::{GeneralizedPlant, Requirement, SignalGroup, Tunable, TunableKind};
use crate::uncertain::{UncertainParameter, UncertainSystem};
use crate::{LtiError, StateSpace};

/// Metadata of one uncertain parameter (SI units, radians for angles), in δ order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParameterInfo {
    /// Name as declared in the model.
    pub name: &'static str,
    /// SI unit for display (`""` for dimensionless).
    pub unit: &'static str,
    /// Value at δ = 0.
    pub nominal: f64,
    /// Value at δ = −1.
    pub lower: f64,
    /// Value at δ = +1.
    pub upper: f64,
    /// Realised through `t = tan(θ/2)`.
    pub angle: bool,
    /// Repetitions `r_i` of the parameter in the realised Δ block.
    pub repetitions: usize,
}

impl ParameterInfo {
    /// The runtime description (the maps δ ↔ physical value live there).
    pub fn uncertain(&self) -> UncertainParameter {
        UncertainParameter {
            name: self.name.into(),
            unit: self.unit.into(),
            nominal: self.nominal,
            lower: self.lower,
            upper: self.upper,
            angle: self.angle,
        }
    }
}

/// A constant matrix stored by its nonzero entries `(row, column, value)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SparseMatrix {
    pub nrows: usize,
    pub ncols: usize,
    pub entries: &'static [(usize, usize, f64)],
}

impl SparseMatrix {
    /// The dense matrix.
    pub fn to_mat(&self) -> Mat<f64> {
        let mut m = Mat::zeros(self.nrows, self.ncols);
        for &(i, j, v) in self.entries {
            m[(i, j)] = v;
        }
        m
    }
}

/// The constant interconnection `M(s)` of an uncertain system and its signal names
/// (Δ channels first, as [`UncertainSystem`] wants them).
#[derive(Debug, Clone, Copy)]
pub struct LftMatrices {
    pub a: SparseMatrix,
    pub b: SparseMatrix,
    pub c: SparseMatrix,
    pub d: SparseMatrix,
    pub inputs: &'static [&'static str],
    pub outputs: &'static [&'static str],
    pub states: &'static [&'static str],
    /// Parameter (δ index) of each Δ channel.
    pub channels: &'static [usize],
}

/// `F_u(M, Δ)` from constant matrices and parameter metadata.
pub fn lft_system(
    lft: &LftMatrices,
    parameters: &[ParameterInfo],
) -> Result<UncertainSystem, LtiError> {
    let m = StateSpace::new(
        lft.a.to_mat(),
        lft.b.to_mat(),
        lft.c.to_mat(),
        lft.d.to_mat(),
    )?
    .with_inputs(lft.inputs.iter().copied())?
    .with_outputs(lft.outputs.iter().copied())?
    .with_states(lft.states.iter().copied())?;
    UncertainSystem::new(
        m,
        parameters.iter().map(ParameterInfo::uncertain).collect(),
        lft.channels.to_vec(),
    )
}

/// Names of a second-order model's coordinates `q`, inputs `u` and outputs `y`; the states
/// are `[q; q̇]`, named `q` and `d(q)`.
#[derive(Debug, Clone, Copy)]
pub struct SecondOrderNames {
    pub coordinates: &'static [&'static str],
    pub inputs: &'static [&'static str],
    pub outputs: &'static [&'static str],
}

/// `M q̈ + C q̇ + K q = B u`, `y = Cq q + Cv q̇` at one parameter point.
#[derive(Debug, Clone, PartialEq)]
pub struct SecondOrderMatrices {
    /// `M`, `n × n`.
    pub mass: Mat<f64>,
    /// `C`, `n × n`.
    pub damping: Mat<f64>,
    /// `K`, `n × n`.
    pub stiffness: Mat<f64>,
    /// `B`, `n × m`.
    pub input: Mat<f64>,
    /// `Cq`, `p × n`.
    pub output_position: Mat<f64>,
    /// `Cv`, `p × n`.
    pub output_rate: Mat<f64>,
}

impl SecondOrderMatrices {
    /// All zero, for `n` coordinates, `m` inputs and `p` outputs.
    pub fn zeros(n: usize, m: usize, p: usize) -> Self {
        Self {
            mass: Mat::zeros(n, n),
            damping: Mat::zeros(n, n),
            stiffness: Mat::zeros(n, n),
            input: Mat::zeros(n, m),
            output_position: Mat::zeros(p, n),
            output_rate: Mat::zeros(p, n),
        }
    }

    /// `ẋ = A x + B u`, `y = C x`, `x = [q; q̇]`: `A = [[0, I], [−M⁻¹K, −M⁻¹C]]`,
    /// `B = [0; M⁻¹B]`, `C = [Cq, Cv]` — one partial-pivoting LU solve of `M` against
    /// `[−K, −C, B]`. Fails with [`LtiError::Singular`] when `M` is singular and with
    /// [`LtiError::DimensionMismatch`] when `names` do not fit the matrices.
    pub fn to_state_space(&self, names: &SecondOrderNames) -> Result<StateSpace, LtiError> {
        self.to_state_space_named(names.coordinates, names.inputs, names.outputs)
    }

    /// [`Self::to_state_space`] with names from anywhere (the compiler's in-process path).
    pub fn to_state_space_named(
        &self,
        coordinates: &[&str],
        inputs: &[&str],
        outputs: &[&str],
    ) -> Result<StateSpace, LtiError> {
        use faer::linalg::solvers::Solve;
        let n = self.mass.nrows();
        let m = self.input.ncols();
        let p = self.output_position.nrows();
        if coordinates.len() != n {
            return Err(LtiError::DimensionMismatch {
                context: "second-order model: coordinate names".into(),
                expected: format!("{n}"),
                found: format!("{}", coordinates.len()),
            });
        }
        let rhs = Mat::from_fn(n, 2 * n + m, |i, j| {
            if j < n {
                -self.stiffness[(i, j)]
            } else if j < 2 * n {
                -self.damping[(i, j - n)]
            } else {
                self.input[(i, j - 2 * n)]
            }
        });
        let sol = self.mass.partial_piv_lu().solve(&rhs);
        if sol
            .col_iter()
            .flat_map(|c| c.iter().copied())
            .any(|x| !x.is_finite())
        {
            return Err(LtiError::Singular {
                context: "mass matrix".into(),
                detail: "M is singular at this parameter point".into(),
            });
        }
        let a = Mat::from_fn(2 * n, 2 * n, |i, j| {
            if i < n {
                f64::from(u8::from(j == i + n))
            } else {
                sol[(i - n, j)]
            }
        });
        let b = Mat::from_fn(
            2 * n,
            m,
            |i, j| if i < n { 0.0 } else { sol[(i - n, 2 * n + j)] },
        );
        let c = Mat::from_fn(p, 2 * n, |i, j| {
            if j < n {
                self.output_position[(i, j)]
            } else {
                self.output_rate[(i, j - n)]
            }
        });
        let states = coordinates
            .iter()
            .map(|q| (*q).to_string())
            .chain(coordinates.iter().map(|q| format!("d({q})")));
        StateSpace::new(a, b, c, Mat::zeros(p, m))?
            .with_inputs(inputs.iter().copied())?
            .with_outputs(outputs.iter().copied())?
            .with_states(states)
    }
}

/// One scalar entry of a transfer function at the nominal parameter values: `num(s)/den(s)`,
/// coefficients in descending powers of `s` (as [`crate::tf::Polynomial`]), not simplified.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TfEntry {
    pub num: &'static [f64],
    pub den: &'static [f64],
}

/// A `tf` (or `tunable tf`) of the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TfInfo {
    pub name: &'static str,
    pub rows: usize,
    pub cols: usize,
    /// `Some((order, stable))` for a `tunable tf`; its coefficients are the initial values.
    pub tunable: Option<(u32, bool)>,
    /// The definition as written in the IR's text form.
    pub expression: &'static str,
    /// Row-major entries at the nominal parameter values (delays by their Padé
    /// approximation); `None` when the definition is not rational in `s`.
    pub entries: Option<&'static [TfEntry]>,
}

/// A tunable scalar (`tunable x = … in [lo, hi]`), SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TunableInfo {
    pub name: &'static str,
    pub unit: &'static str,
    pub initial: f64,
    pub lower: f64,
    pub upper: f64,
}

/// `‖inputs → weight · output‖∞`: minimised when `objective`, else bounded by `bound`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RequirementInfo {
    pub name: &'static str,
    pub objective: bool,
    pub inputs: &'static [&'static str],
    /// The port or signal measured.
    pub output: &'static str,
    /// The weighting `tf`, by name.
    pub weight: Option<&'static str>,
    pub bound: Option<f64>,
    /// `<` rather than `<=`.
    pub strict: bool,
}

/// A named group of contiguous channels of a generalized plant (see
/// [`crate::plant::SignalGroup`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignalGroupInfo {
    pub name: &'static str,
    pub start: usize,
    pub len: usize,
}

/// What a tunable element of a generalized plant is (see [`crate::plant::TunableKind`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlantTunableKind {
    /// A real scalar, SI units: `p = initial · (1 + v)` within `[lower, upper]`.
    Scalar {
        initial: f64,
        value: f64,
        lower: f64,
        upper: f64,
    },
    /// A SISO transfer function of fixed `order`, coefficients in descending powers of `s`.
    Tf {
        order: usize,
        num: &'static [f64],
        den: &'static [f64],
        stable: bool,
    },
}

/// A tunable element of a generalized plant and the copies `repeats` of its block.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantTunableInfo {
    pub name: &'static str,
    pub kind: PlantTunableKind,
    pub repeats: usize,
}

/// A requirement of a generalized plant, by channel indices (see
/// [`crate::plant::Requirement`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantRequirementInfo {
    pub name: &'static str,
    pub objective: bool,
    pub bound: Option<f64>,
    pub inputs: &'static [usize],
    pub outputs: &'static [usize],
}

/// A model's whole generalized plant as constants: the interconnection `M` (Δ channels
/// first, then exogenous inputs and the tunable block's channels; the partition of
/// [`crate::plant`]) with its own parameter list (the mechanics' and the transfer
/// functions' uncertain parameters, repetitions counted over the whole loop), its signal
/// groups, tunables and requirements.
#[derive(Debug, Clone, Copy)]
pub struct PlantMatrices {
    pub system: LftMatrices,
    pub parameters: &'static [ParameterInfo],
    pub exogenous: &'static [SignalGroupInfo],
    pub regulated: &'static [SignalGroupInfo],
    pub tunables: &'static [PlantTunableInfo],
    pub requirements: &'static [PlantRequirementInfo],
}

/// The [`GeneralizedPlant`] of constant plant matrices: the same value, bit for bit, as the
/// compiler's in-process lowering of the model they were generated from.
pub fn plant_system(plant: &PlantMatrices) -> Result<GeneralizedPlant, LtiError> {
    let groups = |g: &[SignalGroupInfo]| {
        g.iter()
            .map(|g| SignalGroup {
                name: g.name.into(),
                start: g.start,
                len: g.len,
            })
            .collect()
    };
    let tunables = plant
        .tunables
        .iter()
        .map(|t| Tunable {
            name: t.name.into(),
            kind: match t.kind {
                PlantTunableKind::Scalar {
                    initial,
                    value,
                    lower,
                    upper,
                } => TunableKind::Scalar {
                    initial,
                    value,
                    lower,
                    upper,
                },
                PlantTunableKind::Tf {
                    order,
                    num,
                    den,
                    stable,
                } => TunableKind::Tf {
                    order,
                    num: num.to_vec(),
                    den: den.to_vec(),
                    stable,
                },
            },
            repeats: t.repeats,
        })
        .collect();
    let requirements = plant
        .requirements
        .iter()
        .map(|r| Requirement {
            name: r.name.into(),
            objective: r.objective,
            bound: r.bound,
            inputs: r.inputs.to_vec(),
            outputs: r.outputs.to_vec(),
        })
        .collect();
    Ok(GeneralizedPlant {
        system: lft_system(&plant.system, plant.parameters)?,
        exogenous: groups(plant.exogenous),
        regulated: groups(plant.regulated),
        tunables,
        requirements,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mass_spring_to_state_space() {
        // 2 q̈ + 0.5 q̇ + 8 q = u, y = q.
        let mut s = SecondOrderMatrices::zeros(1, 1, 1);
        s.mass[(0, 0)] = 2.0;
        s.damping[(0, 0)] = 0.5;
        s.stiffness[(0, 0)] = 8.0;
        s.input[(0, 0)] = 1.0;
        s.output_position[(0, 0)] = 1.0;
        let names = SecondOrderNames {
            coordinates: &["q"],
            inputs: &["u"],
            outputs: &["y"],
        };
        let g = s.to_state_space(&names).unwrap();
        assert_eq!(g.a()[(1, 0)], -4.0);
        assert_eq!(g.a()[(1, 1)], -0.25);
        assert_eq!(g.b()[(1, 0)], 0.5);
        assert_eq!(g.states(), ["q", "d(q)"]);
        s.mass[(0, 0)] = 0.0;
        assert!(s.to_state_space(&names).is_err());
        let bad = SecondOrderNames {
            coordinates: &[],
            ..names
        };
        assert!(s.to_state_space(&bad).is_err());
    }
}
