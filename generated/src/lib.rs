//! # skychain-generated (`skychain_models`)
//!
//! The models of the workspace's `models/*.chain`, compiled to Rust by the build script
//! (`skychain_compiler::codegen`): one module per model, typed parameters, the constant
//! uncertain LFT and a straight-line state-space plant — nothing is interpreted at run
//! time. `cargo build` recompiles a model only when it, or a file it imports, changed.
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
