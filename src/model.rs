//! Loading a `.chain` model for the commands that compute with it: check it, then lower and
//! assemble its mechanics or its whole closed loop, rendering every diagnostic (with file,
//! line, column and span) on stderr.
//!
//! A file whose sources (imports included) are those of a model compiled into this binary
//! (`skychain_models`, built from `models/*.chain` by `cargo build`) takes its closed loop
//! from the generated code instead of lowering it again: the same value bit for bit, without
//! the realisation's cost. `SKYCHAIN_INTERPRET=1` forces the in-process compiler.

use std::path::Path;

use skychain_compiler::lower::{Mechanics, generalized_plant};
use skychain_dsl::CheckOutput;
use skychain_dsl::source::FsLoader;
use skychain_models::CompiledModel;
use skychain_runtime::plant::GeneralizedPlant;

/// A checked model; errors are rendered on stderr and returned as a one-line message.
pub fn check(path: &Path) -> Result<CheckOutput, String> {
    let out = skychain_dsl::check_file(path, &FsLoader)?;
    if !out.diagnostics.is_empty() {
        eprint!("{}", out.render());
    }
    if out.module.is_none() {
        return Err(format!("{}: the model has errors", path.display()));
    }
    Ok(out)
}

/// The assembled mechanics of a checked model.
pub fn mechanics<'m>(out: &'m CheckOutput, path: &Path) -> Result<Mechanics<'m>, String> {
    let module = out
        .module
        .as_ref()
        .expect("invariant: check() returns only checked modules");
    Mechanics::new(module).map_err(|diagnostics| {
        eprint!(
            "{}",
            skychain_dsl::diagnostic::render(&out.sources, &diagnostics)
        );
        format!("{}: the chain cannot be assembled", path.display())
    })
}

/// Parses `NAME=VALUE` (VALUE a number in SI units, radians for angles).
pub fn parse_assignment(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}`: expected NAME=VALUE (VALUE in SI units)"))?;
    let v: f64 = value.trim().parse().map_err(|_| {
        format!("`{s}`: `{value}` is not a number (write SI units: 0.25 for 250 ms)")
    })?;
    if !v.is_finite() {
        return Err(format!("`{s}`: the value must be finite"));
    }
    Ok((name.trim().to_string(), v))
}

/// The model compiled into this binary that `out` is (same source fingerprint), unless
/// `SKYCHAIN_INTERPRET=1`.
pub fn compiled(out: &CheckOutput) -> Option<&'static CompiledModel> {
    if std::env::var_os("SKYCHAIN_INTERPRET").is_some_and(|v| v == "1") {
        return None;
    }
    skychain_models::find(out.sources.fingerprint())
}

/// The generalized plant (whole closed loop) of a checked model: the compiled one when the
/// file is a compiled model, else lowered in process (diagnostics rendered on stderr).
pub fn plant(out: &CheckOutput, path: &Path) -> Result<GeneralizedPlant, String> {
    if let Some(plant) = compiled(out).and_then(|m| (m.generalized_plant)()) {
        return Ok(plant.clone());
    }
    let module = out
        .module
        .as_ref()
        .expect("invariant: check() returns only checked modules");
    generalized_plant(module).map_err(|d| {
        eprint!("{}", skychain_dsl::diagnostic::render(&out.sources, &d));
        format!("{}: the closed loop cannot be built", path.display())
    })
}
