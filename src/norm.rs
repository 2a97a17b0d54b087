//! `skychain norm SYSTEM.json`: norms and stability of one state-space system.

use std::process::ExitCode;

use clap::Args;

#[derive(Args)]
pub struct NormArgs {
    /// A JSON file with keys `A`, `B`, `C`, `D` (arrays of rows).
    pub system: std::path::PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(_args: &NormArgs) -> Result<ExitCode, String> {
    Err("not wired yet".into())
}
