//! `skychain report FILE [--out DIR]`: the whole study of a model in one run, written as one
//! self-contained HTML page (`DIR/report.html`, figures inlined) and as Markdown
//! (`DIR/report.md`, figures in `DIR/figures/`).
//!
//! This module owns the study's plan and its execution. Each step is one of the documented
//! commands run as a child process of this executable with `--json` — `modes`, `lft`,
//! `analyze` (nominal and seeded samples, σ plots), `robust` (worst-case lower bounds, and
//! with `--upper` the certified upper bounds, with `--stability` the robust stability
//! margin), `simulate` (LOS error, RPE/APE, gondola PSD),
//! `tune` (its tuned model written to `DIR/tuned.chain`), then `analyze`, `robust` and
//! `simulate` again on the tuned model — so that every number of the report is what the
//! command printed, its JSON is kept in `DIR/data/STEP.json`, and the report's last section
//! lists the commands that reproduce each step. Every figure comes from the same run. A step
//! that fails is reported in its section (with the command's message) and the others go on;
//! the exit code is then non-zero. [`render`] turns the collected results into the
//! document.
//!
//! JSON (`--json`, also written as `DIR/report.json`), stable keys: `model`, `title`,
//! `html`, `markdown` (files written), `steps` [{`key`, `command` [arguments], `ok`,
//! `seconds`, `error` (the step's last stderr line, or `null`)}], `seconds`.

mod doc;
mod render;

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;
use serde_json::Value;

use crate::model;

#[derive(Args)]
pub struct ReportArgs {
    /// The `.chain` model.
    file: PathBuf,
    /// Directory of the report (created): report.html, report.md, figures/, data/
    /// [default: `MODEL-report` in the current directory].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Random samples of the uncertain parameters for the sampled γ and the σ plots.
    #[arg(long, default_value_t = 100)]
    samples: usize,
    /// Seed of every random choice of the study (samples, worst-case starts, noises, tuning).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Simulated duration of the time-domain runs (s).
    #[arg(long, default_value_t = 3600.0)]
    duration: f64,
    /// Also compute the certified (mixed-μ) upper bounds of the worst-case gains (slow on
    /// large models: minutes per requirement).
    #[arg(long)]
    upper: bool,
    /// Also compute the robust stability margin (`robstab`; slow on large models).
    #[arg(long)]
    stability: bool,
    /// Skip the worst-case (robust) analyses.
    #[arg(long)]
    no_robust: bool,
    /// Skip the tuning (the report then covers the model's controller only).
    #[arg(long)]
    no_tune: bool,
    /// Rounds of the tuning's active-scenario loop.
    #[arg(long, default_value_t = 2)]
    tune_rounds: usize,
    /// Random points of the tuning's worst-case search per round.
    #[arg(long, default_value_t = 16)]
    tune_samples: usize,
    /// One JSON object on stdout (also written as DIR/report.json).
    #[arg(long)]
    json: bool,
}

/// What one step gave: its command's JSON, or the reason it failed.
pub struct Outcome {
    pub key: &'static str,
    pub args: Vec<String>,
    pub seconds: f64,
    pub result: Result<Value, String>,
}

impl Outcome {
    /// The JSON when the step succeeded.
    pub fn value(&self) -> Option<&Value> {
        self.result.as_ref().ok()
    }
}

/// The results of the study of one controller.
pub struct ControllerStudy {
    pub analyze: Outcome,
    pub robust: Option<Outcome>,
    pub simulate: Outcome,
}

/// Everything the document is made of.
pub struct Study {
    pub model: String,
    pub title: String,
    pub summary: String,
    pub samples: usize,
    pub seed: u64,
    pub modes: Option<Outcome>,
    pub lft: Option<Outcome>,
    pub initial: ControllerStudy,
    pub tune: Option<Outcome>,
    pub tuned: Option<ControllerStudy>,
    pub upper: bool,
}

impl ControllerStudy {
    fn outcomes(&self) -> impl Iterator<Item = &Outcome> {
        std::iter::once(&self.analyze)
            .chain(self.robust.iter())
            .chain(std::iter::once(&self.simulate))
    }
}

impl Study {
    /// The steps in the order they ran.
    fn outcomes(&self) -> Vec<&Outcome> {
        let mut v: Vec<&Outcome> = Vec::new();
        v.extend(self.modes.iter());
        v.extend(self.lft.iter());
        v.extend(self.initial.outcomes());
        v.extend(self.tune.iter());
        if let Some(t) = &self.tuned {
            v.extend(t.outcomes());
        }
        v
    }
}

#[derive(Serialize)]
struct StepJson<'a> {
    key: &'a str,
    command: &'a [String],
    ok: bool,
    seconds: f64,
    error: Option<&'a str>,
}

/// Runs the steps as children of this executable, with a progress line on a terminal.
struct Runner {
    exe: PathBuf,
    data: PathBuf,
    bar: ProgressBar,
}

impl Runner {
    fn step(&self, key: &'static str, args: Vec<String>) -> Outcome {
        self.bar
            .set_message(format!("{key}: skychain {}", args.join(" ")));
        let t0 = Instant::now();
        let output = Command::new(&self.exe)
            .args(&args)
            .stdin(Stdio::null())
            .output();
        let seconds = t0.elapsed().as_secs_f64();
        self.bar.inc(1);
        let result = match output {
            Err(e) => Err(format!("cannot run {}: {e}", self.exe.display())),
            Ok(out) => {
                let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
                if out.status.success() {
                    let text = String::from_utf8_lossy(&out.stdout);
                    let _ = std::fs::write(self.data.join(format!("{key}.json")), text.as_bytes());
                    serde_json::from_str::<Value>(text.trim())
                        .map_err(|e| format!("the command's JSON does not parse: {e}"))
                } else {
                    let _ = std::fs::write(self.data.join(format!("{key}.err")), &stderr);
                    // The command's own diagnostics, for the person at the terminal.
                    self.bar.suspend(|| eprint!("{stderr}"));
                    let last = stderr
                        .lines()
                        .rev()
                        .find(|l| !l.trim().is_empty())
                        .unwrap_or("failed without a message")
                        .trim()
                        .to_string();
                    Err(last)
                }
            }
        };
        Outcome {
            key,
            args,
            seconds,
            result,
        }
    }
}

fn path_arg(p: &Path) -> String {
    p.display().to_string()
}

pub fn run(args: &ReportArgs) -> Result<ExitCode, String> {
    let start = Instant::now();
    if !(args.duration.is_finite() && args.duration > 0.0) {
        return Err(format!(
            "--duration must be positive, got {}",
            args.duration
        ));
    }
    // The model must check before anything runs: its diagnostics are the user's first need.
    let checked = model::check(&args.file)?;
    let module = checked
        .module
        .as_ref()
        .expect("invariant: check() returns only checked modules");
    let stem = args
        .file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let title = module
        .title
        .clone()
        .or_else(|| module.name.clone())
        .unwrap_or_else(|| stem.clone());
    let has_chain = !module.bodies.is_empty();
    if module.requirements.is_empty() {
        return Err(format!(
            "{}: the model has no requirement: nothing to report on (see `skychain modes` and `skychain lft` for its mechanics)",
            args.file.display()
        ));
    }
    // The closed loop too: every later step needs it, so its diagnostics are shown once.
    let plant = model::plant(&checked, &args.file)?;
    let has_tunables = !plant.tunables.is_empty();
    let summary = module.summary();
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{stem}-report")));
    let out = out_dir.as_path();

    let data = out.join("data");
    for dir in [out, &data] {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this executable: {e}"))?;
    let tune = has_tunables && !args.no_tune;
    let per_controller = 2 + usize::from(!args.no_robust);
    let total =
        2 * usize::from(has_chain) + per_controller * (1 + usize::from(tune)) + usize::from(tune);
    let bar = if args.json || !std::io::stderr().is_terminal() {
        ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::hidden())
    } else {
        let bar = ProgressBar::new(total as u64);
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} {elapsed_precise} step {pos}/{len}: {wide_msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        bar.enable_steady_tick(Duration::from_millis(200));
        bar
    };
    let runner = Runner {
        exe,
        data,
        bar: bar.clone(),
    };
    let file = path_arg(&args.file);
    let seed = args.seed.to_string();

    let (modes, lft) = if has_chain {
        (
            Some(runner.step("modes", vec!["modes".into(), file.clone(), "--json".into()])),
            Some(runner.step("lft", vec!["lft".into(), file.clone(), "--json".into()])),
        )
    } else {
        (None, None)
    };

    let study_of = |label: &'static [&'static str; 3], model: &str, figures: &str| {
        let fig = path_arg(&out.join("figures").join(figures));
        let analyze = runner.step(
            label[0],
            vec![
                "analyze".into(),
                model.to_string(),
                "--samples".into(),
                args.samples.to_string(),
                "--seed".into(),
                seed.clone(),
                "--plot".into(),
                fig.clone(),
                "--json".into(),
            ],
        );
        let robust = (!args.no_robust).then(|| {
            let mut a = vec![
                "robust".into(),
                model.to_string(),
                "--seed".into(),
                seed.clone(),
            ];
            if !args.upper {
                a.push("--no-upper".into());
            }
            if !args.stability {
                a.push("--no-stability".into());
            }
            a.push("--json".into());
            runner.step(label[1], a)
        });
        let simulate = runner.step(
            label[2],
            vec![
                "simulate".into(),
                model.to_string(),
                "--duration".into(),
                args.duration.to_string(),
                "--seed".into(),
                seed.clone(),
                "--plot".into(),
                fig,
                "--json".into(),
            ],
        );
        ControllerStudy {
            analyze,
            robust,
            simulate,
        }
    };

    let initial = study_of(
        &["analyze-initial", "robust-initial", "simulate-initial"],
        &file,
        "initial",
    );
    let tuned_file = out.join("tuned.chain");
    let tune_outcome = tune.then(|| {
        runner.step(
            "tune",
            vec![
                "tune".into(),
                file.clone(),
                "--seed".into(),
                seed.clone(),
                "--max-rounds".into(),
                args.tune_rounds.to_string(),
                "--samples".into(),
                args.tune_samples.to_string(),
                "--out".into(),
                path_arg(&tuned_file),
                "--json".into(),
            ],
        )
    });
    let tuned = match &tune_outcome {
        Some(o) if o.result.is_ok() => Some(study_of(
            &["analyze-tuned", "robust-tuned", "simulate-tuned"],
            &path_arg(&tuned_file),
            "tuned",
        )),
        _ => None,
    };
    bar.finish_and_clear();

    let study = Study {
        model: file,
        title,
        summary,
        samples: args.samples,
        seed: args.seed,
        modes,
        lft,
        initial,
        tune: tune_outcome,
        tuned,
        upper: args.upper,
    };
    let blocks = render::document(&study, out);
    let html_path = out.join("report.html");
    let md_path = out.join("report.md");
    std::fs::write(&html_path, doc::html(&study.title, &blocks, out))
        .map_err(|e| format!("{}: {e}", html_path.display()))?;
    std::fs::write(&md_path, doc::markdown(&blocks))
        .map_err(|e| format!("{}: {e}", md_path.display()))?;

    let outcomes = study.outcomes();
    let steps: Vec<StepJson> = outcomes
        .iter()
        .map(|o| StepJson {
            key: o.key,
            command: &o.args,
            ok: o.result.is_ok(),
            seconds: o.seconds,
            error: o.result.as_ref().err().map(String::as_str),
        })
        .collect();
    let json = serde_json::json!({
        "model": study.model,
        "title": study.title,
        "html": path_arg(&html_path),
        "markdown": path_arg(&md_path),
        "steps": steps,
        "seconds": start.elapsed().as_secs_f64(),
    });
    let json_path = out.join("report.json");
    std::fs::write(&json_path, format!("{json}\n"))
        .map_err(|e| format!("{}: {e}", json_path.display()))?;
    let failed: Vec<&&Outcome> = outcomes.iter().filter(|o| o.result.is_err()).collect();
    if args.json {
        println!("{json}");
    } else {
        for o in &outcomes {
            println!(
                "{:<18} {:>8.1} s  {}",
                o.key,
                o.seconds,
                match &o.result {
                    Ok(_) => "ok".to_string(),
                    Err(e) => format!("FAILED: {e}"),
                }
            );
        }
        println!("wrote {}", html_path.display());
        println!("wrote {}", md_path.display());
    }
    if failed.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "error: {} step(s) failed: {} (the report says why)",
            failed.len(),
            failed.iter().map(|o| o.key).collect::<Vec<_>>().join(", ")
        );
        Ok(ExitCode::FAILURE)
    }
}
