//! `skychain fmt FILE... [--check]`: rewrites `.chain` files in the canonical layout.
//!
//! With `--check`, nothing is written: lists the files that would change and exits 1 if any
//! would. A file with a syntax error is left alone; its diagnostics go to stderr and the exit
//! code is 1.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use skychain_dsl::source::SourceMap;

#[derive(Args)]
pub struct FmtArgs {
    /// The `.chain` files to format.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Only report whether the files are formatted; exit 1 if one is not.
    #[arg(long)]
    pub check: bool,
}

pub fn run(args: &FmtArgs) -> Result<ExitCode, String> {
    let mut failed = false;
    for path in &args.files {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        match skychain_dsl::fmt::format_source(&text) {
            Err(diagnostics) => {
                let mut sources = SourceMap::default();
                sources.add(path.clone(), text);
                eprint!(
                    "{}",
                    skychain_dsl::diagnostic::render(&sources, &diagnostics)
                );
                failed = true;
            }
            Ok(formatted) if formatted == text => {}
            Ok(formatted) => {
                if args.check {
                    println!("{} would be reformatted", path.display());
                    failed = true;
                } else {
                    std::fs::write(path, formatted)
                        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
                    println!("{} formatted", path.display());
                }
            }
        }
    }
    Ok(if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
