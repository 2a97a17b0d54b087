//! `models/fireball.chain` through the whole front end and the compiler: its modes are the
//! reference modes, its LFT is exact over the box; and malformed or physically impossible
//! chains are diagnostics with spans, never panics.

use std::path::Path;

use faer::c64;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use skychain_compiler::lft_model::realize;
use skychain_compiler::lower::Mechanics;
use skychain_dsl::source::{FsLoader, MemoryLoader};

mod common;

fn fireball_module() -> skychain_dsl::ir::Module {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/fireball.chain");
    let out = skychain_dsl::check_file(&path, &FsLoader).unwrap();
    assert!(!out.has_errors(), "{}", out.render());
    out.module.unwrap()
}

#[test]
fn fireball_chain_has_the_reference_modes() {
    let module = fireball_module();
    let mech = Mechanics::new(&module).unwrap();
    let data = common::reference();
    for (case, ballast) in [
        ("nominal", 250.0),
        ("ballast_0", 0.0),
        ("ballast_500", 500.0),
    ] {
        let model = mech
            .numeric_with(&[("ballast_mass".into(), ballast)])
            .unwrap();
        let w = common::frequencies(&model, &[".tx", ".ry"]);
        let theirs = data["results"][case]["pendulum_xz"]["frequencies_rad_s"]
            .as_array()
            .unwrap();
        for (a, b) in w[1..].iter().zip(theirs) {
            let b = b.as_f64().unwrap();
            assert!((a / b - 1.0).abs() < 1e-8, "{case}: {a} vs {b}");
        }
    }
}

#[test]
fn fireball_chain_lft_is_exact_and_smaller_than_naive() {
    let module = fireball_module();
    let mech = Mechanics::new(&module).unwrap();
    let lft = realize(&mech.symbolic, mech.parameters.uncertain.clone()).unwrap();
    let total: usize = lft.system.repetitions().iter().sum();
    let naive: usize = lft.naive_repetitions.iter().sum();
    assert!(total < naive / 10, "{total} vs naive {naive}");
    let params = lft.system.parameters().to_vec();
    let omegas: Vec<f64> = (0..50)
        .map(|i| 10f64.powf(-3.0 + 5.0 * f64::from(i) / 49.0))
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut worst = 0.0f64;
    for trial in 0..100 {
        let delta: Vec<f64> = if trial == 0 {
            vec![0.0; params.len()]
        } else {
            (0..params.len())
                .map(|_| rng.random_range(-1.0..=1.0))
                .collect()
        };
        let values: Vec<f64> = params
            .iter()
            .zip(&delta)
            .map(|(p, &d)| p.to_physical(d))
            .collect();
        let direct = mech.numeric(&values).unwrap().to_state_space().unwrap();
        let closed = lft.system.at_delta(&delta).unwrap();
        for &w in &omegas {
            let s = c64::new(0.0, w);
            let (a, b) = (closed.eval(s).unwrap(), direct.eval(s).unwrap());
            let (mut num, mut den) = (0.0f64, 0.0f64);
            for j in 0..a.ncols() {
                for i in 0..a.nrows() {
                    num = num.max((a[(i, j)] - b[(i, j)]).norm());
                    den = den.max(b[(i, j)].norm());
                }
            }
            worst = worst.max(num / den);
        }
    }
    assert!(worst < 1e-9, "worst relative difference {worst:e}");
}

/// Checks and lowers an in-memory model; returns the rendered lowering diagnostics.
fn lowering_errors(text: &str) -> String {
    let loader = MemoryLoader::default();
    let out = skychain_dsl::check_source(Path::new("bad.chain"), text.to_string(), &loader);
    let module = out
        .module
        .as_ref()
        .unwrap_or_else(|| panic!("the checker rejected it:\n{}", out.render()));
    match Mechanics::new(module) {
        Ok(_) => String::new(),
        Err(d) => skychain_dsl::diagnostic::render(&out.sources, &d),
    }
}

const HEAD: &str = "gravity = 9.81 m/s^2\nbody ground {\n    dynamics = fixed\n    mass = 1 kg\n    inertia = diag(1, 1, 1) kg*m^2\n    point hook = [0, 0, 0] m\n}\n";

fn bar(name: &str, top: f64) -> String {
    format!(
        "body {name} {{\n    mass = 2 kg\n    inertia = diag(1, 1, 1) kg*m^2\n    cog = [0, 0, {}] m\n    point top = [0, 0, {top}] m\n    point foot = [0, 0, {}] m\n}}\n",
        top - 0.5,
        top - 1.0
    )
}

#[test]
fn a_body_hung_from_nothing_is_a_diagnostic() {
    let text = format!(
        "{HEAD}{}{}joint J {{\n    from = ground.hook\n    to = a.top\n    axes = [y]\n}}\n",
        bar("a", 0.0),
        bar("b", -1.0)
    );
    let err = lowering_errors(&text);
    assert!(
        err.contains("`b` hangs from nothing") && err.contains("bad.chain:"),
        "{err}"
    );
}

#[test]
fn a_loop_of_joints_is_a_diagnostic() {
    // b hangs from a, and a hangs from a point of b that sits where a's top is: a closed
    // loop whose joint points all meet.
    let joints = "joint J1 {\n    from = a.foot\n    to = b.top\n    axes = [y]\n}\njoint J2 {\n    from = b.back\n    to = a.top\n    axes = [y]\n}\n";
    let b = bar("b", -1.0).replace(
        "    point foot",
        "    point back = [0, 0, 0] m\n    point foot",
    );
    let err = lowering_errors(&format!("{HEAD}{}{b}{joints}", bar("a", 0.0)));
    assert!(
        err.contains("E0907") && err.contains("joints form a loop"),
        "{err}"
    );
}

#[test]
fn a_slack_bifilar_is_a_diagnostic() {
    // A buoyant body below a bi-filar: the wires would carry a negative weight.
    let text = format!(
        "{HEAD}bifilar S {{\n    length = 2 m\n    top_radius = 0.3 m\n    bottom_radius = 0.3 m\n    mass = 1 kg\n    inertia = diag(1, 1, 0.1) kg*m^2\n}}\njoint J1 {{\n    from = ground.hook\n    to = S.top\n    axes = [x, y]\n}}\nbody float {{\n    mass = 2 kg\n    inertia = diag(1, 1, 1) kg*m^2\n    cog = [0, 0, -2.5] m\n    buoyancy = 100 N\n    buoyancy_centre = [0, 0, -2.5] m\n    point top = [0, 0, -2] m\n}}\njoint J2 {{\n    from = S.bottom\n    to = float.top\n    axes = [x, y]\n}}\n"
    );
    let err = lowering_errors(&text);
    assert!(
        err.contains("bi-filar `S` carries a negative or zero weight"),
        "{err}"
    );
}

#[test]
fn an_off_axis_centre_of_mass_is_not_an_equilibrium() {
    let text = format!(
        "{HEAD}body a {{\n    mass = 2 kg\n    inertia = diag(1, 1, 1) kg*m^2\n    cog = [0.3, 0, -0.5] m\n    point top = [0, 0, 0] m\n}}\njoint J {{\n    from = ground.hook\n    to = a.top\n    axes = [y]\n}}\n"
    );
    let err = lowering_errors(&text);
    assert!(
        err.contains("not in equilibrium") && err.contains("J.ry"),
        "{err}"
    );
}

/// Undamped natural frequencies (ascending) of a lowered example at its nominal point.
fn example_frequencies(name: &str) -> Vec<f64> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../models/examples")
        .join(name);
    let out = skychain_dsl::check_file(&path, &FsLoader).unwrap();
    let module = out.module.unwrap();
    let mech = Mechanics::new(&module).unwrap();
    let model = mech.numeric(&mech.parameters.nominal()).unwrap();
    common::frequencies(&model, &[])
}

#[test]
fn compound_pendulum_example_matches_its_closed_form() {
    // A uniform bar of length L hung from one end: ω² = m g (L/2) / (m L²/3) = 3 g / (2 L).
    let w = example_frequencies("compound_pendulum.chain");
    let expect = (3.0 * 9.81 / (2.0 * 2.0f64)).sqrt();
    assert_eq!(w.len(), 1);
    assert!((w[0] / expect - 1.0).abs() < 1e-12, "{w:?} vs {expect}");
}

#[test]
fn double_pendulum_example_matches_its_closed_form() {
    // Two uniform bars, absolute angles: M = [[m1 l1²/3 + m2 l1², m2 l1 l2/2], [·, m2 l2²/3]],
    // K = diag((m1/2 + m2) g l1, m2 g l2/2).
    let (m1, m2, l1, l2, g): (f64, f64, f64, f64, f64) = (5.0, 3.0, 1.0, 0.8, 9.81);
    let (a11, a12, a22) = (
        m1 * l1 * l1 / 3.0 + m2 * l1 * l1,
        m2 * l1 * l2 / 2.0,
        m2 * l2 * l2 / 3.0,
    );
    let (k1, k2) = ((m1 / 2.0 + m2) * g * l1, m2 * g * l2 / 2.0);
    let (qa, qb, qc) = (a11 * a22 - a12 * a12, -(k1 * a22 + k2 * a11), k1 * k2);
    let disc = (qb * qb - 4.0 * qa * qc).sqrt();
    let expect = [
        ((-qb - disc) / (2.0 * qa)).sqrt(),
        ((-qb + disc) / (2.0 * qa)).sqrt(),
    ];
    let w = example_frequencies("double_pendulum.chain");
    for (a, b) in w.iter().zip(expect) {
        assert!((a / b - 1.0).abs() < 1e-12, "{w:?} vs {expect:?}");
    }
}

#[test]
fn joint_points_that_do_not_meet_are_a_diagnostic() {
    let text = format!(
        "{HEAD}body a {{\n    mass = 2 kg\n    inertia = diag(1, 1, 1) kg*m^2\n    cog = [0, 0, -0.8] m\n    point top = [0, 0, -0.3] m\n}}\njoint J {{\n    from = ground.hook\n    to = a.top\n    axes = [y]\n}}\n"
    );
    let err = lowering_errors(&text);
    assert!(
        err.contains("E0908") && err.contains("joint `J` joins two points 0.3 m apart"),
        "{err}"
    );
}

#[test]
fn a_bifilar_straight_onto_a_z_joint_names_the_coordinates_without_inertia() {
    // The bi-filar's twist and the pivot's z rotation turn the gondola alike; their
    // difference turns only the massless port between them: M is singular.
    let text = format!(
        "{HEAD}bifilar ladder {{\n    length = 2 m\n    top_radius = 0.3 m\n    bottom_radius = 0.3 m\n    mass = 1 kg\n    inertia = diag(1, 1, 0.1) kg*m^2\n}}\nbody gondola {{\n    mass = 100 kg\n    inertia = diag(50, 50, 30) kg*m^2\n    cog = [0, 0, -3] m\n    point pivot = [0, 0, -2] m\n}}\njoint hang {{\n    from = ground.hook\n    to = ladder.top\n    axes = [x, y]\n}}\njoint pivot {{\n    from = ladder.bottom\n    to = gondola.pivot\n    axes = [x, y, z]\n}}\n"
    );
    let err = lowering_errors(&text);
    assert!(
        err.contains("E0909")
            && err.contains("`ladder.twist`")
            && err.contains("`pivot.rz`")
            && err.contains("no inertia")
            && err.contains("bad.chain:")
            && err.contains("put a body with inertia between the bi-filar and the joint"),
        "{err}"
    );
    // With a head between them, the same chain assembles.
    let head = text
        .replace(
            "joint pivot {\n    from = ladder.bottom",
            "body head {\n    mass = 5 kg\n    inertia = diag(1, 1, 1) kg*m^2\n    cog = [0, 0, -2.1] m\n    point top = [0, 0, -2] m\n    point pivot = [0, 0, -2.2] m\n}\njoint neck {\n    from = ladder.bottom\n    to = head.top\n    axes = [x, y]\n}\njoint pivot {\n    from = head.pivot",
        )
        .replace("point pivot = [0, 0, -2] m\n}", "point pivot = [0, 0, -2.2] m\n}")
        .replace("cog = [0, 0, -3] m", "cog = [0, 0, -3.2] m");
    assert_eq!(lowering_errors(&head), "");
}
