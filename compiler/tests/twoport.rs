//! The two-port realisation (one LFR per substructure, interconnected) against the direct
//! numeric model: exact over the box for FIREBall (the test chain of `common` and
//! `models/fireball.chain`) and for the double and compound pendulums, nominal at δ = 0;
//! and its repetition counts beside the Kane's-form realisation's, pinned by
//! `tests/snapshots/fireball.twoport.txt` (`UPDATE_EXPECT=1` rewrites it after review).

use std::fmt::Write as _;
use std::path::Path;

use faer::c64;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use skychain_compiler::lft_model::realize;
use skychain_compiler::lower::Mechanics;
use skychain_compiler::mechanics::assembly::assemble;
use skychain_compiler::twoport::{TwoPortError, realize_twoport};
use skychain_dsl::source::{FsLoader, MemoryLoader};
use skychain_runtime::StateSpace;
use skychain_runtime::uncertain::UncertainSystem;

mod common;
use common::{numeric_plant, parameters, reference, symbolic_fireball};

fn rel_diff(a: &faer::Mat<c64>, b: &faer::Mat<c64>) -> f64 {
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            num = num.max((a[(i, j)] - b[(i, j)]).norm());
            den = den.max(b[(i, j)].norm());
        }
    }
    num / den.max(f64::MIN_POSITIVE)
}

/// Worst relative frequency-response difference between the LFT closed at δ and the direct
/// model, over 30 frequencies in [1e-3, 1e2] rad/s.
fn worst_at(lft: &UncertainSystem, delta: &[f64], direct: &StateSpace) -> f64 {
    let closed = lft.at_delta(delta).unwrap();
    assert_eq!(closed.inputs(), direct.inputs());
    assert_eq!(closed.outputs(), direct.outputs());
    (0..30)
        .map(|i| 10f64.powf(-3.0 + 5.0 * f64::from(i) / 29.0))
        .map(|w| {
            let s = c64::new(0.0, w);
            rel_diff(&closed.eval(s).unwrap(), &direct.eval(s).unwrap())
        })
        .fold(0.0, f64::max)
}

/// δ = 0 then `count` random points of the box.
fn deltas(k: usize, count: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    std::iter::once(vec![0.0; k])
        .chain((0..count).map(|_| (0..k).map(|_| rng.random_range(-1.0..=1.0)).collect()))
        .collect()
}

#[test]
fn fireball_twoport_is_exact_over_the_box() {
    let data = reference();
    let params = parameters(&data);
    let chain = symbolic_fireball(&data, &params);
    let tp = realize_twoport(&chain, params.clone()).unwrap();
    let kane = realize(&assemble(&chain).unwrap(), params.clone()).unwrap();
    let (reps, kane_reps) = (tp.system.repetitions(), kane.system.repetitions());
    let (total, kane_total) = (reps.iter().sum::<usize>(), kane_reps.iter().sum::<usize>());
    eprintln!(
        "two-port repetitions {reps:?} (total {total}), local {:?}; Kane's form {kane_reps:?} (total {kane_total})",
        tp.local_repetitions
    );
    // On this chain (no gimbal) the two-port realisation is the smaller one: 144 vs 159.
    assert_eq!((total, kane_total), (144, 159), "review the counts");
    let mut worst = 0.0f64;
    for (i, delta) in deltas(params.len(), 60, 20261217).iter().enumerate() {
        let values: Vec<f64> = params
            .iter()
            .zip(delta)
            .map(|(p, &d)| p.to_physical(d))
            .collect();
        let w = worst_at(&tp.system, delta, &numeric_plant(&data, &values));
        if i == 0 {
            assert!(w < 1e-9, "nominal: {w:e}");
        }
        worst = worst.max(w);
    }
    eprintln!("two-port worst relative difference over 61 points: {worst:e}");
    assert!(worst < 1e-9, "{worst:e}");
}

fn module_of(path: &str) -> skychain_dsl::ir::Module {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    let out = skychain_dsl::check_file(&path, &FsLoader).unwrap();
    assert!(!out.has_errors(), "{}", out.render());
    out.module.unwrap()
}

/// The two-port LFT of a `.chain` model against the model assembled directly in numbers;
/// returns the worst relative difference.
fn check_model(path: &str, points: usize) -> f64 {
    let module = module_of(path);
    let mech = Mechanics::new(&module).unwrap();
    let params = mech.parameters.uncertain.clone();
    let tp = realize_twoport(&mech.chain().unwrap(), params.clone()).unwrap();
    let kane = realize(&mech.symbolic, params.clone()).unwrap();
    assert_eq!(
        tp.system.interconnection().states()[..],
        kane.system.interconnection().states()[..],
        "{path}: the same states"
    );
    let mut worst = 0.0f64;
    for (i, delta) in deltas(params.len(), points, 99).iter().enumerate() {
        let values: Vec<f64> = params
            .iter()
            .zip(delta)
            .map(|(p, &d)| p.to_physical(d))
            .collect();
        let direct = mech.numeric(&values).unwrap().to_state_space().unwrap();
        let w = worst_at(&tp.system, delta, &direct);
        if i == 0 {
            assert!(w < 1e-9, "{path} nominal: {w:e}");
        }
        worst = worst.max(w);
    }
    eprintln!("{path}: worst {worst:e}");
    worst
}

#[test]
fn small_chains_are_exact_over_the_box() {
    for path in [
        "../models/examples/double_pendulum.chain",
        "../models/examples/compound_pendulum.chain",
    ] {
        let w = check_model(path, 60);
        assert!(w < 1e-9, "{path}: {w:e}");
    }
}

#[test]
fn fireball_chain_file_twoport_is_exact_and_counts_are_pinned() {
    let w = check_model("../models/fireball.chain", 50);
    assert!(w < 1e-9, "{w:e}");

    let module = module_of("../models/fireball.chain");
    let mech = Mechanics::new(&module).unwrap();
    let params = mech.parameters.uncertain.clone();
    let tp = realize_twoport(&mech.chain().unwrap(), params.clone()).unwrap();
    let kane = realize(&mech.symbolic, params.clone()).unwrap();
    let (rt, rk) = (tp.system.repetitions(), kane.system.repetitions());
    let mut text = String::new();
    writeln!(text, "models/fireball.chain: two-port vs Kane's-form LFT").unwrap();
    writeln!(
        text,
        "states: {} vs {}",
        tp.system.interconnection().nstates(),
        kane.system.interconnection().nstates()
    )
    .unwrap();
    writeln!(
        text,
        "Δ channels: {} vs {} (two-port before the final reduction: {}; in the element LFRs: {})",
        rt.iter().sum::<usize>(),
        rk.iter().sum::<usize>(),
        tp.interconnected_channels,
        tp.local_repetitions.iter().sum::<usize>()
    )
    .unwrap();
    writeln!(
        text,
        "  {:<20} {:>8} {:>6} {:>6}",
        "parameter", "twoport", "kane", "local"
    )
    .unwrap();
    for (i, p) in params.iter().enumerate() {
        writeln!(
            text,
            "  {:<20} {:>8} {:>6} {:>6}",
            p.name, rt[i], rk[i], tp.local_repetitions[i]
        )
        .unwrap();
    }
    eprint!("{text}");
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots/fireball.twoport.txt");
    if std::env::var_os("UPDATE_EXPECT").is_some() {
        std::fs::write(&golden, &text).unwrap();
    }
    let expect =
        std::fs::read_to_string(&golden).expect("snapshot exists (UPDATE_EXPECT=1 writes it)");
    assert_eq!(
        text, expect,
        "the two-port counts changed: review, then UPDATE_EXPECT=1"
    );
}

#[test]
fn an_unbalanced_joint_is_a_typed_error() {
    // A bar whose centre of mass sits off the vertical of its hinge axis y, offset along y:
    // the hinge about y carries an equilibrium torque about x.
    let text = "gravity = 9.81 m/s^2\nbody ground {\n    dynamics = fixed\n    mass = 1 kg\n    inertia = diag(1, 1, 1) kg*m^2\n    point hook = [0, 0, 0] m\n}\nbody bar {\n    mass = 2 kg\n    inertia = diag(1, 1, 1) kg*m^2\n    cog = [0, 0.2, -0.5] m\n    point top = [0, 0, 0] m\n}\njoint J {\n    from = ground.hook\n    to = bar.top\n    axes = [y]\n}\n";
    let loader = MemoryLoader::default();
    let out = skychain_dsl::check_source(Path::new("offset.chain"), text.to_string(), &loader);
    let module = out.module.expect("the model checks");
    // The direct assembly accepts it: about the hinge axis the bar is balanced, and the
    // torque about x is a reaction of the hinge.
    let mech = Mechanics::new(&module).expect("the direct assembly accepts it");
    let err = realize_twoport(&mech.chain().unwrap(), mech.parameters.uncertain.clone())
        .expect_err("off-vertical trim is out of scope");
    assert!(matches!(err, TwoPortError::TrimTorque { .. }), "{err}");
}
