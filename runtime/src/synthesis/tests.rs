//! Unit tests of the synthesis module: the parametrisations' derivatives, the closed loop
//! against [`crate::interconnect::lft_lower`], and the eigenvalue gradient, each against
//! an independent reference (central finite differences, the generic star product).

use faer::{Mat, c64};

use super::closed_loop::{PartitionedPlant, assemble, block_offsets};
use super::objective::PointEvaluation;
use super::tunable::{BlockMatrices, TunableBlock};
use super::*;
use crate::StateSpace;
use crate::interconnect::lft_lower;
use crate::tf::TransferFunction;

/// A deterministic pseudo-random matrix with entries in (−1, 1).
fn pseudo(rows: usize, cols: usize, seed: u64) -> Mat<f64> {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    Mat::from_fn(rows, cols, |_, _| {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    })
}

fn max_abs_diff(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    let mut m = 0.0_f64;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            m = m.max((a[(i, j)] - b[(i, j)]).abs());
        }
    }
    m
}

fn blocks_for_tests() -> Vec<TunableBlock> {
    let tf = TransferFunction::from_coeffs(&[0.5, 2.0, 1.0], &[1.0, 3.0, 2.5]).expect("valid tf");
    let tf3 = TransferFunction::from_coeffs(&[1.0, 0.3, 2.0, 1.0], &[2.0, 3.0, 5.0, 1.0])
        .expect("valid tf");
    let ss = StateSpace::new(
        pseudo(2, 2, 1) - Mat::<f64>::identity(2, 2) * faer::Scale(2.0),
        pseudo(2, 2, 2),
        pseudo(1, 2, 3),
        pseudo(1, 2, 4),
    )
    .expect("valid system");
    vec![
        TunableBlock::transfer_function("tf_free", &tf, false).expect("valid block"),
        TunableBlock::transfer_function("tf_stable", &tf3, true).expect("valid block"),
        TunableBlock::state_space("ss", &ss, true),
        TunableBlock::static_gain("gain", pseudo(2, 1, 5)),
        TunableBlock::scalar("tau", 0.3, 0.01, 10.0, 2, true).expect("valid block"),
        TunableBlock::scalar("p", -0.2, -1.0, 2.0, 1, false).expect("valid block"),
        TunableBlock::scalar("q", 1.5, 0.5, f64::INFINITY, 1, false).expect("valid block"),
        TunableBlock::scalar("r", 1.5, f64::NEG_INFINITY, f64::INFINITY, 1, false)
            .expect("valid block"),
    ]
}

#[test]
fn block_derivatives_match_central_differences() {
    let margin = 0.05;
    for b in blocks_for_tests() {
        let theta = b.initial_parameters(margin).expect("valid initial value");
        let (_, ds) = b.realise_with_derivatives(&theta, margin, true);
        assert_eq!(ds.len(), b.nparams(), "block {}", b.name);
        for (k, dk) in ds.iter().enumerate() {
            let h = 1e-6 * (1.0 + theta[k].abs());
            let mut tp = theta.clone();
            tp[k] += h;
            let mut tm = theta.clone();
            tm[k] -= h;
            let (p, m) = (b.realise(&tp, margin), b.realise(&tm, margin));
            let fd = |x: &Mat<f64>, y: &Mat<f64>| (x - y) * faer::Scale(0.5 / h);
            for (name, an, num) in [
                ("A", &dk.a, fd(&p.a, &m.a)),
                ("B", &dk.b, fd(&p.b, &m.b)),
                ("C", &dk.c, fd(&p.c, &m.c)),
                ("D", &dk.d, fd(&p.d, &m.d)),
            ] {
                let err = max_abs_diff(an, &num);
                assert!(
                    err < 1e-6 * (1.0 + an.norm_max()),
                    "block {} θ{k} ∂{name}: {err:e}",
                    b.name
                );
            }
        }
    }
}

#[test]
fn initial_parameters_reproduce_the_initial_blocks() {
    let margin = 0.05;
    let s = c64::new(0.3, 1.7);
    let tf3 = TransferFunction::from_coeffs(&[1.0, 0.3, 2.0, 1.0], &[2.0, 3.0, 5.0, 1.0])
        .expect("valid tf");
    for stable in [false, true] {
        let b = TunableBlock::transfer_function("k", &tf3, stable).expect("valid block");
        let th = b.initial_parameters(margin).expect("initial value");
        let k = b.realise(&th, margin).to_system().expect("finite");
        let g = k.eval(s).expect("not a pole")[(0, 0)];
        let r = tf3.eval(s).expect("not a pole");
        assert!(
            (g - r).norm() < 1e-12 * r.norm(),
            "stable = {stable}: {g} vs {r}"
        );
    }
    let tau = TunableBlock::scalar("tau", 0.3, 0.01, 10.0, 2, true).expect("valid block");
    let th = tau.initial_parameters(0.0).expect("initial value");
    assert!((tau.scalar_value(&th).expect("scalar") - 0.3).abs() < 1e-14);
    let d = tau.realise(&th, 0.0).d;
    assert!((d[(1, 1)] - 1.0 / 0.3).abs() < 1e-12 && d[(0, 1)] == 0.0);
}

/// A scalar may start at a bound (a tuned value that reached it and was written back): it
/// starts `BOUND_START_FRACTION` of the range inside, finite, on every kind of range; a value
/// outside the range is still an error.
#[test]
fn a_scalar_at_its_bound_starts_just_inside_it() {
    use super::tunable::scalar::BOUND_START_FRACTION as F;
    let cases: [(f64, f64, f64, f64); 6] = [
        // (value, lower, upper, value it starts at)
        (1e-3, 1e-3, 1.0, 1e-3 * 1e3_f64.powf(F)),
        (1.0, 1e-3, 1.0, 1e-3 * 1e3_f64.powf(1.0 - F)),
        (-1.0, -1.0, 1.0, -1.0 + 2.0 * F),
        (1.0, -1.0, 1.0, 1.0 - 2.0 * F),
        (2.0, 2.0, f64::INFINITY, 2.0 + F),
        (-2.0, f64::NEG_INFINITY, -2.0, -2.0 - F),
    ];
    for (value, lower, upper, want) in cases {
        let b = TunableBlock::scalar("p", value, lower, upper, 1, false).expect("valid block");
        let th = b.initial_parameters(0.0).expect("a start at the bound");
        assert!(
            th[0].is_finite(),
            "{value} in [{lower}, {upper}]: θ = {}",
            th[0]
        );
        let p = b.scalar_value(&th).expect("scalar");
        assert!(
            (p - want).abs() <= 1e-9 * want.abs().max(1.0) && p != value,
            "{value} in [{lower}, {upper}] starts at {p}, not {want}"
        );
    }
    assert!(TunableBlock::scalar("p", 0.999e-3, 1e-3, 1.0, 1, false).is_err());
    assert!(TunableBlock::scalar("p", 0.5, 1.0, 1.0, 1, false).is_err());
}

#[test]
fn stable_transfer_function_poles_respect_the_margin() {
    let margin = 0.2;
    // Initial poles at 0.5 (unstable) and −0.1 ± 1j (inside the margin): projected.
    let den = [1.0, -0.3, 0.91, -0.505];
    let tf = TransferFunction::from_coeffs(&[1.0], &den).expect("valid tf");
    let b = TunableBlock::transfer_function("k", &tf, true).expect("valid block");
    let theta0 = b.initial_parameters(margin).expect("initial value");
    for shift in [0.0, 3.0, -3.0, 10.0] {
        let th: Vec<f64> = theta0
            .iter()
            .enumerate()
            .map(|(i, x)| x + shift * ((i % 3) as f64 - 1.0))
            .collect();
        let a = b.realise(&th, margin).a;
        let ev = a.eigenvalues().expect("eigenvalues");
        for z in ev {
            assert!(z.re < -margin * (1.0 - 1e-9), "pole {z} with shift {shift}");
        }
    }
}

/// A plant with D₂₂ ≠ 0 and the blocks of [`blocks_for_tests`] (their sizes).
fn random_plant(blocks: &[TunableBlock], seed: u64) -> StateSpace {
    let nu: usize = blocks.iter().map(TunableBlock::noutputs).sum();
    let ny: usize = blocks.iter().map(TunableBlock::ninputs).sum();
    let (n, mw, pz) = (3, 2, 2);
    let a = pseudo(n, n, seed) - Mat::<f64>::identity(n, n) * faer::Scale(3.0);
    let b = pseudo(n, mw + nu, seed + 1);
    let c = pseudo(pz + ny, n, seed + 2);
    let d = pseudo(pz + ny, mw + nu, seed + 3) * faer::Scale(0.2);
    StateSpace::new(a, b, c, d).expect("valid plant")
}

#[test]
fn closed_loop_matches_lft_lower() {
    let blocks = blocks_for_tests();
    let plant = random_plant(&blocks, 11);
    let problem = TuningProblem::new(
        vec![plant.clone()],
        blocks.clone(),
        vec![Requirement::soft("all", vec![0, 1], vec![0, 1])],
    )
    .expect("valid problem");
    let theta = problem.initial_parameters().expect("initial value");
    let mats: Vec<BlockMatrices> = problem.blocks_at(&theta).expect("blocks");
    let m = assemble(&mats);
    let (_, sz) = block_offsets(&mats);
    let k = problem.controller_at(&theta).expect("controller");
    let reference = lft_lower(&plant, &k).expect("well-posed loop");
    let pp = PartitionedPlant::new(&plant, sz.nu, sz.ny).expect("partition");
    let cl = pp
        .close(m.as_ref(), sz)
        .expect("well-posed loop")
        .system()
        .expect("finite");
    assert_eq!(cl.nstates(), reference.nstates());
    for w in [0.0, 0.1, 1.0, 7.0] {
        let s = c64::new(0.0, w);
        let (g, r) = (
            cl.eval(s).expect("no pole"),
            reference.eval(s).expect("no pole"),
        );
        for i in 0..g.nrows() {
            for j in 0..g.ncols() {
                assert!((g[(i, j)] - r[(i, j)]).norm() < 1e-10 * (1.0 + r[(i, j)].norm()));
            }
        }
    }
}

#[test]
fn stability_gradient_matches_central_differences() {
    let blocks = blocks_for_tests();
    let plant = random_plant(&blocks, 21);
    let problem = TuningProblem::new(
        vec![plant],
        blocks,
        vec![Requirement::soft("all", vec![0, 1], vec![0, 1])],
    )
    .expect("valid problem")
    .with_min_decay(0.01)
    .expect("valid decay");
    let theta = problem.initial_parameters().expect("initial value");
    let (h, g) = problem.stability_measure(&theta).expect("eigenvalues");
    assert!(h.is_finite());
    for k in 0..theta.len() {
        let e = 1e-6 * (1.0 + theta[k].abs());
        let mut tp = theta.clone();
        tp[k] += e;
        let mut tm = theta.clone();
        tm[k] -= e;
        let fd = (problem.stability_measure(&tp).expect("eig").0
            - problem.stability_measure(&tm).expect("eig").0)
            / (2.0 * e);
        assert!(
            (fd - g[k]).abs() < 1e-5 * (1.0 + fd.abs()),
            "θ{k}: analytic {} vs FD {fd}",
            g[k]
        );
    }
}

/// A closed-loop pole beyond the spectral-radius bound makes a point inadmissible, as an
/// unstable one: `φ = +∞` in the exact values and in the line search's peak model; a bound
/// above every pole changes nothing.
#[test]
fn a_pole_beyond_the_max_radius_is_not_admissible() {
    use super::peak_model::peak_set;
    let blocks = blocks_for_tests();
    let requirements = vec![Requirement::soft("all", vec![0, 1], vec![0, 1])];
    let problem = (1..200)
        .map(|seed| {
            TuningProblem::new(
                vec![random_plant(&blocks, seed)],
                blocks.clone(),
                requirements.clone(),
            )
            .expect("valid problem")
        })
        .find(|p| {
            let theta = p.initial_parameters().expect("initial value");
            p.stability_measure(&theta).is_ok_and(|(h, _)| h < 0.0)
        })
        .expect("a stable random plant among 200");
    let theta = problem.initial_parameters().expect("initial value");
    let cl = problem.closed_loop(0, &theta).expect("closed loop");
    let radius = crate::eig::real_eigenvalues(cl.a(), "test")
        .expect("eigenvalues")
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    let base = problem.evaluate(&theta).expect("values");
    assert!(base.values[0].is_finite() && base.stability < 0.0);
    let wide = problem
        .clone()
        .with_max_radius(2.0 * radius)
        .expect("valid");
    assert_eq!(wide.evaluate(&theta).expect("values").values, base.values);
    let tight = problem.with_max_radius(0.5 * radius).expect("valid");
    let v = tight.evaluate(&theta).expect("values");
    assert!(v.values[0] == f64::INFINITY && v.stability >= 0.0, "{v:?}");
    let peaks = peak_set(&[vec![base.peak_frequency[0]]]);
    let model = tight
        .peak_model(&theta, &[1.0], &peaks)
        .expect("model")
        .expect("formed");
    assert_eq!(model.0, f64::INFINITY);
    for bad in [0.0, -1.0, f64::INFINITY, f64::NAN] {
        assert!(wide.clone().with_max_radius(bad).is_err(), "{bad}");
    }
}

/// A problem over the first two random plants (`random_plant`, seeds from 1) that the
/// initial values of `blocks_for_tests` stabilise: a soft requirement on both channels and
/// a hard one on one of them.
fn two_stable_plants() -> TuningProblem {
    let blocks = blocks_for_tests();
    let requirements = vec![
        Requirement::soft("all", vec![0, 1], vec![0, 1]),
        Requirement::hard("z0", vec![1], vec![0]),
    ];
    let admissible = |seed: u64| {
        let p = TuningProblem::new(
            vec![random_plant(&blocks, seed)],
            blocks.clone(),
            requirements.clone(),
        )
        .expect("valid problem");
        let theta = p.initial_parameters().expect("initial value");
        p.stability_measure(&theta).is_ok_and(|(h, _)| h < 0.0)
    };
    let seeds: Vec<u64> = (1..200).filter(|&s| admissible(s)).take(2).collect();
    assert_eq!(seeds.len(), 2, "two stable random plants among 200");
    let plants = seeds.iter().map(|&s| random_plant(&blocks, s)).collect();
    TuningProblem::new(plants, blocks, requirements).expect("valid problem")
}

/// The peak model of the line search (`peak_model.rs`) against the exact requirement
/// values: equal, with the same subgradient, at the point whose peaks it tracks; never
/// above them around it.
#[test]
fn peak_model_is_exact_at_its_base_and_a_lower_bound_around_it() {
    use super::peak_model::peak_set;
    let problem = two_stable_plants();
    let theta = problem.initial_parameters().expect("initial value");
    let weights = [1.0, 2.0];
    let phi_of = |values: &[f64]| values[0].max(2.0 * values[1]);

    let base = problem.evaluate_point(&theta, true).expect("evaluates");
    assert_eq!(base.peaks.len(), 2);
    let phi = phi_of(&base.values.values);
    assert!(phi.is_finite());
    let peaks = peak_set(&base.peaks);
    let (model, grad) = problem
        .peak_model(&theta, &weights, &peaks)
        .expect("no error")
        .expect("the model applies");
    assert!(
        (model - phi).abs() <= 1e-8 * phi,
        "model {model} vs φ {phi}"
    );
    let r = usize::from(2.0 * base.values.values[1] > base.values.values[0]);
    let exact: Vec<f64> = base.gradients[r].iter().map(|g| weights[r] * g).collect();
    let gnorm = exact.iter().map(|g| g * g).sum::<f64>().sqrt();
    let gdiff = grad
        .iter()
        .zip(&exact)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(
        gdiff <= 1e-6 * gnorm,
        "gradient: ‖Δ‖ = {gdiff:e}, ‖g‖ = {gnorm:e}"
    );

    let mut below = 0;
    for k in 0..30 {
        let xi = pseudo(theta.len(), 1, 100 + k);
        let trial: Vec<f64> = theta
            .iter()
            .enumerate()
            .map(|(i, t)| t + 0.2 * (1.0 + t.abs()) * xi[(i, 0)])
            .collect();
        let exact = problem.evaluate_point(&trial, false).expect("evaluates");
        let phi_t = phi_of(&exact.values.values);
        let Some((model_t, _)) = problem
            .peak_model(&trial, &weights, &peaks)
            .expect("no error")
        else {
            continue;
        };
        assert!(
            model_t <= phi_t * (1.0 + 1e-9),
            "trial {k}: model {model_t} above φ {phi_t}"
        );
        assert_eq!(model_t.is_finite(), phi_t.is_finite(), "trial {k}");
        if model_t.is_finite() {
            below += 1;
        }
    }
    assert!(below >= 10, "only {below} admissible trial points");
}

#[test]
fn tracked_peaks_merge_without_duplicates() {
    use super::peak_model::merge;
    let mut base = vec![vec![vec![1.0], vec![f64::INFINITY]]];
    let found = vec![vec![vec![1.0 + 1e-9, 2.0], vec![f64::INFINITY, 5.0]]];
    assert!(merge(&mut base, &found));
    assert_eq!(base, vec![vec![vec![1.0, 2.0], vec![f64::INFINITY, 5.0]]]);
    assert!(!merge(&mut base, &found), "nothing new the second time");
    // Another shape (scenario count) is left alone.
    assert!(!merge(&mut base, &vec![vec![vec![3.0]]; 2]));
    let many = vec![vec![(1..20).map(f64::from).collect(), vec![]]];
    merge(&mut base, &many);
    assert_eq!(base[0][0].len(), 6, "capped: {:?}", base[0][0]);
}

/// An evaluation at the point evaluated last takes no norm and returns what a fresh
/// problem computes there, bit for bit; so do the local model's planes; another point, or
/// a copy of the problem, computes again.
#[test]
fn the_last_point_is_not_evaluated_twice() {
    let problem = two_stable_plants();
    let theta = problem.initial_parameters().expect("initial value");
    let first = problem.evaluate_point(&theta, false).expect("evaluates");
    assert_eq!(first.norm_evaluations, 4);
    let again = problem.evaluate_point(&theta, true).expect("evaluates");
    assert_eq!(again.norm_evaluations, 0);
    let fresh = problem
        .clone()
        .evaluate_point(&theta, true)
        .expect("evaluates");
    assert_eq!(fresh.norm_evaluations, 4, "a copy starts without the memo");
    assert_eq!(
        PointEvaluation {
            norm_evaluations: 4,
            ..again
        },
        fresh
    );
    let weights = [1.0, 2.0];
    let (planes, count) = problem.peak_planes(&theta, &weights).expect("planes");
    let (fresh_planes, fresh_count) = problem
        .clone()
        .peak_planes(&theta, &weights)
        .expect("planes");
    assert_eq!((count, fresh_count), (0, 4));
    assert_eq!(planes.len(), fresh_planes.len());
    for (a, b) in planes.iter().zip(&fresh_planes) {
        assert_eq!(a.value.to_bits(), b.value.to_bits());
        assert_eq!(a.grad, b.grad);
    }
    let mut moved = theta.clone();
    moved[0] += 1e-9 * (1.0 + moved[0].abs());
    let other = problem.evaluate_point(&moved, false).expect("evaluates");
    assert_eq!(other.norm_evaluations, 4);
}
