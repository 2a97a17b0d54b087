//! System norms: the H2 norm ([`h2_norm`]) and the H∞ / L∞ norms ([`hinf_norm`],
//! [`linf_norm`]) of continuous-time state-space systems.
//!
//! Conventions: frequencies in rad/s; `‖G‖∞ = sup_ω σ_max(G(jω))` (the peak gain over
//! `ω ∈ [0, ∞]`, the point at infinity giving `σ_max(D)`); `‖G‖₂² = (1/2π) ∫ ‖G(jω)‖²_F dω`.
//! An unstable system has an infinite H2 and H∞ norm (reported as `f64::INFINITY`, as
//! MATLAB's `norm` does, not as an error).
//!
//! Layout: `h2.rs` (Gramian-based H2), `hinf.rs` (the level-set iteration and the public
//! H∞/L∞ API), `hamiltonian.rs` (the imaginary-axis level test), `peak.rs` (`σ_max`, its
//! derivative and local maximisation).

mod h2;
pub(crate) mod hamiltonian;
mod hinf;
pub(crate) mod peak;

pub use h2::h2_norm;
pub use hinf::{
    HinfNorm, HinfOptions, NormStatus, hinf_norm, hinf_norm_with, linf_norm, linf_norm_with,
};

#[cfg(test)]
mod tests;
