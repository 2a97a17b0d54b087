//! `skychain emit FILE`: the Rust module that `cargo build` generates for a model (the
//! same text as `skychain-generated`'s build script writes to `OUT_DIR`), on stdout.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use crate::model;

#[derive(Args)]
pub struct EmitArgs {
    /// The `.chain` model.
    pub file: PathBuf,
}

pub fn run(args: &EmitArgs) -> Result<ExitCode, String> {
    let out = model::check(&args.file)?;
    let module = out
        .module
        .as_ref()
        .expect("invariant: check() returns only checked modules");
    let source = args.file.display().to_string();
    match skychain_compiler::codegen::emit(module, &source, out.sources.fingerprint()) {
        Ok(code) => {
            print!("{code}");
            Ok(ExitCode::SUCCESS)
        }
        Err(diagnostics) => {
            eprint!(
                "{}",
                skychain_dsl::diagnostic::render(&out.sources, &diagnostics)
            );
            Err(format!("{}: cannot generate code", args.file.display()))
        }
    }
}
