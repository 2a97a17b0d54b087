//! An independent Lagrangian model of the FIREBall chain's pendulum dynamics in the x–z
//! plane, written from scratch here (small angles, absolute tilt angles, floating buoyant
//! balloon), against the multibody assembly of the compiler: the natural frequencies agree
//! to relative 1e-8 at nominal and at ballast 0 and 500 kg.
//!
//! Model. Coordinates: the balloon's horizontal position `x_b` (of the R0 origin, fixed to
//! the balloon) and the absolute tilts `φ_k` about y of the balloon and of every link below
//! it. Each link `k` hangs from its pivot at height `z_k`; the next link's pivot is at
//! `z_{k+1}`, `d_k = z_k − z_{k+1}`. A point X of link `e` at height `z_X`:
//!   x_X = x_b − Σ_{k<e} d_k φ_k − (z_e − z_X) φ_e,
//!   z_X = z_X⁰ + ½ Σ_{k<e} d_k φ_k² + ½ (z_e − z_X) φ_e²          (second order).
//! T = ½ Σ m |ẋ_G|² + ½ Σ J_yy φ̇² + ½ m_a ẋ_CB², V = g Σ m z_G − B z_CB, B = g Σ m.
//! So K is diagonal and M = Σ m a aᵀ + diag(J) with `a` the coefficients of x_X.

use faer::Mat;
use serde_json::Value;
use skychain_compiler::mechanics::assembly::assemble;

mod common;
use common::{UNCERTAIN, fireball, frequencies, reference, undamped};

/// One rigid link of the planar chain: pivot height, next pivot height, and its masses
/// (mass, CoG height, J_yy about the CoG).
struct Link {
    z_top: f64,
    z_next: f64,
    masses: Vec<(f64, f64, f64)>,
}

fn planar_chain(data: &Value, ballast: f64) -> (Vec<Link>, f64, f64, f64) {
    let f = |k: &str| data["parameters"][k]["value"].as_f64().unwrap();
    let mut links = Vec::new();
    // Balloon: pivot = R0 origin; the next pivot is the base fitting.
    let mut z = f("balloon_base_z");
    links.push(Link {
        z_top: 0.0,
        z_next: z,
        masses: vec![(f("balloon_mass"), f("balloon_cog_z"), f("balloon_Jyy"))],
    });
    let h = f("parachute_length") / 4.0;
    let r = f("parachute_radius");
    for fr in data["parameters"]["parachute_mass_fractions"]["value"]
        .as_array()
        .unwrap()
    {
        let m = f("parachute_mass") * fr.as_f64().unwrap();
        links.push(Link {
            z_top: z,
            z_next: z - h,
            masses: vec![(m, z - h / 2.0, m * (h * h / 12.0 + r * r / 2.0))],
        });
        z -= h;
    }
    let mut rigid = |name: &str, len: f64, jyy: f64, z: &mut f64| {
        let m = f(&format!("{name}_mass"));
        links.push(Link {
            z_top: *z,
            z_next: *z - len,
            masses: vec![(m, *z - len / 2.0, jyy)],
        });
        *z -= len;
    };
    rigid("B2", f("B2_length"), f("B2_Jyy"), &mut z);
    let (hl, a) = (f("ladder_length"), f("ladder_half_width"));
    rigid(
        "ladder",
        hl,
        f("ladder_mass") * (hl * hl / 12.0 + a * a),
        &mut z,
    );
    rigid("B3", f("B3_length"), f("B3_Jyy"), &mut z);
    let (hc, at, ab) = (
        f("cables_length"),
        f("cables_top_radius"),
        f("cables_bottom_radius"),
    );
    rigid(
        "cables",
        hc,
        f("cables_mass") * (hc * hc / 12.0 + (at * at + at * ab + ab * ab) / 6.0),
        &mut z,
    );
    rigid("B4", f("B4_length"), f("B4_Jyy"), &mut z);
    links.push(Link {
        z_top: z,
        z_next: z,
        masses: vec![
            (
                f("gondola_dry_mass"),
                z + f("gondola_cog_z"),
                f("gondola_Jyy"),
            ),
            (ballast, z + f("ballast_z"), 0.0),
        ],
    });
    let total: f64 = links
        .iter()
        .flat_map(|l| l.masses.iter().map(|m| m.0))
        .sum();
    (links, total, f("balloon_cob_z"), f("g"))
}

/// Natural frequencies of the planar Lagrangian model (ascending, zero mode included).
fn lagrangian_frequencies(data: &Value, ballast: f64) -> Vec<f64> {
    let (links, total, z_cb, g) = planar_chain(data, ballast);
    let n = links.len() + 1; // x_b, φ_0 … φ_{N−1}
    let mut m = Mat::<f64>::zeros(n, n);
    let mut k = Mat::<f64>::zeros(n, n);
    // Coefficients a of x_X for a point of link e at height z.
    let coeffs = |e: usize, z: f64| -> Vec<f64> {
        let mut a = vec![0.0; n];
        a[0] = 1.0;
        for (j, l) in links.iter().enumerate().take(e) {
            a[1 + j] = -(l.z_top - l.z_next);
        }
        a[1 + e] = -(links[e].z_top - z);
        a
    };
    let add_mass = |m: &mut Mat<f64>, mass: f64, a: &[f64]| {
        for i in 0..n {
            for j in 0..n {
                m[(i, j)] += mass * a[i] * a[j];
            }
        }
    };
    for (e, l) in links.iter().enumerate() {
        for &(mass, zg, jyy) in &l.masses {
            add_mass(&mut m, mass, &coeffs(e, zg));
            m[(1 + e, 1 + e)] += jyy;
            // V = g m z_G: ½ g m d_j φ_j² for the links above, ½ g m (z_e − z_G) φ_e².
            for (j, lj) in links.iter().enumerate().take(e) {
                k[(1 + j, 1 + j)] += g * mass * (lj.z_top - lj.z_next);
            }
            k[(1 + e, 1 + e)] += g * mass * (l.z_top - zg);
        }
    }
    // Added mass at the CoB (inertia only) and buoyancy B = g × total mass there.
    let added = data["parameters"]["added_mass_coefficient"]["value"]
        .as_f64()
        .unwrap()
        * total;
    add_mass(&mut m, added, &coeffs(0, z_cb));
    k[(1, 1)] -= g * total * (links[0].z_top - z_cb);
    undamped(&m, &k)
}

fn compiled_frequencies(data: &Value, ballast: f64) -> Vec<f64> {
    let get = |k: &str| {
        if k == "ballast_mass" {
            ballast
        } else {
            data["parameters"][k]["value"].as_f64().unwrap()
        }
    };
    assert!(UNCERTAIN.contains(&"ballast_mass"));
    let model = assemble(&fireball::<f64>(data, &get)).unwrap();
    frequencies(&model, &[".tx", ".ry"])
}

#[test]
fn multibody_matches_the_independent_lagrangian_model() {
    let data = reference();
    for ballast in [250.0, 0.0, 500.0] {
        let ours = compiled_frequencies(&data, ballast);
        let theirs = lagrangian_frequencies(&data, ballast);
        assert_eq!(ours.len(), theirs.len(), "ballast {ballast}");
        assert!(
            ours[0] < 1e-6 && theirs[0] < 1e-6,
            "free drift: {ours:?} {theirs:?}"
        );
        for (a, b) in ours[1..].iter().zip(&theirs[1..]) {
            assert!(
                (a / b - 1.0).abs() < 1e-8,
                "ballast {ballast}: {a} vs {b}\n{ours:?}\n{theirs:?}"
            );
        }
        if ballast == 250.0 {
            // The published first four pendulum modes, within 1 %.
            for (w, target) in ours[1..5].iter().zip([0.27, 0.76, 2.5, 3.5]) {
                assert!((w / target - 1.0).abs() < 0.01, "{w} vs {target}");
            }
        }
    }
}
