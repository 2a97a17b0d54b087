//! End-to-end tests of `skychain export`: every format read back in Python, on the compound
//! pendulum (LFT, plant, plant with `--set`), FIREBall (LFT) and tune_axis (closed loop).
//!
//! For each model and `--what`, the binary writes the JSON, `.npz` and `.mat` files; a
//! Python script (numpy for JSON and `.npz`, `scipy.io.loadmat` for `.mat`) reads them,
//! checks that the three carry the same matrices (bit for bit), names and Δ blocks, that
//! the documented normalisation maps nominal/lower/upper to δ = 0/−1/1, then builds
//! `Δ = diag(δ_i I_{r_i})` in the exported block order, closes the upper LFT and evaluates
//! `C (jωI − A)⁻¹ B + D` with `numpy.linalg.solve` at 20 frequencies, at δ = 0 and at a
//! random δ in the box. skychain's own response at the same points comes from the
//! runtime in this process (`UncertainSystem::at_delta`, `StateSpace::eval`); the two
//! agree to a relative 1e-10 (Frobenius norm, per frequency).
//!
//! python3 with numpy and scipy is required: the test fails (it does not skip) without.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use faer::c64;
use skychain_compiler::lft_model::realize;
use skychain_compiler::lower::{Mechanics, generalized_plant};
use skychain_dsl::source::FsLoader;
use skychain_runtime::StateSpace;
use skychain_runtime::robust::sample_delta;
use skychain_runtime::uncertain::UncertainSystem;

fn skychain(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_skychain"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the skychain binary runs")
}

fn root(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("skychain-export-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch directory");
    dir
}

/// Fails with a clear message when python3, numpy or scipy is missing.
fn require_python() {
    let out = Command::new("python3")
        .args([
            "-c",
            "import numpy, scipy.io; print(numpy.__version__, scipy.__version__)",
        ])
        .output();
    match out {
        Ok(o) if o.status.success() => {}
        Ok(o) => panic!(
            "cli_export needs python3 with numpy and scipy (`pip install numpy scipy`): {}",
            String::from_utf8_lossy(&o.stderr)
        ),
        Err(e) => panic!("cli_export needs python3 with numpy and scipy; python3 cannot run: {e}"),
    }
}

const OMEGAS: usize = 20;

/// 20 frequencies from 0.01 to 100 rad/s, off every grid point a model could pin a pole on.
fn omegas() -> Vec<f64> {
    (0..OMEGAS)
        .map(|i| 10f64.powf(-2.0 + 4.0 * i as f64 / (OMEGAS - 1) as f64) * 1.0137)
        .collect()
}

/// skychain's response of `sys` at each frequency: `[re, im]` as nested row arrays.
fn response(sys: &StateSpace, omegas: &[f64]) -> serde_json::Value {
    let mut re = Vec::new();
    let mut im = Vec::new();
    for &w in omegas {
        let g = sys.eval(c64::new(0.0, w)).expect("no pole on the axis");
        let part = |f: fn(&c64) -> f64| -> Vec<Vec<f64>> {
            (0..g.nrows())
                .map(|i| (0..g.ncols()).map(|j| f(&g[(i, j)])).collect())
                .collect()
        };
        re.push(part(|z| z.re));
        im.push(part(|z| z.im));
    }
    serde_json::json!({ "re": re, "im": im })
}

/// Exports `file` in the three formats into `dir`, returns the JSON export.
fn export_all(file: &str, what: &str, extra: &[&str], dir: &Path, tag: &str) -> serde_json::Value {
    for ext in ["json", "npz", "mat"] {
        let out = dir.join(format!("{tag}.{ext}"));
        let out = out.to_str().expect("a UTF-8 path");
        let mut args = vec![
            "export", file, "--what", what, "--format", ext, "--out", out,
        ];
        args.extend_from_slice(extra);
        let o = skychain(&args);
        assert!(
            o.status.success(),
            "export {file} {what} {ext}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let text = std::fs::read_to_string(dir.join(format!("{tag}.json"))).expect("the JSON export");
    serde_json::from_str(&text).expect("one JSON object")
}

/// One case for the script: exported files `tag.*`, points δ and skychain's responses.
fn case(tag: &str, deltas: &[Vec<f64>], systems: &[StateSpace]) -> serde_json::Value {
    let w = omegas();
    serde_json::json!({
        "tag": tag,
        "omegas": w,
        "points": deltas.iter().zip(systems).map(|(d, s)| {
            let mut r = response(s, &w);
            r["delta"] = serde_json::json!(d);
            r
        }).collect::<Vec<_>>(),
    })
}

const SCRIPT: &str = r#"
import json, sys
import numpy as np
from scipy.io import loadmat

def mstr(x):
    x = np.asarray(x).ravel()
    return str(x[0]) if x.size else ''

def load_json(path):
    d = json.load(open(path))
    nx, nu, ny = d['n_states'], len(d['inputs']), len(d['outputs'])
    mat = lambda k, r, c: np.array(d[k], dtype=float).reshape(r, c)
    b = d['blocks']
    return dict(A=mat('A', nx, nx), B=mat('B', nx, nu), C=mat('C', ny, nx), D=mat('D', ny, nu),
                n_delta=d['n_delta'], n_states=nx, states=d['states'], inputs=d['inputs'],
                outputs=d['outputs'], what=d['what'],
                names=[x['name'] for x in b], units=[x['unit'] for x in b],
                reps=[x['repetitions'] for x in b], angle=[x['angle'] for x in b],
                **{k: [float(x[k]) for x in b] for k in ['nominal', 'lower', 'upper', 'map_p0', 'map_b', 'map_c']},
                req_names=[r['name'] for r in d['requirements']],
                req_inputs=[sorted(r['inputs']) for r in d['requirements']],
                req_outputs=[sorted(r['outputs']) for r in d['requirements']])

def load_npz(path):
    z = np.load(path)  # allow_pickle=False: everything is a plain array
    for k in 'ABCD':
        assert z[k].dtype == np.float64 and z[k].ndim == 2, k
    return dict(A=z['A'], B=z['B'], C=z['C'], D=z['D'], n_delta=int(z['n_delta']),
                n_states=int(z['n_states']), states=list(z['states']), inputs=list(z['inputs']),
                outputs=list(z['outputs']), what=str(z['what']),
                names=list(z['blocks_name']), units=list(z['blocks_unit']),
                reps=[int(r) for r in z['blocks_repetitions']], angle=[bool(a) for a in z['blocks_angle']],
                **{k: [float(x) for x in z['blocks_' + k]] for k in ['nominal', 'lower', 'upper', 'map_p0', 'map_b', 'map_c']},
                req_names=list(z['requirements_name']),
                req_inputs=[list(np.flatnonzero(r)) for r in z['requirements_inputs']],
                req_outputs=[list(np.flatnonzero(r)) for r in z['requirements_outputs']])

def load_mat(path):
    m = loadmat(path)
    for k in 'ABCD':
        assert m[k].dtype == np.float64 and m[k].ndim == 2, k
    cell = lambda c: [mstr(x) for x in np.asarray(c).ravel()]
    blocks = list(m['blocks'].ravel()) if m['blocks'].size else []
    reqs = list(m['requirements'].ravel()) if m['requirements'].size else []
    num = lambda x: float(np.asarray(x).ravel()[0])
    idx = lambda x: sorted(int(i) - 1 for i in np.asarray(x).ravel())
    nx = int(num(m['n_states']))
    shape = lambda k, r, c: m[k].reshape(r, c)
    ins, outs = cell(m['inputs']), cell(m['outputs'])
    return dict(A=shape('A', nx, nx), B=shape('B', nx, len(ins)), C=shape('C', len(outs), nx),
                D=shape('D', len(outs), len(ins)), n_delta=int(num(m['n_delta'])), n_states=nx,
                states=cell(m['states']), inputs=ins, outputs=outs, what=mstr(m['what']),
                names=[mstr(b['name']) for b in blocks], units=[mstr(b['unit']) for b in blocks],
                reps=[int(num(b['repetitions'])) for b in blocks],
                angle=[bool(num(b['angle'])) for b in blocks],
                **{k: [num(b[k]) for b in blocks] for k in ['nominal', 'lower', 'upper', 'map_p0', 'map_b', 'map_c']},
                req_names=[mstr(r['name']) for r in reqs],
                req_inputs=[idx(r['inputs']) for r in reqs],
                req_outputs=[idx(r['outputs']) for r in reqs])

def to_delta(e, k, p):
    x = np.tan(p / 2) if e['angle'][k] else p
    return (x - e['map_p0'][k]) / (e['map_b'][k] - e['map_c'][k] * x)

def close(e, delta):
    q = e['n_delta']
    A, B, C, D = e['A'], e['B'], e['C'], e['D']
    assert sum(e['reps']) == q and len(delta) == len(e['reps'])
    dd = np.concatenate([np.full(r, d) for r, d in zip(e['reps'], delta)] + [np.zeros(0)])
    Dl = np.diag(dd)
    # w = Δ z, z = C1 x + D11 w + D12 u  =>  w = (I − Δ D11)⁻¹ Δ (C1 x + D12 u)
    L = np.linalg.solve(np.eye(q) - Dl @ D[:q, :q], Dl)
    Acl = A + B[:, :q] @ L @ C[:q]
    Bcl = B[:, q:] + B[:, :q] @ L @ D[:q, q:]
    Ccl = C[q:] + D[q:, :q] @ L @ C[:q]
    Dcl = D[q:, q:] + D[q:, :q] @ L @ D[:q, q:]
    return Acl, Bcl, Ccl, Dcl

def freqresp(sys, omegas):
    A, B, C, D = sys
    n = A.shape[0]
    return [C @ np.linalg.solve(1j * w * np.eye(n) - A, B) + D for w in omegas]

spec = json.load(open(sys.argv[1]))
report = {}
for case in spec['cases']:
    base = case['tag']
    exports = {'json': load_json(base + '.json'), 'npz': load_npz(base + '.npz'), 'mat': load_mat(base + '.mat')}
    ref = exports['json']
    for fmt, e in exports.items():
        for k in 'ABCD':
            assert e[k].shape == ref[k].shape and np.array_equal(e[k], ref[k]), (base, fmt, k)
        for k in ['n_delta', 'n_states', 'states', 'inputs', 'outputs', 'what', 'names', 'units', 'reps',
                  'angle', 'nominal', 'lower', 'upper', 'map_p0', 'map_b', 'map_c',
                  'req_names', 'req_inputs', 'req_outputs']:
            got = [str(x) for x in e[k]] if k in ('states', 'inputs', 'outputs', 'names', 'units', 'req_names') else e[k]
            if k in ('req_inputs', 'req_outputs'):
                got = [[int(i) for i in r] for r in got]
            assert got == ref[k], (base, fmt, k, got, ref[k])
        assert len(e['states']) == e['n_states'] == e['A'].shape[0], (base, fmt)
        for k in range(len(e['names'])):
            for p, d in [(e['nominal'][k], 0.0), (e['lower'][k], -1.0), (e['upper'][k], 1.0)]:
                assert abs(to_delta(e, k, p) - d) < 1e-9, (base, fmt, e['names'][k], p, d)
        errs = []
        for point in case['points']:
            got = freqresp(close(e, point['delta']), case['omegas'])
            for g, re, im in zip(got, point['re'], point['im']):
                want = np.array(re, dtype=float) + 1j * np.array(im, dtype=float)
                want = want.reshape(g.shape)
                errs.append(float(np.linalg.norm(g - want) / np.linalg.norm(want)))
        report[base.rsplit('/', 1)[-1] + '.' + fmt] = max(errs)
print(json.dumps(report))
"#;

/// Runs the script on the cases; returns the largest relative error of each export.
fn python_check(dir: &Path, cases: Vec<serde_json::Value>) -> Vec<(String, f64)> {
    require_python();
    let cases: Vec<serde_json::Value> = cases
        .into_iter()
        .map(|mut c| {
            let tag = c["tag"].as_str().expect("a tag").to_string();
            c["tag"] = serde_json::json!(dir.join(tag).to_str().expect("a UTF-8 path"));
            c
        })
        .collect();
    let spec = dir.join("spec.json");
    std::fs::write(&spec, serde_json::json!({ "cases": cases }).to_string()).unwrap();
    let script = dir.join("check.py");
    std::fs::write(&script, SCRIPT).unwrap();
    let out = Command::new("python3")
        .arg(&script)
        .arg(&spec)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "the Python read-back failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Map<String, serde_json::Value> =
        serde_json::from_slice(&out.stdout).expect("the script's JSON report");
    report
        .into_iter()
        .map(|(k, v)| (k, v.as_f64().expect("a number")))
        .collect()
}

fn assert_close(report: &[(String, f64)], expected: usize) {
    assert_eq!(report.len(), expected, "{report:?}");
    for (name, err) in report {
        eprintln!("{name}: max relative error {err:.2e}");
        assert!(*err <= 1e-10, "{name}: relative error {err:e} > 1e-10");
    }
}

fn module(rel: &str) -> skychain_dsl::CheckOutput {
    let out = skychain_dsl::check_file(&root(rel), &FsLoader).expect("the model loads");
    assert!(out.module.is_some(), "{}", out.render());
    out
}

/// The mechanics' LFT, as skychain realises it.
fn mechanics_lft(rel: &str) -> UncertainSystem {
    let out = module(rel);
    let mech = Mechanics::new(out.module.as_ref().unwrap()).expect("the chain assembles");
    realize(&mech.symbolic, mech.parameters.uncertain.clone())
        .expect("the LFT realises")
        .system
}

/// δ = 0 and one seeded random point of the box, with the system at each.
fn points(sys: &UncertainSystem, seed: u64) -> (Vec<Vec<f64>>, Vec<StateSpace>) {
    let k = sys.parameters().len();
    let deltas = vec![vec![0.0; k], sample_delta(k, seed, 0)];
    let systems = deltas.iter().map(|d| sys.at_delta(d).unwrap()).collect();
    (deltas, systems)
}

#[test]
fn compound_pendulum_lft_and_plant_read_back_in_python() {
    let dir = scratch("pendulum");
    let file = "models/examples/compound_pendulum.chain";
    let lft = mechanics_lft(file);
    let j = export_all(file, "lft", &[], &dir, "lft");
    assert_eq!(j["format"], "skychain-export");
    assert_eq!(j["what"], "lft");
    assert_eq!(j["n_delta"], 4);
    assert_eq!(j["inputs"][4], "push_force.x");
    assert_eq!(j["outputs"][0], "z:bar_mass[1]");
    let (deltas, systems) = points(&lft, 3);
    let mut cases = vec![case("lft", &deltas, &systems)];

    // The plant (direct numeric model, all coordinates) against the LFT at the same point.
    export_all(file, "plant", &[], &dir, "plant");
    cases.push(case("plant", &[vec![]], &[lft.nominal().unwrap()]));
    export_all(
        file,
        "plant",
        &["--set", "bar_mass=10.3", "--set", "bar_length=1.995"],
        &dir,
        "plant_set",
    );
    let at = lft.at_physical(&[10.3, 1.995]).unwrap();
    cases.push(case("plant_set", &[vec![]], &[at]));
    let report = python_check(&dir, cases);
    assert_close(&report, 9);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A closed loop with tunable blocks (a transfer function and a scalar) at their current
/// values. (Not two_mass.chain: its closed-loop realisation has `cond(jωI − A)` ≈ 1e13, so
/// no two evaluations of it agree beyond ~1e-7.)
#[test]
fn tune_axis_closed_loop_reads_back_with_its_requirements() {
    let dir = scratch("tune_axis");
    let file = "tests/models/run/tune_axis.chain";
    let out = module(file);
    let plant = generalized_plant(out.module.as_ref().unwrap()).expect("the closed loop builds");
    let closed = plant.closed_loop().unwrap();
    let j = export_all(file, "closed-loop", &[], &dir, "closed");
    assert_eq!(j["what"], "closed-loop");
    let names: Vec<&str> = j["blocks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["k", "c"]);
    let reqs = j["requirements"].as_array().unwrap();
    assert_eq!(reqs.len(), 2);
    assert_eq!(reqs[0]["name"], "gamma1");
    assert_eq!(reqs[0]["objective"], true);
    assert_eq!(reqs[0]["bound"], serde_json::Value::Null);
    assert_eq!(reqs[1]["bound"], 1.0);
    assert_eq!(reqs[1]["inputs"], serde_json::json!([0, 1]));
    let q = j["n_delta"].as_u64().unwrap() as usize;
    assert_eq!(j["inputs"][q], "in:r[1]");
    let (deltas, systems) = points(&closed, 5);
    let report = python_check(&dir, vec![case("closed", &deltas, &systems)]);
    assert_close(&report, 3);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn fireball_lft_reads_back_in_python() {
    let dir = scratch("fireball");
    let file = "models/fireball.chain";
    let lft = mechanics_lft(file);
    let j = export_all(file, "lft", &[], &dir, "lft");
    let lft_json: serde_json::Value =
        serde_json::from_slice(&skychain(&["lft", file, "--json"]).stdout).expect("lft --json");
    let q = j["n_delta"].as_u64().unwrap() as usize;
    assert_eq!(q as u64, lft_json["total"].as_u64().unwrap());
    assert_eq!(
        j["inputs"].as_array().unwrap()[q..],
        lft_json["inputs"].as_array().unwrap()[..]
    );
    assert_eq!(
        j["outputs"].as_array().unwrap()[q..],
        lft_json["outputs"].as_array().unwrap()[..]
    );
    for (a, b) in j["blocks"]
        .as_array()
        .unwrap()
        .iter()
        .zip(lft_json["blocks"].as_array().unwrap())
    {
        for key in [
            "name",
            "unit",
            "repetitions",
            "nominal",
            "lower",
            "upper",
            "angle",
        ] {
            assert_eq!(a[key], b[key], "{key}");
        }
    }
    let (deltas, systems) = points(&lft, 11);
    let report = python_check(&dir, vec![case("lft", &deltas, &systems)]);
    assert_close(&report, 3);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn errors_are_messages() {
    let fail = |args: &[&str], needle: &str| {
        let o = skychain(args);
        assert!(!o.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    };
    fail(
        &["export", "no/such.chain", "--format", "json"],
        "no/such.chain",
    );
    fail(
        &[
            "export",
            "tests/models/run/two_mass.chain",
            "--format",
            "json",
        ],
        "--what closed-loop",
    );
    // The compound pendulum without its input: mechanics, but nothing drives a closed loop.
    let dir = scratch("errors");
    let text = std::fs::read_to_string(root("models/examples/compound_pendulum.chain")).unwrap();
    let free: String = text
        .lines()
        .filter(|l| !l.contains("push"))
        .map(|l| format!("{l}\n"))
        .collect();
    let free_path = dir.join("free_pendulum.chain");
    std::fs::write(&free_path, free).unwrap();
    let free_path = free_path.to_str().unwrap();
    fail(
        &[
            "export",
            free_path,
            "--what",
            "closed-loop",
            "--format",
            "json",
        ],
        "no closed loop",
    );
    fail(
        &[
            "export",
            "tests/models/run/two_mass.chain",
            "--what",
            "bogus",
        ],
        "bogus",
    );
    fail(
        &["export", "models/examples/compound_pendulum.chain"],
        "--format",
    );
    fail(
        &[
            "export",
            "models/examples/compound_pendulum.chain",
            "--format",
            "mat",
            "--out",
            "-",
        ],
        "stdout",
    );
    fail(
        &[
            "export",
            "models/examples/compound_pendulum.chain",
            "--format",
            "json",
            "--set",
            "bar_mass=1",
        ],
        "--what plant",
    );
    fail(
        &[
            "export",
            "models/examples/compound_pendulum.chain",
            "--what",
            "plant",
            "--format",
            "json",
            "--set",
            "nope=1",
        ],
        "nope",
    );
    // JSON goes to stdout by default.
    let o = skychain(&[
        "export",
        "models/examples/compound_pendulum.chain",
        "--format",
        "json",
    ]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON on stdout");
    assert_eq!(v["n_states"], 2);
    // A binary format defaults to `<model>.<ext>` in the current directory.
    let o = Command::new(env!("CARGO_BIN_EXE_skychain"))
        .args([
            "export",
            root("models/examples/compound_pendulum.chain")
                .to_str()
                .unwrap(),
        ])
        .args(["--format", "npz"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("wrote compound_pendulum.npz"));
    assert!(dir.join("compound_pendulum.npz").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}
