//! `tests/models/link/`: models whose generated code must compile (it is included here from
//! `OUT_DIR/link/`) and run: the generated plant against the in-process compiler.

use std::path::Path;

use faer::c64;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use skychain_compiler::lower::Mechanics;
use skychain_dsl::source::FsLoader;

#[allow(dead_code)] // a test uses part of the generated module
mod tilted_push {
    skychain_models::include_model!("link/tilted_push");
}

#[test]
fn tilted_push_runs_and_matches_the_compiler() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/models/link/tilted_push.chain");
    let out = skychain_dsl::check_file(&path, &FsLoader).expect("readable");
    let module = out.module.as_ref().expect("checked");
    let mech = Mechanics::new(module).expect("assembles");

    assert_eq!(tilted_push::NAME, "tilted_push");
    assert_eq!(tilted_push::NPARAMS, 3);
    assert_eq!(tilted_push::coordinates::COUNT, 2);
    assert_eq!(tilted_push::inputs::NAMES, ["push_force.x", "push_force.y"]);
    assert_eq!(tilted_push::outputs::RATES_Y, 3);
    let angle = &tilted_push::PARAMETERS[2];
    assert!(angle.angle && angle.unit == "rad", "{angle:?}");
    // An off-centre nominal: the bilinear map still sends ±1 to the bounds.
    let p = tilted_push::Delta {
        bar_mass: 1.0,
        bar_length: -1.0,
        push_angle: 1.0,
    }
    .to_physical();
    assert!((p.bar_mass - 5.0).abs() < 1e-12, "{p:?}");
    assert!((p.bar_length - 0.95).abs() < 1e-12, "{p:?}");
    assert!((p.push_angle - 30f64.to_radians()).abs() < 1e-12, "{p:?}");

    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..10 {
        let delta: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..=1.0));
        let p = tilted_push::Delta::from_array(delta).to_physical();
        let generated = tilted_push::plant(&p).expect("generated plant");
        let interpreted = mech
            .numeric(&p.to_array())
            .expect("numeric")
            .to_state_space()
            .expect("plant");
        let lft = tilted_push::uncertain_system()
            .at_delta(&delta)
            .expect("LFT");
        for w in [0.01, 0.3, 1.0, 3.0, 30.0] {
            let s = c64::new(0.0, w);
            let g = generated.eval(s).expect("eval");
            for (other, tol) in [
                (interpreted.eval(s).expect("eval"), 1e-13),
                (lft.eval(s).expect("eval"), 1e-10),
            ] {
                let (mut diff, mut norm) = (0.0f64, 0.0f64);
                for j in 0..g.ncols() {
                    for i in 0..g.nrows() {
                        diff = diff.max((g[(i, j)] - other[(i, j)]).norm());
                        norm = norm.max(other[(i, j)].norm());
                    }
                }
                assert!(diff <= tol * norm, "ω = {w}: {:e}", diff / norm);
            }
        }
    }
}
