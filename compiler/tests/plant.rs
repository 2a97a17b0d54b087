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

/// Every state of the closed loop is named after the instance it belongs to (a `tf` by its
/// name, a weight by its requirement, a tunable by its name), so exports and diagnostics
/// can tell them apart.
#[test]
fn closed_loop_states_are_named_by_their_block() {
    let p = plant("tune_axis.chain");
    let cl = p.closed_loop().expect("closes");
    let states = cl.interconnection().states().to_vec();
    // One state per order: G (2nd order, uncertain coefficients) has two, no hidden one.
    assert_eq!(
        states,
        ["G.x1", "G.x2", "F.x1", "gamma1.W1.x1", "K.x1", "K.x2"],
        "{states:?}"
    );
}

/// The two-mass plant `k/(s²(m1 m2 s² + k (m1 + m2)))` has uncertain coefficients. Its
/// realisation with the fewest parameter occurrences is kept: the nested `n · d⁻¹` with 5
/// (the observer form has 6) and one state more than its order, a mode at s = 0 hidden for
/// every δ; the closed loop `r → y` is `PC/(1 + PC)` of the closed form at points across
/// the box, with its 7 poles.
#[test]
fn an_uncertain_transfer_function_keeps_its_fewest_occurrences() {
    let p = plant("two_mass.chain");
    let cl = p.closed_loop().expect("closes");
    assert_eq!(cl.interconnection().nstates(), 8);
    assert_eq!(cl.channels().len(), 5);
    let names: Vec<&str> = cl.parameters().iter().map(|q| q.name.as_str()).collect();
    assert_eq!(names, ["m1", "m2", "k"]);
    for (m1, m2, k) in [(1.0, 1.0, 1.0), (0.8, 1.2, 0.9), (1.2, 0.85, 1.15)] {
        let sys = cl.at_physical(&[m1, m2, k]).expect("inside the box");
        // T = L/(1 + L) everywhere, to 1e-6 (the f64 solve at 1e-3 rad/s off nominal
        // gives 2e-7: cond(A) is 1e16 in the equilibrated coordinates); S = 1/(1 + L) only where it is not a cancellation:
        // S = 1 + C x loses |T/S| times the solve's relative error (1e-3 relative at
        // 0.05 rad/s, 1e-6 at 1 rad/s), however exact the realisation (its exactness is
        // `Lfr::reduce`'s unit test; in 50-digit arithmetic this realisation gives S to
        // 1e-9 at 1e-3 rad/s).
        for w in [1e-3, 0.05, 1.0, 30.0, 575.0] {
            let s = faer::c64::new(0.0, w);
            let plant = k / (s * s * (m1 * m2 * s * s + k * (m1 + m2)));
            let lead = (s + 1.0) / (s * 0.001 + 1.0);
            let l = plant * lead * lead * lead * 100.0;
            let g = sys.eval(s).expect("not a pole");
            let mut checks = vec![(0, l / (l + 1.0))];
            if w >= 30.0 {
                checks.push((1, 1.0 / (l + 1.0)));
            }
            for (out, want) in checks {
                let got = g[(out, 0)];
                assert!(
                    (got - want).norm() <= 1e-6 * want.norm(),
                    "m1 {m1}, m2 {m2}, k {k}, ω {w}, output {out}: {got} vs {want}"
                );
            }
        }
        // The 7 poles of the closed loop, and the hidden mode near s = 0.
        let poles = skychain_runtime::analysis::poles::poles(&sys).expect("eigenvalues");
        let stable = poles.iter().filter(|p| p.re < -0.5).count();
        let hidden = poles.iter().filter(|p| p.norm() < 1e-5).count();
        assert_eq!((stable, hidden), (7, 1), "{poles:?}");
    }
}
