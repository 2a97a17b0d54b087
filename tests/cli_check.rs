//! `skychain check` and `skychain fmt`: exit codes and where their output goes.

use std::path::PathBuf;

mod common;
use common::{root, skychain};

#[test]
fn check_accepts_the_models_with_one_line_each() {
    let mut args = vec!["check", "models/fireball.chain"];
    let examples: Vec<String> = std::fs::read_dir(root().join("models/examples"))
        .expect("examples")
        .filter_map(|e| e.ok())
        .map(|e| format!("models/examples/{}", e.file_name().to_string_lossy()))
        .filter(|p| p.ends_with(".chain"))
        .collect();
    args.extend(examples.iter().map(String::as_str));
    let out = skychain(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(stdout.lines().count(), args.len() - 1, "{stdout}");
    assert!(stdout.lines().all(|l| l.contains(": ok")), "{stdout}");
    assert!(out.stderr.is_empty());
}

#[test]
fn check_rejects_a_fail_case_with_its_diagnostics_on_stderr() {
    let out = skychain(&[
        "check",
        "tests/models/fail/duplicate_name.chain",
        "models/examples/compound_pendulum.chain",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("error[E0102]: `mass` is defined twice"),
        "{stderr}"
    );
    assert!(stderr.contains("first defined here"), "{stderr}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("compound_pendulum.chain: ok"));
}

#[test]
fn check_reports_an_unreadable_file() {
    let out = skychain(&["check", "tests/models/no_such_file.chain"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read"));
}

#[test]
fn fmt_check_and_rewrite() {
    let dir = std::env::temp_dir().join(format!("skychain-fmt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file: PathBuf = dir.join("messy.chain");
    std::fs::write(&file, "const   a=1 m // note\nparam b = 2 kg +- 5 %\n").expect("write");
    let path = file.to_str().expect("utf-8 path");
    let out = skychain(&["fmt", "--check", path]);
    assert_eq!(out.status.code(), Some(1), "a messy file fails --check");
    let out = skychain(&["fmt", path]);
    assert!(out.status.success());
    assert_eq!(
        std::fs::read_to_string(&file).expect("read"),
        "const a = 1 m  // note\nparam b = 2 kg ± 5%\n"
    );
    let out = skychain(&["fmt", "--check", path]);
    assert!(out.status.success(), "formatted file passes --check");
    std::fs::write(&file, "const a = \n").expect("write");
    let out = skychain(&["fmt", path]);
    assert_eq!(out.status.code(), Some(1), "a syntax error fails");
    assert!(String::from_utf8_lossy(&out.stderr).contains("E0001"));
    let _ = std::fs::remove_dir_all(&dir);
}
