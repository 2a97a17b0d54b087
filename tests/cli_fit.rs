//! End-to-end tests of `skychain fit`.
//!
//! "Flight data" synthesised here from `tests/models/run/fit_pendulum.chain`'s transfer
//! `G(s) = 1 / (s² + c s + 1)` in closed form, independently of the toolchain: the one-sided
//! PSD per Hz of the output under unit-intensity white wind, `2 |G(j 2π f)|² =
//! 2 / ((1 − ω²)² + c² ω²)`, at the true damping `c = 0.08` (1.6 × the nominal 0.05, inside
//! [0.01, 0.2]), plus a constant measurement-noise floor, times seeded log-normal factors
//! (σ = 0.1, from an LCG and Box–Muller written here) on 200 log-spaced bins around the
//! resonance. The fit must recover `c` within 10 %. Also: the `--out`, `--plot` and `--json`
//! outputs, and the error messages of bad arguments and malformed data.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const MODEL: &str = "tests/models/run/fit_pendulum.chain";
const C_NOMINAL: f64 = 0.05;
const C_TRUE: f64 = 0.08;
const FLOOR: f64 = 1e-4;

fn skychain(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_skychain"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the skychain binary runs")
}

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("cli_fit_{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch directory");
    dir
}

/// A 64-bit LCG (Knuth's MMIX constants): uniform numbers in (0, 1).
struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// A standard normal deviate (Box–Muller).
    fn gaussian(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// `2 |G(j 2π f)|²` of `G(s) = 1 / (s² + c s + 1)`.
fn density(c: f64, f_hz: f64) -> f64 {
    let w = std::f64::consts::TAU * f_hz;
    2.0 / ((1.0 - w * w).powi(2) + c * c * w * w)
}

/// Writes the synthetic measurement: header, then `freq_hz,psd,floor` on 200 bins from
/// 0.2 to 5 rad/s.
fn write_data(path: &Path, seed: u64) {
    let mut rng = Lcg(seed);
    let n = 200;
    let mut text = String::from("freq_hz,psd,floor\n");
    for k in 0..n {
        let w = 0.2 * 25f64.powf(k as f64 / (n - 1) as f64);
        let f = w / std::f64::consts::TAU;
        let p = (density(C_TRUE, f) + FLOOR) * (0.1 * rng.gaussian()).exp();
        text.push_str(&format!("{f},{p},{FLOOR}\n"));
    }
    std::fs::write(path, text).expect("data written");
}

fn no_panic(out: &Output) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!stderr.contains("panicked"), "{stderr}");
    stderr
}

#[test]
fn fit_recovers_the_true_damping_and_writes_its_outputs() {
    let dir = scratch("recover");
    let data = dir.join("flight.csv");
    write_data(&data, 20_260_417);
    let overrides = dir.join("fitted.txt");
    let plots = dir.join("plots");
    let (data_s, over_s, plots_s) = (
        data.display().to_string(),
        overrides.display().to_string(),
        plots.display().to_string(),
    );
    let out = skychain(&[
        "fit", MODEL, "--psd", &data_s, "--input", "d", "--output", "theta", "--param", "c",
        "--out", &over_s, "--plot", &plots_s, "--json",
    ]);
    let stderr = no_panic(&out);
    assert!(out.status.success(), "{stderr}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    for key in [
        "model",
        "input",
        "output",
        "parameters",
        "cost",
        "iterations",
        "plots",
    ] {
        assert!(v.get(key).is_some(), "missing key `{key}` in {v}");
    }
    assert_eq!(v["input"], "d");
    assert_eq!(v["output"], "theta");
    let params = v["parameters"].as_array().expect("parameters array");
    assert_eq!(params.len(), 1);
    let p = &params[0];
    assert_eq!(p["name"], "c");
    let num = |k: &str| p[k].as_f64().unwrap_or_else(|| panic!("`{k}` in {p}"));
    assert!((num("nominal") - C_NOMINAL).abs() < 1e-12);
    assert!((num("lower") - 0.01).abs() < 1e-12);
    assert!((num("upper") - 0.2).abs() < 1e-12);
    let fitted = num("fitted");
    eprintln!("fitted c = {fitted} (true {C_TRUE}, nominal {C_NOMINAL}); {v}");
    assert!(
        (fitted - C_TRUE).abs() < 0.10 * C_TRUE,
        "fitted c = {fitted}, true {C_TRUE}"
    );
    assert!(
        v["cost"]
            .as_f64()
            .is_some_and(|c| c.is_finite() && c >= 0.0)
    );
    assert!(v["iterations"].as_u64().is_some_and(|i| i >= 1));

    // --out: one NAME=VALUE line, the value the JSON reports.
    let text = std::fs::read_to_string(&overrides).expect("overrides written");
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 1, "{text}");
    let value: f64 = lines[0]
        .strip_prefix("c=")
        .unwrap_or_else(|| panic!("`{}` is not c=VALUE", lines[0]))
        .parse()
        .expect("a number");
    assert_eq!(value, fitted);

    // --plot: psd.svg and psd.png, non-empty and listed.
    let listed: Vec<&str> = v["plots"]
        .as_array()
        .expect("plots array")
        .iter()
        .filter_map(|x| x.as_str())
        .collect();
    for name in ["psd.svg", "psd.png"] {
        let f = plots.join(name);
        let len = std::fs::metadata(&f).map(|m| m.len()).unwrap_or(0);
        assert!(len > 1000, "{} has {len} bytes", f.display());
        assert!(listed.iter().any(|l| l.ends_with(name)), "{listed:?}");
    }

    // The text summary names the parameter with its nominal and range.
    let out = skychain(&[
        "fit", MODEL, "--psd", &data_s, "--input", "d", "--output", "theta", "--param", "c",
    ]);
    let stderr = no_panic(&out);
    assert!(out.status.success(), "{stderr}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("[0.01, 0.2]"), "{stdout}");
    assert!(stdout.contains("iterations"), "{stdout}");
}

/// Runs `fit` expecting a failure whose message contains every one of `needles`.
fn fails_with(args: &[&str], needles: &[&str]) {
    let out = skychain(args);
    let stderr = no_panic(&out);
    assert!(!out.status.success(), "succeeded: {args:?}");
    for n in needles {
        assert!(stderr.contains(n), "`{n}` not in: {stderr}");
    }
}

#[test]
fn bad_arguments_and_malformed_data_are_clear_errors() {
    let dir = scratch("errors");
    let data = dir.join("flight.csv");
    write_data(&data, 7);
    let data_s = data.display().to_string();
    let base = |param: &str, input: &str, output: &str, psd: &str| {
        vec![
            "fit".to_string(),
            MODEL.to_string(),
            "--psd".to_string(),
            psd.to_string(),
            "--input".to_string(),
            input.to_string(),
            "--output".to_string(),
            output.to_string(),
            "--param".to_string(),
            param.to_string(),
        ]
    };
    let run = |a: Vec<String>, needles: &[&str]| {
        let refs: Vec<&str> = a.iter().map(String::as_str).collect();
        fails_with(&refs, needles);
    };
    // Unknown names: the message lists what the model has.
    run(
        base("zeta", "d", "theta", &data_s),
        &["zeta", "(the model has: c)"],
    );
    run(base("c", "d", "phi", &data_s), &["phi", "theta"]);
    run(
        base("c", "wind", "theta", &data_s),
        &["wind", "(the model has: d)"],
    );

    // Malformed rows: file and line named.
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "freq_hz,psd\n0.1,2.0\n0.2,abc\n").expect("written");
    let bad_s = bad.display().to_string();
    run(
        base("c", "d", "theta", &bad_s),
        &[&format!("{bad_s}:3"), "abc", "not a number"],
    );
    std::fs::write(&bad, "freq_hz,psd\n0.1,2.0\n0.2,1.0,0,4\n").expect("written");
    run(
        base("c", "d", "theta", &bad_s),
        &[&format!("{bad_s}:3"), "4 fields"],
    );
    std::fs::write(&bad, "freq_hz,psd\n0.1,2.0\n0.2,-1.0\n").expect("written");
    run(
        base("c", "d", "theta", &bad_s),
        &[&format!("{bad_s}:3"), "positive"],
    );
    // A missing file.
    let missing = dir.join("missing.csv").display().to_string();
    run(base("c", "d", "theta", &missing), &["missing.csv"]);
}
