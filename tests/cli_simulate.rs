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

    // The closed loop is stepped in its modal form (well-conditioned eigenvectors); the
    // dense form gives the same metrics to rounding.
    assert_eq!(a["stepping"], "modal", "{a}");
    let cond = a["modal_condition"].as_f64().expect("κ₂(V) computed");
    assert!((1.0..=1e6).contains(&cond), "κ₂(V) = {cond}");
    let mut dense = args.to_vec();
    dense.extend(["--stepping", "dense"]);
    let d = json(&skychain(&dense));
    assert_eq!(d["stepping"], "dense");
    for key in ["rpe_arcsec", "ape_arcsec"] {
        for (x, y) in floats(&a[key]).iter().zip(floats(&d[key])) {
            assert!((x - y).abs() <= 1e-8 * y, "{key}: modal {x} vs dense {y}");
        }
    }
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

/// The rows of a `--out` CSV (header skipped).
fn csv_rows(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .expect("CSV written")
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

/// A recorded step (`--input`, both readings of the record) gives the same output series
/// as `--step` with the same amplitude and time: the step at t = 1 s is on the 200 Hz
/// grid, and the record's samples (0 at t = 0 and 0.995 s, 0.7 from t = 1 s) read 0 before
/// the step and 0.7 from it at every simulation step, whichever the interpolation.
#[test]
fn a_recorded_step_matches_the_step_input() {
    let model = "tests/models/run/tune_axis.chain";
    let record = tmp("step_record.csv");
    std::fs::write(&record, "t_s,r\n0,0\n0.995,0\n1,0.7\n2.5,0.7\n").unwrap();
    let run = |extra: &[&str], name: &str| {
        let out = tmp(name);
        let mut args = vec![
            "simulate",
            model,
            "--duration",
            "3",
            "--no-noise",
            "--out",
            out.to_str().unwrap(),
            "--json",
        ];
        args.extend(extra);
        let v = json(&skychain(&args));
        (v, csv_rows(&out))
    };
    let (_, stepped) = run(&["--step", "r=0.7@1"], "by_step.csv");
    let spec = format!("r={}", record.display());
    for hold in ["linear", "zoh"] {
        let (v, recorded) = run(
            &["--input", &spec, "--input-hold", hold],
            &format!("by_record_{hold}.csv"),
        );
        assert_eq!(v["input_hold"], hold);
        assert_eq!(v["steps_in"], serde_json::json!([]));
        let rec = &v["recorded_in"][0];
        assert_eq!(rec["group"], "r");
        assert_eq!(rec["samples"], 4);
        assert_eq!(rec["t_first"].as_f64(), Some(0.0));
        assert_eq!(rec["t_last"].as_f64(), Some(2.5));
        assert_eq!(recorded.len(), stepped.len());
        assert_eq!(recorded.len(), 600);
        let scale = stepped
            .iter()
            .flat_map(|r| r[1..].iter())
            .fold(0.0_f64, |m, x| m.max(x.abs()));
        for (k, (a, b)) in recorded.iter().zip(&stepped).enumerate() {
            assert_eq!(a[0], b[0], "time of row {k}");
            for (x, y) in a[1..].iter().zip(&b[1..]) {
                assert!(
                    (x - y).abs() <= 1e-12 * scale,
                    "{hold}, row {k}: {x} vs {y}"
                );
            }
        }
        // The step is there: e jumps from 0 to 0.7 rad at t = 1 s (G strictly proper).
        let arcsec = 180.0 * 3600.0 / std::f64::consts::PI;
        assert_eq!(recorded[199][1], 0.0);
        assert!((recorded[200][1] / arcsec - 0.7).abs() < 1e-9);
    }
}

/// A recorded sinusoid `r = sin ωt` (ω = 2 rad/s, sampled on the 1 kHz simulation grid)
/// through `asymmetric`'s nominal loop, `e = r − y`, `y = 2/(s + 3) r`, from rest:
/// `y(t) = 2/(9 + ω²) (3 sin ωt − ω cos ωt + ω e^{−3t})`. The simulation holds each sample
/// over its step, so the simulated input differs from `sin ωt` by at most `ωT`; the impulse
/// response `2 e^{−3t}` has L1 norm 2/3, hence `|e_k − e(t_k)| ≤ (2/3) ω T` (1.3e-3 rad;
/// e itself has amplitude 0.62). The input's own term in e (D = 1) is exact.
#[test]
fn a_recorded_sinusoid_matches_the_analytic_first_order_response() {
    let (w, rate, duration) = (2.0_f64, 1000.0_f64, 5.0_f64);
    let ts = 1.0 / rate;
    let steps = (duration * rate) as usize;
    let record = tmp("sine_record.csv");
    let mut text = String::from("t_s,r_rad\n");
    for k in 0..=steps {
        let t = k as f64 * ts;
        text.push_str(&format!("{t},{}\n", (w * t).sin()));
    }
    std::fs::write(&record, text).unwrap();
    let out = tmp("sine_out.csv");
    let v = json(&skychain(&[
        "simulate",
        "tests/models/run/asymmetric.chain",
        "--duration",
        &duration.to_string(),
        "--rate",
        &rate.to_string(),
        "--no-noise",
        "--error",
        "e",
        "--input",
        &format!("r={}", record.display()),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(v["recorded_in"][0]["samples"], steps + 1);
    let rows = csv_rows(&out);
    assert_eq!(rows.len(), steps);
    let arcsec = 180.0 * 3600.0 / std::f64::consts::PI;
    let bound = 2.0 / 3.0 * w * ts;
    let mut worst = 0.0_f64;
    for row in &rows {
        let t = row[0];
        let y =
            2.0 / (9.0 + w * w) * (3.0 * (w * t).sin() - w * (w * t).cos() + w * (-3.0 * t).exp());
        let e = (w * t).sin() - y;
        worst = worst.max((row[1] / arcsec - e).abs());
    }
    assert!(worst <= bound, "max |e_sim − e| = {worst} > {bound}");
    // The hold's error is first order in T, about |P(jω)| ω T / 2 = 5.5e-4 here: a run
    // that read the record one step late would be off by ωT = 2e-3 in the D term alone.
    assert!(
        worst > 0.1 * bound,
        "max |e_sim − e| = {worst}: suspiciously exact"
    );
}

/// Every malformed record is a message naming the file (and the line and column when it
/// is about one cell) and a non-zero exit, never a panic.
#[test]
fn malformed_records_are_reported() {
    let model = "tests/models/run/tune_axis.chain";
    let cases: &[(&str, Option<&str>, &str)] = &[
        ("missing", None, "cannot read the file"),
        ("empty", Some(""), "the file is empty"),
        ("blank", Some("\n# only a comment\n\n"), "the file is empty"),
        ("header_only", Some("t_s,r\n"), "no sample after the header"),
        ("no_header", Some("0,1\n1,2\n"), ":1: expected a header row"),
        (
            "header_columns",
            Some("t_s,r1,r2\n0,1,2\n"),
            ":1: the header has 3 columns, expected 2",
        ),
        (
            "row_columns",
            Some("t_s,r\n0,1\n1,2,3\n"),
            ":3: 3 columns, expected 2",
        ),
        (
            "not_a_number",
            Some("t_s,r\n0,1\n0.5,abc\n"),
            ":3: column 2 (`r`): `abc` is not a number",
        ),
        (
            "bad_time",
            Some("t_s,r\n0,1\nsoon,2\n"),
            ":3: column 1 (`t_s`): `soon` is not a number",
        ),
        (
            "not_finite",
            Some("t_s,r\n0,inf\n"),
            ":2: column 2 (`r`): `inf` is not finite",
        ),
        (
            "decreasing",
            Some("t_s,r\n0,1\n1,2\n1,3\n"),
            ":4: column 1 (`t_s`): times must increase strictly (1 s after 1 s)",
        ),
    ];
    for (name, content, expected) in cases {
        let path = tmp(&format!("bad_{name}.csv"));
        match content {
            Some(c) => std::fs::write(&path, c).unwrap(),
            None => {
                let _ = std::fs::remove_file(&path);
            }
        }
        let spec = format!("r={}", path.display());
        let out = skychain(&[
            "simulate",
            model,
            "--duration",
            "1",
            "--no-noise",
            "--input",
            &spec,
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert!(err.contains(&path.display().to_string()), "{name}: {err}");
        assert!(
            err.contains(expected),
            "{name}: expected `{expected}` in {err}"
        );
    }
    // The specification itself.
    for (bad, expected) in [
        ("r", "expected GROUP=PATH.csv"),
        ("q=x.csv", "no exogenous group `q`"),
        ("r=", "no path"),
    ] {
        let out = skychain(&["simulate", model, "--duration", "1", "--input", bad]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "--input {bad}: {err}");
        assert!(err.contains(expected), "--input {bad}: {err}");
    }
}
