//! The build-script API from a user's crate: a scratch crate in a temporary directory, with
//! its own `build.rs` calling `skychain_compiler::codegen::compile_models("models")`, built
//! by `cargo` in a subprocess. A good model builds and links; a broken one fails the build
//! with the model's rendered diagnostic (source snippet included) on stderr.
//!
//! Ignored by default: on a cold target directory (`target/scratch`) the scratch crate
//! compiles the compiler and its dependencies (a few minutes on two cores). Run with
//! `cargo test -p skychain-generated --test scratch_crate -- --ignored`.

use std::path::{Path, PathBuf};
use std::process::Command;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .canonicalize()
        .expect("workspace")
}

fn write(path: &Path, text: &str) {
    std::fs::create_dir_all(path.parent().expect("a parent")).expect("mkdir");
    std::fs::write(path, text).expect("write");
}

fn cargo_build(dir: &Path) -> std::process::Output {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    Command::new(cargo)
        .args(["build", "--offline", "--quiet"])
        .current_dir(dir)
        .env("CARGO_TARGET_DIR", workspace().join("target/scratch"))
        .env_remove("RUSTFLAGS")
        .output()
        .expect("cargo runs")
}

#[test]
#[ignore = "builds a scratch crate with cargo: minutes on a cold target/scratch"]
fn a_users_build_script_compiles_models_and_fails_on_a_broken_one() {
    let ws = workspace();
    let dir = std::env::temp_dir().join(format!("skychain-scratch-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let path = |p: &str| ws.join(p).display().to_string();
    write(
        &dir.join("Cargo.toml"),
        &format!(
            r#"[package]
name = "scratch"
version = "0.0.0"
edition = "2024"

[workspace]

[dependencies]
skychain-runtime = {{ path = "{}" }}

[build-dependencies]
skychain-compiler = {{ path = "{}" }}

[profile.dev.build-override]
opt-level = 3
"#,
            path("runtime"),
            path("compiler")
        ),
    );
    std::fs::copy(ws.join("Cargo.lock"), dir.join("Cargo.lock")).expect("lock file");
    write(
        &dir.join("build.rs"),
        r#"fn main() {
    if let Err(e) = skychain_compiler::codegen::compile_models("models") {
        eprintln!("{e}");
        std::process::exit(1);
    }
}
"#,
    );
    write(
        &dir.join("src/lib.rs"),
        r#"pub mod model {
    include!(concat!(env!("OUT_DIR"), "/model.rs"));
}

pub fn nominal_states() -> usize {
    model::plant(&model::Parameters::default()).map_or(0, |g| g.nstates())
}
"#,
    );
    let model = dir.join("models/model.chain");

    // A good model builds and links.
    let good =
        std::fs::read_to_string(ws.join("tests/models/link/tilted_push.chain")).expect("model");
    write(&model, &good);
    let out = cargo_build(&dir);
    assert!(
        out.status.success(),
        "the good model must build:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );

    // A broken model fails the build with the rendered diagnostic on stderr.
    let broken = std::fs::read_to_string(ws.join("tests/models/link/broken/negative_mass.chain"))
        .expect("model");
    write(&model, &broken);
    let out = cargo_build(&dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "the broken model must fail the build"
    );
    for expected in [
        "error[E0401]: `mass` must be positive",
        "models/model.chain:16:12",
        "16 │     mass = bob_mass",
        "^^^^^^^^ nominal value -1 kg",
        "error: could not compile model models/model.chain",
    ] {
        assert!(
            stderr.contains(expected),
            "missing `{expected}` in:\n{stderr}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
