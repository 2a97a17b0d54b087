//! The generated FIREBall module against the in-process compiler on `models/fireball.chain`:
//! the same LFT matrices bit for bit, and the same frequency responses of the plant
//! (`plant(p)`, straight-line generated code, against `Mechanics::numeric`, the interpreted
//! path) at random points of the parameter box. The second-order matrices agree to
//! 1e-14 of their largest entry.

use std::path::Path;

use faer::{Mat, MatRef, c64};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use skychain_compiler::lft_model::realize;
use skychain_compiler::lower::Mechanics;
use skychain_dsl::source::FsLoader;
use skychain_models::fireball;

fn checked() -> skychain_dsl::CheckOutput {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/fireball.chain");
    let out = skychain_dsl::check_file(&path, &FsLoader).expect("the model is readable");
    assert!(out.module.is_some(), "{}", out.render());
    out
}

fn assert_bitwise(what: &str, generated: Mat<f64>, compiled: MatRef<'_, f64>) {
    assert_eq!(
        (generated.nrows(), generated.ncols()),
        (compiled.nrows(), compiled.ncols()),
        "{what}: size"
    );
    for j in 0..compiled.ncols() {
        for i in 0..compiled.nrows() {
            assert_eq!(
                generated[(i, j)].to_bits(),
                compiled[(i, j)].to_bits(),
                "{what}[{i}, {j}]: {} vs {}",
                generated[(i, j)],
                compiled[(i, j)]
            );
        }
    }
}

/// `max |a − b| / max |b|` over the entries.
fn rel_diff(a: &Mat<c64>, b: &Mat<c64>) -> f64 {
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            num = num.max((a[(i, j)] - b[(i, j)]).norm());
            den = den.max(b[(i, j)].norm());
        }
    }
    num / den
}

#[test]
fn generated_lft_matrices_are_the_compilers_bit_for_bit() {
    let out = checked();
    let module = out.module.as_ref().expect("checked");
    let mech = Mechanics::new(module).expect("the chain assembles");
    let lft = realize(&mech.symbolic, mech.parameters.uncertain.clone()).expect("realised");
    let m = lft.system.interconnection();
    assert_bitwise("A", fireball::LFT.a.to_mat(), m.a());
    assert_bitwise("B", fireball::LFT.b.to_mat(), m.b());
    assert_bitwise("C", fireball::LFT.c.to_mat(), m.c());
    assert_bitwise("D", fireball::LFT.d.to_mat(), m.d());
    assert_eq!(fireball::LFT.channels, lft.system.channels());
    assert_eq!(fireball::uncertain_parameters(), lft.system.parameters());
    assert_eq!(fireball::uncertain_system(), &lft.system);
    let reps: Vec<usize> = fireball::PARAMETERS.iter().map(|p| p.repetitions).collect();
    assert_eq!(reps, lft.system.repetitions());
    assert_eq!(
        fireball::coordinates::NAMES.as_slice(),
        mech.symbolic.coordinates
    );
    assert_eq!(fireball::inputs::NAMES.as_slice(), mech.symbolic.inputs);
    assert_eq!(fireball::outputs::NAMES.as_slice(), mech.symbolic.outputs);
}

#[test]
fn generated_plant_has_the_interpreted_frequency_response() {
    let out = checked();
    let module = out.module.as_ref().expect("checked");
    let mech = Mechanics::new(module).expect("the chain assembles");
    let omegas: Vec<f64> = (0..40)
        .map(|i| 10f64.powf(-3.0 + 5.0 * f64::from(i) / 39.0))
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut worst = 0.0f64;
    let mut worst_lft = 0.0f64;
    let mut worst_entry = 0.0f64;
    let mut worst_at = 0.0f64;
    for k in 0..8 {
        let delta: [f64; fireball::NPARAMS] = if k == 0 {
            [0.0; fireball::NPARAMS]
        } else {
            std::array::from_fn(|_| rng.random_range(-1.0..=1.0))
        };
        let p = fireball::Delta::from_array(delta).to_physical();
        let generated = fireball::plant(&p).expect("generated plant");
        let numeric = mech.numeric(&p.to_array()).expect("numeric model");
        let second = fireball::second_order(&p);
        for (what, g, n) in [
            ("M", &second.mass, &numeric.mass),
            ("C", &second.damping, &numeric.damping),
            ("K", &second.stiffness, &numeric.stiffness),
            ("B", &second.input, &numeric.input),
            ("Cq", &second.output_position, &numeric.output_position),
            ("Cv", &second.output_rate, &numeric.output_rate),
        ] {
            let (mut num, mut den) = (0.0f64, 0.0f64);
            for (i, row) in n.iter().enumerate() {
                for (j, &x) in row.iter().enumerate() {
                    num = num.max((g[(i, j)] - x).abs());
                    den = den.max(x.abs());
                }
            }
            worst_entry = worst_entry.max(num / den.max(f64::MIN_POSITIVE));
            assert!(num <= 1e-14 * den, "{what}: {:e}", num / den);
        }
        let interpreted = numeric.to_state_space().expect("numeric plant");
        assert_eq!(generated.inputs(), interpreted.inputs());
        assert_eq!(generated.outputs(), interpreted.outputs());
        assert_eq!(generated.states(), interpreted.states());
        let lft = fireball::uncertain_system()
            .at_delta(&delta)
            .expect("LFT at δ");
        for &w in &omegas {
            let s = c64::new(0.0, w);
            let g = generated.eval(s).expect("eval");
            let r = rel_diff(&g, &interpreted.eval(s).expect("eval"));
            if r > worst {
                worst = r;
                worst_at = w;
            }
            worst_lft = worst_lft.max(rel_diff(&lft.eval(s).expect("eval"), &g));
        }
    }
    eprintln!(
        "worst relative difference: matrices M, C, K, B, Cq, Cv {worst_entry:e}; frequency response generated vs interpreted {worst:e} (at {worst_at} rad/s); LFT vs generated {worst_lft:e}"
    );
    // The matrices agree to a few ulps; the lightly damped modes amplify that ~1000× in the
    // frequency response near their resonance (worst 1.2e-12 at 9.4 rad/s).
    assert!(worst <= 1e-11, "generated vs interpreted: {worst:e}");
    assert!(worst_lft <= 1e-9, "LFT vs generated: {worst_lft:e}");
}

#[test]
fn parameters_round_trip_through_delta() {
    let p = fireball::Parameters::default();
    assert_eq!(p, fireball::Parameters::NOMINAL);
    let d = p.to_delta();
    assert!(d.to_array().iter().all(|x| x.abs() < 1e-15), "{d:?}");
    let ones = fireball::Delta::from_array([1.0; fireball::NPARAMS]).to_physical();
    for (info, v) in fireball::PARAMETERS.iter().zip(ones.to_array()) {
        assert!(
            (v - info.upper).abs() <= 1e-12 * info.upper.abs().max(1.0),
            "{}: {v} vs {}",
            info.name,
            info.upper
        );
    }
    assert!(fireball::PARAMETERS.iter().any(|p| p.angle));
}

#[test]
fn generated_closed_loop_is_the_compilers_and_knows_its_source() {
    let out = checked();
    let module = out.module.as_ref().expect("checked");
    let compiled = skychain_compiler::lower::generalized_plant(module).expect("the loop builds");
    let generated = fireball::generalized_plant().expect("FIREBall has a closed loop");
    assert_eq!(generated, &compiled);
    let m = generated.system.interconnection();
    assert_bitwise(
        "closed-loop A",
        m.a().to_owned(),
        compiled.system.interconnection().a(),
    );
    assert_bitwise(
        "closed-loop D",
        m.d().to_owned(),
        compiled.system.interconnection().d(),
    );
    assert_eq!(fireball::SOURCE_FINGERPRINT, out.sources.fingerprint());
    assert_eq!(generated.requirements.len(), 3);
    assert_eq!(generated.tunables.len(), 5);
}

#[test]
fn fixing_tunables_keeps_the_closed_loop() {
    use skychain_runtime::freqresp::freqresp;
    let plant = fireball::generalized_plant().expect("FIREBall has a closed loop");
    let index = |name: &str| {
        plant
            .tunables
            .iter()
            .position(|t| t.name == name)
            .unwrap_or_else(|| panic!("tunable {name}"))
    };
    let fixed = [index("tau1"), index("K_ce")];
    let held = plant.with_fixed(&fixed).expect("fixed");
    assert_eq!(held.tunables[fixed[0]].repeats, 0);
    assert_eq!(held.tunables[fixed[1]].repeats, 0);
    assert_eq!(
        held.ntunable(),
        plant.ntunable() - plant.tunables[fixed[0]].repeats - plant.tunables[fixed[1]].repeats
    );
    let all: Vec<usize> = (0..plant.tunables.len()).collect();
    let none = plant.with_fixed(&all).expect("all fixed");
    assert_eq!(none.ntunable(), 0);
    let omegas = [0.01, 0.3, 2.0, 15.0, 80.0, 600.0];
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let k = plant.system.parameters().len();
    // On the requirement channels (the monitored signals also see the floating chain's
    // exact poles at s = 0, whose rounding differs between the two closures). The closures
    // differ only in rounding, which the evaluation of M(jω) amplifies at low frequency:
    // the Padé delay states have entries ~1e9 and τ2 puts a pole at 0.01 rad/s, so the
    // frequency response itself is accurate to ~1e-4 there, ~1e-6 from 0.3 rad/s.
    let tolerance = |w: f64| if w < 0.1 { 1e-3 } else { 1e-6 };
    // The tolerances can fail: K_ce moved by 1e-3 relative changes the response by more.
    let mut moved = plant.clone();
    if let skychain_runtime::plant::TunableKind::Tf { num, .. } =
        &mut moved.tunables[index("K_ce")].kind
    {
        num.iter_mut().for_each(|c| *c *= 1.001);
    }
    let nominal = vec![0.0; k];
    let r = &plant.requirements[0];
    let at = |p: &skychain_runtime::plant::GeneralizedPlant| {
        let g = p.closed_loop().unwrap().at_delta(&nominal).unwrap();
        freqresp(&g.select(&r.inputs, &r.outputs).unwrap(), &omegas).unwrap()
    };
    let (a, b) = (at(&moved), at(plant));
    assert!(
        a.iter()
            .zip(&b)
            .zip(omegas)
            .any(|((a, b), w)| rel_diff(a, b) > 10.0 * tolerance(w))
    );
    for delta in [
        vec![0.0; k],
        (0..k).map(|_| rng.random_range(-1.0..=1.0)).collect(),
    ] {
        for r in &plant.requirements {
            let channel = |p: &skychain_runtime::plant::GeneralizedPlant| {
                let g = p.closed_loop().unwrap().at_delta(&delta).unwrap();
                let g = g.select(&r.inputs, &r.outputs).unwrap();
                freqresp(&g, &omegas).unwrap()
            };
            let reference = channel(plant);
            for p in [&held, &none] {
                for ((a, b), w) in channel(p).iter().zip(&reference).zip(omegas) {
                    let e = rel_diff(a, b);
                    assert!(
                        e < tolerance(w),
                        "{} at {w} rad/s: changed by {e:e}",
                        r.name
                    );
                }
            }
        }
    }
}
