//! `skychain modes FILE [--set NAME=VALUE]... [--json]`: the open-loop modes of the chain's
//! mechanics at the nominal point (or with parameters set): natural frequency |λ| (rad/s),
//! damping ratio −Re λ/|λ| and what the mode moves.
//!
//! `--json` prints `{"modes": [{"omega": .., "zeta": .., "kind": "..", "re": .., "im": ..}]}`,
//! one entry per complex pair (Im λ ≥ 0) and per real eigenvalue, sorted by `omega`; `kind` is
//! `pendulum about x`, `pendulum about y`, `torsion`, `heave` or `rigid-body`.
//!
//! `--closed-loop`: the poles of the model's closed loop (the pointing system, its
//! controllers and weights included, `skychain analyze`'s loop before any reduction) at the
//! nominal point or with `--set` values of its uncertain parameters, in the same form; `kind`
//! is then `oscillatory` (a complex pair, Im λ > 1e-6 |λ|), `real`, `integrator` (|λ| ≤ 1e-9
//! max |λ|, ζ reported 0) or `unstable` (Re λ > 1e-9 max |λ|). JSON adds `"closed_loop": true`.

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
    /// The poles of the file's closed loop (controllers, pointing system and weights
    /// included) instead of the open-loop chain's modes.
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
        return closed_loop(args);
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
        // A rigid-body mode's λ is zero up to rounding: its ζ is noise, not a damping.
        let zeta = if m.omega > 0.0 && m.kind != "rigid-body" {
            format!("{:.5}", m.zeta)
        } else {
            "-".into()
        };
        println!("{:>4}  {:>12.6}  {:>10}  {}", i + 1, m.omega, zeta, m.kind);
    }
    Ok(ExitCode::SUCCESS)
}

/// The closed loop's poles at the nominal point (or with `--set` parameter values).
fn closed_loop(args: &ModesArgs) -> Result<ExitCode, String> {
    let plant = crate::analyze::load_plant(&args.file)?;
    let closed = plant.closed_loop().map_err(|e| e.to_string())?;
    let params = closed.parameters();
    let mut delta = vec![0.0; params.len()];
    for (name, value) in &args.set {
        let Some(i) = params.iter().position(|p| &p.name == name) else {
            return Err(format!(
                "--set {name}: not an uncertain parameter of the closed loop (it has: {})",
                params
                    .iter()
                    .map(|p| p.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        };
        let p = &params[i];
        if !(p.lower..=p.upper).contains(value) {
            return Err(format!(
                "--set {name}={value}: outside its range [{}, {}]",
                p.lower, p.upper
            ));
        }
        delta[i] = p.to_delta(*value);
    }
    let sys = closed.at_delta(&delta).map_err(|e| e.to_string())?;
    let poles = skychain_runtime::analysis::poles(&sys).map_err(|e| e.to_string())?;
    let scale = poles.iter().map(|p| p.norm()).fold(0.0, f64::max);
    let mut reports: Vec<ModeReport> = poles
        .iter()
        .filter(|p| p.im >= 0.0)
        .map(|p| {
            let omega = p.norm();
            let kind = if p.re > 1e-9 * scale {
                "unstable"
            } else if omega <= 1e-9 * scale {
                "integrator"
            } else if p.im > 1e-6 * omega {
                "oscillatory"
            } else {
                "real"
            };
            ModeReport {
                omega,
                zeta: if kind == "integrator" {
                    0.0
                } else {
                    -p.re / omega
                },
                kind,
                re: p.re,
                im: p.im,
            }
        })
        .collect();
    reports.sort_by(|a, b| a.omega.total_cmp(&b.omega));
    if args.json {
        println!(
            "{}",
            serde_json::json!({ "modes": reports, "closed_loop": true })
        );
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "{}: closed loop, {} states, {} modes",
        args.file.display(),
        sys.nstates(),
        reports.len()
    );
    println!("   #   omega rad/s        zeta  kind");
    for (i, m) in reports.iter().enumerate() {
        println!(
            "{:>4}  {:>12.6}  {:>10}  {}",
            i + 1,
            m.omega,
            if m.kind == "integrator" {
                "-".into()
            } else {
                format!("{:.5}", m.zeta)
            },
            m.kind
        );
    }
    Ok(ExitCode::SUCCESS)
}
