//! End-to-end tests of `skychain robust`: the Robust Control Toolbox two-mass example
//! (`tests/models/run/two_mass.chain`) through the CLI — robust stability margin, critical
//! frequency and destabilising point against the MATLAB values — a parameter with an
//! asymmetric range in physical units, the JSON keys, and bad input (message, non-zero
//! exit).

use std::path::{Path, PathBuf};

mod common;
use common::{json, skychain};

fn model(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/models/run")
        .join(name)
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("a number, got {v}"))
}

#[test]
fn two_mass_margin_matches_the_robust_control_toolbox() {
    let path = model("two_mass.chain");
    let v = json(&["robust", path.to_str().unwrap(), "--json"]);
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(|k| k.as_str()).collect();
    for key in ["model", "requirements", "stability_margin", "seconds"] {
        assert!(keys.contains(&key), "missing `{key}` in {v}");
    }
    let sm = &v["stability_margin"];
    let (lower, upper) = (f(&sm["lower"]), f(&sm["upper"]));
    // MATLAB robstab: [2.8826, 2.8864].
    assert!((2.87..=2.90).contains(&lower), "lower {lower}");
    assert!((2.87..=2.90).contains(&upper), "upper {upper}");
    assert!(lower <= upper, "[{lower}, {upper}]");
    let omega = f(&sm["omega"]);
    assert!((omega - 575.0).abs() <= 5.75, "ω {omega}");
    let d = &sm["destabilizing"];
    for (name, expect) in [("m1", 0.423), ("m2", 0.423), ("k", 1.577)] {
        let x = f(&d[name]);
        assert!((x - expect).abs() <= 0.01 * expect, "{name} = {x}");
    }
    // Worst-case gains: finite lower bounds attained inside the ranges, never above the
    // upper bound (null when it cannot be certified).
    let reqs = v["requirements"].as_array().unwrap();
    let names: Vec<&str> = reqs.iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["tracking", "sensitivity"]);
    for r in reqs {
        let lo = f(&r["lower"]);
        assert!(lo.is_finite() && lo > 1.0, "{r}");
        if let Some(up) = r["upper"].as_f64() {
            assert!(lo <= up, "{r}");
        }
        assert!(f(&r["omega"]) > 0.0, "{r}");
        for name in ["m1", "m2", "k"] {
            let x = f(&r["worst"][name]);
            assert!((0.8 - 1e-9..=1.2 + 1e-9).contains(&x), "{name} = {x}");
        }
    }
    // Complementary sensitivity: the worst vertex m1 = m2 = 1.2, k = 0.8 (peak 1.0475 at
    // 6.77 rad/s, by a dense frequency sweep of the closed form).
    let t = &reqs[0];
    assert!((f(&t["lower"]) - 1.0475).abs() < 1e-3, "{t}");
    assert!((f(&t["omega"]) - 6.774).abs() < 0.05, "{t}");
}

/// `tests/models/run/asymmetric.chain`: `P = 1/(s + a)`, `a = 1 in [0.5, 4]` (an asymmetric
/// range, normalised by a bilinear map), `C = 2`, unity feedback: `T = 2/(s + a + 2)` is worst
/// at the lower end `a = 0.5` (0.8 at ω = 0). Along δ the map `a(δ)` has its pole at
/// `δ = −1/c`, beyond which `a` is very negative: the stability margin is there, and the
/// destabilising `a` (physical) makes the loop unstable (`a < −2`).
#[test]
fn asymmetric_range_in_physical_units() {
    let path = model("asymmetric.chain");
    let v = json(&["robust", path.to_str().unwrap(), "--json"]);
    let r = &v["requirements"][0];
    assert!((f(&r["lower"]) - 0.8).abs() < 1e-9, "{r}");
    assert!((f(&r["worst"]["a"]) - 0.5).abs() < 1e-9, "{r}");
    assert!(f(&r["omega"]).abs() < 1e-6, "{r}");
    // The whole box certifies within 0.2 % of the attained gain, at the same frequency.
    let up = f(&r["upper"]);
    assert!((0.8..=0.8 * 1.002).contains(&up), "{r}");
    assert_eq!(r["boxes"], 1, "{r}");
    assert!(f(&r["upper_omega"]).abs() < 1e-6, "{r}");
    let (_, _, c) = skychain_runtime::uncertain::normalisation_coefficients(1.0, 0.5, 4.0);
    let kcrit = -1.0 / c;
    let sm = &v["stability_margin"];
    let (lower, upper) = (f(&sm["lower"]), f(&sm["upper"]));
    assert!(lower <= upper, "{sm}");
    assert_eq!(sm["boxes"], 0, "no branch and bound without --split: {sm}");
    assert!(
        lower >= 0.999 * kcrit && upper <= 1.001 * kcrit,
        "{sm} vs {kcrit}"
    );
    let a = f(&sm["destabilizing"]["a"]);
    assert!(a < -2.0, "destabilising a = {a}");
}

/// A peak at ω = 0 of a loop whose LFT carries an extra s = 0 state (the parameter-dependent
/// plant `k/(s² + c s + 1)` of tune_axis): the closed form at DC is
/// `W1(0) / (1 + k K(0)) = 1000 / (1 + 0.5 k)`, largest at the lower end k = 1.6.
#[test]
fn worst_case_at_zero_frequency_through_a_hidden_integrator() {
    let path = model("tune_axis.chain");
    let v = json(&[
        "robust",
        path.to_str().unwrap(),
        "--requirement",
        "gamma1",
        "--no-stability",
        "--no-upper",
        "--json",
    ]);
    let r = &v["requirements"][0];
    let expected = 1000.0 / (1.0 + 0.5 * 1.6);
    assert!(
        (f(&r["lower"]) - expected).abs() < 1e-6 * expected,
        "{r} vs {expected}"
    );
    assert!((f(&r["worst"]["k"]) - 1.6).abs() < 1e-9, "{r}");
    assert!(f(&r["omega"]).abs() < 1e-6, "{r}");
}

#[test]
fn text_output_and_errors() {
    let path = model("two_mass.chain");
    let out = skychain(&[
        "robust",
        path.to_str().unwrap(),
        "--no-stability",
        "--requirement",
        "tracking",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("tracking"), "{text}");
    assert!(!text.contains("sensitivity"), "{text}");
    assert!(text.contains("m1 = 1.2 kg"), "{text}");

    let out = skychain(&["robust", path.to_str().unwrap(), "--requirement", "nope"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no requirement `nope`"), "{err}");

    let out = skychain(&["robust", path.to_str().unwrap(), "--split", "0"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--split"), "{err}");

    let out = skychain(&["robust", path.to_str().unwrap(), "--tolerance=-0.1"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--tolerance must be a finite fraction"),
        "{err}"
    );

    let out = skychain(&["robust", "tests/models/run/missing.chain", "--json"]);
    assert!(!out.status.success());
    assert!(out.stdout.is_empty());
}

/// `--tolerance` reaches the branch and bound (`asymmetric.chain`, whose whole-box bound is
/// within 0.2 % of the attained gain 0.8): at the default 5 % the whole box does, at 0 every
/// certified level exceeds the goal (the lower bound itself) by the margin at least, so the
/// box is split up to the budget, and the leaves over the goal still get finite levels.
#[test]
fn a_zero_tolerance_splits_the_box_up_to_the_budget() {
    let path = model("asymmetric.chain");
    let run = |extra: &[&str]| {
        let mut args = vec!["robust", path.to_str().unwrap(), "--no-stability", "--json"];
        args.extend_from_slice(extra);
        let v = json(&args);
        let r = v["requirements"][0].clone();
        (f(&r["lower"]), f(&r["upper"]), r["boxes"].as_u64().unwrap())
    };
    let (lo, up, boxes) = run(&["--split", "3"]);
    assert!(
        lo <= up && up <= 1.05 * lo && boxes == 1,
        "[{lo}, {up}], {boxes} boxes"
    );
    let (lo0, up0, boxes0) = run(&["--split", "3", "--tolerance", "0"]);
    assert_eq!(lo0, lo);
    assert!(lo0 <= up0 && up0 <= 1.05 * lo0, "[{lo0}, {up0}]");
    assert_eq!(boxes0, 4, "the whole box and 3 sub-boxes");
}

/// FIREBall with the file's K2: the branch and bound certifies the declared box robustly
/// stable (the whole box's bound alone certifies only the box shrunk to 48 % about the
/// nominal). Measured on 2 cores: 65 min (a 12-min capped sweep of the whole box, then 33
/// sub-boxes over five frequency bands, 24 of them in the band of the pendulum modes).
#[test]
#[ignore = "heavy: about an hour on 2 cores"]
fn fireball_declared_box_is_certified_robustly_stable() {
    let v = json(&[
        "robust",
        "models/fireball.chain",
        "--requirement",
        "gamma3",
        "--no-upper",
        "--split",
        "64",
        "--json",
    ]);
    let sm = &v["stability_margin"];
    assert_eq!(f(&sm["lower"]), 1.0, "{sm}");
    // A destabilising point beyond the box, checked by its poles (2.35–2.44 in the runs).
    let upper = f(&sm["upper"]);
    assert!((1.05..3.0).contains(&upper), "{sm}");
    // The bound is largest near the pendulum modes.
    let mu_omega = f(&sm["mu_omega"]);
    assert!((0.2..0.35).contains(&mu_omega), "{sm}");
    let boxes = sm["boxes"].as_u64().unwrap();
    assert!((2..=5 * 64).contains(&boxes), "{sm}");
}
