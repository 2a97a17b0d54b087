//! The second mission, `models/ldb.chain` (a long-duration balloon with a short flight train
//! and a gimballed telescope, sharing FIREBall's requirement weights through
//! `models/common/pointing.chain`), end to end through the CLI with no mission-specific Rust:
//! `check`, `modes`, `lft`, `analyze`, a short `tune`, `simulate` and `robust`'s worst-case
//! search (without the certified upper bound and the stability margin, which take more
//! than ten minutes on this 116-state closed loop). The ranges asserted are the figures
//! measured when the mission was written, with some slack.

use std::path::PathBuf;

mod common;
use common::{floats, json, skychain};

const MODEL: &str = "models/ldb.chain";

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("skychain-cli-mission-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

fn in_range(what: &str, x: f64, lo: f64, hi: f64) {
    assert!(
        (lo..=hi).contains(&x),
        "{what} = {x}, expected in [{lo}, {hi}]"
    );
}

/// `check` accepts the mission (and FIREBall beside it); the open-loop
/// modes are the train's pendulums and torsions, all stable; the LFT has its Δ blocks.
#[test]
fn check_modes_and_lft() {
    let out = skychain(&["check", MODEL, "models/fireball.chain"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("models/ldb.chain: ok"), "{text}");
    assert!(text.contains("3 requirements"), "{text}");

    let v = json(&["modes", MODEL, "--json"]);
    let modes = v["modes"].as_array().expect("modes");
    let of = |kind: &str| -> Vec<f64> {
        modes
            .iter()
            .filter(|m| m["kind"] == kind && m["im"].as_f64().expect("im") > 0.0)
            .map(|m| m["omega"].as_f64().expect("omega"))
            .collect()
    };
    for m in modes.iter().filter(|m| m["kind"] != "rigid-body") {
        let re = m["re"].as_f64().expect("re");
        assert!(re < 0.0, "an undamped or unstable mode: {m}");
    }
    // The whole train about its top (0.36 rad/s), the gondola under its pivot (3.3-3.4 rad/s).
    let about_x = of("pendulum about x");
    let about_y = of("pendulum about y");
    assert!(about_x.len() >= 4 && about_y.len() >= 4, "{modes:?}");
    in_range("first pendulum about x", about_x[0], 0.33, 0.38);
    in_range("first pendulum about y", about_y[0], 0.33, 0.38);
    assert!(
        about_y.iter().any(|w| (3.0..3.8).contains(w)),
        "gondola pendulum: {about_y:?}"
    );
    assert!(!of("torsion").is_empty(), "torsion modes: {modes:?}");

    let v = json(&["lft", MODEL, "--json"]);
    let blocks = v["blocks"].as_array().expect("blocks");
    let names: Vec<&str> = blocks
        .iter()
        .map(|b| b["name"].as_str().expect("name"))
        .collect();
    for p in [
        "balloon_Jxx",
        "gondola_dry_mass",
        "ballast_mass",
        "theta_el",
        "tau_ro",
    ] {
        assert!(names.contains(&p), "{p} in {names:?}");
    }
    let total = v["total"].as_u64().expect("total");
    assert_eq!(total, 101, "Δ channels");
    assert!(
        total * 10 < v["naive_total"].as_u64().expect("naive"),
        "{v}"
    );
    assert!(
        blocks
            .iter()
            .any(|b| b["name"] == "theta_el" && b["angle"] == true)
    );
}

/// `analyze` with a few samples: the initial controller stabilises the nominal plant and
/// every sample, with finite γ.
#[test]
fn analyze_a_few_samples() {
    let v = json(&["analyze", MODEL, "--samples", "3", "--json"]);
    assert_eq!(
        v["requirements"],
        serde_json::json!(["pointing", "tracking", "stroke"])
    );
    assert_eq!(v["stable_nominal"], true);
    assert_eq!(v["stable_fraction"].as_f64(), Some(1.0));
    let nominal = floats(&v["gamma_nominal"]);
    let sampled = floats(&v["gamma_sampled_max"]);
    in_range(
        "γ pointing",
        nominal[0],
        NOMINAL[0] * 0.99,
        NOMINAL[0] * 1.01,
    );
    in_range(
        "γ tracking",
        nominal[1],
        NOMINAL[1] * 0.99,
        NOMINAL[1] * 1.01,
    );
    in_range("γ stroke", nominal[2], NOMINAL[2] * 0.99, NOMINAL[2] * 1.01);
    for (s, n) in sampled.iter().zip(&nominal) {
        assert!(
            s >= n && s.is_finite() && *s < 10.0 * n,
            "sampled {s} vs nominal {n}"
        );
    }
}

/// The nominal γ of the initial design (pointing, tracking, stroke), as measured.
const NOMINAL: [f64; 3] = [37.336, 1.7410, 0.17400];

/// The optimiser iterations of the short tune.
const BUDGET: u64 = 15;

/// A short `tune` (one round, a few sampled points, capped optimiser iterations) keeps the
/// closed loop stable and does not make the objective worse; the written model reads back
/// with the tuned γ.
#[test]
fn short_tune_improves_the_objective() {
    let out_path = tmp("ldb-tuned.chain");
    let out_str = out_path.to_str().expect("utf-8 path");
    let v = json(&[
        "tune",
        MODEL,
        "--json",
        "--samples",
        "2",
        "--check-samples",
        "2",
        "--max-rounds",
        "1",
        "--max-iterations",
        &BUDGET.to_string(),
        "--out",
        out_str,
    ]);
    let st = &v["stages"][0];
    assert_eq!(st["stable"], true, "{st}");
    let nominal = floats(&st["gamma_nominal"]);
    let gamma = floats(&st["gamma"]);
    assert!(
        nominal[0] <= NOMINAL[0] + 1e-9,
        "tuned nominal γ {} vs initial {}",
        nominal[0],
        NOMINAL[0]
    );
    // Measured: 37.3 → 24.7 (pointing), 1.74 → 0.66 (tracking, now within its bound).
    assert!(nominal[0] < 0.9 * NOMINAL[0], "{nominal:?}");
    assert!(nominal[1] <= 1.0, "{nominal:?}");
    assert!(nominal.iter().zip(&gamma).all(|(n, g)| n <= g));
    assert!(gamma.iter().all(|g| g.is_finite()));
    let iterations = st["iterations"].as_u64().expect("iterations");
    assert!(
        (1..=BUDGET + 1).contains(&iterations),
        "{iterations} iterations for a budget of {BUDGET}"
    );
    let text = std::fs::read_to_string(&out_path).expect("the tuned model");
    // Written elsewhere, the tuned model imports the weights relative to itself: the import
    // is rebased on its directory and still finds models/common/pointing.chain.
    assert!(!text.contains("import \"common/pointing.chain\""), "{text}");
    assert!(text.contains("common/pointing.chain\""), "{text}");
    let a = json(&["analyze", out_str, "--samples", "0", "--json"]);
    let _ = std::fs::remove_dir_all(out_path.parent().expect("temp dir"));
    assert_eq!(a["stable_nominal"], true);
    let again = floats(&a["gamma_nominal"]);
    for (x, y) in again.iter().zip(&nominal) {
        assert!((x - y).abs() <= 1e-6 * y, "analyze γ {x} vs tuned {y}");
    }
}

/// A 20 s simulation with 5 s RPE windows: finite, non-zero pointing errors.
#[test]
fn simulate_gives_a_finite_rpe() {
    let v = json(&[
        "simulate",
        MODEL,
        "--duration",
        "20",
        "--window",
        "5",
        "--json",
    ]);
    let rpe = floats(&v["rpe_arcsec"]);
    let ape = floats(&v["ape_arcsec"]);
    assert_eq!(rpe.len(), 3);
    for (r, a) in rpe.iter().zip(&ape) {
        assert!(r.is_finite() && *r > 0.0 && a.is_finite(), "{v}");
    }
}

/// The worst-case search of `robust` on the mission (lower bounds; the certified upper
/// bound and the stability margin are the slow parts on a model of this size): each
/// worst case is at least the nominal γ, and finite.
#[test]
fn robust_finds_worst_cases_above_the_nominal() {
    let v = json(&["robust", MODEL, "--no-upper", "--no-stability", "--json"]);
    let reqs = v["requirements"].as_array().expect("requirements");
    assert_eq!(reqs.len(), 3, "{v}");
    for (r, nominal) in reqs.iter().zip(NOMINAL) {
        let lower = r["lower"].as_f64().expect("a finite lower bound");
        assert!(
            lower.is_finite() && lower >= nominal * (1.0 - 1e-6),
            "{r} vs nominal {nominal}"
        );
        let worst = r["worst"].as_object().expect("the worst parameters");
        assert!(
            ["ballast_mass", "theta_el", "tau_el"]
                .iter()
                .all(|p| worst.contains_key(*p)),
            "{r}"
        );
    }
}
