//! `skychain lft FILE [--json]`: the chain's uncertain model as an LFT `F_u(M(s), Δ)`:
//! states, inputs and outputs of `M`, the Δ blocks (parameter, unit, nominal, range,
//! repetitions) and the repetitions of a naive entry-by-entry realisation beside them.
//!
//! `--json` prints `{"states", "inputs": [..], "outputs": [..], "blocks": [{"name", "unit",
//! "nominal", "lower", "upper", "angle", "repetitions", "naive"}], "total": .., "naive_total": ..}`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use serde::Serialize;
use skychain_compiler::lft_model::realize;

use crate::model;
use crate::numfmt::sig;

#[derive(Args)]
pub struct LftArgs {
    /// The `.chain` model.
    pub file: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Block {
    name: String,
    unit: String,
    nominal: f64,
    lower: f64,
    upper: f64,
    angle: bool,
    repetitions: usize,
    naive: usize,
}

pub fn run(args: &LftArgs) -> Result<ExitCode, String> {
    let out = model::check(&args.file)?;
    let mech = model::mechanics(&out, &args.file)?;
    let lft = realize(&mech.symbolic, mech.parameters.uncertain.clone())
        .map_err(|e| format!("{}: {e}", args.file.display()))?;
    let sys = &lft.system;
    let m = sys.interconnection();
    let q = sys.nchannels();
    let reps = sys.repetitions();
    let blocks: Vec<Block> = sys
        .parameters()
        .iter()
        .zip(reps.iter().zip(&lft.naive_repetitions))
        .map(|(p, (&r, &n))| Block {
            name: p.name.clone(),
            unit: p.unit.clone(),
            nominal: p.nominal,
            lower: p.lower,
            upper: p.upper,
            angle: p.angle,
            repetitions: r,
            naive: n,
        })
        .collect();
    let total: usize = reps.iter().sum();
    let naive_total: usize = lft.naive_repetitions.iter().sum();
    if args.json {
        let json = serde_json::json!({
            "states": m.nstates(),
            "inputs": m.inputs()[q..],
            "outputs": m.outputs()[q..],
            "blocks": blocks,
            "total": total,
            "naive_total": naive_total,
        });
        println!("{json}");
        return Ok(ExitCode::SUCCESS);
    }
    println!("{}: F_u(M(s), Δ)", args.file.display());
    println!("states:  {}", m.nstates());
    println!("inputs:  {}", m.inputs()[q..].join(", "));
    println!("outputs: {}", m.outputs()[q..].join(", "));
    println!("Δ blocks ({total} channels; naive realisation {naive_total}):");
    println!(
        "  {:<20} {:>12} {:>26} {:>6} {:>6}",
        "parameter", "nominal", "range", "reps", "naive"
    );
    for b in &blocks {
        let range = format!("[{}, {}]", sig(b.lower, 8), sig(b.upper, 8));
        let name = if b.angle {
            format!("{} (tan θ/2)", b.name)
        } else {
            b.name.clone()
        };
        println!(
            "  {:<20} {:>12} {:>26} {:>6} {:>6}  {}",
            name,
            sig(b.nominal, 8),
            range,
            b.repetitions,
            b.naive,
            b.unit
        );
    }
    Ok(ExitCode::SUCCESS)
}
