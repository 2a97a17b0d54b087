//! End-to-end tests of `skychain analyze`.
//!
//! `tests/models/run/single_axis.chain` (FIREBall's elevation axis on a disturbed platform)
//! through the CLI: its three γ agree with an independent evaluation written here — the
//! closed-loop transfers solved by hand from the block diagram, each block evaluated at
//! `s = jω` from its formula (Padé delays from their closed form), the H∞ norm as the
//! maximum over a dense logarithmic grid refined by golden-section search around its peaks.
//! Also: the JSON keys, seeded sampling, and FIREBall's closed loop with K2.

use faer::c64;

mod common;
use common::{floats, skychain};

fn analyze_json(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["analyze"];
    all.extend_from_slice(args);
    all.push("--json");
    let out = skychain(&all);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

/// Polynomial with descending coefficients at `s`.
fn poly(c: &[f64], s: c64) -> c64 {
    c.iter().fold(c64::new(0.0, 0.0), |acc, &a| acc * s + a)
}

fn ratio(num: &[f64], den: &[f64], s: c64) -> c64 {
    poly(num, s) / poly(den, s)
}

/// Third-order Padé approximation of `e^{−sT}`: `N(−sT)/N(sT)`,
/// `N(x) = 1 + x/2 + x²/10 + x³/120`.
fn pade3(t: f64, s: c64) -> c64 {
    let n = |x: c64| 1.0 + x * 0.5 + x * x * 0.1 + x * x * x / 120.0;
    n(-s * t) / n(s * t)
}

/// σ_max of the three weighted transfers of single_axis.chain at `ω` (rad/s).
fn single_axis_gains(omega: f64) -> [f64; 3] {
    let s = c64::new(0.0, omega);
    let one = c64::new(1.0, 0.0);
    let tau_el = 0.032;
    let (tau1, tau2) = (0.066, 94.0);
    let gd = ratio(&[2e-5, 1e-5], &[1.0, 0.05, 0.6], s);
    let m_los = ratio(
        &[2.0 * 18800.0, 2.0 * 18800.0 * 1e-3],
        &[tau_el, 1.0, 0.0, 0.0],
        s,
    );
    let p40 = pade3(0.040, s);
    let p1 = pade3(0.001, s);
    let w_gyro = 5e-6 / s;
    let w_optic = 4.5e-8;
    let f = (s * tau1 / (s * tau1 + 1.0)) * (s * tau2 / (s * tau2 + 1.0));
    let k = ratio(
        &[0.36, 33.0, 284.0, 4823.0],
        &[1.0, 1054.0, 1807.0, 665.0],
        s,
    );
    // los_hat = a·G_d d + b·m + F W_gyro n1 + (1 − F) W_optic n2, m = M_los K (r − los_hat)
    let a = (one - f) * p40 + f;
    let b = (one - f) * p40 + f * p1;
    let l = m_los * k;
    let t = l / (one + l * b);
    // m (the mirror's contribution to the LOS) per input
    let m_d = -t * a * gd;
    let m_n1 = -t * f * w_gyro;
    let m_n2 = -t * (one - f) * w_optic;
    let m_r = t;
    // e = r − G_d d − m
    let e_d = -gd - m_d;
    let (e_n1, e_n2, e_r) = (-m_n1, -m_n2, one - m_r);
    let t_rpe: f64 = 100.0;
    let w_ed = ratio(
        &[t_rpe * t_rpe, t_rpe * 12f64.sqrt(), 0.0],
        &[t_rpe * t_rpe, 6.0 * t_rpe, 12.0],
        s,
    ) / 5e-7;
    let w_er = ratio(&[1.0, 20.0], &[1.0, 0.02], s) * 0.5;
    let w_u = ratio(&[1.0, 0.56, 0.16], &[1.0, 56.0, 1600.0], s)
        * ratio(&[100.0, 0.01], &[100.0, 1.0], s).powi(2)
        * 2.5e5;
    let row = |xs: &[c64]| xs.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
    [
        w_ed.norm() * row(&[e_d, e_n1, e_n2]),
        (w_er * e_r).norm(),
        // θ_a = m / 2
        w_u.norm() * 0.5 * row(&[m_d, m_n1, m_n2]),
    ]
}

/// `sup_ω g(ω)` by a dense grid (20 points per decade over 1e-5..1e5 rad/s) refined by
/// golden-section search on log ω around the ten highest grid points.
fn sup(g: impl Fn(f64) -> f64) -> f64 {
    let n = 4001;
    let logw: Vec<f64> = (0..n)
        .map(|i| -5.0 + 10.0 * i as f64 / (n - 1) as f64)
        .collect();
    let vals: Vec<f64> = logw.iter().map(|&x| g(10f64.powf(x))).collect();
    let mut order: Vec<usize> = (1..n - 1).collect();
    order.sort_by(|&i, &j| vals[j].total_cmp(&vals[i]));
    let mut best = vals.iter().copied().fold(0.0, f64::max);
    let phi = (5f64.sqrt() - 1.0) / 2.0;
    for &i in order.iter().take(10) {
        let (mut lo, mut hi) = (logw[i - 1], logw[i + 1]);
        for _ in 0..100 {
            let x1 = hi - phi * (hi - lo);
            let x2 = lo + phi * (hi - lo);
            if g(10f64.powf(x1)) > g(10f64.powf(x2)) {
                hi = x2;
            } else {
                lo = x1;
            }
        }
        best = best.max(g(10f64.powf(0.5 * (lo + hi))));
    }
    best
}

#[test]
fn single_axis_gammas_match_an_independent_block_by_block_evaluation() {
    let json = analyze_json(&["tests/models/run/single_axis.chain"]);
    assert_eq!(json["stable_nominal"], true);
    let ours = floats(&json["gamma_nominal"]);
    assert_eq!(ours.len(), 3);
    for (r, &got) in ours.iter().enumerate() {
        let want = sup(|w| single_axis_gains(w)[r]);
        let rel = (got - want).abs() / want;
        assert!(
            rel < 1e-6,
            "gamma{}: {got} vs independent {want} (rel {rel:e})",
            r + 1
        );
    }
}

#[test]
fn json_keys_and_seeded_samples() {
    let a = analyze_json(&[
        "tests/models/run/single_axis.chain",
        "--samples",
        "6",
        "--seed",
        "3",
    ]);
    for key in [
        "model",
        "requirements",
        "gamma_nominal",
        "gamma_sampled_max",
        "stable_nominal",
        "stable_fraction",
        "samples",
        "seed",
        "states",
        "hidden_modes",
        "worst_sample",
        "seconds",
        "plots",
    ] {
        assert!(a.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(a["samples"], 6);
    let (nominal, max) = (floats(&a["gamma_nominal"]), floats(&a["gamma_sampled_max"]));
    assert!(nominal.iter().zip(&max).all(|(n, m)| m >= n));
    let b = analyze_json(&[
        "tests/models/run/single_axis.chain",
        "--samples",
        "6",
        "--seed",
        "3",
    ]);
    assert_eq!(a["gamma_sampled_max"], b["gamma_sampled_max"]);
    assert_eq!(a["worst_sample"], b["worst_sample"]);
}

#[test]
fn plots_are_written_as_svg_and_png() {
    let dir = std::env::temp_dir().join(format!("skychain-plots-{}", std::process::id()));
    let json = analyze_json(&[
        "tests/models/run/single_axis.chain",
        "--samples",
        "3",
        "--plot",
        dir.to_str().unwrap(),
    ]);
    let plots: Vec<String> = json["plots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap().to_string())
        .collect();
    assert_eq!(plots.len(), 6, "{plots:?}");
    for p in &plots {
        let bytes = std::fs::read(p).unwrap();
        if p.ends_with(".png") {
            assert_eq!(&bytes[1..4], b"PNG");
        } else {
            assert!(p.ends_with(".svg"));
            assert!(String::from_utf8_lossy(&bytes).contains("<svg"));
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn fireball_with_k2_is_stable_with_the_published_order_of_gains() {
    let json = analyze_json(&["models/fireball.chain", "--samples", "4"]);
    assert_eq!(json["stable_nominal"], true);
    assert_eq!(json["stable_fraction"], 1.0);
    let g = floats(&json["gamma_nominal"]);
    // The paper's K2: 0.89, 0.87, 0.85 with FIREBall's own chain; ours is reconstructed
    // (see the issue note): each γ below 1 at nominal, within 20 % of the paper's.
    for (got, paper) in g.iter().zip([0.89, 0.87, 0.85]) {
        assert!(*got < 1.0 && (got / paper - 1.0).abs() < 0.2, "{g:?}");
    }
}

#[test]
#[ignore = "heavy: 1000 samples of the FIREBall closed loop (about a minute on 2 cores)"]
fn fireball_with_k2_is_stable_at_1000_samples() {
    let json = analyze_json(&["models/fireball.chain", "--samples", "1000"]);
    assert_eq!(json["stable_nominal"], true);
    assert_eq!(json["stable_fraction"], 1.0);
}

#[test]
fn a_model_without_requirements_is_an_error_not_a_panic() {
    let dir = std::env::temp_dir().join(format!("skychain-noreq-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("noreq.chain");
    std::fs::write(
        &file,
        "model noreq\ninput r\ntf G = 1 / (s + 1)\nconnect r -> G\n",
    )
    .unwrap();
    let out = skychain(&["analyze", file.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("requirement"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
