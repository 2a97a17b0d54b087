//! # skychain-compiler
//!
//! From a checked `.chain` model to an uncertain linear model: the symbolic parameter
//! algebra, the linearised multibody assembly, the realisation of the result as a
//! minimal-occurrence LFT, and the Rust code generation.
//!
//! Stages so far:
//! - [`lfr`]: linear fractional representations of matrix-valued rational functions of
//!   normalised parameters δ ∈ [−1, 1]ᵏ, their arithmetic and their structured
//!   (n-D Kalman) order reduction.
//! - [`symbolic`]: exact polynomials and rational functions of δ, the physical-to-δ maps
//!   (affine, bilinear, tan(θ/2) for angles) and their realisation as LFRs.
//! - [`mechanics`]: the flight chain (rigid bodies, bi-filar suspensions, revolute joints)
//!   linearised about its equilibrium into `M q̈ + C q̇ + K q = B u`, generic over plain
//!   numbers (the direct numeric model) and exact rational functions of δ.
//! - [`twoport`]: the same uncertain model assembled the paper's way: one LFR per element
//!   (inverse-dynamics bodies, joints, bi-filars), interconnected by wrench and motion
//!   signals, then the acceleration channels inverted and integrated.
//! - [`codegen`]: a checked model as a Rust module (typed parameters, the constant LFT, a
//!   straight-line plant), and the build-script API that compiles `models/*.chain`.

pub mod codegen;
pub mod lfr;
pub mod lft_model;
pub mod lower;
pub mod mechanics;
pub mod symbolic;
pub mod twoport;
