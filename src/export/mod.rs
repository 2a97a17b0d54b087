//! `skychain export FILE --format mat|npz|json [--what lft|plant|closed-loop] [--out PATH]`:
//! a model's uncertain system `F_u(M(s), Δ)` (or its nominal plant, or its closed loop) in
//! files that MATLAB (`load`), numpy (`numpy.load`) and scipy (`scipy.io.loadmat`) read
//! directly. This module owns what is exported (the [`Export`] of a model) and its JSON
//! form; [`npy`] writes `.npy`/`.npz`, [`mat`] writes Level 5 MAT-files.
//!
//! Contents, the same keys in every format (README, "export"):
//! - `A`, `B`, `C`, `D`: `M` as dense float64 matrices; its FIRST `n_delta` inputs and
//!   outputs are the Δ channels (`w = Δ z`, the partition of MATLAB's `lft`/`lftdata`),
//!   grouped by block in block order, so `Δ = diag(δ₁ I_{r₁}, …, δ_k I_{r_k})`;
//! - `n_delta`, `n_states`, `states`, `inputs`, `outputs` (names of every channel of `M`;
//!   Δ channels are `w:NAME[j]` and `z:NAME[j]`);
//! - `blocks`: `name`, `unit`, `repetitions`, `nominal`, `lower`, `upper`, `angle`,
//!   `map_p0`, `map_b`, `map_c`: the physical value `p` (SI units, radians) maps to
//!   `δ ∈ [−1, 1]` through `x = (map_p0 + map_b δ)/(1 + map_c δ)`, `x = p` (or
//!   `x = tan(p/2)` when `angle`), i.e. `δ = (x − map_p0)/(map_b − map_c x)`;
//! - `requirements` (closed loop): `name`, `objective`, `bound` and the external input and
//!   output channels each requirement's transfer uses;
//! - `format` (`"skychain-export"`), `version` (1), `what`, `model`.

mod mat;
mod npy;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, ValueEnum};
use faer::Mat;
use serde_json::{Value as Json, json};
use skychain_compiler::lft_model::realize;
use skychain_runtime::StateSpace;
use skychain_runtime::io::system_to_json;
use skychain_runtime::uncertain::{UncertainSystem, normalisation_coefficients};

use crate::model;

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// MATLAB Level 5 MAT-file (`load`, `scipy.io.loadmat`).
    Mat,
    /// numpy archive of `.npy` arrays (`numpy.load`).
    Npz,
    /// One JSON object.
    Json,
}

impl Format {
    fn extension(self) -> &'static str {
        match self {
            Self::Mat => "mat",
            Self::Npz => "npz",
            Self::Json => "json",
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum What {
    /// The mechanics' uncertain model F_u(M, Δ), as `skychain lft` describes it.
    Lft,
    /// The nominal plant (δ = 0, or with `--set`), without Δ: the direct numeric model.
    Plant,
    /// The closed loop with its tunable blocks at their current values, uncertain:
    /// exogenous inputs to regulated outputs (requirements first), Δ channels first.
    ClosedLoop,
}

impl What {
    fn label(self) -> &'static str {
        match self {
            Self::Lft => "lft",
            Self::Plant => "plant",
            Self::ClosedLoop => "closed-loop",
        }
    }
}

#[derive(Args)]
pub struct ExportArgs {
    /// The `.chain` model.
    pub file: PathBuf,
    /// File format (default: from the extension of `--out`).
    #[arg(long, value_enum)]
    pub format: Option<Format>,
    /// What to export.
    #[arg(long, value_enum, default_value_t = What::Lft)]
    pub what: What,
    /// With `--what plant`: set a parameter to a value in SI units (radians for angles).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = model::parse_assignment)]
    pub set: Vec<(String, f64)>,
    /// Output file (default: `<model>.mat` / `<model>.npz` in the current directory, JSON
    /// on stdout; `-` for stdout, JSON only).
    #[arg(long, value_name = "PATH")]
    pub out: Option<PathBuf>,
}

/// One Δ block: a real parameter repeated `repetitions` times.
struct Block {
    name: String,
    unit: String,
    repetitions: usize,
    nominal: f64,
    lower: f64,
    upper: f64,
    angle: bool,
    /// `x = (p0 + b δ)/(1 + c δ)` (`x` the value, or `tan(θ/2)` for an angle).
    map: (f64, f64, f64),
}

/// A requirement's transfer: channels index the external inputs and outputs (after the
/// Δ channels), 0-based.
struct Req {
    name: String,
    objective: bool,
    bound: Option<f64>,
    inputs: Vec<usize>,
    outputs: Vec<usize>,
}

/// What one export writes (see the module documentation).
struct Export {
    what: What,
    model: String,
    /// `M`, Δ channels first, every channel named.
    m: StateSpace,
    n_delta: usize,
    blocks: Vec<Block>,
    requirements: Vec<Req>,
}

/// `M` with its Δ channels grouped by parameter in parameter order (a permutation of the
/// first `q` inputs and outputs, which leaves `F_u(M, Δ)` unchanged) and named
/// `w:NAME[j]` / `z:NAME[j]`, and the blocks.
fn from_uncertain(sys: &UncertainSystem) -> Result<(StateSpace, Vec<Block>), String> {
    let m = sys.interconnection();
    let q = sys.nchannels();
    let channels = sys.channels();
    let mut perm: Vec<usize> = (0..q).collect();
    perm.sort_by_key(|&j| channels[j]);
    let col = |j: usize| if j < q { perm[j] } else { j };
    let (a, b, c, d) = (m.a(), m.b(), m.c(), m.d());
    let b = Mat::from_fn(b.nrows(), b.ncols(), |i, j| b[(i, col(j))]);
    let c = Mat::from_fn(c.nrows(), c.ncols(), |i, j| c[(col(i), j)]);
    let d = Mat::from_fn(d.nrows(), d.ncols(), |i, j| d[(col(i), col(j))]);
    let params = sys.parameters();
    let mut count = vec![0usize; params.len()];
    let mut ins = Vec::with_capacity(m.ninputs());
    let mut outs = Vec::with_capacity(m.noutputs());
    for &j in &perm {
        let k = channels[j];
        count[k] += 1;
        ins.push(format!("w:{}[{}]", params[k].name, count[k]));
        outs.push(format!("z:{}[{}]", params[k].name, count[k]));
    }
    ins.extend(m.inputs()[q..].iter().cloned());
    outs.extend(m.outputs()[q..].iter().cloned());
    let m = StateSpace::new(a.to_owned(), b, c, d)
        .and_then(|s| s.with_inputs(ins))
        .and_then(|s| s.with_outputs(outs))
        .and_then(|s| s.with_states(m.states().iter().cloned()))
        .map_err(|e| e.to_string())?;
    let blocks = params
        .iter()
        .zip(count)
        .map(|(p, r)| {
            let (nom, lo, hi) = p.mapped_range();
            Block {
                name: p.name.clone(),
                unit: p.unit.clone(),
                repetitions: r,
                nominal: p.nominal,
                lower: p.lower,
                upper: p.upper,
                angle: p.angle,
                map: normalisation_coefficients(nom, lo, hi),
            }
        })
        .collect();
    Ok((m, blocks))
}

/// Fails with a clear message for a model without mechanics (nothing to lower to `M`).
fn require_mechanics(out: &skychain_dsl::CheckOutput, path: &Path) -> Result<(), String> {
    let module = out
        .module
        .as_ref()
        .expect("invariant: check() returns only checked modules");
    if module.bodies.is_empty() && module.bifilars.is_empty() {
        return Err(format!(
            "{}: the model has no mechanics (no body), so no mechanical LFT or plant; export its closed loop with --what closed-loop",
            path.display()
        ));
    }
    Ok(())
}

fn build(args: &ExportArgs) -> Result<Export, String> {
    let path = &args.file;
    let model = path.display().to_string();
    if !args.set.is_empty() && args.what != What::Plant {
        return Err(
            "--set applies to --what plant (the LFT and the closed loop cover the whole parameter box)"
                .into(),
        );
    }
    match args.what {
        What::Lft => {
            let out = model::check(path)?;
            require_mechanics(&out, path)?;
            let mech = model::mechanics(&out, path)?;
            let lft = realize(&mech.symbolic, mech.parameters.uncertain.clone())
                .map_err(|e| format!("{}: {e}", path.display()))?;
            let (m, blocks) = from_uncertain(&lft.system)?;
            Ok(Export {
                what: args.what,
                model,
                n_delta: lft.system.nchannels(),
                m,
                blocks,
                requirements: Vec::new(),
            })
        }
        What::Plant => {
            let out = model::check(path)?;
            require_mechanics(&out, path)?;
            let mech = model::mechanics(&out, path)?;
            let m = mech
                .numeric_with(&args.set)
                .and_then(|n| n.to_state_space().map_err(|e| e.to_string()))
                .map_err(|e| format!("{}: {e}", path.display()))?;
            Ok(Export {
                what: args.what,
                model,
                m,
                n_delta: 0,
                blocks: Vec::new(),
                requirements: Vec::new(),
            })
        }
        What::ClosedLoop => {
            let plant = crate::analyze::load_plant(path)?;
            if plant.nexogenous() == 0 || plant.nregulated() == 0 {
                return Err(format!(
                    "{}: the model has no closed loop to export (no input or no requirement, output or signal)",
                    path.display()
                ));
            }
            let closed = plant.closed_loop().map_err(|e| e.to_string())?;
            let (m, blocks) = from_uncertain(&closed)?;
            let requirements = plant
                .requirements
                .iter()
                .map(|r| Req {
                    name: r.name.clone(),
                    objective: r.objective,
                    bound: r.bound,
                    inputs: r.inputs.clone(),
                    outputs: r.outputs.clone(),
                })
                .collect();
            Ok(Export {
                what: args.what,
                model,
                n_delta: closed.nchannels(),
                m,
                blocks,
                requirements,
            })
        }
    }
}

/// Row-major entries of a matrix.
fn rows(m: faer::MatRef<'_, f64>) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|i| (0..m.ncols()).map(move |j| m[(i, j)]))
        .collect()
}

/// A numpy array (see [`npy::npy`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Array {
    /// 2-D float64, `data` row-major.
    Matrix {
        rows: usize,
        cols: usize,
        data: Vec<f64>,
    },
    /// 1-D float64.
    Reals(Vec<f64>),
    /// 0-d int64.
    Int(usize),
    /// 1-D int64.
    Ints(Vec<usize>),
    /// 1-D (`cols = None`) or 2-D bool, `data` row-major.
    Bools {
        rows: usize,
        cols: Option<usize>,
        data: Vec<bool>,
    },
    /// 0-d unicode string.
    Str(String),
    /// 1-D unicode strings.
    Strings(Vec<String>),
}

impl Export {
    fn n_external(&self) -> (usize, usize) {
        (
            self.m.ninputs() - self.n_delta,
            self.m.noutputs() - self.n_delta,
        )
    }

    fn to_json(&self) -> Json {
        let mut value = system_to_json(&self.m);
        let obj = value
            .as_object_mut()
            .expect("invariant: system_to_json gives an object");
        let blocks: Vec<Json> = self
            .blocks
            .iter()
            .map(|b| {
                json!({
                    "name": b.name, "unit": b.unit, "repetitions": b.repetitions,
                    "nominal": b.nominal, "lower": b.lower, "upper": b.upper, "angle": b.angle,
                    "map_p0": b.map.0, "map_b": b.map.1, "map_c": b.map.2,
                })
            })
            .collect();
        let reqs: Vec<Json> = self
            .requirements
            .iter()
            .map(|r| {
                json!({
                    "name": r.name, "objective": r.objective, "bound": r.bound,
                    "inputs": r.inputs, "outputs": r.outputs,
                })
            })
            .collect();
        for (k, v) in [
            ("format", json!("skychain-export")),
            ("version", json!(1)),
            ("what", json!(self.what.label())),
            ("model", json!(self.model)),
            ("n_delta", json!(self.n_delta)),
            ("n_states", json!(self.m.nstates())),
            ("states", json!(self.m.states())),
            ("inputs", json!(self.m.inputs())),
            ("outputs", json!(self.m.outputs())),
            ("blocks", Json::Array(blocks)),
            ("requirements", Json::Array(reqs)),
        ] {
            obj.insert(k.to_string(), v);
        }
        value
    }

    fn matrices(&self) -> [(&'static str, usize, usize, Vec<f64>); 4] {
        let m = &self.m;
        let (n, nu, ny) = (m.nstates(), m.ninputs(), m.noutputs());
        [
            ("A", n, n, rows(m.a())),
            ("B", n, nu, rows(m.b())),
            ("C", ny, n, rows(m.c())),
            ("D", ny, nu, rows(m.d())),
        ]
    }

    /// Incidence of each requirement on the external inputs (or outputs), row-major.
    fn incidence(&self, outputs: bool) -> (usize, Vec<bool>) {
        let (nu, ny) = self.n_external();
        let n = if outputs { ny } else { nu };
        let mut data = vec![false; self.requirements.len() * n];
        for (i, r) in self.requirements.iter().enumerate() {
            for &j in if outputs { &r.outputs } else { &r.inputs } {
                data[i * n + j] = true;
            }
        }
        (n, data)
    }

    fn to_npz(&self) -> Result<Vec<u8>, String> {
        let mut arrays: Vec<(&str, Array)> = vec![
            ("format", Array::Str("skychain-export".into())),
            ("version", Array::Int(1)),
            ("what", Array::Str(self.what.label().into())),
            ("model", Array::Str(self.model.clone())),
        ];
        for (name, r, c, data) in self.matrices() {
            arrays.push((
                name,
                Array::Matrix {
                    rows: r,
                    cols: c,
                    data,
                },
            ));
        }
        let b = &self.blocks;
        let reals = |f: &dyn Fn(&Block) -> f64| Array::Reals(b.iter().map(f).collect());
        arrays.extend([
            ("n_delta", Array::Int(self.n_delta)),
            ("n_states", Array::Int(self.m.nstates())),
            ("states", Array::Strings(self.m.states().to_vec())),
            ("inputs", Array::Strings(self.m.inputs().to_vec())),
            ("outputs", Array::Strings(self.m.outputs().to_vec())),
            (
                "blocks_name",
                Array::Strings(b.iter().map(|x| x.name.clone()).collect()),
            ),
            (
                "blocks_unit",
                Array::Strings(b.iter().map(|x| x.unit.clone()).collect()),
            ),
            (
                "blocks_repetitions",
                Array::Ints(b.iter().map(|x| x.repetitions).collect()),
            ),
            ("blocks_nominal", reals(&|x| x.nominal)),
            ("blocks_lower", reals(&|x| x.lower)),
            ("blocks_upper", reals(&|x| x.upper)),
            (
                "blocks_angle",
                Array::Bools {
                    rows: b.len(),
                    cols: None,
                    data: b.iter().map(|x| x.angle).collect(),
                },
            ),
            ("blocks_map_p0", reals(&|x| x.map.0)),
            ("blocks_map_b", reals(&|x| x.map.1)),
            ("blocks_map_c", reals(&|x| x.map.2)),
        ]);
        let r = &self.requirements;
        let (nu, inputs) = self.incidence(false);
        let (ny, outputs) = self.incidence(true);
        arrays.extend([
            (
                "requirements_name",
                Array::Strings(r.iter().map(|x| x.name.clone()).collect()),
            ),
            (
                "requirements_objective",
                Array::Bools {
                    rows: r.len(),
                    cols: None,
                    data: r.iter().map(|x| x.objective).collect(),
                },
            ),
            (
                "requirements_bound",
                Array::Reals(r.iter().map(|x| x.bound.unwrap_or(f64::NAN)).collect()),
            ),
            (
                "requirements_inputs",
                Array::Bools {
                    rows: r.len(),
                    cols: Some(nu),
                    data: inputs,
                },
            ),
            (
                "requirements_outputs",
                Array::Bools {
                    rows: r.len(),
                    cols: Some(ny),
                    data: outputs,
                },
            ),
        ]);
        npy::npz(&arrays)
    }

    fn to_mat(&self) -> Vec<u8> {
        use mat::Value;
        let scalar = |x: f64| Value::Double {
            rows: 1,
            cols: 1,
            data: vec![x],
        };
        let row = |v: Vec<f64>| Value::Double {
            rows: 1,
            cols: v.len(),
            data: v,
        };
        let logical = |b: bool| Value::Logical {
            rows: 1,
            cols: 1,
            data: vec![b],
        };
        let names = |v: &[String]| Value::Cell(v.iter().cloned().map(Value::Char).collect());
        let mut vars: Vec<(&str, Value)> = vec![
            ("format", Value::Char("skychain-export".into())),
            ("version", scalar(1.0)),
            ("what", Value::Char(self.what.label().into())),
            ("model", Value::Char(self.model.clone())),
        ];
        for (name, r, c, data) in self.matrices() {
            vars.push((
                name,
                Value::Double {
                    rows: r,
                    cols: c,
                    data,
                },
            ));
        }
        let fields = |f: &[&str]| f.iter().map(|s| (*s).to_string()).collect::<Vec<_>>();
        let blocks = Value::Struct {
            fields: fields(&[
                "name",
                "unit",
                "repetitions",
                "nominal",
                "lower",
                "upper",
                "angle",
                "map_p0",
                "map_b",
                "map_c",
            ]),
            elements: self
                .blocks
                .iter()
                .map(|b| {
                    vec![
                        Value::Char(b.name.clone()),
                        Value::Char(b.unit.clone()),
                        scalar(b.repetitions as f64),
                        scalar(b.nominal),
                        scalar(b.lower),
                        scalar(b.upper),
                        logical(b.angle),
                        scalar(b.map.0),
                        scalar(b.map.1),
                        scalar(b.map.2),
                    ]
                })
                .collect(),
        };
        // MATLAB indices are 1-based.
        let one_based = |v: &[usize]| row(v.iter().map(|&j| (j + 1) as f64).collect());
        let requirements = Value::Struct {
            fields: fields(&["name", "objective", "bound", "inputs", "outputs"]),
            elements: self
                .requirements
                .iter()
                .map(|r| {
                    vec![
                        Value::Char(r.name.clone()),
                        logical(r.objective),
                        scalar(r.bound.unwrap_or(f64::NAN)),
                        one_based(&r.inputs),
                        one_based(&r.outputs),
                    ]
                })
                .collect(),
        };
        vars.extend([
            ("n_delta", scalar(self.n_delta as f64)),
            ("n_states", scalar(self.m.nstates() as f64)),
            ("states", names(self.m.states())),
            ("inputs", names(self.m.inputs())),
            ("outputs", names(self.m.outputs())),
            ("blocks", blocks),
            ("requirements", requirements),
        ]);
        let description = format!(
            "Platform: skychain {}, {} of {}",
            env!("CARGO_PKG_VERSION"),
            self.what.label(),
            self.model
        );
        mat::mat_file(&description, &vars)
    }
}

fn infer_format(out: Option<&Path>) -> Result<Format, String> {
    let ext = out
        .and_then(|p| p.extension())
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("mat") => Ok(Format::Mat),
        Some("npz") => Ok(Format::Npz),
        Some("json") => Ok(Format::Json),
        _ => Err("give --format mat, npz or json (or an --out file ending in one of them)".into()),
    }
}

pub fn run(args: &ExportArgs) -> Result<ExitCode, String> {
    let format = match args.format {
        Some(f) => f,
        None => infer_format(args.out.as_deref())?,
    };
    let to_stdout = match &args.out {
        Some(p) => p.as_os_str() == "-",
        None => format == Format::Json,
    };
    if to_stdout && format != Format::Json {
        return Err(format!(
            "--format {}: a binary file goes to a file, not stdout (give --out PATH)",
            format.extension()
        ));
    }
    let export = build(args)?;
    let bytes = match format {
        Format::Json => {
            let mut text = export.to_json().to_string();
            text.push('\n');
            text.into_bytes()
        }
        Format::Npz => export.to_npz()?,
        Format::Mat => export.to_mat(),
    };
    if to_stdout {
        use std::io::Write;
        std::io::stdout()
            .write_all(&bytes)
            .map_err(|e| format!("stdout: {e}"))?;
        return Ok(ExitCode::SUCCESS);
    }
    let path = match &args.out {
        Some(p) => p.clone(),
        None => {
            let stem = args
                .file
                .file_stem()
                .map_or_else(|| "model".into(), |s| s.to_string_lossy().to_string());
            PathBuf::from(format!("{stem}.{}", format.extension()))
        }
    };
    std::fs::write(&path, &bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    let (nu, ny) = export.n_external();
    println!(
        "wrote {} ({} of {}: {} states, {} Δ channels in {} blocks, {} inputs, {} outputs)",
        path.display(),
        export.what.label(),
        export.model,
        export.m.nstates(),
        export.n_delta,
        export.blocks.len(),
        nu,
        ny
    );
    Ok(ExitCode::SUCCESS)
}
