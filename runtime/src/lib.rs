//! # skychain-runtime
//!
//! The numerics of skychain, independent of the modelling language: continuous-time
//! linear time-invariant systems and their algebra, norms, robust analysis, synthesis
//! and simulation. Nothing here depends on `skychain-dsl` or `skychain-compiler`; the
//! generated model crate and the CLI feed this crate plain matrices.
//!
//! Conventions (for every module):
//! - Continuous time, `ẋ = A x + B u`, `y = C x + D u`; frequencies in rad/s.
//! - Matrices are [`faer::Mat<f64>`]; complex values are [`faer::c64`].
//! - faer runs single-threaded (its `rayon` feature is off): parallelism is ours, over
//!   frequencies or parameter samples, with rayon.
//! - Every function that can fail on user data returns [`LtiError`]; never NaN.

pub mod analysis;
pub mod compiled;
pub mod eig;
pub mod error;
pub mod fit;
pub mod freqresp;
pub mod interconnect;
pub mod io;
pub mod lti;
pub mod lyapunov;
pub mod norms;
pub mod plant;
pub mod pointing;
pub mod psd;
pub mod robust;
pub mod scaling;
pub mod sim;
pub mod synthesis;
pub mod tf;
pub mod uncertain;

pub use error::LtiError;
pub use lti::StateSpace;
