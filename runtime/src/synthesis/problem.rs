//! [`TuningProblem`]: the plants (scenarios), the tunable blocks and the requirements of a
//! structured H∞ synthesis, checked for consistency, and the map from the stacked
//! parameter vector to the blocks and closed loops.
//!
//! Plant/channel convention (see also `closed_loop.rs`): every scenario `P_j` has the same
//! inputs `[w; u]` and outputs `[z; y]`, where `u` (its LAST `Σ nuᵢ` inputs) are the block
//! outputs and `y` (its LAST `Σ nyᵢ` outputs) the block inputs, stacked in block order;
//! `K = blockdiag(blocks)` closes them as `lft_lower(P_j, K)`. A [`Requirement`] selects
//! indices into `w` (inputs) and `z` (outputs) of that closed loop. The parameter vector
//! `θ` stacks the blocks' parameters in block order (see [`super::tunable`]).

use faer::Mat;

use super::SynthesisError;
use super::closed_loop::{ClosedLoop, PartitionedPlant, assemble, block_offsets};
use super::tunable::{BlockMatrices, TunableBlock};
use crate::StateSpace;

/// Whether a requirement is minimised or constrained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RequirementKind {
    /// Minimise the largest soft requirement (over requirements and scenarios).
    Soft,
    /// Keep `‖T‖∞ ≤ 1` in every scenario.
    Hard,
}

/// A weighted H∞ gain requirement on the closed loop from `inputs` (indices into `w`) to
/// `outputs` (indices into `z`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Requirement {
    /// Name, for reports.
    pub name: String,
    /// Selected exogenous inputs.
    pub inputs: Vec<usize>,
    /// Selected regulated outputs.
    pub outputs: Vec<usize>,
    /// Soft or hard.
    pub kind: RequirementKind,
}

impl Requirement {
    /// A soft requirement.
    pub fn soft(name: impl Into<String>, inputs: Vec<usize>, outputs: Vec<usize>) -> Self {
        Self {
            name: name.into(),
            inputs,
            outputs,
            kind: RequirementKind::Soft,
        }
    }

    /// A hard requirement (`≤ 1`).
    pub fn hard(name: impl Into<String>, inputs: Vec<usize>, outputs: Vec<usize>) -> Self {
        Self {
            name: name.into(),
            inputs,
            outputs,
            kind: RequirementKind::Hard,
        }
    }
}

/// The default bound on the closed-loop spectral radius, rad/s: systune's `MaxRadius`
/// (1e8). Without it a descent step can reach a controller with a pole at 1e42 rad/s, a
/// closed loop whose eigenvalues and norms no longer mean anything (every eigenvalue below
/// `1e-9 · 1e42` then looks like a hidden zero mode).
pub const DEFAULT_MAX_RADIUS: f64 = 1e8;

/// A structured H∞ tuning problem (see the module documentation).
#[derive(Debug, Clone)]
pub struct TuningProblem {
    scenarios: Vec<StateSpace>,
    plants: Vec<PartitionedPlant>,
    blocks: Vec<TunableBlock>,
    requirements: Vec<Requirement>,
    min_decay: f64,
    max_radius: f64,
    controller_margin: f64,
    hidden_zero_modes: bool,
    nu: usize,
    ny: usize,
    /// The last evaluated point's norms (`objective.rs`); empty in a copy.
    pub(super) memo: super::objective::NormMemo,
}

impl TuningProblem {
    /// Builds and checks a problem. Defaults: closed-loop decay rate `0` (every closed-loop
    /// pole in `Re s < 0`), closed-loop spectral radius below [`DEFAULT_MAX_RADIUS`],
    /// controller stability margin `0`.
    pub fn new(
        scenarios: Vec<StateSpace>,
        blocks: Vec<TunableBlock>,
        requirements: Vec<Requirement>,
    ) -> Result<Self, SynthesisError> {
        let invalid = |s: String| Err(SynthesisError::InvalidProblem(s));
        if scenarios.is_empty() {
            return invalid("no scenario (plant)".into());
        }
        if requirements.is_empty() {
            return invalid("no requirement".into());
        }
        for b in &blocks {
            b.validate()?;
        }
        let nu: usize = blocks.iter().map(TunableBlock::noutputs).sum();
        let ny: usize = blocks.iter().map(TunableBlock::ninputs).sum();
        let (m0, p0) = (scenarios[0].ninputs(), scenarios[0].noutputs());
        if m0 < nu || p0 < ny {
            return invalid(format!(
                "the plant has {m0} inputs and {p0} outputs, the blocks need {nu} and {ny}"
            ));
        }
        let mut plants = Vec::with_capacity(scenarios.len());
        for (j, s) in scenarios.iter().enumerate() {
            if s.ninputs() != m0 || s.noutputs() != p0 {
                return invalid(format!(
                    "scenario {j} has {} inputs and {} outputs, scenario 0 has {m0} and {p0}",
                    s.ninputs(),
                    s.noutputs()
                ));
            }
            plants.push(PartitionedPlant::new(s, nu, ny)?);
        }
        let (mw, pz) = (m0 - nu, p0 - ny);
        for r in &requirements {
            if r.inputs.is_empty() || r.outputs.is_empty() {
                return invalid(format!("requirement `{}` selects no channel", r.name));
            }
            if let Some(i) = r.inputs.iter().find(|&&i| i >= mw) {
                return invalid(format!(
                    "requirement `{}`: input {i} out of range (the closed loop has {mw})",
                    r.name
                ));
            }
            if let Some(i) = r.outputs.iter().find(|&&i| i >= pz) {
                return invalid(format!(
                    "requirement `{}`: output {i} out of range (the closed loop has {pz})",
                    r.name
                ));
            }
        }
        Ok(Self {
            scenarios,
            plants,
            blocks,
            requirements,
            min_decay: 0.0,
            max_radius: DEFAULT_MAX_RADIUS,
            controller_margin: 0.0,
            hidden_zero_modes: false,
            nu,
            ny,
            memo: Default::default(),
        })
    }

    /// Requires every closed-loop pole in `Re s < −decay` (`decay ≥ 0`, 1/s).
    pub fn with_min_decay(mut self, decay: f64) -> Result<Self, SynthesisError> {
        if !(decay.is_finite() && decay >= 0.0) {
            return Err(SynthesisError::InvalidProblem(format!(
                "minimum decay rate must be finite and ≥ 0, got {decay}"
            )));
        }
        self.min_decay = decay;
        self.memo = Default::default();
        Ok(self)
    }

    /// Requires every closed-loop pole in `|s| < radius` (rad/s, finite and `> 0`): a point
    /// beyond it is not admissible (`φ = +∞`), as a point that is not stable enough.
    pub fn with_max_radius(mut self, radius: f64) -> Result<Self, SynthesisError> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(SynthesisError::InvalidProblem(format!(
                "maximum closed-loop spectral radius must be finite and > 0, got {radius}"
            )));
        }
        self.max_radius = radius;
        self.memo = Default::default();
        Ok(self)
    }

    /// Requires the poles of stable blocks in `Re s < −margin` (`margin ≥ 0`, 1/s).
    pub fn with_controller_margin(mut self, margin: f64) -> Result<Self, SynthesisError> {
        if !(margin.is_finite() && margin >= 0.0) {
            return Err(SynthesisError::InvalidProblem(format!(
                "controller stability margin must be finite and ≥ 0, got {margin}"
            )));
        }
        self.controller_margin = margin;
        self.memo = Default::default();
        Ok(self)
    }

    /// Tolerates closed-loop poles at exactly `s = 0` that no requirement sees, as
    /// `skychain analyze` does (a floating chain's free yaw, a free translation: modes no
    /// controller can move). With it, the closed-loop stability measure leaves out the
    /// eigenvalues with `|λ| ≤ 1e-9 · max|λ|`, and each requirement's transfer is cleared
    /// of its uncontrollable or unobservable poles at `s = 0`
    /// ([`crate::analysis::remove_hidden_zero_modes`], relative tolerance `1e-15`) before
    /// its H∞ norm. A pole at zero that a requirement does see still makes its value `+∞`,
    /// so admissibility is unchanged for every visible mode. (Gradients are taken on the
    /// full closed loop, whose resolvent at a peak `ω > 0` is unaffected; a peak at exactly
    /// `ω = 0` with hidden modes is treated as a failed evaluation.)
    pub fn with_hidden_zero_modes(mut self) -> Self {
        self.hidden_zero_modes = true;
        self.memo = Default::default();
        self
    }

    /// Whether hidden poles at `s = 0` are tolerated ([`Self::with_hidden_zero_modes`]).
    pub fn hidden_zero_modes(&self) -> bool {
        self.hidden_zero_modes
    }

    /// A copy with other scenarios (same sizes), e.g. the active set of robust tuning.
    pub fn with_scenarios(&self, scenarios: Vec<StateSpace>) -> Result<Self, SynthesisError> {
        let p = Self::new(scenarios, self.blocks.clone(), self.requirements.clone())?;
        Ok(Self {
            min_decay: self.min_decay,
            max_radius: self.max_radius,
            controller_margin: self.controller_margin,
            hidden_zero_modes: self.hidden_zero_modes,
            ..p
        })
    }

    /// The scenarios.
    pub fn scenarios(&self) -> &[StateSpace] {
        &self.scenarios
    }
    /// The tunable blocks.
    pub fn blocks(&self) -> &[TunableBlock] {
        &self.blocks
    }
    /// The requirements.
    pub fn requirements(&self) -> &[Requirement] {
        &self.requirements
    }
    /// The minimum closed-loop decay rate.
    pub fn min_decay(&self) -> f64 {
        self.min_decay
    }
    /// The bound on the closed-loop spectral radius (rad/s).
    pub fn max_radius(&self) -> f64 {
        self.max_radius
    }
    /// The controller stability margin.
    pub fn controller_margin(&self) -> f64 {
        self.controller_margin
    }

    pub(crate) fn plants(&self) -> &[PartitionedPlant] {
        &self.plants
    }

    /// Total number of parameters.
    pub fn nparams(&self) -> usize {
        self.blocks.iter().map(TunableBlock::nparams).sum()
    }

    /// The range of `θ` of each block.
    pub fn parameter_ranges(&self) -> Vec<std::ops::Range<usize>> {
        let mut k = 0;
        self.blocks
            .iter()
            .map(|b| {
                let r = k..k + b.nparams();
                k = r.end;
                r
            })
            .collect()
    }

    /// The parameters of the blocks' initial values.
    pub fn initial_parameters(&self) -> Result<Vec<f64>, SynthesisError> {
        let mut theta = Vec::with_capacity(self.nparams());
        for b in &self.blocks {
            theta.extend(b.initial_parameters(self.controller_margin)?);
        }
        Ok(theta)
    }

    fn check_theta(&self, theta: &[f64]) -> Result<(), SynthesisError> {
        if theta.len() != self.nparams() {
            return Err(SynthesisError::InvalidProblem(format!(
                "parameter vector of length {}, the problem has {}",
                theta.len(),
                self.nparams()
            )));
        }
        if theta.iter().any(|x| !x.is_finite()) {
            return Err(SynthesisError::InvalidProblem(
                "non-finite parameter".into(),
            ));
        }
        Ok(())
    }

    /// The blocks' state-space data at `theta`.
    pub fn blocks_at(&self, theta: &[f64]) -> Result<Vec<BlockMatrices>, SynthesisError> {
        self.check_theta(theta)?;
        Ok(self
            .blocks
            .iter()
            .zip(self.parameter_ranges())
            .map(|(b, r)| b.realise(&theta[r], self.controller_margin))
            .collect())
    }

    /// `K = blockdiag(blocks)` at `theta` as a system (inputs `y`, outputs `u`).
    pub fn controller_at(&self, theta: &[f64]) -> Result<StateSpace, SynthesisError> {
        let blocks = self.blocks_at(theta)?;
        let (_, sz) = block_offsets(&blocks);
        let m = assemble(&blocks);
        let nk = sz.nk;
        Ok(StateSpace::new(
            m.submatrix(0, 0, nk, nk).to_owned(),
            m.submatrix(0, nk, nk, sz.ny).to_owned(),
            m.submatrix(nk, 0, sz.nu, nk).to_owned(),
            m.submatrix(nk, nk, sz.nu, sz.ny).to_owned(),
        )?)
    }

    /// The closed loop `w → z` of scenario `j` at `theta` (states `[x_P; x_K]`).
    pub fn closed_loop(&self, j: usize, theta: &[f64]) -> Result<StateSpace, SynthesisError> {
        let Some(plant) = self.plants.get(j) else {
            return Err(SynthesisError::InvalidProblem(format!(
                "scenario {j} out of range ({} scenarios)",
                self.plants.len()
            )));
        };
        Ok(self.close(plant, theta)?.system()?)
    }

    pub(crate) fn close(
        &self,
        plant: &PartitionedPlant,
        theta: &[f64],
    ) -> Result<ClosedLoop, SynthesisError> {
        let blocks = self.blocks_at(theta)?;
        let (_, sz) = block_offsets(&blocks);
        let m: Mat<f64> = assemble(&blocks);
        Ok(plant.close(m.as_ref(), sz)?)
    }

    /// `(Σ nuᵢ, Σ nyᵢ)`: the block outputs and inputs.
    pub fn block_channels(&self) -> (usize, usize) {
        (self.nu, self.ny)
    }
}
