//! `skychain tune`: robust tuning of a small single-axis loop (tests/models/run/tune_axis.chain),
//! the tuned model written back and read by `skychain analyze`, reproducibility across thread
//! counts, and the errors.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn skychain(args: &[&str], threads: Option<usize>) -> std::process::Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_skychain"));
    cmd.args(args).current_dir(root());
    if let Some(t) = threads {
        cmd.env("RAYON_NUM_THREADS", t.to_string());
    }
    cmd.output().expect("skychain runs")
}

fn json(out: &std::process::Output) -> Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("skychain-cli-tune-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

const MODEL: &str = "tests/models/run/tune_axis.chain";

/// The initial design has a worst-case γ1 ≈ 548 (no integral action: the loop is nearly
/// open at low frequency); the tuned one meets γ2 < 1 everywhere checked with γ1 < 1, and
/// `analyze` on the written model gives the same nominal γ.
#[test]
fn tune_meets_the_constraint_and_writes_a_model_analyze_reads() {
    let out_path = tmp("tuned.chain");
    let out_str = out_path.to_str().expect("utf-8 path");
    let out = skychain(&["tune", MODEL, "--json", "--out", out_str], None);
    assert!(out.stderr.is_empty(), "quiet with --json");
    let v = json(&out);
    assert_eq!(v["requirements"], serde_json::json!(["gamma1", "gamma2"]));
    let st = &v["stages"][0];
    assert_eq!(st["name"], "robust");
    assert_eq!(st["stable"], true);
    assert_eq!(st["feasible"], true);
    assert_eq!(st["converged"], true);
    let gamma = floats(&st["gamma"]);
    let nominal = floats(&st["gamma_nominal"]);
    assert!(gamma[0] < 1.0, "worst-case γ1 = {}", gamma[0]);
    assert!(gamma[1] <= 1.0 + 1e-6, "worst-case γ2 = {}", gamma[1]);
    assert!(nominal[0] <= gamma[0] && nominal[1] <= gamma[1]);
    assert!(st["active_scenarios"].as_u64().expect("count") >= 1);
    assert!(st["iterations"].as_u64().expect("count") > 0);
    assert!(st["norm_evaluations"].as_u64().expect("count") > 0);
    // Per round: the tuning's norms add up to the stage's, less the oracle candidate's
    // one evaluation (a norm per requirement) in each round that found a scenario.
    let rounds = st["rounds"].as_array().expect("rounds");
    let per_round: u64 = rounds
        .iter()
        .map(|r| r["norm_evaluations"].as_u64().expect("count"))
        .sum();
    let candidates = rounds
        .iter()
        .filter(|r| !r["worst_objective"].is_null())
        .count() as u64;
    assert_eq!(
        per_round + 2 * candidates,
        st["norm_evaluations"].as_u64().expect("count")
    );
    for r in rounds {
        assert!(r["iterations"].as_u64().expect("count") > 0);
        assert!(r["tune_seconds"].as_f64().expect("s") > 0.0);
        assert!(r["search_seconds"].as_f64().expect("s") > 0.0);
    }
    let params = st["parameters"].as_array().expect("parameters");
    let tau = params
        .iter()
        .find(|p| p["name"] == "tau")
        .and_then(|p| p["value"].as_f64())
        .expect("tau");
    assert!((1e-3..=1.0).contains(&tau), "tau = {tau}");
    let k = params.iter().find(|p| p["name"] == "K").expect("K");
    assert_eq!(floats(&k["den"]).len(), 3);
    assert_eq!(floats(&k["den"])[0], 1.0, "monic denominator");

    let text = std::fs::read_to_string(&out_path).expect("written model");
    assert!(text.contains("tunable tf K order 2 = ("), "{text}");
    assert!(!text.contains("(1.5 s^2 + 3 s + 1)"), "K rewritten: {text}");
    let a = json(&skychain(&["analyze", out_str, "--json"], None));
    let again = floats(&a["gamma_nominal"]);
    for (x, y) in again.iter().zip(&nominal) {
        assert!((x - y).abs() <= 1e-6 * y, "analyze γ {x} vs tuned {y}");
    }
    assert_eq!(a["stable_nominal"], true);
    // Tuning the tuned model again starts feasible and does not get worse.
    let w = json(&skychain(
        &["tune", out_str, "--json", "--max-rounds", "1"],
        None,
    ));
    let g2 = floats(&w["stages"][0]["gamma_nominal"]);
    assert!(
        g2[0] <= nominal[0] * (1.0 + 1e-6) && g2[1] <= 1.0 + 1e-6,
        "{g2:?}"
    );
    let _ = std::fs::remove_file(&out_path);
}

/// Same seed, same result, on one thread or two (restarts run in parallel).
#[test]
fn same_seed_same_result_on_any_thread_count() {
    let args = [
        "tune",
        MODEL,
        "--json",
        "--seed",
        "7",
        "--restarts",
        "2",
        "--max-rounds",
        "1",
    ];
    let a = json(&skychain(&args, Some(1)));
    let b = json(&skychain(&args, Some(2)));
    for key in ["parameters", "gamma", "iterations", "active_deltas"] {
        assert_eq!(a["stages"][0][key], b["stages"][0][key], "{key}");
    }
}

#[test]
fn a_model_without_tunables_is_an_error() {
    let out = skychain(&["tune", "tests/models/run/two_mass.chain"], None);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no tunable"), "{err}");
}

#[test]
fn out_of_range_tolerance_and_hard_target_are_errors() {
    for bad in ["-0.1", "1.5", "NaN"] {
        let flag = format!("--tolerance={bad}");
        let out = skychain(&["tune", MODEL, &flag], None);
        assert!(!out.status.success(), "--tolerance {bad} accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--tolerance must be in [0, 1)"), "{err}");
    }
    for bad in ["0", "1.01"] {
        let flag = format!("--hard-target={bad}");
        let out = skychain(&["tune", MODEL, &flag], None);
        assert!(!out.status.success(), "--hard-target {bad} accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--hard-target must be in (0, 1]"), "{err}");
    }
}

fn param(stage: &Value, name: &str) -> Value {
    stage["parameters"]
        .as_array()
        .expect("parameters")
        .iter()
        .find(|p| p["name"] == name)
        .unwrap_or_else(|| panic!("parameter {name}"))
        .clone()
}

/// The model's `stage` statements run in order: K1 holds the filter at 100 ms and tunes the
/// controller, K2 starts from K1's controller and tunes both; the written model holds K2's
/// values. `--stage` runs one stage from the file's values.
#[test]
fn stages_run_in_order_each_from_the_previous_result() {
    const STAGED: &str = "tests/models/run/tune_stages.chain";
    let out_path = tmp("staged.chain");
    let out_str = out_path.to_str().expect("utf-8 path");
    let v = json(&skychain(
        &[
            "tune",
            STAGED,
            "--json",
            "--max-rounds",
            "2",
            "--out",
            out_str,
        ],
        None,
    ));
    let stages = v["stages"].as_array().expect("stages");
    let names: Vec<&str> = stages.iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["K1", "K2"]);
    let (k1, k2) = (&stages[0], &stages[1]);
    // K1: the filter is held at the stage's value, exactly; the controller moved.
    assert_eq!(param(k1, "tau")["value"].as_f64(), Some(0.1));
    let initial_num = [1.5, 3.0, 1.0];
    assert_ne!(floats(&param(k1, "K")["num"]), initial_num);
    // K2: tau is free now and moves; the worst case does not get worse than K1's.
    let tau2 = param(k2, "tau")["value"].as_f64().expect("tau");
    assert!((tau2 - 0.1).abs() > 1e-3, "tau stayed at {tau2}");
    for st in [k1, k2] {
        assert_eq!(st["stable"], true);
        assert_eq!(st["feasible"], true);
    }
    let (g1, g2) = (floats(&k1["gamma"]), floats(&k2["gamma"]));
    assert!(
        g2[0] <= g1[0] * 1.01,
        "K1 γ1 {} then K2 γ1 {}",
        g1[0],
        g2[0]
    );
    // The written model is K2: analyze reads K2's nominal γ back.
    let a = json(&skychain(&["analyze", out_str, "--json"], None));
    for (x, y) in floats(&a["gamma_nominal"])
        .iter()
        .zip(&floats(&k2["gamma_nominal"]))
    {
        assert!((x - y).abs() <= 1e-6 * y, "analyze γ {x} vs K2 {y}");
    }
    let _ = std::fs::remove_file(&out_path);

    // One stage, by name: K1 from the file's values, the same K1 as above.
    let one = json(&skychain(
        &[
            "tune",
            STAGED,
            "--json",
            "--max-rounds",
            "2",
            "--stage",
            "K1",
        ],
        None,
    ));
    assert_eq!(one["stages"].as_array().map(Vec::len), Some(1));
    assert_eq!(one["stages"][0]["parameters"], k1["parameters"]);
    let bad = skychain(&["tune", STAGED, "--stage", "K9"], None);
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("no such stage (the model has: K1, K2)"),
        "{err}"
    );
}

/// A stage starts a `tunable tf` from a declared lower-order `tf` (the paper's K0 → K1):
/// `fix K = K_start` holds the 2nd-order K at the 1st-order `(2 s + 1)/(s + 4)` padded by
/// the cancelling pair `(s + 40)/(s + 40)` (ten times its pole), exactly.
#[test]
fn a_stage_starts_a_tunable_tf_from_a_declared_lower_order_tf() {
    let v = json(&skychain(
        &[
            "tune",
            "tests/models/run/tune_start.chain",
            "--stage",
            "K0",
            "--json",
            "--max-rounds",
            "2",
        ],
        None,
    ));
    let stage = &v["stages"][0];
    assert_eq!(stage["name"], "K0");
    let k = param(stage, "K");
    assert_eq!(floats(&k["num"]), [2.0, 81.0, 40.0], "{k}");
    assert_eq!(floats(&k["den"]), [1.0, 44.0, 160.0], "{k}");
    assert_eq!(stage["stable"], true);
}

/// A point of the box where the closed loop cannot be formed (the plant gain 1/p at the
/// vertex p = 0: a singular Δ loop) does not stop the tuning: the search passes over it, the
/// check counts it as unstable, and both counts are reported.
#[test]
fn a_point_where_the_loop_cannot_be_formed_is_counted_not_fatal() {
    let out = skychain(
        &["tune", "tests/models/run/tune_singular.chain", "--json"],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let st = &json(&out)["stages"][0];
    assert_eq!(st["unevaluated_points"], 1, "the vertex p = 0 of the check");
    assert!(st["search_unevaluated_points"].as_u64().expect("count") >= 1);
    assert_eq!(st["stable"], false);
    assert_eq!(st["feasible"], false);
    assert!(st["gamma"][0].is_null(), "worst case γ unbounded");
    let nominal = floats(&st["gamma_nominal"]);
    assert!(nominal[0].is_finite() && nominal[0] > 0.0);
    for d in st["active_deltas"].as_array().expect("deltas") {
        let d = floats(d);
        assert!(
            d[0] > -1.0,
            "the singular vertex is no active scenario: {d:?}"
        );
    }
}
