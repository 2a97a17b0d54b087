//! Assembly of a [`Chain`] into the second-order model `M q̈ + C q̇ + K q = B u`,
//! `y = Cq q + Cv q̇` (conventions in [`super`]): kinematics top-down (rotation and
//! translation Jacobians of every element), then the kinetic energy, the Hessian of the
//! potential at the equilibrium, damping, loads and measurements.

use faer::Mat;
use thiserror::Error;

use super::chain::{Axis, Chain, ElementKind, Load, Measure, Measured, PointRef};
use super::{Scalar, Vec3, cross, dot, sub3, vec3};
use skychain_runtime::compiled::SecondOrderMatrices;
use skychain_runtime::{LtiError, StateSpace};

/// Why a chain cannot be assembled. Each variant names the element or joint.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AssemblyError {
    #[error("the chain has no elements")]
    Empty,
    #[error("element `{element}` hangs from nothing: no joint has it as its child")]
    Unattached { element: String },
    #[error("element `{element}` is the child of two joints (`{first}` and `{second}`)")]
    TwoParents {
        element: String,
        first: String,
        second: String,
    },
    #[error("the root `{element}` cannot be the child of joint `{joint}`")]
    RootIsChild { element: String, joint: String },
    #[error("joints form a loop through element `{element}`")]
    Loop { element: String },
    #[error("joint `{joint}` refers to element or point {index} that does not exist")]
    BadReference { joint: String, index: usize },
    #[error("joint `{joint}` gives {given} {what} values for {axes} axes")]
    PerAxis {
        joint: String,
        what: &'static str,
        given: usize,
        axes: usize,
    },
    #[error("bi-filar `{element}` has zero length")]
    ZeroLength { element: String },
    #[error(
        "bi-filar `{element}` carries a negative or zero weight ({weight} N at the nominal point): its wires would be slack"
    )]
    SlackBifilar { element: String, weight: f64 },
    #[error(
        "the chain is not in equilibrium: {what} (residual {residual:e}); buoyancy must equal the total weight and every centre of mass hang below its pivot"
    )]
    NotInEquilibrium { what: String, residual: f64 },
    #[error("load or output refers to element, joint or point {index} that does not exist")]
    BadLoad { index: usize },
}

/// A magnitude used for equilibrium tolerances (not for physics).
pub trait Magnitude {
    /// A representative size of the value (|x| for numbers, the largest coefficient for
    /// rational functions).
    fn magnitude(&self) -> f64;
    /// The value at the nominal point (δ = 0).
    fn at_nominal(&self) -> f64;
}

impl Magnitude for f64 {
    fn magnitude(&self) -> f64 {
        self.abs()
    }
    fn at_nominal(&self) -> f64 {
        *self
    }
}

impl Magnitude for crate::symbolic::Rational {
    fn magnitude(&self) -> f64 {
        let d = self.den().constant_term().abs();
        let d = if d > 0.0 { d } else { self.den().max_coeff() };
        self.num().max_coeff() / d
    }
    fn at_nominal(&self) -> f64 {
        self.num().constant_term() / self.den().constant_term()
    }
}

/// `M q̈ + C q̇ + K q = B u`, `y = Cq q + Cv q̇`, with names. Matrices are row-major
/// `Vec<Vec<S>>`.
#[derive(Debug, Clone, PartialEq)]
pub struct SecondOrderModel<S> {
    /// Names of the generalised coordinates (`balloon.tx`, `J1.rx`, `S1.twist`, …).
    pub coordinates: Vec<String>,
    pub mass: Vec<Vec<S>>,
    pub damping: Vec<Vec<S>>,
    pub stiffness: Vec<Vec<S>>,
    /// `n × m`.
    pub input: Vec<Vec<S>>,
    pub inputs: Vec<String>,
    /// `p × n` on `q`.
    pub output_position: Vec<Vec<S>>,
    /// `p × n` on `q̇`.
    pub output_rate: Vec<Vec<S>>,
    pub outputs: Vec<String>,
}

/// One rotational coordinate on the path from the root: coordinate index, axis, pivot.
#[derive(Debug, Clone)]
struct PathStep<S> {
    coord: usize,
    axis: Vec3<S>,
    pivot: Vec3<S>,
}

/// Kinematics of one frame (an element's body, or a bi-filar's lower port).
#[derive(Debug, Clone)]
struct Frame<S> {
    /// Rotation Jacobian, one column (3-vector) per coordinate.
    rot: Vec<Vec3<S>>,
    /// Translation Jacobian of `reference`, one column per coordinate.
    trans: Vec<Vec3<S>>,
    reference: Vec3<S>,
    path: Vec<PathStep<S>>,
}

impl<S: Scalar> Frame<S> {
    /// Translation Jacobian of a point `x` of the frame: `δr_X = δr_ref + δθ × (X − ref)`.
    fn point(&self, x: &Vec3<S>) -> Vec<Vec3<S>> {
        let arm = sub3(x, &self.reference);
        self.trans
            .iter()
            .zip(&self.rot)
            .map(|(t, r)| {
                let c = cross(r, &arm);
                [t[0].plus(&c[0]), t[1].plus(&c[1]), t[2].plus(&c[2])]
            })
            .collect()
    }
}

fn unit<S: Scalar>(a: Axis) -> Vec3<S> {
    let mut v = vec3(0.0, 0.0, 0.0);
    v[a.index()] = S::constant(1.0);
    v
}

fn zeros<S: Scalar>(r: usize, c: usize) -> Vec<Vec<S>> {
    vec![vec![S::constant(0.0); c]; r]
}

/// Parent joint of each element (`None` for the root), with the topology checks.
pub(crate) fn parents<S: Scalar>(chain: &Chain<S>) -> Result<Vec<Option<usize>>, AssemblyError> {
    let n = chain.elements.len();
    if n == 0 {
        return Err(AssemblyError::Empty);
    }
    let mut parent: Vec<Option<usize>> = vec![None; n];
    for (j, joint) in chain.joints.iter().enumerate() {
        let bad = |index| AssemblyError::BadReference {
            joint: joint.name.clone(),
            index,
        };
        let pe = chain
            .elements
            .get(joint.at.element)
            .ok_or(bad(joint.at.element))?;
        if let Some(p) = joint.at.point
            && p >= pe.points.len()
        {
            return Err(bad(p));
        }
        if joint.child >= n {
            return Err(bad(joint.child));
        }
        if joint.child == 0 {
            return Err(AssemblyError::RootIsChild {
                element: chain.elements[0].name.clone(),
                joint: joint.name.clone(),
            });
        }
        if let Some(first) = parent[joint.child] {
            return Err(AssemblyError::TwoParents {
                element: chain.elements[joint.child].name.clone(),
                first: chain.joints[first].name.clone(),
                second: joint.name.clone(),
            });
        }
        for (what, given) in [
            ("damping", joint.damping.len()),
            ("stiffness", joint.stiffness.len()),
        ] {
            if given != joint.axes.len() {
                return Err(AssemblyError::PerAxis {
                    joint: joint.name.clone(),
                    what,
                    given,
                    axes: joint.axes.len(),
                });
            }
        }
        parent[joint.child] = Some(j);
    }
    for (e, p) in parent.iter().enumerate().skip(1) {
        if p.is_none() {
            return Err(AssemblyError::Unattached {
                element: chain.elements[e].name.clone(),
            });
        }
    }
    // Every element must reach the root by walking up (no loop among non-root elements).
    for start in 1..n {
        let (mut e, mut steps) = (start, 0);
        while let Some(j) = parent[e] {
            e = chain.joints[j].at.element;
            steps += 1;
            if steps > n {
                return Err(AssemblyError::Loop {
                    element: chain.elements[start].name.clone(),
                });
            }
        }
    }
    Ok(parent)
}

/// Elements in an order where every parent comes before its children.
pub(crate) fn topological_order<S: Scalar>(
    chain: &Chain<S>,
    parent: &[Option<usize>],
) -> Vec<usize> {
    let depth = |mut e: usize| {
        let mut d = 0;
        while let Some(j) = parent[e] {
            e = chain.joints[j].at.element;
            d += 1;
        }
        d
    };
    let mut order: Vec<usize> = (0..chain.elements.len()).collect();
    order.sort_by_key(|&e| (depth(e), e));
    order
}

/// Is `p` the lower port of a bi-filar (the frame that includes its twist)?
fn is_bottom_port<S: Scalar>(chain: &Chain<S>, p: PointRef) -> bool {
    match (&chain.elements[p.element].kind, p.point) {
        (ElementKind::Bifilar { bottom, .. }, Some(i)) => *bottom == i,
        _ => false,
    }
}

/// Assembles the chain (see the module documentation).
pub fn assemble<S: Scalar + Magnitude>(
    chain: &Chain<S>,
) -> Result<SecondOrderModel<S>, AssemblyError> {
    let parent = parents(chain)?;
    let order = topological_order(chain, &parent);
    let root = &chain.elements[0];

    // Coordinates: root translation and rotation, then per element (in topological order)
    // its joint's axes and, for a bi-filar, its twist.
    let root_coords: &[&str] = if chain.fixed_root {
        &[]
    } else {
        &["tx", "ty", "tz", "rx", "ry", "rz"]
    };
    let mut coordinates: Vec<String> = root_coords
        .iter()
        .map(|s| format!("{}.{s}", root.name))
        .collect();
    let (joint_coord, twist_coord) =
        joint_and_twist_coordinates(chain, &order, &parent, &mut coordinates);
    let n = coordinates.len();
    let zero3 = || vec3::<S>(0.0, 0.0, 0.0);

    // Kinematics, top-down.
    let mut body: Vec<Option<Frame<S>>> = vec![None; chain.elements.len()];
    let mut lower: Vec<Option<Frame<S>>> = vec![None; chain.elements.len()];
    for &e in &order {
        let frame = match parent[e] {
            None => {
                let mut rot = vec![zero3(); n];
                let mut trans = vec![zero3(); n];
                let mut path = Vec::new();
                for a in Axis::ALL.into_iter().filter(|_| !chain.fixed_root) {
                    trans[a.index()] = unit(a);
                    rot[3 + a.index()] = unit(a);
                    path.push(PathStep {
                        coord: 3 + a.index(),
                        axis: unit(a),
                        pivot: zero3(),
                    });
                }
                Frame {
                    rot,
                    trans,
                    reference: zero3(),
                    path,
                }
            }
            Some(j) => {
                let joint = &chain.joints[j];
                let pe = joint.at.element;
                let pbody = body[pe]
                    .as_ref()
                    .expect("invariant: parents are built first");
                let pframe = if is_bottom_port(chain, joint.at) {
                    lower[pe]
                        .as_ref()
                        .expect("invariant: a bi-filar has a lower-port frame")
                } else {
                    pbody
                };
                let at = chain.position(joint.at).clone();
                let trans = pbody.point(&at);
                let mut rot = pframe.rot.clone();
                let mut path = pframe.path.clone();
                for (k, a) in joint.axes.iter().enumerate() {
                    let c = joint_coord[j][k];
                    rot[c] = unit(*a);
                    path.push(PathStep {
                        coord: c,
                        axis: unit(*a),
                        pivot: at.clone(),
                    });
                }
                Frame {
                    rot,
                    trans,
                    reference: at,
                    path,
                }
            }
        };
        if let (ElementKind::Bifilar { bottom, .. }, Some(c)) =
            (&chain.elements[e].kind, twist_coord[e])
        {
            let port = chain.elements[e].points[*bottom].1.clone();
            let mut f = frame.clone();
            let z = unit(Axis::Z);
            f.rot[c] = z.clone();
            f.path.push(PathStep {
                coord: c,
                axis: z,
                pivot: port,
            });
            lower[e] = Some(f);
        }
        body[e] = Some(frame);
    }
    let frame = |e: usize| {
        body[e]
            .as_ref()
            .expect("invariant: every element has a frame")
    };

    // Mass matrix.
    let mut mass = zeros::<S>(n, n);
    let add_outer = |m: &mut Vec<Vec<S>>, w: &S, cols: &[Vec3<S>]| {
        let nz: Vec<usize> = (0..n)
            .filter(|&i| cols[i].iter().any(|x| !x.is_exact_zero()))
            .collect();
        for &i in &nz {
            for &j in &nz {
                let v = dot(&cols[i], &cols[j]).times(w);
                m[i][j] = m[i][j].plus(&v);
            }
        }
    };
    let add_quadratic = |m: &mut Vec<Vec<S>>, q: &[[S; 3]; 3], cols: &[Vec3<S>]| {
        let nz: Vec<usize> = (0..n)
            .filter(|&i| cols[i].iter().any(|x| !x.is_exact_zero()))
            .collect();
        for &i in &nz {
            let qi = [
                dot(&q[0], &cols[i]),
                dot(&q[1], &cols[i]),
                dot(&q[2], &cols[i]),
            ];
            for &j in &nz {
                let v = dot(&cols[j], &qi);
                m[i][j] = m[i][j].plus(&v);
            }
        }
    };
    for (e, el) in chain.elements.iter().enumerate() {
        let f = frame(e);
        add_outer(&mut mass, &el.mass, &f.point(&el.cog));
        add_quadratic(&mut mass, &el.inertia, &f.rot);
        if let Some(ma) = &el.added_mass {
            let centre = el.buoyancy.as_ref().map_or(&el.cog, |b| &b.centre);
            add_outer(&mut mass, ma, &f.point(centre));
        }
    }

    // Vertical forces (gravity at each CoG, buoyancy at each centre): equilibrium checks and
    // the Hessian of the potential.
    let g = &chain.gravity;
    let (forces, scale) = vertical_forces(chain);
    let net = forces
        .iter()
        .fold(S::constant(0.0), |acc, (_, f, _)| acc.plus(f));
    if !chain.fixed_root && net.magnitude() > 1e-9 * scale {
        return Err(AssemblyError::NotInEquilibrium {
            what: "the vertical forces do not cancel".into(),
            residual: net.magnitude(),
        });
    }
    let zhat = unit::<S>(Axis::Z);
    let mut stiffness = zeros::<S>(n, n);
    let mut gradient = vec![S::constant(0.0); n];
    let mut arm_scale = 0.0f64;
    for (e, fz, x) in &forces {
        let path = &frame(*e).path;
        for (a, si) in path.iter().enumerate() {
            // ∂z/∂q_i = ẑ · (a_i × (X − P_i)); potential −f_z z.
            let arm_i = sub3(x, &si.pivot);
            arm_scale = arm_scale.max(arm_i.iter().map(Magnitude::magnitude).fold(0.0, f64::max));
            let dz = dot(&zhat, &cross(&si.axis, &arm_i));
            gradient[si.coord] = gradient[si.coord].minus(&dz.times(fz));
            for sj in &path[a..] {
                // ∂²r/∂q_i∂q_j = a_i × (a_j × (X − P_j)) for i at or above j.
                let arm_j = sub3(x, &sj.pivot);
                let h = dot(&zhat, &cross(&si.axis, &cross(&sj.axis, &arm_j)));
                let v = h.times(fz).scaled(-1.0);
                stiffness[si.coord][sj.coord] = stiffness[si.coord][sj.coord].plus(&v);
                if si.coord != sj.coord {
                    stiffness[sj.coord][si.coord] = stiffness[sj.coord][si.coord].plus(&v);
                }
            }
        }
    }
    if let Some((i, r)) = gradient
        .iter()
        .enumerate()
        .map(|(i, r)| (i, r.magnitude()))
        .find(|(_, r)| *r > 1e-9 * scale * arm_scale.max(1.0))
    {
        return Err(AssemblyError::NotInEquilibrium {
            what: format!("a net torque acts on coordinate `{}`", coordinates[i]),
            residual: r,
        });
    }

    // Joint springs and dampers, bi-filar twists, absolute damping.
    let mut damping = zeros::<S>(n, n);
    for (j, joint) in chain.joints.iter().enumerate() {
        for (k, &c) in joint_coord[j].iter().enumerate() {
            damping[c][c] = damping[c][c].plus(&joint.damping[k]);
            stiffness[c][c] = stiffness[c][c].plus(&joint.stiffness[k]);
        }
    }
    let below = subtree_weights(chain, &parent);
    for (e, el) in chain.elements.iter().enumerate() {
        if let (
            ElementKind::Bifilar {
                top_radius,
                bottom_radius,
                length,
                twist_damping,
                ..
            },
            Some(c),
        ) = (&el.kind, twist_coord[e])
        {
            // W = weight carried: everything below plus half the element's own weight.
            let w = below[e].minus(&el.mass.times(g).scaled(0.5));
            if w.at_nominal() <= 0.0 {
                return Err(AssemblyError::SlackBifilar {
                    element: el.name.clone(),
                    weight: w.at_nominal(),
                });
            }
            let inv_h = invert_length(length, &el.name)?;
            let k = w.times(top_radius).times(bottom_radius).times(&inv_h);
            stiffness[c][c] = stiffness[c][c].plus(&k);
            damping[c][c] = damping[c][c].plus(twist_damping);
        }
        if let Some(gamma) = &el.damping {
            add_quadratic(&mut damping, gamma, &frame(e).rot);
        }
    }

    // Loads.
    let mut input_cols: Vec<Vec<S>> = Vec::new();
    let mut inputs = Vec::new();
    for (name, load) in &chain.loads {
        match load {
            Load::Force { at, axes } => {
                if at.element >= chain.elements.len()
                    || at
                        .point
                        .is_some_and(|p| p >= chain.elements[at.element].points.len())
                {
                    return Err(AssemblyError::BadLoad { index: at.element });
                }
                let cols = frame(at.element).point(chain.position(*at));
                for a in axes {
                    input_cols.push(cols.iter().map(|c| c[a.index()].clone()).collect());
                    inputs.push(format!("{name}.{}", a.name()));
                }
            }
            Load::Torque { element, axes } => {
                let f = body
                    .get(*element)
                    .and_then(Option::as_ref)
                    .ok_or(AssemblyError::BadLoad { index: *element })?;
                for a in axes {
                    input_cols.push(f.rot.iter().map(|c| c[a.index()].clone()).collect());
                    inputs.push(format!("{name}.{}", a.name()));
                }
            }
            Load::TorqueVector { element, direction } => {
                let f = body
                    .get(*element)
                    .and_then(Option::as_ref)
                    .ok_or(AssemblyError::BadLoad { index: *element })?;
                input_cols.push(
                    f.rot
                        .iter()
                        .map(|c| {
                            (0..3).fold(S::constant(0.0), |acc, a| {
                                acc.plus(&c[a].times(&direction[a]))
                            })
                        })
                        .collect(),
                );
                inputs.push(name.clone());
            }
            Load::JointTorque { joint, axis } => {
                let j = chain
                    .joints
                    .get(*joint)
                    .ok_or(AssemblyError::BadLoad { index: *joint })?;
                let k = j
                    .axes
                    .iter()
                    .position(|a| a == axis)
                    .ok_or(AssemblyError::BadLoad { index: *joint })?;
                let mut col = vec![S::constant(0.0); n];
                col[joint_coord[*joint][k]] = S::constant(1.0);
                input_cols.push(col);
                inputs.push(name.clone());
            }
        }
    }
    let input = (0..n)
        .map(|i| input_cols.iter().map(|c| c[i].clone()).collect())
        .collect();

    // Outputs.
    let mut output_position = Vec::new();
    let mut output_rate = Vec::new();
    let mut outputs = Vec::new();
    for out in &chain.outputs {
        for a in &out.axes {
            let row: Vec<S> = match out.of {
                Measured::Element(e) => {
                    let f = body
                        .get(e)
                        .and_then(Option::as_ref)
                        .ok_or(AssemblyError::BadLoad { index: e })?;
                    f.rot.iter().map(|c| c[a.index()].clone()).collect()
                }
                Measured::Joint(j) => {
                    let joint = chain
                        .joints
                        .get(j)
                        .ok_or(AssemblyError::BadLoad { index: j })?;
                    let k = joint
                        .axes
                        .iter()
                        .position(|x| x == a)
                        .ok_or(AssemblyError::BadLoad { index: j })?;
                    let mut row = vec![S::constant(0.0); n];
                    row[joint_coord[j][k]] = S::constant(1.0);
                    row
                }
            };
            let zero = vec![S::constant(0.0); n];
            match out.measure {
                Measure::Angle => {
                    output_position.push(row);
                    output_rate.push(zero);
                }
                Measure::Rate => {
                    output_position.push(zero);
                    output_rate.push(row);
                }
            }
            outputs.push(format!("{}.{}", out.name, a.name()));
        }
    }

    Ok(SecondOrderModel {
        coordinates,
        mass,
        damping,
        stiffness,
        input,
        inputs,
        output_position,
        output_rate,
        outputs,
    })
}

fn invert_length<S: Scalar>(length: &S, name: &str) -> Result<S, AssemblyError> {
    S::reciprocal(length).ok_or_else(|| AssemblyError::ZeroLength {
        element: name.to_string(),
    })
}

/// For each element, the net downward force (N) carried at its top: the weight of its
/// subtree (itself included) minus the buoyancy in it.
/// The coordinates after the root's, in topological `order`: each joint's rotation angles
/// (`JOINT.rX`) and each bi-filar's twist (`NAME.twist`), appended to `coordinates`; returns
/// the coordinate indices per joint and the twist index per element.
pub(crate) fn joint_and_twist_coordinates<S: Scalar>(
    chain: &Chain<S>,
    order: &[usize],
    parent: &[Option<usize>],
    coordinates: &mut Vec<String>,
) -> (Vec<Vec<usize>>, Vec<Option<usize>>) {
    let mut joint_coord: Vec<Vec<usize>> = vec![Vec::new(); chain.joints.len()];
    let mut twist_coord: Vec<Option<usize>> = vec![None; chain.elements.len()];
    for &e in order {
        if let Some(j) = parent[e] {
            for a in &chain.joints[j].axes {
                joint_coord[j].push(coordinates.len());
                coordinates.push(format!("{}.r{}", chain.joints[j].name, a.name()));
            }
        }
        if matches!(chain.elements[e].kind, ElementKind::Bifilar { .. }) {
            twist_coord[e] = Some(coordinates.len());
            coordinates.push(format!("{}.twist", chain.elements[e].name));
        }
    }
    (joint_coord, twist_coord)
}

/// The vertical forces on the chain, `(element, upward force, point)`: the weight at each
/// CoG and the buoyancy at each centre; and the largest magnitude among them (the scale of
/// the equilibrium checks).
pub(crate) fn vertical_forces<S: Scalar + Magnitude>(
    chain: &Chain<S>,
) -> (Vec<(usize, S, Vec3<S>)>, f64) {
    let g = &chain.gravity;
    let mut forces: Vec<(usize, S, Vec3<S>)> = Vec::new();
    for (e, el) in chain.elements.iter().enumerate() {
        forces.push((e, el.mass.times(g).scaled(-1.0), el.cog.clone()));
        if let Some(b) = &el.buoyancy {
            forces.push((e, b.force.clone(), b.centre.clone()));
        }
    }
    let scale = forces
        .iter()
        .map(|(_, f, _)| f.magnitude())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    (forces, scale)
}

pub(crate) fn subtree_weights<S: Scalar>(chain: &Chain<S>, parent: &[Option<usize>]) -> Vec<S> {
    let own: Vec<S> = chain
        .elements
        .iter()
        .map(|el| {
            let w = el.mass.times(&chain.gravity);
            match &el.buoyancy {
                Some(b) => w.minus(&b.force),
                None => w,
            }
        })
        .collect();
    let mut total = own.clone();
    for (d, w) in own.iter().enumerate() {
        // Add d's own load to every strict ancestor of d.
        let mut x = d;
        while let Some(j) = parent[x] {
            x = chain.joints[j].at.element;
            total[x] = total[x].plus(w);
        }
    }
    total
}

fn str_refs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

impl SecondOrderModel<f64> {
    /// The first-order state-space model with states `[q; q̇]`:
    /// `ẋ = [[0, I], [−M⁻¹K, −M⁻¹C]] x + [0; M⁻¹B] u`, `y = [Cq, Cv] x` (the runtime's
    /// [`SecondOrderMatrices`], which generated models use too).
    pub fn to_state_space(&self) -> Result<StateSpace, LtiError> {
        let n = self.coordinates.len();
        let (m, p) = (self.inputs.len(), self.outputs.len());
        let dense =
            |rows: &Vec<Vec<f64>>, r: usize, c: usize| Mat::from_fn(r, c, |i, j| rows[i][j]);
        let matrices = SecondOrderMatrices {
            mass: dense(&self.mass, n, n),
            damping: dense(&self.damping, n, n),
            stiffness: dense(&self.stiffness, n, n),
            input: dense(&self.input, n, m),
            output_position: dense(&self.output_position, p, n),
            output_rate: dense(&self.output_rate, p, n),
        };
        matrices.to_state_space_named(
            &str_refs(&self.coordinates),
            &str_refs(&self.inputs),
            &str_refs(&self.outputs),
        )
    }
}
