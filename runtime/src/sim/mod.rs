//! Time-domain simulation: exact discretisation and a streaming simulator.
//!
//! This module owns the path from a continuous-time [`crate::StateSpace`] to a time
//! series, in four concepts:
//! - [`mod@expm`]: the matrix exponential (scaling and squaring, Padé 13);
//! - [`discretize`]: zero-order hold and the exact sampling of continuous white noise
//!   (Van Loan), with the PSD convention used throughout (two-sided, rad/s:
//!   `var(G w) = W ‖G‖₂²`);
//! - [`sources`]: inputs (seeded white noise at per-channel rates with sample-and-hold,
//!   steps, references, recorded samples);
//! - [`simulator`]: the streaming loop `x_{k+1} = A_d x_k + B_d u_k`, `y_k = C x_k + D u_k`
//!   that pushes each output sample to a sink, stepped in the real block-diagonal modal
//!   form of `A_d` when its eigenvectors are well conditioned, else densely.
//!
//! Time is in seconds, `t_k = k T`; angles and other signals are in the units of the model.

pub mod discretize;
pub mod expm;
pub mod simulator;
pub mod sources;

pub use discretize::{
    DiscreteSystem, NoisyDiscretization, white_noise_covariance, zoh, zoh_with_white_noise,
};
pub use expm::expm;
pub use simulator::{MAX_MODAL_CONDITION, Simulator, Stepping};
pub use sources::{
    InputSource, Interpolation, NoiseChannel, Recorded, Reference, Step, WhiteNoise,
};
