//! The `.chain` language front end: parser, checker and formatter. docs/language.md is the
//! user's reference; this comment specifies the checked IR that the compiler consumes.
//!
//! # Pipeline
//!
//! [`parser::parse`] turns one file into an [`ast::File`] (every node has a byte [`ast::Span`];
//! statement-level error recovery). [`check::check_file`] loads the root file and its imports,
//! checks everything and returns a [`check::CheckOutput`]: the [`source::SourceMap`], every
//! [`diagnostic::Diagnostic`] and, when there is no error, an [`ir::Module`]. [`fmt::format`]
//! prints an AST in the one canonical layout.
//!
//! # The IR ([`ir::Module`])
//!
//! Names are resolved; every entity lives in a vector of the module and is referred to by a
//! typed index (`ParamId`, `BodyId`, `TfId`, ...) in declaration order. All numbers are SI
//! (kg, m, s, rad, N, ...). Angles are dimensionless.
//!
//! * **Expressions** ([`ir::Expr`] in the hash-consed [`ir::ExprArena`], handles
//!   [`ir::ExprId`]) stay symbolic: trees over literals and parameter leaves
//!   ([`ir::Expr::Param`]), with `+ - * /`, integer and real powers, `sqrt sin cos tan`.
//!   Equal sub-expressions share one handle, so one uncertain parameter used in many places is
//!   one leaf (what a minimal LFT needs). Arithmetic on literals only is folded. Constants
//!   (`const`) are folded into literals; derived quantities (`let`) are shared sub-trees, listed
//!   in [`ir::Module::lets`] for reading. Transfer functions use the same arena with the extra
//!   nodes `Laplace` (the variable `s`), `Tf` (another transfer function), `Delay` (a Padé
//!   approximated delay), `Diag` (block diagonal), `Eye(n)` and `Matrix` (a matrix of gains or
//!   transfer functions).
//! * **Values** ([`ir::Value`]) are scalars, vectors or matrices of expressions with one
//!   physical dimension ([`units::Dim`], exponents of kg, m, s, A).
//! * **Parameters** ([`ir::Param`]) are the leaves: `Fixed` (a known value), `Uncertain`
//!   (nominal in `[lower, upper]`), `TanHalfAngle` (an uncertain angle, to be realised through
//!   t = tan(θ/2), range strictly inside ±180°) and `Tunable` (a synthesis variable with
//!   bounds, starting at nominal). The nominal of an uncertain parameter lies in its range and
//!   the range has positive width.
//! * **Gravity** ([`ir::Module::gravity`], declared at [`ir::Module::gravity_span`]): the
//!   gravitational acceleration, a scalar value in m/s² (it may depend on uncertain
//!   parameters), positive over the whole parameter box, acting downwards along −z of R0. At
//!   most one per model, imports included; `Some` whenever the model has a body or a bi-filar.
//! * **Mechanics**: [`ir::Body`] (mass, inertia about the CoG in R0 axes, CoG, named points,
//!   optional buoyancy and its centre, added mass, absolute rotational damping; [`ir::Dynamics`]
//!   `Forward` for a free-floating root (the balloon), `Fixed` for a root held fixed in R0 (the
//!   ground a pendulum hangs from), `Inverse` for the others; a model with a body or a bi-filar
//!   has exactly one root body), [`ir::Bifilar`] (length, top and bottom
//!   radii, mass, inertia, twist damping; ports `top`/`bottom`), [`ir::Joint`] (parent
//!   attachment → child attachment, rotation axes, damping and stiffness per axis) and
//!   [`ir::Gimbal`] (the pointing gimbal on a platform body: rotation sequence, equilibrium
//!   angles, reflection factors, offset, mirror inertia; signal ports `accel` in, `angles` and
//!   `los` out, and the estimation ports `est_platform`, `est_angles` in, `est_los` out).
//!   Masses, inertias' diagonals and lengths are positive over the whole parameter box
//!   (interval bound). Positions are in R0 at equilibrium. The checker does not interpret the
//!   topology (loops, trim): the compiler does.
//! * **Signals**: exogenous [`ir::Input`]s (with widths), mechanical [`ir::Load`]s (force at a
//!   point, torque on a body or across a joint, acceleration across a joint) and
//!   [`ir::Output`]s (angles or rates of a body or joint), [`ir::Tf`] blocks (`rows × cols`,
//!   tunable ones with order, `stable` flag and literal initial coefficients), [`ir::Delay`]s
//!   (time, Padé order, width), named [`ir::Signal`]s (summing junctions), and
//!   [`ir::Connection`]s: a signed sum of [`ir::Port`] channel selections driving one input
//!   port. Every input port in use is driven exactly once, with matching widths.
//! * **Requirements** ([`ir::Requirement`]): `‖inputs → weight · output‖∞`, at most one
//!   objective (minimised), the others bounded.
//!
//! [`ir::Module::dump`] prints all of it in a stable text form (used by golden tests).

pub mod ast;
pub mod check;
pub mod diagnostic;
pub mod fmt;
pub mod ir;
pub mod parser;
pub mod source;
pub mod units;

pub use check::{CheckOutput, check_file, check_source};
