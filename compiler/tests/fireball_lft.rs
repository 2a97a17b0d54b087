//! The FIREBall chain with the paper's fifteen uncertain parameters, realised as one LFT,
//! against the chain assembled directly in plain numbers at random points of the box:
//! exact over the box, nominal at δ = 0, and fewer repetitions than a naive realisation.

use faer::c64;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use skychain_compiler::lft_model::realize;
use skychain_compiler::mechanics::assembly::assemble;

mod common;
use common::{numeric_plant, parameters, reference, symbolic_fireball};

fn rel_diff(a: &faer::Mat<c64>, b: &faer::Mat<c64>) -> f64 {
    let mut num = 0.0f64;
    let mut den = 0.0f64;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            num = num.max((a[(i, j)] - b[(i, j)]).norm());
            den = den.max(b[(i, j)].norm());
        }
    }
    num / den
}

#[test]
fn fireball_lft_is_exact_over_the_box() {
    let data = reference();
    let params = parameters(&data);
    let model = assemble(&symbolic_fireball(&data, &params)).unwrap();
    let lft = realize(&model, params.clone()).unwrap();
    let reps = lft.system.repetitions();
    let total: usize = reps.iter().sum();
    let naive: usize = lft.naive_repetitions.iter().sum();
    eprintln!(
        "repetitions {reps:?} (total {total}); naive {:?} (total {naive})",
        lft.naive_repetitions
    );
    assert!(total < naive, "{total} vs naive {naive}");

    let omegas: Vec<f64> = (0..50)
        .map(|i| 10f64.powf(-3.0 + 5.0 * f64::from(i) / 49.0))
        .collect();
    let check = |delta: &[f64]| {
        let values: Vec<f64> = params
            .iter()
            .zip(delta)
            .map(|(p, &d)| p.to_physical(d))
            .collect();
        let direct = numeric_plant(&data, &values);
        let closed = lft.system.at_delta(delta).unwrap();
        let mut worst = 0.0f64;
        for &w in &omegas {
            let s = c64::new(0.0, w);
            worst = worst.max(rel_diff(&closed.eval(s).unwrap(), &direct.eval(s).unwrap()));
        }
        worst
    };
    let nominal = check(&vec![0.0; params.len()]);
    assert!(nominal < 1e-9, "nominal: {nominal:e}");
    let mut rng = ChaCha8Rng::seed_from_u64(20261212);
    let mut worst = 0.0f64;
    for _ in 0..100 {
        let delta: Vec<f64> = (0..params.len())
            .map(|_| rng.random_range(-1.0..=1.0))
            .collect();
        worst = worst.max(check(&delta));
    }
    eprintln!("worst relative frequency-response difference over 100 points: {worst:e}");
    assert!(worst < 1e-9, "{worst:e}");
}
