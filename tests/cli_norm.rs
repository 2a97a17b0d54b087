//! End-to-end tests of `skychain norm`: the SLICOT reference values through the CLI, the
//! JSON keys, and bad input files (clear message, non-zero exit, never a panic).

use std::path::{Path, PathBuf};

mod common;
use common::skychain;

fn reference_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("runtime/tests/data/hinf")
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn json_matches_slicot_on_every_reference_system() {
    let mut seen = 0;
    for entry in std::fs::read_dir(reference_dir()).unwrap() {
        let path = entry.unwrap().path();
        let reference: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let out = skychain(&["norm", path.to_str().unwrap(), "--json"]);
        assert!(
            out.status.success(),
            "{}: {}",
            path.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let got: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let hinf = got["hinf"].as_f64().unwrap();
        let omega = got["omega_peak"].as_f64().unwrap();
        assert!(
            rel(hinf, reference["hinf"].as_f64().unwrap()) < 1e-8,
            "{}: {hinf}",
            path.display()
        );
        assert!(
            rel(omega, reference["omega_peak"].as_f64().unwrap()) < 1e-6,
            "{}: {omega}",
            path.display()
        );
        assert_eq!(got["stable"], serde_json::Value::Bool(true));
        for key in [
            "h2",
            "spectral_abscissa",
            "hinf_status",
            "states",
            "inputs",
            "outputs",
            "iterations",
        ] {
            assert!(got.get(key).is_some(), "{}: no key {key}", path.display());
        }
        seen += 1;
    }
    assert_eq!(seen, 5, "five reference systems");
}

#[test]
fn human_output_names_the_quantities() {
    let out = skychain(&["norm", reference_dir().join("flex3.json").to_str().unwrap()]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("H∞ norm:   5000.00014611 at ω = 0.99999998"),
        "{text}"
    );
    assert!(text.contains("stable:    yes"), "{text}");
    // One mode x'' + 2ζω x' + ω² x = u, y = x: H2² = 1/(4 ζ ω³), H∞ = 1/(2ζ√(1−ζ²) ω²)
    // at ω√(1 − 2ζ²).
    let (w, z) = (2.0f64, 0.05f64);
    let path = write_temp(
        "mode.json",
        &format!(
            r#"{{"A": [[0, 1], [{}, {}]], "B": [[0], [1]], "C": [[1, 0]], "D": [[0]]}}"#,
            -w * w,
            -2.0 * z * w
        ),
    );
    let out = skychain(&["norm", path.to_str().unwrap(), "--json"]);
    let got: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let h2 = (1.0 / (4.0 * z * w.powi(3))).sqrt();
    let hinf = 1.0 / (2.0 * z * (1.0 - z * z).sqrt() * w * w);
    assert!(rel(got["h2"].as_f64().unwrap(), h2) < 1e-12, "{got}");
    assert!(rel(got["hinf"].as_f64().unwrap(), hinf) < 1e-10, "{got}");
    assert!(
        rel(
            got["omega_peak"].as_f64().unwrap(),
            w * (1.0 - 2.0 * z * z).sqrt()
        ) < 1e-8,
        "{got}"
    );
}

fn write_temp(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("skychain-cli-norm-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn bad_files_fail_with_a_message() {
    let cases = [
        (
            "missing.json",
            r#"{"A": [[1]], "B": [[1]], "C": [[1]]}"#,
            "missing key `D`",
        ),
        (
            "ragged.json",
            r#"{"A": [[-1, 0], [1]], "B": [[1], [0]], "C": [[1, 0]], "D": [[0]]}"#,
            "ragged rows",
        ),
        (
            "sizes.json",
            r#"{"A": [[-1]], "B": [[1, 0]], "C": [[1]], "D": [[0]]}"#,
            "do not fit",
        ),
        (
            "nan.json",
            r#"{"A": [[-1]], "B": [["one"]], "C": [[1]], "D": [[0]]}"#,
            "is not a number",
        ),
        ("syntax.json", r#"{"A": [[-1]"#, "not valid JSON"),
    ];
    for (name, text, expect) in cases {
        let path = write_temp(name, text);
        let out = skychain(&["norm", path.to_str().unwrap(), "--json"]);
        assert!(!out.status.success(), "{name} should fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(expect) && err.contains(name), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
    let out = skychain(&["norm", "/nonexistent/system.json"]);
    assert!(!out.status.success());
}

#[test]
fn unstable_system_reports_infinity_not_nan() {
    let path = write_temp(
        "unstable.json",
        r#"{"A": [[0.5]], "B": [[1]], "C": [[1]], "D": [[0]]}"#,
    );
    let out = skychain(&["norm", path.to_str().unwrap(), "--json"]);
    assert!(out.status.success());
    let got: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(got["hinf"], serde_json::Value::Null);
    assert_eq!(got["h2"], serde_json::Value::Null);
    assert_eq!(got["stable"], serde_json::Value::Bool(false));
    assert_eq!(got["hinf_status"], "unstable");
    assert!(!String::from_utf8_lossy(&out.stdout).contains("NaN"));
}
