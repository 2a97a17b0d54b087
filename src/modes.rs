//! `skychain modes FILE [--set NAME=VALUE]... [--json]`: the open-loop modes of the chain's
//! mechanics at the nominal point (or with parameters set): natural frequency |λ| (rad/s),
//! damping ratio −Re λ/|λ| and what the mode moves.
//!
//! `--json` prints `{"modes": [{"omega": .., "zeta": .., "kind": "..", "re": .., "im": ..}]}`,
//! one entry per complex pair (Im λ ≥ 0) and per real eigenvalue, sorted by `omega`; `kind` is
//! `pendulum about x`, `pendulum about y`, `torsion`, `heave` or `rigid-body`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use serde::Serialize;
use skychain_compiler::mechanics::modes::modes;

use crate::model;

#[derive(Args)]
pub struct ModesArgs {
    /// The `.chain` model.
    pub file: PathBuf,
    /// Set a parameter to a value in SI units (radians for angles), e.g. `ballast_mass=0`.
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = model::parse_assignment)]
    pub set: Vec<(String, f64)>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// The modes of the file's closed loop (needs the pointing loop of a later version).
    #[arg(long)]
    pub closed_loop: bool,
}

#[derive(Serialize)]
struct ModeReport {
    omega: f64,
    zeta: f64,
    kind: &'static str,
    re: f64,
    im: f64,
}

pub fn run(args: &ModesArgs) -> Result<ExitCode, String> {
    if args.closed_loop {
        return Err("--closed-loop: this version lowers the chain's mechanics only; the closed loop comes with the pointing system".into());
    }
    let out = model::check(&args.file)?;
    let mech = model::mechanics(&out, &args.file)?;
    let numeric = mech
        .numeric_with(&args.set)
        .map_err(|e| format!("{}: {e}", args.file.display()))?;
    let list = modes(&numeric).map_err(|e| format!("{}: {e}", args.file.display()))?;
    let reports: Vec<ModeReport> = list
        .iter()
        .map(|m| ModeReport {
            omega: m.omega,
            zeta: m.zeta,
            kind: m.kind.label(),
            re: m.eigenvalue.re,
            im: m.eigenvalue.im,
        })
        .collect();
    if args.json {
        println!("{}", serde_json::json!({ "modes": reports }));
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "{}: {} coordinates, {} modes",
        args.file.display(),
        numeric.coordinates.len(),
        reports.len()
    );
    println!("   #   omega rad/s        zeta  kind");
    for (i, m) in reports.iter().enumerate() {
        let zeta = if m.omega > 0.0 {
            format!("{:.5}", m.zeta)
        } else {
            "-".into()
        };
        println!("{:>4}  {:>12.6}  {:>10}  {}", i + 1, m.omega, zeta, m.kind);
    }
    Ok(ExitCode::SUCCESS)
}
