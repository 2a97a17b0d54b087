//! Open-loop modes of an assembled chain: eigenvalues of its state-space model with a
//! label from where the mode shape lives (which generalised coordinates carry its
//! kinetic energy).
//!
//! For an eigenvalue `λ` with eigenvector `[v_q; λ v_q]`, the share of coordinate `i` is
//! `|v_i (M v)_i|`-like; we use the kinetic-energy density `|v_i| |(M v)_i|` normalised to 1.
//! Coordinates are grouped by name suffix: translation along y and rotation about x
//! (`.ty`, `.rx`) is the pendulum about x (y–z plane); `.tx`, `.ry` the pendulum about y
//! (x–z plane); `.rz` and `.twist` the torsion about z; `.tz` the heave. A mode with
//! `|λ|` below 1e-6 rad/s is a rigid-body mode.

use faer::{Mat, c64};

use super::assembly::SecondOrderModel;

/// What a mode mostly moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModeKind {
    /// A zero-frequency (free) motion: drift, free yaw.
    RigidBody,
    /// Rotation about x (motion in the y–z plane).
    PendulumX,
    /// Rotation about y (motion in the x–z plane).
    PendulumY,
    /// Rotation about z: twist of the train, yaw of the gondola.
    Torsion,
    /// Vertical translation.
    Heave,
}

impl ModeKind {
    /// The label printed by `skychain modes`.
    pub fn label(self) -> &'static str {
        match self {
            ModeKind::RigidBody => "rigid-body",
            ModeKind::PendulumX => "pendulum about x",
            ModeKind::PendulumY => "pendulum about y",
            ModeKind::Torsion => "torsion",
            ModeKind::Heave => "heave",
        }
    }
}

/// One mode: `λ` (rad/s), natural frequency `|λ|`, damping ratio `−Re λ/|λ|` and its kind.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    pub eigenvalue: c64,
    pub omega: f64,
    pub zeta: f64,
    pub kind: ModeKind,
}

/// Below this |λ| (rad/s) a mode is a rigid-body mode.
const RIGID_BODY_OMEGA: f64 = 1e-6;

fn group(name: &str) -> Option<ModeKind> {
    let suffix = name.rsplit('.').next()?;
    Some(match suffix {
        "ty" | "rx" => ModeKind::PendulumX,
        "tx" | "ry" => ModeKind::PendulumY,
        "rz" | "twist" => ModeKind::Torsion,
        "tz" => ModeKind::Heave,
        _ => return None,
    })
}

/// The modes of `model` (one per complex pair, with Im λ ≥ 0, and one per real eigenvalue),
/// sorted by natural frequency.
pub fn modes(model: &SecondOrderModel<f64>) -> Result<Vec<Mode>, skychain_runtime::LtiError> {
    let ss = model.to_state_space()?;
    let n = model.coordinates.len();
    let eig = ss
        .a()
        .eigen()
        .map_err(|e| skychain_runtime::LtiError::Decomposition {
            algorithm: "eigendecomposition of the chain's state matrix".into(),
            detail: format!("{e:?}"),
        })?;
    let (u, s) = (eig.U(), eig.S().column_vector());
    let mass = Mat::<c64>::from_fn(n, n, |i, j| c64::new(model.mass[i][j], 0.0));
    let mut out = Vec::new();
    for k in 0..s.nrows() {
        let lambda = s[k];
        if lambda.im < 0.0 {
            continue;
        }
        let omega = lambda.norm();
        let zeta = if omega > 0.0 {
            -lambda.re / omega
        } else {
            -1.0
        };
        let kind = if omega < RIGID_BODY_OMEGA {
            ModeKind::RigidBody
        } else {
            let v = Mat::<c64>::from_fn(n, 1, |i, _| u[(i, k)]);
            let mv = &mass * &v;
            let mut weights = [0.0f64; 5];
            for i in 0..n {
                if let Some(g) = group(&model.coordinates[i]) {
                    weights[g as usize] += v[(i, 0)].norm() * mv[(i, 0)].norm();
                }
            }
            let best = (0..5)
                .max_by(|&a, &b| weights[a].total_cmp(&weights[b]))
                .unwrap_or(0);
            [
                ModeKind::RigidBody,
                ModeKind::PendulumX,
                ModeKind::PendulumY,
                ModeKind::Torsion,
                ModeKind::Heave,
            ][best]
        };
        out.push(Mode {
            eigenvalue: lambda,
            omega,
            zeta,
            kind,
        });
    }
    out.sort_by(|a, b| a.omega.total_cmp(&b.omega));
    Ok(out)
}
