//! Benchmarks of the H∞ norm and of the frequency response on the reference systems of
//! `tests/data/hinf` (the same matrices as the peer benchmark `hinf_norm_bench.py`):
//! `hinf/<name>` is one full `hinf_norm` call (equilibration, poles, level-set iteration,
//! peak refinement), `freqresp_1000/<name>` a 1000-point response on a log grid from
//! 1e-2 to 1e3 rad/s (Hessenberg evaluator, rayon over frequencies). `fireball_gamma1`
//! (`benches/data`, no peer) is the size the FIREBall tuning works at: the closed loop's γ1
//! channel at nominal parameters, 157 states less its hidden zero mode, 8 inputs, 3 outputs.

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use skychain_runtime::StateSpace;
use skychain_runtime::analysis::remove_hidden_zero_modes;
use skychain_runtime::freqresp::{freqresp, logspace};
use skychain_runtime::norms::hinf_norm;

fn rows(v: &serde_json::Value, key: &str) -> Vec<Vec<f64>> {
    v[key]
        .as_array()
        .expect("matrix is an array of rows")
        .iter()
        .map(|r| {
            r.as_array()
                .expect("row is an array")
                .iter()
                .map(|x| x.as_f64().expect("entry is a number"))
                .collect()
        })
        .collect()
}

fn load(path: PathBuf) -> StateSpace {
    let text = std::fs::read_to_string(path).expect("system file");
    let v: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
    StateSpace::from_rows(
        &rows(&v, "A"),
        &rows(&v, "B"),
        &rows(&v, "C"),
        &rows(&v, "D"),
    )
    .expect("consistent system")
}

fn systems() -> Vec<(String, StateSpace)> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("tests/data/hinf");
    let mut all: Vec<(String, StateSpace)> = ["flex3", "n10", "n50", "n100", "n200"]
        .iter()
        .map(|name| {
            let sys = load(dir.join(format!("{name}.json")));
            ((*name).to_string(), sys)
        })
        .collect();
    let fireball = load(root.join("benches/data/fireball_gamma1.json"));
    let (fireball, _) = remove_hidden_zero_modes(&fireball, 1e-15).expect("hidden mode removal");
    all.push(("fireball_gamma1".to_string(), fireball));
    all
}

fn bench(c: &mut Criterion) {
    let systems = systems();
    let mut g = c.benchmark_group("hinf");
    g.sample_size(20);
    for (name, sys) in &systems {
        g.bench_function(name.as_str(), |b| {
            b.iter(|| hinf_norm(sys).expect("H∞ norm"))
        });
    }
    g.finish();
    let omegas = logspace(-2.0, 3.0, 1000);
    let mut g = c.benchmark_group("freqresp_1000");
    g.sample_size(20);
    for (name, sys) in &systems {
        g.bench_function(name.as_str(), |b| {
            b.iter(|| freqresp(sys, &omegas).expect("frequency response"))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
