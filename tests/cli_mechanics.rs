//! End-to-end tests of `skychain modes` and `skychain lft` on the models: the published
//! FIREBall pendulum modes, the closed-loop poles of tune_axis against its characteristic
//! polynomial, and the LFT's repetition counts pinned by a snapshot
//! (`tests/snapshots/fireball.lft.txt`; `UPDATE_EXPECT=1` rewrites it after a reviewed change).

use std::path::Path;

mod common;
use common::skychain;

#[test]
fn fireball_modes_hit_the_published_frequencies() {
    let out = skychain(&["modes", "models/fireball.chain", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let modes = v["modes"].as_array().unwrap();
    let about_y: Vec<f64> = modes
        .iter()
        .filter(|m| m["kind"] == "pendulum about y" && m["im"].as_f64().unwrap() > 0.0)
        .map(|m| m["omega"].as_f64().unwrap())
        .collect();
    for (w, target) in about_y.iter().zip([0.27, 0.76, 2.5, 3.5]) {
        assert!(
            (w / target - 1.0).abs() < 0.01,
            "{w} vs {target}: {about_y:?}"
        );
    }
    assert!(modes.iter().any(|m| m["kind"] == "torsion"));
    // Ballast 0 lowers the third mode (2.38 rad/s in the parameter file).
    let out = skychain(&[
        "modes",
        "models/fireball.chain",
        "--set",
        "ballast_mass=0",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let third = v["modes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| m["kind"] == "pendulum about y" && m["im"].as_f64().unwrap() > 0.0)
        .nth(2)
        .unwrap()["omega"]
        .as_f64()
        .unwrap();
    assert!((third / 2.3808 - 1.0).abs() < 1e-3, "{third}");
}

/// tune_axis with k = 1.6 (c = 0.4, τ = 50 ms): the loop `u = K (r − F G u)` has the
/// characteristic polynomial `(s² + c s + 1)(τ s + 1)(s² + 8 s + 2) + k (1.5 s² + 3 s + 1)`;
/// the weight W1 adds its pole −3e-4, and nothing else: G = k/(s² + c s + 1) is realised
/// with its two states (the nested `n · d⁻¹` form left an integrator hidden from every
/// channel).
#[test]
fn closed_loop_poles_are_the_roots_of_the_characteristic_polynomial() {
    let out = skychain(&[
        "modes",
        "tests/models/run/tune_axis.chain",
        "--closed-loop",
        "--set",
        "k=1.6",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["closed_loop"], true);
    let (k, c, tau) = (1.6, 0.4, 0.05);
    // Ascending coefficients of the product and the sum.
    let mul = |a: &[f64], b: &[f64]| {
        let mut r = vec![0.0; a.len() + b.len() - 1];
        for (i, x) in a.iter().enumerate() {
            for (j, y) in b.iter().enumerate() {
                r[i + j] += x * y;
            }
        }
        r
    };
    let mut p = mul(&mul(&[1.0, c, 1.0], &[1.0, tau]), &[2.0, 8.0, 1.0]);
    for (i, x) in [1.0, 3.0, 1.5].iter().enumerate() {
        p[i] += k * x;
    }
    let eval = |re: f64, im: f64| {
        // Horner in complex arithmetic, and the scale Σ |p_i| |λ|^i.
        let (mut a, mut b, mut scale) = (0.0f64, 0.0f64, 0.0f64);
        let r = (re * re + im * im).sqrt();
        for (i, &ci) in p.iter().enumerate().rev() {
            (a, b) = (a * re - b * im + ci, a * im + b * re);
            scale += ci.abs() * r.powi(i as i32);
        }
        (a * a + b * b).sqrt() / scale
    };
    let modes = v["modes"].as_array().unwrap();
    let mut roots = 0;
    let mut kinds = Vec::new();
    for m in modes {
        let (re, im) = (m["re"].as_f64().unwrap(), m["im"].as_f64().unwrap());
        let kind = m["kind"].as_str().unwrap();
        kinds.push(kind.to_string());
        if kind == "integrator" || (re + 3e-4).abs() < 1e-9 {
            continue;
        }
        assert!(eval(re, im) < 1e-10, "{m} is not a root");
        roots += if im > 0.0 { 2 } else { 1 };
    }
    assert_eq!(roots, 5, "{v}");
    assert_eq!(kinds.len(), 5, "{kinds:?}");
    assert!(kinds.iter().all(|k| k != "integrator"), "{kinds:?}");
    assert!(kinds.iter().all(|k| k != "unstable"), "{kinds:?}");
    // A value outside the parameter's range is refused.
    let out = skychain(&[
        "modes",
        "tests/models/run/tune_axis.chain",
        "--closed-loop",
        "--set",
        "k=9",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("outside its range"));
}

#[test]
fn bad_set_and_bad_model_fail_cleanly() {
    let out = skychain(&["modes", "models/fireball.chain", "--set", "no_such_thing=1"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no parameter named `no_such_thing`"));
    let out = skychain(&[
        "modes",
        "models/fireball.chain",
        "--set",
        "ballast_mass=heavy",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("is not a number"));
}

#[test]
fn fireball_lft_snapshot() {
    let out = skychain(&["lft", "models/fireball.chain"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots/fireball.lft.txt");
    if std::env::var_os("UPDATE_EXPECT").is_some() {
        std::fs::write(&golden, &text).unwrap();
    }
    let expect =
        std::fs::read_to_string(&golden).expect("snapshot exists (UPDATE_EXPECT=1 writes it)");
    assert_eq!(
        text, expect,
        "the LFT summary changed: review, then UPDATE_EXPECT=1"
    );
    let out = skychain(&["lft", "models/fireball.chain", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        v["total"].as_u64().unwrap() * 10 < v["naive_total"].as_u64().unwrap(),
        "{v}"
    );
}

#[test]
fn lft_of_a_model_without_a_chain_is_an_empty_summary() {
    // Transfer functions only: no bodies, so no mechanical states and no Δ channel.
    let out = skychain(&["lft", "tests/models/run/single_axis.chain"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("no flight chain"), "{text}");
    assert!(text.contains("states:  0\n"), "{text}");
    assert!(
        text.contains("Δ blocks (0 channels; naive realisation 0)"),
        "{text}"
    );
    assert!(text.contains("tau_el"), "{text}");
    let out = skychain(&["lft", "tests/models/run/single_axis.chain", "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["states"], 0);
    assert_eq!(v["total"], 0);
    assert_eq!(v["chain"], false);
}
