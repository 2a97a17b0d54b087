//! Code generation: a checked model as one Rust module (syn/quote, formatted with
//! prettyplease), and the build-script API that compiles a directory of models into
//! `OUT_DIR` ([`Config`], [`compile_models`]).
//!
//! The generated module (items only, no inner attributes, so that it can be `include!`d
//! into a `mod`; it names `::skychain_runtime`, which the including crate depends on):
//! - `NAME`, `TITLE`, `SOURCE`;
//! - `Parameters` (one `f64` per uncertain parameter, physical SI values, δ order;
//!   `Default` is nominal) and `Delta` (the normalised δ ∈ [−1, 1]), converted into each
//!   other through the runtime's [`skychain_runtime::uncertain::UncertainParameter`] maps;
//! - `PARAMETERS: [ParameterInfo; N]` (name, unit, nominal, range, angle, repetitions);
//! - `coordinates`, `inputs`, `outputs`: index constants and `NAMES`;
//! - `LFT` (the constant interconnection `M(s)`, Δ channels first, and the channel list)
//!   and `uncertain_system()`;
//! - `second_order(p)`: every nonzero entry of `M, C, K, B, Cq, Cv` as straight-line
//!   arithmetic (Horner schemes in δ of the exact symbolic model), and `plant(p)`, its state
//!   space through one LU solve ([`skychain_runtime::compiled::SecondOrderMatrices`]);
//! - `TRANSFER_FUNCTIONS`, `TUNABLES`, `REQUIREMENTS` in typed form;
//! - `SOURCE_FINGERPRINT` (of the source texts, imports included), `PLANT` (the whole
//!   closed loop as constants) and `generalized_plant()`, the same value as the in-process
//!   [`crate::lower::generalized_plant`] (`None` when the closed loop cannot be built).
//!
//! Every float is emitted as the shortest decimal that round-trips to the same bits.

mod build;
mod generalized;
mod items;
mod signals;
pub(crate) mod tokens;

pub use build::{BuildError, Compiled, Config, compile_models};

use skychain_dsl::ast::Span;
use skychain_dsl::diagnostic::Diagnostic;
use skychain_dsl::ir;

use crate::lft_model::realize;
use crate::lower::Mechanics;

/// The span a whole-model diagnostic points at: the root body, else the gravity statement,
/// else the start of the root file.
fn model_span(module: &ir::Module) -> Span {
    module
        .bodies
        .iter()
        .find(|b| b.dynamics != ir::Dynamics::Inverse)
        .map(|b| b.span)
        .or(module.gravity_span)
        .unwrap_or(Span::new(0, 0, 0))
}

/// The generated Rust module of a checked model, formatted, with a `// @generated` header
/// naming `source_name`; `fingerprint` is its sources'
/// ([`skychain_dsl::source::SourceMap::fingerprint`]). Fails with the diagnostics of the lowering (`E0913` for a model
/// without mechanics), of the realisation (`E0910`) or of the emission (`E0911`: a value
/// that is not finite).
pub fn emit(
    module: &ir::Module,
    source_name: &str,
    fingerprint: u64,
) -> Result<String, Vec<Diagnostic>> {
    let mechanics = Mechanics::new(module).map_err(|d| {
        if d.is_empty() {
            // The lowering has nothing to say about a model without bodies.
            vec![
                Diagnostic::error(
                    "E0913",
                    "the model has no mechanics: no plant to generate code for",
                    model_span(module),
                )
                .label("in this model")
                .hint("code generation needs a chain: a root body and what hangs from it"),
            ]
        } else {
            d
        }
    })?;
    let lft =
        realize(&mechanics.symbolic, mechanics.parameters.uncertain.clone()).map_err(|e| {
            vec![
                Diagnostic::error(
                    "E0910",
                    format!("the uncertain model cannot be realised: {e}"),
                    model_span(module),
                )
                .label("in this model")
                .hint("check that the mass matrix is invertible over the whole parameter box"),
            ]
        })?;
    let not_finite = |what: String| {
        vec![
            Diagnostic::error(
                "E0911",
                format!("{what} is not finite: no Rust literal for it"),
                model_span(module),
            )
            .label("in this model"),
        ]
    };
    let tokens =
        items::module(module, source_name, &mechanics, &lft, fingerprint).map_err(not_finite)?;
    let file: syn::File = syn::parse2(tokens).map_err(|e| {
        vec![
            Diagnostic::error(
                "E0912",
                format!("internal error: the generated code does not parse: {e}"),
                model_span(module),
            )
            .label("while generating code for this model"),
        ]
    })?;
    // One item at a time, so that top-level items are separated by a blank line.
    let empty = syn::File {
        items: Vec::new(),
        ..file.clone()
    };
    let body: Vec<String> = file
        .items
        .into_iter()
        .map(|item| {
            prettyplease::unparse(&syn::File {
                items: vec![item],
                ..empty.clone()
            })
        })
        .collect();
    Ok(format!(
        "// @generated by skychain from {source_name}\n// Do not edit: regenerate with `skychain emit` or `cargo build`.\n\n{}",
        body.join("\n")
    ))
}
