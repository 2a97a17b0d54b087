//! The FIREBall chain of `tests/data/fireball-parameters.json`, built in the mechanics'
//! data structures for the tests (the `.chain` file builds the same through the compiler).

#![allow(dead_code)]

use faer::Mat;
use serde_json::Value;
use skychain_compiler::mechanics::Scalar;
use skychain_compiler::mechanics::assembly::{SecondOrderModel, assemble};
use skychain_compiler::mechanics::chain::{
    Axis, Buoyancy, Chain, Element, ElementKind, Joint, Load, Measure, Measured, Output, PointRef,
};
use skychain_compiler::symbolic::{ParamMap, Rational};
use skychain_runtime::StateSpace;
use skychain_runtime::uncertain::UncertainParameter;

pub fn reference() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/fireball-parameters.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn c<S: Scalar>(x: f64) -> S {
    S::constant(x)
}

fn diag<S: Scalar>(x: S, y: S, z: S) -> [[S; 3]; 3] {
    [
        [x, c(0.0), c(0.0)],
        [c(0.0), y, c(0.0)],
        [c(0.0), c(0.0), z],
    ]
}

fn on_axis<S: Scalar>(z: S) -> [S; 3] {
    [c(0.0), c(0.0), z]
}

#[allow(clippy::too_many_arguments)]
fn element<S: Scalar>(
    name: &str,
    kind: ElementKind<S>,
    mass: S,
    inertia: [[S; 3]; 3],
    cog_z: S,
    top: f64,
    bottom: Option<f64>,
) -> Element<S> {
    let mut points = vec![("top".to_string(), on_axis(c(top)))];
    if let Some(b) = bottom {
        points.push(("bottom".to_string(), on_axis(c(b))));
    }
    Element {
        name: name.into(),
        kind,
        mass,
        inertia,
        cog: on_axis(cog_z),
        points,
        buoyancy: None,
        added_mass: None,
        damping: None,
    }
}

/// The FIREBall chain of `fireball-parameters.md`; `p(name)` gives each parameter of the
/// JSON file (a number, or a rational function of δ for the uncertain ones).
/// The chain in exact rational functions of δ: each uncertain parameter of [`UNCERTAIN`]
/// through its δ map (`params`, in that order), the others at their values.
pub fn symbolic_fireball(data: &Value, params: &[UncertainParameter]) -> Chain<Rational> {
    let maps: Vec<ParamMap> = params
        .iter()
        .enumerate()
        .map(|(i, p)| ParamMap::new(i, p.nominal, p.lower, p.upper, false).unwrap())
        .collect();
    let symbolic = |k: &str| -> Rational {
        match UNCERTAIN.iter().position(|u| *u == k) {
            Some(i) => maps[i].value().unwrap(),
            None => Rational::from(data["parameters"][k]["value"].as_f64().unwrap()),
        }
    };
    fireball::<Rational>(data, &symbolic)
}

pub fn fireball<S: Scalar>(data: &Value, p: &dyn Fn(&str) -> S) -> Chain<S> {
    let f = |k: &str| data["parameters"][k]["value"].as_f64().unwrap();
    let g = f("g");
    let mut elements: Vec<Element<S>> = Vec::new();
    let mut z = f("balloon_base_z");
    // Balloon: reference point at the R0 origin; P1 at the base fitting.
    let mut balloon = element(
        "B1",
        ElementKind::Rigid,
        p("balloon_mass"),
        diag(p("balloon_Jxx"), p("balloon_Jyy"), p("balloon_Jzz")),
        p("balloon_cog_z"),
        z,
        None,
    );
    balloon
        .points
        .push(("cop".into(), on_axis(p("balloon_cop_z"))));
    let (rot, yaw) = (f("balloon_rot_damping"), f("balloon_yaw_damping"));
    balloon.damping = Some(diag(c(rot), c(rot), c(yaw)));
    elements.push(balloon);
    // Parachute S1..S4.
    let h = f("parachute_length") / 4.0;
    let fractions = data["parameters"]["parachute_mass_fractions"]["value"]
        .as_array()
        .unwrap()
        .clone();
    let r = p("parachute_radius");
    for (i, fr) in fractions.iter().enumerate() {
        let m = f("parachute_mass") * fr.as_f64().unwrap();
        let r2 = r.times(&r);
        let jxx = r2.scaled(0.5 * m).plus(&c(m * h * h / 12.0));
        let jzz = r2.scaled(m);
        let kind = ElementKind::Bifilar {
            top: 0,
            bottom: 1,
            top_radius: r.clone(),
            bottom_radius: r.clone(),
            length: c(h),
            twist_damping: c(f("twist_damping")),
        };
        elements.push(element(
            &format!("S{}", i + 1),
            kind,
            c(m),
            diag(jxx.clone(), jxx, jzz),
            c(z - h / 2.0),
            z,
            Some(z - h),
        ));
        z -= h;
    }
    let rigid = |name: &str, mass: S, len: f64, z: f64| {
        let j = |a: &str| c::<S>(f(&format!("{name}_J{a}")));
        element(
            name,
            ElementKind::Rigid,
            mass,
            diag(j("xx"), j("yy"), j("zz")),
            c(z - len / 2.0),
            z,
            Some(z - len),
        )
    };
    elements.push(rigid("B2", p("B2_mass"), f("B2_length"), z));
    z -= f("B2_length");
    // Ladder S5.
    let (hl, ml, a) = (f("ladder_length"), f("ladder_mass"), f("ladder_half_width"));
    let kind = ElementKind::Bifilar {
        top: 0,
        bottom: 1,
        top_radius: c(a),
        bottom_radius: c(a),
        length: c(hl),
        twist_damping: c(f("twist_damping")),
    };
    elements.push(element(
        "S5",
        kind,
        c(ml),
        diag(
            c(ml * hl * hl / 12.0),
            c(ml * (hl * hl / 12.0 + a * a)),
            c(ml * a * a),
        ),
        c(z - hl / 2.0),
        z,
        Some(z - hl),
    ));
    z -= hl;
    elements.push(rigid("B3", c(f("B3_mass")), f("B3_length"), z));
    z -= f("B3_length");
    // Cable set S6.
    let (hc, mc, at, ab) = (
        f("cables_length"),
        f("cables_mass"),
        f("cables_top_radius"),
        f("cables_bottom_radius"),
    );
    let rbar2 = (at * at + at * ab + ab * ab) / 3.0;
    let kind = ElementKind::Bifilar {
        top: 0,
        bottom: 1,
        top_radius: c(at),
        bottom_radius: c(ab),
        length: c(hc),
        twist_damping: c(f("twist_damping")),
    };
    let jc = mc * (hc * hc / 12.0 + rbar2 / 2.0);
    elements.push(element(
        "S6",
        kind,
        c(mc),
        diag(c(jc), c(jc), c(mc * rbar2)),
        c(z - hc / 2.0),
        z,
        Some(z - hc),
    ));
    z -= hc;
    elements.push(rigid("B4", c(f("B4_mass")), f("B4_length"), z));
    z -= f("B4_length");
    // Gondola (dry) and the ballast, a point mass fixed to it.
    let mut gondola = element(
        "B5",
        ElementKind::Rigid,
        p("gondola_dry_mass"),
        diag(p("gondola_Jxx"), p("gondola_Jyy"), p("gondola_Jzz")),
        p("gondola_cog_z").plus(&c(z)),
        z,
        None,
    );
    gondola
        .points
        .push(("hopper".into(), on_axis(c(z + f("ballast_z")))));
    elements.push(gondola);
    elements.push(element(
        "ballast",
        ElementKind::Rigid,
        p("ballast_mass"),
        diag(c(0.0), c(0.0), c(0.0)),
        c(z + f("ballast_z")),
        z + f("ballast_z"),
        None,
    ));
    // Buoyancy = total weight at the CoB; added mass = half the total mass there.
    let total = elements
        .iter()
        .fold(c::<S>(0.0), |acc, e| acc.plus(&e.mass));
    elements[0].buoyancy = Some(Buoyancy {
        force: total.scaled(g),
        centre: on_axis(p("balloon_cob_z")),
    });
    elements[0].added_mass = Some(total.scaled(f("added_mass_coefficient")));
    // Joints: each element hangs from the bottom port of the previous one.
    let (dj, dp, dz) = (
        f("chain_joint_damping"),
        f("pivot_joint_damping"),
        f("pivot_yaw_damping"),
    );
    let mut joints = Vec::new();
    for child in 1..=10 {
        let parent = child - 1;
        let port = if parent == 0 { 0 } else { 1 };
        let (axes, damping) = if child == 10 {
            (vec![Axis::X, Axis::Y, Axis::Z], vec![c(dp), c(dp), c(dz)])
        } else {
            (vec![Axis::X, Axis::Y], vec![c(dj), c(dj)])
        };
        joints.push(Joint {
            name: format!("J{child}"),
            at: PointRef {
                element: parent,
                point: Some(port),
            },
            child,
            stiffness: vec![c(0.0); axes.len()],
            axes,
            damping,
        });
    }
    joints.push(Joint {
        name: "hopper".into(),
        at: PointRef {
            element: 10,
            point: Some(1),
        },
        child: 11,
        axes: vec![],
        damping: vec![],
        stiffness: vec![],
    });
    Chain {
        gravity: c(g),
        fixed_root: false,
        elements,
        joints,
        loads: vec![
            (
                "wind".into(),
                Load::Force {
                    at: PointRef {
                        element: 0,
                        point: Some(1),
                    },
                    axes: vec![Axis::X, Axis::Y],
                },
            ),
            (
                "T_z".into(),
                Load::JointTorque {
                    joint: 9,
                    axis: Axis::Z,
                },
            ),
            (
                "wheels".into(),
                Load::Torque {
                    element: 10,
                    axes: vec![Axis::X, Axis::Y],
                },
            ),
        ],
        outputs: vec![
            Output {
                name: "theta_p".into(),
                measure: Measure::Angle,
                of: Measured::Element(10),
                axes: vec![Axis::X, Axis::Y, Axis::Z],
            },
            Output {
                name: "rate_p".into(),
                measure: Measure::Rate,
                of: Measured::Element(10),
                axes: vec![Axis::X, Axis::Y, Axis::Z],
            },
            Output {
                name: "theta_t".into(),
                measure: Measure::Angle,
                of: Measured::Element(9),
                axes: vec![Axis::Z],
            },
        ],
    }
}

pub const UNCERTAIN: [&str; 15] = [
    "gondola_Jxx",
    "gondola_Jyy",
    "gondola_Jzz",
    "gondola_dry_mass",
    "gondola_cog_z",
    "ballast_mass",
    "balloon_Jxx",
    "balloon_Jyy",
    "balloon_Jzz",
    "balloon_mass",
    "balloon_cop_z",
    "balloon_cog_z",
    "balloon_cob_z",
    "parachute_radius",
    "B2_mass",
];

pub fn parameters(data: &Value) -> Vec<UncertainParameter> {
    UNCERTAIN
        .iter()
        .map(|k| {
            let p = &data["parameters"][*k];
            let range = p["uncertainty"]["range"].as_array().unwrap();
            UncertainParameter {
                name: (*k).into(),
                unit: p["unit"].as_str().unwrap().into(),
                nominal: p["value"].as_f64().unwrap(),
                lower: range[0].as_f64().unwrap(),
                upper: range[1].as_f64().unwrap(),
                angle: false,
            }
        })
        .collect()
}

pub fn numeric_plant(data: &Value, values: &[f64]) -> StateSpace {
    let get = |k: &str| match UNCERTAIN.iter().position(|u| *u == k) {
        Some(i) => values[i],
        None => data["parameters"][k]["value"].as_f64().unwrap(),
    };
    assemble(&fireball::<f64>(data, &get))
        .unwrap()
        .to_state_space()
        .unwrap()
}

/// Undamped natural frequencies (rad/s, ascending): square roots of the eigenvalues of M⁻¹K.
pub fn undamped(m: &Mat<f64>, k: &Mat<f64>) -> Vec<f64> {
    use faer::linalg::solvers::Solve;
    let a = m.partial_piv_lu().solve(k);
    let mut w: Vec<f64> = a
        .eigenvalues()
        .unwrap()
        .iter()
        .map(|l| l.re.max(0.0).sqrt())
        .collect();
    w.sort_by(f64::total_cmp);
    w
}

/// Undamped natural frequencies of the coordinates whose names end in one of `suffixes`
/// (all coordinates when `suffixes` is empty).
pub fn frequencies(model: &SecondOrderModel<f64>, suffixes: &[&str]) -> Vec<f64> {
    let idx: Vec<usize> = (0..model.coordinates.len())
        .filter(|&i| {
            suffixes.is_empty() || suffixes.iter().any(|s| model.coordinates[i].ends_with(s))
        })
        .collect();
    let n = idx.len();
    let m = Mat::from_fn(n, n, |i, j| model.mass[idx[i]][idx[j]]);
    let k = Mat::from_fn(n, n, |i, j| model.stiffness[idx[i]][idx[j]]);
    undamped(&m, &k)
}
