//! `skychain simulate`: a short seeded run of the FIREBall closed loop (JSON keys, finite
//! metrics, the streamed CSV, seed reproducibility, plots) and the errors. The agreement of
//! a 1-hour RPE with its frequency-domain prediction is tested at runtime level
//! (runtime/tests/simulation.rs).

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn skychain(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_skychain"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("skychain runs")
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
    let dir = std::env::temp_dir().join(format!("skychain-cli-simulate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("finite number"))
        .collect()
}

#[test]
fn fireball_short_run_reports_finite_metrics_and_is_reproducible() {
    let csv = tmp("run.csv");
    let plots = tmp("plots");
    let csv_s = csv.to_str().unwrap();
    let plots_s = plots.to_str().unwrap();
    let args = [
        "simulate",
        "models/fireball.chain",
        "--duration",
        "200",
        "--seed",
        "7",
        "--json",
    ];
    let mut with_files: Vec<&str> = args.to_vec();
    with_files.extend(["--out", csv_s, "--decimate", "10", "--plot", plots_s]);
    let a = json(&skychain(&with_files));
    for key in [
        "rpe_arcsec",
        "ape_arcsec",
        "rpe_predicted_arcsec",
        "ape_predicted_arcsec",
        "duration",
        "rate_hz",
        "seed",
        "seconds",
        "plots",
        "steps",
        "states",
    ] {
        assert!(a.get(key).is_some(), "missing key {key}: {a}");
    }
    assert_eq!(a["seed"], 7);
    assert_eq!(a["rate_hz"].as_f64(), Some(200.0));
    assert_eq!(a["steps"], 40_000);
    assert!((a["duration"].as_f64().unwrap() - 200.0).abs() < 1e-9);
    for key in [
        "rpe_arcsec",
        "ape_arcsec",
        "rpe_predicted_arcsec",
        "ape_predicted_arcsec",
    ] {
        let v = floats(&a[key]);
        assert_eq!(v.len(), 3, "{key}");
        assert!(v.iter().all(|x| x.is_finite() && *x > 0.0), "{key}: {v:?}");
    }
    // The run is from rest and 200 s long: only the order of magnitude of the RPE is
    // checked against the prediction here.
    let (rpe, pred) = (floats(&a["rpe_arcsec"]), floats(&a["rpe_predicted_arcsec"]));
    for i in 0..3 {
        let r = rpe[i] / pred[i];
        assert!(
            r > 0.3 && r < 3.0,
            "axis {i}: RPE {} vs {}",
            rpe[i],
            pred[i]
        );
    }
    // CSV: header, one row every 10 steps, 1 + 3 + 3 columns.
    let text = std::fs::read_to_string(&csv).expect("CSV written");
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t_s,e1_arcsec,e2_arcsec,e3_arcsec,theta_p1_rad,theta_p2_rad,theta_p3_rad"
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 4000);
    assert!(rows.iter().all(|r| {
        r.split(',').count() == 7
            && r.split(',')
                .all(|x| x.parse::<f64>().is_ok_and(f64::is_finite))
    }));
    let files: Vec<String> = a["plots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap().to_string())
        .collect();
    // LOS error, gondola angles, and the PSD of each gondola angle: SVG and PNG each.
    assert_eq!(files.len(), 10, "{files:?}");
    for stem in [
        "los_error",
        "gondola_angles",
        "gondola_psd1",
        "gondola_psd2",
        "gondola_psd3",
    ] {
        assert!(
            files.iter().any(|f| f.ends_with(&format!("{stem}.svg"))),
            "{stem}: {files:?}"
        );
    }
    for f in &files {
        assert!(std::fs::metadata(f).is_ok_and(|m| m.len() > 0), "{f}");
    }

    // Same seed, same metrics; another seed, other metrics.
    let b = json(&skychain(&args));
    assert_eq!(a["rpe_arcsec"], b["rpe_arcsec"]);
    assert_eq!(a["ape_arcsec"], b["ape_arcsec"]);
    let mut other = args.to_vec();
    other[5] = "8";
    let c = json(&skychain(&other));
    assert_ne!(a["rpe_arcsec"], c["rpe_arcsec"]);
}

#[test]
fn errors_are_reported() {
    let out = skychain(&["simulate", "models/fireball.chain", "--duration", "0"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--duration"));
    let out = skychain(&[
        "simulate",
        "models/fireball.chain",
        "--duration",
        "1",
        "--error",
        "nope",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no output group `nope`"));
    let out = skychain(&[
        "simulate",
        "models/fireball.chain",
        "--duration",
        "1",
        "--noise",
        "n=1,2",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("2 rates for the 6 channels"));
}

/// A deterministic step, no noise: tune_axis' error `e = r − y` under a unit step of `r`
/// starts at 1 (G is strictly proper) and settles at `S(0) = 1/(1 + k K(0)) = 1/(1 + 2·0.5)
/// = 0.5` rad (the slowest closed-loop pole is −0.31 rad/s: 60 s is 18 time constants).
#[test]
fn a_step_reaches_the_closed_form_steady_state() {
    let csv = tmp("step.csv");
    let v = json(&skychain(&[
        "simulate",
        "tests/models/run/tune_axis.chain",
        "--duration",
        "60",
        "--no-noise",
        "--step",
        "r=1@0",
        "--out",
        csv.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(v["noise"], serde_json::json!([]));
    assert_eq!(v["steps_in"][0]["group"], "r");
    assert!(
        v["rpe_predicted_arcsec"].is_null(),
        "no noise, no prediction: {v}"
    );
    let text = std::fs::read_to_string(&csv).expect("CSV written");
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let arcsec = 180.0 * 3600.0 / std::f64::consts::PI;
    let (first, last) = (rows[0][1] / arcsec, rows[rows.len() - 1][1] / arcsec);
    assert!((first - 1.0).abs() < 1e-9, "e(0) = {first}");
    assert!((last - 0.5).abs() < 1e-6, "e(60 s) = {last}");
    // Bad steps are messages.
    for bad in ["r", "q=1", "r=1,2", "r=x@0"] {
        let out = skychain(&[
            "simulate",
            "tests/models/run/tune_axis.chain",
            "--duration",
            "1",
            "--step",
            bad,
        ]);
        assert!(!out.status.success(), "--step {bad}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("--step"),
            "--step {bad}"
        );
    }
}
