//! # skychain-generated (`skychain_models`)
//!
//! The models of the workspace's `models/*.chain`, compiled to Rust by the build script
//! (`skychain_compiler::codegen`): one module per model, typed parameters, the constant
//! uncertain LFT and a straight-line state-space plant — nothing is interpreted at run
//! time. `cargo build` recompiles a model only when it, or a file it imports, changed.
//!
//! [`MODELS`] lists them with their source fingerprints, so that a tool given a `.chain` file
//! can use the compiled model when the file is one of them ([`find`]).
//!
//! For models kept in another crate: call `skychain_compiler::codegen::compile_models(dir)`
//! from that crate's `build.rs` and include each one with [`include_model!`].

/// Includes the module generated for model `name` (the `.chain` file stem) from `OUT_DIR`,
/// like `tonic::include_proto!`. The including crate depends on `skychain-runtime`.
///
/// ```ignore
/// pub mod pendulum {
///     skychain_models::include_model!("pendulum");
/// }
/// ```
#[macro_export]
macro_rules! include_model {
    ($name:literal) => {
        include!(concat!(env!("OUT_DIR"), "/", $name, ".rs"));
    };
}

/// FIREBall-2: flight chain and line-of-sight pointing (`models/fireball.chain`).
pub mod fireball {
    include_model!("fireball");
}

/// A long-duration balloon: short flight train, gimballed telescope pointed by the gondola
/// (`models/ldb.chain`).
pub mod ldb {
    include_model!("ldb");
}

/// A model compiled into this crate, seen from a tool that takes `.chain` files.
#[derive(Debug, Clone, Copy)]
pub struct CompiledModel {
    /// The module's path, `skychain_models::<name>`.
    pub module: &'static str,
    /// The `.chain` file it was generated from (`models/<name>.chain`).
    pub source: &'static str,
    /// Fingerprint of its source texts, imports included
    /// (`skychain_dsl::source::SourceMap::fingerprint`).
    pub fingerprint: u64,
    /// Its generalized plant (`None` when the model has no closed loop).
    pub generalized_plant: fn() -> Option<&'static skychain_runtime::plant::GeneralizedPlant>,
}

/// Every model of this crate.
pub const MODELS: [CompiledModel; 2] = [
    CompiledModel {
        module: "skychain_models::fireball",
        source: fireball::SOURCE,
        fingerprint: fireball::SOURCE_FINGERPRINT,
        generalized_plant: fireball::generalized_plant,
    },
    CompiledModel {
        module: "skychain_models::ldb",
        source: ldb::SOURCE,
        fingerprint: ldb::SOURCE_FINGERPRINT,
        generalized_plant: ldb::generalized_plant,
    },
];

/// The compiled model whose sources have this fingerprint.
pub fn find(fingerprint: u64) -> Option<&'static CompiledModel> {
    MODELS.iter().find(|m| m.fingerprint == fingerprint)
}
