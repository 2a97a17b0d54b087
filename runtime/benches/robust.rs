//! Benchmarks of robust analysis on the two-mass example of the Robust Control Toolbox
//! (m1, m2, k = 1 ± 20 %, controller 100((s + 1)/(0.001 s + 1))³, unity feedback):
//! `robstab/two_mass` is one full [`robust_stability`] call (certified μ sweep plus the
//! destabilising search), `wcgain/two_mass` one [`worst_case_gain`] of r → y (multistart
//! ascent plus the certified skewed-μ sweep).

use criterion::{Criterion, criterion_group, criterion_main};
use faer::Mat;
use skychain_runtime::StateSpace;
use skychain_runtime::interconnect::lft_lower;
use skychain_runtime::robust::{
    RobstabOptions, WcGainOptions, robust_stability, select_channels, worst_case_gain,
};
use skychain_runtime::tf::TransferFunction;
use skychain_runtime::uncertain::{UncertainParameter, UncertainSystem};

fn mat(rows: &[&[f64]]) -> Mat<f64> {
    Mat::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

/// The closed loop, inputs (w1, w2, wk, r), outputs (z1, z2, zk, y) (see tests/robust/main.rs
/// for the derivation of the LFT).
fn two_mass() -> UncertainSystem {
    let a = mat(&[
        &[0.0, 1.0, 0.0, 0.0],
        &[-1.0, 0.0, 1.0, 0.0],
        &[0.0, 0.0, 0.0, 1.0],
        &[1.0, 0.0, -1.0, 0.0],
    ]);
    // Inputs (w1, w2, wk, r, u); outputs (z1, z2, zk, y, e = r − y).
    let b = mat(&[
        &[0.0, 0.0, 0.0, 0.0, 0.0],
        &[-0.2, 0.0, 0.2, 0.0, 1.0],
        &[0.0, 0.0, 0.0, 0.0, 0.0],
        &[0.0, -0.2, -0.2, 0.0, 0.0],
    ]);
    let c = mat(&[
        &[-1.0, 0.0, 1.0, 0.0],
        &[1.0, 0.0, -1.0, 0.0],
        &[-1.0, 0.0, 1.0, 0.0],
        &[0.0, 0.0, 1.0, 0.0],
        &[0.0, 0.0, -1.0, 0.0],
    ]);
    let d = mat(&[
        &[-0.2, 0.0, 0.2, 0.0, 1.0],
        &[0.0, -0.2, -0.2, 0.0, 0.0],
        &[0.0, 0.0, 0.0, 0.0, 0.0],
        &[0.0, 0.0, 0.0, 0.0, 0.0],
        &[0.0, 0.0, 0.0, 1.0, 0.0],
    ]);
    let p = StateSpace::new(a, b, c, d).expect("plant");
    let lead = TransferFunction::from_coeffs(&[1.0, 1.0], &[0.001, 1.0]).expect("lead");
    let k = &(&(&lead * &lead) * &lead) * &TransferFunction::gain(100.0).expect("gain");
    let m = lft_lower(&p, &k.to_state_space().expect("controller")).expect("closed loop");
    let par = |name: &str| UncertainParameter {
        name: name.into(),
        unit: String::new(),
        nominal: 1.0,
        lower: 0.8,
        upper: 1.2,
        angle: false,
    };
    UncertainSystem::new(m, vec![par("m1"), par("m2"), par("k")], vec![0, 1, 2])
        .expect("uncertain system")
}

fn bench(c: &mut Criterion) {
    let sys = two_mass();
    let t = select_channels(&sys, &[0], &[0]).expect("r → y");
    let mut g = c.benchmark_group("robust");
    g.sample_size(10);
    g.bench_function("robstab/two_mass", |b| {
        b.iter(|| robust_stability(&sys, &RobstabOptions::default()).expect("robstab"))
    });
    g.bench_function("wcgain/two_mass", |b| {
        b.iter(|| worst_case_gain(&t, &WcGainOptions::default()).expect("wcgain"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
