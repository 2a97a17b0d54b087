//! Robust analysis of an [`UncertainSystem`](crate::uncertain::UncertainSystem)
//! `F_u(M, Δ(δ))`, `Δ = diag(δ₁ I_{r₁}, …, δ_k I_{r_k})`, `δ ∈ [−1, 1]^k`: what MATLAB's
//! `wcgain`, `robstab` and `mussv` give.
//!
//! This module owns:
//! - [`montecarlo`]: seeded, thread-count independent sampling of the parameter box;
//! - [`channels`]: restriction of an uncertain system to some external channels;
//! - [`wcgain`]: the worst-case H∞ gain, lower bound by multistart projected ascent with the
//!   analytic δ-gradient ([`gradient`]), upper bound by mixed-μ D,G scalings certified over
//!   frequency intervals;
//! - [`split`]: branch and bound over the parameter box, for tighter certified bounds;
//! - [`robstab`]: the robust stability margin `k_max`, lower bound by certified mixed-μ
//!   (optionally branch and bound over the declared box), upper bound by a destabilising
//!   parameter point (rays, spectral-abscissa ascent, unstable sub-box centres) verified by
//!   the closed-loop poles ([`destabilise`]: the probes, rays and abscissa ascent);
//! - the building blocks: [`scalings`] (D,G scalings, their objectives and multipliers),
//!   [`bounds`] (the per-frequency bound optimisers), [`kyp`] (a constant multiplier and
//!   the imaginary-axis eigenvalues of its Hamiltonian), [`certificate`] (the
//!   frequency-interval certificate and its sweep), and the typed [`RobustError`].
//!
//! Conventions (all submodules):
//! - Frequencies in rad/s, `ω ∈ [0, ∞]`; `M(jω)` is partitioned with the `q = Σ r_i` Δ
//!   channels first: `M = [M₁₁ M₁₂; M₂₁ M₂₂]`, `F_u = M₂₂ + M₂₁ Δ (I − M₁₁ Δ)⁻¹ M₁₂`.
//! - Normalised parameters `δ` (δ = 0 nominal, ±1 the ends of each range); the physical
//!   values are obtained by [`UncertainParameter::to_physical`](crate::uncertain::UncertainParameter::to_physical),
//!   which also extrapolates outside the range (for destabilising points with `|δ| > 1`).
//! - The D,G multiplier of a real repeated scalar `δ I_r`, `|δ| ≤ 1`: `D = Dᴴ > 0`,
//!   `G = Gᴴ` (both `r × r`), for which `[z; w]ᴴ [[D, jG], [−jG, −D]] [z; w] ≥ 0` whenever
//!   `w = δ z` (it equals `(1 − δ²) zᴴ D z`). A certified bound is a constant multiplier per
//!   frequency interval for which the frequency-domain inequality holds strictly on the whole
//!   interval (checked by a Hamiltonian), and intervals covering `[0, ∞]`; a bound is never
//!   read off a frequency grid.

pub mod bounds;
pub mod certificate;
pub mod channels;
mod descent;
pub mod destabilise;
pub mod error;
pub mod gradient;
pub mod kyp;
pub mod montecarlo;
pub mod robstab;
pub mod scalings;
pub mod split;
pub mod wcgain;

mod small;

pub use certificate::{Gap, Sweep};
pub use channels::select_channels;
pub use destabilise::unstable_points_in_box;
pub use error::RobustError;
pub use gradient::{GainAtDelta, gain_and_gradient};
pub use montecarlo::{sample_delta, sample_map};
pub use robstab::{MarginSplit, RobstabOptions, RobustStability, robust_stability};
pub use scalings::{FULL_SCALING_LIMIT, ScalingStructure};
pub use small::CMat;
pub use split::{Band, SplitBound, SplitOptions, SubBox};
pub use wcgain::{WcGainOptions, WorstCaseGain, worst_case_gain};
