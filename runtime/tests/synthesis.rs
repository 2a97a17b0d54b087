//! Acceptance tests of structured H∞ synthesis (`skychain_runtime::synthesis`):
//! Skogestad & Postlethwaite mixed-sensitivity problems against SLICOT SB10AD's optimal γ
//! (computed by the peer script `fullorder_hinfsyn.py`: python-control `hinfsyn`),
//! subgradients against central finite differences for every block kind, determinism over
//! thread counts, a binding hard constraint, and the active-scenario robust loop against a
//! dense sample.

use faer::Mat;
use skychain_runtime::StateSpace;
use skychain_runtime::norms::hinf_norm;
use skychain_runtime::synthesis::{
    Phase, Progress, Requirement, RobustTuneOptions, SynthesisError, TunableBlock, TuneOptions,
    TuningProblem, tune, tune_robust,
};
use skychain_runtime::tf::TransferFunction;

/// SB10AD's optimal γ for S&P Example 2.11 (design 1, A = 1e-4).
const GAMMA_211: f64 = 1.365925;
/// SB10AD's optimal γ for S&P Example 3.8, ωB = (0.25, 0.25).
const GAMMA_38: f64 = 2.795484;

fn mat(rows: &[&[f64]]) -> Mat<f64> {
    Mat::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

/// The mixed-sensitivity generalized plant (augw convention): inputs `[w; u]`, outputs
/// `[W1 e; W2 u; e]`, `e = w − G u`, `W2 = w2 · I`. States `[x_G; x_W1]`.
fn mixed_sensitivity(g: &StateSpace, w1: &StateSpace, w2: f64) -> StateSpace {
    let (ng, nw) = (g.nstates(), w1.nstates());
    let (ny, nu) = (g.noutputs(), g.ninputs());
    let n = ng + nw;
    let (ag, bg, cg, dg) = (g.a(), g.b(), g.c(), g.d());
    let (aw, bw, cw, dw) = (w1.a(), w1.b(), w1.c(), w1.d());
    let bwcg = bw * cg;
    let bwdg = bw * dg;
    let dwcg = dw * cg;
    let dwdg = dw * dg;
    let a = Mat::from_fn(n, n, |i, j| match (i < ng, j < ng) {
        (true, true) => ag[(i, j)],
        (true, false) => 0.0,
        (false, true) => -bwcg[(i - ng, j)],
        (false, false) => aw[(i - ng, j - ng)],
    });
    let b = Mat::from_fn(n, ny + nu, |i, j| match (i < ng, j < ny) {
        (true, true) => 0.0,
        (true, false) => bg[(i, j - ny)],
        (false, true) => bw[(i - ng, j)],
        (false, false) => -bwdg[(i - ng, j - ny)],
    });
    let c = Mat::from_fn(2 * ny + nu, n, |i, j| {
        if i < ny {
            if j < ng {
                -dwcg[(i, j)]
            } else {
                cw[(i, j - ng)]
            }
        } else if i < ny + nu {
            0.0
        } else if j < ng {
            -cg[(i - ny - nu, j)]
        } else {
            0.0
        }
    });
    let d = Mat::from_fn(2 * ny + nu, ny + nu, |i, j| {
        if i < ny {
            if j < ny {
                dw[(i, j)]
            } else {
                -dwdg[(i, j - ny)]
            }
        } else if i < ny + nu {
            if j >= ny && i - ny == j - ny { w2 } else { 0.0 }
        } else if j < ny {
            if i - ny - nu == j { 1.0 } else { 0.0 }
        } else {
            -dg[(i - ny - nu, j - ny)]
        }
    });
    StateSpace::new(a, b, c, d).expect("consistent mixed-sensitivity plant")
}

/// `W1 = (s/M + ωB)/(s + ωB A)`.
fn perf_weight(m: f64, wb: f64, a: f64) -> TransferFunction {
    TransferFunction::from_coeffs(&[1.0 / m, wb], &[1.0, wb * a]).expect("valid weight")
}

/// S&P Example 2.11 with plant gain `k` (200 nominally): `G = k/((10s+1)(0.05s+1)²)`.
fn plant_211(k: f64) -> StateSpace {
    let lag = TransferFunction::from_coeffs(&[1.0], &[0.05, 1.0]).expect("valid tf");
    let g = &(&TransferFunction::from_coeffs(&[k], &[10.0, 1.0]).expect("valid tf") * &lag) * &lag;
    let g = g.to_state_space().expect("proper");
    let w1 = perf_weight(1.5, 10.0, 1e-4)
        .to_state_space()
        .expect("proper");
    mixed_sensitivity(&g, &w1, 1.0)
}

/// S&P Example 3.8: `G = [[1, 1], [1 + 2s, 2]]/(0.2s² + 1.2s + 1)`, realised with the
/// common denominator as `ξ̈ = −5ξ − 6ξ̇ + 5u`, `y = N₀ ξ + N₁ ξ̇` (4 states, minimal).
fn plant_38() -> StateSpace {
    let i2 = |s: f64| Mat::from_fn(2, 2, |i, j| if i == j { s } else { 0.0 });
    let mut a = Mat::<f64>::zeros(4, 4);
    let mut b = Mat::<f64>::zeros(4, 2);
    for i in 0..2 {
        a[(i, 2 + i)] = 1.0;
        a[(2 + i, i)] = -5.0;
        a[(2 + i, 2 + i)] = -6.0;
        b[(2 + i, i)] = 5.0;
    }
    let c = mat(&[&[1.0, 1.0, 0.0, 0.0], &[1.0, 2.0, 2.0, 0.0]]);
    let g = StateSpace::new(a, b, c, Mat::zeros(2, 2)).expect("valid plant");
    let w = perf_weight(1.5, 0.25, 1e-4)
        .to_state_space()
        .expect("proper");
    let w1 = StateSpace::new(
        i2(w.a()[(0, 0)]),
        i2(w.b()[(0, 0)]),
        i2(w.c()[(0, 0)]),
        i2(w.d()[(0, 0)]),
    )
    .expect("valid weight");
    mixed_sensitivity(&g, &w1, 1.0)
}

/// A state-space block of order `n` (`ny` inputs, `nu` outputs): poles −1, …, −n, a
/// small gain, `B` and `C` not zero (at `B = C = 0` their gradients vanish too).
fn initial_controller(n: usize, ny: usize, nu: usize) -> StateSpace {
    StateSpace::new(
        Mat::from_fn(n, n, |i, j| if i == j { -(1.0 + i as f64) } else { 0.0 }),
        Mat::from_fn(n, ny, |i, j| if (i + j) % 2 == 0 { 1.0 } else { 0.5 }),
        Mat::from_fn(nu, n, |i, j| if (i + j) % 3 == 0 { 0.01 } else { -0.005 }),
        Mat::zeros(nu, ny),
    )
    .expect("valid block")
}

/// The mixed-sensitivity requirement `‖[W1 S; W2 KS]‖∞` (all channels).
fn mixed_requirement(nw: usize, nz: usize) -> Vec<Requirement> {
    vec![Requirement::soft(
        "[W1 S; W2 KS]",
        (0..nw).collect(),
        (0..nz).collect(),
    )]
}

fn options(restarts: usize) -> TuneOptions {
    TuneOptions {
        seed: 7,
        restarts,
        ..TuneOptions::default()
    }
}

#[test]
fn example_2_11_full_order_reaches_the_optimum() {
    let p = plant_211(200.0);
    let k0 = initial_controller(p.nstates(), 1, 1);
    let problem = TuningProblem::new(
        vec![p.clone()],
        vec![TunableBlock::state_space("K", &k0, false)],
        mixed_requirement(1, 2),
    )
    .expect("valid problem");
    let r = tune(&problem, &options(4), None).expect("tuning succeeds");
    let gamma = r.objective;
    eprintln!(
        "2.11 full order: γ = {gamma} (optimum {GAMMA_211}), {} iterations, {} norm evaluations",
        r.iterations, r.norm_evaluations
    );
    for run in &r.runs {
        eprintln!("  {run:?}");
    }
    // Independent check: the closed loop rebuilt with lft_lower and a fresh norm.
    let cl =
        skychain_runtime::interconnect::lft_lower(&p, &r.blocks[0].to_system().expect("finite"))
            .expect("well posed");
    let check = hinf_norm(&cl).expect("norm").value;
    assert!((check - gamma).abs() < 1e-6 * gamma, "{check} vs {gamma}");
    assert!(
        gamma >= GAMMA_211 * (1.0 - 1e-4),
        "γ = {gamma} below the optimum"
    );
    assert!(
        gamma <= GAMMA_211 * 1.01,
        "γ = {gamma} not within 1 % of {GAMMA_211}"
    );
}

#[test]
fn example_2_11_low_order_stays_above_the_optimum() {
    let p = plant_211(200.0);
    let k0 = TransferFunction::from_coeffs(&[1.0, 1.0], &[1.0, 0.1]).expect("valid tf");
    let problem = TuningProblem::new(
        vec![p],
        vec![TunableBlock::transfer_function("K", &k0, true).expect("valid block")],
        mixed_requirement(1, 2),
    )
    .expect("valid problem");
    let r = tune(&problem, &options(2), None).expect("tuning succeeds");
    eprintln!(
        "2.11 first order: γ = {} (optimum {GAMMA_211})",
        r.objective
    );
    assert!(r.objective >= GAMMA_211 * (1.0 - 1e-4));
    assert!(
        r.objective.is_finite() && r.objective < 10.0,
        "a first-order design is decent: {}",
        r.objective
    );
}

#[test]
fn example_3_8_full_order_reaches_the_optimum() {
    let p = plant_38();
    let k0 = initial_controller(p.nstates(), 2, 2);
    let problem = TuningProblem::new(
        vec![p],
        vec![TunableBlock::state_space("K", &k0, false)],
        mixed_requirement(2, 4),
    )
    .expect("valid problem");
    let r = tune(&problem, &options(4), None).expect("tuning succeeds");
    eprintln!(
        "3.8 full order: γ = {} (optimum {GAMMA_38}), {} iterations, {} norm evaluations",
        r.objective, r.iterations, r.norm_evaluations
    );
    assert!(r.objective >= GAMMA_38 * (1.0 - 1e-4));
    assert!(
        r.objective <= GAMMA_38 * 1.01,
        "γ = {} not within 1 % of {GAMMA_38}",
        r.objective
    );
}

/// Example 2.11's plant with the loop `e → 1/(τs + 1) → K_ss → K_tf → k_g → u`: four
/// blocks (scalar τ in the LFT as `1/τ`, state-space, transfer function, static gain) in
/// series, so that `D₂₂ ≠ 0` routes block outputs to block inputs. Inputs
/// `[w, o_τ, o_ss, o_tf, o_g]`, outputs `[z1, z2, i_τ, i_ss, i_tf, i_g]`, states
/// `[x_G, x_W1, x_f]`, with `ẋ_f = o_τ`, `i_τ = e − x_f`, `i_ss = x_f`, `i_tf = o_ss`,
/// `i_g = o_tf`, `u = o_g`.
fn chain_plant(p0: &StateSpace) -> StateSpace {
    let n0 = p0.nstates();
    let n = n0 + 1;
    let (a0, b0, c0, d0) = (p0.a(), p0.b(), p0.c(), p0.d());
    // p0: inputs [w, u], outputs [z1, z2, e].
    let a = Mat::from_fn(n, n, |i, j| if i < n0 && j < n0 { a0[(i, j)] } else { 0.0 });
    let b = Mat::from_fn(n, 5, |i, j| match (i < n0, j) {
        (true, 0) => b0[(i, 0)],
        (true, 4) => b0[(i, 1)],
        (false, 1) => 1.0,
        _ => 0.0,
    });
    let c = Mat::from_fn(6, n, |i, j| match (i, j < n0) {
        (0..=1, true) => c0[(i, j)],
        (2, true) => c0[(2, j)],
        (2, false) => -1.0,
        (3, false) => 1.0,
        _ => 0.0,
    });
    let d = Mat::from_fn(6, 5, |i, j| match (i, j) {
        (0..=2, 0) => d0[(i, 0)],
        (0..=2, 4) => d0[(i, 1)],
        (4, 2) | (5, 3) => 1.0,
        _ => 0.0,
    });
    StateSpace::new(a, b, c, d).expect("consistent chain plant")
}

fn chain_problem() -> TuningProblem {
    let p = chain_plant(&plant_211(200.0));
    let kss = StateSpace::new(
        mat(&[&[-2.0, 1.0], &[-0.5, -3.0]]),
        mat(&[&[1.0], &[0.4]]),
        mat(&[&[0.3, -0.2]]),
        mat(&[&[0.1]]),
    )
    .expect("valid block");
    let ktf = TransferFunction::from_coeffs(&[1.0, 2.0], &[1.0, 0.5]).expect("valid tf");
    TuningProblem::new(
        vec![p],
        vec![
            TunableBlock::scalar("tau", 0.05, 1e-3, 10.0, 1, true).expect("valid block"),
            TunableBlock::state_space("K_ss", &kss, false),
            TunableBlock::transfer_function("K_tf", &ktf, true).expect("valid block"),
            TunableBlock::static_gain("k_g", mat(&[&[0.8]])),
        ],
        vec![
            Requirement::soft("W1 S", vec![0], vec![0]),
            Requirement::hard("KS", vec![0], vec![1]),
        ],
    )
    .expect("valid problem")
}

#[test]
fn subgradients_match_central_differences_for_every_block_kind() {
    let problem = chain_problem();
    let theta = problem.initial_parameters().expect("initial value");
    let (values, grads) = problem.subgradients(&theta).expect("evaluation");
    assert!(
        values.stability < 0.0,
        "the test point is stable: {}",
        values.stability
    );
    let names: Vec<String> = problem
        .blocks()
        .iter()
        .zip(problem.parameter_ranges())
        .flat_map(|(b, r)| r.map(move |k| format!("{}[{k}]", b.name)))
        .collect();
    for (r, g) in grads.iter().enumerate() {
        for k in 0..theta.len() {
            let h = 1e-5 * (1.0 + theta[k].abs());
            let mut tp = theta.clone();
            tp[k] += h;
            let mut tm = theta.clone();
            tm[k] -= h;
            let fp = problem.evaluate(&tp).expect("evaluation").values[r];
            let fm = problem.evaluate(&tm).expect("evaluation").values[r];
            let fd = (fp - fm) / (2.0 * h);
            let scale = 1e-5 * (values.values[r] + fd.abs());
            assert!(
                (fd - g[k]).abs() <= scale,
                "requirement {r}, {}: analytic {} vs central difference {fd}",
                names[k],
                g[k]
            );
        }
    }
}

#[test]
fn same_seed_same_result_on_one_and_two_threads() {
    let problem = chain_problem();
    // Three restarts in parallel, each cut at 900 iterations: restart 0 converges (838
    // iterations); restarts 1 and 2 stop at the budget, in the continuation on the hard
    // requirement (uncut, restart 2 takes 9906 iterations and most of a minute). What is
    // compared is the same work on one and on two threads.
    let opts = TuneOptions {
        seed: 42,
        restarts: 3,
        max_iterations: 60,
        iteration_budget: Some(900),
        ..TuneOptions::default()
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool")
            .install(|| tune(&problem, &opts, None).expect("tuning succeeds"))
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.parameters, b.parameters);
    assert_eq!(a.values, b.values);
    assert_eq!(a.restart, b.restart);
    assert_eq!(a.norm_evaluations, b.norm_evaluations);
    assert_eq!(a.runs, b.runs);
}

#[test]
fn binding_hard_constraint_is_satisfied() {
    let p = plant_211(200.0);
    let k0 = TransferFunction::from_coeffs(&[1.0, 1.0, 1.0], &[1.0, 1.0, 0.1]).expect("valid tf");
    let block = TunableBlock::transfer_function("K", &k0, true).expect("valid block");
    let soft_only = TuningProblem::new(
        vec![p.clone()],
        vec![block.clone()],
        vec![Requirement::soft("W1 S", vec![0], vec![0])],
    )
    .expect("valid problem");
    let both = TuningProblem::new(
        vec![p],
        vec![block],
        vec![
            Requirement::soft("W1 S", vec![0], vec![0]),
            Requirement::hard("KS", vec![0], vec![1]),
        ],
    )
    .expect("valid problem");
    let free = tune(&soft_only, &options(2), None).expect("tuning succeeds");
    let ks_free = both.evaluate(&free.parameters).expect("evaluation").values[1];
    eprintln!(
        "unconstrained: ‖W1 S‖ = {}, ‖KS‖ = {ks_free}",
        free.objective
    );
    assert!(
        ks_free > 1.05,
        "the unconstrained optimum violates ‖KS‖ ≤ 1: {ks_free}"
    );
    let r = tune(&both, &options(2), None).expect("tuning succeeds");
    eprintln!(
        "constrained: ‖W1 S‖ = {}, ‖KS‖ = {}",
        r.objective, r.constraint
    );
    assert!(
        r.feasible && r.constraint <= 1.0 + 1e-6,
        "‖KS‖ = {}",
        r.constraint
    );
    assert!(r.objective >= free.objective * (1.0 - 1e-3));
    assert!(
        r.constraint >= 0.98,
        "the constraint is active at the optimum: {}",
        r.constraint
    );
    // With a target below 1 the binding constraint ends at the target, and the objective
    // pays for it.
    let target = 0.95;
    let opts = TuneOptions {
        hard_target: target,
        ..options(2)
    };
    let t = tune(&both, &opts, None).expect("tuning succeeds");
    eprintln!(
        "target {target}: ‖W1 S‖ = {}, ‖KS‖ = {}",
        t.objective, t.constraint
    );
    assert!(t.feasible);
    assert!(
        t.constraint <= target * (1.0 + 1e-6) && t.constraint >= target - 0.03,
        "‖KS‖ = {}",
        t.constraint
    );
    assert!(t.objective >= r.objective * (1.0 - 1e-3));
    let bad = TuneOptions {
        hard_target: 1.5,
        ..options(1)
    };
    assert!(tune(&both, &bad, None).is_err());
}

#[test]
fn active_scenario_loop_matches_a_dense_sample() {
    let gains: Vec<f64> = (0..=30)
        .map(|i| 100.0 * 4f64.powf(i as f64 / 30.0))
        .collect();
    let sample: Vec<StateSpace> = gains.iter().map(|&k| plant_211(k)).collect();
    let k0 = TransferFunction::from_coeffs(&[1.0, 1.0, 1.0], &[1.0, 1.0, 0.1]).expect("valid tf");
    let problem = TuningProblem::new(
        vec![plant_211(200.0)],
        vec![TunableBlock::transfer_function("K", &k0, true).expect("valid block")],
        mixed_requirement(1, 2),
    )
    .expect("valid problem");
    let worst_of_sample = |theta: &[f64]| -> (f64, usize) {
        let mut worst = (f64::NEG_INFINITY, 0);
        for (i, s) in sample.iter().enumerate() {
            let p = problem.with_scenarios(vec![s.clone()]).expect("same sizes");
            let v = p.evaluate(theta).expect("evaluation").values[0];
            if v > worst.0 {
                worst = (v, i);
            }
        }
        worst
    };
    let opts = RobustTuneOptions {
        tune: options(2),
        ..RobustTuneOptions::default()
    };
    let r = tune_robust(&problem, &opts, None, |tuned| {
        Some(sample[worst_of_sample(&tuned.parameters).1].clone())
    })
    .expect("robust tuning succeeds");
    let (worst, _) = worst_of_sample(&r.result.parameters);
    eprintln!(
        "robust: tuned {} on {} scenarios, dense-sample worst {worst}, rounds {:?}",
        r.result.objective,
        r.active.len(),
        r.rounds
    );
    assert!(r.converged);
    assert!(
        r.active.len() >= 2,
        "the nominal design alone is not robust"
    );
    assert!(worst <= 1.01 * r.result.objective);
    // The nominal-only design is worse on the sample than the robust one.
    let nominal = tune(&problem, &options(2), None).expect("tuning succeeds");
    assert!(worst_of_sample(&nominal.parameters).0 > worst * 0.99);
}

#[test]
fn progress_reports_both_phases_from_a_destabilising_start() {
    let p = plant_211(200.0);
    // K = 50: the closed loop is unstable (G has three real poles, the gain margin is small).
    let k0 = TransferFunction::from_coeffs(&[50.0, 50.0], &[1.0, 1.0]).expect("valid tf");
    let problem = TuningProblem::new(
        vec![p],
        vec![TunableBlock::transfer_function("K", &k0, true).expect("valid block")],
        mixed_requirement(1, 2),
    )
    .expect("valid problem");
    let theta0 = problem.initial_parameters().expect("initial value");
    let (h0, _) = problem.stability_measure(&theta0).expect("eigenvalues");
    assert!(h0 > 0.0, "the start is unstable: {h0}");
    let seen = std::sync::Mutex::new(Vec::new());
    let cb = |p: &Progress| seen.lock().expect("no poisoning").push(*p);
    let r = tune(&problem, &options(1), Some(&cb)).expect("tuning succeeds");
    let seen = seen.into_inner().expect("no poisoning");
    assert!(seen.iter().any(|p| p.phase == Phase::Stabilisation));
    let descent: Vec<f64> = seen
        .iter()
        .filter(|p| p.phase == Phase::Descent)
        .map(|p| p.objective)
        .collect();
    assert!(!descent.is_empty());
    assert!(
        descent.windows(2).all(|w| w[1] <= w[0]),
        "descent is monotone"
    );
    let last = *descent.last().expect("non-empty");
    assert!((last - r.objective).abs() <= 1e-12 * r.objective);
}

#[test]
fn typed_errors_for_unstabilisable_and_malformed_problems() {
    // ẋ = x + w, z = x, y = x: the block's output does not reach the unstable state.
    let p = StateSpace::new(
        mat(&[&[1.0]]),
        mat(&[&[1.0, 0.0]]),
        mat(&[&[1.0], &[1.0]]),
        Mat::zeros(2, 2),
    )
    .expect("valid plant");
    let block = TunableBlock::static_gain("k", mat(&[&[1.0]]));
    let problem = TuningProblem::new(
        vec![p.clone()],
        vec![block.clone()],
        vec![Requirement::soft("z", vec![0], vec![0])],
    )
    .expect("valid problem");
    let e = tune(&problem, &options(2), None);
    assert!(
        matches!(e, Err(SynthesisError::NoStabilisingPoint { best, .. }) if best >= 0.0),
        "{e:?}"
    );
    let bad = TuningProblem::new(
        vec![p],
        vec![block],
        vec![Requirement::soft("z", vec![3], vec![0])],
    );
    assert!(matches!(bad, Err(SynthesisError::InvalidProblem(_))));
    assert!(matches!(
        TunableBlock::scalar("tau", 2.0, 0.1, 1.0, 1, false),
        Err(SynthesisError::InvalidProblem(_))
    ));
}
