//! Unit tests of the system algebra: name-based connect against feedback, and the errors.

use faer::{Mat, c64};

use super::*;

fn first_order(pole: f64, gain: f64, d: f64) -> StateSpace {
    StateSpace::from_rows(&[vec![-pole]], &[vec![1.0]], &[vec![gain]], &[vec![d]])
        .expect("test data: consistent 1×1 matrices")
}

fn max_diff(a: &StateSpace, b: &StateSpace) -> f64 {
    let mut worst = 0.0f64;
    for w in [0.0, 0.1, 1.0, 10.0, 100.0] {
        let (x, y) = (
            a.eval(c64::new(0.0, w)).unwrap(),
            b.eval(c64::new(0.0, w)).unwrap(),
        );
        for i in 0..x.nrows() {
            for j in 0..x.ncols() {
                worst = worst.max((x[(i, j)] - y[(i, j)]).norm() / x[(i, j)].norm().max(1e-300));
            }
        }
    }
    worst
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

#[test]
fn unity_feedback_by_names_equals_feedback() {
    let g = first_order(1.0, 2.0, 0.5)
        .with_inputs(["u"])
        .unwrap()
        .with_outputs(["y"])
        .unwrap();
    let k = first_order(3.0, 4.0, 1.0)
        .with_inputs(["e"])
        .unwrap()
        .with_outputs(["u"])
        .unwrap();
    let e = Sum::new("e", &[("r", 1.0), ("y", -1.0)]);
    let t = connect(&[g.clone(), k.clone()], &[e], &["r"], &["y"]).unwrap();
    assert_eq!(t.inputs(), strings(&["r"]).as_slice());
    assert_eq!(t.outputs(), strings(&["y"]).as_slice());
    assert_eq!(t.nstates(), 2);
    let reference = feedback(
        &series(&k, &g).unwrap(),
        &StateSpace::static_gain(Mat::identity(1, 1)).unwrap(),
        FeedbackSign::Negative,
    )
    .unwrap();
    assert!(
        max_diff(&reference, &t) < 1e-12,
        "{}",
        max_diff(&reference, &t)
    );
}

#[test]
fn ill_posed_loop_names_its_signals() {
    // Positive unity feedback around a pure gain 1: I − D_g D_k = 0.
    let g = StateSpace::static_gain(Mat::identity(1, 1))
        .unwrap()
        .with_inputs(["u"])
        .unwrap()
        .with_outputs(["y"])
        .unwrap();
    let e = Sum::new("u", &[("r", 1.0), ("y", 1.0)]);
    match connect(std::slice::from_ref(&g), &[e], &["r"], &["y"]) {
        Err(LtiError::IllPosed { mut signals, .. }) => {
            signals.sort();
            assert_eq!(signals, strings(&["u", "y"]));
        }
        other => panic!("expected IllPosed, got {other:?}"),
    }
    let k = StateSpace::static_gain(Mat::identity(1, 1)).unwrap();
    match feedback(&g, &k, FeedbackSign::Positive) {
        Err(LtiError::IllPosed { signals, .. }) => assert!(signals.contains(&"y".to_string())),
        other => panic!("expected IllPosed, got {other:?}"),
    }
    // The same loop with a dynamic plant (D = 1 plus a state) is ill posed too.
    let gd = first_order(1.0, 1.0, 1.0)
        .with_inputs(["u"])
        .unwrap()
        .with_outputs(["y"])
        .unwrap();
    let e = Sum::new("u", &[("r", 1.0), ("y", 1.0)]);
    assert!(matches!(
        connect(&[gd], &[e], &["r"], &["y"]),
        Err(LtiError::IllPosed { .. })
    ));
}

#[test]
fn unknown_and_doubly_driven_signals() {
    let g = first_order(1.0, 1.0, 0.0)
        .with_inputs(["u"])
        .unwrap()
        .with_outputs(["y"])
        .unwrap();
    let h = first_order(2.0, 1.0, 0.0)
        .with_inputs(["y"])
        .unwrap()
        .with_outputs(["y"])
        .unwrap();
    assert!(matches!(
        connect(&[g.clone(), h], &[], &["u"], &["y"]),
        Err(LtiError::DuplicateSignal { name, .. }) if name == "y"
    ));
    assert!(matches!(
        connect(std::slice::from_ref(&g), &[], &["v"], &["y"]),
        Err(LtiError::UnknownSignal { name, .. }) if name == "u"
    ));
    assert!(matches!(
        connect(std::slice::from_ref(&g), &[], &["u"], &["q"]),
        Err(LtiError::UnknownSignal { name, .. }) if name == "q"
    ));
    assert!(matches!(
        connect(std::slice::from_ref(&g), &[], &["u", "u"], &["y"]),
        Err(LtiError::DuplicateSignal { .. })
    ));
    assert!(matches!(
        connect(std::slice::from_ref(&g), &[], &["u", "y"], &["y"]),
        Err(LtiError::DuplicateSignal { name, .. }) if name == "y"
    ));
    let s = Sum::new("y", &[("u", 1.0)]);
    assert!(matches!(
        connect(std::slice::from_ref(&g), &[s], &["u"], &["y"]),
        Err(LtiError::DuplicateSignal { name, .. }) if name == "y"
    ));
}

#[test]
fn vector_signals_and_sums() {
    // Two decoupled loops written with vector names.
    let g = append(&first_order(1.0, 1.0, 0.0), &first_order(2.0, 3.0, 0.0))
        .unwrap()
        .with_inputs(["u1", "u2"])
        .unwrap()
        .with_outputs(["y1", "y2"])
        .unwrap();
    let sums = Sum::vector(
        &["u1", "u2"],
        &[(&["r1", "r2"], 1.0), (&["y1", "y2"], -1.0)],
    )
    .unwrap();
    let t = connect(
        std::slice::from_ref(&g),
        &sums,
        &["r1", "r2"],
        &["y1", "y2", "u2"],
    )
    .unwrap();
    let reference = feedback(
        &g,
        &StateSpace::static_gain(Mat::identity(2, 2)).unwrap(),
        FeedbackSign::Negative,
    )
    .unwrap();
    let v = t.eval(c64::new(0.0, 0.7)).unwrap();
    let r = reference.eval(c64::new(0.0, 0.7)).unwrap();
    for i in 0..2 {
        for j in 0..2 {
            assert!((v[(i, j)] - r[(i, j)]).norm() < 1e-14);
        }
    }
    // u2 = r2 − y2.
    assert!((v[(2, 1)] - (c64::new(1.0, 0.0) - r[(1, 1)])).norm() < 1e-14);
    assert!(Sum::vector(&["a", "b"], &[(&["x"], 1.0)]).is_err());
}

#[test]
fn series_parallel_names_and_values() {
    let g1 = first_order(1.0, 2.0, 0.0)
        .with_inputs(["f"])
        .unwrap()
        .with_outputs(["v"])
        .unwrap();
    let g2 = first_order(5.0, 1.0, 0.3)
        .with_inputs(["v"])
        .unwrap()
        .with_outputs(["theta"])
        .unwrap();
    let s = series(&g1, &g2).unwrap();
    assert_eq!(s.inputs(), strings(&["f"]).as_slice());
    assert_eq!(s.outputs(), strings(&["theta"]).as_slice());
    let p = parallel(&g1, &g2.clone().with_inputs(["f"]).unwrap()).unwrap();
    assert_eq!(p.nstates(), 2);
    for w in [0.0, 1.0, 30.0] {
        let z = c64::new(0.0, w);
        let (a, b) = (g1.eval(z).unwrap()[(0, 0)], g2.eval(z).unwrap()[(0, 0)]);
        assert!((s.eval(z).unwrap()[(0, 0)] - a * b).norm() < 1e-14);
        assert!((p.eval(z).unwrap()[(0, 0)] - (a + b)).norm() < 1e-14);
    }
    assert!(matches!(
        series(&append(&g1, &g1).unwrap(), &g2),
        Err(LtiError::DimensionMismatch { .. })
    ));
}

#[test]
fn lft_partition_conventions_scalar() {
    // M = [a b; c d]: F_l(M, k) = a + b k c / (1 − d k), F_u(M, δ) = d + c δ b / (1 − a δ).
    let (a, b, c, d) = (0.5, 2.0, -3.0, 0.25);
    let m = StateSpace::static_gain(Mat::from_fn(2, 2, |i, j| [[a, b], [c, d]][i][j]))
        .unwrap()
        .with_inputs(["w", "u"])
        .unwrap()
        .with_outputs(["z", "y"])
        .unwrap();
    let k = Mat::from_fn(1, 1, |_, _| 0.8);
    let fl = lft_lower(&m, &k).unwrap();
    assert!((fl.d()[(0, 0)] - (a + b * 0.8 * c / (1.0 - d * 0.8))).abs() < 1e-14);
    assert_eq!(fl.inputs(), strings(&["w"]).as_slice());
    assert_eq!(fl.outputs(), strings(&["z"]).as_slice());
    let fu = lft_upper(&m, &k).unwrap();
    assert!((fu.d()[(0, 0)] - (d + c * 0.8 * b / (1.0 - a * 0.8))).abs() < 1e-14);
    assert_eq!(fu.inputs(), strings(&["u"]).as_slice());
    assert_eq!(fu.outputs(), strings(&["y"]).as_slice());
    // A singular upper loop (a δ = 1) names M's first channels.
    let two = Mat::from_fn(1, 1, |_, _| 2.0);
    match lft_upper(&m, &two) {
        Err(LtiError::IllPosed { mut signals, .. }) => {
            signals.sort();
            assert_eq!(signals, strings(&["w", "z"]));
        }
        other => panic!("expected IllPosed, got {other:?}"),
    }
    // A dynamic K and a K too large for M.
    let kd = first_order(2.0, 1.0, 0.0);
    assert_eq!(lft_lower(&m, &kd).unwrap().nstates(), 1);
    let big = Mat::<f64>::zeros(3, 3);
    assert!(matches!(
        lft_lower(&m, &big),
        Err(LtiError::DimensionMismatch { .. })
    ));
    assert!(matches!(
        star_product(&m, &kd, 2, 1),
        Err(LtiError::DimensionMismatch { .. })
    ));
}

#[test]
fn ill_posed_names_only_the_loop() {
    // An ill-posed loop u = r + y, y = u, next to a well-posed path r → q.
    let g = StateSpace::static_gain(Mat::identity(1, 1))
        .unwrap()
        .with_inputs(["u"])
        .unwrap()
        .with_outputs(["y"])
        .unwrap();
    let h = first_order(1.0, 1.0, 0.5)
        .with_inputs(["r"])
        .unwrap()
        .with_outputs(["q"])
        .unwrap();
    let e = Sum::new("u", &[("r", 1.0), ("y", 1.0), ("q", 0.0)]);
    match connect(&[h, g], &[e], &["r"], &["y", "q"]) {
        Err(LtiError::IllPosed {
            mut signals,
            detail,
        }) => {
            signals.sort();
            assert_eq!(signals, strings(&["u", "y"]), "{detail}");
        }
        other => panic!("expected IllPosed, got {other:?}"),
    }
}

#[test]
fn well_posedness_is_judged_on_i_minus_d2_d1() {
    // D₁ = 2²⁷ with D₂ = 0 is perfectly well posed although [I −D₁; −D₂ I] has condition
    // number 2⁵⁴; D₁ = 2²⁷, D₂ = 2⁻²⁷ (positive feedback) has I − D₁D₂ = 0 exactly.
    let big = 2f64.powi(27);
    let g = first_order(1.0, 1.0, big)
        .with_inputs(["u"])
        .unwrap()
        .with_outputs(["y"])
        .unwrap();
    let zero = StateSpace::static_gain(Mat::zeros(1, 1)).unwrap();
    let t = feedback(&g, &zero, FeedbackSign::Negative).unwrap();
    assert!(max_diff(&t, &g) < 1e-15);
    let tiny = StateSpace::static_gain(Mat::from_fn(1, 1, |_, _| big.recip())).unwrap();
    assert!(matches!(
        feedback(&g, &tiny, FeedbackSign::Positive),
        Err(LtiError::IllPosed { .. })
    ));
    let t = feedback(&g, &tiny, FeedbackSign::Negative).unwrap();
    let s = c64::new(0.0, 2.0);
    let gv = g.eval(s).unwrap()[(0, 0)];
    let want = gv / (c64::new(1.0, 0.0) + gv * big.recip());
    assert!((t.eval(s).unwrap()[(0, 0)] - want).norm() < 1e-12 * want.norm());
}
