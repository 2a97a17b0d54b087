//! The substructures' own matrices, exact in δ (see [`super`] for the signals): the
//! inverse-dynamics rigid body (a bi-filar is one with a twisting lower port), the revolute
//! joint, and the equilibrium they assume.

use super::TwoPortError;
use crate::mechanics::assembly::{AssemblyError, Magnitude};
use crate::mechanics::chain::{Chain, ElementKind, Joint, PointRef};
use crate::mechanics::{Scalar, Vec3, cross, sub3, vec3};
use crate::symbolic::Rational;

type R = Rational;

/// Where a body block's inputs and outputs sit.
///
/// Inputs: motion at P `[δa; δω̇; δω; δθ]` (0..12), the children's wrench at each port
/// (6 each), the loads (1 each), then for a bi-filar `[ψ, ψ̇, ψ̈]`.
/// Outputs: the wrench on the parent at P (0..6), the motion at each port (12 each), the
/// twist residual (bi-filar), then the measured angles (3) and rates (3).
#[derive(Debug, Clone, Copy)]
pub(super) struct BodyLayout {
    pub ports: usize,
    pub loads: usize,
    pub twist: bool,
}

impl BodyLayout {
    pub fn port_col(&self, p: usize) -> usize {
        12 + 6 * p
    }
    pub fn load_col(&self) -> usize {
        12 + 6 * self.ports
    }
    pub fn twist_col(&self) -> usize {
        self.load_col() + self.loads
    }
    pub fn ncols(&self) -> usize {
        self.twist_col() + if self.twist { 3 } else { 0 }
    }
    pub fn port_row(&self, p: usize) -> usize {
        6 + 12 * p
    }
    pub fn twist_row(&self) -> usize {
        6 + 12 * self.ports
    }
    pub fn meas_row(&self) -> usize {
        self.twist_row() + usize::from(self.twist)
    }
    pub fn nrows(&self) -> usize {
        self.meas_row() + 6
    }
}

/// The linearised inverse-dynamics block of element `e` at its reference point `p0`
/// (§3.3 of the element models): outputs × inputs in the [`BodyLayout`] order. `ports` are
/// its points with children (and those children), `loads` the wrench columns of its
/// loads, `below` the net downward force carried at each element's top.
#[allow(clippy::too_many_arguments)]
pub(super) fn body_matrix(
    chain: &Chain<R>,
    e: usize,
    p0: &Vec3<R>,
    ports: &[(Option<usize>, Vec<usize>)],
    loads: &[&[R; 6]],
    twist: bool,
    below: &[R],
) -> Result<Vec<Vec<R>>, TwoPortError> {
    let el = &chain.elements[e];
    let g = &chain.gravity;
    let layout = BodyLayout {
        ports: ports.len(),
        loads: loads.len(),
        twist,
    };
    let mut mat = zeros(layout.nrows(), layout.ncols());
    let col_port = |p: usize| layout.port_col(p);
    let col_load = layout.load_col();
    let col_twist = layout.twist_col();
    let twist = twist.then_some(());

    // Inertia at P.
    let mut d6 = zeros(6, 6);
    let pg = sub3(&el.cog, p0);
    add_point_mass(&mut d6, &el.mass, &pg);
    add3(&mut d6, 3, 3, &el.inertia, 1.0);
    if let Some(ma) = &el.added_mass {
        let centre = el.buoyancy.as_ref().map_or(&el.cog, |b| &b.centre);
        add_point_mass(&mut d6, ma, &sub3(centre, p0));
    }
    for i in 0..6 {
        for j in 0..6 {
            mat[i][j] = d6[i][j].neg();
        }
    }
    if let Some(gamma) = &el.damping {
        add3(&mut mat, 3, 6, gamma, -1.0);
    }
    // Trim: the preloaded forces whose lever arms rotate with the body.
    let zf = |f: R| -> Vec3<R> { [c(0.0), c(0.0), f] };
    let mut k_theta = mat3_mul(&skew(&zf(el.mass.times(g).neg())), &skew(&pg));
    if let Some(b) = &el.buoyancy {
        let t = mat3_mul(&skew(&zf(b.force.clone())), &skew(&sub3(&b.centre, p0)));
        k_theta = add33(&k_theta, &t);
    }
    for (p, (point, kids)) in ports.iter().enumerate() {
        let x = port_position(chain, e, *point);
        let px = sub3(&x, p0);
        let carried = kids.iter().fold(c(0.0), |acc, &k| acc.plus(&below[k]));
        let t = mat3_mul(&skew(&zf(carried.neg())), &skew(&px));
        k_theta = add33(&k_theta, &t);
        // Wrench transport τ_PXᵀ of the children's wrench.
        let cp = col_port(p);
        for i in 0..3 {
            mat[i][cp + i] = c(1.0);
            mat[3 + i][cp + 3 + i] = c(1.0);
        }
        add3(&mut mat, 3, cp, &skew(&px), 1.0);
        // Motion transport to the port.
        let r0 = layout.port_row(p);
        for i in 0..12 {
            mat[r0 + i][i] = c(1.0);
        }
        add3(&mut mat, r0, 3, &skew(&px), -1.0);
        if let (ElementKind::Bifilar { bottom, .. }, Some(_)) = (&el.kind, twist)
            && *point == Some(*bottom)
        {
            mat[r0 + 5][col_twist + 2] = c(1.0);
            mat[r0 + 8][col_twist + 1] = c(1.0);
            mat[r0 + 11][col_twist] = c(1.0);
        }
    }
    add3(&mut mat, 3, 9, &k_theta, 1.0);
    for (l, col) in loads.iter().enumerate() {
        for (i, v) in col.iter().enumerate() {
            mat[i][col_load + l] = v.clone();
        }
    }
    if let (
        ElementKind::Bifilar {
            bottom,
            top_radius,
            bottom_radius,
            length,
            twist_damping,
            ..
        },
        Some(_),
    ) = (&el.kind, twist)
    {
        let w = below[e].minus(&el.mass.times(g).scaled(0.5));
        if w.at_nominal() <= 0.0 {
            return Err(AssemblyError::SlackBifilar {
                element: el.name.clone(),
                weight: w.at_nominal(),
            }
            .into());
        }
        let inv_h = length
            .reciprocal()
            .ok_or_else(|| AssemblyError::ZeroLength {
                element: el.name.clone(),
            })?;
        let k = w.times(top_radius).times(bottom_radius).times(&inv_h);
        let rr = layout.twist_row();
        if let Some(pb) = ports.iter().position(|(p, _)| *p == Some(*bottom)) {
            mat[rr][col_port(pb) + 5] = c(1.0);
        }
        mat[rr][col_twist] = k.neg();
        mat[rr][col_twist + 1] = twist_damping.neg();
    }
    let rm = layout.meas_row();
    for i in 0..3 {
        mat[rm + i][9 + i] = c(1.0);
        mat[rm + 3 + i][6 + i] = c(1.0);
    }
    Ok(mat)
}

/// The revolute joint's residuals, one per axis: `a·T_child + u − k q − c q̇`. Inputs: the
/// child's wrench at the joint point (6), `q` and `q̇` per axis, then the joint's torque
/// loads, `load_axes[l]` the axis (index into `joint.axes`) of load `l`.
pub(super) fn joint_matrix(joint: &Joint<R>, load_axes: &[usize]) -> Vec<Vec<R>> {
    let na = joint.axes.len();
    let mut mat = zeros(na, 6 + 2 * na + load_axes.len());
    for (k, a) in joint.axes.iter().enumerate() {
        mat[k][3 + a.index()] = c(1.0);
        mat[k][6 + k] = joint.stiffness[k].neg();
        mat[k][6 + na + k] = joint.damping[k].neg();
    }
    for (l, &k) in load_axes.iter().enumerate() {
        mat[k][6 + 2 * na + l] = c(1.0);
    }
    mat
}

pub(super) fn c(x: f64) -> R {
    R::from(x)
}

pub(super) fn zeros(r: usize, cols: usize) -> Vec<Vec<R>> {
    vec![vec![c(0.0); cols]; r]
}

/// `[u]ˣ`, so that `[u]ˣ v = u × v`.
fn skew(u: &Vec3<R>) -> [[R; 3]; 3] {
    let z = c(0.0);
    [
        [z.clone(), u[2].neg(), u[1].clone()],
        [u[2].clone(), z.clone(), u[0].neg()],
        [u[1].neg(), u[0].clone(), z],
    ]
}

fn mat3_mul(a: &[[R; 3]; 3], b: &[[R; 3]; 3]) -> [[R; 3]; 3] {
    std::array::from_fn(|i| {
        std::array::from_fn(|j| (0..3).fold(c(0.0), |acc, k| acc.plus(&a[i][k].times(&b[k][j]))))
    })
}

/// `m += α X` on the 3 × 3 block at `(r0, c0)`.
fn add3(m: &mut [Vec<R>], r0: usize, c0: usize, x: &[[R; 3]; 3], alpha: f64) {
    for (i, row) in x.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            if !v.is_exact_zero() {
                m[r0 + i][c0 + j] = m[r0 + i][c0 + j].plus(&v.scaled(alpha));
            }
        }
    }
}

fn identity3() -> [[R; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| c(f64::from(u8::from(i == j)))))
}

/// `τ_PXᵀ diag(m I, 0) τ_PX` added to the 6 × 6 `d`: a point mass `m` at `PX` seen from P.
fn add_point_mass(d: &mut [Vec<R>], m: &R, px: &Vec3<R>) {
    let s = skew(px);
    let ms: [[R; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| s[i][j].times(m)));
    add3(d, 0, 0, &identity3().map(|r| r.map(|x| x.times(m))), 1.0);
    add3(d, 0, 3, &ms, -1.0);
    add3(d, 3, 0, &ms, 1.0);
    add3(d, 3, 3, &mat3_mul(&ms, &s), -1.0);
}

fn add33(a: &[[R; 3]; 3], b: &[[R; 3]; 3]) -> [[R; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][j].plus(&b[i][j])))
}

/// The point a body's motion and wrench are taken at: its joint's point (the R0 origin for
/// the root).
pub(super) fn reference(chain: &Chain<R>, parent: &[Option<usize>], e: usize) -> Vec3<R> {
    match parent.get(e).copied().flatten() {
        Some(j) => chain.position(chain.joints[j].at).clone(),
        None => vec3(0.0, 0.0, 0.0),
    }
}

fn port_position(chain: &Chain<R>, e: usize, point: Option<usize>) -> Vec3<R> {
    chain.position(PointRef { element: e, point }).clone()
}

/// Checks the equilibrium the blocks assume: vertical forces cancel (free root) and every
/// subtree hangs balanced below its joint (no equilibrium torque at any joint, nor on a
/// free root).
pub(super) fn check_trim(chain: &Chain<R>, parent: &[Option<usize>]) -> Result<(), TwoPortError> {
    let (forces, scale) = crate::mechanics::assembly::vertical_forces(chain);
    let in_subtree = |mut d: usize, top: usize| loop {
        if d == top {
            return true;
        }
        match parent[d] {
            Some(j) => d = chain.joints[j].at.element,
            None => return false,
        }
    };
    let torque_about = |top: usize, at: &Vec3<R>| -> (f64, f64) {
        let mut t: Vec3<R> = vec3(0.0, 0.0, 0.0);
        let mut arm = 0.0f64;
        for (e, f, x) in &forces {
            if in_subtree(*e, top) {
                let px = sub3(x, at);
                arm = px.iter().map(Magnitude::magnitude).fold(arm, f64::max);
                let tf = cross(&px, &[c(0.0), c(0.0), f.clone()]);
                t = [t[0].plus(&tf[0]), t[1].plus(&tf[1]), t[2].plus(&tf[2])];
            }
        }
        (t.iter().map(Magnitude::magnitude).fold(0.0, f64::max), arm)
    };
    if !chain.fixed_root {
        let net = forces.iter().fold(c(0.0), |acc, (_, f, _)| acc.plus(f));
        if net.magnitude() > 1e-9 * scale {
            return Err(AssemblyError::NotInEquilibrium {
                what: "the vertical forces do not cancel".into(),
                residual: net.magnitude(),
            }
            .into());
        }
        let (t, arm) = torque_about(0, &vec3(0.0, 0.0, 0.0));
        if t > 1e-9 * scale * arm.max(1.0) {
            return Err(AssemblyError::NotInEquilibrium {
                what: format!("a net torque acts on `{}`", chain.elements[0].name),
                residual: t,
            }
            .into());
        }
    }
    for joint in &chain.joints {
        let (t, arm) = torque_about(joint.child, chain.position(joint.at));
        if t > 1e-9 * scale * arm.max(1.0) {
            return Err(TwoPortError::TrimTorque {
                joint: joint.name.clone(),
                torque: t,
            });
        }
    }
    Ok(())
}
