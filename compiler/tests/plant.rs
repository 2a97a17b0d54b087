//! The generalized plant of `tests/models/run` models: tunable channels and the
//! equilibrated interconnection.

use std::path::Path;

use skychain_dsl::source::FsLoader;

fn plant(file: &str) -> skychain_runtime::plant::GeneralizedPlant {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/models/run")
        .join(file);
    let out = skychain_dsl::check_file(&path, &FsLoader).expect("readable model");
    let module = out.module.as_ref().expect("checked model");
    skychain_compiler::lower::generalized_plant(module).expect("closed loop builds")
}

fn max_abs(m: faer::MatRef<'_, f64>) -> f64 {
    let mut x: f64 = 0.0;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            x = x.max(m[(i, j)].abs());
        }
    }
    x
}

/// A tunable transfer function driven by a `connect` stays one open tunable channel, as it
/// does when wrapped in `tf C = K`; both models have the same closed loop.
#[test]
fn a_directly_connected_tunable_tf_is_a_tunable_channel() {
    let direct = plant("tune_direct.chain");
    let wrapped = plant("tune_axis.chain");
    let k = |p: &skychain_runtime::plant::GeneralizedPlant| {
        p.tunables
            .iter()
            .find(|t| t.name == "K")
            .map(|t| t.repeats)
            .expect("K")
    };
    assert_eq!(k(&direct), 1);
    assert_eq!(k(&wrapped), 1);
    let (a, b) = (
        direct.closed_loop().expect("closes"),
        wrapped.closed_loop().expect("closes"),
    );
    let (a, b) = (a.nominal().expect("nominal"), b.nominal().expect("nominal"));
    for w in [1e-3, 0.3, 7.6, 200.0] {
        let s = faer::c64::new(0.0, w);
        let (ga, gb) = (
            a.eval(s).expect("not a pole"),
            b.eval(s).expect("not a pole"),
        );
        let diff = (&ga - &gb).norm_l2();
        assert!(diff <= 1e-10 * gb.norm_l2(), "ω = {w}: {diff:e}");
    }
}

/// The interconnection is equilibrated: FIREBall's single axis had entries of 2.4e11 in
/// `A` and 2.3e12 in `C` before; now every entry of `A` is below 1e5.
#[test]
fn the_interconnection_is_equilibrated() {
    let p = plant("single_axis.chain");
    let m = p.system.interconnection();
    assert!(max_abs(m.a()) < 1e5, "max |A| = {:e}", max_abs(m.a()));
    assert!(max_abs(m.c()) < 1e6, "max |C| = {:e}", max_abs(m.c()));
}
