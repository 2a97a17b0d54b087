//! Helpers shared by the end-to-end tests: run the `skychain` binary from the repository
//! root, parse its `--json` output, and make scratch directories.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root (the CLI package's directory).
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// `skychain ARGS…` run from the repository root, with extra environment variables.
pub fn skychain_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_skychain"));
    cmd.args(args).current_dir(root());
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("the skychain binary runs")
}

/// `skychain ARGS…` run from the repository root.
pub fn skychain(args: &[&str]) -> Output {
    skychain_env(args, &[])
}

/// The one JSON object a successful `skychain ARGS…` prints (the command must succeed).
pub fn json(args: &[&str]) -> serde_json::Value {
    json_env(args, &[])
}

/// [`json`] with extra environment variables.
pub fn json_env(args: &[&str], env: &[(&str, &str)]) -> serde_json::Value {
    let out = skychain_env(args, env);
    assert!(
        out.status.success(),
        "skychain {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    output_json(&out)
}

/// The one JSON object on the output's stdout.
pub fn output_json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

/// The numbers of a JSON array.
pub fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

/// A fresh, empty directory under the system's temporary directory, unique to `name` and
/// this process.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("skychain-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch directory");
    dir
}
