//! Building the FIREBall plant at 1000 random points of the parameter box: through the
//! generated code (`skychain_models::fireball::plant`, straight-line arithmetic + one LU)
//! versus the interpreted path (`Mechanics::numeric`: lowering the IR's expression trees and
//! assembling the chain at each point, then the same LU). Also the second-order matrices
//! alone (no state space), and the whole uncertain closed loop (the generalized plant every
//! CLI command starts from): rebuilt from the generated constants
//! (`skychain_runtime::compiled::plant_system(&fireball::PLANT)`) versus lowered from the IR
//! (`skychain_compiler::lower::generalized_plant`, the LFT realisation included).

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use skychain_compiler::lower::Mechanics;
use skychain_dsl::source::FsLoader;
use skychain_models::fireball;

fn samples() -> Vec<fireball::Parameters> {
    let mut rng = ChaCha8Rng::seed_from_u64(1000);
    (0..1000)
        .map(|_| {
            let d: [f64; fireball::NPARAMS] = std::array::from_fn(|_| rng.random_range(-1.0..=1.0));
            fireball::Delta::from_array(d).to_physical()
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/fireball.chain");
    let out = skychain_dsl::check_file(&path, &FsLoader).expect("readable");
    let module = out.module.as_ref().expect("checked");
    let mech = Mechanics::new(module).expect("assembles");
    let points = samples();
    let values: Vec<[f64; fireball::NPARAMS]> = points.iter().map(|p| p.to_array()).collect();

    let mut g = c.benchmark_group("fireball_plant_1000_samples");
    g.sample_size(10);
    g.bench_function("generated", |b| {
        b.iter(|| {
            for p in &points {
                black_box(fireball::plant(black_box(p)).expect("plant"));
            }
        })
    });
    g.bench_function("interpreted", |b| {
        b.iter(|| {
            for v in &values {
                let model = mech.numeric(black_box(v)).expect("model");
                black_box(model.to_state_space().expect("plant"));
            }
        })
    });
    g.finish();

    let mut g = c.benchmark_group("fireball_second_order_1000_samples");
    g.sample_size(10);
    g.bench_function("generated", |b| {
        b.iter(|| {
            for p in &points {
                black_box(fireball::second_order(black_box(p)));
            }
        })
    });
    g.bench_function("interpreted", |b| {
        b.iter(|| {
            for v in &values {
                black_box(mech.numeric(black_box(v)).expect("model"));
            }
        })
    });
    g.finish();

    let mut g = c.benchmark_group("fireball_closed_loop");
    g.sample_size(10);
    g.bench_function("generated", |b| {
        b.iter(|| {
            black_box(
                skychain_runtime::compiled::plant_system(black_box(&fireball::PLANT))
                    .expect("plant"),
            )
        })
    });
    g.bench_function("lowered", |b| {
        b.iter(|| {
            black_box(
                skychain_compiler::lower::generalized_plant(black_box(module)).expect("plant"),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
