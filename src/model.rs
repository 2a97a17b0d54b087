//! Loading a `.chain` model for the commands that compute with it: check it, then lower and
//! assemble its mechanics, rendering every diagnostic (with file, line, column and span) on
//! stderr.

use std::path::Path;

use skychain_compiler::lower::Mechanics;
use skychain_dsl::CheckOutput;
use skychain_dsl::source::FsLoader;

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
