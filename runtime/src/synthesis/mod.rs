//! Structured H∞ synthesis (what MATLAB's `systune` does): tune fixed-structure blocks —
//! low-order transfer functions, state-space blocks, static gains, scalar parameters in
//! an LFT — so as to minimise the largest soft weighted H∞ gain subject to hard ones
//! `≤ 1`, with closed-loop and controller stability, over several plants.
//!
//! This module owns the problem definition and the optimiser:
//! - `tunable.rs`: the blocks and their parametrisations `θ ↦ (A, B, C, D)`, with analytic
//!   derivatives ([`TunableBlock`], [`BlockKind`], [`BlockMatrices`]);
//! - `problem.rs`: [`TuningProblem`] (scenarios, blocks, [`Requirement`]s) and the plant
//!   channel convention: each scenario `P_j` has inputs `[w; u]` and outputs `[z; y]`, the
//!   LAST inputs `u` being the block outputs and the LAST outputs `y` the block inputs
//!   (stacked in block order), closed by `K = blockdiag(blocks)` as `lft_lower(P_j, K)`;
//!   requirements select indices of `w` and `z`;
//! - `closed_loop.rs`: the closed loop as a function of the blocks and its exact LFT
//!   derivative `dΦ = L dM R`;
//! - `objective.rs`: requirement values (H∞ norms over scenarios) and their Clarke
//!   subgradients from the singular vectors at the peak, the spectral abscissa and its
//!   eigenvector gradient ([`RequirementValues`]);
//! - `peak_model.rs`: the cheap lower model of the requirements around known peak
//!   frequencies that the descent's line search brackets on;
//! - `bfgs.rs`: nonsmooth BFGS with weak-Wolfe line search (Lewis–Overton, as HIFOO);
//! - `tune.rs`: stabilisation, descent, hard constraints by systune's continuation
//!   `min max(α f, g)`, seeded parallel restarts ([`tune`], [`TuneOptions`], [`Progress`]);
//! - `active_scenarios.rs`: robust tuning by the active-scenario loop of Apkarian, Dao &
//!   Noll ([`tune_robust`]);
//! - `plant_bridge.rs`: a model's generalized plant as a tuning problem over a set of
//!   parameter points, and the tuned values back ([`PlantBridge`]);
//! - `error.rs`: [`SynthesisError`].
//!
//! Production code never uses finite differences; every gradient is analytic.

mod active_scenarios;
mod bfgs;
mod closed_loop;
mod error;
mod local_model;
mod objective;
mod peak_model;
mod plant_bridge;
mod problem;
mod tunable;
mod tune;

pub use active_scenarios::{RobustRound, RobustTuneOptions, RobustTuneResult, tune_robust};
pub use error::SynthesisError;
pub use objective::RequirementValues;
pub use plant_bridge::PlantBridge;
pub use problem::{Requirement, RequirementKind, TuningProblem};
pub use tunable::{BlockKind, BlockMatrices, TunableBlock};
pub use tune::{Phase, Progress, ProgressFn, RunSummary, TuneOptions, TuneResult, tune, tune_from};

#[cfg(test)]
mod tests;
