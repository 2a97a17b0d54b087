//! The typed errors of the numerical runtime: what went wrong, and where.

use thiserror::Error;

/// An error raised by an LTI computation. Each variant says what failed and on which
/// object, so that a caller can report it without guessing.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LtiError {
    /// Two matrices, or two systems, do not have compatible sizes.
    #[error("dimension mismatch in {context}: expected {expected}, found {found}")]
    DimensionMismatch {
        context: String,
        expected: String,
        found: String,
    },
    /// A matrix or a system contains a NaN or an infinity.
    #[error("non-finite value in {context}")]
    NonFinite { context: String },
    /// An algebraic loop `I - D₂₂ Δ` (or `I - D₁ D₂`) is singular: the interconnection is
    /// not well posed. `signals` names the signals on the loop when known.
    #[error("ill-posed interconnection: algebraic loop through [{}] is singular ({detail})", signals.join(", "))]
    IllPosed {
        signals: Vec<String>,
        detail: String,
    },
    /// A signal name that the system does not have.
    #[error("unknown signal `{name}` in {context}")]
    UnknownSignal { name: String, context: String },
    /// A signal name given twice where names must be unique.
    #[error("duplicate signal `{name}` in {context}")]
    DuplicateSignal { name: String, context: String },
    /// A transfer function with more zeros than poles (no state-space realisation).
    #[error(
        "transfer function {context} is improper (numerator degree {num_degree} > denominator degree {den_degree})"
    )]
    Improper {
        context: String,
        num_degree: usize,
        den_degree: usize,
    },
    /// The system is unstable where a stable one is required (e.g. the H2 norm).
    #[error("{context}: the system is unstable (spectral abscissa {abscissa:e})")]
    Unstable { context: String, abscissa: f64 },
    /// An iterative algorithm did not converge.
    #[error("{algorithm} did not converge after {iterations} iterations ({detail})")]
    NonConvergence {
        algorithm: String,
        iterations: usize,
        detail: String,
    },
    /// A dense decomposition (eigen, Schur, SVD, QZ) failed.
    #[error("{algorithm} failed: {detail}")]
    Decomposition { algorithm: String, detail: String },
    /// A linear equation (Sylvester, Lyapunov, a resolvent) is singular.
    #[error("singular equation in {context}: {detail}")]
    Singular { context: String, detail: String },
    /// An argument outside its domain (negative delay, zero Padé order, empty grid...).
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
}
