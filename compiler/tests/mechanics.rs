//! The multibody assembly against closed forms (compound pendulum, double pendulum,
//! bi-filar torsion) and against the FIREBall reference modes of
//! `tests/data/fireball-parameters.json` (nominal, ballast 0 and 500 kg).

use serde_json::Value;
use skychain_compiler::mechanics::assembly::assemble;
use skychain_compiler::mechanics::chain::{
    Axis, Buoyancy, Chain, Element, ElementKind, Joint, PointRef,
};
use skychain_compiler::mechanics::modes::{ModeKind, modes};

mod common;
use common::frequencies;

const G: f64 = 9.81;

fn diag(x: f64, y: f64, z: f64) -> [[f64; 3]; 3] {
    [[x, 0.0, 0.0], [0.0, y, 0.0], [0.0, 0.0, z]]
}

fn rigid(
    name: &str,
    mass: f64,
    inertia: [[f64; 3]; 3],
    cog_z: f64,
    points: &[(&str, f64)],
) -> Element<f64> {
    Element {
        name: name.into(),
        kind: ElementKind::Rigid,
        mass,
        inertia,
        cog: [0.0, 0.0, cog_z],
        points: points
            .iter()
            .map(|(n, z)| ((*n).to_string(), [0.0, 0.0, *z]))
            .collect(),
        buoyancy: None,
        added_mass: None,
        damping: None,
    }
}

fn joint(
    name: &str,
    parent: usize,
    point: Option<usize>,
    child: usize,
    axes: &[Axis],
    damping: f64,
) -> Joint<f64> {
    Joint {
        name: name.into(),
        at: PointRef {
            element: parent,
            point,
        },
        child,
        axes: axes.to_vec(),
        damping: vec![damping; axes.len()],
        stiffness: vec![0.0; axes.len()],
    }
}

fn fixed_chain(elements: Vec<Element<f64>>, joints: Vec<Joint<f64>>) -> Chain<f64> {
    Chain {
        gravity: G,
        fixed_root: true,
        elements,
        joints,
        loads: Vec::new(),
        outputs: Vec::new(),
    }
}

#[test]
fn compound_pendulum() {
    // ω² = m g l / (J_G + m l²) in each plane.
    let (m, l) = (12.0, 1.7);
    let (jx, jy) = (3.0, 5.0);
    let chain = fixed_chain(
        vec![
            rigid("ground", 1.0, diag(1.0, 1.0, 1.0), 0.0, &[("pivot", 0.0)]),
            rigid("bob", m, diag(jx, jy, 1.0), -l, &[]),
        ],
        vec![joint("J", 0, Some(0), 1, &[Axis::X, Axis::Y], 0.0)],
    );
    let model = assemble(&chain).unwrap();
    let wx = frequencies(&model, &[".rx"]);
    let wy = frequencies(&model, &[".ry"]);
    let expect = |j: f64| (m * G * l / (j + m * l * l)).sqrt();
    assert!((wx[0] / expect(jx) - 1.0).abs() < 1e-12, "{wx:?}");
    assert!((wy[0] / expect(jy) - 1.0).abs() < 1e-12, "{wy:?}");
}

#[test]
fn double_pendulum_of_point_masses() {
    // Planar double pendulum, absolute angles: M = [[(m1+m2) l1², m2 l1 l2], [m2 l1 l2, m2 l2²]],
    // K = diag((m1+m2) g l1, m2 g l2); ω² are the roots of det(K − ω² M) = 0.
    let (m1, m2, l1, l2) = (3.0, 2.0, 1.5, 0.8);
    let chain = fixed_chain(
        vec![
            rigid("ground", 1.0, diag(1.0, 1.0, 1.0), 0.0, &[("pivot", 0.0)]),
            rigid("upper", m1, diag(0.0, 0.0, 0.0), -l1, &[("hinge", -l1)]),
            rigid("lower", m2, diag(0.0, 0.0, 0.0), -l1 - l2, &[]),
        ],
        vec![
            joint("J1", 0, Some(0), 1, &[Axis::Y], 0.0),
            joint("J2", 1, Some(0), 2, &[Axis::Y], 0.0),
        ],
    );
    let model = assemble(&chain).unwrap();
    let w = frequencies(&model, &[".ry"]);
    let (a11, a12, a22) = ((m1 + m2) * l1 * l1, m2 * l1 * l2, m2 * l2 * l2);
    let (k1, k2) = ((m1 + m2) * G * l1, m2 * G * l2);
    // det: (k1 − x a11)(k2 − x a22) − x² a12² = 0
    let (qa, qb, qc) = (a11 * a22 - a12 * a12, -(k1 * a22 + k2 * a11), k1 * k2);
    let disc = (qb * qb - 4.0 * qa * qc).sqrt();
    let mut x = [(-qb - disc) / (2.0 * qa), (-qb + disc) / (2.0 * qa)];
    x.sort_by(f64::total_cmp);
    for (wi, xi) in w.iter().zip(x) {
        assert!((wi / xi.sqrt() - 1.0).abs() < 1e-12, "{w:?} vs {x:?}");
    }
}

#[test]
fn bifilar_torsion_mode() {
    // A disk of yaw inertia J on a bi-filar (a, b, h, mass m_s) hung from the ground:
    // ω² = W a b / (h J) with W = g (m_disk + m_s / 2).
    let (a, b, h, ms, md, jz) = (0.6, 0.3, 7.0, 15.0, 200.0, 40.0);
    let mut bif = rigid(
        "S",
        ms,
        diag(60.0, 60.0, 3.0),
        -h / 2.0,
        &[("top", 0.0), ("bottom", -h)],
    );
    bif.kind = ElementKind::Bifilar {
        top: 0,
        bottom: 1,
        top_radius: a,
        bottom_radius: b,
        length: h,
        twist_damping: 0.0,
    };
    let chain = fixed_chain(
        vec![
            rigid("ground", 1.0, diag(1.0, 1.0, 1.0), 0.0, &[("hook", 0.0)]),
            bif,
            rigid("disk", md, diag(50.0, 50.0, jz), -h - 0.5, &[]),
        ],
        vec![
            joint("J1", 0, Some(0), 1, &[Axis::X, Axis::Y], 0.0),
            joint("J2", 1, Some(1), 2, &[Axis::X, Axis::Y], 0.0),
        ],
    );
    let model = assemble(&chain).unwrap();
    let w = frequencies(&model, &[".twist"]);
    let expect = (G * (md + ms / 2.0) * a * b / (h * jz)).sqrt();
    assert!((w[0] / expect - 1.0).abs() < 1e-12, "{w:?} vs {expect}");
}

/// Gondola totals for a ballast case: (mass, CoG z, Jxx, Jyy, Jzz).
type Gondola = (f64, f64, f64, f64, f64);

/// The FIREBall chain of the reference parameter file, with the gondola totals given.
pub fn fireball(data: &Value, gondola: Gondola) -> Chain<f64> {
    let f = |v: &Value| v.as_f64().unwrap();
    let v3 = |v: &Value| [f(&v[0]), f(&v[1]), f(&v[2])];
    let bodies = data["derived_nominal"]["bodies"].as_array().unwrap();
    let mut elements = Vec::new();
    let mut port_of = std::collections::HashMap::new(); // port name → (element, point)
    for b in bodies {
        let name = b["name"].as_str().unwrap();
        let j = v3(&b["inertia_about_cog_kg_m2"]);
        let mut el = rigid(
            name,
            f(&b["mass_kg"]),
            diag(j[0], j[1], j[2]),
            v3(&b["cog_m"])[2],
            &[],
        );
        for key in ["upper_port", "lower_port"] {
            if let Some(port) = b.get(key).and_then(Value::as_str) {
                port_of.insert((port.to_string(), key), (elements.len(), el.points.len()));
                el.points
                    .push((port.to_string(), v3(&b[format!("{key}_m")])));
            }
        }
        if let Some(bf) = b.get("bifilar") {
            el.kind = ElementKind::Bifilar {
                top: 0,
                bottom: 1,
                top_radius: f(&bf["a_m"]),
                bottom_radius: f(&bf["b_m"]),
                length: f(&bf["h_m"]),
                twist_damping: 1.0,
            };
        }
        if name == "B5" {
            el.mass = gondola.0;
            el.cog = [0.0, 0.0, gondola.1];
            el.inertia = diag(gondola.2, gondola.3, gondola.4);
        }
        elements.push(el);
    }
    // The balloon: buoyancy = g × total mass at the CoB, added mass 0.5 × total mass there.
    let total: f64 = elements.iter().map(|e| e.mass).sum();
    let b1 = &bodies[0];
    elements[0].buoyancy = Some(Buoyancy {
        force: G * total,
        centre: v3(&b1["cob_m"]),
    });
    elements[0].added_mass = Some(0.5 * total);
    let rot = data["parameters"]["balloon_rot_damping"]["value"]
        .as_f64()
        .unwrap();
    let yaw = data["parameters"]["balloon_yaw_damping"]["value"]
        .as_f64()
        .unwrap();
    elements[0].damping = Some(diag(rot, rot, yaw));
    let joints = data["derived_nominal"]["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| {
            let parent = j["parent"].as_str().unwrap();
            let child = j["child"].as_str().unwrap();
            let point = j["point"].as_str().unwrap().to_string();
            let (pe, pp) = port_of[&(point, "lower_port")];
            assert_eq!(elements[pe].name, parent);
            let ce = elements.iter().position(|e| e.name == child).unwrap();
            let mut axes = Vec::new();
            let mut damping = Vec::new();
            for d in j["dofs"].as_array().unwrap() {
                if d["type"].as_str().unwrap().starts_with("twist") {
                    continue; // the bi-filar's own twist coordinate
                }
                axes.push(match d["axis"].as_str().unwrap() {
                    "x" => Axis::X,
                    "y" => Axis::Y,
                    _ => Axis::Z,
                });
                damping.push(f(&d["damping_N_m_s_per_rad"]));
            }
            Joint {
                name: j["name"].as_str().unwrap().into(),
                at: PointRef {
                    element: pe,
                    point: Some(pp),
                },
                child: ce,
                stiffness: vec![0.0; axes.len()],
                axes,
                damping,
            }
        })
        .collect();
    Chain {
        gravity: G,
        fixed_root: false,
        elements,
        joints,
        loads: Vec::new(),
        outputs: Vec::new(),
    }
}

fn reference() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/fireball-parameters.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn fireball_pendulum_modes_match_the_reference() {
    let data = reference();
    for (case, key) in [
        ("nominal", "250"),
        ("ballast_0", "0"),
        ("ballast_500", "500"),
    ] {
        let g = &data["results"]["gondola_totals_by_ballast"][key];
        let f = |k: &str| g[k].as_f64().unwrap();
        let chain = fireball(
            &data,
            (f("mass_kg"), f("cog_z_m"), f("Jxx"), f("Jyy"), f("Jzz")),
        );
        let model = assemble(&chain).unwrap();
        for (plane, suffixes) in [
            ("pendulum_xz", [".tx", ".ry"]),
            ("pendulum_yz", [".ty", ".rx"]),
        ] {
            let ours = frequencies(&model, &suffixes);
            // The horizontal translation of the whole system is a zero mode.
            assert!(ours[0] < 1e-6, "{case} {plane}: {ours:?}");
            let theirs: Vec<f64> = data["results"][case][plane]["frequencies_rad_s"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            assert_eq!(ours.len() - 1, theirs.len(), "{case} {plane}");
            for (a, b) in ours[1..].iter().zip(&theirs) {
                assert!(
                    (a / b - 1.0).abs() < 1e-8,
                    "{case} {plane}: {a} vs {b}\n{ours:?}\n{theirs:?}"
                );
            }
        }
    }
}

#[test]
fn fireball_damped_modes_and_labels() {
    let data = reference();
    let g = &data["results"]["gondola_totals_by_ballast"]["250"];
    let f = |k: &str| g[k].as_f64().unwrap();
    let chain = fireball(
        &data,
        (f("mass_kg"), f("cog_z_m"), f("Jxx"), f("Jyy"), f("Jzz")),
    );
    let model = assemble(&chain).unwrap();
    let all = modes(&model).unwrap();
    let reference = &data["results"]["nominal"]["pendulum_xz"];
    let zetas: Vec<f64> = reference["damping_ratios"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let omegas: Vec<f64> = reference["damped_natural_frequencies_rad_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let ours: Vec<_> = all
        .iter()
        .filter(|m| m.kind == ModeKind::PendulumY && m.eigenvalue.im > 0.0)
        .collect();
    for (k, (z, w)) in zetas.iter().zip(&omegas).enumerate() {
        let m = ours[k];
        assert!(
            (m.zeta / z - 1.0).abs() < 1e-6,
            "mode {k}: ζ {} vs {z}",
            m.zeta
        );
        assert!(
            (m.omega / w - 1.0).abs() < 1e-6 || (m.eigenvalue.im / w - 1.0).abs() < 1e-6,
            "mode {k}: ω {} vs {w}",
            m.omega
        );
    }
    // Both pendulum planes, the torsion and the free motions are all there.
    for kind in [
        ModeKind::PendulumX,
        ModeKind::PendulumY,
        ModeKind::Torsion,
        ModeKind::RigidBody,
    ] {
        assert!(all.iter().any(|m| m.kind == kind), "no {kind:?} mode");
    }
}
