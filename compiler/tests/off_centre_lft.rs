//! An uncertain mass whose nominal is not the middle of its range (issue 7), in a
//! centre-of-gravity quotient: its δ map is bilinear, `m = (p₀ + b δ)/(1 + c δ)`
//! (`δ = −1, 0, 1` at the lower bound, the nominal, the upper bound). The LFT must be
//! exact over the whole box and as small as the same model's with the range centred
//! (it used to grow without bound: minutes and gigabytes for `models/ldb.chain`).

use std::path::Path;

use faer::c64;
use skychain_compiler::lft_model::{LftModel, realize};
use skychain_compiler::lower::Mechanics;
use skychain_dsl::ir::Module;
use skychain_dsl::source::{FsLoader, MemoryLoader};

/// A gondola (dry mass + ballast) on a two-axis pivot under a fixed hook: the ballast
/// enters the mass, the CoG quotient `(m_d z_d + m_b z_b)/(m_d + m_b)` and the inertia
/// about the CoG. `BALLAST` is replaced by the parameter's declaration.
const GONDOLA: &str = "model gondola \"gondola and ballast on a pivot\"
gravity = 9.81 m/s^2
param dry = 2100 kg ± 5%
param cz = -1.9 m ± 0.15 m
BALLAST
param bz = -3.0 m
let gm = dry + ballast_mass
let gc = (dry * cz + ballast_mass * bz) / gm
let gI = 4200 kg*m^2 + dry * (cz - gc)^2 + ballast_mass * (bz - gc)^2
body ground {
    dynamics = fixed
    mass = 1 kg
    inertia = diag(1, 1, 1) kg*m^2
    point hook = [0, 0, 0] m
}
body gondola {
    mass = gm
    inertia = diag(gI, gI, 2600 kg*m^2)
    cog = [0, 0, gc]
    point pivot = [0, 0, 0] m
}
joint pivot {
    from = ground.hook
    to = gondola.pivot
    axes = [x, y]
    damping = 450 N*m*s/rad
}
input u[2]
load T = torque(pivot, [x, y])
connect u -> T
output theta = angle(gondola)
";

fn module(path: &Path, text: String) -> Module {
    let out = if path.exists() {
        skychain_dsl::check_source(path, text, &FsLoader)
    } else {
        skychain_dsl::check_source(path, text, &MemoryLoader::default())
    };
    assert!(!out.has_errors(), "{}", out.render());
    out.module.unwrap()
}

fn gondola(ballast: &str) -> Module {
    module(
        Path::new("gondola.chain"),
        GONDOLA.replace("BALLAST", ballast),
    )
}

/// `models/ldb.chain` with its ballast declaration replaced.
fn ldb(ballast: &str) -> Module {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/ldb.chain");
    let text = std::fs::read_to_string(&path).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("param ballast_mass"))
        .expect("ldb.chain declares ballast_mass");
    module(&path, text.replace(line, ballast))
}

fn lft(mech: &Mechanics<'_>) -> LftModel {
    realize(&mech.symbolic, mech.parameters.uncertain.clone()).unwrap()
}

/// Largest relative difference of the frequency responses of the LFT closed at `delta`
/// and of the model assembled directly in plain numbers at the physical values
/// `to_physical(δ)` (no LFT involved), over 30 frequencies from 1e-3 to 1e2 rad/s.
fn mismatch(mech: &Mechanics<'_>, lft: &LftModel, delta: &[f64]) -> f64 {
    let values: Vec<f64> = lft
        .system
        .parameters()
        .iter()
        .zip(delta)
        .map(|(p, &d)| p.to_physical(d))
        .collect();
    let direct = mech.numeric(&values).unwrap().to_state_space().unwrap();
    let closed = lft.system.at_delta(delta).unwrap();
    let mut worst = 0.0f64;
    for i in 0..30 {
        let s = c64::new(0.0, 10f64.powf(-3.0 + 5.0 * f64::from(i) / 29.0));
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
    worst
}

/// The corners of the box, the nominal, and a few interior points (deterministic).
fn points(n: usize) -> Vec<Vec<f64>> {
    let mut out = vec![vec![0.0; n], vec![-1.0; n], vec![1.0; n]];
    out.push(
        (0..n)
            .map(|k| if k % 2 == 0 { -1.0 } else { 1.0 })
            .collect(),
    );
    out.push(
        (0..n)
            .map(|k| if k % 2 == 0 { 1.0 } else { -1.0 })
            .collect(),
    );
    for t in [0.37, -0.81] {
        out.push((0..n).map(|k| (t * (1.0 + k as f64)).sin()).collect());
    }
    out
}

#[test]
fn off_centre_mass_in_a_cog_quotient_is_exact_and_as_small_as_centred() {
    let off = gondola("param ballast_mass = 400 kg in [0, 600] kg");
    let mid = gondola("param ballast_mass in [0, 600] kg");
    let (m_off, m_mid) = (Mechanics::new(&off).unwrap(), Mechanics::new(&mid).unwrap());
    let (l_off, l_mid) = (lft(&m_off), lft(&m_mid));
    // The δ map of the off-centre form: −1, 0, +1 at 0, 400, 600 kg.
    let b = m_off.parameters.index("ballast_mass").unwrap();
    let p = &l_off.system.parameters()[b];
    for (d, v) in [(-1.0, 0.0), (0.0, 400.0), (1.0, 600.0)] {
        assert!((p.to_physical(d) - v).abs() < 1e-9, "δ = {d}");
    }
    // Same Δ, parameter by parameter.
    assert_eq!(l_off.system.repetitions(), l_mid.system.repetitions());
    for (mech, l) in [(&m_off, &l_off), (&m_mid, &l_mid)] {
        for d in points(l.system.parameters().len()) {
            let e = mismatch(mech, l, &d);
            assert!(e < 1e-9, "δ = {d:?}: {e:e}");
        }
    }
}

#[test]
fn off_centre_ballast_of_the_ldb_mission_realises_like_the_centred_one() {
    let off = ldb("param ballast_mass = 400 kg in [0, 600] kg");
    let mid = ldb("param ballast_mass in [0, 600] kg");
    let (m_off, m_mid) = (Mechanics::new(&off).unwrap(), Mechanics::new(&mid).unwrap());
    let (l_off, l_mid) = (lft(&m_off), lft(&m_mid));
    let (r_off, r_mid) = (l_off.system.repetitions(), l_mid.system.repetitions());
    let (t_off, t_mid): (usize, usize) = (r_off.iter().sum(), r_mid.iter().sum());
    eprintln!("Δ size: off-centre {t_off} {r_off:?}, centred {t_mid} {r_mid:?}");
    // The off-centre form is realised from the centred model's matrices: the same Δ,
    // parameter by parameter (it used to run for minutes and take gigabytes).
    assert_eq!(r_off, r_mid, "off-centre {t_off} vs centred {t_mid}");
    for d in points(r_off.len()) {
        let e = mismatch(&m_off, &l_off, &d);
        assert!(e < 1e-9, "δ = {d:?}: {e:e}");
    }
}
