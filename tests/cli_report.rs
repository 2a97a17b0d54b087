//! End-to-end tests of `skychain report`: the whole study of a small tunable loop
//! (tests/models/run/tune_axis.chain) in one run — every step succeeds, the HTML page is
//! self-contained (every figure inlined, none missing), the numbers in its γ table are the
//! ones its steps' JSON holds, the tuned controller is no worse than the initial one — and
//! a model that cannot be studied is a message with a non-zero exit. The page's rendering
//! in headless Chromium is an ignored test (it needs the `chromium` package).

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::skychain;

fn model(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("skychain-report-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Runs the report of tune_axis into a fresh directory and returns it.
fn tune_axis_report(name: &str) -> PathBuf {
    let dir = out_dir(name);
    let path = model("tests/models/run/tune_axis.chain");
    let out = skychain(&[
        "report",
        path.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        "--samples",
        "4",
        "--duration",
        "20",
        "--tune-rounds",
        "1",
        "--tune-samples",
        "4",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "report failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v, read_json(&dir.join("report.json")));
    dir
}

#[test]
fn the_whole_study_in_one_page() {
    let dir = tune_axis_report("study");
    let summary = read_json(&dir.join("report.json"));
    let steps: Vec<&str> = summary["steps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            assert_eq!(s["ok"], true, "{s}");
            s["key"].as_str().unwrap()
        })
        .collect();
    assert_eq!(
        steps,
        [
            "analyze-initial",
            "robust-initial",
            "simulate-initial",
            "tune",
            "analyze-tuned",
            "robust-tuned",
            "simulate-tuned"
        ]
    );

    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.trim_end().ends_with("</html>"));
    for heading in [
        "1. Flight chain: open-loop modes",
        "4. Requirements: γ of each controller",
        "5. Robust tuning",
        "6. Singular values over the samples",
        "7. Time domain: line-of-sight error",
        "8. Reproduce",
    ] {
        assert!(
            html.contains(&format!("{heading}</h2>")),
            "no section {heading}"
        );
    }
    // Self-contained: figures inlined, none missing, no external resource.
    assert!(!html.contains("class=\"missing\""));
    assert!(!html.contains("src=\"") && !html.contains("href=\""));
    let figures = html.matches("<figure>").count();
    assert_eq!(html.matches("<svg ").count(), figures);
    // σ plots of both requirements for both controllers, and both LOS-error plots.
    assert_eq!(figures, 2 * 2 + 2, "figures: {figures}");
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert_eq!(md.matches("![").count(), figures);
    for line in md.lines().filter(|l| l.starts_with("![")) {
        let file = line.split_once("](").unwrap().1.trim_end_matches(')');
        assert!(dir.join(file).is_file(), "the Markdown links {file}");
    }

    // The γ table holds what the steps printed.
    let initial = read_json(&dir.join("data/analyze-initial.json"));
    let tuned = read_json(&dir.join("data/analyze-tuned.json"));
    let sig4 = |x: f64| {
        let s = format!(
            "{:.*}",
            (3 - x.abs().log10().floor() as i32).max(0) as usize,
            x
        );
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    for (label, v) in [
        ("initial controller", &initial),
        ("tuned controller", &tuned),
    ] {
        let g = v["gamma_nominal"][0].as_f64().unwrap();
        let row = format!("<td>{label}</td><td>gamma1</td><td>{}</td>", sig4(g));
        assert!(html.contains(&row), "no row {row}");
    }
    // The tuned design meets the constraint where the initial one is far off in γ1.
    let tune = read_json(&dir.join("data/tune.json"));
    let stage = &tune["stages"][0];
    assert_eq!(stage["feasible"], true, "{stage}");
    let g1_initial = initial["gamma_sampled_max"][0].as_f64().unwrap();
    let g1_tuned = tuned["gamma_sampled_max"][0].as_f64().unwrap();
    assert!(g1_tuned < 0.1 * g1_initial, "{g1_tuned} vs {g1_initial}");
    // The tuned model is a `.chain` file that checks.
    let tuned_file = dir.join("tuned.chain");
    let out = skychain(&["check", tuned_file.to_str().unwrap()]);
    assert!(out.status.success());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_model_that_cannot_be_studied_is_an_error() {
    let dir = out_dir("bad");
    // No requirement: nothing to report on.
    let path = model("models/examples/compound_pendulum.chain");
    let out = skychain(&[
        "report",
        path.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no requirement"), "{err}");
    // A closed loop that cannot be built: its diagnostic, once, with its span.
    let path = model("models/examples/pointing_loop.chain");
    let out = skychain(&[
        "report",
        path.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.matches("error[E0915]").count(), 1, "{err}");
    assert!(err.contains("pointing_loop.chain:"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The page renders in headless Chromium (Debian's `chromium` package): a screenshot is
/// written and Chromium reports no error about the page. Run with `cargo test --test
/// cli_report -- --ignored`.
#[test]
#[ignore = "needs /usr/bin/chromium (apt-get install chromium)"]
fn the_page_renders_in_headless_chromium() {
    let dir = tune_axis_report("chromium");
    let shot = dir.join("screenshot.png");
    let url = format!("file://{}", dir.join("report.html").display());
    let out = Command::new("chromium")
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            "--window-size=1200,4000",
            &format!("--screenshot={}", shot.display()),
            &url,
        ])
        .output()
        .expect("chromium runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let png = std::fs::read(&shot).expect("a screenshot");
    assert!(
        png.starts_with(b"\x89PNG") && png.len() > 20_000,
        "{} bytes",
        png.len()
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !err.contains("Uncaught") && !err.contains("ERR_FILE_NOT_FOUND"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
