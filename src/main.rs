//! The `skychain` command line: one subcommand per job of the toolchain.
//!
//! Every subcommand prints a human summary by default and one stable JSON object with
//! `--json`. Errors go to stderr with a non-zero exit code; user input never panics.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod analyze;
mod check;
mod emit;
mod export;
mod fit;
mod fmt;
mod lft;
mod model;
mod modes;
mod norm;
mod numfmt;
mod plot;
mod progress;
mod report;
mod robust;
mod sampling;
mod simulate;
mod tune;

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
    /// Check `.chain` files (and their imports): one summary line per file, or diagnostics.
    Check(check::CheckArgs),
    /// Format `.chain` files in the canonical layout (`--check`: only report).
    Fmt(fmt::FmtArgs),
    /// Open-loop modes of a model's flight chain: frequency, damping ratio, kind.
    Modes(modes::ModesArgs),
    /// The uncertain model as an LFT: Δ blocks with their repetitions.
    Lft(lft::LftArgs),
    /// The uncertain model (M, Δ blocks), nominal plant or closed loop as a MATLAB `.mat`,
    /// numpy `.npz` or JSON file, to cross-check in MATLAB, numpy or scipy.
    Export(export::ExportArgs),
    /// The generated Rust module of a model (what `cargo build` compiles), on stdout.
    Emit(emit::EmitArgs),
    /// Closed-loop stability and requirement gains γ of the model's controller, at nominal
    /// and over random samples of the uncertain parameters, with singular-value plots.
    Analyze(analyze::AnalyzeArgs),
    /// Robust analysis of the model's controller: worst-case gain of each requirement and
    /// robust stability margin, as [lower, upper] bounds with the worst parameters.
    Robust(robust::RobustArgs),
    /// Robust structured H∞ tuning of the model's tunable transfer functions and scalars
    /// over its uncertain parameters (systune), optionally written back as a `.chain` file.
    Tune(tune::TuneArgs),
    /// Seeded time simulation of the nominal closed loop under its noises: LOS errors and
    /// gondola angles over time (CSV, plots), APE and RPE per axis in arcsec beside their
    /// frequency-domain prediction.
    Simulate(simulate::SimulateArgs),
    /// Fit uncertain parameters (dampings) within their ranges to a measured one-sided PSD of
    /// an output driven by a white input: fitted values, overrides file, model-VS-data plot.
    Fit(fit::FitArgs),
    /// The whole study of a model in one run: modes, LFT, γ of the initial and the tuned
    /// controller (nominal, sampled, worst case), σ plots, PSD and LOS error, as one HTML
    /// page and Markdown.
    Report(report::ReportArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Norm(args) => norm::run(&args),
        Command::Check(args) => check::run(&args),
        Command::Fmt(args) => fmt::run(&args),
        Command::Modes(args) => modes::run(&args),
        Command::Lft(args) => lft::run(&args),
        Command::Emit(args) => emit::run(&args),
        Command::Export(args) => export::run(&args),
        Command::Analyze(args) => analyze::run(&args),
        Command::Tune(args) => tune::run(&args),
        Command::Robust(args) => robust::run(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Fit(args) => fit::run(&args),
        Command::Report(args) => report::run(&args),
    };
    match result {
        Ok(code) => code,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
