//! Benchmarks of the H∞ norm and of the frequency response on the reference systems of
//! `tests/data/hinf` (the same matrices as the peer benchmark `hinf_norm_bench.py`):
//! `hinf/<name>` is one full `hinf_norm` call (equilibration, poles, level-set iteration,
//! peak refinement), `freqresp_1000/<name>` a 1000-point response on a log grid from
//! 1e-2 to 1e3 rad/s (Hessenberg evaluator, rayon over frequencies).

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use skychain_runtime::StateSpace;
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

fn systems() -> Vec<(String, StateSpace)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/hinf");
    ["flex3", "n10", "n50", "n100", "n200"]
        .iter()
        .map(|name| {
            let text = std::fs::read_to_string(dir.join(format!("{name}.json")))
                .expect("reference system file");
            let v: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
            let sys = StateSpace::from_rows(
                &rows(&v, "A"),
                &rows(&v, "B"),
                &rows(&v, "C"),
                &rows(&v, "D"),
            )
            .expect("consistent system");
            ((*name).to_string(), sys)
        })
        .collect()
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
