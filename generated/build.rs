//! Compiles every top-level `../models/*.chain` into `$OUT_DIR/<model>.rs` and, for the
//! link tests (`tests/link.rs`), every `../tests/models/link/*.chain` into
//! `$OUT_DIR/link/<model>.rs` (see `skychain_compiler::codegen`). On a model error the
//! rendered diagnostic goes to stderr and the build fails (exit 1).
//! `SKYCHAIN_WRITE_GENERATED=1` also writes the models' code into `src/out/` for reading.

use std::path::{Path, PathBuf};

use skychain_compiler::codegen::{BuildError, Config};

fn build() -> Result<(), BuildError> {
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").ok_or(BuildError::NoOutDir)?);
    let mut models = Config::new();
    if std::env::var_os("SKYCHAIN_WRITE_GENERATED").is_some_and(|v| v == "1") {
        models = models.copy_to(manifest.join("src/out"));
    }
    models.compile_dir(Path::new("../models"))?;
    let link = out_dir.join("link");
    std::fs::create_dir_all(&link).map_err(|e| BuildError::Io {
        path: link.clone(),
        message: e.to_string(),
    })?;
    Config::new()
        .out_dir(link)
        .compile_dir(Path::new("../tests/models/link"))?;
    Ok(())
}

fn main() {
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rerun-if-env-changed=SKYCHAIN_WRITE_GENERATED");
    if let Err(e) = build() {
        eprintln!("{e}");
        std::process::exit(1);
    }
}
