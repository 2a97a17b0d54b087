//! Symbolic parameter algebra: exact polynomials and rational functions of the
//! normalised uncertain parameters `δ_k ∈ [−1, 1]`, the maps from physical parameters to
//! δ (affine, bilinear for an off-centre nominal, and `t = tan(θ/2)` for angles), and
//! their realisation as [`crate::lfr::Lfr`]s.
//!
//! Everything here is exact arithmetic on `f64` coefficients: no sampling, no
//! approximation. The multibody assembly computes its matrices in [`Rational`] and the
//! realisation turns them into one LFR over the whole parameter box.

mod matrix;
mod param;
mod poly;
mod rational;
mod realize;

pub use matrix::realize_poly_matrix;
pub use param::{ParamMap, ParamMapError};
pub use poly::{Monomial, Poly};
pub use rational::{Rational, RationalError};
pub use realize::{realize_matrix, realize_poly, realize_rational};
