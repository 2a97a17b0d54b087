//! `skychain lft FILE [--json]`: the chain's uncertain model as an LFT `F_u(M(s), Δ)`:
//! states, inputs and outputs of `M`, the Δ blocks (parameter, unit, nominal, range,
//! repetitions) and the repetitions of a naive entry-by-entry realisation beside them.
//!
//! A model without bodies (transfer functions only) has no flight chain: the summary says so,
//! with 0 states and no Δ channel, and the command succeeds.
//!
//! `--json` prints `{"states", "inputs": [..], "outputs": [..], "blocks": [{"name", "unit",
//! "nominal", "lower", "upper", "angle", "repetitions", "naive"}], "total": .., "naive_total": ..}`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use serde::Serialize;
use skychain_compiler::lft_model::realize;
use skychain_compiler::lower::Parameters;
use skychain_dsl::CheckOutput;
use skychain_dsl::ir::Module;
use skychain_runtime::uncertain::UncertainParameter;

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
    let module = out
        .module
        .as_ref()
        .expect("invariant: check() returns only checked modules");
    if module.bodies.is_empty() && module.bifilars.is_empty() {
        return without_chain(args, &out, module);
    }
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
        .map(|(p, (&r, &n))| block(p, r, n))
        .collect();
    let summary = Summary {
        states: m.nstates(),
        inputs: &m.inputs()[q..],
        outputs: &m.outputs()[q..],
        blocks,
    };
    summary.print(args, None);
    Ok(ExitCode::SUCCESS)
}

fn block(p: &UncertainParameter, repetitions: usize, naive: usize) -> Block {
    Block {
        name: p.name.clone(),
        unit: p.unit.clone(),
        nominal: p.nominal,
        lower: p.lower,
        upper: p.upper,
        angle: p.angle,
        repetitions,
        naive,
    }
}

/// A model without bodies has no flight chain: its mechanical LFT is empty (no states, no Δ
/// channel); its uncertain parameters are listed with no repetitions.
fn without_chain(args: &LftArgs, out: &CheckOutput, module: &Module) -> Result<ExitCode, String> {
    let params = Parameters::new(module).map_err(|diagnostics| {
        eprint!(
            "{}",
            skychain_dsl::diagnostic::render(&out.sources, &diagnostics)
        );
        format!("{}: the parameters cannot be lowered", args.file.display())
    })?;
    let blocks = params.uncertain.iter().map(|p| block(p, 0, 0)).collect();
    let summary = Summary {
        states: 0,
        inputs: &[],
        outputs: &[],
        blocks,
    };
    summary.print(
        args,
        Some("no flight chain (the model declares no bodies): 0 mechanical states, no Δ channels; the uncertain parameters enter its transfer functions only (see `skychain robust`)"),
    );
    Ok(ExitCode::SUCCESS)
}

/// What `lft` prints.
struct Summary<'a> {
    states: usize,
    inputs: &'a [String],
    outputs: &'a [String],
    blocks: Vec<Block>,
}

impl Summary<'_> {
    fn print(&self, args: &LftArgs, note: Option<&str>) {
        let total: usize = self.blocks.iter().map(|b| b.repetitions).sum();
        let naive_total: usize = self.blocks.iter().map(|b| b.naive).sum();
        if args.json {
            let mut json = serde_json::json!({
                "states": self.states,
                "inputs": self.inputs,
                "outputs": self.outputs,
                "blocks": self.blocks,
                "total": total,
                "naive_total": naive_total,
            });
            if let Some(note) = note {
                json["chain"] = serde_json::Value::Bool(false);
                json["note"] = serde_json::Value::String(note.to_string());
            }
            println!("{json}");
            return;
        }
        println!("{}: F_u(M(s), Δ)", args.file.display());
        if let Some(note) = note {
            println!("note:    {note}");
        }
        println!("states:  {}", self.states);
        println!("inputs:  {}", self.inputs.join(", "));
        println!("outputs: {}", self.outputs.join(", "));
        println!("Δ blocks ({total} channels; naive realisation {naive_total}):");
        println!(
            "  {:<20} {:>12} {:>26} {:>6} {:>6}",
            "parameter", "nominal", "range", "reps", "naive"
        );
        for b in &self.blocks {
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
    }
}
