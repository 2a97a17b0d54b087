//! Symbolic parameter algebra: exact polynomials and rational functions of the
//! normalised uncertain parameters `δ_k ∈ [−1, 1]`, the maps from physical parameters to
//! δ (affine, bilinear for an off-centre nominal, and `t = tan(θ/2)` for angles), and
//! their realisation as [`crate::lfr::Lfr`]s.
//!
//! An off-centre parameter's bilinear map would multiply the degrees of every quotient it
//! enters; its values therefore remember their factor `1 + c δ` (cancelled where it
//! divides) and carry their form in the parameter's centred coordinate, from which the LFT
//! is realised and mapped back to δ exactly ([`crate::lfr::Lfr::with_bilinear_channels`]).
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
pub use rational::{Bilinear, Rational, RationalError};
pub use realize::{realize_matrix, realize_poly, realize_rational, realize_transfer};
