//! The `skychain` command line: one subcommand per job of the toolchain.
//!
//! Every subcommand prints a human summary by default and one stable JSON object with
//! `--json`. Errors go to stderr with a non-zero exit code; user input never panics.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod norm;

/// Model a stratospheric balloon flight chain and design a robust line-of-sight controller.
#[derive(Parser)]
#[command(name = "skychain", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// H∞ norm, peak frequency, H2 norm and stability of a state-space system in JSON.
    Norm(norm::NormArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Norm(args) => norm::run(&args),
    };
    match result {
        Ok(code) => code,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
