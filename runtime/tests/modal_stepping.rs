//! The simulator's two steppings (runtime::sim::simulator): the real block-diagonal modal
//! form and the dense `[A_d | B_d]` give the same outputs and states to rounding on a
//! random stable system (real and complex modes, a non-zero initial state, noise and step
//! inputs), both checked against a naive recursion written here; a defective `A_d` (a
//! Jordan block hidden by a random similarity) is detected and stepped densely.

use faer::Mat;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use skychain_runtime::StateSpace;
use skychain_runtime::sim::{
    DiscreteSystem, MAX_MODAL_CONDITION, Simulator, Step, Stepping, WhiteNoise, zoh,
};

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn random(rng: &mut ChaCha8Rng, r: usize, c: usize) -> Vec<Vec<f64>> {
    (0..r)
        .map(|_| (0..c).map(|_| gaussian(rng)).collect())
        .collect()
}

/// Runs `sim` for `steps` steps and returns the outputs and the final state.
fn run(mut sim: Simulator<'_>, steps: u64) -> (Vec<Vec<f64>>, Vec<f64>) {
    let mut out = Vec::new();
    sim.run(steps, |_, _, y| out.push(y.to_vec()));
    (out, sim.state())
}

/// The recursion `x_{k+1} = A_d x_k + B_d u_k`, `y_k = C x_k + D u_k` in plain loops, with
/// the inputs given per step.
fn naive(sys: &DiscreteSystem, x0: &[f64], u: &[Vec<f64>]) -> (Vec<Vec<f64>>, Vec<f64>) {
    let (n, m, p) = (sys.nstates(), sys.ninputs(), sys.noutputs());
    let mut x = x0.to_vec();
    let mut ys = Vec::new();
    for uk in u {
        ys.push(
            (0..p)
                .map(|i| {
                    (0..n).map(|j| sys.c[(i, j)] * x[j]).sum::<f64>()
                        + (0..m).map(|j| sys.d[(i, j)] * uk[j]).sum::<f64>()
                })
                .collect(),
        );
        x = (0..n)
            .map(|i| {
                (0..n).map(|j| sys.ad[(i, j)] * x[j]).sum::<f64>()
                    + (0..m).map(|j| sys.bd[(i, j)] * uk[j]).sum::<f64>()
            })
            .collect();
    }
    (ys, x)
}

/// max |a − b| / max |b| over all entries.
fn rel_diff(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().flatten().fold(0.0_f64, |s, x| s.max(x.abs()));
    let diff = a
        .iter()
        .flatten()
        .zip(b.iter().flatten())
        .fold(0.0_f64, |s, (x, y)| s.max((x - y).abs()));
    diff / scale
}

/// The inputs the sources below produce (seeded noise on inputs 0, 1; a step on 2 at
/// t = 0.5 s), recorded by a simulator of a zero-state pass-through system.
fn recorded_inputs(m: usize, ts: f64, steps: u64) -> Vec<Vec<f64>> {
    let pass = DiscreteSystem {
        ad: Mat::zeros(0, 0),
        bd: Mat::zeros(0, m),
        c: Mat::zeros(m, 0),
        d: Mat::<f64>::identity(m, m),
        ts,
    };
    run(wire(Simulator::new(&pass).unwrap()), steps).0
}

fn wire(sim: Simulator<'_>) -> Simulator<'_> {
    sim.with_source(&[0, 1], WhiteNoise::unit(11, 2, 1.0).unwrap())
        .unwrap()
        .with_source(
            &[2],
            Step {
                amplitude: vec![0.3],
                t0: 0.5,
            },
        )
        .unwrap()
}

#[test]
fn modal_and_dense_stepping_agree_on_a_random_stable_system() {
    let (n, m, p) = (40, 3, 4);
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    // Eigenvalues of G/√n fill the unit disc: A = G/√n − 1.2 I is stable, with real and
    // complex modes (real parts in about [−2.2, −0.2] rad/s).
    let mut a = random(&mut rng, n, n);
    for (i, row) in a.iter_mut().enumerate() {
        for x in row.iter_mut() {
            *x /= (n as f64).sqrt();
        }
        row[i] -= 1.2;
    }
    let (b, c, d) = (
        random(&mut rng, n, m),
        random(&mut rng, p, n),
        random(&mut rng, p, m),
    );
    let sys = StateSpace::from_rows(&a, &b, &c, &d).unwrap();
    let ts = 0.01;
    let dsys = zoh(&sys, ts).unwrap();
    let x0: Vec<f64> = (0..n).map(|_| gaussian(&mut rng)).collect();
    let steps = 3000;
    let modal = Simulator::with_stepping(&dsys, Stepping::Auto)
        .unwrap()
        .with_initial_state(&x0)
        .unwrap();
    assert!(modal.is_modal(), "κ₂(V) = {:?}", modal.modal_condition());
    let cond = modal.modal_condition().unwrap();
    assert!(cond > 1.0 && cond <= MAX_MODAL_CONDITION, "κ₂(V) = {cond}");
    let dense = Simulator::with_stepping(&dsys, Stepping::Dense)
        .unwrap()
        .with_initial_state(&x0)
        .unwrap();
    assert!(!dense.is_modal());
    assert_eq!(dense.modal_condition(), None);
    assert_eq!(modal.state().len(), n);
    // The initial state round-trips through the modal coordinates.
    for (x, y) in modal.state().iter().zip(&x0) {
        assert!((x - y).abs() < 1e-12 * cond, "{x} vs {y}");
    }
    let (ym, xm) = run(wire(modal), steps);
    let (yd, xd) = run(wire(dense), steps);
    let (yn, xn) = naive(&dsys, &x0, &recorded_inputs(m, ts, steps));
    let (md, dn) = (rel_diff(&ym, &yd), rel_diff(&yd, &yn));
    assert!(
        md < 1e-9,
        "modal vs dense outputs: {md:e} (κ₂(V) = {cond:e})"
    );
    assert!(dn < 1e-12, "dense vs naive outputs: {dn:e}");
    assert!(rel_diff(&ym, &yn) < 1e-9);
    let xs = rel_diff(&[xm], std::slice::from_ref(&xd));
    assert!(xs < 1e-9, "modal vs dense final state: {xs:e}");
    assert!(rel_diff(&[xd], &[xn]) < 1e-12);
}

#[test]
fn a_defective_eigenvalue_falls_back_to_dense_stepping() {
    // Continuous A = S J S⁻¹ with J: a 3×3 Jordan block at −0.5 (defective: one
    // eigenvector), a repeated but diagonalisable pair at −1, and a complex pair
    // −0.3 ± 2i; S random, so A_d is full and its eigenvectors for the Jordan block
    // are (numerically) parallel: κ₂(V) is huge.
    let n = 7;
    let mut j = vec![vec![0.0; n]; n];
    for (i, row) in j.iter_mut().enumerate().take(3) {
        row[i] = -0.5;
    }
    j[0][1] = 1.0;
    j[1][2] = 1.0;
    j[3][3] = -1.0;
    j[4][4] = -1.0;
    j[5][5] = -0.3;
    j[6][6] = -0.3;
    j[5][6] = 2.0;
    j[6][5] = -2.0;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let s = Mat::<f64>::from_fn(n, n, |i, k| {
        gaussian(&mut rng) + if i == k { 3.0 } else { 0.0 }
    });
    let jm = Mat::<f64>::from_fn(n, n, |i, k| j[i][k]);
    let s_inv = {
        use faer::linalg::solvers::DenseSolveCore;
        s.partial_piv_lu().inverse()
    };
    let am = &s * &jm * &s_inv;
    let a: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|k| am[(i, k)]).collect())
        .collect();
    let (m, p) = (3, 2);
    let (b, c, d) = (
        random(&mut rng, n, m),
        random(&mut rng, p, n),
        random(&mut rng, p, m),
    );
    let sys = StateSpace::from_rows(&a, &b, &c, &d).unwrap();
    let ts = 0.01;
    let dsys = zoh(&sys, ts).unwrap();
    let auto = Simulator::new(&dsys).unwrap();
    assert!(
        !auto.is_modal(),
        "a Jordan block stepped modally (κ₂(V) = {:?})",
        auto.modal_condition()
    );
    if let Some(cond) = auto.modal_condition() {
        assert!(cond > MAX_MODAL_CONDITION, "κ₂(V) = {cond}");
    }
    let steps = 2000;
    let x0: Vec<f64> = (0..n).map(|_| gaussian(&mut rng)).collect();
    let auto = auto.with_initial_state(&x0).unwrap();
    let dense = Simulator::with_stepping(&dsys, Stepping::Dense)
        .unwrap()
        .with_initial_state(&x0)
        .unwrap();
    let (ya, xa) = run(wire(auto), steps);
    let (yd, xd) = run(wire(dense), steps);
    assert_eq!(ya, yd, "the fallback is the dense path");
    assert_eq!(xa, xd);
    let (yn, _) = naive(&dsys, &x0, &recorded_inputs(m, ts, steps));
    let dn = rel_diff(&ya, &yn);
    assert!(dn < 1e-12, "fallback vs naive outputs: {dn:e}");
}
