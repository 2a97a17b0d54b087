//! The CLI takes the closed loop of a model compiled into the binary (`skychain_models`)
//! from the generated code when the file given is that model (same source fingerprint,
//! imports included), and lowers any other file in process; both give the same numbers.

mod common;

use common::{json, json_env, root, scratch};

/// A copy of `models/fireball.chain` and its import in a scratch directory, the root file's
/// text passed through `edit`.
fn copy_of_fireball(name: &str, edit: impl Fn(String) -> String) -> std::path::PathBuf {
    let dir = scratch(name);
    std::fs::create_dir_all(dir.join("common")).expect("common/");
    std::fs::copy(
        root().join("models/common/pointing.chain"),
        dir.join("common/pointing.chain"),
    )
    .expect("import copied");
    let text = std::fs::read_to_string(root().join("models/fireball.chain")).expect("model");
    let path = dir.join("fireball.chain");
    std::fs::write(&path, edit(text)).expect("model copied");
    path
}

fn compiled_module(path: &str) -> serde_json::Value {
    let v = json(&["check", path, "--json"]);
    v["files"][0]["compiled"].clone()
}

#[test]
fn a_compiled_model_is_recognised_by_its_texts_not_its_path() {
    assert_eq!(
        compiled_module("models/fireball.chain"),
        "skychain_models::fireball"
    );
    assert_eq!(compiled_module("models/ldb.chain"), "skychain_models::ldb");
    let same = copy_of_fireball("compiled-same", |t| t);
    assert_eq!(
        compiled_module(same.to_str().expect("utf-8 path")),
        "skychain_models::fireball"
    );
    let edited = copy_of_fireball("compiled-edited", |t| t + "\n// one more comment\n");
    assert_eq!(
        compiled_module(edited.to_str().expect("utf-8 path")),
        serde_json::Value::Null
    );
    assert_eq!(
        compiled_module("models/examples/pointing_loop.chain"),
        serde_json::Value::Null
    );
    let forced = json_env(
        &["check", "models/fireball.chain", "--json"],
        &[("SKYCHAIN_INTERPRET", "1")],
    );
    assert_eq!(forced["files"][0]["compiled"], serde_json::Value::Null);
    let text = common::skychain(&["check", "models/fireball.chain"]);
    assert!(
        String::from_utf8_lossy(&text.stdout).contains("(compiled: skychain_models::fireball)"),
        "{}",
        String::from_utf8_lossy(&text.stdout)
    );
}

#[test]
fn generated_and_interpreted_closed_loops_give_the_same_gammas() {
    let args = [
        "analyze",
        "models/fireball.chain",
        "--samples",
        "2",
        "--json",
    ];
    let generated = json(&args);
    let interpreted = json_env(&args, &[("SKYCHAIN_INTERPRET", "1")]);
    for key in [
        "gamma_nominal",
        "gamma_sampled_max",
        "states",
        "hidden_modes",
        "stable_fraction",
    ] {
        assert_eq!(generated[key], interpreted[key], "{key}");
    }
    let g = generated["gamma_nominal"].as_array().expect("γ");
    assert_eq!(g.len(), 3);
    // K2 on FIREBall: γ1 ≈ 0.744 (the report's figure), a check that a value was computed.
    let g1 = g[0].as_f64().expect("γ1");
    assert!((g1 - 0.7444).abs() < 1e-3, "γ1 = {g1}");
}
