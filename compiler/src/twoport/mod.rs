//! The uncertain model of a chain assembled the paper's way (Kassarian et al. 2021, §3 of
//! `shared/models/flight-chain-equations.md`): one LFR per substructure, built from that
//! substructure's own parameters, then interconnected by motion and wrench signals; the
//! acceleration channels inverted (the `invio` operation) and integrated, so that the result
//! is `F_u(M(s), Δ)` with the integrators in the nominal `M(s)`. It is a second realisation
//! of the same function as [`crate::lft_model::realize`] (Kane's form `M(δ)⁻¹[−K −C B]`):
//! same states, inputs, outputs and names; only the Δ structure differs.
//!
//! Conventions (those of [`crate::mechanics`]): R0 inertial, z up, every vector in R0 at the
//! static equilibrium, small rotation vectors, coordinates `q` in the assembly's order.
//!
//! Signals:
//! - **Motion** of a body at a point P, 12 entries `[δa_P; δω̇; δω; δθ]` (linear and angular
//!   acceleration, angular rate, rotation). The chain has no translational spring or
//!   damper, so translational rate and displacement feed nothing and are not carried.
//!   Transport to a point C of the same body: `δa_C = δa_P − [PC]ˣ δω̇`, the rest unchanged.
//! - **Wrench** `W = [F; T_P]` (6): the force and the moment at P applied *by* a body (with
//!   everything hanging below it) *on* its parent.
//!
//! Substructures (each a static LFR, its δ-dependence local):
//! - **Rigid body** (inverse dynamics): motion at its parent point P, the wrenches of the
//!   children hanging at each of its ports C_k and its loads in; its wrench on the parent and
//!   the motion at each port out:
//!   `W = Σ_k τ_PCkᵀ W_k − D_P [δa_P; δω̇] − [0; Γ δω] + [0; K_θ δθ] + W_loads` with
//!   `D_P = τ_PGᵀ diag(m I, J_G) τ_PG` (+ the added mass at the buoyancy centre) and the
//!   parameter-dependent trim term `K_θ = [−m g ẑ]ˣ[PG]ˣ + [B ẑ]ˣ[PC_B]ˣ + Σ_k [F_k0]ˣ[PC_k]ˣ`,
//!   `F_k0 = −W_k ẑ` the weight carried at port k (the Δ_J of the paper's figure).
//! - **Bi-filar**: a rigid body whose lower port also twists by ψ about z; it outputs the
//!   twist residual `ẑ·T_bottom − k ψ − c ψ̇`, `k = W a b / h`, W the weight it carries.
//! - **Revolute joint**: the child's motion is the parent's port motion plus `a q̈, a q̇, a q`
//!   per axis a; its residual per axis is `a·T_child + u − k q − c q̇`.
//! - **Root**: free-floating (its residual is its whole wrench at the R0 origin, which must
//!   vanish; its motion comes from its six coordinates) or fixed (no block, zero motion).
//!
//! The residuals `r = B u − M q̈ − C q̇ − K q` (Kane's method in block form) are linear in
//! `(q, q̇, q̈, u)`; the blocks are stacked block-diagonally and closed by a constant
//! interconnection (the tree of signals is acyclic, so the loop is well posed), which keeps
//! every block's Δ channels once. Then `r = 0` is solved for `q̈` by channel inversion and the
//! structured reduction removes what does not contribute.
//!
//! Scope: chains whose joints carry no equilibrium torque (every centre of mass, buoyancy
//! centre and joint point of a subtree balanced about its joint), which is every vertical
//! chain; otherwise the axis-rotation preload term of §3.5 would be needed and
//! [`TwoPortError::TrimTorque`] is returned.
//!
//! Code map: `element` builds each substructure's matrix (and checks the equilibrium they
//! assume), `interconnect` closes the signal routing, inverts the acceleration channels and
//! finds the ignorable coordinates; this file lays out the coordinates, inputs, outputs and
//! the routing between the blocks.

mod element;
mod interconnect;

use faer::Mat;
use skychain_runtime::uncertain::{UncertainParameter, UncertainSystem};
use thiserror::Error;

use crate::lfr::{Lfr, LfrError};
use crate::lft_model::{RealizationError, realize_rational_matrix, to_uncertain_system};
use crate::mechanics::assembly::{AssemblyError, parents, subtree_weights, topological_order};
use crate::mechanics::chain::{Chain, Load, Measure, Measured};
use crate::mechanics::{Vec3, cross, sub3, vec3};
use crate::symbolic::Rational;
use element::{BodyLayout, body_matrix, c, check_trim, joint_matrix, reference};
use interconnect::{Block, Source, close_interconnection, invert_accelerations, needed_globals};

type R = Rational;

/// Rank tolerance of the structured reductions.
const REDUCE_TOL: f64 = 1e-12;

/// Why the two-port realisation could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TwoPortError {
    #[error(transparent)]
    Assembly(#[from] AssemblyError),
    #[error(
        "joint `{joint}` carries an equilibrium torque ({torque:e} N m): the two-port assembly supports chains whose subtrees hang balanced below their joints"
    )]
    TrimTorque { joint: String, torque: f64 },
    #[error("the mass matrix is singular at the nominal point (rcond {rcond:e})")]
    SingularMass { rcond: f64 },
    #[error("LFT realisation: {0}")]
    Lfr(#[from] LfrError),
    #[error("{0}")]
    Realization(#[from] RealizationError),
}

/// The realised model and its occurrence counts.
#[derive(Debug, Clone)]
pub struct TwoPortModel {
    /// `F_u(M(s), Δ)`, Δ channels grouped by parameter; states, inputs and outputs as
    /// [`crate::lft_model::realize`] names them.
    pub system: UncertainSystem,
    /// Repetitions of each parameter summed over the substructure LFRs, before they are
    /// interconnected and reduced.
    pub local_repetitions: Vec<usize>,
    /// Δ channels of the interconnection before the final structured reduction.
    pub interconnected_channels: usize,
}

/// Realises a chain the two-port way over the given parameters (δ order); see the module
/// documentation.
pub fn realize_twoport(
    chain: &Chain<Rational>,
    parameters: Vec<UncertainParameter>,
) -> Result<TwoPortModel, TwoPortError> {
    let parent = parents(chain)?;
    let order = topological_order(chain, &parent);
    let ne = chain.elements.len();
    let free = !chain.fixed_root;

    // Coordinates, exactly as the assembly orders and names them.
    let mut coordinates: Vec<String> = if free {
        ["tx", "ty", "tz", "rx", "ry", "rz"]
            .iter()
            .map(|s| format!("{}.{s}", chain.elements[0].name))
            .collect()
    } else {
        Vec::new()
    };
    let (joint_coord, twist_coord) = crate::mechanics::assembly::joint_and_twist_coordinates(
        chain,
        &order,
        &parent,
        &mut coordinates,
    );
    let n = coordinates.len();

    // Inputs, in load order.
    let mut inputs: Vec<String> = Vec::new();
    // (input index, element, wrench column) for body loads; (input index, joint, axis) for joints.
    let mut body_loads: Vec<(usize, usize, [R; 6])> = Vec::new();
    let mut joint_loads: Vec<(usize, usize, usize)> = Vec::new();
    let unit = |k: usize| -> Vec3<R> {
        let mut v = vec3(0.0, 0.0, 0.0);
        v[k] = c(1.0);
        v
    };
    for (name, load) in &chain.loads {
        match load {
            Load::Force { at, axes } => {
                let el = chain
                    .elements
                    .get(at.element)
                    .ok_or(AssemblyError::BadLoad { index: at.element })?;
                if at.point.is_some_and(|p| p >= el.points.len()) {
                    return Err(AssemblyError::BadLoad { index: at.element }.into());
                }
                let px = sub3(chain.position(*at), &reference(chain, &parent, at.element));
                for a in axes {
                    let f = unit(a.index());
                    let t = cross(&px, &f);
                    let col = [&f[..], &t[..]].concat();
                    body_loads.push((
                        inputs.len(),
                        at.element,
                        std::array::from_fn(|i| col[i].clone()),
                    ));
                    inputs.push(format!("{name}.{}", a.name()));
                }
            }
            Load::Torque { element, axes } => {
                if *element >= ne {
                    return Err(AssemblyError::BadLoad { index: *element }.into());
                }
                for a in axes {
                    let mut col: [R; 6] = std::array::from_fn(|_| c(0.0));
                    col[3 + a.index()] = c(1.0);
                    body_loads.push((inputs.len(), *element, col));
                    inputs.push(format!("{name}.{}", a.name()));
                }
            }
            Load::TorqueVector { element, direction } => {
                if *element >= ne {
                    return Err(AssemblyError::BadLoad { index: *element }.into());
                }
                let mut col: [R; 6] = std::array::from_fn(|_| c(0.0));
                col[3..6].clone_from_slice(direction);
                body_loads.push((inputs.len(), *element, col));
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
                joint_loads.push((inputs.len(), *joint, k));
                inputs.push(name.clone());
            }
        }
    }
    let m = inputs.len();

    check_trim(chain, &parent)?;
    let below = subtree_weights(chain, &parent);

    // Ports of each element: its points with children attached, and those children.
    let mut ports: Vec<Vec<(Option<usize>, Vec<usize>)>> = vec![Vec::new(); ne];
    for joint in &chain.joints {
        let list = &mut ports[joint.at.element];
        match list.iter_mut().find(|(p, _)| *p == joint.at.point) {
            Some((_, kids)) => kids.push(joint.child),
            None => list.push((joint.at.point, vec![joint.child])),
        }
    }

    let layout_of = |e: usize| BodyLayout {
        ports: ports[e].len(),
        loads: body_loads.iter().filter(|(_, x, _)| *x == e).count(),
        twist: twist_coord[e].is_some(),
    };

    // Global signal indices.
    let gq = |i: usize| i;
    let gqd = |i: usize| n + i;
    let gqdd = |i: usize| 2 * n + i;
    let gu = |k: usize| 3 * n + k;
    let ng = 3 * n + m;

    // Substructures.
    let mut blocks: Vec<Block> = Vec::new();
    let mut sources: Vec<Vec<(Source, f64)>> = Vec::new(); // one per stacked input
    let mut body_block: Vec<Option<usize>> = vec![None; ne];
    let mut nout = 0usize;
    for &e in &order {
        if e == 0 && !free {
            continue;
        }
        let loads: Vec<(usize, &[R; 6])> = body_loads
            .iter()
            .filter(|(_, x, _)| *x == e)
            .map(|(k, _, col)| (*k, col))
            .collect();
        let twist = twist_coord[e];
        let layout = layout_of(e);
        let cols: Vec<&[R; 6]> = loads.iter().map(|(_, col)| *col).collect();
        let mat = body_matrix(
            chain,
            e,
            &reference(chain, &parent, e),
            &ports[e],
            &cols,
            twist.is_some(),
            &below,
        )?;
        let (ncols, nrows) = (layout.ncols(), layout.nrows());
        let (col_load, col_twist) = (layout.load_col(), layout.twist_col());

        // Where the inputs come from.
        let mut src: Vec<Vec<(Source, f64)>> = vec![Vec::new(); ncols];
        match parent[e] {
            None => {
                for i in 0..3 {
                    src[i].push((Source::Global(gqdd(i)), 1.0));
                    src[3 + i].push((Source::Global(gqdd(3 + i)), 1.0));
                    src[6 + i].push((Source::Global(gqd(3 + i)), 1.0));
                    src[9 + i].push((Source::Global(gq(3 + i)), 1.0));
                }
            }
            Some(j) => {
                let joint = &chain.joints[j];
                let pe = joint.at.element;
                if let Some(pb) = body_block[pe] {
                    let p = ports[pe]
                        .iter()
                        .position(|(pt, _)| *pt == joint.at.point)
                        .expect("invariant: every joint point is a port of its parent");
                    let base = blocks[pb].output_offset + layout_of(pe).port_row(p);
                    for (i, s) in src.iter_mut().enumerate().take(12) {
                        s.push((Source::Local(base + i), 1.0));
                    }
                }
                for (k, a) in joint.axes.iter().enumerate() {
                    let cc = joint_coord[j][k];
                    let ai = a.index();
                    src[3 + ai].push((Source::Global(gqdd(cc)), 1.0));
                    src[6 + ai].push((Source::Global(gqd(cc)), 1.0));
                    src[9 + ai].push((Source::Global(gq(cc)), 1.0));
                }
            }
        }
        // Port wrenches are filled once the children's blocks exist (below).
        for (l, (k, _)) in loads.iter().enumerate() {
            src[col_load + l].push((Source::Global(gu(*k)), 1.0));
        }
        if let Some(cc) = twist {
            src[col_twist].push((Source::Global(gq(cc)), 1.0));
            src[col_twist + 1].push((Source::Global(gqd(cc)), 1.0));
            src[col_twist + 2].push((Source::Global(gqdd(cc)), 1.0));
        }
        body_block[e] = Some(blocks.len());
        blocks.push(Block {
            matrix: mat,
            input_offset: sources.len(),
            output_offset: nout,
        });
        nout += nrows;
        sources.extend(src);
    }
    // Children's wrenches into their parents' ports.
    for e in 0..ne {
        let Some(b) = body_block[e] else { continue };
        for (p, (_, kids)) in ports[e].iter().enumerate() {
            for &kid in kids {
                let kb = body_block[kid].expect("invariant: every non-root element has a block");
                let from = blocks[kb].output_offset;
                for i in 0..6 {
                    sources[blocks[b].input_offset + 12 + 6 * p + i]
                        .push((Source::Local(from + i), 1.0));
                }
            }
        }
    }
    // Joints with at least one axis.
    let mut joint_block: Vec<Option<usize>> = vec![None; chain.joints.len()];
    for (j, joint) in chain.joints.iter().enumerate() {
        let na = joint.axes.len();
        if na == 0 {
            continue;
        }
        let jl: Vec<&(usize, usize, usize)> =
            joint_loads.iter().filter(|(_, x, _)| *x == j).collect();
        let load_axes: Vec<usize> = jl.iter().map(|(_, _, k)| *k).collect();
        let mat = joint_matrix(joint, &load_axes);
        let mut src: Vec<Vec<(Source, f64)>> = vec![Vec::new(); mat[0].len()];
        let kb = body_block[joint.child].expect("invariant: every non-root element has a block");
        for (i, s) in src.iter_mut().enumerate().take(6) {
            s.push((Source::Local(blocks[kb].output_offset + i), 1.0));
        }
        for k in 0..na {
            src[6 + k].push((Source::Global(gq(joint_coord[j][k])), 1.0));
            src[6 + na + k].push((Source::Global(gqd(joint_coord[j][k])), 1.0));
        }
        for (l, (u, _, _)) in jl.iter().enumerate() {
            src[6 + 2 * na + l].push((Source::Global(gu(*u)), 1.0));
        }
        joint_block[j] = Some(blocks.len());
        blocks.push(Block {
            matrix: mat,
            input_offset: sources.len(),
            output_offset: nout,
        });
        nout += na;
        sources.extend(src);
    }

    // The model's outputs: residuals in coordinate order, then the measurements.
    let mut residual: Vec<Vec<(Source, f64)>> = vec![Vec::new(); n];
    if free {
        let rb = &blocks[body_block[0].expect("invariant: a free root has a block")];
        for (i, r) in residual.iter_mut().enumerate().take(6) {
            r.push((Source::Local(rb.output_offset + i), 1.0));
        }
    }
    for (j, jc) in joint_coord.iter().enumerate() {
        if let Some(b) = joint_block[j] {
            for (k, &cc) in jc.iter().enumerate() {
                residual[cc].push((Source::Local(blocks[b].output_offset + k), 1.0));
            }
        }
    }
    for e in 0..ne {
        if let (Some(cc), Some(b)) = (twist_coord[e], body_block[e]) {
            residual[cc].push((
                Source::Local(blocks[b].output_offset + layout_of(e).twist_row()),
                1.0,
            ));
        }
    }
    let mut outputs: Vec<String> = Vec::new();
    let mut measured: Vec<Vec<(Source, f64)>> = Vec::new();
    for out in &chain.outputs {
        for a in &out.axes {
            let ai = a.index();
            let rate = out.measure == Measure::Rate;
            let row = match out.of {
                Measured::Element(e) => {
                    if e >= ne {
                        return Err(AssemblyError::BadLoad { index: e }.into());
                    }
                    body_block[e].map_or_else(Vec::new, |b| {
                        let r = blocks[b].output_offset
                            + layout_of(e).meas_row()
                            + ai
                            + 3 * usize::from(rate);
                        vec![(Source::Local(r), 1.0)]
                    })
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
                    let cc = joint_coord[j][k];
                    vec![(Source::Global(if rate { gqd(cc) } else { gq(cc) }), 1.0)]
                }
            };
            measured.push(row);
            outputs.push(format!("{}.{}", out.name, a.name()));
        }
    }
    let p = outputs.len();

    // Kept coordinates: those whose position or rate reaches a residual or an output
    // through entries that are not identically zero (the others are ignorable).
    let needed = needed_globals(
        &blocks,
        &sources,
        nout,
        ng,
        residual.iter().chain(&measured),
    );
    let keep: Vec<usize> = (0..n)
        .filter(|&j| needed[gq(j)] || needed[gqd(j)])
        .collect();
    let nk = keep.len();
    // Columns of g' = [q_keep; q̇_keep; q̈; u].
    let mut gcol: Vec<Option<usize>> = vec![None; ng];
    for (i, &j) in keep.iter().enumerate() {
        gcol[gq(j)] = Some(i);
        gcol[gqd(j)] = Some(nk + i);
    }
    for j in 0..n {
        gcol[gqdd(j)] = Some(2 * nk + j);
    }
    for k in 0..m {
        gcol[gu(k)] = Some(2 * nk + n + k);
    }
    let ngk = 2 * nk + n + m;

    // Stack, then close the constant interconnection v = E g' + F y.
    let mut local_repetitions = vec![0usize; parameters.len()];
    let mut stacked: Option<Lfr> = None;
    for b in &blocks {
        let l = realize_rational_matrix(&b.matrix)?.reduce(REDUCE_TOL);
        for &k in l.channels() {
            if k < local_repetitions.len() {
                local_repetitions[k] += 1;
            }
        }
        stacked = Some(match stacked {
            None => l,
            Some(s) => s.block_diag(&l),
        });
    }
    let stacked = stacked.unwrap_or_else(|| Lfr::constant(Mat::zeros(0, 0)));
    let nv = sources.len();
    let fill = |rows: &[Vec<(Source, f64)>]| -> (Mat<f64>, Mat<f64>) {
        let mut e = Mat::zeros(rows.len(), ngk);
        let mut f = Mat::zeros(rows.len(), nout);
        for (i, row) in rows.iter().enumerate() {
            for &(s, w) in row {
                match s {
                    Source::Global(k) => {
                        if let Some(cc) = gcol[k] {
                            e[(i, cc)] += w;
                        }
                    }
                    Source::Local(o) => f[(i, o)] += w,
                }
            }
        }
        (e, f)
    };
    let (e_in, f_in) = fill(&sources);
    let out_rows: Vec<Vec<(Source, f64)>> = residual.into_iter().chain(measured).collect();
    let (e_out, f_out) = fill(&out_rows);
    let interconnected = close_interconnection(&stacked, nv, &e_in, &f_in, &e_out, &f_out)?;

    // r = 0 solved for q̈ (channel inversion), then ẋ = [q̇; q̈] over the kept coordinates.
    let s = invert_accelerations(&interconnected, &keep, n, m, p)?;
    let interconnected_channels = s.channels().len();
    let s = s.reduce(REDUCE_TOL);
    let kept_names: Vec<String> = keep.iter().map(|&j| coordinates[j].clone()).collect();
    let system = to_uncertain_system(&s, parameters, &kept_names, &inputs, &outputs)?;
    Ok(TwoPortModel {
        system,
        local_repetitions,
        interconnected_channels,
    })
}
