//! `skychain check FILE...`: parses and checks `.chain` files with their imports.
//!
//! Prints one line per file (`FILE: ok: N parameters ...`, then `(compiled:
//! skychain_models::NAME)` when the file is a model compiled into this binary, whose closed
//! loop the other commands then take from the generated code) and exits 0 when no file has
//! an error; otherwise prints every diagnostic on stderr (warnings too) and exits 1.
//! `--dump` prints the checked IR; `--json` prints one object
//! `{"files": [{"path", "ok", "errors", "warnings", "summary", "compiled"}]}` (summary
//! `null` on error; compiled the generated module's path or `null`).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use serde::Serialize;
use skychain_dsl::source::FsLoader;

#[derive(Args)]
pub struct CheckArgs {
    /// The `.chain` files to check.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Print the checked IR of each file.
    #[arg(long)]
    pub dump: bool,
    /// Print one JSON object instead of text (diagnostics still go to stderr).
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct FileReport {
    path: String,
    ok: bool,
    errors: usize,
    warnings: usize,
    summary: Option<String>,
    compiled: Option<&'static str>,
}

pub fn run(args: &CheckArgs) -> Result<ExitCode, String> {
    let mut failed = false;
    let mut reports = Vec::new();
    for path in &args.files {
        let out = skychain_dsl::check_file(path, &FsLoader)?;
        let errors = out.diagnostics.iter().filter(|d| d.is_error()).count();
        let warnings = out.diagnostics.len() - errors;
        if !out.diagnostics.is_empty() {
            eprint!("{}", out.render());
        }
        let compiled = out
            .module
            .as_ref()
            .and_then(|_| crate::model::compiled(&out))
            .map(|m| m.module);
        let summary = out.module.as_ref().map(|m| m.summary());
        if !args.json {
            let from = compiled.map_or_else(String::new, |c| format!(" (compiled: {c})"));
            match &summary {
                Some(s) if warnings > 0 => {
                    println!("{}: ok ({warnings} warnings): {s}{from}", path.display())
                }
                Some(s) => println!("{}: ok: {s}{from}", path.display()),
                None => eprintln!("{}: {errors} errors, {warnings} warnings", path.display()),
            }
            if args.dump
                && let Some(m) = &out.module
            {
                print!("{}", m.dump());
            }
        }
        failed |= out.module.is_none();
        reports.push(FileReport {
            path: path.display().to_string(),
            ok: out.module.is_some(),
            errors,
            warnings,
            summary,
            compiled,
        });
    }
    if args.json {
        let json = serde_json::json!({ "files": reports });
        println!("{json}");
    }
    Ok(if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
